"""The presenter's other tools, on an in-process server with every feature installed.

A lesson question as a poll (the lesson step opens for everybody, the correct
option is the lesson's), the CSV download, sending the camera view, a second
presenter window, and a reloaded presenter page picking the lecture up.
"""

from __future__ import annotations

import csv
import io
import math
import time
from collections.abc import Iterator
from typing import Any

import pytest
from browser_support import camera_message
from test_lecture_support import (
    LectureClient,
    attribute,
    lecture_app,
    presenter_path,
    state_in,
    wait_until,
)

from app.features.lecture import lessons_link
from app.features.lecture.polls import LETTERS
from app.server import LabApp

DEG = math.pi / 180.0


@pytest.fixture(scope="module")
def app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LabApp]:
    folder = tmp_path_factory.mktemp("lecture")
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


@pytest.fixture
def student(app: LabApp, presenter: LectureClient) -> Iterator[LectureClient]:
    client = LectureClient(app.port, "/")
    client.html_with("lecture-status", timeout=120)
    client.uuid_for_label("Open this lesson", timeout=240)
    yield client
    client.close()


def _presenter_session(app: LabApp) -> Any:
    (panel,) = app.lecture.presenters.values()
    return panel.session


def test_a_lesson_question_opens_its_step_for_everybody(
    app: LabApp, presenter: LectureClient, student: LectureClient
) -> None:
    questions = app.lecture.lesson_questions()
    assert questions
    question = next(q for q in questions if "at rest" in q.title)
    presenter.set_value(presenter.uuid_of("Question"), question.title)
    time.sleep(0.3)
    presenter.click("Ask the class")

    status = presenter.wait_html("poll-status", lambda c: 'data-status="open"' in c)
    poll = app.lecture.polls.current
    assert poll is not None and poll.correct_index == question.exercise.correct_index
    assert poll.source == f"lesson {question.lesson_id} step {question.step + 1}"
    assert attribute(status, "data-poll") == str(poll.poll_id)

    # The step the question belongs to is on the presenter's screen and the student's.
    want = str(question.step + 1)
    for client in (presenter, student):
        client.wait_html(
            "lesson-step",
            lambda c: attribute(c, "data-step") == want,
            timeout=60,
        )
    lesson = next(x for x in app.lessons.lessons if x.lesson_id == question.lesson_id)
    preset = lesson.steps[question.step].preset
    wait_until(lambda: state_in(student)["q"] == list(preset.q), 30, "the step's preset")
    assert state_in(student)["qd"] == list(preset.qd) == [0.0, 0.0]

    card = student.wait_html("poll-card", lambda c: f'data-poll="{poll.poll_id}"' in c)
    assert question.exercise.prompt_html in card
    # The CSV's question column holds the question itself, its math written out.
    assert poll.question_text.startswith("With θ̇_1=θ̇_2=0 and θ̈_1=θ̈_2=0, which")

    # While the poll is open the lesson's own exercise is closed on both screens (one
    # place to answer, no feedback before the reveal), and the presenter's panel, which
    # the room may see, does not give the answer away.
    for client in (presenter, student):
        client.html_with("exercise-held", timeout=30)
    assert "correct answer" not in presenter.html_with("poll-status").replace(
        "the correct answer shows when you reveal it", ""
    )
    pick = student.uuid_of("Pick one")
    wait_until(lambda: student.props(pick).get("visible") is False, 30, "choices hidden")
    right = LETTERS[question.exercise.correct_index]
    student.set_value(pick, right)  # sent anyway, as a crafted page could
    time.sleep(0.5)
    assert student.html_containing('data-testid="exercise-held"')
    assert not student.html_containing('data-testid="exercise-feedback"')

    student.set_value(student.uuid_of("Answer"), right)
    wait_until(lambda: app.lecture.polls.counts()[question.exercise.correct_index] == 1, 30)
    presenter.click("Reveal the answer")
    student.wait_html("poll-card", lambda c: "Right!" in c)
    status = presenter.wait_html("poll-status", lambda c: 'data-status="revealed"' in c)
    assert f"correct answer: {right}" in status
    # After the reveal the lesson's exercise is open again.
    wait_until(lambda: not student.html_containing('data-testid="exercise-held"'), 30, "held")
    wait_until(lambda: student.props(pick).get("visible") is True, 30, "choices back")
    presenter.click("Close the poll")
    student.wait_html("poll-card", lambda c: 'data-poll="none"' in c)


