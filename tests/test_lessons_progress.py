"""The progress store: positions and answers survive closing and reopening the file, ids
from the browser are checked, and concurrent writers do not lose updates."""

from __future__ import annotations

import threading
from pathlib import Path

import pytest

from app.features.lessons.progress import (
    AnswerRecord,
    LessonProgress,
    ProgressStore,
    default_store_path,
    is_valid_student_id,
    new_student_id,
)


@pytest.fixture
def store(tmp_path: Path):
    s = ProgressStore(tmp_path / "sub" / "progress.sqlite3")
    yield s
    s.close()


def test_positions_round_trip_and_furthest(store: ProgressStore) -> None:
    sid = new_student_id()
    assert store.position(sid, "03_inertia_tensor") is None
    store.set_position(sid, "03_inertia_tensor", 4)
    store.set_position(sid, "03_inertia_tensor", 2)
    assert store.position(sid, "03_inertia_tensor") == LessonProgress(step=2, furthest=4)
    store.set_position(sid, "01_why_dynamics", 1)
    assert store.last_lesson(sid) == "01_why_dynamics"
    assert set(store.all_positions(sid)) == {"03_inertia_tensor", "01_why_dynamics"}


def test_answers_round_trip(store: ProgressStore) -> None:
    sid = new_student_id()
    assert store.answer(sid, "06_example_two_link", 3) == AnswerRecord("", "", 0, False, 0, False)
    store.record_attempt(sid, "06_example_two_link", 3, "1.5", "wrong")
    store.record_attempt(sid, "06_example_two_link", 3, "oops", "invalid")
    store.record_hints(sid, "06_example_two_link", 3, 2)
    store.record_hints(sid, "06_example_two_link", 3, 1)
    record = store.record_attempt(sid, "06_example_two_link", 3, "2.25", "correct")
    assert record == AnswerRecord("2.25", "correct", 2, True, 2, False)
    store.record_attempt(sid, "06_example_two_link", 3, "9", "wrong")
    record = store.record_reveal(sid, "06_example_two_link", 3)
    assert record.solved and record.revealed and record.last_answer == "9"
    assert set(store.answers(sid, "06_example_two_link")) == {3}


def test_everything_survives_reopening(tmp_path: Path) -> None:
    path = tmp_path / "progress.sqlite3"
    sid = new_student_id()
    first = ProgressStore(path)
    first.set_position(sid, "08_meaning_of_terms", 7)
    first.record_attempt(sid, "08_meaning_of_terms", 7, "m2*lc2^2 + I2", "wrong")
    first.close()
    second = ProgressStore(path)
    assert second.position(sid, "08_meaning_of_terms") == LessonProgress(7, 7)
    assert second.answer(sid, "08_meaning_of_terms", 7).last_answer == "m2*lc2^2 + I2"
    assert second.last_lesson(sid) == "08_meaning_of_terms"
    second.close()


@pytest.mark.parametrize("bad", ["", "short", "x" * 65, "a b c d e f g h", "<script>xx", None, 42])
def test_invalid_student_ids_are_refused(store: ProgressStore, bad: object) -> None:
    assert not is_valid_student_id(bad)
    with pytest.raises(ValueError):
        store.set_position(bad, "01_why_dynamics", 0)  # type: ignore[arg-type]


def test_new_ids_are_valid_and_distinct() -> None:
    ids = {new_student_id() for _ in range(100)}
    assert len(ids) == 100 and all(is_valid_student_id(i) for i in ids)


def test_negative_step_and_unknown_status_are_refused(store: ProgressStore) -> None:
    sid = new_student_id()
    with pytest.raises(ValueError):
        store.set_position(sid, "01_why_dynamics", -1)
    with pytest.raises(ValueError):
        store.record_attempt(sid, "01_why_dynamics", 0, "x", "maybe")


def test_concurrent_attempts_are_all_counted(store: ProgressStore) -> None:
    sid = new_student_id()

    def work() -> None:
        for _ in range(25):
            store.record_attempt(sid, "09_matrix_form", 5, "1", "wrong")

    threads = [threading.Thread(target=work) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert store.answer(sid, "09_matrix_form", 5).attempts == 100


def test_default_path_honours_the_environment(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("RDL_PROGRESS_DB", str(tmp_path / "x.sqlite3"))
    assert default_store_path() == tmp_path / "x.sqlite3"
    monkeypatch.delenv("RDL_PROGRESS_DB")
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    assert default_store_path() == tmp_path / "data" / "robot-dynamics-lab" / "progress.sqlite3"
