"""The free-body drawing: what is drawn in the scene and listed in the panel is link_wrenches.

The view runs on a real viser server (no browser). Every expected vector comes from
``app.physics.link_wrenches`` / ``interpret`` / ``torque_terms`` called here, and the
drawn one is read back from the scene handles: arrow points in the link's frame,
turned into the world by the frame's pose, times the scale in N per metre.
"""

from __future__ import annotations

import json
import math
import re
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
import viser
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.features.fbd import (
    EXPLODED_OPTION,
    FBD_NAMES,
    FORCE_NAMES,
    MOMENT_NAMES,
    FbdView,
    fbd_label,
    interp_mode,
    preset_of_mode,
    preset_state,
    with_exploded,
    with_mode,
)
from app.physics import ArmParams, link_wrenches, torque_terms
from app.physics.interpretation import PRESETS, interpret, is_special_case, special_state
from app.state import ArmState, ViewOptions, recompute
from app.views.arrows import (
    ARC_SEGMENTS,
    MAX_SWEEP,
    MIN_SWEEP,
    arc_segments,
    label_anchor,
    label_box,
    layout_labels,
    nice_ceil,
)

finite = {"allow_nan": False, "allow_infinity": False}


class CountingScene:
    """A SceneApi stand-in that counts node creations and forwards everything."""

    def __init__(self, scene: viser.SceneApi) -> None:
        self._scene = scene
        self.created = 0

    def __getattr__(self, name: str) -> Any:
        attr = getattr(self._scene, name)
        if name.startswith("add_"):

            def counted(*args: Any, **kwargs: Any) -> Any:
                self.created += 1
                return attr(*args, **kwargs)

            return counted
        return attr


@pytest.fixture(scope="module")
def scene(server: viser.ViserServer) -> CountingScene:
    return CountingScene(server.scene)


@pytest.fixture(scope="module")
def view(scene: CountingScene) -> FbdView:
    return FbdView(scene, reach=1.4)  # type: ignore[arg-type]


@st.composite
def arm_params(draw: st.DrawFn) -> ArmParams:
    l1 = draw(st.floats(0.2, 1.6, **finite))
    l2 = draw(st.floats(0.2, 1.6, **finite))
    return ArmParams(
        m1=draw(st.floats(0.1, 20.0, **finite)),
        m2=draw(st.floats(0.1, 20.0, **finite)),
        l1=l1,
        l2=l2,
        lc1=l1 * draw(st.floats(0.0, 1.0, **finite)),
        lc2=l2 * draw(st.floats(0.0, 1.0, **finite)),
        I1=draw(st.floats(0.0, 2.0, **finite)),
        I2=draw(st.floats(0.0, 2.0, **finite)),
        g=draw(st.floats(0.0, 20.0, **finite)),
    )


pair = st.tuples(st.floats(-3.1, 3.1, **finite), st.floats(-3.1, 3.1, **finite))
rates = st.tuples(st.floats(-9.0, 9.0, **finite), st.floats(-9.0, 9.0, **finite))


def _screen_number(text: str) -> float:
    """A number as drawn: negative values carry U+2212, never an ASCII hyphen."""
    assert "-" not in text, f"ASCII hyphen in {text!r}"
    return float(text.replace("\u2212", "-"))


def fbd_state(p: ArmParams, q: Any, qd: Any, qdd: Any, exploded: bool = False) -> ArmState:
    view = ViewOptions(mode="fbd").with_option(EXPLODED_OPTION, exploded)
    return ArmState(q=q, qd=qd, qdd=qdd, params=p, view=view)


def frame_angle(frame: Any) -> float:
    """The rotation about z of a frame handle (it only ever turns about z)."""
    w, x, y, z = (float(c) for c in frame.wxyz)
    assert abs(x) < 1e-9 and abs(y) < 1e-9
    return 2.0 * math.atan2(z, w)


def to_world(frame: Any, local: Any) -> np.ndarray:
    a = frame_angle(frame)
    c, s = math.cos(a), math.sin(a)
    x, y, z = (float(v) for v in local)
    return np.asarray(frame.position, dtype=float) + np.array([c * x - s * y, s * x + c * y, z])


