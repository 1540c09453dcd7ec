"""Lesson steps on other arms, in real Chromium: lesson 7's three-link steps open the
planar3 arm live, lesson 11 opens the spatial elbow arm, and the way back leads to
the lecture arm's house at the right step.

Expected answers are worked out here by hand from each arm's specification (the
closed-form coefficients of a planar three-bar chain; the elbow arm's inertia about
the vertical by the parallel-axis theorem), never read from the app.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from browser_support import AppProcess, dismiss_notifications, start_app_with_progress

# planar3 as specified (lessons/07_general_form.toml and app/robots/build.py say so)
M3, LC3, L1, L2 = 1.0, 0.2, 0.8, 0.6


@pytest.fixture(scope="module")
def lesson_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[AppProcess]:
    db = tmp_path_factory.mktemp("progress") / "progress.sqlite3"
    with start_app_with_progress(db, "--lesson", "general_form") as app:
        yield app


def _state(page: Any) -> dict[str, Any]:
    el = page.get_by_test_id("state")
    return {
        "q": json.loads(el.get_attribute("data-q")),
        "qd": json.loads(el.get_attribute("data-qd")),
        "arm": json.loads(el.get_attribute("data-arm") or "{}"),
        "hidden": el.get_attribute("data-hidden") or "",
    }


def _wait_step(page: Any, step: int, arm: str | None) -> dict[str, Any]:
    """Wait until the lesson panel shows ``step`` (1-based) on ``arm`` (None: the
    lecture arm's house, whose state element has no ``data-hidden``)."""
    page.wait_for_function(
        """([step, arm]) => {
            const s = document.querySelector('[data-testid=lesson-step]');
            const st = document.querySelector('[data-testid=state]');
            if (!s || !st || Number(s.dataset.step) !== step) return false;
            const key = JSON.parse(st.dataset.arm || '{}').key || 'lecture2';
            return key === (arm || 'lecture2');
        }""",
        arg=[step, arm],
        timeout=90_000,
    )
    dismiss_notifications(page)
    return _state(page)


def _nav(page: Any, label: str) -> None:
    page.wait_for_timeout(1200)  # the server allows one arm switch a second per browser
    page.get_by_role("button", name=label).first.click()


def _answer(page: Any, text: str) -> tuple[str, str]:
    page.evaluate(
        "() => { const f = document.querySelector('[data-testid=exercise-feedback]');"
        " if (f) f.dataset.status = 'stale'; }"
    )
    box = page.locator("label", has_text="Your answer").locator("xpath=../../..").locator("input")
    box.fill(text)
    page.get_by_role("button", name="Check").click()
    page.wait_for_function(
        "() => { const f = document.querySelector('[data-testid=exercise-feedback]');"
        " return f && ['correct', 'wrong', 'invalid'].includes(f.dataset.status); }"
    )
    feedback = page.get_by_test_id("exercise-feedback")
    return feedback.get_attribute("data-status"), feedback.inner_text()


def _ledger_hidden(page: Any) -> dict[str, bool]:
    return page.evaluate(
        """() => Object.fromEntries([...document.querySelectorAll('[data-testid^="tau"]')]
            .filter(el => /^tau\\d-/.test(el.dataset.testid))
            .map(el => [el.dataset.testid, el.dataset.hidden === '1']))"""
    )


def _elbow_h11(t2: float, t3: float) -> float:
    """The elbow arm's inertia about the vertical (see tests/test_lessons_files.py)."""
    total = 3.0 * 0.06**2 * (2 + math.cos(2 * math.pi / 16)) / 6  # the 16-sided turret
    for mass, length, side, angle, start in (
        (2.0, 0.5, 0.06, t2, 0.0),
        (1.2, 0.4, 0.05, t2 + t3, 0.5 * math.cos(t2)),
    ):
        own = mass * (2 * side**2) / 12 * math.sin(angle) ** 2
        own += mass * (length**2 + side**2) / 12 * math.cos(angle) ** 2
        reach = start + 0.5 * length * math.cos(angle)
        total += own + mass * (reach**2 + 0.09**2)
    return total


def test_three_link_steps_open_planar3_live_and_lead_back(
    lesson_server: AppProcess, browser_context: Any, artifacts_dir: Path
) -> None:
    page = browser_context.new_page()
    page.set_default_timeout(90_000)
    page.goto(lesson_server.url)
    _wait_step(page, 1, None)
    for step in range(2, 6):
        page.get_by_role("button", name="Next ▶").first.click()
        _wait_step(page, step, None)

    # Step 6 names arm = "planar3": the page becomes the robot room, at the step's pose.
    _nav(page, "Next ▶")
    state = _wait_step(page, 6, "planar3")
    assert state["arm"]["n"] == 3
    assert state["q"] == pytest.approx([math.radians(v) for v in (30, 60, 40)], abs=1e-12)
    assert "three-link arm" in page.get_by_test_id("lesson-text").inner_text()
    assert not any(_ledger_hidden(page).values())  # no exercise: every number shows
    page.screenshot(path=str(artifacts_dir / "lesson7-planar3.png"))

    # Step 7 asks for the coefficient of q2' q3' in tau1: the velocity terms are hidden.
    page.get_by_role("button", name="Next ▶").first.click()
    state = _wait_step(page, 7, "planar3")
    assert state["hidden"] == "christoffel"
    hidden = _ledger_hidden(page)
    assert hidden["tau1-coriolis"] and hidden["tau3-centripetal"] and hidden["tau1-total"]
    assert not hidden["tau1-inertial"] and not hidden["tau2-gravity"]
    assert page.get_by_test_id("christoffel").count() == 0
    _t1, t2, t3 = state["q"]
    expected = -2 * M3 * LC3 * (L1 * math.sin(t2 + t3) + L2 * math.sin(t3))
    givens = page.get_by_test_id("exercise-givens").inner_text()
    assert f"{round(math.degrees(t3))}" in givens
    status, text = _answer(page, f"{expected / 2:.5f}")
    assert status == "wrong" and "h" in text and "123" in text  # the h123 slip, named
    status, text = _answer(page, f"{expected:.5f}")
    assert status == "correct", text
    page.wait_for_function(
        "() => document.querySelector('[data-testid=state]').dataset.hidden === ''"
    )
    assert not any(_ledger_hidden(page).values())
    assert page.get_by_test_id("exercise-solution").count() == 1

    # Back twice: step 5 is on the lecture arm, in the 2-link house.
    page.get_by_role("button", name="◀ Previous").first.click()
    _wait_step(page, 6, "planar3")
    _nav(page, "◀ Previous")
    state = _wait_step(page, 5, None)
    assert len(state["q"]) == 2
    assert page.get_by_test_id("lesson-panel").get_attribute("data-lesson") == "07_general_form"

    # Forward again: the answer to step 7 was kept.
    _nav(page, "Next ▶")
    _wait_step(page, 6, "planar3")
    page.get_by_role("button", name="Next ▶").first.click()
    state = _wait_step(page, 7, "planar3")
    assert state["hidden"] == ""
    page.get_by_test_id("exercise-feedback").wait_for()
    assert page.get_by_test_id("exercise-feedback").get_attribute("data-status") == "correct"
    page.close()


def test_the_elbow_lesson_checks_h11_by_the_parallel_axis_theorem(
    lesson_server: AppProcess, browser_context: Any, artifacts_dir: Path
) -> None:
    page = browser_context.new_page()
    page.set_default_timeout(90_000)
    page.goto(lesson_server.url)
    page.get_by_role("tab", name="Lessons").click()
    page.get_by_role("button", name="11. From the plane to space").click()
    state = _wait_step(page, 1, "elbow3")
    assert state["arm"]["key"] == "elbow3"
    page.get_by_role("button", name="Next ▶").first.click()
    _wait_step(page, 2, "elbow3")
    page.get_by_role("button", name="Next ▶").first.click()
    state = _wait_step(page, 3, "elbow3")
    assert state["hidden"] == "all"
    assert all(_ledger_hidden(page).values())
    _t1, t2, t3 = state["q"]
    expected = _elbow_h11(t2, t3)
    status, text = _answer(page, "0.001")
    assert status == "wrong"
    status, text = _answer(page, f"{expected:.5f}")
    assert status == "correct", text
    page.screenshot(path=str(artifacts_dir / "lesson11-elbow.png"))

    # The Christoffel step hides the velocity products and h_ijk, but shows H.
    page.get_by_role("button", name="Next ▶").first.click()
    state = _wait_step(page, 4, "elbow3")
    assert state["hidden"] == "christoffel"
    page.get_by_role("tab", name="Matrices").click()
    matrices = page.get_by_test_id("robot-matrices")
    matrices.wait_for()
    assert "values-hidden" in matrices.inner_html()  # C, τ and the h_ijk are hidden
    assert page.get_by_test_id("christoffel").count() == 0
    # H11 is shown, as the step says: the student reads it to differentiate
    _t1, t2, t3 = state["q"]
    assert f"{_elbow_h11(t2, t3):.3f}" in matrices.inner_text()
    page.screenshot(path=str(artifacts_dir / "lesson11-christoffel.png"))
    page.close()
