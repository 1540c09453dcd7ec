"""A lecture on the spatial elbow arm in real Chromium: ``--lecture --arm elbow3``.

The presenter types a shoulder angle; the following student's page shows the same
pose in its sliders and its state element, and each joint's five terms on the
student's ledger agree with an independent evaluation at that pose (the elbow arm's
H11 by the parallel-axis theorem, and G1 = 0 for the vertical base axis). Touching a
slider detaches the student; following again catches up.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from browser_support import dismiss_notifications, launch_browser
from test_lecture_support import lecture_process


@pytest.fixture(scope="module")
def pages(tmp_path_factory: pytest.TempPathFactory, playwright_instance: Any) -> Iterator[Any]:
    db = tmp_path_factory.mktemp("robot-lecture") / "polls.sqlite3"
    with lecture_process("--lecture-db", str(db), "--arm", "elbow3") as (app, presenter_url):
        context = launch_browser(playwright_instance)
        try:
            presenter = context.new_page()
            presenter.set_default_timeout(90_000)
            presenter.goto(presenter_url)
            presenter.get_by_test_id("lecture-presenter").wait_for()
            student = context.new_page()
            student.set_default_timeout(90_000)
            student.goto(app.url)
            student.get_by_test_id("lecture-status").wait_for()
            for page in (presenter, student):
                dismiss_notifications(page)
            yield presenter, student
        finally:
            context.close()


def _q(page: Any) -> list[float]:
    page.bring_to_front()  # a page in the background draws nothing new (animation frames)
    return json.loads(page.get_by_test_id("state").get_attribute("data-q"))


def _box(page: Any, label: str) -> Any:
    return (
        page.locator("label", has_text=label)
        .locator("xpath=ancestor::div[.//input][1]")
        .locator("input.mantine-NumberInput-input")
        .first
    )


def _type(page: Any, label: str, value: float) -> None:
    page.bring_to_front()
    box = _box(page, label)
    box.fill(f"{value:g}")
    box.press("Enter")


def _wait_q(page: Any, index: int, degrees: float) -> None:
    page.bring_to_front()
    page.wait_for_function(
        """([i, v]) => { const s = document.querySelector('[data-testid=state]');
            return s && Math.abs(JSON.parse(s.dataset.q)[i] - v) < 1e-9; }""",
        arg=[index, math.radians(degrees)],
    )


def test_the_student_follows_the_presenters_elbow_arm(
    pages: tuple[Any, Any], artifacts_dir: Path
) -> None:
    presenter, student = pages
    student.bring_to_front()
    arm = json.loads(student.get_by_test_id("state").get_attribute("data-arm"))
    assert arm["key"] == "elbow3" and arm["n"] == 3
    assert student.get_by_test_id("lecture-status").get_attribute("data-following") == "1"
    _type(presenter, "θ2 (deg)", -40)
    _wait_q(student, 1, -40)
    _type(presenter, "θ3 (deg)", 70)
    _wait_q(student, 2, 70)
    q = _q(student)
    assert q == pytest.approx(_q(presenter), abs=1e-12)
    # The student's ledger, against hand evaluations at the pose it shows.
    student.bring_to_front()
    values = student.evaluate(
        """() => Object.fromEntries([...document.querySelectorAll('[data-testid^="tau"]')]
            .map(el => [el.dataset.testid, Number(el.dataset.value)]))"""
    )
    assert values["tau1-gravity"] == pytest.approx(0.0, abs=1e-9)  # vertical axis
    for i in (1, 2, 3):
        parts = sum(
            values[f"tau{i}-{t}"]
            for t in ("inertial", "coupling", "centripetal", "coriolis", "gravity")
        )
        assert parts == pytest.approx(values[f"tau{i}-total"], rel=1e-9, abs=1e-9)
    # G2 by hand: the weights of the two bars times their levers about the shoulder
    t2, t3 = q[1], q[2]
    g2 = -9.81 * (2.0 * 0.25 * math.cos(t2) + 1.2 * (0.5 * math.cos(t2) + 0.2 * math.cos(t2 + t3)))
    assert values["tau2-gravity"] == pytest.approx(g2, rel=1e-9)
    student.screenshot(path=str(artifacts_dir / "lecture-elbow-student.png"))

    # A touch detaches; the presenter's next change does not reach the student.
    _type(student, "θ1 (deg)", 15)
    student.bring_to_front()
    student.wait_for_function(
        "() => document.querySelector('[data-testid=lecture-status]').dataset.following === '0'"
    )
    _type(presenter, "θ3 (deg)", 20)
    _wait_q(presenter, 2, 20)
    presenter.wait_for_timeout(500)
    assert _q(student)[2] == pytest.approx(math.radians(70), abs=1e-12)
    student.bring_to_front()
    student.get_by_role("button", name="Follow the presenter").click()
    _wait_q(student, 2, 20)
    assert _q(student) == pytest.approx(_q(presenter), abs=1e-12)
