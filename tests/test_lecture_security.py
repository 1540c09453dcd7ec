"""A student cannot drive the presenter: raw websocket messages against a lecture server.

The server runs in this process (only the lecture feature, so it starts quickly),
so each test can assert on the presenter's and the students' session states
directly, besides what the raw clients are shown. A raw client sends what no
browser would: other clients' handle uuids, ``update_cb`` replacements, NaN and
inf, share-URL requests, a wrong presenter key.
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

from app.server import LabApp
from app.state import ArmState

DEG = math.pi / 180.0


@pytest.fixture(scope="module")
def app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LabApp]:
    db = tmp_path_factory.mktemp("lecture") / "polls.sqlite3"
    with lecture_app(db, features=("app.features.lecture:install",)) as running:
        yield running


@pytest.fixture(scope="module")
def presenter(app: LabApp) -> Iterator[LectureClient]:
    client = LectureClient(app.port, presenter_path(app.lecture.presenter_url))
    client.html_with("lecture-presenter", timeout=60)
    yield client
    client.close()


def _session(app: LabApp, client_count_before: int, timeout: float = 60.0) -> Any:
    wait_until(lambda: len(app.sessions) > client_count_before, timeout, "a new session")
    return app.sessions[max(app.sessions)]


@pytest.fixture
def student(app: LabApp, presenter: LectureClient) -> Iterator[LectureClient]:
    client = LectureClient(app.port, "/")
    client.html_with("lecture-status", timeout=60)
    yield client
    client.close()


def presenter_session(app: LabApp) -> Any:
    (panel,) = app.lecture.presenters.values()
    return panel.session


def student_session(app: LabApp, client: LectureClient) -> Any:
    """The session of the raw client ``client`` (the newest student whose slider uuid matches)."""
    uuid = client.uuid_for_label("θ1 (")
    for panel in list(app.lecture.students.values()):
        if panel.session.controls.sliders["q1"]._impl.uuid == uuid:
            return panel.session
    raise LookupError("no session for this client")


def move_presenter(presenter: LectureClient, app: LabApp, degrees: float) -> ArmState:
    """Move the presenter's θ1 slider as its browser would; wait until its state has it."""
    presenter.set_value(presenter.uuid_for_label("θ1 ("), degrees)
    session = presenter_session(app)
    wait_until(lambda: abs(session.state.q[0] - degrees * DEG) < 1e-12, 20, "presenter moved")
    return session.state


def follows(app: LabApp, client: LectureClient) -> bool:
    content = client.html_with("lecture-status")
    return attribute(content, "data-following") == "1"


# ----------------------------------------------------------------------------- roles


def test_only_the_right_key_gets_presenter_controls(app: LabApp, presenter: LectureClient) -> None:
    key_path = presenter_path(app.lecture.presenter_url)
    assert "Ask the class" in presenter.labels()
    assert attribute(presenter.html_with("lecture-presenter"), "data-mode") == "follow"

    wrong = [
        "/",
        "/presenter/",
        "/presenter/not-the-key",
        key_path[:-1] + ("A" if key_path[-1] != "A" else "B"),  # one character off
        key_path + "x",
        key_path.upper() if key_path.upper() != key_path else key_path.lower(),
    ]
    clients = [LectureClient(app.port, path) for path in wrong]
    try:
        for client in clients:
            client.html_with("lecture-status", timeout=60)  # a student's banner
            assert "Ask the class" not in client.labels()
            assert "Reveal the answer" not in client.labels()
            assert not client.html_containing('data-testid="lecture-presenter"')
        assert len(app.lecture.presenters) == 1
    finally:
        for client in clients:
            client.close()


# ----------------------------------------------------------------------------- mirror


def test_presenter_changes_reach_a_following_student(
    app: LabApp, presenter: LectureClient, student: LectureClient
) -> None:
    state = move_presenter(presenter, app, 47.0)
    wait_until(lambda: state_in(student)["q"] == list(state.q), 20, "student mirrored")
    assert follows(app, student)
    shown = student.props(student.uuid_for_label("θ1 ("))["value"]
    assert math.isclose(shown, 47.0, rel_tol=1e-9)


