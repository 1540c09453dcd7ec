"""The Simulate tab in headless Chromium: playback, energy, plots and the other modes.

Expected energies come from the independent formula in tests/test_physics_reference.py
evaluated on the state the page itself reports; the plots are read back from the
uPlot charts in the page (viser's ``__viserTestpoints``).
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import pytest
from browser_support import (
    dismiss_notifications,
    label_target_id,
    read_state,
    read_torques,
    slider_thumb,
)
from test_physics_reference import energy_reference

from app.features.simulate import PHASE_TITLE, SCRUB_LABEL
from app.physics import TERM_NAMES, ArmParams, simulate
from app.simulation import MODE_TITLES, SimPlayer, SimSettings
from app.state import JOINT_INPUTS

_READ_PANEL = """() => {
    const v = (id, a = 'value') => {
        const el = document.querySelector(`[data-testid="${id}"]`);
        return el ? Number(el.dataset[a]) : null;
    };
    const s = document.querySelector('[data-testid="state"]').dataset;
    return {
        t: v('sim-time'),
        status: document.querySelector('[data-testid="sim-status"]').dataset.value,
        kinetic: v('sim-energy-kinetic'), potential: v('sim-energy-potential'),
        total: v('sim-energy-total'), initial: v('sim-energy-initial'),
        work: v('sim-energy-work'), drift: v('sim-energy-drift'),
        scale: v('sim-energy-drift', 'scale'), balance: v('sim-energy-drift', 'balance'),
        error: v('sim-tracking-error'), error_max: v('sim-tracking-error', 'max'),
        q: JSON.parse(s.q), qd: JSON.parse(s.qd), params: JSON.parse(s.params),
    };
}"""

_READ_CHART = """(title) => {
    const reg = (window.__viserTestpoints || {}).uplots || {};
    for (const {chart} of Object.values(reg)) {
        const head = chart.root.querySelector('.u-title');
        if (head && head.textContent === title) {
            return {data: chart.data.map(a => Array.from(a, x => Number.isNaN(x) ? null : x)),
                    labels: chart.series.map(s => s.label),
                    xrange: [chart.scales.x.min, chart.scales.x.max]};
        }
    }
    return null;
}"""


def _panel(page: Any) -> dict[str, Any]:
    return dict(page.evaluate(_READ_PANEL))


def _wait(page: Any, predicate: Any, timeout: float = 20.0) -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    panel = _panel(page)
    while not predicate(panel):
        assert time.monotonic() < deadline, f"never matched; last: {panel}"
        page.wait_for_timeout(50)
        panel = _panel(page)
    return panel


def _open_simulate(page: Any) -> None:
    tab = page.get_by_role("tab", name="Simulate")
    tab.wait_for(timeout=120_000)  # features add their tabs after the default UI
    tab.click(timeout=120_000)  # a busy machine can take long to draw the first frames
    page.get_by_role("tab", name="τ(t) plots").click(timeout=120_000)
    page.get_by_test_id("sim-time").wait_for(state="attached", timeout=20_000)


def _choose_mode(page: Any, mode: str) -> None:
    page.get_by_role("combobox", name="Mode", exact=True).click()
    page.get_by_role("option", name=MODE_TITLES[mode]).click()


def _shot(page: Any, path: Path) -> None:
    dismiss_notifications(page)
    page.screenshot(path=str(path))


def _assert_energy_matches_the_page_state(panel: dict[str, Any]) -> None:
    T, V = energy_reference(panel["params"], panel["q"], panel["qd"])
    assert math.isclose(panel["kinetic"], T, rel_tol=1e-9, abs_tol=1e-12)
    assert math.isclose(panel["potential"], V, rel_tol=1e-9, abs_tol=1e-12)
    assert math.isclose(panel["total"], panel["kinetic"] + panel["potential"], rel_tol=1e-12)


def _assert_chart_is_the_split_of_tau(page: Any, joint: int, t_now: float) -> None:
    chart = page.evaluate(_READ_CHART, f"τ{joint}(t), N·m")
    assert chart is not None
    assert chart["labels"][1:7] == [
        "inertial",
        "coupling",
        "centripetal",
        "Coriolis",
        "gravity",
        f"τ{joint}",
    ]
    t, *terms, total, marker = chart["data"]
    assert len(t) > 10
    for i in range(len(t)):
        assert math.isclose(sum(x[i] for x in terms), total[i], rel_tol=1e-9, abs_tol=1e-9)
    at = [i for i, m in enumerate(marker) if m is not None]
    assert len(at) == 2 and t[at[0]] == t[at[1]] == t_now  # the line at the current time
    page_start = math.floor(t_now / 5.0 + 1e-9) * 5.0
    assert chart["xrange"] == [page_start, page_start + 5.0]


def test_play_a_free_swing_then_pause(app_page: Any, artifacts_dir: Path) -> None:
    page = app_page
    _open_simulate(page)
    ready = _wait(page, lambda p: p["status"] == "ready" and p["total"] is not None)
    assert ready["t"] == 0.0 and ready["drift"] == 0.0 and ready["work"] == 0.0
    _assert_energy_matches_the_page_state(ready)
    start = read_state(page)

    page.get_by_role("button", name="Play").click()
    moving = _wait(page, lambda p: p["status"] == "playing" and p["t"] > 0.5)
    assert moving["q"] != start["q"]
    seen = [moving]
    for _ in range(3):
        page.wait_for_timeout(400)
        seen.append(_panel(page))
    times = [p["t"] for p in seen]
    assert times == sorted(times) and times[-1] > times[0]
    for p in seen:
        # free swing: no motor work, so E - E0 is the shown balance, and it is tiny
        assert p["work"] == 0.0
        assert math.isclose(p["initial"], ready["total"], rel_tol=1e-12)
        assert math.isclose(p["total"] - p["initial"], p["balance"], rel_tol=1e-6, abs_tol=1e-12)
        assert abs(p["total"] - ready["total"]) <= abs(p["drift"]) * p["scale"] * (1 + 1e-6) + 1e-12
        assert abs(p["drift"]) < 1e-6
    _shot(page, artifacts_dir / "simulate-zero-playing.png")

    page.get_by_role("button", name="Pause").click()
    paused = _wait(page, lambda p: p["status"] == "paused")
    page.wait_for_timeout(600)
    still = _panel(page)
    assert still["t"] == paused["t"] and still["q"] == paused["q"]
    assert page.get_by_role("button", name="Play").is_visible()
    _assert_energy_matches_the_page_state(still)
    _assert_chart_is_the_split_of_tau(page, 1, still["t"])
    _assert_chart_is_the_split_of_tau(page, 2, still["t"])


def test_every_mode_plots_and_computed_torque_shows_what_a_dropped_term_costs(
    app_page: Any, artifacts_dir: Path
) -> None:
    page = app_page
    _open_simulate(page)
    step = page.get_by_role("button", name="Step +10 ms")
    for mode in ("constant", "gravity", "pd", "trajectory"):
        page.get_by_role("button", name="Back to t = 0").click()
        _choose_mode(page, mode)
        for _ in range(5):
            step.click()
        panel = _wait(page, lambda p: abs(p["t"] - 0.05) < 1e-9 and p["status"] == "paused")
        _assert_energy_matches_the_page_state(panel)
        assert abs(panel["drift"]) < 1e-6
        page.wait_for_timeout(300)  # the plots follow in the same message; give the canvas a moment
        _assert_chart_is_the_split_of_tau(page, 1, panel["t"])
        _shot(page, artifacts_dir / f"simulate-{mode}.png")

    page.get_by_role("button", name="Back to t = 0").click()
    _choose_mode(page, "computed")
    page.get_by_text("no Coriolis").click()
    page.get_by_role("button", name="Play").click()
    panel = _wait(page, lambda p: p["t"] > 1.0 and p["error_max"] is not None)
    page.get_by_role("button", name="Pause").click()
    panel = _wait(page, lambda p: p["status"] == "paused")
    # the default reference tracked without Coriolis compensation: degrees of error
    assert panel["error_max"] > 1e-2 and panel["error_max"] >= panel["error"]
    chart = page.evaluate(_READ_CHART, "tracking error q_r − q, deg")
    assert chart is not None
    t, e1, e2, _marker = chart["data"]
    # the plot also shows the motion computed ahead; up to now it stays within "so far"
    shown = max(max(abs(a), abs(b)) for x, a, b in zip(t, e1, e2, strict=True) if x <= panel["t"])
    assert math.degrees(panel["error_max"]) >= shown * (1 - 1e-9)
    assert shown > 0.5  # degrees
    _shot(page, artifacts_dir / "simulate-computed-no-coriolis.png")

    page.get_by_text("no Coriolis").click()  # back to the full model: tracks again
    page.get_by_role("button", name="Back to t = 0").click()
    page.get_by_role("button", name="Play").click()
    panel = _wait(page, lambda p: p["t"] > 1.0)
    page.get_by_role("button", name="Pause").click()
    panel = _wait(page, lambda p: p["status"] == "paused")
    assert panel["error_max"] < 1e-6


_SNAPSHOT = """(ids) => {
    const thumb = (id) => Number(document.getElementById(id)
        .querySelector('[role="slider"]').getAttribute('aria-valuenow'));
    const entry = (id) => document.getElementById(id).parentElement
        .querySelector('input.mantine-NumberInput-input').value;
    const value = (id) => {
        const el = document.querySelector(`[data-testid="${id}"]`);
        return el ? Number(el.dataset.value) : null;
    };
    const s = document.querySelector('[data-testid="state"]').dataset;
    const torques = {};
    for (const el of document.querySelectorAll('[data-testid^="tau"]')) {
        torques[el.dataset.testid] = Number(el.dataset.value);
    }
    return {
        t: value('sim-time'),
        status: document.querySelector('[data-testid="sim-status"]').dataset.value,
        q: JSON.parse(s.q), qd: JSON.parse(s.qd), qdd: JSON.parse(s.qdd),
        sliders: ids.map(thumb), entries: ids.map(entry), torques: torques,
        kinetic: value('sim-energy-kinetic'), potential: value('sim-energy-potential'),
        light: document.querySelectorAll('[data-playing]').length === 2,
        full: document.querySelectorAll('[data-testid^=sum-tau]').length,
    };
}"""


def test_every_frame_of_playback_shows_one_instant(app_page: Any) -> None:
    """Sampled from the page during play, the time, the state element, the six joint
    sliders, the torque ledger and the energy all agree with the motion recomputed here
    (SimPlayer, the same RK4 run) at the time the page shows."""
    page = app_page
    _open_simulate(page)
    _wait(page, lambda p: p["status"] == "ready")
    start = read_state(page)
    labels = ("θ1 (", "θ2 (", "θ̇1 (", "θ̇2 (", "θ̈1 (", "θ̈2 (")
    ids = [label_target_id(page, label) for label in labels]
    page.get_by_role("button", name="Play").click()
    _wait(page, lambda p: p["status"] == "playing" and p["t"] > 0.2)
    snapshots = []
    for _ in range(30):
        snapshots.append(page.evaluate(_SNAPSHOT, ids))
        page.wait_for_timeout(45)
    page.get_by_role("button", name="Pause").click()
    paused = _wait(page, lambda p: p["status"] == "paused")

    params = ArmParams(**start["params"])
    player = SimPlayer(params, SimSettings(), start["q"], start["qd"])
    times = [s["t"] for s in snapshots if s["status"] == "playing"]
    assert len(times) >= 20 and times == sorted(times) and len(set(times)) >= 10
    for snap in sorted(snapshots, key=lambda s: s["t"]):
        if snap["status"] != "playing":
            continue
        index = round(snap["t"] / player.dt)
        player.step(index - player.index)
        sample = player.sample()
        assert sample.t == pytest.approx(snap["t"], abs=1e-12)
        for shown, expected in zip(snap["q"], sample.q_shown, strict=True):
            assert shown == pytest.approx(expected, rel=1e-12, abs=1e-12)
        assert snap["qd"] == pytest.approx(list(sample.qd), rel=1e-12, abs=1e-12)
        assert snap["qdd"] == pytest.approx(list(sample.qdd), rel=1e-12, abs=1e-12)
        in_display = [
            math.degrees(sample.q_shown[0]),
            math.degrees(sample.q_shown[1]),
            *sample.qd,
            *sample.qdd,
        ]
        # a thumb stops at the end of its track; its number box shows the value itself
        on_track = [
            min(max(v, spec.minimum), spec.maximum)
            for v, spec in zip(in_display, JOINT_INPUTS, strict=True)
        ]
        assert snap["sliders"] == pytest.approx(on_track, rel=1e-6, abs=1e-6), snap["t"]
        for text, v, spec in zip(snap["entries"], in_display, JOINT_INPUTS, strict=True):
            assert abs(float(text) - v) <= spec.step / 2 + 1e-9, (spec.key, text, v)
        for joint in (1, 2):
            for term in TERM_NAMES:
                assert snap["torques"][f"tau{joint}-{term}"] == pytest.approx(
                    sample.terms[term][joint - 1], rel=1e-8, abs=1e-9
                )
            assert snap["torques"][f"tau{joint}-total"] == pytest.approx(
                sample.tau[joint - 1], rel=1e-8, abs=1e-9
            )
        assert snap["kinetic"] == pytest.approx(sample.kinetic, rel=1e-12, abs=1e-12)
        assert snap["potential"] == pytest.approx(sample.potential, rel=1e-12, abs=1e-12)
        assert snap["light"] and snap["full"] == 0  # no worked sum lines laid out during play
    page.wait_for_timeout(300)
    after = page.evaluate(_SNAPSHOT, ids)
    assert after["t"] == paused["t"] and not after["light"] and after["full"] == 2


def test_download_csv_gives_the_run_up_to_now(app_page: Any, tmp_path: Path) -> None:
    """The Download CSV button sends the run from t = 0 to the playhead: units in the
    header, one row per 10 ms, and its last row is what the page shows now."""
    page = app_page
    _open_simulate(page)
    _wait(page, lambda p: p["status"] == "ready")
    page.get_by_role("button", name="Download CSV").click()
    page.get_by_text("Download CSV: no run yet").wait_for(timeout=20_000)
    step = page.get_by_role("button", name="Step +10 ms")
    for _ in range(5):
        step.click()
    panel = _wait(page, lambda p: abs(p["t"] - 0.05) < 1e-9 and p["status"] == "paused")
    with page.expect_download(timeout=30_000) as info:
        page.get_by_role("button", name="Download CSV").click()
    download = info.value
    assert download.suggested_filename == "motion.csv"
    target = tmp_path / "motion.csv"
    download.save_as(target)
    lines = target.read_text(encoding="utf-8").strip().split("\n")
    header = lines[0].split(",")
    assert header[:3] == ["t (s)", "theta1 (rad)", "theta2 (rad)"]
    assert header[-2:] == ["tau1 (N*m)", "tau2 (N*m)"] and len(header) == 19
    rows = [[float(x) for x in line.split(",")] for line in lines[1:]]
    assert [round(r[0], 9) for r in rows] == [0.0, 0.01, 0.02, 0.03, 0.04, 0.05]
    last = dict(zip(header, rows[-1], strict=True))
    assert last["theta1 (rad)"] == pytest.approx(panel["q"][0], rel=1e-12, abs=1e-12)
    assert last["theta2 (rad)"] == pytest.approx(panel["q"][1], rel=1e-12, abs=1e-12)
    assert last["theta1_dot (rad/s)"] == pytest.approx(panel["qd"][0], rel=1e-12, abs=1e-12)
    torques = page.evaluate(_SNAPSHOT, [label_target_id(page, "θ1 (")])["torques"]
    for joint in (1, 2):
        assert last[f"tau{joint} (N*m)"] == pytest.approx(torques[f"tau{joint}-total"], rel=1e-9)
        assert last[f"tau{joint}_gravity (N*m)"] == pytest.approx(
            torques[f"tau{joint}-gravity"], rel=1e-9, abs=1e-12
        )


def test_the_scrub_slider_moves_the_arm_ledger_and_plot_line_back_in_time(app_page: Any) -> None:
    """Paused after 0.3 s, pressing ArrowLeft on the look-back slider shows earlier
    recorded instants: time, state, ledger and the plot's line agree with the run
    recomputed here (SimPlayer), and Play goes on from the end of the run."""
    page = app_page
    _open_simulate(page)
    _wait(page, lambda p: p["status"] == "ready")
    start = read_state(page)
    step = page.get_by_role("button", name="Step +10 ms")
    for _ in range(30):
        step.click()
    _wait(page, lambda p: abs(p["t"] - 0.3) < 1e-9)
    thumb = slider_thumb(page, SCRUB_LABEL)
    thumb.wait_for(timeout=20_000)
    assert float(thumb.get_attribute("aria-valuenow")) == pytest.approx(0.3)
    thumb.focus()
    for _ in range(12):
        thumb.press("ArrowLeft")  # 10 ms each
    panel = _wait(page, lambda p: abs(p["t"] - 0.18) < 1e-9)
    player = SimPlayer(ArmParams(**start["params"]), SimSettings(), start["q"], start["qd"])
    player.step(180)
    sample = player.sample()
    assert panel["q"] == pytest.approx(list(sample.q_shown), rel=1e-12, abs=1e-12)
    assert panel["qd"] == pytest.approx(list(sample.qd), rel=1e-12, abs=1e-12)
    assert panel["kinetic"] == pytest.approx(sample.kinetic, rel=1e-12)
    torques = read_torques(page)
    assert torques["tau1-total"] == pytest.approx(sample.tau[0], rel=1e-9, abs=1e-9)
    assert torques["tau2-gravity"] == pytest.approx(sample.terms["gravity"][1], rel=1e-9)
    page.wait_for_timeout(300)
    chart = page.evaluate(_READ_CHART, "τ1(t), N·m")
    t, *_series, marker = chart["data"]
    at = [i for i, m in enumerate(marker) if m is not None]
    assert len(at) == 2 and t[at[0]] == pytest.approx(0.18, abs=1e-12)
    assert max(t) == pytest.approx(0.3, abs=1e-12)  # the record, nothing ahead of it
    step.click()  # Step goes on from the end of the run
    _wait(page, lambda p: abs(p["t"] - 0.31) < 1e-9)


def test_the_tip_trail_checkbox_shows_and_hides_the_trail(
    browser_context: Any, app_server: Any
) -> None:
    """The trail node's visibility as the page receives it (viser's scene messages on
    the page's websocket): shown at a pause after a run, hidden by the checkbox."""
    import msgspec
    import zstandard

    seen: list[bool] = []

    def frame(payload: Any) -> None:
        if not isinstance(payload, bytes | bytearray):
            return
        size = int.from_bytes(payload[0:8], "little")
        compressed = int.from_bytes(payload[8:16], "little")
        inner = zstandard.ZstdDecompressor().decompress(
            payload[16 : 16 + compressed], max_output_size=size
        )
        for m in msgspec.msgpack.decode(inner).get("messages", ()):
            if m.get("type") == "SetSceneNodeVisibilityMessage" and m.get("name") == "/sim/trail":
                seen.append(bool(m["visible"]))

    page = browser_context.new_page()
    try:
        page.on("websocket", lambda ws: ws.on("framereceived", frame))
        page.goto(app_server.url)
        page.get_by_test_id("state").wait_for(state="attached", timeout=180_000)
        _open_simulate(page)
        step = page.get_by_role("button", name="Step +10 ms")
        for _ in range(3):
            step.click()
        _wait(page, lambda p: abs(p["t"] - 0.03) < 1e-9)
        page.wait_for_timeout(300)
        assert seen and seen[-1] is True
        box = page.get_by_text("tip trail", exact=True)
        box.click()
        deadline = time.monotonic() + 20
        while seen[-1] is not False:
            assert time.monotonic() < deadline, seen
            page.wait_for_timeout(50)
        box.click()
        while seen[-1] is not True:
            assert time.monotonic() < deadline, seen
            page.wait_for_timeout(50)
    finally:
        page.close()


