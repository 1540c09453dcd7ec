"""Several worker processes behind one address (``--workers N --redis URL``).

- ``nginx``: the generated nginx config and nginx as a child process;
- ``supervisor``: starts the workers and nginx, restarts a worker that dies;
- ``bus``: Redis with short time-outs that never raises (a worker carries on locally);
- ``codec``: ArmState to and from JSON, validated on the way back;
- ``sync``: each browser's state in Redis, keyed by its local-storage id.

- ``store``: the lecture's polls and answers in Redis;
- ``lecture``: the lecture relayed between workers, the shared presenter key.

docs/scale.md has the design and the figures. Without ``--redis`` only the state
sync feature's module is imported (it does nothing), and the redis package never.
"""