def test_detach_then_refollow_takes_the_presenter_state_at_once(
    app: LabApp, presenter: LectureClient, student: LectureClient
) -> None:
    start = move_presenter(presenter, app, 20.0)
    wait_until(lambda: state_in(student)["q"] == list(start.q), 20, "student mirrored")

    student.click("Explore on my own")
    wait_until(lambda: not follows(app, student), 20, "student detached")
    moved = move_presenter(presenter, app, 65.0)
    time.sleep(0.5)  # a wrong mirror update would have arrived by now
    assert state_in(student)["q"] == list(start.q)

    student.click("Follow the presenter")
    wait_until(lambda: follows(app, student), 20, "student follows again")
    wait_until(lambda: state_in(student)["q"] == list(moved.q), 20, "student caught up")


def test_touching_a_slider_while_following_detaches_and_keeps_the_move(
    app: LabApp, presenter: LectureClient, student: LectureClient
) -> None:
    before = move_presenter(presenter, app, 10.0)
    wait_until(lambda: state_in(student)["q"] == list(before.q), 20, "student mirrored")

    student.set_value(student.uuid_for_label("θ2 ("), -30.0)
    wait_until(lambda: not follows(app, student), 20, "student detached")
    wait_until(lambda: abs(state_in(student)["q"][1] - (-30.0 * DEG)) < 1e-12, 20, "own move")
    assert presenter_session(app).state == before

    after = move_presenter(presenter, app, 33.0)
    time.sleep(0.5)
    assert state_in(student)["q"][0] == before.q[0] != after.q[0]


def test_explore_freely_releases_the_class_and_follow_me_brings_it_back(
    app: LabApp, presenter: LectureClient, student: LectureClient
) -> None:
    group = presenter.uuid_for_label("Students")
    presenter.set_value(group, "Release the class")
    wait_until(lambda: not follows(app, student), 20, "class released")
    assert app.lecture.mode == "explore"
    # The presenter's buttons say which mode is on.
    wait_until(lambda: presenter.props(group).get("label") == "Students: explore", 20, "label")
    held = state_in(student)
    moved = move_presenter(presenter, app, -75.0)
    time.sleep(0.5)
    assert state_in(student) == held

    presenter.set_value(group, "Follow me")
    wait_until(lambda: follows(app, student), 20, "class follows")
    wait_until(lambda: state_in(student)["q"] == list(moved.q), 20, "caught up")
    assert app.lecture.mode == "follow"
    wait_until(lambda: presenter.props(group).get("label") == "Students: follow me", 20, "label")


# ----------------------------------------------------------------------------- attacks


