"""``--db postgresql://...``: a server that keeps polls, answers and lesson progress in
PostgreSQL, and the command line around it (a private PostgreSQL on 127.0.0.1).

The stores' contract on PostgreSQL is tested beside SQLite and Redis in
tests/test_cluster_store.py and tests/test_cluster_progress.py (with a server whose
lesson progress goes to the database); two workers on one
database, with a worker killed during a poll, in tests/test_cluster_lecture.py.
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from cluster_support import PostgresServer, drop_schema, postgres_server

from app.cluster.pgstore import PostgresPollStore, shown_url
from app.config import AppConfig
from app.features.lecture.setup import PreparedLecture, prepare_lecture
from app.features.lecture.store import PollOption, default_lecture_name

SID = "pg-student-0001"


@pytest.fixture(scope="module")
def postgres() -> Iterator[PostgresServer]:
    with postgres_server() as server:
        yield server


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "app", *args], capture_output=True, text=True, timeout=120
    )


def test_a_lecture_with_db_keeps_its_polls_in_postgres_and_resumes_them(
    postgres: PostgresServer,
) -> None:
    drop_schema(postgres.url)
    first = prepare_lecture(AppConfig(lecture=True, db_url=postgres.url))
    held: list[PreparedLecture] = [first]
    try:
        assert isinstance(first.store, PostgresPollStore)
        today = default_lecture_name()
        assert first.notice() == (
            f"New lecture “{today}”: polls are saved in PostgreSQL "
            f"postgresql://postgres@127.0.0.1:{postgres.port}/postgres"
        )
        lecture = first.store.lecture(first.name)
        poll = first.store.create_poll(
            lecture,
            source="typed",
            question_text="Which?",
            question_html="Which?",
            options=(PollOption("A", "A"), PollOption("B", "B")),
            correct_index=0,
        )
        assert first.store.answer(poll.poll_id, "s1", 1)
        # Another server on the same database, asking for the lecture by name, resumes it.
        again = prepare_lecture(AppConfig(lecture=True, db_url=postgres.url, lecture_name=today))
        held.append(again)
        assert again.resumed is not None and (again.resumed.polls, again.resumed.answers) == (1, 1)
        assert again.store.current_poll(again.store.lecture(today)) == poll
    finally:
        for prepared in held:
            prepared.store.close()
            prepared.lock.release()


def test_the_poll_export_reads_the_database(postgres: PostgresServer, tmp_path: Path) -> None:
    drop_schema(postgres.url)
    store = PostgresPollStore(postgres.url)
    poll = store.create_poll(
        store.lecture("Week 9"),
        source="typed",
        question_text="Sign of G1?",
        question_html="Sign of G1?",
        options=(PollOption("up", "up"), PollOption("down", "down")),
        correct_index=0,
    )
    store.answer(poll.poll_id, "s7", 0)
    store.close()
    out = tmp_path / "answers.csv"
    done = _cli("export-polls", "--db", postgres.url, "--lecture", "Week 9", "-o", str(out))
    assert done.returncode == 0, done.stderr
    assert "wrote 1 answers" in done.stderr
    rows = out.read_text().splitlines()
    assert rows[1].startswith("Week 9,") and ",s7,,A,up,A,yes," in rows[1]
    missing = _cli("export-polls", "--db", postgres.url, "--lecture", "Week 10")
    assert missing.returncode == 1 and "no lecture called 'Week 10'" in missing.stderr


def test_the_command_line_names_a_bad_db_and_a_database_that_does_not_answer(
    tmp_path: Path,
) -> None:
    bad = _cli("--db", "mysql://somewhere/x")
    assert bad.returncode == 2 and "--db must be a PostgreSQL URL" in bad.stderr
    both = _cli("--lecture", "--db", "postgresql://a@127.0.0.1/x", "--lecture-db", "x.sqlite3")
    assert both.returncode == 2 and "--db and --lecture-db" in both.stderr
    # a lecture that cannot reach its database does not start (nothing listens)
    away = _cli("--lecture", "--port", "0", "--db", "postgresql://rdl:pw@127.0.0.1:9/rdl")
    assert away.returncode == 1
    assert "lecture mode cannot start: --db postgresql://rdl@127.0.0.1:9/rdl" in away.stderr
    assert "pw" not in away.stderr.replace("postgresql", "")  # no password on a screen
    assert shown_url("postgresql://u:p@h:1/d") == "postgresql://u@h:1/d"
