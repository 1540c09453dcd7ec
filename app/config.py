"""How the app was asked to run: the command-line options, as one immutable value."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["DEFAULT_HOST", "DEFAULT_PORT", "AppConfig"]

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8080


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
    - ``public_hosts``: host names the server also answers to besides the addresses it
      prints (``--public-host``, a reverse proxy's public name; app.access).
    """

    host: str = DEFAULT_HOST
    port: int = DEFAULT_PORT
    lesson: str | None = None
    features: tuple[str, ...] | None = None
    verbose: bool = True
    lecture: bool = False
    lecture_db: str | None = None
    lecture_name: str | None = None
    public_hosts: tuple[str, ...] = ()
