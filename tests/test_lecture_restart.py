"""A poll's round trip on the real server, and a restart with the same poll file.

The server is ``python -m app --lecture`` (all features); the presenter and the
students are raw websocket clients that keep a local storage of their own, as
browsers do, so the restarted server recognises the same students.
"""

from __future__ import annotations

import csv
import html
import io
import re
import subprocess
import sys
from pathlib import Path

from browser_support import REPO_ROOT
from test_lecture_support import (
    LectureClient,
    attribute,
    lecture_process,
    presenter_path,
    wait_until,
)

QUESTION = 'Which term keeps an arm at rest from falling? <b onmouseover="x()">bold?</b>'
OPTIONS = "gravity\ninertial <script>alert(1)</script>\nCoriolis"


def counts(presenter: LectureClient) -> list[int]:
    content = presenter.html_with("poll-status")
    found = dict(re.findall(r'data-testid="poll-count-(\d)" data-count="(\d+)"', content))
    return [int(found[k]) for k in sorted(found)]


def card(client: LectureClient) -> str:
    return client.html_with("poll-card")


def test_a_poll_round_trip_survives_a_restart(tmp_path: Path) -> None:
    db = tmp_path / "polls.sqlite3"
    args = ("--lecture-db", str(db), "--lecture-name", "restart test")
    ann_storage: dict[str, str] = {}
    bob_storage: dict[str, str] = {}

    with lecture_process(*args) as (server, url):
        presenter = LectureClient(server.port, presenter_path(url))
        ann = LectureClient(server.port, "/", storage=ann_storage)
        bob = LectureClient(server.port, "/", storage=bob_storage)
        try:
            presenter.html_with("lecture-presenter", timeout=120)
            for student in (ann, bob):
                student.html_with("lecture-status", timeout=120)
            presenter.set_value(presenter.uuid_of("Question text"), QUESTION)
            presenter.set_value(presenter.uuid_of("Options"), OPTIONS)
            presenter.set_value(presenter.uuid_of("Correct answer"), "A")
            presenter.click("Ask the class")
            status = presenter.wait_html("poll-status", lambda c: 'data-status="open"' in c)
            poll_id = attribute(status, "data-poll")

            for student in (ann, bob):
                shown = student.wait_html("poll-card", lambda c, p=poll_id: f'data-poll="{p}"' in c)
                assert html.escape(QUESTION) in shown and "<b " not in shown
                assert "<script>" not in shown and html.escape("<script>") in shown
            answer = ann.uuid_of("Answer")
            ann.set_value(answer, "B")
            bob.set_value(bob.uuid_of("Answer"), "C")
            bob.set_value(bob.uuid_of("Answer"), "A")  # changed before the reveal
            wait_until(lambda: counts(presenter) == [1, 1, 0], 30, "live histogram")
            assert attribute(card(ann), "data-answer") == "B"
            wait_until(lambda: attribute(card(bob), "data-answer") == "A", 30, "bob's card")
            assert "<script>" not in presenter.html_with("poll-status")

            presenter.click("Reveal the answer")
            ann.wait_html("poll-card", lambda c: 'data-revealed="1"' in c)
            assert "Not this time." in card(ann)
            bob.wait_html("poll-card", lambda c: "Right!" in c)
            ann.set_value(answer, "A")  # too late: answers are frozen at the reveal
            presenter.wait_html("poll-status", lambda c: 'data-status="revealed"' in c)
            wait_until(lambda: counts(presenter) == [1, 1, 0], 5)
            assert ann_storage.get("rdl-student") and bob_storage.get("rdl-student")
        finally:
            for client in (presenter, ann, bob):
                client.close()

    with lecture_process(*args) as (server, url):
        presenter = LectureClient(server.port, presenter_path(url))
        ann = LectureClient(server.port, "/", storage=ann_storage)
        try:
            status = presenter.wait_html(
                "poll-status", lambda c: 'data-status="revealed"' in c, timeout=120
            )
            assert attribute(status, "data-poll") == poll_id
            assert counts(presenter) == [1, 1, 0]
            shown = ann.wait_html("poll-card", lambda c: 'data-answer="B"' in c, timeout=120)
            assert 'data-revealed="1"' in shown and "Not this time." in shown
        finally:
            presenter.close()
            ann.close()

    exported = subprocess.run(
        [sys.executable, "-m", "app", "export-polls", "--db", str(db)],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    ).stdout
    rows = list(csv.DictReader(io.StringIO(exported)))
    assert sorted((r["answer"], r["is_correct"]) for r in rows) == [("A", "yes"), ("B", "no")]
    assert {r["lecture"] for r in rows} == {"restart test"}
    assert {r["student"] for r in rows} == {ann_storage["rdl-student"], bob_storage["rdl-student"]}
