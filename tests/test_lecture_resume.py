"""Which lecture a start opens: never an earlier one silently.

- no name: today's date, or "DATE (2)" when today's lecture already has polls (the
  notice says how to resume it);
- ``--lecture-name NAME`` of an existing lecture: resumed, and the notice says so
  with its polls and answers;
- ``--new-lecture``: always a new lecture, numbered when the name is taken.
"""

from __future__ import annotations

import csv
import io
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from browser_support import REPO_ROOT
from test_lecture_support import lecture_process

from app.config import AppConfig
from app.features.lecture.setup import PreparedLecture, prepare_lecture
from app.features.lecture.store import PollOption, PollStore, default_lecture_name


def _fill(db: Path, name: str, polls: int, answers: int) -> None:
    store = PollStore(db)
    lecture = store.lecture(name)
    options = (PollOption("a", "a"), PollOption("b", "b"))
    for i in range(polls):
        poll = store.create_poll(
            lecture,
            source="typed",
            question_text=f"q{i}",
            question_html="q",
            options=options,
            correct_index=0,
        )
        for j in range(answers if i == 0 else 0):
            store.answer(poll.poll_id, f"student-{name}-{j}", 0)
    store.close()


@pytest.fixture
def opened() -> Iterator[list[PreparedLecture]]:
    """Prepared lectures to close after the test (each holds the file's lock)."""
    held: list[PreparedLecture] = []
    yield held
    for prepared in held:
        prepared.store.close()
        prepared.lock.release()


def _prepare(held: list[PreparedLecture], db: Path, **options: object) -> PreparedLecture:
    prepared = prepare_lecture(AppConfig(lecture=True, lecture_db=str(db), **options))  # type: ignore[arg-type]
    held.append(prepared)
    return prepared


def _close(held: list[PreparedLecture]) -> None:
    prepared = held.pop()
    prepared.store.close()
    prepared.lock.release()


def test_a_new_file_starts_todays_lecture(tmp_path: Path, opened: list[PreparedLecture]) -> None:
    prepared = _prepare(opened, tmp_path / "p.sqlite3")
    today = default_lecture_name()
    assert (prepared.name, prepared.resumed, prepared.earlier) == (today, None, None)
    assert prepared.notice().startswith(f"New lecture “{today}”: polls are saved in ")


def test_todays_lecture_with_polls_is_not_resumed_silently(
    tmp_path: Path, opened: list[PreparedLecture]
) -> None:
    db = tmp_path / "p.sqlite3"
    today = default_lecture_name()
    _fill(db, today, polls=3, answers=2)
    prepared = _prepare(opened, db)
    assert prepared.name == f"{today} (2)" and prepared.resumed is None
    notice = prepared.notice()
    assert notice.startswith(f"New lecture “{today} (2)”")
    assert f"An earlier lecture “{today}” (3 polls, 2 answers) is in that file" in notice
    assert f'start with --lecture-name "{today}"' in notice
    lecture_id = prepared.store.lecture(prepared.name)
    assert prepared.store.polls(lecture_id) == []
    _close(opened)
    # A second default start the same day: "(2)" has no polls yet, so it is used again.
    again = _prepare(opened, db)
    assert again.name == f"{today} (2)" and again.resumed is None


def test_an_empty_lecture_of_the_default_name_is_simply_used(
    tmp_path: Path, opened: list[PreparedLecture]
) -> None:
    db = tmp_path / "p.sqlite3"
    today = default_lecture_name()
    _fill(db, today, polls=0, answers=0)
    prepared = _prepare(opened, db)
    assert (prepared.name, prepared.resumed, prepared.earlier) == (today, None, None)


def test_a_named_lecture_is_resumed_and_says_so(
    tmp_path: Path, opened: list[PreparedLecture]
) -> None:
    db = tmp_path / "p.sqlite3"
    _fill(db, "Week 3", polls=1, answers=1)
    prepared = _prepare(opened, db, lecture_name="Week 3")
    assert prepared.name == "Week 3" and prepared.resumed is not None
    assert (prepared.resumed.polls, prepared.resumed.answers) == (1, 1)
    assert prepared.notice().startswith(
        "Resuming lecture “Week 3” (1 poll, 1 answer): polls are saved in "
    )
    assert "--new-lecture" in prepared.notice()


def test_new_lecture_numbers_a_taken_name(tmp_path: Path, opened: list[PreparedLecture]) -> None:
    db = tmp_path / "p.sqlite3"
    _fill(db, "Week 3", polls=2, answers=5)
    first = _prepare(opened, db, lecture_name="Week 3", lecture_new=True)
    assert (first.name, first.resumed, first.earlier) == ("Week 3 (2)", None, None)
    first.store.lecture(first.name)  # created on start, as the lecture does
    _close(opened)
    second = _prepare(opened, db, lecture_name="Week 3", lecture_new=True)
    assert second.name == "Week 3 (2)"  # it has no polls yet: nothing to mix up
    _fill(db, "Week 3 (2)", polls=1, answers=0)
    _close(opened)
    third = _prepare(opened, db, lecture_name="Week 3", lecture_new=True)
    assert third.name == "Week 3 (3)"
    _close(opened)
    fresh = _prepare(opened, db, lecture_name="Week 9", lecture_new=True)
    assert fresh.name == "Week 9"  # a free name is used as it is


def test_the_real_command_says_which_lecture_it_started(tmp_path: Path) -> None:
    db = tmp_path / "polls.sqlite3"
    today = default_lecture_name()
    _fill(db, today, polls=2, answers=3)
    with lecture_process("--lecture-db", str(db)) as (app, _url):
        text = app.text()
    assert f"New lecture “{today} (2)”: polls are saved in {db}" in text
    assert f"An earlier lecture “{today}” (2 polls, 3 answers)" in text
    with lecture_process("--lecture-db", str(db), "--lecture-name", today) as (app, _url):
        text = app.text()
    assert f"Resuming lecture “{today}” (2 polls, 3 answers): polls are saved in {db}" in text
    with lecture_process("--lecture-db", str(db), "--new-lecture") as (app, _url):
        text = app.text()
    assert f"New lecture “{today} (2)”" in text  # "(2)" was never used: still empty
    exported = subprocess.run(
        [sys.executable, "-m", "app", "export-polls", "--db", str(db)],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    ).stdout
    rows = list(csv.DictReader(io.StringIO(exported)))
    assert {r["lecture"] for r in rows} == {today} and len(rows) == 3