def _phase_dots(chart: dict[str, Any], series: int) -> list[tuple[float, float]]:
    x = chart["data"][0]
    return [(a, b) for a, b in zip(x, chart["data"][series], strict=True) if b is not None]


def _now_states(panel: dict[str, Any]) -> list[tuple[float, float]]:
    """(θ in degrees wrapped into [-180, 180), θ̇) of both joints, from the state element."""
    return sorted(
        (math.degrees((q + math.pi) % (2 * math.pi) - math.pi), qd)
        for q, qd in zip(panel["q"], panel["qd"], strict=True)
    )


def _wait_phase_now(page: Any, panel: dict[str, Any], timeout: float = 20.0) -> dict[str, Any]:
    """The phase chart once its "now" dots are the page's state (the chart's data comes
    in its own message); fails with the last chart seen otherwise."""
    want = _now_states(panel)
    deadline = time.monotonic() + timeout
    while True:
        chart = page.evaluate(_READ_CHART, PHASE_TITLE)
        if chart is not None:
            got = sorted(_phase_dots(chart, 3))
            if len(got) == 2 and all(
                math.isclose(a[0], b[0], abs_tol=1e-9) and math.isclose(a[1], b[1], abs_tol=1e-9)
                for a, b in zip(got, want, strict=True)
            ):
                return dict(chart)
        assert time.monotonic() < deadline, f"phase chart never showed {want}: {chart}"
        page.wait_for_timeout(50)