def turn(frame: Any, local: Any) -> np.ndarray:
    a = frame_angle(frame)
    c, s = math.cos(a), math.sin(a)
    x, y, z = (float(v) for v in local)
    return np.array([c * x - s * y, s * x + c * y, z])


def application_point(w: Any, name: str) -> np.ndarray:
    if name in ("f_in", "n_in"):
        return w.p_joint
    if name in ("f_out", "n_out"):
        return w.p_end
    return w.p_com


def panel_values(html: str, prefix: str = "fbd") -> dict[str, list[float]]:
    pattern = rf"data-testid=\"({prefix}[^\"]+)\" data-value='([^']+)'"
    return {m.group(1): json.loads(m.group(2)) for m in re.finditer(pattern, html)}


# ------------------------------------------------------------------ the drawn vectors


def test_every_arrow_is_a_node_at_its_path(view: FbdView) -> None:
    for i in (1, 2):
        for name in FBD_NAMES:
            path = f"/fbd/link{i}/{name}"
            assert view.node(path).name == path
            assert view.label(path).name == path + "/label"


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(p=arm_params(), q=pair, qd=rates, qdd=rates, exploded=st.booleans())
def test_drawn_vectors_equal_link_wrenches(
    view: FbdView, p: ArmParams, q: Any, qd: Any, qdd: Any, exploded: bool
) -> None:
    state = fbd_state(p, q, qd, qdd, exploded)
    view.update(state, recompute(state), None)
    wrenches = link_wrenches(p, q, qd, qdd)
    npm = view.scales.newton_per_metre
    nmq = view.scales.newton_metre_per_quarter
    reach = p.l1 + p.l2
    max_f = max(float(np.linalg.norm(getattr(w, n))) for w in wrenches for n in FORCE_NAMES)
    max_m = max(abs(float(getattr(w, n)[2])) for w in wrenches for n in MOMENT_NAMES)
    longest = 0.0
    for k, w in enumerate(wrenches):
        frame = view.link_frames[k]
        shift = np.zeros(3)
        if exploded and k == 1:  # link 2 is drawn pulled away from joint 2 along itself
            phi2 = q[0] + q[1]
            gap = np.asarray(frame.position) - w.p_joint
            assert np.linalg.norm(gap) > 0.1 * reach
            np.testing.assert_allclose(
                gap / np.linalg.norm(gap), [math.cos(phi2), math.sin(phi2), 0], atol=1e-9
            )
            shift = gap
        for name in FORCE_NAMES:
            v = np.asarray(getattr(w, name))
            node = view.node(f"/fbd/link{k + 1}/{name}")
            if np.linalg.norm(v) <= 1e-12 + 1e-9 * max_f:  # zero, up to round-off: not drawn
                assert not node.visible, name
                continue
            assert node.visible, name
            tail, tip = np.asarray(node.points, dtype=float)[0]
            drawn = turn(frame, tip - tail) * npm
            np.testing.assert_allclose(drawn, v, atol=2e-6 * npm * reach, rtol=1e-5)
            where = to_world(frame, tail)
            np.testing.assert_allclose(
                where[:2], (application_point(w, name) + shift)[:2], atol=1e-6
            )
            longest = max(longest, float(np.linalg.norm(tip - tail)))
            text = view.label(f"/fbd/link{k + 1}/{name}").text
            assert text.startswith(fbd_label(k + 1, name) + " ") and text.endswith(" N")
            assert _screen_number(text.split()[-2]) == pytest.approx(
                np.linalg.norm(v), rel=6e-3, abs=1e-9
            )
        for name in MOMENT_NAMES:
            mz = float(getattr(w, name)[2])
            node = view.node(f"/fbd/link{k + 1}/{name}")
            if abs(mz) <= 1e-12 + 1e-9 * max_m:
                assert not node.visible, name
                continue
            assert node.visible, name
            segs = np.asarray(node.points, dtype=float)
            assert segs.shape == (ARC_SEGMENTS + 2, 2, 3)
            centre = view.arcs[f"/fbd/link{k + 1}/{name}"].center
            angles = np.unwrap(
                [math.atan2(s[1] - centre[1], s[0] - centre[0]) for s in segs[:ARC_SEGMENTS, 0]]
                + [
                    math.atan2(
                        segs[ARC_SEGMENTS - 1, 1, 1] - centre[1],
                        segs[ARC_SEGMENTS - 1, 1, 0] - centre[0],
                    )
                ]
            )
            sweep = angles[-1] - angles[0]
            assert math.copysign(1.0, sweep) == math.copysign(1.0, mz), name
            true_sweep = 0.5 * math.pi * mz / nmq
            if MIN_SWEEP < abs(true_sweep) < MAX_SWEEP:
                assert sweep / (0.5 * math.pi) * nmq == pytest.approx(mz, rel=1e-4)
            # The link frame's pose is sent only when it moves beyond np.allclose's
            # default tolerance (viser's rule, kept by app.viser_compat.wire.set_pose), and
            # this view is reused across examples: compare with that tolerance.
            np.testing.assert_allclose(
                to_world(frame, centre)[:2],
                (application_point(w, name) + shift)[:2],
                atol=1e-6,  # as for the arrows' tails above
            )
            text = view.label(f"/fbd/link{k + 1}/{name}").text
            assert text.startswith(fbd_label(k + 1, name) + " ") and text.endswith(" N·m")
            assert _screen_number(text.split()[-2]) == pytest.approx(mz, rel=6e-3, abs=1e-9)
    if longest > 0:  # the auto-scale: the biggest arrow between 0.2 R and 0.5 R long
        assert 0.2 * reach * (1 - 1e-9) <= longest <= 0.5 * reach * (1 + 1e-9)
        mantissa = npm / 10 ** math.floor(math.log10(npm) + 1e-12)
        assert any(math.isclose(mantissa, b, rel_tol=1e-9) for b in (1.0, 2.0, 5.0))
    panel = panel_values(view.fbd_html)
    assert set(panel) == {f"fbd{i}-{n}" for i in (1, 2) for n in FBD_NAMES}
    for k, w in enumerate(wrenches):
        for name in FBD_NAMES:
            assert panel[f"fbd{k + 1}-{name}"] == [float(x) for x in getattr(w, name)]


