"""The robot room (app.features.robot): its state, its panels, and a room on a live server.

The numbers on the panels are compared with Pinocchio in tests/test_browser_robot.py;
here: the sliders' ranges and units, validation of what a browser sends, escaping,
one recompute per change, and switching arms over a raw websocket.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Iterator
from html import unescape as html_unescape
from typing import Any

import numpy as np
import pytest
from browser_support import RawViserClient

from app.config import AppConfig
from app.features.robot.model import TERMS as TERMS_5
from app.features.robot.model import (
    RobotState,
    joint_specs,
    recompute_robot,
)
from app.features.robot.panels import render_ledger, render_matrices, render_state
from app.physics import SerialArm
from app.robots import load_robot
from app.server import SWITCH_INTERVAL_S, LabApp, start
from app.viser_compat.colour import line_rgb

# ------------------------------------------------------------------ state and specs


def test_sliders_follow_the_joint_types_and_limits() -> None:
    scara = load_robot("scara")
    specs = {s.key: s for s in joint_specs(scara)}
    assert [specs[f"q{i}"].label for i in range(1, 5)] == [
        "θ1 (deg)",
        "θ2 (deg)",
        "d3 (m)",
        "θ4 (deg)",
    ]
    assert (specs["q3"].minimum, specs["q3"].maximum) == (0.0, 0.15)  # the quill's travel
    # a combining dot (U+0307) or two (U+0308) over the letter, as for θ̇ and θ̈
    assert specs["qd3"].label == "d\u03073 (m/s)"
    assert specs["qdd3"].label == "d\u03083 (m/s²)"
    elbow = load_robot("elbow3")
    q3 = {s.key: s for s in joint_specs(elbow)}["q3"]
    # ±2.6 rad is ±148.969...°: the slider ends are rounded inward to 0.1°
    assert (q3.minimum, q3.maximum) == (-148.9, 148.9)
    assert math.radians(q3.maximum) <= 2.6


def test_a_value_from_the_browser_is_checked_and_named() -> None:
    spec = {s.key: s for s in joint_specs(load_robot("elbow3"))}["q2"]
    assert spec.check(45) == pytest.approx(math.pi / 4)
    for bad, words in (
        (91.0, "θ2 must be between -90 and 90 deg"),
        (float("nan"), "θ2 must be a finite number"),
        ("1e9", "θ2 must be a number"),
        (True, "θ2 must be a number"),
    ):
        with pytest.raises(ValueError, match=words):
            spec.check(bad)


def test_the_state_holds_one_entry_per_joint() -> None:
    arm = load_robot("planar3")
    state = RobotState.default(arm)
    assert len(state.q) == len(state.qd) == len(state.qdd) == 3
    with pytest.raises(ValueError, match="q must have 3 entries"):
        state.replace(q=(0.1, 0.2))
    with pytest.raises(ValueError, match=r"qd\[1\] must be a finite number"):
        state.replace(qd=(0.1, float("inf"), 0.0))
    with pytest.raises(ValueError, match="unknown term"):
        state.replace(visible_terms=frozenset({"friction"}))
    # the default pose lies inside every joint's limits
    for spec in joint_specs(arm)[:3]:
        assert spec.minimum <= spec.display(state.q[spec.index]) <= spec.maximum


# ------------------------------------------------------------------ panels


def _hand_arm() -> SerialArm:
    """A 2-link planar arm built by hand, so its numbers can be written out here."""
    return SerialArm.planar(m=(2.0, 1.5), l=(0.8, 0.6), lc=(0.4, 0.3), I=(0.107, 0.045))


def test_the_ledger_shows_the_closed_form_of_the_lecture_for_two_links() -> None:
    arm = _hand_arm()
    q, qd, qdd = (math.radians(30), math.radians(45)), (1.0, 0.5), (0.5, 1.0)
    state = RobotState(arm, q, qd, qdd)
    html = render_ledger(state, recompute_robot(state))
    # eqs. 11-12 written out (CONVENTIONS): the Coriolis term of joint 1 is -2h θ̇1θ̇2
    m2, l1, lc2 = 1.5, 0.8, 0.3
    h = m2 * l1 * lc2 * math.sin(q[1])
    expected = -2.0 * h * qd[0] * qd[1]
    assert _value(html, "tau1-coriolis") == pytest.approx(expected, rel=1e-12)
    assert _value(html, "tau2-centripetal") == pytest.approx(h * qd[0] ** 2, rel=1e-12)
    assert _value(html, "tau1-centripetal") == pytest.approx(-h * qd[1] ** 2, rel=1e-12)
    assert _value(html, "tau2-coriolis") == pytest.approx(0.0, abs=1e-12)


def _value(html: str, test_id: str) -> float:
    start = html.index(f'data-testid="{test_id}" data-value="') + len(
        f'data-testid="{test_id}" data-value="'
    )
    return float(html[start : html.index('"', start)])


def test_joint_names_from_a_file_are_escaped() -> None:
    arm = _hand_arm()
    links = tuple(
        type(link)(**{**link.__dict__, "joint": f"<img src=x onerror=alert({k})>"})
        for k, link in enumerate(arm.links)
    )
    hostile = SerialArm(links, arm.gravity, arm.tip, name="<b>bold</b>")
    state = RobotState.default(hostile)
    derived = recompute_robot(state)
    for html in (render_ledger(state, derived), render_state(state, "x")):
        assert "<img" not in html and "<b>bold" not in html
    assert "&lt;img" in render_ledger(state, derived)


def test_the_matrices_show_h_and_the_coefficients() -> None:
    arm = load_robot("elbow3")
    state = RobotState.default(arm)
    derived = recompute_robot(state)
    html = render_matrices(state, derived)
    assert 'data-testid="christoffel"' in html
    assert html.count("<tr>") == 3 * 6  # h_ijk for j <= k: 6 per joint
    H = derived.split.H
    assert np.allclose(H, H.T) and np.all(np.linalg.eigvalsh(H) > 0)


# ------------------------------------------------------------------ a room on a live server


@pytest.fixture(scope="module")
def lab() -> Iterator[LabApp]:
    app = start(AppConfig(port=0, verbose=False, arm="elbow3", features=()))
    assert app.wait_ready(120)
    try:
        yield app
    finally:
        app.stop()


def _room(lab: LabApp, before: set[int]) -> Any:
    deadline = time.monotonic() + 30.0
    while True:
        new = set(lab.rooms) - before
        if new:
            return lab.rooms[min(new)]
        assert time.monotonic() < deadline, "no room was built"
        time.sleep(0.02)


def _uuid(client: RawViserClient, label: str) -> str:
    client.uuid_for_label(label)
    with client._lock:
        found = [u for u, p in client.gui.items() if p.get("label") == label]
    assert len(found) == 1, (label, found)
    return found[0]


def test_bad_values_get_a_message_and_change_nothing(lab: LabApp) -> None:
    before = set(lab.rooms)
    client = RawViserClient(f"http://127.0.0.1:{lab.port}")
    try:
        room = _room(lab, before)
        start_state, start_recomputes = room.state, room.recomputes
        slider = _uuid(client, "θ2 (deg)")
        client.set_value(slider, 500.0)
        client.wait_for(lambda: any("θ2 must be between" in h for h in client.html_containing("⚠")))
        assert room.state == start_state and room.recomputes == start_recomputes
        client.set_value(slider, 10.0)
        client.wait_for(lambda: room.state.q[1] == pytest.approx(math.radians(10.0)))
        time.sleep(0.2)
        with room.lock:
            assert room.recomputes == start_recomputes + 1  # one recompute per change
            assert room.state.q[0] == start_state.q[0] and room.state.q[2] == start_state.q[2]
    finally:
        client.close()


def _notified(client: RawViserClient, text: str) -> bool:
    with client._lock:
        return any("Notification" in str(m.get("type")) and text in str(m) for m in client.messages)


def test_switching_arms_builds_the_other_room_and_a_refused_arm_keeps_the_page(
    lab: LabApp,
) -> None:
    before = set(lab.rooms)
    client = RawViserClient(f"http://127.0.0.1:{lab.port}")
    try:
        room = _room(lab, before)
        lab.switch_arm(room.client, "no-such-arm")
        client.wait_for(lambda: _notified(client, "Cannot open no-such-arm"))
        assert lab.rooms.get(room.client.client_id) is room and not room.closed
        time.sleep(SWITCH_INTERVAL_S + 0.1)
        # a flood of switches: the first runs, the rest come too soon and are refused
        refused = lab.switches_refused
        for _ in range(50):
            lab.switch_arm(room.client, "planar3")
        assert lab.switches_refused - refused == 49
        client.wait_for(
            lambda: (r := lab.rooms.get(room.client.client_id)) is not None and r.key == "planar3"
        )
        time.sleep(SWITCH_INTERVAL_S + 0.1)
        lab.switch_arm(room.client, "scara")
        client.wait_for(
            lambda: (r := lab.rooms.get(room.client.client_id)) is not None and r.key == "scara"
        )
        assert room.closed
        assert lab.rooms[room.client.client_id].arm.n == 4
    finally:
        client.close()


def test_a_robot_file_of_ones_own_opens_even_without_its_meshes(tmp_path: Any) -> None:
    from app.robots import robot_path

    mine = tmp_path / "myarm.urdf"  # the meshes' relative paths do not resolve here
    mine.write_text(robot_path("planar3").read_text())
    app = start(AppConfig(port=0, verbose=False, arm="myarm", robot_path=str(mine), features=()))
    try:
        assert app.wait_ready(120)
        client = RawViserClient(f"http://127.0.0.1:{app.port}")
        try:
            room = _room(app, set())
            assert room.key == "myarm" and room.arm.n == 3
            client.wait_for(
                lambda: bool(client.html_containing("&quot;key&quot;: &quot;myarm&quot;"))
            )
            assert client.html_containing('data-testid="tau3-total"')
        finally:
            client.close()
    finally:
        app.stop()


def test_the_free_swing_plays_keeps_its_energy_and_pauses_for_a_slider(lab: LabApp) -> None:
    from app.physics.free_motion import free_acceleration

    before = set(lab.rooms)
    client = RawViserClient(f"http://127.0.0.1:{lab.port}")
    try:
        room = _room(lab, before)
        start = room.state
        client.set_value(_uuid(client, "θ2 (deg)"), 20.0)  # off the stops: ±90° shoulder
        client.wait_for(lambda: room.state.q[1] == pytest.approx(math.radians(20.0)))
        start = room.state
        room.play()
        client.wait_for(lambda: room.state.q != start.q, timeout=20)
        client.wait_for(lambda: bool(client.html_containing("E = T + V")), timeout=20)
        time.sleep(0.5)
        with room.lock:
            state = room.state
            # what is shown is the free motion: q̈ = −H⁻¹(C + G), so every τ_i is 0
            qdd = free_acceleration(room.arm, np.array(state.q), np.array(state.qd))
            np.testing.assert_allclose(state.qdd, qdd, atol=1e-9)
            for i in range(1, room.arm.n + 1):
                assert abs(room.derived.term(i, "total")) < 1e-9
        html = client.html_containing('data-testid="robot-motion"')[0]
        energy = float(html.split('data-energy="')[1].split('"')[0])
        first = float(html.split('data-start-energy="')[1].split('"')[0])
        if "reached its limit" not in html:
            assert energy == pytest.approx(first, abs=1e-4)
        client.set_value(_uuid(client, "θ1 (deg)"), 5.0)  # the student takes the arm
        client.wait_for(lambda: not room.playing)
        client.wait_for(lambda: room.state.q[0] == pytest.approx(math.radians(5.0)))
        room.back_to_start()
        assert room.state == start
    finally:
        client.close()


def test_a_motion_frame_does_not_undo_a_slider_move_whose_callback_has_not_run(
    lab: LabApp,
) -> None:
    """A motion frame writes every slider; one that lands between viser storing a
    student's move and the move's callback must not win over the move."""
    before = set(lab.rooms)
    client = RawViserClient(f"http://127.0.0.1:{lab.port}")
    try:
        room = _room(lab, before)
        slider = room.sliders["q1"]
        with room.lock:  # as a frame on the motion thread would
            client.set_value(_uuid(client, "θ1 (deg)"), 37.0)
            deadline = time.monotonic() + 30
            while float(slider.value) != 37.0:
                assert time.monotonic() < deadline, "the move never reached the slider"
                time.sleep(0.01)
            q = list(room.state.q)
            q[0] = math.radians(-11.0)
            room.set_state(room.state.replace(q=tuple(q)))  # the frame
            assert float(slider.value) == pytest.approx(-11.0)
        client.wait_for(lambda: room.state.q[0] == pytest.approx(math.radians(37.0)))
    finally:
        client.close()


def test_projector_mode_works_in_the_room(lab: LabApp) -> None:
    from app.features.lecture.projector import LARGE_TEXT_LABEL, projector_of

    before = set(lab.rooms)
    client = RawViserClient(f"http://127.0.0.1:{lab.port}")
    try:
        room = _room(lab, before)
        box = _uuid(client, LARGE_TEXT_LABEL)
        client.set_value(box, True)
        client.wait_for(lambda: bool(client.html_containing('data-rdl="projector"')))
        assert projector_of(room).on
        # the scene's lines are drawn thicker (the free-body arrows' node among them)
        assert room.scene_view.arrows.thickness > 3.0
        client.set_value(box, False)
        client.wait_for(lambda: not projector_of(room).on)
        assert room.scene_view.arrows.thickness == 3.0
    finally:
        client.close()


def test_lecture_mode_gets_no_arm_chooser() -> None:
    import types

    from app.features.robot import install

    hooks: list[Any] = []
    for lecture in (True, False):
        fake = types.SimpleNamespace(config=AppConfig(lecture=lecture), on_session=hooks.append)
        install(fake)
        assert len(hooks) == (0 if lecture else 1)


def test_arrows_have_their_shaft_and_head_and_a_zero_vector_draws_nothing() -> None:
    from app.features.robot.scene import arrows

    starts = np.array([[1.0, 2.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    vectors = np.array([[0.0, 2.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.5]])
    out = arrows(starts, vectors, head=0.1)
    assert out.shape == (9, 2, 3)
    shafts, lefts, rights = out[:3], out[3:6], out[6:]
    np.testing.assert_allclose(shafts[:, 0], starts)
    np.testing.assert_allclose(shafts[:, 1], starts + vectors)
    for k in (0, 2):  # both strokes start at the tip and point back along the shaft
        for stroke in (lefts[k], rights[k]):
            np.testing.assert_allclose(stroke[0], starts[k] + vectors[k])
            back = stroke[0] - stroke[1]
            # h back along the shaft and h/2 to the side: sqrt(1.25) h long at most
            assert float(back @ vectors[k]) > 0.0 and np.linalg.norm(back) <= 1.1181 * 0.1
    # the zero vector: all three segments have no length
    for segment in (shafts[1], lefts[1], rights[1]):
        np.testing.assert_allclose(segment[0], segment[1])


def test_each_kind_of_free_body_arrow_has_its_colour(lab: LabApp) -> None:
    from app.features.robot.scene import ARROW_KINDS
    from app.views.palette import hex_rgb

    before = set(lab.rooms)
    client = RawViserClient(f"http://127.0.0.1:{lab.port}")
    try:
        room = _room(lab, before)
        n = room.arm.n
        colours = np.asarray(room.scene_view.arrows.colors)
        points = np.asarray(room.scene_view.arrows.points)
        assert colours.shape[:2] == points.shape[:2] == (5 * 3 * n, 2)
        links = room.derived.links
        for j, (kind, (colour, _)) in enumerate(ARROW_KINDS.items()):
            block = slice(3 * n * j, 3 * n * (j + 1))
            # each kind's colour, as a line node must be sent it to show it
            assert (colours[block] == np.array(line_rgb(hex_rgb(colour)))).all()
            # the shafts of this kind start where its vectors act
            at = [w.p_joint if kind in ("f_in", "n_in") else w.p_com for w in links]
            np.testing.assert_allclose(points[block][:n, 0], np.array(at), atol=1e-6)
    finally:
        client.close()


def test_the_view_moves_back_and_aside_for_the_panels() -> None:
    from app.features.robot.room import FREE_SHARE_1920, uncovered_view

    position, look_at, up = np.array([0.0, 0.0, 4.0]), np.zeros(3), np.array([0.0, 1.0, 0.0])
    # a 1920 px window with the ordinary panels: the framing as made
    same = uncovered_view(position, look_at, up, 1920.0, 440.0, 320.0, 0.7, 1000.0)
    assert np.linalg.norm(np.array(same[0]) - position) < 0.2  # only the small shift aside
    # a 1024 px window leaving 426 px: back by the ratio of the free shares
    p, a = uncovered_view(position, look_at, up, 1024.0, 328.0, 270.0, 0.7, 700.0)
    distance = np.linalg.norm(np.array(p) - np.array(a))
    assert distance == pytest.approx(4.0 * FREE_SHARE_1920 / (426.0 / 1024.0))
    # the wider left panel: the camera moves left (−x), so the arm shows right of centre
    assert a[0] < 0.0 and p[0] == pytest.approx(a[0]) and a[1] == 0.0
    # and by half the panels' difference, in pixels at the arm's distance
    metres_per_px = 2.0 * distance * math.tan(0.35) / 700.0
    assert -a[0] == pytest.approx(0.5 * (328.0 - 270.0) * metres_per_px)


def _motion_attr(client: RawViserClient, name: str) -> str:
    html = client.html_containing('data-testid="robot-motion"')[0]
    return html.split(f'{name}="')[1].split('"')[0]


def test_the_torque_laws_drive_the_room_and_each_joints_terms_add_up_to_its_motor(
    lab: LabApp,
) -> None:
    from app.physics.free_motion import forward_acceleration

    before = set(lab.rooms)
    client = RawViserClient(f"http://127.0.0.1:{lab.port}")
    try:
        room = _room(lab, before)
        law = _uuid(client, "Torque law")
        # PD: q* = the pose now; then the sliders move away and the motors bring it back
        client.set_value(law, "PD control to a target q*")
        client.wait_for(lambda: room._control.mode == "pd")
        target = room.state.q
        client.set_value(_uuid(client, "Target q* = this pose"), True)
        client.wait_for(lambda: bool(client.html_containing("q* = (30.0°, 45.0°, −30.0°)")))
        client.set_value(_uuid(client, "θ2 (deg)"), 20.0)
        client.wait_for(lambda: room.state.q[1] == pytest.approx(math.radians(20.0)))
        client.set_value(_uuid(client, "Start the motion"), True)
        client.wait_for(lambda: room.playing)
        client.wait_for(lambda: float(_motion_attr(client, "data-t")) > 0.3, timeout=30)
        with room.lock:
            run, state = room.motion, room.state
            assert run is not None and run.mode == "pd"
            # what is shown is the driven motion: every joint's five terms add up to the
            # PD law's torque, and q̈ is the forward dynamics of that torque
            tau = np.array([room.derived.term(i, "total") for i in (1, 2, 3)])
            q, qd = np.array(state.q), np.array(state.qd)
            kp, kd = run.control.pd_gains(room.arm)  # 25 H_ii(q*) and 10 H_ii(q*)
            inertia = recompute_robot(RobotState(room.arm, target, (0.0,) * 3, (0.0,) * 3))
            np.testing.assert_allclose(kp, 25.0 * np.diag(inertia.split.H), rtol=1e-9)
            np.testing.assert_allclose(kd, 10.0 * np.diag(inertia.split.H), rtol=1e-9)
            expected = kp * (np.array(target) - q) - kd * qd + room.derived.split.G
            np.testing.assert_allclose(tau, expected, atol=1e-9)
            np.testing.assert_allclose(
                state.qdd, forward_acceleration(room.arm, q, qd, tau), atol=1e-9
            )
            for i in (1, 2, 3):
                parts = sum(room.derived.term(i, t) for t in TERMS_5)
                assert parts == pytest.approx(room.derived.term(i, "total"), abs=1e-9)
        work = float(_motion_attr(client, "data-work"))
        energy = float(_motion_attr(client, "data-energy"))
        start = float(_motion_attr(client, "data-start-energy"))
        assert work != 0.0
        assert energy - start == pytest.approx(work, abs=1e-3)  # E − E0 = W
        room.pause()

        # computed torque: tracks q_r(t); leaving G out of its model makes it miss
        client.set_value(law, "Computed torque: track q_r(t)")
        client.wait_for(lambda: room._control.mode == "computed" and not room.playing)
        client.set_value(_uuid(client, "Start the motion"), True)
        client.wait_for(lambda: float(_motion_attr(client, "data-t")) > 1.0, timeout=30)
        exact = max(abs(e) for e in json.loads(html_unescape(_motion_attr(client, "data-errors"))))
        assert exact < 0.02  # rad: the model is exact, only the start's offset decays
        assert room.scene_view.ghost.visible  # the reference is drawn
        client.set_value(_uuid(client, "leave out: gravity"), True)
        client.wait_for(lambda: "gravity" in room.motion.control.drop)
        t_drop = float(_motion_attr(client, "data-t"))
        client.wait_for(lambda: float(_motion_attr(client, "data-t")) > t_drop + 1.0, timeout=30)
        missed = max(abs(e) for e in json.loads(html_unescape(_motion_attr(client, "data-errors"))))
        assert missed > 2 * exact and missed > 1e-3
        room.pause()
        # the τ(t) plot holds the last frames' terms of the chosen joint
        data = room.plot.data
        assert len(data) == 7 and len(data[0]) > 10
        np.testing.assert_allclose(sum(data[1:6]), data[6], atol=1e-3)  # float32
    finally:
        client.close()


def test_a_bad_torque_law_is_refused_by_name(lab: LabApp) -> None:
    before = set(lab.rooms)
    client = RawViserClient(f"http://127.0.0.1:{lab.port}")
    try:
        room = _room(lab, before)
        client.set_value(_uuid(client, "Torque law"), "<b>fly</b>")
        client.wait_for(lambda: bool(client.html_containing("Torque law: unknown choice")))
        shown = client.html_containing("Torque law: unknown choice")[0]
        assert "<b>fly" not in shown  # escaped
        assert room._control.mode == "zero" and not room.playing
        client.set_value(_uuid(client, "Joint"), "joint 9")
        client.wait_for(lambda: bool(client.html_containing("Joint: unknown choice")))
        assert room._plot_joint == 1
    finally:
        client.close()


def test_a_slider_move_rewrites_the_ledger_rows_and_not_the_formulas() -> None:
    from app.features.robot.panels import ledger_parts

    arm = load_robot("arm6")
    state = RobotState.default(arm)
    parts = ledger_parts(state, recompute_robot(state))
    assert len(parts) == 1 + 2 * arm.n
    assert render_ledger(state, recompute_robot(state)) == "".join(parts)
    moved = state.replace(q=(state.q[0], state.q[1] + 0.3, *state.q[2:]))  # the shoulder
    after = ledger_parts(moved, recompute_robot(moved))
    heads = [0, *range(1, 2 * arm.n, 2)]  # the style and each joint's heading and formula
    rows = list(range(2, 2 * arm.n + 1, 2))
    assert all(parts[k] == after[k] for k in heads)
    assert all("<math" in parts[k] for k in heads[1:]) and not any(
        "<math" in p for p in after[2::2]
    )
    assert all(parts[k] != after[k] for k in rows)  # every torque depends on q2
    # hiding a term dims it in the formula: the heads change then
    hidden = moved.replace(visible_terms=moved.visible_terms - {"coriolis"})
    again = ledger_parts(hidden, recompute_robot(hidden))
    assert all(again[k] != after[k] for k in heads[1:])


def test_the_balance_table_checks_every_link_and_reads_tau_off_it() -> None:
    import re

    import pinocchio as pin
    from pin_support import pin_config, pin_model

    from app.features.robot.room import render_balance

    arm = load_robot("arm6")
    specs = {s.key: s for s in joint_specs(arm)}
    state = RobotState.default(arm).with_joint(specs["q3"], 0.7).with_joint(specs["qd5"], -1.2)
    page = render_balance(state, recompute_robot(state), None)
    # tau_i = b_i . N_{i-1,i} on screen equals Pinocchio's inverse dynamics of the URDF
    model, data = pin_model("arm6")
    q = pin_config(model, np.array(state.q))
    tau = pin.rnea(model, data, q, np.array(state.qd), np.array(state.qdd))
    shown = [float(v) for v in re.findall(r'data-testid="fbd-tau\d" data-value="([^"]+)"', page)]
    assert shown == pytest.approx(tau.tolist(), abs=1e-9)
    for i in range(1, arm.n + 1):
        row = re.search(rf'data-testid="balance-link{i}">(.*?)</tr>', page)
        assert row is not None
        force, moment = (float(x) for x in re.findall(r">([0-9.]+e[-+][0-9]+)\u00a0N", row[1]))
        assert force < 1e-9 and moment < 1e-9  # eqs. 1 and 3 hold to round-off
    # every number keeps its unit on its line; the key writes subscripts, not TeX
    assert "f<sub>i−1,i</sub>" in page and "C<sub>i</sub>" in page and "_{" not in page
    hidden = render_balance(state.replace(hidden="all"), recompute_robot(state), None)
    assert 'data-hidden="1">?</span>' in hidden and 'fbd-tau1" data-value' not in hidden
