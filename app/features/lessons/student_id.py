"""One student id per browser, read once from its local storage (``rdl-student``).

The lessons tab, the lecture (polls and sign-in) and the cluster's state sync all
need the id of a browser. When each asked the browser on its own, two askers that
both found no id each made one and stored it; the browser kept the one stored last,
and whatever had been filed under the other (a sign-in, a poll answer) was lost on
reload. Here the first asker reads the browser's storage, and stores a fresh id if
there is none; every other asker of the same session waits for that one answer.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

from app.features.lessons.progress import is_valid_student_id, new_student_id
from app.protocols import SessionAPI

__all__ = ["LOCAL_STORAGE_TIMEOUTS_S", "STORAGE_KEY", "BrowserId", "browser_id", "known_id"]

log = logging.getLogger(__name__)

STORAGE_KEY = "rdl-student"
"""The browser local-storage key that holds the student id."""
LOCAL_STORAGE_TIMEOUTS_S: tuple[float, ...] = (10.0, 30.0)
"""How long to wait for the browser's answer: ask, then ask once more. A browser
still busy building a heavy page (a loaded machine) can take over 10 s, and giving
up means a new id, so the student's saved place would be lost."""


class _Storage(Protocol):
    def get_item(self, key: str, timeout: float | None = ...) -> str | None: ...

    def set_item(self, key: str, value: str) -> None: ...


@dataclass(frozen=True)
class BrowserId:
    """A browser's student id; ``stored`` is False when the browser gave no storage
    (the id then lasts only this connection, and a reload starts afresh)."""

    student_id: str
    stored: bool


class _Slot:
    """The id of one session, found at most once."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.value: BrowserId | None = None


_SLOTS_LOCK = threading.Lock()
_FEATURE = "student_id"  # the slot's key in ``session.features``


def _slot(session: SessionAPI) -> _Slot:
    with _SLOTS_LOCK:
        slot = session.features.get(_FEATURE)
        if slot is None:
            slot = _Slot()
            session.features[_FEATURE] = slot
        return slot


def known_id(session: SessionAPI) -> BrowserId | None:
    """The session's id if it has been found already (never blocks)."""
    slot = session.features.get(_FEATURE)
    return slot.value if slot is not None else None


def browser_id(
    session: SessionAPI, timeouts_s: Sequence[float] = LOCAL_STORAGE_TIMEOUTS_S
) -> BrowserId | None:
    """This session's student id (blocking: run it off viser's event loop).

    The first call asks the browser (once per entry of ``timeouts_s``, each with
    that timeout) and stores a new id if the browser holds no valid one; later and
    concurrent calls return the same answer. None only if the browser left while
    it was being asked.
    """
    slot = _slot(session)
    with slot.lock:
        if slot.value is not None:
            return slot.value
        found = _ask(session, timeouts_s)
        if found is not None:
            slot.value = found
        return found


def _ask(session: SessionAPI, timeouts_s: Sequence[float]) -> BrowserId | None:
    client = session.client
    storage: _Storage = client.local_storage
    stored_ok = True
    for attempt, timeout_s in enumerate(timeouts_s, start=1):
        try:
            stored = storage.get_item(STORAGE_KEY, timeout=timeout_s)
        except (RuntimeError, TimeoutError) as exc:
            if getattr(session, "closed", False):
                return None
            if attempt == len(timeouts_s):
                log.warning("client %s: local storage unavailable (%s)", client.client_id, exc)
                stored_ok = False
            continue
        if is_valid_student_id(stored):
            return BrowserId(str(stored), True)
        break
    sid = new_student_id()
    if not stored_ok:
        return BrowserId(sid, False)
    try:
        storage.set_item(STORAGE_KEY, sid)
        client.flush()
    except Exception as exc:  # a closed socket
        log.warning("client %s: could not store the student id (%s)", client.client_id, exc)
        return BrowserId(sid, False)
    return BrowserId(sid, True)
