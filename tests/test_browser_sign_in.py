"""``--sign-in`` in real Chromium: a student gives a name, the server checks it, the
poll export carries it, and a reload still shows it.

The student is a real browser page; the presenter, who only asks a poll here, is a
raw websocket client with the presenter key.
"""

from __future__ import annotations

import csv
import io
import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from browser_support import REPO_ROOT, dismiss_notifications, wait_ready
from test_lecture_support import LectureClient, lecture_process, presenter_path

TIMEOUT_MS = 90_000


@pytest.fixture(scope="module")
def lecture(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Any, str, Path]]:
    db = tmp_path_factory.mktemp("sign-in") / "polls.sqlite3"
    args = ("--lecture-db", str(db), "--lecture-name", "sign-in test", "--sign-in")
    with lecture_process(*args) as (server, url):
        yield server, url, db


def _field(page: Any, label: str) -> Any:
    row = page.locator("label").filter(has_text=re.compile(rf"^{re.escape(label)}$"))
    return row.first.locator("xpath=ancestor::div[.//input][1]").locator("input").first


def _status(page: Any) -> Any:
    return page.get_by_test_id("sign-in-status")


def _open_student(context: Any, url: str) -> Any:
    page = context.new_page()
    page.set_default_timeout(TIMEOUT_MS)
    page.bring_to_front()
    page.goto(url)
    wait_ready(page, timeout=TIMEOUT_MS / 1000)
    page.get_by_test_id("lecture-status").wait_for(timeout=TIMEOUT_MS)
    dismiss_notifications(page)
    return page


def _sign_in(page: Any, text: str) -> None:
    field = _field(page, "Name or student number")
    field.fill(text)
    field.press("Enter")
    page.wait_for_timeout(300)  # the text box sends its value; then the button
    page.get_by_role("button", name="Sign in", exact=True).click()


def test_a_student_signs_in_and_the_export_carries_the_name(
    browser_context: Any, lecture: tuple[Any, str, Path]
) -> None:
    server, presenter_url, db = lecture
    assert "Sign-in is on" in server.text()
    page = _open_student(browser_context, server.url)
    presenter = LectureClient(server.port, presenter_path(presenter_url))
    try:
        status = _status(page)
        status.wait_for()
        assert status.get_attribute("data-signed-in") == "0"
        assert "Not signed in" in status.inner_text()

        hostile = '<img src=x onerror="document.title=1">'
        _sign_in(page, hostile)
        page.wait_for_function(
            "() => document.querySelector('[data-testid=sign-in-status]')?.dataset.error === '1'"
        )
        assert "letters, digits, spaces" in status.inner_text()
        assert page.locator("[data-testid=sign-in-status] img").count() == 0
        assert status.get_attribute("data-signed-in") == "0"

        _sign_in(page, "  Ann   O'Brien ")
        page.wait_for_function(
            "() => document.querySelector('[data-testid=sign-in-status]')?.dataset.signedIn === '1'"
        )
        assert status.inner_text().strip() == "Your answers are kept as Ann O'Brien."
        assert status.get_attribute("data-error") == "0"
        # typing in the lecture's own field does not detach the student
        assert page.get_by_test_id("lecture-status").get_attribute("data-following") == "1"

        presenter.html_with("lecture-presenter", timeout=120)
        presenter.set_value(presenter.uuid_of("Question text"), "Which term is mgl cos q?")
        presenter.set_value(presenter.uuid_of("Options"), "gravity\nCoriolis")
        presenter.set_value(presenter.uuid_of("Correct answer"), "A")
        presenter.click("Ask the class")
        page.wait_for_function(
            "() => document.querySelector('[data-testid=poll-card]')?.dataset.poll !== 'none'"
        )
        page.get_by_role("button", name="A", exact=True).click()
        page.wait_for_function(
            "() => document.querySelector('[data-testid=poll-card]')?.dataset.answer === 'A'"
        )

        # What a reload restores from: the student id the server stored in the
        # browser (viser prefixes the key) once the lessons tab had identified it.
        page.wait_for_function(
            "() => Object.keys(localStorage).some(k => k.endsWith('rdl-student'))"
        )
        page.reload()
        wait_ready(page, timeout=TIMEOUT_MS / 1000)
        page.wait_for_function(
            "() => document.querySelector('[data-testid=sign-in-status]')?.dataset.signedIn === '1'"
        )
        assert "Ann O'Brien" in _status(page).inner_text()
    finally:
        presenter.close()
        page.close()

    exported = subprocess.run(
        [sys.executable, "-m", "app", "export-polls", "--db", str(db)],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    ).stdout
    rows = list(csv.DictReader(io.StringIO(exported)))
    assert [(r["signed_in_as"], r["answer"], r["is_correct"]) for r in rows] == [
        ("Ann O'Brien", "A", "yes")
    ]
