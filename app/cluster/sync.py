"""Each browser's state kept in Redis, so a reconnect to any worker gets it back.

The key is the browser's local-storage id (the one the lessons use, ``rdl-student``),
so a reload, or a reconnect after a worker died, finds the same arm, pose and view
on whichever worker nginx picks. Writes are coalesced: one writer thread per worker
stores each browser's newest state at most every ``SAVE_EVERY_S`` seconds, so a
slider drag costs Redis a few writes a second, not one per message.

In lecture mode the mirror owns a following student's state, so nothing is restored
there; the state is still saved (a student who explores gets it back).
"""

from __future__ import annotations

import logging
import threading

from app.cluster.bus import Bus
from app.cluster.codec import decode_state, encode_state
from app.protocols import LabAPI, SessionAPI
from app.state import ArmState, Derived

__all__ = ["SAVE_EVERY_S", "STATE_TTL_S", "StateSync", "browser_id", "install"]

log = logging.getLogger(__name__)

SAVE_EVERY_S = 0.25
STATE_TTL_S = 12 * 3600.0


def state_key(browser: str) -> str:
    """The Redis key (after the bus prefix) of one browser's state."""
    return f"state:{browser}"


def browser_id(session: SessionAPI) -> str | None:
    """The browser's stable id, the one the lessons and the lecture use (local
    storage ``rdl-student``, found once per browser by ``app.features.lessons.student_id``)."""
    from app.features.lessons.student_id import browser_id as find

    found = find(session)
    return found.student_id if found is not None and found.stored else None


class StateSync:
    """Saves every session's newest state (coalesced) and restores it on connect."""

    def __init__(self, bus: Bus, *, restore: bool = True) -> None:
        self.bus = bus
        self.restore = restore
        self.saved = 0
        self.restored = 0
        self._pending: dict[str, bytes] = {}
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stopped = threading.Event()
        self._writer = threading.Thread(target=self._write_loop, name="rdl-state-sync", daemon=True)
        self._writer.start()

    def attach(self, session: SessionAPI) -> None:
        """Per-browser hook: find its id, restore its state, then save every change."""
        threading.Thread(
            target=self._start, args=(session,), name="rdl-state-restore", daemon=True
        ).start()

    def _start(self, session: SessionAPI) -> None:
        sid = browser_id(session)
        if sid is None or session.closed:
            return
        if self.restore:
            saved = decode_state(self.bus.get(state_key(sid)))
            if saved is not None:
                with session.lock:
                    # Only a page the student has not touched yet takes the saved state.
                    # (a lesson step it opened by itself is kept)
                    here = session.state.lesson
                    if session.state.replace(lesson=None) == ArmState.default() and (
                        not session.closed
                    ):
                        session.set_state(saved.replace(lesson=here))
                        self.restored += 1
        session.add_view(_Saver(self, sid), draw=False)
        self.save(sid, session.state)

    def save(self, sid: str, state: ArmState) -> None:
        """Queue ``state`` as browser ``sid``'s newest (written by the writer thread)."""
        data = encode_state(state)
        with self._lock:
            self._pending[sid] = data
        self._wake.set()

    def _write_loop(self) -> None:
        while not self._stopped.is_set():
            self._wake.wait(1.0)
            self._wake.clear()
            with self._lock:
                batch, self._pending = self._pending, {}
            for sid, data in batch.items():
                if self.bus.set(state_key(sid), data, STATE_TTL_S):
                    self.saved += 1
            self._stopped.wait(SAVE_EVERY_S)

    def stop(self) -> None:
        """Write what is pending, then end the writer."""
        self._stopped.set()
        self._wake.set()
        self._writer.join(timeout=2.0)
        with self._lock:
            batch, self._pending = self._pending, {}
        for sid, data in batch.items():
            self.bus.set(state_key(sid), data, STATE_TTL_S)


class _Saver:
    """A view that only reads: it hands each new state to the writer."""

    def __init__(self, sync: StateSync, sid: str) -> None:
        self._sync = sync
        self._sid = sid

    def update(self, state: ArmState, derived: Derived, previous: ArmState | None) -> None:
        if previous is None or state != previous:
            self._sync.save(self._sid, state)


def install(app: LabAPI) -> None:
    """Feature entry point: active when the server was started with ``--redis``."""
    url = getattr(app.config, "redis_url", None)
    if not url:
        return
    bus = app.bus if getattr(app, "bus", None) is not None else Bus(url)
    app.bus = bus
    sync = StateSync(bus, restore=not app.config.lecture)
    app.state_sync = sync
    app.on_session(sync.attach)
