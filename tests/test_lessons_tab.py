"""The lessons feature without a browser: start-up reporting, the preset path into the
state, and a real server session driven over the websocket with values a browser
would never send (the server must refuse them and keep going)."""

from __future__ import annotations

import math
import os
import textwrap
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from app.features.lessons import tab as lesson_tab
from app.features.lessons.loader import load_lesson
from app.features.lessons.progress import ProgressStore, new_student_id
from app.resources import data_dir
from app.state import ArmState, ViewOptions
from app.views.inertia import BOX_OPTION

GOOD = textwrap.dedent(
    """
    title = "Fine"
    [[steps]]
    title = "One"
    text = "Text."
    """
)


class FakeApp:
    """What install() needs from LabApp: a config and on_session."""

    def __init__(self, lesson: str | None = None) -> None:
        self.config = type("Config", (), {"lesson": lesson})()
        self.hooks: list[Any] = []

    def on_session(self, hook: Any) -> Any:
        self.hooks.append(hook)
        return hook


def test_install_reports_broken_lessons_the_same_way_and_loads_the_rest(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    lessons = tmp_path / "lessons"
    lessons.mkdir()
    (lessons / "01_fine.toml").write_text(GOOD, encoding="utf-8")
    (lessons / "02_broken.toml").write_text(GOOD.replace('title = "One"\n', ""), encoding="utf-8")
    (lessons / "03_also_fine.toml").write_text(GOOD, encoding="utf-8")
    monkeypatch.setenv("RDL_LESSONS_DIR", str(lessons))
    monkeypatch.setenv("RDL_PROGRESS_DB", str(tmp_path / "p.sqlite3"))
    app = FakeApp(lesson="nope")
    lesson_tab.install(app)
    app.lessons_loader.join(120)
    err = capsys.readouterr().err
    assert "lesson error: lessons/02_broken.toml: step 1: title: missing" in err
    assert "There is no lesson called “nope”" in err
    assert [x.lesson_id for x in app.lessons.lessons] == ["01_fine", "03_also_fine"]
    assert len(app.hooks) == 1


def test_unwritable_store_falls_back_to_memory_with_a_notice(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    catalogue = lesson_tab.build_catalogue(
        directory=data_dir("lessons"), store_path=blocker / "sub" / "p.sqlite3"
    )
    assert any("Progress cannot be saved" in n for n in catalogue.notices)
    sid = new_student_id()
    catalogue.store.set_position(sid, "01_why_dynamics", 2)  # still works for this run
    assert catalogue.store.position(sid, "01_why_dynamics").step == 2


def test_start_lesson_is_found_by_name() -> None:
    catalogue = lesson_tab.build_catalogue(directory=data_dir("lessons"), store_path=":memory:")
    assert catalogue.start_lesson is None
    catalogue = lesson_tab.build_catalogue(
        directory=data_dir("lessons"), store_path=":memory:", lesson="general_form"
    )
    assert catalogue.start_lesson is not None
    assert catalogue.start_lesson.lesson_id == "07_general_form"


def test_apply_preset_sets_the_inputs_and_keeps_other_feature_options() -> None:
    lesson = load_lesson(data_dir("lessons") / "03_inertia_tensor.toml")
    box_step = lesson.steps[0]
    start = ArmState.default().replace(
        view=ViewOptions().with_option("fbd.exploded", True).with_terms(["gravity"])
    )
    state = lesson_tab.apply_preset_to_state(start, box_step.preset)
    p = box_step.preset
    assert (state.q, state.qd, state.qdd, state.params) == (p.q, p.qd, p.qdd, p.params)
    assert state.view.mode == "inertia_box"
    assert state.view.visible_terms == frozenset(p.terms)
    assert state.view.option(BOX_OPTION) == (2.0, 0.4, 0.3, 0.2)
    assert state.view.option("fbd.exploded") is True
    # A later step without a box removes it again.
    arm_step = lesson.steps[-1]
    state = lesson_tab.apply_preset_to_state(state, arm_step.preset)
    assert state.view.option(BOX_OPTION) is None and state.view.mode == "arm"
    assert state.q == (30 * math.pi / 180, 45 * math.pi / 180)


# ------------------------------------------------------------------ a real server session


@pytest.fixture(scope="module")
def lab(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    from app.config import AppConfig
    from app.server import start

    db = tmp_path_factory.mktemp("tab") / "progress.sqlite3"
    saved = os.environ.get("RDL_PROGRESS_DB")
    os.environ["RDL_PROGRESS_DB"] = str(db)
    app = start(
        AppConfig(
            host="127.0.0.1",
            port=0,
            verbose=False,
            lesson="why_dynamics",
            features=("app.features.lessons.tab:install",),
        )
    )
    try:
        assert app.wait_ready(120)
        app.lessons_loader.join(120)  # the lessons load after the server is ready
        assert not app.lessons_loader.is_alive()
        yield app
    finally:
        app.stop()
        if saved is None:
            os.environ.pop("RDL_PROGRESS_DB", None)
        else:
            os.environ["RDL_PROGRESS_DB"] = saved


def _eventually(condition: Any, timeout: float = 15.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise TimeoutError("condition not met")
        time.sleep(0.02)


def _connect(lab: Any, stored_id: str | bool | None) -> tuple[Any, Any, Any]:
    """A raw client; it answers the student-id request with ``stored_id`` (False: never)."""
    from browser_support import RawViserClient

    before = set(lab.sessions)
    client = RawViserClient(lab.url)
    _eventually(lambda: bool(set(lab.sessions) - before))
    session = lab.sessions[(set(lab.sessions) - before).pop()]
    if stored_id is not False:

        def request() -> dict[str, Any] | None:
            for m in list(client.messages):
                if m.get("type") == "LocalStorageGetItemRequestMessage":
                    return m
            return None

        _eventually(lambda: request() is not None)
        message = request()
        assert message is not None and message["key"] == lesson_tab.STORAGE_KEY
        client.send(
            {
                "type": "LocalStorageGetItemResponseMessage",
                "value": stored_id,
                "error": None,
                "request_uuid": message["request_uuid"],
            }
        )
    _eventually(lambda: lesson_tab.tab_of(session) is not None)
    tab = lesson_tab.tab_of(session)
    return client, session, tab


def test_a_stored_id_restores_and_garbage_is_refused(lab: Any) -> None:
    sid = new_student_id()
    store: ProgressStore = lab.lessons.store
    store.set_position(sid, "01_why_dynamics", 3)
    client, session, tab = _connect(lab, sid)
    try:
        _eventually(lambda: tab.student_id == sid and tab.step_index == 3)
        assert tab.active and tab.lesson.lesson_id == "01_why_dynamics"
        step = tab.lesson.steps[3]
        _eventually(lambda: session.state.qd == step.preset.qd)
        nav = client.uuid_for_label("Step")
        before = (tab.step_index, session.state)
        for junk in ("<script>alert(1)</script>", "Next", 12, None, "◀ Previous" * 50):
            client.set_value(nav, junk)
        time.sleep(0.5)
        assert (tab.step_index, session.state) == before
        client.set_value(nav, "Next ▶")
        _eventually(lambda: tab.step_index == 4)
        assert store.position(sid, "01_why_dynamics").step == 4
    finally:
        client.close()


def test_an_invalid_stored_id_is_replaced(lab: Any) -> None:
    client, _session, tab = _connect(lab, "x" * 100_000)
    try:
        _eventually(lambda: tab.student_id is not None)
        assert tab.student_id != "x" * 100_000 and len(tab.student_id) == 32
        _eventually(
            lambda: any(
                m.get("type") == "LocalStorageSetItemMessage" and m.get("value") == tab.student_id
                for m in list(client.messages)
            )
        )
    finally:
        client.close()


def test_choice_exercise_over_the_wire(lab: Any) -> None:
    client, session, tab = _connect(lab, new_student_id())
    try:
        _eventually(lambda: tab.student_id is not None and tab.active)
        last = len(tab.lesson.steps) - 1
        tab.go_to(last)
        ex = tab.lesson.steps[last].exercise
        assert ex is not None and ex.kind == "choice"
        pick = client.uuid_for_label("Pick one")
        for junk in ("Z", "AB", "", 0, "<b>"):
            client.set_value(pick, junk)
        time.sleep(0.5)
        assert not tab.solved
        wrong = "ABCD"[(ex.correct_index + 1) % len(ex.options)]
        client.set_value(pick, wrong)
        _eventually(lambda: bool(client.html_containing('data-status="wrong"')))
        client.set_value(pick, "ABCD"[ex.correct_index])
        _eventually(lambda: tab.solved)
        record = lab.lessons.store.answer(tab.student_id, tab.lesson.lesson_id, last)
        assert record.solved and record.attempts == 2
        # A huge "number" sent for a numeric exercise is refused in words, not a crash.
        lesson2 = next(x for x in lab.lessons.lessons if x.name == "newton_euler")
        tab.open_lesson(lesson2, 4)
        assert tab.lesson.steps[4].exercise.kind == "numeric"
        client.set_value(client.uuid_for_label("Your answer"), "9" * 100_000)  # the longest
        client.set_value(client.uuid_for_label("Check"), True)
        _eventually(lambda: bool(client.html_containing('data-status="invalid"')))
        (shown,) = client.html_containing('data-status="invalid"')
        assert "is not a number" in shown and len(shown) < 2000
        record = lab.lessons.store.answer(tab.student_id, lesson2.lesson_id, 4)
        assert record.last_status == "invalid" and record.attempts == 0
        assert len(record.last_answer) <= 1000 and not session.closed
    finally:
        client.close()


def test_no_local_storage_still_gives_a_working_tab(lab: Any, monkeypatch: Any) -> None:
    monkeypatch.setattr(lesson_tab, "_LOCAL_STORAGE_TIMEOUTS_S", (0.25, 0.25))
    client, _session, tab = _connect(lab, False)
    try:
        _eventually(lambda: tab.student_id is not None)
        _eventually(lambda: bool(client.html_containing("blocks local storage")))
        assert tab.active and tab.lesson.lesson_id == "01_why_dynamics"
    finally:
        client.close()


def test_a_browser_that_answers_late_keeps_its_student_id(lab: Any, monkeypatch: Any) -> None:
    """The first request times out unanswered (a busy browser); the second is answered."""
    monkeypatch.setattr(lesson_tab, "_LOCAL_STORAGE_TIMEOUTS_S", (0.3, 20.0))
    sid = new_student_id()
    lab.lessons.store.set_position(sid, "01_why_dynamics", 2)
    client, _session, tab = _connect(lab, False)
    try:

        def requests() -> list[dict[str, Any]]:
            return [
                m
                for m in list(client.messages)
                if m.get("type") == "LocalStorageGetItemRequestMessage"
            ]

        _eventually(lambda: len(requests()) == 2)
        assert tab.student_id is None  # still asking, no new id yet
        client.send(
            {
                "type": "LocalStorageGetItemResponseMessage",
                "value": sid,
                "error": None,
                "request_uuid": requests()[1]["request_uuid"],
            }
        )
        _eventually(lambda: tab.student_id == sid and tab.step_index == 2)
        assert tab.active and not client.html_containing("blocks local storage")
    finally:
        client.close()


def test_torque_numbers_hide_while_a_torque_exercise_is_open(lab: Any) -> None:
    from app.views.panels import VALUES_HIDDEN_OPTION

    client, session, tab = _connect(lab, new_student_id())
    try:
        _eventually(lambda: tab.student_id is not None and tab.active)
        lesson4 = next(x for x in lab.lessons.lessons if x.name == "free_body_diagram")
        last = len(lesson4.steps) - 1
        tab.open_lesson(lesson4, last)
        assert tab.instance is not None and tab.instance.exercise.quantity == "tau2"
        assert session.state.view.option(VALUES_HIDDEN_OPTION) is True
        _eventually(lambda: bool(client.html_containing('data-testid="values-hidden"')))
        assert not client.html_containing('data-testid="tau2-total"')
        # The student's own arm: tau2 = m2 g lc2 cos(theta1 + theta2) at rest, by hand.
        s = session.state
        p = s.params
        tau2 = p.m2 * p.g * p.lc2 * math.cos(s.q[0] + s.q[1])
        client.set_value(client.uuid_for_label("Your answer"), f"{tau2:.5f}")
        client.set_value(client.uuid_for_label("Check"), True)
        _eventually(lambda: tab.solved)
        _eventually(lambda: not session.state.view.option(VALUES_HIDDEN_OPTION, False))
        _eventually(lambda: bool(client.html_containing('data-testid="tau2-total"')))
        # Leaving the lesson never leaves the numbers hidden.
        tab.go_to(0)
        tab.go_to(last)  # solved: stays visible
        assert not session.state.view.option(VALUES_HIDDEN_OPTION, False)
    finally:
        client.close()


def test_the_lesson_step_is_part_of_the_state(lab: Any) -> None:
    """ArmState.lesson says which step the page shows: opening, moving, Reset, leaving."""
    from app.state import LessonPosition

    client, session, tab = _connect(lab, new_student_id())
    try:
        _eventually(lambda: tab.student_id is not None and tab.active)
        lesson = lab.lessons.lessons[1]
        recomputes: list[Any] = []
        session.add_view(
            type("Spy", (), {"update": lambda self, s, d, p: recomputes.append(s)})(), draw=False
        )
        tab.open_lesson(lesson, 2)
        assert session.state.lesson == LessonPosition(lesson.lesson_id, 2)
        assert len(recomputes) == 1  # the preset and the step: one change, one redraw
        tab.go_to(1)
        assert session.state.lesson == LessonPosition(lesson.lesson_id, 1)
        session.reset()  # the arm goes back, the page stays on its step
        assert session.state.lesson == LessonPosition(lesson.lesson_id, 1)
        assert session.state.q == type(session.state)().q
        tab.explore()
        assert session.state.lesson is None
        assert not tab.active
    finally:
        client.close()


def test_a_step_on_another_arm_opens_the_room_and_refuses_junk(lab: Any) -> None:
    """Lesson 7's three-link steps, over the wire: the page becomes the planar3 room with
    the lesson panel; junk answers and step values change nothing; a wrong then a right
    answer are stored; Previous from the first room step brings the 2-link house back
    at the step before."""
    from app.features.lessons.room_panel import RoomLesson

    sid = new_student_id()
    client, session, tab = _connect(lab, sid)
    try:
        _eventually(lambda: tab.student_id == sid)
        lesson7 = next(x for x in lab.lessons.lessons if x.name == "general_form")
        first = next(i for i, s in enumerate(lesson7.steps) if s.preset.arm == "planar3")
        tab.open_lesson(lesson7, first + 1)  # a numeric exercise on planar3
        client_id = session.client.client_id
        _eventually(lambda: client_id in lab.rooms and "lesson" in lab.rooms[client_id].features)
        room = lab.rooms[client_id]
        panel: RoomLesson = room.features["lesson"]
        assert room.key == "planar3" and panel.step_index == first + 1
        assert room.state.hidden == "christoffel"
        instance = panel.instance
        assert instance is not None and instance.preset.arm == "planar3"
        assert room.state.q == instance.preset.q  # the student's own drawn pose
        before = (panel.step_index, room.state)
        nav = client.uuid_for_label("Step")
        for junk in ("<img src=x onerror=alert(1)>", "Next", 7, None, "Next ▶" * 40):
            client.set_value(nav, junk)
        answer, check = client.uuid_for_label("Your answer"), client.uuid_for_label("Check")
        for junk in ("9" * 100_000, "1e99999999", "<script>", "nan"):
            client.set_value(answer, junk)
            client.set_value(check, True)
        _eventually(lambda: bool(client.html_containing('data-status="invalid"')))
        time.sleep(0.3)
        assert (panel.step_index, room.state) == before and not room.closed
        record = lab.lessons.store.answer(sid, lesson7.lesson_id, first + 1)
        assert record is None or (record.attempts == 0 and len(record.last_answer) <= 1000)
        expected = instance.expected
        assert expected is not None
        client.set_value(answer, f"{-expected:.6f}")
        client.set_value(check, True)
        _eventually(lambda: bool(client.html_containing('data-status="wrong"')))
        client.set_value(answer, f"{expected:.6f}")
        client.set_value(check, True)
        _eventually(lambda: panel.solved)
        assert room.state.hidden == ""  # the numbers come back
        record = lab.lessons.store.answer(sid, lesson7.lesson_id, first + 1)
        assert record.solved and record.attempts == 2
        # Previous twice: the step before the room's first is on the lecture arm.
        panel.go_to(first)
        assert panel.step_index == first and room.state.hidden == ""
        time.sleep(1.1)  # one arm switch a second per browser
        panel.go_to(first - 1)
        _eventually(lambda: client_id in lab.sessions)
        back = lesson_tab.tab_of(lab.sessions[client_id])
        _eventually(lambda: back is not None and back.step_index == first - 1 and back.active)
        assert back.student_id == sid and back.lesson.lesson_id == lesson7.lesson_id
    finally:
        client.close()