def test_the_csv_download_reaches_the_presenter_only(
    app: LabApp, presenter: LectureClient, student: LectureClient
) -> None:
    presenter.click("Download answers (CSV)")
    wait_until(
        lambda: any(m.get("type") == "FileTransferStartDownload" for m in presenter.messages),
        30,
        "download started",
    )
    start = next(m for m in presenter.messages if m.get("type") == "FileTransferStartDownload")
    assert start["filename"] == "polls-test_lecture.csv"
    parts = [
        m["content"]
        for m in presenter.messages
        if m.get("type") == "FileTransferPart" and m.get("transfer_uuid") == start["transfer_uuid"]
    ]
    rows = list(csv.DictReader(io.StringIO(b"".join(parts).decode("utf-8"))))
    assert rows == list(csv.DictReader(io.StringIO(app.lecture.export_csv())))
    assert not any(m.get("type") == "FileTransferStartDownload" for m in student.messages)


def test_send_my_camera_view_moves_following_students_cameras(
    app: LabApp, presenter: LectureClient, student: LectureClient
) -> None:
    camera = camera_message(position=(1.25, 0.5, 4.0), fov=0.6, look_at=(0.25, 0.25, 0.0))
    presenter.send(camera)
    session = _presenter_session(app)
    wait_until(lambda: tuple(session.client.camera.position) == (1.25, 0.5, 4.0), 20)
    presenter.click("Send my camera view")

    def got(kind: str, key: str, value: Any) -> bool:
        return any(
            m.get("type") == kind and tuple(m.get(key, ())) == value for m in student.messages
        )

    wait_until(lambda: got("SetCameraPositionMessage", "position", (1.25, 0.5, 4.0)), 20)
    wait_until(lambda: got("SetCameraLookAtMessage", "look_at", (0.25, 0.25, 0.0)), 20)


def _caught_up_with_the_lesson(app: LabApp) -> bool:
    """Every presenter window shows the lecture's lesson step, and the mirror has given
    each the lecture's newest state."""
    snapshot = app.lecture.mirror.snapshot
    windows = [p.session for p in list(app.lecture.presenters.values())]
    if len(windows) < 2:
        return False
    if {lessons_link.position_of(s) for s in windows} != {snapshot.lesson}:
        return False
    for session in windows:
        follower = app.lecture._followers.get(session.client.client_id)
        if follower is None:
            return False
        if follower.applied_version != snapshot.version and snapshot.source != follower.client_id:
            return False
    return True


def test_a_second_presenter_window_and_a_reload_keep_the_lecture(
    app: LabApp, presenter: LectureClient, student: LectureClient
) -> None:
    presenter.set_value(presenter.uuid_for_label("θ2 ("), 61.0)
    wait_until(lambda: abs(state_in(student)["q"][1] - 61.0 * DEG) < 1e-12, 30, "mirrored")
    second = LectureClient(app.port, presenter_path(app.lecture.presenter_url))
    try:
        second.html_with("lecture-presenter", timeout=120)
        wait_until(lambda: abs(state_in(second)["q"][1] - 61.0 * DEG) < 1e-12, 30, "caught up")
        # ... and with the presenter's lesson step too: the mirror opens that step in a
        # window that has just joined after its first redraw, and a move made before
        # then can be written over by the step's preset (docs/lecture.md, "The mirror").
        wait_until(lambda: _caught_up_with_the_lesson(app), 30, "lesson caught up")
        second.set_value(second.uuid_for_label("θ2 ("), -20.0)  # now the second one drives
        for client in (student, presenter):
            wait_until(lambda c=client: abs(state_in(c)["q"][1] + 20.0 * DEG) < 1e-12, 30)
    finally:
        second.close()
    wait_until(lambda: len(app.lecture.presenters) == 1, 30)
    assert abs(state_in(student)["q"][1] + 20.0 * DEG) < 1e-12
