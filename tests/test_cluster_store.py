"""The Redis poll store keeps the SQLite store's contract, and both export the same CSV.

Every test runs on both stores; the last one plays one script of actions on both
and compares their exports (timestamps aside).
"""

from __future__ import annotations

import csv
import io
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from browser_support import free_port
from cluster_support import PostgresServer, RedisServer, drop_schema, postgres_server, redis_server

from app.cluster.pgstore import PostgresPollStore
from app.cluster.store import RedisPollStore
from app.features.lecture.store import PollOption, PollStore

OPTIONS = (PollOption("A text", "<b>A</b>"), PollOption("=1+1", "B"), PollOption("C", "C"))


@pytest.fixture(scope="module")
def redis() -> Iterator[RedisServer]:
    with redis_server() as server:
        yield server


@pytest.fixture(scope="module")
def postgres() -> Iterator[PostgresServer]:
    with postgres_server() as server:
        yield server


def _redis_store(server: RedisServer) -> RedisPollStore:
    import redis as redis_py

    client = redis_py.Redis.from_url(server.url)
    client.flushdb()
    return RedisPollStore(client)


def _pg_store(server: PostgresServer) -> PostgresPollStore:
    drop_schema(server.url)
    return PostgresPollStore(server.url)


@pytest.fixture(params=["sqlite", "redis", "postgres"])
def store(request: pytest.FixtureRequest, tmp_path: Path, redis: RedisServer) -> Any:
    if request.param == "sqlite":
        s: Any = PollStore(tmp_path / "polls.sqlite3")
    elif request.param == "redis":
        s = _redis_store(redis)
    else:
        s = _pg_store(request.getfixturevalue("postgres"))
    yield s
    s.close()


def _ask(store: Any, lecture: int, source: str = "typed") -> Any:
    return store.create_poll(
        lecture,
        source=source,
        question_text="Which?",
        question_html="<p>Which?</p>",
        options=OPTIONS,
        correct_index=1,
    )


def test_answers_change_until_the_reveal_and_counts_follow(store: Any) -> None:
    lecture = store.lecture("Monday")
    assert store.lecture("Monday") == lecture  # found again, not created twice
    poll = _ask(store, lecture)
    assert store.current_poll(lecture) == poll
    assert store.answer(poll.poll_id, "s1", 0)
    assert store.answer(poll.poll_id, "s2", 2)
    assert store.answer(poll.poll_id, "s1", 1)  # changed
    assert store.answer_of(poll.poll_id, "s1") == 1
    assert store.counts(poll.poll_id, 3) == [0, 1, 1]
    with pytest.raises(ValueError, match="not an option"):
        store.answer(poll.poll_id, "s3", 7)
    revealed = store.set_status(poll.poll_id, "revealed")
    assert revealed.revealed and not revealed.accepting
    assert not store.answer(poll.poll_id, "s1", 2)  # too late
    assert store.answer_of(poll.poll_id, "s1") == 1
    assert store.summary("Monday").polls == 1 and store.summary("Monday").answers == 2
    assert store.summary("nope") is None
    assert store.has_student(lecture, "s2") and not store.has_student(lecture, "s9")


def test_a_new_poll_closes_the_previous_one(store: Any) -> None:
    lecture = store.lecture("Tuesday")
    first = _ask(store, lecture)
    second = _ask(store, lecture, "lesson:01:2")
    assert store.poll(first.poll_id).status == "closed"
    assert store.current_poll(lecture).poll_id == second.poll_id
    store.set_status(second.poll_id, "closed")
    assert store.current_poll(lecture) is None
    assert [p.poll_id for p in store.polls(lecture)] == [first.poll_id, second.poll_id]
    with pytest.raises(ValueError, match="2 to 8 options"):
        store.create_poll(
            lecture,
            source="x",
            question_text="q",
            question_html="q",
            options=OPTIONS[:1],
            correct_index=None,
        )


def test_sign_in_is_kept_and_replaced(store: Any) -> None:
    lecture = store.lecture("Wednesday")
    assert store.signed_in_as(lecture, "s1") is None
    store.sign_in(lecture, "s1", "Ada")
    store.sign_in(lecture, "s1", "Ada L.")
    assert store.signed_in_as(lecture, "s1") == "Ada L."
    assert store.has_student(lecture, "s1")


