"""A fair share of viser's callback pool: per client, a bounded number of GUI updates in flight.

viser applies a ``GuiUpdateMessage`` on its event loop and then submits each plain
``def`` callback of the control to one thread pool (32 threads) shared by every
client; it never waits for them. A client sending updates as fast as the message
limits allow (25 a second) can therefore keep that pool's queue full on its own,
and 60 such clients keep an honest student's own slider move waiting behind
thousands of their callbacks.

``CallbackLanes`` sits in front of viser's GUI handler (the message guard calls
``offer``). Per client it lets at most ``cap`` updates be *in flight*: from the
moment viser's handler runs until every pool job that handler submitted has
finished. While a client has ``cap`` in flight, its further updates wait, and only
the newest one per control is kept (a newer value of the same control replaces the
waiting one, which is counted as coalesced). When an update finishes, the oldest
waiting control is applied. So:

- per control, values are applied in the order they were sent, and the last value
  sent is always applied (a dragging student ends where they let go);
- one client has at most ``cap`` callbacks queued on the shared pool, however fast
  it sends, so with N clients a new update waits behind at most ``cap * N`` others
  (the pool serves its queue in order, which makes this round-robin);
- a client with nothing in flight or waiting holds no state here.

A button press is an event, not a value: three clicks on "Step" mean three steps.
``offer(..., press=True)`` keeps each waiting press of a control (in send order),
up to ``MAX_WAITING_PRESSES`` per client; a press beyond that is dropped and
counted, so a client hammering a button still holds a bounded queue.

Finding out when a handler's pool jobs finish needs one reach below viser's API:
``count_pool_work`` replaces the ``_thread_executor`` of the handler's ``GuiApi``
with a proxy that hands every future submitted while a lane job runs (a context
variable of that task says so) to the lane. Submissions outside a lane job pass
through untouched.

Everything here runs on viser's event loop, except the futures' done callbacks,
which only schedule work back onto it.
"""

from __future__ import annotations

import asyncio
import contextlib
import contextvars
import inspect
import logging
import math
import time
from collections.abc import Awaitable, Callable, Sequence
from concurrent.futures import Future
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "DEFAULT_CAP",
    "MAX_WAITING_PRESSES",
    "CallbackLanes",
    "count_pool_work",
    "run_counting",
]

log = logging.getLogger(__name__)

DEFAULT_CAP = 1
"""GUI updates in flight per client. One: a client's updates run one after the
other (the app's callbacks for one browser share its session anyway), and with N
clients sending flat out a new update waits behind at most N others. No callback
of this app waits for slow work (a lesson's symbolic check runs on a worker of its
own and reports back), so one control cannot hold up a student's others for long."""

MAX_WAITING_PRESSES = 8
"""Button presses of one client that may wait at once (a person clicks a few times
ahead at most; a flood beyond this is dropped)."""

Job = Callable[[], Awaitable[Sequence["Future[Any]"]]]
"""One update: runs viser's handler and returns the pool futures it submitted."""

_PRESS = object()  # marks a waiting press's key

_SINK: contextvars.ContextVar[list[Future[Any]] | None] = contextvars.ContextVar(
    "rdl_pool_sink", default=None
)


class _CountingExecutor:
    """A viser GuiApi's thread pool, telling the running lane job what it submitted."""

    def __init__(self, inner: Any) -> None:
        self._rdl_inner = inner

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        future: Future[Any] = self._rdl_inner.submit(fn, *args, **kwargs)
        sink = _SINK.get()
        if sink is not None:
            sink.append(future)
        return future

    def __getattr__(self, name: str) -> Any:
        return getattr(self._rdl_inner, name)


def count_pool_work(callback: Any) -> bool:
    """Make the GuiApi behind a GUI handler (a bound ``_handle_gui_updates``) report the
    pool jobs it submits during ``run_counting``. False if it has no such pool."""
    api = getattr(callback, "__self__", None)
    pool = getattr(api, "_thread_executor", None)
    if pool is None:
        return False
    if not isinstance(pool, _CountingExecutor):
        api._thread_executor = _CountingExecutor(pool)  # type: ignore[union-attr]
    return True


async def run_counting(callback: Callable[..., Any], *args: Any) -> list[Future[Any]]:
    """``await callback(*args)``; the pool futures a counted GuiApi submitted meanwhile."""
    sink: list[Future[Any]] = []
    token = _SINK.set(sink)
    try:
        out = callback(*args)
        if inspect.isawaitable(out):
            await out
    finally:
        _SINK.reset(token)
    return sink


@dataclass
class _Lane:
    in_flight: int = 0
    waiting: dict[object, Job] = field(default_factory=dict)  # insertion order = send order
    presses: int = 0  # waiting presses (their keys are unique)
    serial: int = 0  # numbers each press, so none replaces another
    coalesced: int = 0  # since the last log line
    last_log: float = -math.inf


