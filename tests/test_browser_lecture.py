"""Lecture mode in real Chromium: a presenter page and a student page on one server.

The presenter's moves reach the following student; the student detaches, explores,
and follows again; the lesson step follows; a poll goes round; projector mode.
Screenshots of both views go to the artifacts directory (``$RDL_ARTIFACTS``).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from browser_support import (
    dismiss_notifications,
    press_slider,
    read_state,
    slider_thumb,
    wait_for_state,
    wait_ready,
)
from test_lecture_support import lecture_process

from app.physics import ArmParams, torque_terms

TIMEOUT_MS = 90_000  # the machine may be busy: be patient, not flaky


@pytest.fixture(scope="module")
def lecture(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Any, str]]:
    db = tmp_path_factory.mktemp("lecture") / "polls.sqlite3"
    with lecture_process("--lecture-db", str(db), "--lecture-name", "browser test") as running:
        yield running


def _open(context: Any, url: str, banner: str) -> Any:
    page = context.new_page()
    page.set_default_timeout(TIMEOUT_MS)
    page.bring_to_front()  # viser's page (re)connects only while it has the focus
    page.goto(url)
    wait_ready(page, timeout=TIMEOUT_MS / 1000)
    page.get_by_test_id(banner).wait_for(timeout=TIMEOUT_MS)
    dismiss_notifications(page)
    return page


@pytest.fixture(scope="module")
def pages(browser_context: Any, lecture: tuple[Any, str]) -> Iterator[tuple[Any, Any]]:
    server, presenter_url = lecture
    presenter = _open(browser_context, presenter_url, "lecture-presenter")
    student = _open(browser_context, server.url, "lecture-status")
    yield presenter, student
    presenter.close()
    student.close()


def by_label(page: Any, label: str) -> Any:
    """The input or text area in the row of the viser label reading exactly ``label``.

    (viser's text inputs do not carry the id the label's ``for`` names.)
    """
    row = page.locator("label").filter(has_text=re.compile(rf"^{re.escape(label)}$"))
    return (
        row.first.locator("xpath=ancestor::div[.//input or .//textarea][1]")
        .locator("input, textarea")
        .first
    )


def following(page: Any) -> bool:
    return page.get_by_test_id("lecture-status").get_attribute("data-following") == "1"


def wait_following(page: Any, value: bool) -> None:
    flag = "1" if value else "0"
    page.wait_for_function(
        "(f) => document.querySelector('[data-testid=lecture-status]')?.dataset.following === f",
        arg=flag,
        timeout=TIMEOUT_MS,
    )


def same_arm(a: dict[str, Any]) -> Any:
    return lambda b: b == a


def shot(page: Any, path: Path) -> None:
    dismiss_notifications(page)
    page.wait_for_timeout(300)
    page.screenshot(path=str(path))


def test_a_presenter_change_reaches_the_following_student(
    pages: tuple[Any, Any], artifacts_dir: Path
) -> None:
    presenter, student = pages
    assert following(student)
    moved = press_slider(presenter, "θ1", "ArrowRight", 4)
    moved = press_slider(presenter, "θ\u03071", "ArrowLeft", 3)
    seen = wait_for_state(student, same_arm(moved), timeout=30)
    assert seen == moved
    # The student's own slider shows it, and its torque panel is that state's physics.
    thumb = slider_thumb(student, "θ1").get_attribute("aria-valuenow")
    assert math.isclose(float(thumb), math.degrees(moved["q"][0]), abs_tol=1e-6)
    expected = torque_terms(ArmParams(**moved["params"]), moved["q"], moved["qd"], moved["qdd"])
    shown = float(student.get_by_test_id("tau1-total").get_attribute("data-value"))
    assert math.isclose(shown, float(expected.total[0]), rel_tol=1e-9, abs_tol=1e-12)
    banner = presenter.get_by_test_id("lecture-presenter")
    presenter.wait_for_function(
        "() => document.querySelector('[data-testid=lecture-presenter]')"
        "?.dataset.followingCount === '1'"
    )
    assert banner.get_attribute("data-students") == "1"
    shot(presenter, artifacts_dir / "lecture-presenter.png")
    shot(student, artifacts_dir / "lecture-student-following.png")


def test_detach_explore_and_follow_again(pages: tuple[Any, Any], artifacts_dir: Path) -> None:
    presenter, student = pages
    start = wait_for_state(student, same_arm(read_state(presenter)), timeout=30)
    student.get_by_role("button", name="Explore on my own").click()
    wait_following(student, False)

    presenter_moved = press_slider(presenter, "θ2", "ArrowRight", 3)
    student.wait_for_timeout(800)  # a wrong mirror update would have arrived by now
    assert read_state(student) == start

    own = press_slider(student, "θ\u03082", "ArrowLeft", 2)  # the student explores
    assert own["qdd"][1] != start["qdd"][1]
    assert read_state(presenter) == presenter_moved
    shot(student, artifacts_dir / "lecture-student-exploring.png")

    student.get_by_role("button", name="Follow the presenter").click()
    wait_following(student, True)
    assert wait_for_state(student, same_arm(presenter_moved), timeout=30) == presenter_moved


def test_touching_a_slider_while_following_detaches(pages: tuple[Any, Any]) -> None:
    presenter, student = pages
    wait_following(student, True)
    before = wait_for_state(student, same_arm(read_state(presenter)), timeout=30)
    moved = press_slider(student, "θ\u03072", "ArrowRight", 1)
    wait_following(student, False)
    assert moved["qd"][1] != before["qd"][1]
    assert read_state(presenter) == before
    student.get_by_role("button", name="Follow the presenter").click()
    wait_following(student, True)
    wait_for_state(student, same_arm(before), timeout=30)


def test_the_lesson_step_follows_the_presenter(pages: tuple[Any, Any]) -> None:
    presenter, student = pages
    wait_following(student, True)
    presenter.get_by_role("tab", name="Lessons").click()
    presenter.get_by_role("button", name="Open this lesson").click()
    presenter.get_by_test_id("lesson-step").wait_for(state="visible")
    student.get_by_test_id("lesson-step").wait_for(state="visible")

    def step(page: Any) -> str:
        return str(page.get_by_test_id("lesson-step").get_attribute("data-step"))

    def same_step(target: str) -> None:
        student.wait_for_function(
            "(s) => document.querySelector('[data-testid=lesson-step]')?.dataset.step === s",
            arg=target,
        )

    same_step(step(presenter))
    for _ in range(2):
        presenter.get_by_role("button", name="Next ▶").last.click()
        presenter.wait_for_timeout(200)
        same_step(step(presenter))
    assert step(student) == step(presenter) == "3"
    assert wait_for_state(student, same_arm(read_state(presenter)), timeout=30)
    assert following(student)


def test_a_poll_round_trip_and_projector_mode(pages: tuple[Any, Any], artifacts_dir: Path) -> None:
    presenter, student = pages
    presenter.get_by_role("tab", name="Lecture").click()
    question = "Which term is zero when the arm is at rest? <i>not italic</i>"
    by_label(presenter, "Question text").fill(question)
    by_label(presenter, "Options").fill("inertial\ngravity\nCoriolis")
    by_label(presenter, "Correct answer").click()
    presenter.get_by_role("option", name="A", exact=True).click()
    presenter.get_by_role("button", name="Ask the class").click()

    card = student.get_by_test_id("poll-card")
    student.wait_for_function(
        "() => document.querySelector('[data-testid=poll-card]')?.dataset.poll !== 'none'"
    )
    assert "<i>not italic</i>" in card.inner_text()  # shown as text, not as markup
    student.get_by_role("button", name="B", exact=True).click()
    student.wait_for_function(
        "() => document.querySelector('[data-testid=poll-card]')?.dataset.answer === 'B'"
    )
    presenter.wait_for_function(
        "() => document.querySelector('[data-testid=poll-count-1]')?.dataset.count === '1'"
    )
    shot(student, artifacts_dir / "lecture-student-poll.png")
    shot(presenter, artifacts_dir / "lecture-presenter-poll.png")

    presenter.get_by_role("button", name="Reveal the answer").click()
    student.wait_for_function(
        "() => document.querySelector('[data-testid=poll-card]')?.dataset.revealed === '1'"
    )
    assert "Not this time." in card.inner_text()
    counts = json.loads(
        student.evaluate(
            "() => JSON.stringify([...document.querySelectorAll("
            "'[data-testid=poll-card] [data-testid^=poll-count-]')].map(e => e.dataset.count))"
        )
    )
    assert counts == ["0", "1", "0"]
    shot(student, artifacts_dir / "lecture-student-revealed.png")

    by_label(presenter, "Projector mode").check()
    presenter.wait_for_function(
        "() => getComputedStyle(document.documentElement).fontSize === '21px'"
    )
    presenter.set_viewport_size({"width": 1920, "height": 1080})  # a projector
    shot(presenter, artifacts_dir / "lecture-presenter-projector.png")
    presenter.set_viewport_size({"width": 1280, "height": 800})
    assert student.evaluate("() => getComputedStyle(document.documentElement).fontSize") != "21px"
    by_label(presenter, "Projector mode").uncheck()
    presenter.wait_for_function(
        "() => getComputedStyle(document.documentElement).fontSize !== '21px'"
    )


def _h11(p: dict[str, float], q2: float) -> float:
    """Lecture eq. (12a), written out here."""
    return (
        p["m1"] * p["lc1"] ** 2
        + p["I1"]
        + p["m2"] * (p["l1"] ** 2 + p["lc2"] ** 2 + 2 * p["l1"] * p["lc2"] * math.cos(q2))
        + p["I2"]
    )


def _givens(page: Any) -> str:
    return str(page.get_by_test_id("exercise-givens").inner_text()).replace("\n", " ")


def _check(page: Any, text: str) -> str:
    page.evaluate(
        "() => { const f = document.querySelector('[data-testid=exercise-feedback]');"
        " if (f) f.dataset.status = 'stale'; }"
    )
    box = page.locator("label", has_text="Your answer").locator("xpath=../../..").locator("input")
    box.fill(text)
    page.get_by_role("button", name="Check").click()
    page.wait_for_function(
        "() => ['correct', 'wrong', 'invalid'].includes("
        "document.querySelector('[data-testid=exercise-feedback]')?.dataset.status)"
    )
    return str(page.get_by_test_id("exercise-feedback").get_attribute("data-status"))


def _arm_in_givens(page: Any, state: dict[str, Any]) -> None:
    """The card's givens name the randomised values of the arm in ``state``."""
    text = _givens(page)
    p = state["params"]
    for value in (p["m2"], p["lc2"], math.degrees(state["q"][1])):
        assert f"{value:.4g}" in text, (value, text)