def test_a_student_naming_presenter_handles_changes_nothing(
    app: LabApp, presenter: LectureClient, student: LectureClient
) -> None:
    before = move_presenter(presenter, app, 12.0)
    polls_before = app.lecture.polls.current
    for label in ("θ1 (", "θ2 (", "m1 (", "Students", "Ask the class", "Projector mode"):
        uuid = presenter.uuid_for_label(label)
        student.set_value(uuid, "Release the class" if label == "Students" else 99.0)
        student.send({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": True}})
    time.sleep(1.0)
    assert presenter_session(app).state == before
    assert app.lecture.mode == "follow"
    assert app.lecture.polls.current == polls_before
    assert presenter_session(app).client.client_id in app.lecture.presenters
    assert follows(app, student)  # its own GUI was not touched either


def test_update_cb_replacement_is_dropped_and_controls_keep_working(
    app: LabApp, presenter: LectureClient, student: LectureClient
) -> None:
    dropped = sum(app.lecture.guard.dropped.values())
    own = student.uuid_for_label("θ1 (")
    theirs = presenter.uuid_for_label("θ1 (")
    for uuid in (own, theirs):
        for updates in (
            {"update_cb": []},
            {"value": 5.0, "update_cb": []},
            {"_impl": None},
            {"disabled": True},
            {"sync_cb": None},
        ):
            student.send({"type": "GuiUpdateMessage", "uuid": uuid, "updates": updates})
    wait_until(
        lambda: sum(app.lecture.guard.dropped.values()) >= dropped + 10, 20, "all 10 dropped"
    )
    session = student_session(app, student)
    assert len(session.controls.sliders["q1"]._impl.update_cb) >= 1
    assert len(presenter_session(app).controls.sliders["q1"]._impl.update_cb) >= 1
    assert session.controls.sliders["q1"].disabled is False

    # The presenter still drives the class, and the student's own slider still works.
    state = move_presenter(presenter, app, 28.0)
    wait_until(lambda: state_in(student)["q"] == list(state.q), 20, "still mirrored")
    student.set_value(own, -40.0)
    wait_until(lambda: abs(session.state.q[0] - (-40.0 * DEG)) < 1e-12, 20, "own slider works")
    assert presenter_session(app).state == state


def test_nan_and_inf_are_dropped_before_any_callback(
    app: LabApp, presenter: LectureClient, student: LectureClient
) -> None:
    before = move_presenter(presenter, app, 15.0)
    wait_until(lambda: state_in(student)["q"] == list(before.q), 20, "student mirrored")
    session = student_session(app, student)
    dropped = sum(app.lecture.guard.dropped.values())
    for label in ("θ1 (", "θ\u03072 (", "m1 (", "g ("):
        for bad in (math.nan, math.inf, -math.inf):
            student.set_value(student.uuid_for_label(label), bad)
            student.set_value(presenter.uuid_for_label(label), bad)
    wait_until(
        lambda: sum(app.lecture.guard.dropped.values()) >= dropped + 24, 20, "all 24 dropped"
    )
    assert session.state == before  # nothing reached the student's callbacks
    assert follows(app, student)  # a dropped message is not a touch
    assert presenter_session(app).state == before
    for s in (session.state, presenter_session(app).state):
        assert all(math.isfinite(x) for x in (*s.q, *s.qd, *s.qdd))


def test_share_url_requests_are_refused_and_the_server_keeps_serving(
    app: LabApp, presenter: LectureClient, student: LectureClient
) -> None:
    refusals = app.lecture.guard.share_url_refusals
    student.send({"type": "ShareUrlRequest"})
    student.send({"type": "ShareUrlDisconnect"})
    wait_until(lambda: app.lecture.guard.share_url_refusals == refusals + 2, 20, "refused")
    assert getattr(app.server, "_share_tunnel", None) is None
    assert not any(m.get("type") == "ShareUrlUpdated" for m in list(student.messages))

    state = move_presenter(presenter, app, 71.0)
    wait_until(lambda: state_in(student)["q"] == list(state.q), 20, "still serving")
    newcomer = LectureClient(app.port, "/")
    try:
        newcomer.html_with("lecture-status", timeout=60)
        wait_until(lambda: state_in(newcomer)["q"] == list(state.q), 20, "newcomer follows")
    finally:
        newcomer.close()


def test_students_cannot_change_shared_controls(
    app: LabApp, presenter: LectureClient, student: LectureClient
) -> None:
    shared = app.server.gui.add_number("shared probe", 1.0)
    try:
        uuid = shared._impl.uuid
        wait_until(lambda: uuid in student.gui, 20, "shared control seen")
        student.set_value(uuid, 7.0)
        time.sleep(0.5)
        assert shared.value == 1.0
        presenter.set_value(uuid, 3.0)
        wait_until(lambda: shared.value == 3.0, 20, "a presenter may")
    finally:
        shared.remove()


def test_malformed_frames_close_only_the_sender(
    app: LabApp, presenter: LectureClient, student: LectureClient
) -> None:
    rogue = LectureClient(app.port, "/")
    try:
        rogue.html_with("lecture-status", timeout=60)
        rogue.ws.send(b"\x00\xff not msgpack")
        rogue.send({"type": "GuiUpdateMessage", "uuid": 5, "updates": "nope"})
    finally:
        rogue.close()
    state = move_presenter(presenter, app, -12.0)
    wait_until(lambda: state_in(student)["q"] == list(state.q), 20, "others unaffected")