class CallbackLanes:
    """Per-client caps on GUI updates in flight, with the newest value per control kept."""

    def __init__(self, cap: int = DEFAULT_CAP) -> None:
        if cap < 1:
            raise ValueError(f"cap must be at least 1, not {cap}")
        self.cap = cap
        self.coalesced = 0
        """Updates replaced by a newer value of the same control before they ran."""
        self.dropped_presses = 0
        """Button presses dropped because MAX_WAITING_PRESSES already waited."""
        self._lanes: dict[int, _Lane] = {}
        self._tasks: set[asyncio.Task[None]] = set()

    def in_flight(self, client_id: int) -> int:
        """Updates of ``client_id`` running now (handler or pool jobs not finished)."""
        lane = self._lanes.get(client_id)
        return lane.in_flight if lane is not None else 0

    def waiting(self, client_id: int) -> int:
        """Updates of ``client_id`` waiting for a free slot (one per control at most)."""
        lane = self._lanes.get(client_id)
        return len(lane.waiting) if lane is not None else 0

    def clients(self) -> frozenset[int]:
        """Clients with anything in flight or waiting (the others hold no state)."""
        return frozenset(self._lanes)

    def forget(self, client_id: int) -> None:
        """A client left: drop its waiting updates (what runs finishes on its own)."""
        lane = self._lanes.get(client_id)
        if lane is None:
            return
        lane.waiting.clear()
        lane.presses = 0
        if lane.in_flight == 0:
            del self._lanes[client_id]

    async def offer(self, client_id: int, key: object, job: Job, press: bool = False) -> None:
        """Run ``job`` now if ``client_id`` has a free slot; else keep it as the newest
        waiting update of control ``key`` (replacing an older waiting one), or, for a
        ``press``, as one more waiting press of it (at most MAX_WAITING_PRESSES)."""
        lane = self._lanes.get(client_id)
        if lane is None:
            lane = self._lanes[client_id] = _Lane()
        if lane.in_flight < self.cap and not lane.waiting:
            await self._run(client_id, lane, job)
            return
        if press:
            if lane.presses >= MAX_WAITING_PRESSES:
                self.dropped_presses += 1
                return
            lane.presses += 1
            lane.serial += 1
            lane.waiting[(_PRESS, key, lane.serial)] = job
            return
        if lane.waiting.pop(key, None) is not None:
            self.coalesced += 1
            lane.coalesced += 1
            self._log(client_id, lane)
        lane.waiting[key] = job  # at the end: the newest value, in send order

    async def _run(self, client_id: int, lane: _Lane, job: Job) -> None:
        lane.in_flight += 1
        futures: Sequence[Future[Any]] = ()
        try:
            futures = await job()
        finally:
            pending = [f for f in futures if not f.done()]
            if not pending:
                self._finish(client_id, lane)
            else:
                self._finish_after(client_id, lane, pending)

    def _finish_after(self, client_id: int, lane: _Lane, futures: list[Future[Any]]) -> None:
        loop = asyncio.get_running_loop()
        left = [len(futures)]

        def one_done() -> None:
            left[0] -= 1
            if left[0] == 0:
                self._finish(client_id, lane)

        def done(_future: Future[Any]) -> None:
            with contextlib.suppress(RuntimeError):  # the loop closed (server stopped)
                loop.call_soon_threadsafe(one_done)

        for future in futures:
            future.add_done_callback(done)

    def _finish(self, client_id: int, lane: _Lane) -> None:
        lane.in_flight -= 1
        if lane.waiting:
            key = next(iter(lane.waiting))
            job = lane.waiting.pop(key)
            if isinstance(key, tuple) and key and key[0] is _PRESS:
                lane.presses -= 1
            task = asyncio.get_running_loop().create_task(self._run_logged(client_id, lane, job))
            self._tasks.add(task)
            task.add_done_callback(self._tasks.discard)
        elif lane.in_flight == 0 and self._lanes.get(client_id) is lane:
            del self._lanes[client_id]

    async def _run_logged(self, client_id: int, lane: _Lane, job: Job) -> None:
        try:
            await self._run(client_id, lane, job)
        except Exception:
            log.exception("a GUI update of client %s failed", client_id)

    def _log(self, client_id: int, lane: _Lane) -> None:
        now = time.monotonic()
        if now - lane.last_log < 1.0:
            return
        first = math.isinf(lane.last_log)
        lane.last_log = now
        count, lane.coalesced = lane.coalesced, 0
        # INFO, not a warning: a student dragging on a busy server gets here too,
        # and nothing is lost (the newest value of each control is applied).
        log.info(
            "client %s: its GUI updates arrive faster than their callbacks finish; "
            "kept the newest value per control%s",
            client_id,
            "" if first else f" ({count} replaced since the last report)",
        )