def test_balance_readout_and_scale_legend(view: FbdView) -> None:
    p = ArmParams.default()
    state = fbd_state(p, (0.5, 0.7), (1.2, -0.8), (0.3, 2.0))
    view.update(state, recompute(state), None)
    html = view.fbd_html
    for i in (1, 2):
        row = re.search(
            rf"data-testid=\"fbd{i}-balance\" data-force='([^']+)' data-moment='([^']+)'"
            r" data-ok=\"(\w+)\"",
            html,
        )
        assert row is not None
        assert row.group(3) == "true"
        assert np.linalg.norm(json.loads(row.group(1))) < 1e-9
        assert np.linalg.norm(json.loads(row.group(2))) < 1e-9
    npm = float(re.search(r'data-newton-per-metre="([^"]+)"', html).group(1))  # type: ignore[union-attr]
    assert npm == view.scales.newton_per_metre
    # The legend's arrow is 0.2 m long and says how many newtons that is.
    legend = view.legend.label.text
    assert legend.startswith("scale: 0.2 m = ") and legend.endswith(" N")
    assert float(legend.split()[-2]) == pytest.approx(0.2 * npm, rel=1e-9)
    assert view.legend.node.visible
    tail, tip = np.asarray(view.legend.node.points)[0]
    assert float(np.linalg.norm(tip - tail)) == pytest.approx(0.2, rel=1e-6)


def test_zero_vectors_are_hidden(view: FbdView) -> None:
    # No gravity and the arm at rest: every force and moment is zero.
    p = ArmParams.default().replace(g=0.0)
    state = fbd_state(p, (0.3, 0.4), (0.0, 0.0), (0.0, 0.0))
    view.update(state, recompute(state), None)
    for i in (1, 2):
        for name in FBD_NAMES:
            assert not view.node(f"/fbd/link{i}/{name}").visible
    # Link 2 is the last link: nothing acts at its tip, whatever the state.
    state = fbd_state(ArmParams.default(), (0.3, 0.4), (2.0, -1.0), (1.0, 1.0))
    view.update(state, recompute(state), None)
    assert not view.node("/fbd/link2/f_out").visible
    assert not view.node("/fbd/link2/n_out").visible
    assert view.node("/fbd/link1/f_out").visible


