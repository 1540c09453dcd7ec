"""A lecture on another arm (``--lecture --arm planar3``): every browser is a robot
room, the presenter's room is mirrored into every following student's, a student who
touches a slider explores on their own, and "Follow the presenter" brings them back.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from typing import Any

import pytest
from test_lecture_support import (
    LectureClient,
    attribute,
    lecture_app,
    presenter_path,
    wait_until,
)

from app.features.lecture.student import FOLLOW_LABEL
from app.server import LabApp


@pytest.fixture(scope="module")
def app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LabApp]:
    folder = tmp_path_factory.mktemp("robot-lecture")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("RDL_PROGRESS_DB", str(folder / "progress.sqlite3"))
        with lecture_app(folder / "polls.sqlite3", arm="planar3") as running:
            yield running


def _room_state(client: LectureClient) -> dict[str, Any]:
    content = client.html_with("state", timeout=60)
    return {key: json.loads(attribute(content, f"data-{key}")) for key in ("q", "qd", "arm")}


def _following(client: LectureClient) -> bool:
    return attribute(client.html_with("lecture-status"), "data-following") == "1"


def _rooms_of(app: LabApp) -> tuple[Any, list[Any]]:
    presenters = [app.rooms[c] for c in list(app.lecture.presenters) if c in app.rooms]
    students = [app.rooms[c] for c in list(app.lecture.students) if c in app.rooms]
    assert len(presenters) == 1
    return presenters[0], students


def test_the_presenters_room_is_mirrored_and_a_touch_detaches(app: LabApp) -> None:
    with (
        LectureClient(app.port, presenter_path(app.lecture.presenter_url)) as presenter,
        LectureClient(app.port, "/") as student,
    ):
        presenter.html_with("lecture-presenter", timeout=120)
        student.html_with("lecture-status", timeout=120)
        wait_until(lambda: len(app.lecture.students) == 1 and len(app.rooms) == 2, 60, "rooms")
        _room, (student_room,) = _rooms_of(app)
        assert _room_state(student)["arm"]["key"] == "planar3"
        assert "Arm" not in student.labels()  # the class shares one arm: no chooser
        assert _following(student)

        # The presenter turns joint 3: the student's room follows, through its sliders.
        presenter.set_value(presenter.uuid_of("θ3 (deg)"), 75.0)
        wait_until(
            lambda: math.isclose(student_room.state.q[2], math.radians(75.0)), 30, "mirrored"
        )
        wait_until(
            lambda: math.isclose(_room_state(student)["q"][2], math.radians(75.0)), 30, "drawn"
        )

        # The student takes θ1: exploring now, and the presenter's next move stays away.
        student.set_value(student.uuid_of("θ1 (deg)"), 10.0)
        student.wait_html("lecture-status", lambda c: 'data-following="0"' in c)
        wait_until(lambda: math.isclose(student_room.state.q[0], math.radians(10.0)), 30, "own")
        presenter.set_value(presenter.uuid_of("θ3 (deg)"), 20.0)
        wait_until(
            lambda: math.isclose(app.lecture.mirror.snapshot.state.q[2], math.radians(20.0)),
            30,
            "published",
        )
        assert math.isclose(student_room.state.q[2], math.radians(75.0))
        assert math.isclose(student_room.state.q[0], math.radians(10.0))

        # Following again takes the presenter's arm at once.
        student.click(FOLLOW_LABEL)
        student.wait_html("lecture-status", lambda c: 'data-following="1"' in c)
        wait_until(lambda: student_room.state == app.lecture.mirror.snapshot.state, 30, "caught up")
        assert math.isclose(_room_state(student)["q"][2], math.radians(20.0))


def test_a_presenter_motion_reaches_the_class(app: LabApp) -> None:
    """The presenter lets the arm swing: the students' rooms move with it."""
    with (
        LectureClient(app.port, presenter_path(app.lecture.presenter_url)) as presenter,
        LectureClient(app.port, "/") as student,
    ):
        presenter.html_with("lecture-presenter", timeout=120)
        student.html_with("lecture-status", timeout=120)
        wait_until(lambda: len(app.lecture.students) >= 1, 60, "student")
        presenter_room, students = _rooms_of(app)
        start = presenter_room.state.q
        presenter.click("Let it swing")
        wait_until(lambda: presenter_room.state.q != start, 30, "swinging")
        wait_until(
            lambda: any(s.state.q != start and not s.closed for s in students), 30, "mirrored"
        )
        presenter.click("Pause")
