"""The Simulate feature without a browser: the player's logic, and the real app's sessions.

Expected values come from independent formulas (tests/test_physics_reference.py: the
closed form of eqs. 11-12 and the energy from the geometry), from one long
``simulate()`` call compared with the player's chunks, or from exact results (the
work of a constant torque is tau . (q - q0)).

The feature tests run the real server in this process with only this feature
installed; each test connects its own websocket client (a new browser session) that
speaks viser's protocol, so values can be sent that a browser never would.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from browser_support import RawViserClient, values_from_html
from test_physics_reference import closed_form, energy_reference

from app.config import AppConfig
from app.features.simulate import GHOST_PATHS, SCRUB_LABEL, STEP_S, SimulateFeature, feature_of
from app.physics import TERM_NAMES, ArmParams, simulate
from app.physics.control import QuinticMove, Sinusoid, computed_torque
from app.server import LabApp, start
from app.simulation import (
    CHUNK_S,
    DT_CHOICES_MS,
    MODE_TITLES,
    MODES,
    PAGE_S,
    PLOT_POINTS,
    QD_LIMIT,
    SIM_INPUTS,
    SimPlayer,
    SimSettings,
    cumulative_work,
    reference_of,
    sim_input,
    torque_law,
    validate_choice,
    validate_dt_ms,
    validate_flag,
    validate_input,
    wrap_angle,
)
from app.state import TERMS
from app.views.panels import PLAYING_OPTION

P = ArmParams.default()
PD = P.as_dict()
Q0, QD0 = (0.5, 0.8), (1.0, -0.5)
DEG = math.pi / 180.0

STATES = [
    ((0.3, -0.7), (1.1, -0.4)),
    ((-2.0, 2.5), (-3.0, 2.0)),
    ((1.2, 0.0), (0.0, 0.0)),
]


# ------------------------------------------------------------------ torque laws


def _model(q: Any, qd: Any, qdd: Any, drop: frozenset[str] = frozenset()) -> tuple[float, float]:
    ref = closed_form(PD, q, qd, qdd)
    kept = [name for name in TERM_NAMES if name not in drop]
    return (sum(ref[n][0] for n in kept), sum(ref[n][1] for n in kept))


def _v(ref: Any, t: float, q: Any, qd: Any, kp: float, kd: float) -> list[float]:
    """v = q̈_r + Kd (q̇_r − q̇) + Kp (q_r − q), the acceleration computed torque aims for."""
    qr, qdr, qddr = ref.at_scalar(t)
    return [qddr[i] + kd * (qdr[i] - qd[i]) + kp * (qr[i] - q[i]) for i in (0, 1)]


def test_zero_and_trajectory_modes_have_no_torque_law() -> None:
    assert torque_law(P, SimSettings(mode="zero")) is None
    assert torque_law(P, SimSettings(mode="trajectory")) is None


@pytest.mark.parametrize(("q", "qd"), STATES)
def test_constant_gravity_and_pd_laws_are_the_formulas(q: Any, qd: Any) -> None:
    s = SimSettings(mode="constant", tau=(7.5, -2.25))
    assert tuple(torque_law(P, s)(0.3, q, qd)) == (7.5, -2.25)  # type: ignore[misc]

    G = closed_form(PD, q, qd, (0, 0))["gravity"]
    law = torque_law(P, SimSettings(mode="gravity"))
    assert law is not None
    np.testing.assert_allclose(law(1.0, q, qd), G, rtol=1e-12, atol=1e-12)

    for comp in (True, False):
        s = SimSettings(mode="pd", q_target=(0.9, -0.3), pd_kp=33.0, pd_kd=4.5, pd_gravity=comp)
        law = torque_law(P, s)
        assert law is not None
        want = [33.0 * (t - a) - 4.5 * b for t, a, b in zip((0.9, -0.3), q, qd, strict=True)]
        if comp:
            want = [w + g for w, g in zip(want, G, strict=True)]
        np.testing.assert_allclose(law(2.0, q, qd), want, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize(
    "drop", [frozenset(), frozenset({"coriolis"}), frozenset({"inertial", "gravity"})]
)
@pytest.mark.parametrize("kind", ["sinusoid", "quintic"])
def test_computed_torque_law_is_the_model_without_the_dropped_terms(
    drop: frozenset[str], kind: str
) -> None:
    s = SimSettings(mode="computed", reference=kind, ct_kp=64.0, ct_kd=16.0, drop=drop)
    law = torque_law(P, s)
    assert law is not None
    ref = reference_of(s)
    for (q, qd), t in zip(STATES, (0.4, 1.1, 2.7), strict=True):
        v = _v(ref, t, q, qd, 64.0, 16.0)
        np.testing.assert_allclose(law(t, q, qd), _model(q, qd, v, drop), rtol=1e-11, atol=1e-9)


def test_references_follow_the_settings() -> None:
    s = SimSettings(amplitude=(0.5, 0.25), frequency=(0.5, 2.0), offset=(0.1, -0.2))
    q, qd, _ = reference_of(s).at_scalar(0.3)
    assert q[0] == pytest.approx(0.1 + 0.5 * math.sin(2 * math.pi * 0.5 * 0.3), rel=1e-14)
    assert qd[1] == pytest.approx(0.25 * 4 * math.pi * math.cos(4 * math.pi * 0.3), rel=1e-14)
    s = s.replace(reference="quintic", q_start=(0.0, 1.0), q_end=(1.0, 0.0), duration=2.0)
    move = reference_of(s)
    assert isinstance(move, QuinticMove)
    q, _, _ = move.at_scalar(s.t_start + 1.0)  # half way: s(1/2) = 1/2
    assert q == pytest.approx((0.5, 0.5), abs=1e-14)


# ------------------------------------------------------------------ stepping and chunks


@pytest.mark.parametrize("dt_ms", DT_CHOICES_MS)
def test_stepping_advances_time_by_dt(dt_ms: str) -> None:
    dt = float(dt_ms) * 1e-3
    player = SimPlayer(P, SimSettings(dt=dt), Q0, QD0)
    assert player.time == 0.0 and player.index == 0
    ref = simulate(P, Q0, QD0, 3 * dt, dt)
    for k in (1, 2, 3):
        assert player.step(1) == 1
        assert player.index == k
        assert player.time == pytest.approx(k * dt, rel=1e-15)
        sample = player.sample()
        assert sample.t == pytest.approx(k * dt, rel=1e-15)
        assert sample.q == tuple(ref.q[k]) and sample.qd == tuple(ref.qd[k])
    player.step(10)
    assert player.index == 13


def test_advance_carries_fractions_of_a_step() -> None:
    player = SimPlayer(P, SimSettings(dt=0.02), Q0, QD0)
    moved = sum(player.advance(0.1 / 30.0) for _ in range(30))  # 0.1 s at 0.1x speed
    assert moved == 5 and player.index == 5


@pytest.mark.parametrize("mode", ["zero", "pd", "computed"])
def test_the_chunked_run_is_one_long_simulation(mode: str) -> None:
    s = SimSettings(mode=mode)
    player = SimPlayer(P, s, Q0, QD0)
    player.advance(6.3)  # 25 chunks and a page boundary (samples before 5 s are dropped)
    q0, qd0 = player.start_state()
    law = torque_law(P, s)
    r = simulate(P, q0, qd0, 6.3, s.dt, law)
    sample = player.sample()
    assert player.index == 6300 and player.base == 5000
    np.testing.assert_allclose(sample.q, r.q[-1], rtol=0, atol=1e-10)
    np.testing.assert_allclose(sample.qd, r.qd[-1], rtol=0, atol=1e-9)
    np.testing.assert_allclose(sample.tau, r.tau[-1], rtol=0, atol=1e-8)
    for name in TERM_NAMES:
        np.testing.assert_allclose(sample.terms[name], getattr(r.terms, name)[-1], atol=1e-8)


def test_samples_carry_terms_energy_and_work_from_independent_formulas() -> None:
    s = SimSettings(mode="constant", tau=(4.0, -1.5))
    player = SimPlayer(P, s, Q0, QD0)
    player.advance(2.0)
    for i in (player.base, player.index - 777, player.index):
        sm = player.sample(i)
        ref = closed_form(PD, sm.q, sm.qd, sm.qdd)
        for name in (*TERM_NAMES, "total"):
            got = sm.tau if name == "total" else sm.terms[name]
            np.testing.assert_allclose(got, ref[name], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(sm.tau, (4.0, -1.5), atol=1e-9)  # forward then inverse
        T, V = energy_reference(PD, sm.q, sm.qd)
        assert sm.kinetic == pytest.approx(T, rel=1e-9) and sm.potential == pytest.approx(V)
        # the work of a constant torque is exactly tau . (q - q0)
        exact = 4.0 * (sm.q[0] - Q0[0]) - 1.5 * (sm.q[1] - Q0[1])
        assert sm.work == pytest.approx(exact, rel=1e-7, abs=1e-9)
        assert sm.balance == pytest.approx(sm.total_energy - sm.energy0 - sm.work)


def test_zero_torque_energy_drift_stays_below_1e_6_over_10_s() -> None:
    player = SimPlayer(P, SimSettings(mode="zero", dt=1e-3), (0.3, 1.2), (0.5, -1.0))
    worst = 0.0
    for _ in range(20):
        player.advance(0.5)
        sm = player.sample()
        assert sm.work == 0.0
        T, V = energy_reference(PD, sm.q, sm.qd)
        E0 = sum(energy_reference(PD, (0.3, 1.2), (0.5, -1.0)))
        assert sm.energy0 == pytest.approx(E0, rel=1e-12)
        assert sm.drift == pytest.approx((T + V - E0) / sm.drift_scale, rel=1e-6, abs=1e-12)
        worst = max(worst, abs(sm.drift))
    assert player.time == pytest.approx(10.0)
    assert 0.0 < worst < 1e-6


def test_gravity_compensation_holds_still_and_trajectory_is_inverse_dynamics() -> None:
    player = SimPlayer(P, SimSettings(mode="gravity"), (0.4, -0.9), (0.0, 0.0))
    player.advance(3.0)
    sm = player.sample()
    assert sm.q == pytest.approx((0.4, -0.9), abs=1e-12) and sm.qd == pytest.approx((0, 0))
    assert sm.drift == pytest.approx(0.0, abs=1e-12)

    s = SimSettings(mode="trajectory", amplitude=(0.7, 1.1), frequency=(0.9, 1.3))
    player = SimPlayer(P, s, Q0, QD0)
    player.advance(2.345)
    sm = player.sample()
    q, qd, qdd = Sinusoid(s.amplitude, s.frequency, s.offset).at_scalar(2.345)
    assert sm.q == pytest.approx(q, abs=1e-13) and sm.qdd == pytest.approx(qdd, abs=1e-12)
    np.testing.assert_allclose(sm.tau, closed_form(PD, q, qd, qdd)["total"], rtol=1e-10)
    assert sm.error == (0.0, 0.0) and abs(sm.drift) < 1e-6


def test_computed_torque_tracks_and_a_dropped_term_costs_accuracy() -> None:
    fast = dict(amplitude=(1.0, 1.2), frequency=(1.0, 1.6), offset=(0.3, 0.2))
    full = SimPlayer(P, SimSettings(mode="computed", **fast), Q0, QD0)  # type: ignore[arg-type]
    full.advance(4.0)
    assert full.sample().error_max < 1e-6  # type: ignore[operator]
    assert full.start_state()[0] == pytest.approx((0.3, 0.2))  # starts on the reference
    s = SimSettings(mode="computed", drop=frozenset({"coriolis"}), **fast)  # type: ignore[arg-type]
    lossy = SimPlayer(P, s, Q0, QD0)
    lossy.advance(4.0)
    sm = lossy.sample()
    assert sm.error_max > 1e-4 and sm.error_max > 100 * full.sample().error_max  # type: ignore[operator]
    qr = Sinusoid(**fast).at_scalar(4.0)[0]
    assert sm.q_ref == pytest.approx(qr, abs=1e-13)
    assert sm.error == pytest.approx((qr[0] - sm.q[0], qr[1] - sm.q[1]), abs=1e-15)


# ------------------------------------------------------------------ changing a run


def test_settings_change_at_t0_restarts_and_later_continues_from_now() -> None:
    player = SimPlayer(P, SimSettings(mode="zero"), Q0, QD0)
    assert player.change(SimSettings(mode="constant", tau=(3.0, 0.0))) == "restarted"
    assert player.index == 0 and player.sample().tau == (3.0, 0.0)
    player.advance(0.8)
    before = player.sample()
    kept = player.sample(400)
    outcome = player.change(SimSettings(mode="pd", q_target=(1.0, 0.2)))
    assert outcome == "continued"
    now = player.sample()
    assert now.index == before.index and now.q == before.q and now.qd == before.qd
    assert now.tau != before.tau  # the PD law acts from this instant
    assert player.sample(400) == kept  # the past stays
    player.advance(1.0)
    r = simulate(P, before.q, before.qd, 1.0, 1e-3, torque_law(P, player.settings))
    np.testing.assert_allclose(player.sample().q, r.q[-1], atol=1e-10)
    # energy bookkeeping carries over the change
    assert abs(player.sample().drift) < 1e-5

    assert player.change(player.settings.replace(dt=2e-3)) == "restarted"
    assert player.index == 0
    player.advance(0.5)
    assert player.change(player.settings.replace(mode="trajectory")) == "restarted"


def test_the_speed_limit_stops_a_run_that_spins_up() -> None:
    s = SimSettings(mode="constant", tau=(50.0, 50.0), dt=1e-3)
    player = SimPlayer(P, s, (0.0, 0.0), (0.0, 0.0))
    for _ in range(200):
        player.advance(0.25)
        if player.halted:
            break
    assert player.halted is not None and "faster than" in player.halted
    sm = player.sample()
    assert max(abs(v) for v in sm.qd) > QD_LIMIT
    assert max(abs(v) for v in player.sample(player.index - 1).qd) <= QD_LIMIT
    assert player.advance(1.0) == 0  # stays stopped
    player.restart()
    assert player.halted is None and player.index == 0


def test_chunks_computed_elsewhere_are_accepted_only_when_current() -> None:
    player = SimPlayer(P, SimSettings(), Q0, QD0)
    request = player.request()
    assert request is not None and request.i0 == player.end_index
    assert request.steps == round(CHUNK_S / 1e-3)
    rows = request.compute()
    stale = player.request()
    assert player.accept(request, rows)
    assert stale is not None and not player.accept(stale, rows)  # it starts too early now
    request = player.request()
    assert request is not None
    player.change(SimSettings(mode="gravity"))  # a new generation
    assert not player.accept(request, request.compute())


def test_plot_data_for_the_page_with_a_marker_at_now() -> None:
    player = SimPlayer(P, SimSettings(mode="computed"), Q0, QD0)
    player.advance(6.2)
    while (request := player.request()) is not None:
        player.accept(request, request.compute())
    assert player.page() == (PAGE_S, 2 * PAGE_S) and player.end_index >= round(2 * PAGE_S / 1e-3)
    t, *terms, total, marker = player.plot_torques(1)
    assert len(t) <= PLOT_POINTS + 3 and np.all(np.diff(t) >= 0.0)
    assert t[0] == PAGE_S and t[-1] == pytest.approx(2 * PAGE_S)
    np.testing.assert_allclose(np.sum(terms, axis=0), total, atol=1e-9)
    at = np.flatnonzero(np.isfinite(marker))
    assert len(at) == 2 and np.all(t[at] == player.time)
    assert marker[at[0]] == pytest.approx(min(np.min(terms), np.min(total)))
    assert marker[at[1]] == pytest.approx(max(np.max(terms), np.max(total)))
    sm = player.sample()
    assert total[at[0]] == sm.tau[0]
    t_e, e1, e2, _m = player.plot_error()
    assert len(t_e) == len(t)
    i = at[0]
    assert e1[i] == pytest.approx(sm.error[0] / DEG) and e2[i] == pytest.approx(sm.error[1] / DEG)  # type: ignore[index]


def _pd_torque(s: SimSettings) -> Any:
    """τ = Kp (θ* − θ) − Kd θ̇ + G(q), written out here from the closed form's G."""

    def torque(_t: float, q: Any, qd: Any) -> list[float]:
        g = closed_form(PD, q, qd, (0.0, 0.0))["gravity"]
        return [s.pd_kp * (s.q_target[i] - q[i]) - s.pd_kd * qd[i] + g[i] for i in (0, 1)]

    return torque