def test_updates_create_no_nodes_and_other_modes_cost_nothing(
    view: FbdView, scene: CountingScene
) -> None:
    p = ArmParams.default()
    state = fbd_state(p, (0.1, 0.2), (0.5, 0.5), (0.5, 0.5))
    view.update(state, recompute(state), None)
    for preset in PRESETS:  # interpretation nodes are made the first time a preset shows
        s = preset_state(state, preset)
        view.update(s, recompute(s), None)
    before = scene.created
    for k in range(5):
        s = fbd_state(p, (0.1 * k, 0.2), (0.5, -0.3 * k), (0.5, 0.5), exploded=k % 2 == 1)
        view.update(s, recompute(s), None)
        for preset in PRESETS:
            t = preset_state(s, preset)
            view.update(t, recompute(t), None)
    assert scene.created == before
    # Another mode hides both drawings and touches no arrow.
    drawn = np.array(view.node("/fbd/link1/f_in").points)
    arm = with_mode(fbd_state(p, (1.0, -1.0), (3.0, 3.0), (2.0, 2.0)), "arm")
    view.update(arm, recompute(arm), None)
    assert not view.root.visible and not view.interp_root.visible
    np.testing.assert_array_equal(np.array(view.node("/fbd/link1/f_in").points), drawn)


# ------------------------------------------------------------------ interpretation view


@pytest.mark.parametrize("preset", PRESETS)
def test_interpretation_vectors_drawn_and_checked(view: FbdView, preset: str) -> None:
    p = ArmParams.default()
    start = ArmState(q=(0.4, 0.9), qd=(1.3, -0.7), qdd=(0.6, 1.5), params=p)
    state = preset_state(start, preset)
    assert state.view.mode == interp_mode(preset) and preset_of_mode(state.view.mode) == preset
    assert is_special_case(preset, state.qd, state.qdd)
    assert state.q == start.q and state.params == p
    view.update(state, recompute(state), None)
    assert view.interp_root.visible and not view.root.visible
    it = interpret(preset, p, state.q, state.qd, state.qdd)
    npm = view.interp_scales.newton_per_metre
    for v in it.vectors:
        node = view.node(f"/interp/{preset}/{v.key}")
        assert node.name == f"/interp/{preset}/{v.key}"
        if v.magnitude == 0.0:
            assert not node.visible
            continue
        assert node.visible
        if v.kind in ("moment", "angular_velocity"):
            segs = np.asarray(node.points, dtype=float)
            cx, cy = v.point[0], v.point[1]
            a = [math.atan2(s[1] - cy, s[0] - cx) for s in segs[:ARC_SEGMENTS, 0]]
            sweep = float(np.unwrap(a)[-1] - a[0])
            assert math.copysign(1.0, sweep) == math.copysign(1.0, v.vector[2])
            continue
        tail, tip = np.asarray(node.points, dtype=float)[0]
        np.testing.assert_allclose(tail[:2], v.point[:2], atol=1e-6)
        delta = tip - tail
        if v.kind == "force":
            np.testing.assert_allclose(delta[:2] * npm, v.vector[:2], rtol=1e-5, atol=1e-6 * npm)
        elif v.kind == "position":
            np.testing.assert_allclose(delta[:2], v.vector[:2], atol=1e-6)
        else:  # velocity: its own scale, same direction
            cos = float(np.dot(delta[:2], v.vector[:2])) / (
                np.linalg.norm(delta[:2]) * math.hypot(v.vector[0], v.vector[1])
            )
            assert cos == pytest.approx(1.0, abs=1e-6)
        assert view.label(f"/interp/{preset}/{v.key}").text.startswith(v.label + " ")
    terms = torque_terms(p, state.q, state.qd, state.qdd)
    checks = re.findall(
        r'data-testid="interp-check\d" data-joint="(\d)" data-term="(\w+)" data-built="([^"]+)"'
        r' data-expected="([^"]+)" data-agree="(\w+)"',
        view.interp_html,
    )
    assert len(checks) == len(it.checks) >= 1
    for joint, term, built, expected, agree in checks:
        want = float(getattr(terms, term)[int(joint) - 1])
        assert float(expected) == want
        assert float(built) == pytest.approx(want, rel=1e-9, abs=1e-12)
        assert agree == "true"
    values = panel_values(view.interp_html, "interp-")
    for v in it.vectors:
        assert values[f"interp-{v.key}"] == list(v.vector)


