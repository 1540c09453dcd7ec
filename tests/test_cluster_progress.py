"""Lesson progress in Redis keeps the SQLite store's contract, across workers and outages.

Every contract test runs on both stores (app.lessons.progress.ProgressStore and
app.cluster.progress.RedisProgressStore). Then: two stores on one Redis (two workers,
or two machines) see each other's writes and never lose a concurrent one; a Redis
that goes away makes reads answer "nothing saved" and writes raise a clear error,
and the store works again when Redis is back.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from cluster_support import PostgresServer, RedisServer, drop_schema, postgres_server, redis_server

from app.cluster.pgstore import PostgresProgressStore
from app.cluster.progress import RedisProgressStore
from app.features.lessons.progress import AnswerRecord, LessonProgress, ProgressStore

SID = "student_0001"
OTHER = "student_0002"


@pytest.fixture(scope="module")
def redis() -> Iterator[RedisServer]:
    with redis_server() as server:
        yield server


@pytest.fixture(scope="module")
def postgres() -> Iterator[PostgresServer]:
    with postgres_server() as server:
        yield server


def _client(server: RedisServer) -> Any:
    import redis as redis_py

    return redis_py.Redis.from_url(server.url, socket_timeout=1.0, socket_connect_timeout=1.0)


@pytest.fixture(params=["sqlite", "redis", "postgres"])
def store(request: pytest.FixtureRequest, tmp_path: Path, redis: RedisServer) -> Any:
    if request.param == "sqlite":
        s: Any = ProgressStore(tmp_path / "progress.sqlite3")
    elif request.param == "redis":
        client = _client(redis)
        client.flushdb()
        s = RedisProgressStore(client)
    else:
        server = request.getfixturevalue("postgres")
        drop_schema(server.url)
        s = PostgresProgressStore(server.url)
    yield s
    s.close()


def test_position_keeps_the_furthest_step_and_the_last_lesson(store: Any) -> None:
    assert store.position(SID, "07_general_form") is None
    assert store.last_lesson(SID) is None and not store.lesson_active(SID)
    assert store.set_position(SID, "07_general_form", 3) == LessonProgress(3, 3)
    assert store.set_position(SID, "07_general_form", 1) == LessonProgress(1, 3)
    assert store.position(SID, "07_general_form") == LessonProgress(1, 3)
    store.set_position(SID, "08_meaning_of_terms", 0)
    assert store.last_lesson(SID) == "08_meaning_of_terms"
    assert store.lesson_active(SID)
    store.set_lesson_active(SID, False)
    assert not store.lesson_active(SID)
    store.set_position(SID, "07_general_form", 2)  # opening a lesson makes it active again
    assert store.lesson_active(SID) and store.last_lesson(SID) == "07_general_form"
    assert store.all_positions(SID) == {
        "07_general_form": LessonProgress(2, 3),
        "08_meaning_of_terms": LessonProgress(0, 0),
    }
    assert store.all_positions(OTHER) == {}  # one student's rows are theirs alone


def test_answers_count_attempts_and_keep_solved_hints_and_reveal(store: Any) -> None:
    empty = AnswerRecord("", "", 0, False, 0, False)
    assert store.answer(SID, "07_general_form", 4) == empty
    store.record_attempt(SID, "07_general_form", 4, "h*sin(θ2)", "wrong")
    store.record_attempt(SID, "07_general_form", 4, "h*(", "invalid")  # not counted
    record = store.record_attempt(SID, "07_general_form", 4, "0", "correct")
    assert record == AnswerRecord("0", "correct", 2, True, 0, False)
    store.record_attempt(SID, "07_general_form", 4, "1", "wrong")
    assert store.answer(SID, "07_general_form", 4).solved  # stays solved
    store.record_hints(SID, "07_general_form", 4, 2)
    assert store.record_hints(SID, "07_general_form", 4, 1).hints_shown == 2  # never falls
    assert store.record_reveal(SID, "07_general_form", 4).revealed
    store.record_attempt(SID, "07_general_form", 6, "ü “quoted” \\ /", "wrong")
    answers = store.answers(SID, "07_general_form")
    assert set(answers) == {4, 6}
    assert answers[4] == AnswerRecord("1", "wrong", 3, True, 2, True)
    assert answers[6].last_answer == "ü “quoted” \\ /"
    assert store.answers(OTHER, "07_general_form") == {}


def test_long_answers_are_cut_and_bad_input_is_refused_by_name(store: Any) -> None:
    record = store.record_attempt(SID, "07_general_form", 1, "x" * 5000, "wrong")
    assert len(record.last_answer) == 1000
    with pytest.raises(ValueError, match="not a valid student id"):
        store.position("../etc", "07_general_form")
    with pytest.raises(ValueError, match="step must be >= 0"):
        store.set_position(SID, "07_general_form", -1)
    with pytest.raises(ValueError, match="unknown status"):
        store.record_attempt(SID, "07_general_form", 1, "x", "maybe")


@pytest.fixture(params=["redis", "postgres"])
def two_workers(request: pytest.FixtureRequest) -> Iterator[tuple[Any, Any]]:
    """Two stores on one shared database, as two workers have (each its own connection)."""
    if request.param == "redis":
        server = request.getfixturevalue("redis")
        _client(server).flushdb()
        pair: tuple[Any, Any] = (
            RedisProgressStore(_client(server)),
            RedisProgressStore(_client(server)),
        )
    else:
        server = request.getfixturevalue("postgres")
        drop_schema(server.url)
        pair = (PostgresProgressStore(server.url), PostgresProgressStore(server.url))
    yield pair
    for store in pair:
        store.close()


def test_two_workers_share_progress_and_concurrent_writes_all_count(
    two_workers: tuple[Any, Any],
) -> None:
    first, second = two_workers
    first.set_position(SID, "09_matrix_form", 5)
    assert second.position(SID, "09_matrix_form") == LessonProgress(5, 5)  # another worker
    second.set_position(SID, "09_matrix_form", 2)
    assert first.position(SID, "09_matrix_form") == LessonProgress(2, 5)

    def attempts(store: Any) -> None:
        for _ in range(50):
            store.record_attempt(SID, "09_matrix_form", 3, "x", "wrong")

    threads = [threading.Thread(target=attempts, args=(s,)) for s in (first, second)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert first.answer(SID, "09_matrix_form", 3).attempts == 100  # none lost


@pytest.mark.parametrize("engine", ["Redis", "PostgreSQL"])
def test_an_outage_reads_nothing_and_refuses_writes_by_name(engine: str) -> None:
    if engine == "Redis":
        context: Any = redis_server()
        make: Any = lambda server: RedisProgressStore(_client(server))  # noqa: E731
    else:
        context, make = postgres_server(), lambda server: PostgresProgressStore(server.url)
    with context as server:
        store = make(server)
        store.set_position(SID, "05_joint_torque", 4)
        server.stop()
        assert store.position(SID, "05_joint_torque") is None  # the lesson still opens
        assert store.answers(SID, "05_joint_torque") == {}
        assert not store.lesson_active(SID)
        with pytest.raises(RuntimeError, match=rf"progress store \({engine}\) is not reachable"):
            store.set_position(SID, "05_joint_torque", 5)
        assert not store.available
        store.close()


@pytest.mark.parametrize("option", ["redis", "db"])
def test_a_server_started_with_redis_or_db_keeps_lesson_progress_there(
    option: str,
    request: pytest.FixtureRequest,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """``--redis`` puts the progress in Redis; ``--db`` (with or without it) in PostgreSQL."""
    from app.config import AppConfig
    from app.server import start

    monkeypatch.setenv("RDL_PROGRESS_DB", str(tmp_path / "unused.sqlite3"))
    if option == "redis":
        redis = request.getfixturevalue("redis")
        config = AppConfig(port=0, verbose=False, redis_url=redis.url)
        kind: type = RedisProgressStore
        other: Any = RedisProgressStore(_client(redis))  # a worker on another machine
    else:
        postgres = request.getfixturevalue("postgres")
        drop_schema(postgres.url)
        config = AppConfig(port=0, verbose=False, db_url=postgres.url)
        kind = PostgresProgressStore
        other = PostgresProgressStore(postgres.url)
    app = start(config)
    try:
        assert app.wait_ready(120)
        app.lessons_loader.join(120)
        store = app.lessons.store
        assert isinstance(store, kind)
        store.set_position(SID, "06_example_two_link", 2)
        assert other.position(SID, "06_example_two_link") == LessonProgress(2, 2)
    finally:
        app.stop()
        other.close()
    assert not (tmp_path / "unused.sqlite3").exists()