def _parse_csv(text: str) -> tuple[list[str], np.ndarray]:
    lines = text.strip().split("\n")
    header = lines[0].split(",")
    rows = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    return header, rows


def test_the_csv_is_the_run_from_t0_to_now_with_units_in_the_header() -> None:
    """Over a run that passed a page and paused between two recorded samples: one row
    every 10 ms and one at the playhead; q from an independent simulate() call, each
    term from the closed form of eqs. 11-12 at that row's q, q̇, q̈."""
    s = SimSettings(mode="pd", q_target=(0.2, -0.4))
    player = SimPlayer(P, s, Q0, QD0)
    for _ in range(40):
        player.advance(0.1557)  # frames of uneven length, across the 5 s page
    assert player.base > 0  # the samples of the first page were dropped from the table
    header, rows = _parse_csv(player.csv())
    assert header[:7] == [
        "t (s)",
        "theta1 (rad)",
        "theta2 (rad)",
        "theta1_dot (rad/s)",
        "theta2_dot (rad/s)",
        "theta1_ddot (rad/s^2)",
        "theta2_ddot (rad/s^2)",
    ]
    assert header[7] == "tau1_inertial (N*m)" and header[-1] == "tau2 (N*m)"
    assert all("(" in h and h.endswith(")") for h in header) and len(header) == 19
    t = rows[:, 0]
    assert t[0] == 0.0 and t[-1] == pytest.approx(player.time, abs=1e-12)
    np.testing.assert_allclose(np.diff(t[:-1]), 0.01, atol=1e-12)  # the 10 ms grid
    assert len(rows) == math.floor(player.time / 0.01 + 1e-9) + 1 + (player.index % 10 != 0)
    r = simulate(P, Q0, QD0, player.time, 1e-3, torque=_pd_torque(s))
    for row in rows[:: len(rows) // 7]:
        i = round(row[0] / 1e-3)
        np.testing.assert_allclose(row[1:5], [*r.q[i], *r.qd[i]], rtol=1e-9, atol=1e-9)
        ref = closed_form(PD, row[1:3], row[3:5], row[5:7])
        for j in (1, 2):
            for name in TERM_NAMES:
                column = header.index(f"tau{j}_{name} (N*m)")
                assert row[column] == pytest.approx(ref[name][j - 1], rel=1e-9, abs=1e-9)
            column = header.index(f"tau{j} (N*m)")
            assert row[column] == pytest.approx(ref["total"][j - 1], rel=1e-9, abs=1e-9)
    player.restart()  # a new run forgets the old record
    assert len(_parse_csv(player.csv())[1]) == 1


def test_cumulative_work_is_exact_for_cubics() -> None:
    for n in (4, 5, 41):
        t = np.linspace(0.0, 2.0, n)
        f = 4 * t**3 + 3 * t**2 - 2 * t + 1
        want = 1.5 + t**4 + t**3 - t**2 + t
        np.testing.assert_allclose(cumulative_work(f, t[1], 1.5), want, atol=1e-12)
    t = np.array([0.0, 0.5, 1.0])  # three samples: exact for quadratics
    np.testing.assert_allclose(cumulative_work(3 * t**2 + 1, 0.5), t**3 + t, atol=1e-14)
    np.testing.assert_allclose(cumulative_work(np.array([1.0, 3.0]), 0.5), [0.0, 1.0])
    assert cumulative_work(np.array([2.0]), 0.1, 7.0).tolist() == [7.0]


def test_the_work_integral_converges_at_fourth_order() -> None:
    """PD control: E - E0 - W shrinks about 16x per halving of dt."""
    worst = []
    for dt in (2e-3, 1e-3):
        s = SimSettings(mode="pd", dt=dt)
        player = SimPlayer(P, s, Q0, QD0)
        balance = 0.0
        for _ in range(8):
            player.advance(0.25)
            balance = max(balance, abs(player.sample().balance))
        worst.append(balance)
    assert worst[0] / worst[1] > 10.0


def test_wrapped_angles() -> None:
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(-7.0) == pytest.approx(-7.0 + 2 * math.pi)
    assert wrap_angle(0.25) == 0.25


# ------------------------------------------------------------------ validation

BAD = [math.nan, math.inf, -math.inf, 1e300, -1e300, "3", None, True, [1.0]]


@pytest.mark.parametrize("key", [spec.key for spec in SIM_INPUTS])
@pytest.mark.parametrize("bad", BAD)
def test_every_input_refuses_garbage_naming_itself(key: str, bad: object) -> None:
    with pytest.raises(ValueError) as info:
        validate_input(key, bad)
    assert str(info.value).startswith(sim_input(key).name + " ")


@pytest.mark.parametrize("key", [spec.key for spec in SIM_INPUTS])
def test_every_input_has_a_range_and_converts_to_si(key: str) -> None:
    spec = sim_input(key)
    with pytest.raises(ValueError, match="must be between"):
        validate_input(key, spec.maximum + spec.step)
    assert validate_input(key, spec.minimum) == pytest.approx(spec.minimum * spec.to_si)
    default = SimSettings().value(key)
    assert spec.minimum <= spec.display(default) <= spec.maximum
    assert spec.label.startswith(spec.name + " (") and spec.label.endswith(")")
    if spec.unit == "deg":
        assert spec.to_si == pytest.approx(math.pi / 180.0)


def test_choices_flags_and_dt() -> None:
    assert validate_choice("Mode", MODE_TITLES["pd"], list(MODE_TITLES.values()))
    with pytest.raises(ValueError, match=r"^Mode must be one of"):
        validate_choice("Mode", "<b>x</b>", list(MODE_TITLES.values()))
    with pytest.raises(ValueError, match=r"^no Coriolis must be on or off"):
        validate_flag("no Coriolis", 1)
    assert validate_dt_ms("0.5") == 5e-4
    with pytest.raises(ValueError, match=r"^dt must be one of"):
        validate_dt_ms("0")
    with pytest.raises(ValueError, match="drop"):
        SimSettings(drop=frozenset({"friction"}))
    with pytest.raises(ValueError, match="mode"):
        SimSettings(mode="fly")
    assert set(MODES) == set(MODE_TITLES)


# ------------------------------------------------------------------ the feature in the app


@pytest.fixture(scope="module")
def lab() -> Iterator[LabApp]:
    app = start(AppConfig(port=0, verbose=False, features=("app.features.simulate:install",)))
    assert app.wait_ready(120)
    assert app.feature_errors == []
    try:
        yield app
    finally:
        app.stop()


class Browser:
    """One raw websocket client and the session and feature it got on the server."""

    def __init__(self, lab: LabApp) -> None:
        before = set(lab.sessions)
        self.client = RawViserClient(f"http://127.0.0.1:{lab.port}")
        deadline = time.monotonic() + 30.0
        while True:
            new = set(lab.sessions) - before
            feature = feature_of(lab.sessions[min(new)]) if new else None
            if feature is not None:
                break
            assert time.monotonic() < deadline, "no session"
            time.sleep(0.02)
        self.session = lab.sessions[min(new)]
        self.feature: SimulateFeature = feature

    def uuid(self, label: str) -> str:
        """The uuid of the widget labelled exactly ``label`` (or starting so, if unique)."""
        self.client.uuid_for_label(label)  # waits until the widget is there
        with self.client._lock:
            items = [(u, str(p.get("label"))) for u, p in self.client.gui.items()]
        exact = [u for u, text in items if text == label]
        start = [u for u, text in items if text.startswith(label)]
        found = exact or start
        assert len(found) == 1, (label, found)
        return found[0]

    def send(self, label: str, value: Any) -> None:
        self.client.set_value(self.uuid(label), value)

    def wait(self, condition: Any, timeout: float = 30.0) -> None:
        """Poll ``condition()``; then let the callback that made it true finish (it holds
        the session lock while it works)."""
        deadline = time.monotonic() + timeout
        while not condition():
            assert time.monotonic() < deadline, "condition not met"
            time.sleep(0.01)
        with self.session.lock:
            pass


@pytest.fixture
def browser(lab: LabApp) -> Iterator[Browser]:
    b = Browser(lab)
    try:
        yield b
    finally:
        b.feature.close()  # ends and joins its thread before the socket goes
        b.client.close()


def _html(b: Browser, testid: str) -> str:
    found = b.client.html_containing(f'data-testid="{testid}"')
    assert found, testid
    return found[-1]


def test_play_pushes_frames_through_the_session_and_pause_stops_the_thread(
    browser: Browser,
) -> None:
    f, session = browser.feature, browser.session
    start_q, start_qd = session.state.q, session.state.qd
    f.play()
    thread = f.thread
    assert f.playing and thread is not None and thread.is_alive()
    browser.wait(lambda: f.player is not None and f.player.time > 0.3)
    with session.lock:  # frame and state agree: every view sees the simulated instant
        sample = f.player.sample()  # type: ignore[union-attr]
        assert session.state.q == sample.q_shown and session.state.qd == sample.qd
        assert session.state.qdd == sample.qdd
    r = simulate(P, start_q, start_qd, sample.t, 1e-3)
    np.testing.assert_allclose(sample.q, r.q[-1], atol=1e-9)
    assert f.frames > 3
    f.pause()
    thread.join(timeout=5.0)
    assert not thread.is_alive() and not f.playing
    stopped = f.player.time
    time.sleep(0.3)
    assert f.player.time == stopped
    browser.wait(lambda: '"paused"' in _html(browser, "sim-status"))


def test_the_thread_stops_when_the_page_goes_away(lab: LabApp) -> None:
    b = Browser(lab)
    b.feature.play()
    thread = b.feature.thread
    assert thread is not None and thread.is_alive()
    b.client.close()  # the browser disconnects
    thread.join(timeout=10.0)
    assert not thread.is_alive()
    assert b.session.closed and not b.feature.playing
    assert not any(t is thread for t in threading.enumerate())


def test_moving_the_arm_elsewhere_pauses_and_play_restarts_from_there(
    browser: Browser,
) -> None:
    f, session = browser.feature, browser.session
    f.play()
    browser.wait(lambda: f.player is not None and f.player.time > 0.1)
    thread = f.thread
    session.update(q=(0.1, 0.2), qd=(0.0, 0.3))  # what a joint slider does
    assert not f.playing and f.player is None
    assert "Play starts again at t = 0" in f.message
    thread.join(timeout=5.0)  # type: ignore[union-attr]
    assert session.state.q == (0.1, 0.2)  # no late frame overwrote the slider
    f.step()
    assert f.player is not None and f.player.time == pytest.approx(STEP_S)
    r = simulate(P, (0.1, 0.2), (0.0, 0.3), STEP_S, 1e-3)
    np.testing.assert_allclose(f.player.sample().q, r.q[-1], atol=1e-12)


def test_widgets_from_the_websocket_set_mode_terms_and_reach_the_law(browser: Browser) -> None:
    f = browser.feature
    browser.send("Mode", MODE_TITLES["computed"])
    browser.wait(lambda: f.settings.mode == "computed" and f.player is not None)
    browser.send("no Coriolis", True)
    browser.wait(lambda: f.settings.drop == frozenset({"coriolis"}))
    browser.send("Kp (1/s²)", 49.0)
    browser.wait(lambda: f.settings.ct_kp == 49.0)
    player = f.player
    assert player is not None and player.settings == f.settings
    law = player.plan.law
    assert law is not None
    want = computed_torque(P, reference_of(f.settings), 49.0, f.settings.ct_kd, drop={"coriolis"})
    for q, qd in STATES:
        assert law(0.7, q, qd) == want(0.7, q, qd)
    q, qd = STATES[0]
    v = _v(reference_of(f.settings), 0.7, q, qd, 49.0, f.settings.ct_kd)
    np.testing.assert_allclose(law(0.7, q, qd), _model(q, qd, v, frozenset({"coriolis"})))
    # the ghost shows the reference, the tracking error is on the page
    assert all(f.ghost.handles[p].visible for p in GHOST_PATHS)
    browser.wait(lambda: 'data-testid="sim-tracking-error"' in _html(browser, "sim-energy-drift"))
    browser.send("Mode", MODE_TITLES["pd"])
    browser.wait(lambda: f.settings.mode == "pd")
    assert not any(f.ghost.handles[p].visible for p in GHOST_PATHS)
    browser.send("target θ1 (deg)", 45.0)
    browser.wait(lambda: f.settings.q_target[0] == pytest.approx(math.pi / 4))


@pytest.mark.parametrize(
    ("label", "bad", "message"),
    [
        ("τ1 (N·m)", math.nan, "τ1 must be a finite number"),
        ("τ2 (N·m)", 1e300, "τ2 must be between -50 and 50 N·m"),
        ("Kp (N·m/rad)", -math.inf, "Kp must be a finite number"),
        ("frequency θ2 (Hz)", 99.0, "frequency θ2 must be between 0 and 3 Hz"),
        ("speed (× real time)", 0.0, "speed must be between 0.1 and 2"),
        ("Mode", "<script>x</script>", "Mode must be one of"),
        ("dt (ms)", "0.001", "dt must be one of"),
        ("Reference", "spline", "Reference must be one of"),
    ],
)
def test_garbage_from_the_websocket_shows_a_message_and_changes_nothing(
    browser: Browser, label: str, bad: Any, message: str
) -> None:
    f, session = browser.feature, browser.session
    f.step()
    before_settings, before_state = f.settings, session.state
    before_time = f.player.time  # type: ignore[union-attr]
    browser.send(label, bad)
    browser.wait(lambda: any(message in h for h in browser.client.html_containing("role=")))
    alert = next(h for h in browser.client.html_containing("role=") if message in h)
    assert "<script>" not in alert  # escaped
    assert f.settings == before_settings and session.state == before_state
    assert f.player is not None and f.player.time == before_time


def test_step_and_back_buttons_and_reset_everything(browser: Browser) -> None:
    f, session = browser.feature, browser.session
    group = browser.uuid("Playback")
    for _ in range(3):
        browser.client.set_value(group, f"Step +{STEP_S * 1e3:g} ms")
    browser.wait(lambda: f.player is not None and f.player.index == 30)
    assert f.player.time == pytest.approx(3 * STEP_S)  # type: ignore[union-attr]
    browser.wait(lambda: 'data-value="0.03' in _html(browser, "sim-time"))
    browser.client.set_value(group, "Back to t = 0")
    browser.wait(lambda: f.player.index == 0)  # type: ignore[union-attr]
    browser.send("Mode", MODE_TITLES["trajectory"])
    browser.wait(lambda: f.settings.mode == "trajectory")
    f.play()
    browser.wait(lambda: f.player.time > 0.1)  # type: ignore[union-attr]
    session.reset()
    assert not f.playing and f.player is None and f.settings == SimSettings()
    assert f.mode.value == MODE_TITLES["zero"]


class _Counter:
    def __init__(self) -> None:
        self.calls = 0


def test_frames_create_no_nodes_and_touch_few_handles(
    browser: Browser, monkeypatch: pytest.MonkeyPatch
) -> None:
    f, session = browser.feature, browser.session
    browser.send("Mode", MODE_TITLES["computed"])
    browser.wait(lambda: f.settings.mode == "computed")
    counter = _Counter()
    for api in (session.scene, session.gui):
        for name in dir(api):
            if name.startswith("add_"):
                original = getattr(api, name)

                def counted(*a: Any, _o: Any = original, **k: Any) -> Any:
                    counter.calls += 1
                    return _o(*a, **k)

                monkeypatch.setattr(api, name, counted)
    handles = dict(f.ghost.handles)
    f.play()
    browser.wait(lambda: f.frames >= 40)
    f.pause()
    assert counter.calls == 0
    assert f.ghost.handles == handles
    assert f.player is not None and f.player.time > 1.0


def test_speed_scales_the_frame_time_and_hidden_terms_leave_the_plots(browser: Browser) -> None:
    f, session = browser.feature, browser.session
    browser.send("speed (× real time)", 0.5)
    browser.wait(lambda: f.settings.speed == 0.5)
    f.step()
    with session.lock, session.batch():
        start = f.player.index  # type: ignore[union-attr]
        f._tick(0.1)  # one frame that took 0.1 s of wall time
        assert f.player.index - start == 50  # type: ignore[union-attr]
    shown = [s.get("show", True) for s in f.plots["tau1"].series[1:6]]
    assert shown == [True] * 5
    session.apply(lambda s: s.replace(view=s.view.with_term("coriolis", False)))
    series = {s["label"]: s.get("show", True) for s in f.plots["tau2"].series}
    assert series["Coriolis"] is False and series["inertial"] is True
    assert f.player is not None  # hiding a term does not stop a run


def test_while_playing_the_panels_are_light_and_come_back_whole_on_pause(
    browser: Browser,
) -> None:
    """During play: the ledger keeps each term's value and bar but no MathML, the matrix
    panel is a note, and all of it is drawn from the frame's own sample; on pause the
    full panels (substituted formulas, matrices) come back."""
    f, session = browser.feature, browser.session
    f.play()
    browser.wait(lambda: f.player is not None and f.player.time > 0.2)
    with session.lock:
        assert session.state.view.option(PLAYING_OPTION) is True
        sample = f.player.sample()  # type: ignore[union-attr]
        ledgers = [session.torque_panel._last[k] for k in (1, 3)]
        matrices = session.matrix_panel._last
    # light rows only: no worked substitutions, no sum line
    assert all(text is not None and 'class="rdl-sub"' not in text for text in ledgers)
    assert all("sum-tau" not in (text or "") for text in ledgers)
    assert 'data-testid="matrices-playing"' in matrices
    shown = values_from_html([t for t in ledgers if t is not None])
    for joint in (1, 2):  # the ledger shows this frame's sample (9 significant digits)
        for term in TERMS:
            expected = sample.terms[term][joint - 1]
            assert shown[f"tau{joint}-{term}"] == pytest.approx(expected, rel=1e-8, abs=1e-12)
        assert shown[f"tau{joint}-total"] == pytest.approx(sample.tau[joint - 1], rel=1e-8)
    f.pause()
    with session.lock:
        assert session.state.view.option(PLAYING_OPTION) is False
        ledgers = [session.torque_panel._last[k] for k in (1, 3)]
        assert all(text is not None and 'class="rdl-sub"' in text for text in ledgers)
        assert all("sum-tau" in (text or "") for text in ledgers)
        assert "matrices-playing" not in session.matrix_panel._last


def test_a_playing_mark_that_nobody_refreshes_is_cleared(browser: Browser) -> None:
    """A follower whose presenter stops sending (or who stops following) gets its full
    panels back: the mark is dropped once the state stays the same for a while."""
    session = browser.session
    session.update(view=session.state.view.with_option(PLAYING_OPTION, True), q=(0.3, 0.4))
    with session.lock:
        assert 'class="rdl-sub"' not in (session.torque_panel._last[1] or "")
    browser.wait(lambda: session.state.view.option(PLAYING_OPTION) is False, timeout=5.0)
    with session.lock:
        assert 'class="rdl-sub"' in (session.torque_panel._last[1] or "")
        assert session.state.q == (0.3, 0.4)


def test_the_scrub_slider_shows_a_recorded_instant_and_the_run_stays(browser: Browser) -> None:
    f, session = browser.feature, browser.session
    start_q, start_qd = session.state.q, session.state.qd
    for _ in range(80):
        f.step()  # 0.8 s of free swing, paused
    assert f.player is not None
    end = f.player.time
    assert end == pytest.approx(0.8) and f.scrub.visible and f.scrub.max == pytest.approx(end)
    browser.send(SCRUB_LABEL, 0.37)
    browser.wait(lambda: f.scrubbed is not None)
    r = simulate(P, start_q, start_qd, 0.37, 1e-3)  # an independent run to t = 0.37 s
    with session.lock:
        assert f.scrubbed is not None and f.scrubbed.t == pytest.approx(0.37, abs=1e-12)
        np.testing.assert_allclose(session.state.q, r.q[-1], atol=1e-10)
        np.testing.assert_allclose(session.state.qd, r.qd[-1], atol=1e-10)
        assert f.player.time == end  # the run itself did not move
        sample = f.scrubbed
    browser.wait(lambda: 'data-value="0.37' in _html(browser, "sim-time"))  # in flight
    ledger = values_from_html([session.torque_panel._last[1] or ""])
    assert ledger["tau1-total"] == pytest.approx(sample.tau[0], rel=1e-9, abs=1e-9)
    t, *_terms, marker = f.player.plot_recorded(1, sample)
    at = np.flatnonzero(np.isfinite(marker))
    assert len(at) == 2 and t[at[0]] == t[at[1]] == sample.t
    assert t.max() == pytest.approx(end)  # the record only, nothing ahead of the run
    browser.send(SCRUB_LABEL, 5.0)  # beyond the run: a message, nothing changes
    browser.wait(lambda: f.errors["scrub"].visible)
    assert "between 0 and 0.800 s" in f.errors["scrub"].content
    assert f.scrubbed is sample
    f.step()  # Step (and Play) go on from the end of the run
    assert f.player.time == pytest.approx(end + STEP_S) and f.scrubbed is None


def test_the_energy_plot_is_t_v_their_sum_and_the_work_over_the_page() -> None:
    s = SimSettings(mode="constant", tau=(3.0, -1.0))
    player = SimPlayer(P, s, Q0, QD0)
    player.advance(1.234)
    t, kinetic, potential, total, work, marker = player.plot_energy()
    at = np.flatnonzero(np.isfinite(marker))
    assert len(at) == 2 and t[at[0]] == t[at[1]] == player.time
    r = simulate(P, Q0, QD0, float(t.max()), 1e-3, torque=lambda _t, _q, _qd: (3.0, -1.0))
    for k in range(0, len(t), max(1, len(t) // 9)):
        i = round(t[k] / 1e-3)
        T, V = energy_reference(PD, r.q[i], r.qd[i])
        assert kinetic[k] == pytest.approx(T, rel=1e-8, abs=1e-9)
        assert potential[k] == pytest.approx(V, rel=1e-8, abs=1e-9)
        assert total[k] == pytest.approx(T + V, rel=1e-8, abs=1e-9)
        # a constant torque's work is tau . (q - q0)
        exact = 3.0 * (r.q[i][0] - Q0[0]) - 1.0 * (r.q[i][1] - Q0[1])
        assert work[k] == pytest.approx(exact, rel=1e-7, abs=1e-9)
    sample = player.recorded(0.5)
    t, *_series, marker = player.plot_recorded_energy(sample)
    at = np.flatnonzero(np.isfinite(marker))
    assert t[at[0]] == sample.t == pytest.approx(0.5) and t.max() == pytest.approx(player.time)


def test_the_tip_trail_follows_the_run_and_can_be_switched_off(browser: Browser) -> None:
    f, session = browser.feature, browser.session
    start_q, start_qd = session.state.q, session.state.qd
    assert not f.trail.visible  # no run yet
    for _ in range(30):
        f.step()  # 0.3 s, paused: the trail is drawn at every pause
    p = session.state.params
    r = simulate(P, start_q, start_qd, 0.3, 1e-3)

    def tip_at(i: int) -> tuple[float, float]:
        q1, q2 = r.q[i]
        return (
            p.l1 * math.cos(q1) + p.l2 * math.cos(q1 + q2),
            p.l1 * math.sin(q1) + p.l2 * math.sin(q1 + q2),
        )

    points = np.asarray(f.trail.points)
    assert f.trail.visible and points.shape == (40, 2, 3)
    np.testing.assert_allclose(points[-1, 1, :2], tip_at(300), atol=1e-6)  # ends at the tip
    np.testing.assert_allclose(points[0, 0, :2], tip_at(0), atol=1e-6)  # from t = 0 (< 2 s)
    np.testing.assert_allclose(points[1:, 0], points[:-1, 1])  # one connected path
    browser.send("tip trail", False)
    browser.wait(lambda: not f.trail.visible)
    browser.send("tip trail", True)
    browser.wait(lambda: f.trail.visible)
    session.update(q=(0.1, 0.2))  # the arm moved elsewhere: the run, and its trail, go
    assert not f.trail.visible


def _phase_points(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    keep = np.isfinite(y)
    return np.stack([x[keep], y[keep]], axis=1)


def test_the_phase_plane_is_each_joints_angle_and_rate_with_dots_at_now() -> None:
    """Every dot of joint i is (θi wrapped, in degrees; θ̇i) of one state of an
    independent run over the page as computed, x ascends (uPlot's rule), and the two
    "now" dots are the playhead's states; look-back puts them at the sample."""
    player = SimPlayer(P, SimSettings(), Q0, QD0)
    player.advance(1.2)
    x, y1, y2, now = player.plot_phase()
    assert np.all(np.diff(x) >= 0.0) and np.all((-180.0 <= x) & (x < 180.0))
    computed = player.end_index * player.dt  # the page as computed (ahead of the playhead)
    r = simulate(P, Q0, QD0, computed, 1e-3)  # the free swing, one long run
    wrapped = (r.q + math.pi) % (2 * math.pi) - math.pi
    for joint, y in ((0, y1), (1, y2)):
        dots = _phase_points(x, y)
        assert 40 <= len(dots) <= PLOT_POINTS + 3
        run = np.stack([np.degrees(wrapped[:, joint]), r.qd[:, joint]], axis=1)
        for dot in dots:  # each dot is one state of the run (to 1e-9)
            assert float(np.min(np.max(np.abs(run - dot), axis=1))) < 1e-9
        # the page's first state is there
        assert float(np.min(np.max(np.abs(dots - run[0]), axis=1))) < 1e-9
    here = _phase_points(x, now)
    assert len(here) == 2
    sample = player.sample()
    expected = {(math.degrees(sample.q_shown[j]), sample.qd[j]) for j in (0, 1)}
    for got in here:
        assert min(abs(got[0] - a) + abs(got[1] - b) for a, b in expected) < 1e-9
    # while playing: no "now" dots
    assert not np.any(np.isfinite(player.plot_phase(marker=False)[3]))
    recorded = player.recorded(0.5)
    x, _y1, _y2, now = player.plot_recorded_phase(recorded)
    i = round(0.5 / 1e-3)
    dots = sorted(_phase_points(x, now).tolist())
    want = sorted([[math.degrees(wrapped[i, j]), r.qd[i, j]] for j in (0, 1)])
    np.testing.assert_allclose(dots, want, atol=1e-9)
