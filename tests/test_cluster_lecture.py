"""Lecture mode with two workers behind nginx: one presenter, students on both,
a poll, and one worker killed in the middle of it (all on 127.0.0.1)."""

from __future__ import annotations

import contextlib
import math
import os
import re
import signal
import time
import uuid
from typing import Any

import pytest
from browser_support import start_app, stop_process
from cluster_support import (
    established_to,
    listening_port,
    postgres_server,
    redis_server,
    worker_pids,
)
from test_lecture_support import (
    PRESENTER_LINE,
    LectureClient,
    ask_poll,
    attribute,
    state_in,
    wait_until,
)

DEG = math.pi / 180.0


def _counts(presenter: LectureClient) -> list[int]:
    content = presenter.html_with("poll-status")
    found = dict(re.findall(r'data-testid="poll-count-(\d)" data-count="(\d+)"', content))
    return [int(found.get(str(i), 0)) for i in range(3)]


def _banner(presenter: LectureClient) -> tuple[int, int]:
    """(students, following) on the presenter's banner."""
    content = presenter.html_with("lecture-presenter")
    return int(attribute(content, "data-students")), int(attribute(content, "data-following-count"))


@pytest.mark.parametrize("polls_in", ["redis", "postgres"])
def test_a_presenter_drives_students_on_both_workers_through_a_worker_kill(
    polls_in: str,
) -> None:
    """With ``--db``, the polls and answers are in PostgreSQL (read back at the end)."""
    with contextlib.ExitStack() as stack:
        redis = stack.enter_context(redis_server())
        db = ("--db", stack.enter_context(postgres_server()).url) if polls_in == "postgres" else ()
        app = stack.enter_context(
            start_app("--workers", "2", "--redis", redis.url, *db, "--lecture", timeout=240)
        )
        _drive_through_a_kill(app, db[1] if db else None)


def _drive_through_a_kill(app: Any, db_url: str | None) -> None:
    wait_until(lambda: PRESENTER_LINE.search(app.text()) is not None, 60, "presenter link")
    match = PRESENTER_LINE.search(app.text())
    assert match is not None
    assert app.text().count(match.group(1)) == 1  # the key is printed once
    path = match.group(1).split(str(app.port), 1)[1]
    wait_until(lambda: len(worker_pids()) == 2, 60, "two workers")
    pids = worker_pids()
    ports = {i: listening_port(pid) for i, pid in pids.items()}

    def placed(make: object, test_id: str = "lecture-status") -> tuple[LectureClient, int]:
        before = {i: established_to(p) for i, p in ports.items()}  # type: ignore[arg-type]
        client = make()  # type: ignore[operator]
        client.html_with(test_id, timeout=120)
        gained = [i for i, p in ports.items() if established_to(p) > before[i]]  # type: ignore[arg-type]
        assert len(gained) == 1
        return client, gained[0]

    # The cookie the link sets makes it the presenter on whichever worker it lands.
    presenter, home = placed(lambda: LectureClient(app.port, path), "lecture-presenter")
    students = [
        placed(lambda: LectureClient(app.port, "/", storage={"rdl-student": uuid.uuid4().hex}))
        for _ in range(5)
    ]
    assert {w for _, w in students} == {0, 1}, [w for _, w in students]

    # The banner counts the class on both workers (each posts its counts to Redis).
    wait_until(lambda: _banner(presenter)[0] == 5, 30, "5 students over both workers")
    # A second presenter window on the other worker: both windows say there are 2.
    second, extra = None, []  # least_conn: each window left open on home tips it
    for _ in range(4):
        window, where = placed(lambda: LectureClient(app.port, path), "lecture-presenter")
        if where != home:
            second = window
            break
        extra.append(window)
    assert second is not None, "no presenter window landed on the other worker"
    for window in extra:
        window.close()
    for window in (presenter, second):
        window.wait_html("presenters", lambda c: 'data-count="2"' in c, timeout=30)
    second.close()
    wait_until(lambda: _banner(presenter)[0] == 5, 30, "the second presenter is no student")

    # The presenter's moves reach the followers of both workers.
    presenter.set_value(presenter.uuid_for_label("θ1 ("), 70.0)
    for client, _ in students:
        wait_until(lambda c=client: abs(state_in(c)["q"][0] - 70 * DEG) < 1e-9, 30, "θ1")

    # A poll asked on the presenter's worker reaches everybody; answers come back.
    poll = ask_poll(presenter, "Which way does G1 point?", "Up\nDown\nNowhere", "A")
    for client, _ in students:
        client.wait_html("poll-card", lambda c, p=poll: f'data-poll="{p}"' in c, timeout=30)
    letters = ["A", "B", "B", "C", "A"]
    for (client, _), letter in zip(students, letters, strict=True):
        client.set_value(client.uuid_of("Answer"), letter)
    for (client, _), letter in zip(students, letters, strict=True):
        client.wait_html("poll-card", lambda c, x=letter: f'data-answer="{x}"' in c)  # acked
    wait_until(lambda: _counts(presenter) == [2, 2, 1], 30, "histogram from both workers")

    # kill -9 a worker that holds students but not the presenter.
    victim = next(w for _, w in students if w != home)
    gone = [(c, w) for c, w in students if w == victim]
    kept = [(c, w) for c, w in students if w != victim]
    os.kill(pids[victim], signal.SIGKILL)
    killed_at = time.monotonic()
    back = []
    for client, _ in gone:
        client.close()
        back.append(LectureClient(app.port, "/", storage=dict(client.storage)))
    for (old, _), new in zip(gone, back, strict=True):
        mine = letters[students.index((old, victim))]
        new.wait_html("poll-card", lambda c, x=mine: f'data-answer="{x}"' in c, timeout=30)
        wait_until(lambda n=new: abs(state_in(n)["q"][0] - 70 * DEG) < 1e-9, 30, "state")
    assert time.monotonic() - killed_at < 5.0  # back, with their answers, within 5 s
    assert _counts(presenter) == [2, 2, 1]  # no acknowledged answer was lost
    # the dead worker drops out of the class's count; its students count again
    wait_until(lambda: _banner(presenter)[0] == 5, 30, "5 students after the kill")

    # The presenter keeps driving everybody.
    presenter.set_value(presenter.uuid_for_label("θ1 ("), -20.0)
    for client in [c for c, _ in kept] + back:
        wait_until(lambda c=client: abs(state_in(c)["q"][0] + 20 * DEG) < 1e-9, 30, "θ1")
    presenter.click("Reveal the answer")
    for client in back:
        client.wait_html("poll-card", lambda c: 'data-revealed="1"' in c, timeout=30)
    for client in [presenter, *back, *(c for c, _ in kept)]:
        client.close()
    assert stop_process(app.proc) == 0
    if db_url is not None:  # every acknowledged answer is in the database itself
        from app.cluster.pgstore import PostgresPollStore

        store = PostgresPollStore(db_url)
        assert store.counts(int(poll), 3) == [2, 2, 1]
        assert store.poll(int(poll)).status == "revealed"  # type: ignore[union-attr]
        store.close()
