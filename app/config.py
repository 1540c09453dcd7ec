"""How the app was asked to run: the command-line options, as one immutable value."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["DEFAULT_HOST", "DEFAULT_NEW_IDS_PER_MINUTE", "DEFAULT_PORT", "AppConfig", "url_host"]

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8080
DEFAULT_NEW_IDS_PER_MINUTE = 20
"""New browser ids one network address may bring into a lecture per minute."""


def url_host(host: str) -> str:
    """``host`` as it goes into a URL printed for this computer.

    The IPv4 wildcard becomes 127.0.0.1 and the IPv6 wildcard ``::1`` (a server
    bound to ``::`` listens on IPv6 only); an IPv6 address gets its brackets
    (``http://[::1]:8080/``).
    """
    if host in ("0.0.0.0", ""):
        return "127.0.0.1"
    if host == "::":
        host = "::1"
    if ":" in host and not host.startswith("["):
        return f"[{host}]"
    return host


@dataclass(frozen=True)
class AppConfig:
    """Start-up options of one server.

    - ``host``: interface to listen on; 127.0.0.1 unless a class needs 0.0.0.0.
    - ``port``: port asked for; the server may move to the next free one (0 = any free port).
    - ``lesson``: name of the lesson to open first (read by the lessons feature), or None.
    - ``features``: dotted ``module:function`` names installed on start-up; None means
      the default list in ``app.features``.
    - ``verbose``: print the ready line and notices to stdout.
    - ``lecture``: lecture mode (app.lecture): a presenter URL with a key, students follow.
    - ``lecture_db``: the SQLite file for the lecture's polls; None means the default
      in the user's data directory (app.lecture.store.default_db_path).
    - ``lecture_name``: which lecture in that file; None means today's date.
    - ``workers``: worker processes behind one address (app.cluster); 1 is the
      embedded default, one process and no other service.
    - ``redis_url``: Redis for what the workers share (each browser's state, the
      lecture); None without ``--redis``.
    - ``db_url``: a PostgreSQL database (``--db postgresql://...``) for the lecture's
      polls and answers and the students' lesson progress, shared by every worker and
      machine (app.cluster.pgstore); None keeps them in the SQLite files (one
      process) or, with ``--redis``, in Redis.
    - ``worker_id``: set in a worker started by the supervisor (internal).
    - ``public_address``: ``host:port`` browsers use to reach a worker behind nginx.
    - ``lecture_new``: start a fresh lecture even when one of that name exists
      (``--new-lecture``).
    - ``lecture_sign_in``: students may give a name or student number (``--sign-in``).
    - ``lecture_new_ids_per_minute``: new browser ids one address may bring per
      minute (0: no limit); see app.lecture.identity.
    - ``public_hosts``: host names the server also answers to besides the addresses it
      prints (``--public-host``, a reverse proxy's public name; app.access).
    - ``arm``: the arm every browser opens on: "lecture2" (the lecture's 2-link arm,
      the default), a shipped robot's name (``--arm``), or the name of ``robot_path``.
    - ``robot_path``: a URDF file to open (``--robot``); ``arm`` is then its name.
    """

    host: str = DEFAULT_HOST
    port: int = DEFAULT_PORT
    lesson: str | None = None
    features: tuple[str, ...] | None = None
    verbose: bool = True
    lecture: bool = False
    lecture_db: str | None = None
    lecture_name: str | None = None
    workers: int = 1
    redis_url: str | None = None
    db_url: str | None = None
    worker_id: int | None = None
    public_address: str | None = None
    lecture_new: bool = False
    lecture_sign_in: bool = False
    lecture_new_ids_per_minute: int = DEFAULT_NEW_IDS_PER_MINUTE
    public_hosts: tuple[str, ...] = ()
    arm: str = "lecture2"
    robot_path: str | None = None