def test_state_changes_for_the_feature_keep_everything_else() -> None:
    s = ArmState(q=(0.1, 0.2), qd=(0.3, 0.4), qdd=(0.5, 0.6))
    e = with_exploded(s, True)
    assert e.view.option(EXPLODED_OPTION) is True and e.q == s.q and e.view.mode == s.view.mode
    m = with_mode(e, "fbd")
    assert m.view.mode == "fbd" and m.view.option(EXPLODED_OPTION) is True
    g = preset_state(m, "gravity")
    assert g.qd == (0.0, 0.0) and g.qdd == (0.0, 0.0) and g.view.mode == "interpretation:gravity"
    assert g.view.visible_terms == s.view.visible_terms
    assert special_state("gravity", s.q, s.qd, s.qdd) == (g.q, g.qd, g.qdd)
    assert preset_of_mode("interpretation:nope") is None and preset_of_mode("fbd") is None


# ------------------------------------------------------------------ geometry helpers


@pytest.mark.parametrize(
    ("x", "want"),
    [(0.3, 0.5), (1.0, 1.0), (1.01, 2.0), (2.0, 2.0), (4.9, 5.0), (7.0, 10.0), (0.012, 0.02)],
)
def test_nice_ceil(x: float, want: float) -> None:
    assert nice_ceil(x) == pytest.approx(want)


def test_nice_ceil_of_nothing_is_one() -> None:
    assert nice_ceil(0.0) == 1.0 and nice_ceil(float("nan")) == 1.0


@pytest.mark.parametrize("sweep", [0.4, -0.4, 2.5, -4.0])
def test_arc_segments_follow_the_sweep(sweep: float) -> None:
    segs = arc_segments((1.0, 2.0, 0.1), 0.3, 0.25, sweep, 0.05).astype(float)  # float32 inside
    assert segs.shape == (ARC_SEGMENTS + 2, 2, 3)
    # Consecutive segments join up and every point of the arc is on the circle.
    np.testing.assert_allclose(segs[1:ARC_SEGMENTS, 0], segs[: ARC_SEGMENTS - 1, 1])
    r = np.hypot(segs[:ARC_SEGMENTS, :, 0] - 1.0, segs[:ARC_SEGMENTS, :, 1] - 2.0)
    np.testing.assert_allclose(r, 0.3, atol=1e-6)
    end = segs[ARC_SEGMENTS - 1, 1]
    expected_end = (1.0 + 0.3 * math.cos(0.25 + sweep), 2.0 + 0.3 * math.sin(0.25 + sweep))
    np.testing.assert_allclose(end[:2], expected_end, atol=1e-6)
    # The head's strokes start at the end and point back along the arc.
    for k in (0, 1):
        stroke = segs[ARC_SEGMENTS + k]
        np.testing.assert_allclose(stroke[0], end, atol=1e-6)
        back = stroke[1] - stroke[0]
        tangent = np.array([-math.sin(0.25 + sweep), math.cos(0.25 + sweep), 0.0])
        assert np.dot(back, tangent) * math.copysign(1.0, sweep) < 0


def test_label_anchor_puts_text_beyond_the_tip() -> None:
    assert label_anchor(1.0, 0.0) == "center-left"
    assert label_anchor(0.0, 1.0) == "bottom-center"
    assert label_anchor(-1.0, 0.0) == "center-right"
    assert label_anchor(0.0, -1.0) == "top-center"
    assert label_anchor(1.0, 1.0) == "bottom-left"


