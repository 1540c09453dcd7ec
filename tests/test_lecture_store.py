"""The SQLite poll store: answers per student, reveal, reopening the file, CSV export."""

from __future__ import annotations

import csv
import io
import sqlite3
from pathlib import Path

import pytest

from app.features.lecture.export import main as export_main
from app.features.lecture.store import CSV_COLUMNS, PollOption, PollStore, PollStoreError

OPTIONS = (PollOption("gravity", "gravity"), PollOption("inertia", "inertia"))


def _poll(store: PollStore, lecture: int, correct: int | None = 1, n: int = 2) -> int:
    options = tuple(PollOption(f"option {i}", f"option {i}") for i in range(n))
    poll = store.create_poll(
        lecture,
        source="typed",
        question_text="Which one?",
        question_html="Which one?",
        options=options,
        correct_index=correct,
    )
    return poll.poll_id


def test_one_answer_per_student_changeable_until_the_reveal(tmp_path: Path) -> None:
    store = PollStore(tmp_path / "p.sqlite3")
    lecture = store.lecture("Monday")
    pid = _poll(store, lecture, n=3)
    assert store.answer(pid, "ann", 0)
    assert store.answer(pid, "bob", 2)
    assert store.answer(pid, "bob", 1)  # changed
    assert store.counts(pid, 3) == [1, 1, 0]
    assert store.answer_of(pid, "bob") == 1
    assert store.answer_of(pid, "cid") is None

    revealed = store.set_status(pid, "revealed")
    assert revealed is not None and revealed.revealed and not revealed.accepting
    assert not store.answer(pid, "bob", 2)  # frozen
    assert not store.answer(pid, "dan", 0)
    assert store.counts(pid, 3) == [1, 1, 0]
    with pytest.raises(ValueError, match="not an option"):
        store.answer(_poll(store, lecture), "ann", 5)


def test_a_new_poll_closes_the_previous_one(tmp_path: Path) -> None:
    store = PollStore(tmp_path / "p.sqlite3")
    lecture = store.lecture("Monday")
    first = _poll(store, lecture)
    second = _poll(store, lecture)
    assert store.poll(first).status == "closed"  # type: ignore[union-attr]
    current = store.current_poll(lecture)
    assert current is not None and current.poll_id == second
    store.set_status(second, "closed")
    assert store.current_poll(lecture) is None


def test_reopening_the_file_keeps_everything(tmp_path: Path) -> None:
    path = tmp_path / "p.sqlite3"
    store = PollStore(path)
    lecture = store.lecture("Monday")
    pid = _poll(store, lecture)
    store.answer(pid, "ann", 1)
    store.answer(pid, "bob", 0)
    store.set_status(pid, "revealed")
    store.close()

    again = PollStore(path)
    assert again.lecture("Monday") == lecture
    current = again.current_poll(lecture)
    assert current is not None and current.poll_id == pid and current.revealed
    assert again.counts(pid, 2) == [1, 1]
    assert again.answer_of(pid, "ann") == 1
    assert again.lecture("Tuesday") != lecture
    assert again.current_poll(again.lecture("Tuesday")) is None


def test_poll_shape_is_checked(tmp_path: Path) -> None:
    store = PollStore(tmp_path / "p.sqlite3")
    lecture = store.lecture("x")
    with pytest.raises(ValueError, match="2 to 8 options"):
        store.create_poll(
            lecture, source="t", question_text="q", question_html="q",
            options=OPTIONS[:1], correct_index=None,
        )  # fmt: skip
    with pytest.raises(ValueError, match="correct_index"):
        store.create_poll(
            lecture, source="t", question_text="q", question_html="q",
            options=OPTIONS, correct_index=2,
        )  # fmt: skip
    with pytest.raises(ValueError, match="name"):
        store.lecture("   ")


def test_a_file_that_is_not_sqlite_is_refused_with_its_path(tmp_path: Path) -> None:
    path = tmp_path / "notes.txt"
    path.write_text("this is not a database, just text\n" * 100)
    with pytest.raises(PollStoreError, match=r"notes\.txt"):
        PollStore(path)