def test_answers_from_many_threads_are_all_kept(store: Any) -> None:
    lecture = store.lecture("Busy")
    poll = _ask(store, lecture)

    def vote(k: int) -> None:
        for j in range(20):
            assert store.answer(poll.poll_id, f"t{k}-{j}", (k + j) % 3)

    threads = [threading.Thread(target=vote, args=(k,)) for k in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sum(store.counts(poll.poll_id, 3)) == 160


def _rows(text: str) -> list[list[str]]:
    rows = list(csv.reader(io.StringIO(text)))
    at = rows[0].index("answered_at")
    body = sorted([c for i, c in enumerate(r) if i != at] for r in rows[1:])
    return [rows[0], *body]  # the order of answers given in the same millisecond may differ


def test_every_store_exports_the_same_csv(
    tmp_path: Path, redis: RedisServer, postgres: PostgresServer
) -> None:
    exports = []
    for s in (PollStore(tmp_path / "polls.sqlite3"), _redis_store(redis), _pg_store(postgres)):
        one, two = s.lecture("L1"), s.lecture("L2")
        p1 = _ask(s, one)
        s.answer(p1.poll_id, "alice", 1)
        s.answer(p1.poll_id, "bob", 0)
        s.answer(p1.poll_id, "alice", 2)
        s.sign_in(one, "bob", "=HYPERLINK(evil)")
        p2 = _ask(s, two, "lesson:03:4")
        s.answer(p2.poll_id, "carol", 0)
        exports.append((s.export_csv_text(), s.export_csv_text(["L2"])))
        s.close()
    for other in exports[1:]:
        assert _rows(exports[0][0]) == _rows(other[0])
        assert _rows(exports[0][1]) == _rows(other[1])
        assert "'=HYPERLINK(evil)" in other[0]  # defused in every export


def test_two_workers_on_one_postgres_share_the_polls(postgres: PostgresServer) -> None:
    first = _pg_store(postgres)
    second = PostgresPollStore(postgres.url)  # another worker, its own connection
    try:
        assert first.lecture("Shared") == second.lecture("Shared")
        poll = _ask(first, first.lecture("Shared"))
        assert second.current_poll(second.lecture("Shared")) == poll

        def vote(store: PostgresPollStore, k: int) -> None:
            for j in range(30):
                assert store.answer(poll.poll_id, f"w{k}-{j}", j % 3)

        pairs = enumerate((first, second))
        threads = [threading.Thread(target=vote, args=(s, k)) for k, s in pairs]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert first.counts(poll.poll_id, 3) == second.counts(poll.poll_id, 3) == [20, 20, 20]
        second.set_status(poll.poll_id, "closed")
        assert first.answer(poll.poll_id, "late", 0) is False  # closed on the other worker
        assert first.current_poll(poll.lecture_id) is None
    finally:
        first.close()
        second.close()


@pytest.mark.parametrize("engine", ["Redis", "PostgreSQL"])
def test_an_outage_is_said_once_nothing_raises_out_of_a_vote_and_the_store_comes_back(
    engine: str, caplog: pytest.LogCaptureFixture
) -> None:
    from app.features.lecture.store import PollStoreError

    servers = {"Redis": (redis_server, _redis_store), "PostgreSQL": (postgres_server, _pg_store)}
    start_server, make_store = servers[engine]
    with start_server() as server:
        store: Any = make_store(server)  # type: ignore[operator]
        lecture = store.lecture("Outage")
        poll = _ask(store, lecture)
        assert store.answer(poll.poll_id, "s1", 0)
        server.stop()
        with caplog.at_level("WARNING"):
            assert store.answer(poll.poll_id, "s2", 1) is False  # not acknowledged
            assert store.counts(poll.poll_id, 3) == [0, 0, 0]
            assert store.current_poll(lecture) is None
            with pytest.raises(PollStoreError, match=rf"poll store \({engine}\) is not reachable"):
                _ask(store, lecture)
            assert not store.available
            server.restart()
            if engine == "Redis":  # this Redis keeps nothing: the poll is asked again
                poll = _ask(store, store.lecture("Outage"))
            deadline = time.monotonic() + 20
            while not store.answer(poll.poll_id, "s3", 2):  # reconnects
                assert time.monotonic() < deadline, "the store never came back"
                time.sleep(0.2)
        assert store.available
        if engine == "PostgreSQL":  # s1 kept; s2 was never acknowledged
            assert store.counts(poll.poll_id, 3) == [1, 0, 1]
        messages = [r.getMessage() for r in caplog.records]
        assert sum(f"{engine} went away" in m for m in messages) == 1
        assert sum(f"{engine} is back" in m for m in messages) == 1
        store.close()


def test_a_postgres_that_does_not_answer_is_named_with_the_fix() -> None:
    from app.features.lecture.store import PollStoreError

    url = f"postgresql://someone:secret@127.0.0.1:{free_port()}/x"
    with pytest.raises(PollStoreError) as caught:
        PostgresPollStore(url)
    message = str(caught.value)
    assert "--db postgresql://someone@127.0.0.1" in message and "leave out --db" in message
    assert "secret" not in message  # a password never reaches a screen