def test_layout_moves_overlapping_labels_apart() -> None:
    m = 0.005
    labels = [
        (0.0, 0.0, "center-left", 10),
        (0.01, 0.0, "center-left", 10),
        (2.0, 2.0, "top-left", 5),
    ]
    shifts = layout_labels(labels, m)
    assert shifts[0] == (0.0, 0.0) and shifts[2] == (0.0, 0.0) and shifts[1] != (0.0, 0.0)
    boxes = [
        label_box(x + dx, y + dy, a, n, m)
        for (x, y, a, n), (dx, dy) in zip(labels, shifts, strict=True)
    ]
    a, b = boxes[0], boxes[1]
    assert not (a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3])


# ------------------------------------------------------------------ the tab, in a real session


@pytest.fixture(scope="module")
def lab() -> Iterator[Any]:
    from app.config import AppConfig
    from app.server import start

    app = start(
        AppConfig(host="127.0.0.1", port=0, verbose=False, features=("app.features.fbd:install",))
    )
    assert app.wait_ready(120)
    try:
        yield app
    finally:
        app.stop()


def _connect(lab: Any) -> tuple[Any, Any]:
    from browser_support import RawViserClient

    before = set(lab.sessions)
    client = RawViserClient(lab.url)
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        new = set(lab.sessions) - before
        if new:
            session = lab.sessions[new.pop()]
            client.uuid_for_label("3D view")  # the free-body tab has arrived
            return client, session
        time.sleep(0.02)
    raise TimeoutError("no session was created")


def _eventually(condition: Any, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise TimeoutError("condition not met")
        time.sleep(0.02)


def test_tab_controls_drive_the_state_and_refuse_garbage(lab: Any) -> None:
    from app.features.fbd import PRESET_BUTTONS, VIEW_CHOICES, feature_of

    client, session = _connect(lab)
    try:
        feature = feature_of(session)
        assert feature is not None
        selector = client.uuid_for_label("3D view")
        client.set_value(selector, "Free-body diagrams")
        _eventually(lambda: session.state.view.mode == "fbd")
        # The panel the browser receives lists link_wrenches of the session's state.
        s = session.state
        wrenches = link_wrenches(s.params, s.q, s.qd, s.qdd)
        _eventually(lambda: bool(client.html_containing('data-testid="fbd1-f_in"')))
        (shown,) = client.html_containing('data-testid="fbd1-f_in"')
        values = panel_values(shown)
        for k, w in enumerate(wrenches):
            for name in FBD_NAMES:
                assert values[f"fbd{k + 1}-{name}"] == [float(x) for x in getattr(w, name)]

        # Not an option: ignored, the selector goes back to the state's mode.
        before = session.state
        client.set_value(selector, "<script>alert(1)</script>")
        time.sleep(0.3)
        assert session.state == before
        _eventually(lambda: feature.panel.selector.value == "Free-body diagrams")

        client.set_value(client.uuid_for_label("Exploded"), True)
        _eventually(lambda: session.state.view.option(EXPLODED_OPTION) is True)
        assert feature.drawing.ghost.root.visible

        text, _colour = PRESET_BUTTONS["coriolis_j1"]
        client.set_value(client.uuid_for_label(text), True)  # what a click sends
        _eventually(lambda: session.state.view.mode == "interpretation:coriolis_j1")
        assert is_special_case("coriolis_j1", session.state.qd, session.state.qdd)
        assert session.state.q == before.q
        label = dict((m, lbl) for lbl, m in VIEW_CHOICES)["interpretation:coriolis_j1"]
        _eventually(lambda: client.gui[selector]["value"] == label)
        _eventually(lambda: bool(client.html_containing('data-testid="interp-check0"')))
    finally:
        client.close()


def test_layout_separates_a_crowd_of_labels_at_one_point() -> None:
    m = 0.005
    labels = [(0.0, 0.0, "center-left", 12) for _ in range(8)]
    shifts = layout_labels(labels, m)
    boxes = [
        label_box(x + dx, y + dy, a, n, m)
        for (x, y, a, n), (dx, dy) in zip(labels, shifts, strict=True)
    ]
    for i, a in enumerate(boxes):
        for b in boxes[i + 1 :]:
            assert not (a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3])