def test_a_newer_schema_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "p.sqlite3"
    with sqlite3.connect(path) as db:
        db.execute("PRAGMA user_version = 99")
    with pytest.raises(PollStoreError, match="newer"):
        PollStore(path)


def test_csv_export_has_one_row_per_answer_and_defuses_formulas(tmp_path: Path) -> None:
    store = PollStore(tmp_path / "p.sqlite3")
    monday, tuesday = store.lecture("Monday"), store.lecture("Tuesday")
    pid = store.create_poll(
        monday,
        source="typed",
        question_text="=HYPERLINK(1)",
        question_html="=HYPERLINK(1)",
        options=(PollOption("+1", "+1"), PollOption("two, with comma", "two")),
        correct_index=1,
    ).poll_id
    store.answer(pid, "ann", 0)
    store.answer(pid, "bob", 1)
    other = _poll(store, tuesday, correct=None)
    store.answer(other, "ann", 1)

    text = store.export_csv_text(["Monday"])
    assert tuple(next(csv.reader(io.StringIO(text)))) == CSV_COLUMNS
    rows = list(csv.DictReader(io.StringIO(text)))
    assert len(rows) == 2
    by_student = {r["student"]: r for r in rows}
    assert by_student["ann"]["answer"] == "A" and by_student["ann"]["is_correct"] == "no"
    assert by_student["bob"]["answer"] == "B" and by_student["bob"]["is_correct"] == "yes"
    assert by_student["bob"]["answer_text"] == "two, with comma"
    assert by_student["ann"]["answer_text"] == "'+1"  # not run as a formula
    assert rows[0]["question"] == "'=HYPERLINK(1)"
    all_rows = list(csv.DictReader(io.StringIO(store.export_csv_text())))
    assert len(all_rows) == 3
    assert {r["correct_answer"] for r in all_rows if r["lecture"] == "Tuesday"} == {""}


def test_export_polls_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "p.sqlite3"
    store = PollStore(path)
    pid = _poll(store, store.lecture("Monday"))
    store.answer(pid, "ann", 1)
    store.close()

    out = tmp_path / "out.csv"
    assert export_main(["--db", str(path), "-o", str(out)]) == 0
    rows = list(csv.DictReader(out.open(encoding="utf-8")))
    assert [(r["lecture"], r["student"], r["answer"]) for r in rows] == [("Monday", "ann", "B")]

    assert export_main(["--db", str(path), "--lecture", "Monday"]) == 0
    assert "Monday" in capsys.readouterr().out
    assert export_main(["--db", str(path), "--lecture", "Friday"]) == 1
    assert "no lecture called 'Friday'" in capsys.readouterr().err
    assert export_main(["--db", str(tmp_path / "missing.sqlite3")]) == 1
    assert "no poll file" in capsys.readouterr().err


_SCHEMA_1 = """
CREATE TABLE lectures (id INTEGER PRIMARY KEY, name TEXT NOT NULL UNIQUE, started_at TEXT NOT NULL);
CREATE TABLE polls (
    id INTEGER PRIMARY KEY, lecture_id INTEGER NOT NULL REFERENCES lectures(id),
    source TEXT NOT NULL, question_text TEXT NOT NULL, question_html TEXT NOT NULL,
    options_json TEXT NOT NULL, correct_index INTEGER,
    status TEXT NOT NULL CHECK (status IN ('open', 'revealed', 'closed')),
    opened_at TEXT NOT NULL, revealed_at TEXT, closed_at TEXT
);
CREATE TABLE answers (
    poll_id INTEGER NOT NULL REFERENCES polls(id), student TEXT NOT NULL,
    option_index INTEGER NOT NULL, answered_at TEXT NOT NULL,
    changes INTEGER NOT NULL DEFAULT 0, PRIMARY KEY (poll_id, student)
);
INSERT INTO lectures VALUES (1, 'Week 1', '2025-01-01T09:00:00+00:00');
INSERT INTO polls VALUES (1, 1, 'typed', 'Which?', 'Which?',
    '[{"text": "a", "html": "a"}, {"text": "b", "html": "b"}]', 1, 'revealed',
    '2025-01-01T09:05:00+00:00', NULL, NULL);
INSERT INTO answers VALUES (1, 'student-ann-0001', 1, '2025-01-01T09:06:00+00:00', 0);
PRAGMA user_version = 1;
"""


