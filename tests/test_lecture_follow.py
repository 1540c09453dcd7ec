"""What a following student sees is what is graded, on an in-process lecture server.

- Following, a lesson exercise is posed on the presenter's arm: the card, the state
  the student's page shows and the presenter's agree, and an answer is judged
  against those numbers. Answering does not detach.
- Exploring, the student's own randomised arm is on the card and on screen.
- A revealed lesson poll counts as the student's answer to that step; a student who
  did not answer keeps the step as it was.
- A first move made the moment the page appears detaches cleanly and is kept.
- A presenter's step change that leaves the arm as it was still reaches the class
  at once (the tab tells the lecture; nothing polls it).

Expected values come from the closed form in the lecture (eq. 12a), not the core.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from typing import Any

import pytest
from test_lecture_support import (
    LectureClient,
    attribute,
    lecture_app,
    presenter_path,
    state_in,
    wait_until,
)

from app.features.lecture.polls import LETTERS
from app.features.lecture.student import UNFOLLOW_LABEL
from app.features.lessons.quantities import QUANTITIES
from app.features.lessons.tab import tab_of
from app.server import LabApp
from app.views.panels import VALUES_HIDDEN_OPTION

H11_LESSON = "08_meaning_of_terms"


def _step_index(lesson_id: str, title_start: str) -> int:
    """0-based index of a lesson step, found by its title (steps get inserted)."""
    from app.features.lessons import load_all
    from app.resources import data_dir

    lessons, _errors = load_all(data_dir("lessons"))
    lesson = next(x for x in lessons if x.lesson_id == lesson_id)
    return next(i for i, s in enumerate(lesson.steps) if s.title.startswith(title_start))


H11_STEP = _step_index(H11_LESSON, "Check: H11 for your arm")  # randomised m2, lc2, θ2


@pytest.fixture(scope="module")
def app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LabApp]:
    folder = tmp_path_factory.mktemp("follow")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("RDL_PROGRESS_DB", str(folder / "progress.sqlite3"))
        with lecture_app(folder / "polls.sqlite3", features=None) as running:
            wait_until(lambda: getattr(running, "lessons", None) is not None, 240, "lessons")
            yield running


@pytest.fixture(scope="module")
def presenter(app: LabApp) -> Iterator[LectureClient]:
    client = LectureClient(app.port, presenter_path(app.lecture.presenter_url))
    client.html_with("lecture-presenter", timeout=120)
    client.uuid_for_label("Open this lesson", timeout=240)
    yield client
    client.close()


def _student(app: LabApp) -> LectureClient:
    client = LectureClient(app.port, "/")
    client.html_with("lecture-status", timeout=120)
    client.uuid_for_label("Open this lesson", timeout=240)
    wait_until(lambda: _session_of(app, client) is not None, 60, "student joined")
    tab = _tab(_session_of(app, client))
    wait_until(lambda: tab.student_id is not None, 60, "student id")
    return client


@pytest.fixture
def student(app: LabApp, presenter: LectureClient) -> Iterator[LectureClient]:
    client = _student(app)
    yield client
    client.close()


def _session_of(app: LabApp, client: LectureClient) -> Any:
    uuid = client.uuid_for_label("θ1 (")
    for panel in list(app.lecture.students.values()):
        if panel.session.controls.sliders["q1"]._impl.uuid == uuid:
            return panel.session
    return None


def _presenter_session(app: LabApp) -> Any:
    (panel,) = app.lecture.presenters.values()
    return panel.session


def _tab(session: Any) -> Any:
    wait_until(lambda: tab_of(session) is not None, 60, "lesson tab")
    return tab_of(session)


def _following(client: LectureClient) -> bool:
    return attribute(client.html_with("lecture-status"), "data-following") == "1"


def _h11(params: dict[str, float], q2: float) -> float:
    """Lecture eq. (12a), written out here."""
    p = params
    return (
        p["m1"] * p["lc1"] ** 2
        + p["I1"]
        + p["m2"] * (p["l1"] ** 2 + p["lc2"] ** 2 + 2 * p["l1"] * p["lc2"] * math.cos(q2))
        + p["I2"]
    )


def _open_on_presenter(app: LabApp, lesson_id: str, step: int) -> None:
    session = _presenter_session(app)
    tab = _tab(session)
    lesson = next(x for x in app.lessons.lessons if x.lesson_id == lesson_id)
    tab.open_lesson(lesson, step)


def _at_step(client: LectureClient, step: int) -> None:
    client.wait_html(
        "lesson-step", lambda c: attribute(c, "data-step") == str(step + 1), timeout=60
    )


def _answer(client: LectureClient, text: str) -> str:
    """Type ``text`` in the answer box and press Check, as a browser does; the feedback."""
    box = client.uuid_of("Your answer")
    client.set_value(box, text)
    time.sleep(0.2)
    before = client.html_containing('data-testid="exercise-feedback"')
    client.click("Check")
    wait_until(
        lambda: (
            client.html_containing('data-testid="exercise-feedback"') not in ([], before)
            and "checking" not in client.html_with("exercise-feedback")
        ),
        30,
        "feedback",
    )
    return client.html_with("exercise-feedback")


def _steps_with_one_preset() -> tuple[str, int]:
    """A lesson and a step whose next step has the same preset and no exercise."""
    from app.features.lessons import load_all
    from app.resources import data_dir

    lessons, _errors = load_all(data_dir("lessons"))
    for lesson in lessons:
        for i, (a, b) in enumerate(zip(lesson.steps[:-1], lesson.steps[1:], strict=True)):
            if a.preset == b.preset and a.exercise is None and b.exercise is None:
                return lesson.lesson_id, i
    raise LookupError("no two steps in a row share a preset")


def test_a_step_change_that_keeps_the_arm_reaches_the_class_without_polling(
    app: LabApp, presenter: LectureClient, student: LectureClient
) -> None:
    import threading

    lesson_id, step = _steps_with_one_preset()
    _open_on_presenter(app, lesson_id, step)
    _at_step(student, step)
    before = state_in(student)
    version = app.lecture.mirror.snapshot.version
    # The presenter turns the page; the arm stays as it was.
    session = _presenter_session(app)
    _tab(session).go_to(step + 1)
    # Published in the presenter's own call, before any thread could look at the tab.
    snapshot = app.lecture.mirror.snapshot
    assert snapshot.version == version + 1
    assert (snapshot.lesson.lesson_id, snapshot.lesson.step) == (lesson_id, step + 1)
    assert snapshot.source == session.client.client_id
    _at_step(student, step + 1)
    assert state_in(student) == before
    assert _following(student)
    assert not [t for t in threading.enumerate() if t.name == "rdl-lecture-lessons"]


def test_a_step_on_another_arm_shows_its_text_and_switches_no_page(
    app: LabApp, presenter: LectureClient, student: LectureClient
) -> None:
    """The mirror is written for the 2-link arm: a lesson step that opens planar3
    outside a lecture shows its text and a note here, for presenter and class alike."""
    lesson_id = "07_general_form"
    lesson = next(x for x in app.lessons.lessons if x.lesson_id == lesson_id)
    step = next(i for i, s in enumerate(lesson.steps) if s.preset.arm is not None) + 1
    assert lesson.steps[step].exercise is not None  # an exercise on planar3
    session = _presenter_session(app)
    before = session.state
    _open_on_presenter(app, lesson_id, step)
    _at_step(student, step)
    for client in (presenter, student):
        client.html_with("exercise-elsewhere", timeout=60)
        (note,) = client.html_containing("exercise-elsewhere")
        assert "planar3" in note
        assert not client.html_containing('data-testid="exercise-prompt"')
    assert not app.rooms  # nobody was switched to the robot room
    assert session.state.q == before.q and session.state.params == before.params
    assert _following(student)


def test_a_follower_is_asked_about_the_arm_on_screen_and_answering_keeps_following(
    app: LabApp, presenter: LectureClient, student: LectureClient
) -> None:
    _open_on_presenter(app, H11_LESSON, H11_STEP)
    _at_step(student, H11_STEP)
    presenter_tab = _tab(_presenter_session(app))
    student_session = _session_of(app, student)
    student_tab = _tab(student_session)
    wait_until(lambda: state_in(student) == state_in(presenter), 30, "mirrored")

    shown = state_in(student)
    # The student's card is posed on the arm their own screen shows ...
    wait_until(lambda: student_tab.instance is not None, 30, "instance")
    preset = student_tab.instance.preset
    assert list(preset.q) == shown["q"] and preset.params.as_dict() == shown["params"]
    # ... which is the presenter's, and both cards show the same givens.
    assert presenter_tab.instance.preset == preset
    assert student.html_with("exercise-givens") == presenter.html_with("exercise-givens")

    right = _h11(shown["params"], shown["q"][1])
    # The answer an own randomised arm would give is not the one on screen.
    wrong = _h11({**shown["params"], "m2": shown["params"]["m2"] * 1.5}, shown["q"][1])
    feedback = _answer(student, f"{wrong:.6f}")
    assert attribute(feedback, "data-status") == "wrong"
    assert (
        _following(student)
        and app.lecture.students[student_session.client.client_id].follower.following
    )
    feedback = _answer(student, f"{right:.6f}")
    assert attribute(feedback, "data-status") == "correct", feedback
    student.click("Hint")
    time.sleep(0.5)
    assert _following(student)
    # Solving shows this student's numbers; the presenter's stay hidden (not solved).
    wait_until(
        lambda: not student_session.state.view.option(VALUES_HIDDEN_OPTION, False), 30, "shown"
    )
    assert _presenter_session(app).state.view.option(VALUES_HIDDEN_OPTION, False)
    assert state_in(student) == state_in(presenter)

    # The presenter changes the arm: the follower's card follows the screen.
    presenter.set_value(presenter.uuid_for_label("m2 ("), "2.75")
    wait_until(lambda: state_in(student)["params"]["m2"] == 2.75, 30, "m2 mirrored")
    wait_until(lambda: student_tab.instance.preset.params.m2 == 2.75, 30, "reposed")
    moved = state_in(student)
    assert student_tab.instance.expected == pytest.approx(
        _h11(moved["params"], moved["q"][1]), rel=1e-12
    )
    assert "2.75" in student.html_with("exercise-givens")


def test_an_explorer_sees_their_own_randomised_arm_on_card_and_screen(
    app: LabApp, presenter: LectureClient, student: LectureClient
) -> None:
    _open_on_presenter(app, H11_LESSON, H11_STEP)
    _at_step(student, H11_STEP)
    drawn = _presenter_session(app).state  # the class's arm, as the presenter drew it
    class_arm = {
        "q": list(drawn.q),
        "qd": list(drawn.qd),
        "qdd": list(drawn.qdd),
        "params": drawn.params.as_dict(),
    }
    wait_until(lambda: state_in(student) == class_arm == state_in(presenter), 30, "mirrored")
    session = _session_of(app, student)
    tab = _tab(session)

    def on_own_arm() -> bool:
        instance = tab.instance  # None while the tab sets up the explorer's own exercise
        if instance is None:
            return False
        shown, preset = state_in(student), instance.preset
        return (
            shown != class_arm
            and shown["q"] == list(preset.q)
            and shown["params"] == preset.params.as_dict()
        )

    student.click(UNFOLLOW_LABEL)
    wait_until(lambda: not _following(student), 30, "exploring")
    wait_until(on_own_arm, 30, "own arm on screen")
    own = state_in(student)
    preset = tab.instance.preset
    # The sliders, the Arm tab and the 3D view draw the state element's arm: the card's.
    assert own["q"] == list(preset.q) and own["params"] == preset.params.as_dict()
    assert own["params"]["l1"] == class_arm["params"]["l1"]  # only the ranged values vary
    givens = student.html_with("exercise-givens")
    assert givens != presenter.html_with("exercise-givens")
    right = _h11(own["params"], own["q"][1])
    assert attribute(_answer(student, f"{right:.6f}"), "data-status") == "correct"
    # The presenter's class arm did not move.
    assert state_in(presenter) == class_arm


def test_a_revealed_lesson_poll_counts_for_the_step(app: LabApp, presenter: LectureClient) -> None:
    answering, silent = _student(app), _student(app)
    try:
        questions = app.lecture.lesson_questions()
        question = next(q for q in questions if _hides_torques(app, q))
        presenter.set_value(presenter.uuid_of("Question"), question.title)
        time.sleep(0.3)
        presenter.click("Ask the class")
        for client in (answering, silent):
            client.html_with("exercise-held", timeout=60)
        right = LETTERS[question.exercise.correct_index]
        answering.set_value(answering.uuid_of("Answer"), right)
        wait_until(lambda: sum(app.lecture.polls.counts()) == 1, 30, "answer stored")
        presenter.click("Reveal the answer")

        session = _session_of(app, answering)
        tab = _tab(session)
        # Counted: the lesson's exercise is solved, its feedback says so, and the
        # torque numbers are back, with no second answer.
        answering.wait_html("exercise-feedback", lambda c: 'data-status="correct"' in c, 30)
        wait_until(
            lambda: not session.state.view.option(VALUES_HIDDEN_OPTION, False), 30, "numbers"
        )
        record = tab.store.answer(tab.student_id, question.lesson_id, question.step)
        assert record is not None and record.solved
        assert _following(answering)

        # Not answered: the step is as it was before the poll (open, numbers hidden).
        quiet = _session_of(app, silent)
        quiet_tab = _tab(quiet)
        wait_until(lambda: not silent.html_containing('data-testid="exercise-held"'), 30)
        assert quiet.state.view.option(VALUES_HIDDEN_OPTION, False)
        kept = quiet_tab.store.answer(quiet_tab.student_id, question.lesson_id, question.step)
        assert kept is None or not kept.solved
        assert not silent.html_containing('data-testid="exercise-feedback"')
        presenter.click("Close the poll")
    finally:
        answering.close()
        silent.close()


def _hides_torques(app: LabApp, question: Any) -> bool:
    """True when the question's lesson step hides the torque numbers until solved."""
    lesson = next(x for x in app.lessons.lessons if x.lesson_id == question.lesson_id)
    options = lesson.steps[question.step].exercise.options
    return any(QUANTITIES[o.quantity].source == "terms" for o in options)


def test_a_first_move_as_the_page_appears_detaches_and_is_kept(
    app: LabApp, presenter: LectureClient
) -> None:
    """The move is sent the moment the slider arrives, before or while the student
    joins the lecture: it detaches (the banner says so) and is never overwritten."""
    target = -33.0
    for _attempt in range(5):
        client = LectureClient(app.port, "/")
        try:
            uuid = client.uuid_for_label("θ1 (", timeout=120)
            client.set_value(uuid, target)  # at once: the page has just appeared
            client.html_with("lecture-status", timeout=120)
            time.sleep(1.5)  # the mirror, the lesson tab and the banner have had their turn
            wait_until(lambda c=client: not _following(c), 10, "the banner says exploring")
            assert state_in(client)["q"][0] == pytest.approx(math.radians(target), abs=1e-12)
            session = _session_of(app, client)
            assert session is not None
            assert session.state.q[0] == pytest.approx(math.radians(target), abs=1e-12)
            assert not app.lecture.students[session.client.client_id].follower.following
        finally:
            client.close()
