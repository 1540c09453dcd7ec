"""Lecture mode: one server for a room; the presenter drives, students follow or explore.

``robot-dynamics-lab --lecture [--host 0.0.0.0] [--lecture-db PATH] [--lecture-name NAME]``
prints a student URL and a presenter URL that carries a secret key (see
``app.features.lecture.keys`` and docs/lecture.md). Modules:

- ``keys``: the presenter key and URLs (constant-time comparison);
- ``guard``: websocket guards (value-only GUI updates, finite values, no shared
  controls for students, no share URL);
- ``mirror``: the presenter's state copied into every follower's session;
- ``lecture``: the room (roles, following, polls, banners);
- ``presenter`` / ``student``: the per-browser panels; ``projector``: projector mode;
- ``polls`` / ``store``: polls and their SQLite store; ``export``: the CSV command;
- ``identity``: browser ids, the per-address limit on new ids, sign-in names;
- ``setup``: the poll file checked and locked before the server listens, the notice;
- ``qr``: the QR code of the student URL.

``install(app)`` is the feature entry point (``app.features``); it does nothing
unless the app was started with ``--lecture``. This package imports nothing heavy.
"""

from __future__ import annotations

from app.protocols import LabAPI

__all__ = ["install"]


def install(app: LabAPI) -> None:
    """Feature entry point: start the lecture when ``app.config.lecture`` is set."""
    if not getattr(app.config, "lecture", False):
        return
    from app.features.lecture.setup import start_lecture

    start_lecture(app)