def test_the_exercise_is_posed_on_the_arm_each_student_sees(
    pages: tuple[Any, Any], artifacts_dir: Path
) -> None:
    """Lesson 8, step 3 ("H11 for your arm"), randomised per student: following, the
    card and the screen are the presenter's arm for both; answering keeps following;
    exploring, the student's own arm is on card and screen alike."""
    presenter, student = pages
    presenter.get_by_role("tab", name="Lessons").click()
    presenter.get_by_role("button", name="8. What each term means").click()
    presenter.wait_for_function(
        "() => document.querySelector('[data-testid=lesson-panel]')?.dataset.lesson"
        " === '08_meaning_of_terms'"
    )
    student.get_by_role("button", name="Follow the presenter").or_(
        student.get_by_role("button", name="Explore on my own")
    ).first.wait_for()
    if not following(student):
        student.get_by_role("button", name="Follow the presenter").click()
        wait_following(student, True)
    from test_lecture_follow import H11_LESSON, H11_STEP

    assert H11_LESSON == "08_meaning_of_terms"
    shown_step = str(H11_STEP + 1)  # data-step counts from 1
    while presenter.get_by_test_id("lesson-step").get_attribute("data-step") != shown_step:
        before = presenter.get_by_test_id("lesson-step").get_attribute("data-step")
        delta = "Next ▶" if int(str(before)) < H11_STEP + 1 else "◀ Previous"
        presenter.get_by_role("button", name=delta).last.click()
        presenter.wait_for_function(
            "(s) => document.querySelector('[data-testid=lesson-step]')?.dataset.step !== s",
            arg=before,
        )
    student.wait_for_function(
        "(s) => document.querySelector('[data-testid=lesson-step]')?.dataset.step === s",
        arg=shown_step,
    )
    class_arm = wait_for_state(student, same_arm(read_state(presenter)), timeout=30)
    student.get_by_test_id("exercise-givens").wait_for()
    deadline = student.evaluate("() => Date.now()") + 30_000
    while _givens(student) != _givens(presenter):  # the card may come a window later
        assert student.evaluate("() => Date.now()") < deadline, (
            _givens(student),
            _givens(presenter),
        )
        student.wait_for_timeout(200)
    _arm_in_givens(student, class_arm)

    # Judged against the numbers on screen, and answering does not detach.
    right = _h11(class_arm["params"], class_arm["q"][1])
    assert _check(student, f"{right * 1.3:.5f}") == "wrong"
    assert following(student)
    assert _check(student, f"{right:.5f}") == "correct"
    assert following(student)
    student.wait_for_timeout(500)
    assert following(student) and read_state(student) == class_arm
    shot(student, artifacts_dir / "lecture-student-exercise-following.png")

    # The presenter's page names its two ways out by what they do.
    assert presenter.get_by_role("button", name="Leave the lesson").is_visible()
    assert presenter.get_by_role("button", name="Explore freely", exact=True).count() == 0
    presenter.get_by_role("tab", name="Lecture").click()
    assert presenter.get_by_role("button", name="Release the class").is_visible()

    # Exploring: the student's own randomised arm, on the card and in the sliders.
    student.get_by_role("button", name="Explore on my own").click()
    wait_following(student, False)
    own = wait_for_state(student, lambda s: s != class_arm, timeout=30)
    assert own["params"]["l1"] == class_arm["params"]["l1"]  # only ranged values vary
    student.wait_for_function(
        "(g) => document.querySelector('[data-testid=exercise-givens]')?.innerText"
        ".replace(/\\n/g, ' ') !== g",
        arg=_givens(presenter),
    )
    deadline = student.evaluate("() => Date.now()") + 30_000
    while True:  # the card and the screen settle on the same own arm
        own = read_state(student)
        try:
            _arm_in_givens(student, own)
            break
        except AssertionError:
            if student.evaluate("() => Date.now()") > deadline:
                raise
            student.wait_for_timeout(200)
    assert own != class_arm
    thumb = slider_thumb(student, "θ2").get_attribute("aria-valuenow")
    assert math.isclose(float(thumb), math.degrees(own["q"][1]), abs_tol=1e-6)
    assert _check(student, f"{_h11(own['params'], own['q'][1]):.5f}") == "correct"
    assert read_state(presenter) == class_arm
    shot(student, artifacts_dir / "lecture-student-exercise-exploring.png")
