"""app.features.lessons.student_id: one id per browser, however many features ask at once."""

from __future__ import annotations

import threading
import time
from concurrent.futures import ThreadPoolExecutor

from app.features.lessons.progress import is_valid_student_id, new_student_id
from app.features.lessons.student_id import STORAGE_KEY, BrowserId, browser_id, known_id


class FakeStorage:
    """A browser's local storage that answers after ``delay_s`` (or never)."""

    def __init__(self, value: str | None = None, delay_s: float = 0.0, answers: bool = True):
        self.items: dict[str, str] = {} if value is None else {STORAGE_KEY: value}
        self.delay_s = delay_s
        self.answers = answers
        self.gets = 0
        self.sets: list[str] = []
        self._lock = threading.Lock()

    def get_item(self, key: str, timeout: float | None = None) -> str | None:
        with self._lock:
            self.gets += 1
        if not self.answers:
            time.sleep(timeout or 0.0)
            raise TimeoutError("no answer")
        time.sleep(self.delay_s)
        return self.items.get(key)

    def set_item(self, key: str, value: str) -> None:
        self.sets.append(value)
        self.items[key] = value


class FakeClient:
    def __init__(self, storage: FakeStorage) -> None:
        self.local_storage = storage
        self.client_id = 7
        self.flushes = 0

    def flush(self) -> None:
        self.flushes += 1


class FakeSession:
    def __init__(self, storage: FakeStorage) -> None:
        self.client = FakeClient(storage)
        self.closed = False
        self.features: dict[str, object] = {}  # as app.protocols.SessionAPI has it


def test_askers_at_once_share_one_new_id_and_the_browser_keeps_it() -> None:
    # The lessons tab, the lecture and the state sync all ask while the browser is
    # slow to answer and holds no id: one question, one new id, stored once.
    storage = FakeStorage(delay_s=0.2)
    session = FakeSession(storage)
    with ThreadPoolExecutor(6) as pool:
        found = list(pool.map(lambda _i: browser_id(session, (5.0,)), range(6)))
    ids = {f.student_id for f in found if f is not None}
    assert len(ids) == 1 and all(f is not None and f.stored for f in found)
    (sid,) = ids
    assert is_valid_student_id(sid)
    assert storage.gets == 1
    assert storage.sets == [sid] and storage.items[STORAGE_KEY] == sid
    assert session.client.flushes == 1
    assert known_id(session) == BrowserId(sid, True)


def test_an_id_the_browser_holds_is_kept_and_nothing_is_written() -> None:
    sid = new_student_id()
    storage = FakeStorage(sid)
    session = FakeSession(storage)
    assert known_id(session) is None
    assert browser_id(session, (5.0,)) == BrowserId(sid, True)
    assert browser_id(session, (5.0,)) == BrowserId(sid, True)
    assert storage.gets == 1 and storage.sets == []


def test_a_garbage_id_in_storage_is_replaced() -> None:
    storage = FakeStorage("<script>x</script>")
    session = FakeSession(storage)
    found = browser_id(session, (5.0,))
    assert found is not None and found.stored
    assert found.student_id != "<script>x</script>" and is_valid_student_id(found.student_id)
    assert storage.items[STORAGE_KEY] == found.student_id


def test_a_browser_without_storage_gets_an_id_for_this_connection_only() -> None:
    storage = FakeStorage(answers=False)
    session = FakeSession(storage)
    found = browser_id(session, (0.05, 0.05))
    assert found is not None and not found.stored and is_valid_student_id(found.student_id)
    assert storage.gets == 2 and storage.sets == []
    assert browser_id(session, (0.05, 0.05)) == found  # asked once per session
    assert storage.gets == 2


def test_a_browser_that_left_while_asked_gets_no_id() -> None:
    storage = FakeStorage(answers=False)
    session = FakeSession(storage)
    session.closed = True
    assert browser_id(session, (0.05, 0.05)) is None
    assert storage.gets == 1 and known_id(session) is None
