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

from browser_support import dismiss_notifications, read_state
from test_physics_reference import energy_reference

from app.sim_player import MODE_TITLES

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
        time.sleep(0.05)
        panel = _panel(page)
    return panel


def _open_simulate(page: Any) -> None:
    tab = page.get_by_role("tab", name="Simulate")
    tab.wait_for(timeout=120_000)  # features add their tabs after the default UI
    tab.click()
    page.get_by_role("tab", name="τ(t) plots").click()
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
        time.sleep(0.4)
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
    time.sleep(0.6)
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
        time.sleep(0.3)  # the plots follow in the same message; give the canvas a moment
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