def test_a_file_of_the_first_schema_opens_and_gains_sign_ins(tmp_path: Path) -> None:
    path = tmp_path / "old.sqlite3"
    db = sqlite3.connect(path)
    db.executescript(_SCHEMA_1)
    db.close()
    store = PollStore(path)
    summary = store.summary("Week 1")
    assert summary is not None and (summary.polls, summary.answers) == (1, 1)
    assert store.has_student(1, "student-ann-0001") and not store.has_student(1, "bob")
    store.sign_in(1, "student-ann-0001", "Ann")
    assert store.signed_in_as(1, "student-ann-0001") == "Ann"
    rows = list(csv.DictReader(io.StringIO(store.export_csv_text())))
    assert [(r["student"], r["signed_in_as"], r["is_correct"]) for r in rows] == [
        ("student-ann-0001", "Ann", "yes")
    ]
    store.close()
    with sqlite3.connect(path) as check:
        assert check.execute("PRAGMA user_version").fetchone()[0] == 2


def test_sign_ins_belong_to_one_lecture_and_a_later_one_replaces_the_first(
    tmp_path: Path,
) -> None:
    store = PollStore(tmp_path / "p.sqlite3")
    monday, tuesday = store.lecture("Monday"), store.lecture("Tuesday")
    store.sign_in(monday, "student-ann-0001", "Ann")
    store.sign_in(monday, "student-ann-0001", "Ann O'Brien")
    assert store.signed_in_as(monday, "student-ann-0001") == "Ann O'Brien"
    assert store.signed_in_as(tuesday, "student-ann-0001") is None
    assert store.has_student(monday, "student-ann-0001")
    assert not store.has_student(tuesday, "student-ann-0001")
    with pytest.raises(ValueError):
        store.sign_in(monday, "student-ann-0001", "")


def test_the_lecture_file_lock_keeps_a_second_holder_out(tmp_path: Path) -> None:
    from app.features.lecture.store import LectureFileLock

    first = LectureFileLock(tmp_path / "p.sqlite3")
    first.acquire()
    first.describe("serving http://127.0.0.1:8123/")
    second = LectureFileLock(tmp_path / "p.sqlite3")
    with pytest.raises(PollStoreError, match=r"another lecture server is using this file") as exc:
        second.acquire()
    assert "serving http://127.0.0.1:8123/" in str(exc.value)
    assert str(tmp_path / "p.sqlite3") in str(exc.value)
    first.release()
    second.acquire()  # free again
    second.release()


@pytest.mark.parametrize(
    ("make", "reason"),
    [
        (lambda p: p.mkdir(), "is a folder"),
        (lambda p: p.write_bytes(b"hello, not a database" * 100), "is not an SQLite file"),
        (lambda p: sqlite3.connect(p).execute("CREATE TABLE t (x)").connection.commit(),
         "belongs to another program"),
    ],
)  # fmt: skip
def test_the_store_refuses_a_bad_file_and_leaves_it_alone(
    tmp_path: Path, make: object, reason: str
) -> None:
    path = tmp_path / "bad.sqlite3"
    make(path)  # type: ignore[operator]
    before = path.read_bytes() if path.is_file() else None
    with pytest.raises(PollStoreError, match=reason) as exc:
        PollStore(path)
    assert str(path) in str(exc.value) and "--lecture-db PATH" in str(exc.value)
    if before is not None:
        assert path.read_bytes() == before


def test_closing_the_store_of_a_lecture_lets_its_file_go(tmp_path: Path) -> None:
    from app.config import AppConfig
    from app.features.lecture.setup import LectureStartError, prepare_lecture

    config = AppConfig(lecture=True, lecture_db=str(tmp_path / "p.sqlite3"))
    first = prepare_lecture(config)
    with pytest.raises(LectureStartError, match="another lecture server"):
        prepare_lecture(config)
    first.store.close()  # what Lecture.stop does
    second = prepare_lecture(config)
    second.store.close()