def test_the_phase_plane_traces_each_joint_and_follows_play_pause_and_look_back(
    app_page: Any,
) -> None:
    """The Simulate tab's phase plane: one series of dots per joint, each dot a state
    (θ, θ̇) of the run recomputed here (app.physics.simulate) over the plots' page, and
    the two "now" dots
    at the state the page shows, after Step, after Play and Pause, and on look-back."""
    page = app_page
    _open_simulate(page)
    _wait(page, lambda p: p["status"] == "ready")
    start = read_state(page)
    step = page.get_by_role("button", name="Step +10 ms")
    for _ in range(30):
        step.click()
    panel = _wait(page, lambda p: abs(p["t"] - 0.3) < 1e-9 and p["status"] == "paused")
    chart = _wait_phase_now(page, panel)
    assert chart["labels"] == ["θ (deg)", "joint 1", "joint 2", "now"]
    x = chart["data"][0]
    assert x == sorted(x) and all(-180.0 <= v < 180.0 for v in x)
    # paused, the page is computed on ahead (to t = 5 s), as the τ(t) plots show it
    run = simulate(ArmParams(**start["params"]), start["q"], start["qd"], 5.0, 1e-3)
    for joint in (1, 2):
        dots = _phase_dots(chart, joint)
        assert len(dots) >= 10
        states = [
            (math.degrees((q[joint - 1] + math.pi) % (2 * math.pi) - math.pi), qd[joint - 1])
            for q, qd in zip(run.q, run.qd, strict=True)
        ]
        for dot in dots:  # every dot is a state of the run
            assert min(max(abs(dot[0] - a), abs(dot[1] - b)) for a, b in states) < 1e-7, dot
        first = states[0]  # the run starts where the page's state was
        assert min(max(abs(d[0] - first[0]), abs(d[1] - first[1])) for d in dots) < 1e-7
    # Play, then Pause: the dots are at the new instant.
    page.get_by_role("button", name="Play").click()
    _wait(page, lambda p: p["status"] == "playing" and p["t"] > 0.6)
    page.get_by_role("button", name="Pause").click()
    paused = _wait(page, lambda p: p["status"] == "paused")
    _wait_phase_now(page, paused)
    # Look back 0.12 s: the dots go with the arm.
    thumb = slider_thumb(page, SCRUB_LABEL)
    thumb.wait_for(timeout=20_000)
    thumb.focus()
    for _ in range(12):
        thumb.press("ArrowLeft")  # 10 ms each
    _wait(page, lambda p: p["t"] < paused["t"] - 0.1)
    page.wait_for_timeout(1000)  # the last key presses (the page sends one update per 50 ms)
    back = _panel(page)
    assert back["status"] == "paused" and back["t"] < paused["t"] - 0.1
    _wait_phase_now(page, back)
