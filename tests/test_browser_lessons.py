"""The lessons in real Chromium: ``--lesson`` opens a lesson, a student walks it from the
first step to the last, answers one exercise right and one wrong, and a reload brings
back the position, the answers and the feedback. Expected numbers are worked out
here from the arm the page shows (Newton's equation by hand), not taken from the app."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from browser_support import (
    AppProcess,
    dismiss_notifications,
    label_target_id,
    read_state,
    start_app_with_progress,
)

LESSON = "02_newton_euler"
N_STEPS = 6


@pytest.fixture(scope="module")
def lesson_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[AppProcess]:
    db = tmp_path_factory.mktemp("progress") / "progress.sqlite3"
    with start_app_with_progress(db, "--lesson", "newton_euler") as app:
        yield app


def _open(context: Any, url: str) -> Any:
    page = context.new_page()
    page.set_default_timeout(90_000)  # the machine may be busy: be patient, not flaky
    page.goto(url)
    page.get_by_test_id("lesson-step").wait_for(timeout=90_000)
    page.get_by_test_id("state").wait_for(state="attached", timeout=60_000)
    page.get_by_role("tab", name="Lessons").wait_for(timeout=60_000)
    dismiss_notifications(page)
    return page


def _step(page: Any) -> int:
    return int(page.get_by_test_id("lesson-step").get_attribute("data-step"))


def _next(page: Any) -> None:
    before = _step(page)
    page.get_by_role("button", name="Next ▶").first.click()
    page.wait_for_function(
        "(n) => Number(document.querySelector('[data-testid=lesson-step]').dataset.step) > n",
        arg=before,
    )


def _answer_box(page: Any) -> Any:
    # viser's text input is not tied to its <label>: go from the label to its row.
    return page.locator("label", has_text="Your answer").locator("xpath=../../..").locator("input")


def _submit(page: Any, text: str) -> tuple[str, str]:
    page.evaluate(
        "() => { const f = document.querySelector('[data-testid=exercise-feedback]');"
        " if (f) f.dataset.status = 'stale'; }"
    )
    box = _answer_box(page)
    box.fill(text)
    page.get_by_role("button", name="Check").click()
    page.wait_for_function(
        "() => { const f = document.querySelector('[data-testid=exercise-feedback]');"
        " return f && ['correct', 'wrong', 'invalid'].includes(f.dataset.status); }"
    )
    feedback = page.get_by_test_id("exercise-feedback")
    return feedback.get_attribute("data-status"), feedback.inner_text()


def _wait_state(page: Any, predicate: Any, timeout: float = 15.0) -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    while True:
        state = read_state(page)
        if predicate(state):
            return state
        if time.monotonic() > deadline:
            raise AssertionError(f"state never matched: {state}")
        page.wait_for_timeout(50)  # Playwright delivers page events only inside its calls


def _givens(page: Any) -> str:
    return page.get_by_test_id("exercise-givens").inner_text().replace("\n", " ")


def test_walk_a_lesson_answer_right_and_wrong_and_reload(
    lesson_server: AppProcess, browser_context: Any, artifacts_dir: Path
) -> None:
    page = _open(browser_context, lesson_server.url)
    shots = artifacts_dir / "lessons"
    shots.mkdir(exist_ok=True)

    # --lesson opened lesson 2 at its first step, and applied that step's preset.
    panel = page.get_by_test_id("lesson-panel")
    assert panel.get_attribute("data-lesson") == LESSON
    assert page.get_by_test_id("lesson-title").inner_text().startswith("Lesson 2:")
    assert _step(page) == 1
    assert page.get_by_test_id("lesson-step").get_attribute("data-count") == str(N_STEPS)
    state = _wait_state(page, lambda s: abs(s["q"][0] - 0.3490658503988659) < 1e-12)
    assert state["q"][1] == pytest.approx(60 * 3.141592653589793 / 180, abs=1e-12)
    assert state["qd"] == pytest.approx([1.0, 0.5]) and state["qdd"] == pytest.approx([0.5, 1.0])
    assert "<math" in page.get_by_test_id("lesson-text").inner_html()
    assert page.get_by_test_id("lesson-title").bounding_box()["x"] < 300
    page.screenshot(path=str(shots / "step1.png"))

    # Steps 2-4 are reading; step 5 is the first exercise.
    for _ in range(4):
        _next(page)
    assert _step(page) == 5
    assert page.get_by_test_id("exercise").get_attribute("data-kind") == "numeric"
    # A question about a force leaves the torque numbers on show (they do not give it away).
    page.get_by_test_id("tau2-total").wait_for(state="visible")
    state = _wait_state(page, lambda s: s["qd"] == [0.0, 0.0] and s["qdd"] == [0.0, 0.0])
    p = state["params"]
    assert "m_{2}" not in _givens(page)  # rendered, not raw LaTeX
    assert f"{p['m2']:g}" in _givens(page)
    page.screenshot(path=str(shots / "step5_exercise.png"))

    # Right answer, worked out by hand: at rest link 1 holds up exactly m2 g.
    status, text = _submit(page, f"{p['m2'] * p['g']:.4f}")
    assert status == "correct", text
    assert "Right" in text
    assert page.get_by_test_id("lesson-progress").get_attribute("data-solved") == "1"
    # A right answer brings the worked solution with it, without asking.
    worked = page.get_by_test_id("exercise-solution")
    worked.wait_for()
    assert worked.inner_text().startswith("Worked solution.")
    page.screenshot(path=str(shots / "step5_right.png"))

    # Step 6: a different arm for this student; answer it wrongly (forgetting m1).
    _next(page)
    assert _step(page) == 6
    state = _wait_state(page, lambda s: s["qd"] == [0.0, 0.0])
    p = state["params"]
    wrong = p["m2"] * p["g"]
    status, text = _submit(page, f"{wrong:.4f}")
    assert status == "wrong", text
    slip = p["m1"] * p["g"]  # the step's listed slip: the weight of link 1 alone
    if abs(wrong - slip) <= 0.02 * slip:
        # this student's random arm has m2 within the 2% tolerance of m1, so the
        # answer is also that slip, and its own feedback is what the student reads
        assert "both weights count" in text, text
    else:
        assert "too small" in text, text
    # Garbage is refused in plain words and does not count as an attempt.
    status, text = _submit(page, "<b>lots</b>")
    assert status == "invalid" and "is not a number" in text
    status, text = _submit(page, f"{wrong:.4f}")
    assert status == "wrong"
    page.get_by_role("button", name="Hint (1 of 2)").click()
    page.get_by_test_id("exercise-hints").wait_for()
    assert page.get_by_test_id("exercise-hints").get_attribute("data-shown") == "1"
    page.screenshot(path=str(shots / "step6_wrong.png"))
    # Next on the last step stays there.
    page.get_by_role("button", name="Next ▶").first.click()
    page.wait_for_timeout(500)
    assert _step(page) == N_STEPS
    givens_before = _givens(page)

    # Reload: a new viser client, same browser. Everything comes back.
    page.reload()
    page.get_by_test_id("lesson-step").wait_for(timeout=90_000)
    page.wait_for_function(
        "() => document.querySelector('[data-testid=exercise-feedback]')?.dataset.status"
        " === 'wrong'"
    )
    assert _step(page) == N_STEPS
    assert _answer_box(page).input_value() == f"{wrong:.4f}"
    assert _givens(page) == givens_before  # the same numbers for the same student
    assert page.get_by_test_id("exercise-hints").get_attribute("data-shown") == "1"
    progress = page.get_by_test_id("lesson-progress")
    assert progress.get_attribute("data-solved") == "1"
    assert progress.get_attribute("data-furthest") == str(N_STEPS)
    dismiss_notifications(page)
    # The lesson panel is still docked on the left, where it was before the reload.
    assert page.get_by_test_id("lesson-title").bounding_box()["x"] < 300
    page.screenshot(path=str(shots / "step6_after_reload.png"))

    # Back to the first exercise: still solved, with the right answer in the box.
    page.get_by_role("button", name="◀ Previous").first.click()
    page.wait_for_function(
        "() => document.querySelector('[data-testid=exercise-feedback]')?.dataset.status"
        " === 'correct'"
    )
    assert _step(page) == 5

    # Free exploration is one click away, and the lesson is one click back.
    page.get_by_role("button", name="Leave the lesson").click()
    page.get_by_test_id("lesson-step").wait_for(state="hidden")
    page.get_by_test_id("tau2-total").wait_for(state="visible")
    page.get_by_role("tab", name="Lessons").click()
    row = page.locator(f'[data-testid=lesson-row][data-lesson="{LESSON}"]').inner_text()
    assert row == "step 5 of 6 · 6/6 steps, 1/2 exercises"
    page.get_by_role("button", name="Back to the lesson").click()
    page.get_by_test_id("lesson-step").wait_for(state="visible")
    assert _step(page) == 5
    page.close()


def test_symbolic_answer_is_checked_safely_in_the_browser(
    lesson_server: AppProcess, browser_context: Any, artifacts_dir: Path
) -> None:
    """Open lesson 8 from the lesson list, reach "write H12", try code, then the formula."""
    page = _open(browser_context, lesson_server.url)
    page.get_by_role("tab", name="Lessons").click()
    chooser = page.locator(f'[id="{label_target_id(page, "Lesson")}"]')
    chooser.click()
    page.get_by_role("option", name="8. What each term means").click()
    page.get_by_role("button", name="Open this lesson").click()
    page.wait_for_function(
        "() => document.querySelector('[data-testid=lesson-panel]')?.dataset.lesson"
        " === '08_meaning_of_terms'"
    )
    while page.get_by_test_id("exercise").count() == 0 or (
        page.get_by_test_id("exercise").get_attribute("data-kind") != "symbolic"
    ):
        _next(page)
    assert "H_{12}" not in page.get_by_test_id("exercise-prompt").inner_text()
    status, text = _submit(page, "__import__('os').system('id')")
    assert status == "invalid" and "not a symbol or function you can use" in text
    status, text = _submit(page, "m2*lc2^2 + I2")
    assert status == "wrong" and "depends on" in text
    status, text = _submit(page, "I2 + m2(lc2^2 + l1 lc2 cos(theta2))")
    assert status == "correct", text
    dismiss_notifications(page)
    page.screenshot(path=str(artifacts_dir / "lessons" / "symbolic_right.png"))
    page.close()


def test_the_server_reports_no_lesson_errors(lesson_server: AppProcess) -> None:
    assert "lesson error" not in lesson_server.text()
    assert json.dumps(lesson_server.text()).count("Traceback") == 0


def _pick(page: Any, letter: str) -> tuple[str, str]:
    page.evaluate(
        "() => { const f = document.querySelector('[data-testid=exercise-feedback]');"
        " if (f) f.dataset.status = 'stale'; }"
    )
    page.get_by_role("button", name=letter, exact=True).click()
    page.wait_for_function(
        "() => { const f = document.querySelector('[data-testid=exercise-feedback]');"
        " return f && ['correct', 'wrong', 'invalid'].includes(f.dataset.status); }"
    )
    feedback = page.get_by_test_id("exercise-feedback")
    return feedback.get_attribute("data-status"), feedback.inner_text()


def _chosen(page: Any) -> list[str]:
    return page.evaluate(
        "() => [...document.querySelectorAll('[data-testid=exercise-options] li')]"
        ".filter(li => li.dataset.chosen === '1').map(li => li.dataset.letter)"
    )


def test_the_list_opens_lessons_and_a_finished_lesson_leads_to_the_next(
    lesson_server: AppProcess, browser_context: Any, artifacts_dir: Path
) -> None:
    """Click a lesson in the list, see its progress, keep a choice highlighted, finish
    the lesson and go on to the next one."""
    page = _open(browser_context, lesson_server.url)
    page.get_by_role("tab", name="Lessons").click()
    first = page.locator('[data-testid=lesson-row][data-lesson="01_why_dynamics"]')
    assert first.inner_text() == "not started · 0/6 steps, 0/1 exercises"

    # The list itself opens a lesson: a click on its entry.
    page.get_by_role("button", name="1. Why robot dynamics?").click()
    page.wait_for_function(
        "() => document.querySelector('[data-testid=lesson-panel]')?.dataset.lesson"
        " === '01_why_dynamics'"
    )
    assert _step(page) == 1
    assert page.get_by_test_id("lesson-complete").count() == 0
    for _ in range(5):
        _next(page)
    assert _step(page) == 6
    assert page.get_by_test_id("exercise").get_attribute("data-kind") == "choice"
    assert page.get_by_test_id("lesson-complete").count() == 0  # not finished yet
    assert _chosen(page) == []

    # At rest (the step's preset) only gravity acts: A, the inertial term, is wrong.
    status, _text = _pick(page, "A")
    assert status == "wrong"
    assert _chosen(page) == ["A"]  # the pick stays marked, with its feedback
    assert page.get_by_test_id("lesson-complete").count() == 0
    status, text = _pick(page, "D")
    assert status == "correct", text
    assert _chosen(page) == ["D"]
    assert page.locator("[data-testid=exercise-options] li[data-chosen='1']").inner_text()
    assert page.get_by_test_id("exercise-solution").inner_text().startswith("Worked solution.")

    # The last step is done: the lesson says it is complete and offers the next one.
    done = page.get_by_test_id("lesson-complete")
    done.wait_for()
    assert done.inner_text().startswith("Lesson 1 complete.")
    assert "1 of its 1 exercises" in done.inner_text()
    assert done.get_attribute("data-next") == "02_newton_euler"
    dismiss_notifications(page)
    page.screenshot(path=str(artifacts_dir / "lessons" / "lesson_complete.png"))
    page.get_by_role("tab", name="Lessons").click()
    first.wait_for()
    page.wait_for_function(
        "() => document.querySelector('[data-testid=lesson-row][data-lesson=\"01_why_dynamics\"]')"
        "?.innerText === 'step 6 of 6 · 6/6 steps, 1/1 exercises'"
    )
    page.get_by_role("button", name="Next lesson: 2.").click()
    page.wait_for_function(
        "() => document.querySelector('[data-testid=lesson-panel]')?.dataset.lesson"
        " === '02_newton_euler'"
    )
    assert page.get_by_test_id("lesson-complete").count() == 0 or not (
        page.get_by_test_id("lesson-complete").is_visible()
    )
    # Back to lesson 1 by its entry in the list: the choice is still marked.
    page.get_by_role("tab", name="Lessons").click()
    page.get_by_role("button", name="1. Why robot dynamics?").click()
    page.wait_for_function(
        "() => document.querySelector('[data-testid=lesson-panel]')?.dataset.lesson"
        " === '01_why_dynamics'"
    )
    assert _step(page) == 6
    page.wait_for_function(
        "() => [...document.querySelectorAll('[data-testid=exercise-options] li')]"
        ".some(li => li.dataset.chosen === '1' && li.dataset.letter === 'D')"
    )
    page.close()
