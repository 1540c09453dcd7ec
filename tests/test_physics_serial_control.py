"""Driven motion of serial arms (app.physics.free_motion.driven_step with the laws of
app.physics.serial_control), checked against Pinocchio and against what each law must do.

Pinocchio's ``aba`` gives the reference forward dynamics q̈ = H⁻¹(τ − C − G), and its
``rnea`` the torque a computed-torque law must apply; energies are the app's own
``serial_energy``, checked against Pinocchio in test_physics_free_motion.py.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pin_support import pin_config, pin_model

from app.physics.free_motion import FreeState, driven_step, forward_acceleration, serial_energy
from app.physics.serial import SerialArm
from app.physics.serial_control import SerialControl
from app.robots import load_robot

DT = 1.0 / 240.0


def _run(
    name: str, control: SerialControl, q0: np.ndarray, qd0: np.ndarray, seconds: float
) -> tuple[SerialArm, FreeState]:
    """``seconds`` of motion in steps of DT, or shorter where the law needs it."""
    arm = load_robot(name)
    law = control.law(arm)
    state = FreeState(0.0, tuple(q0), tuple(qd0))
    while state.t < seconds - 1e-12:
        dt = min(DT, control.max_step_s(arm, np.array(state.q)), seconds - state.t)
        state = driven_step(arm, state, dt, law)
    return arm, state


small = st.floats(-2.0, 2.0, allow_nan=False)


@settings(max_examples=30, deadline=None)
@given(st.sampled_from(["planar3", "elbow3", "arm6"]), st.data())
def test_forward_acceleration_with_torques_is_pinocchios_aba(
    name: str, data: st.DataObject
) -> None:
    arm = load_robot(name)
    model, pdata = pin_model(name)
    q, qd = (np.array(data.draw(st.lists(small, min_size=arm.n, max_size=arm.n))) for _ in "ab")
    tau = np.array(data.draw(st.lists(st.floats(-30, 30), min_size=arm.n, max_size=arm.n)))
    ours = forward_acceleration(arm, q, qd, tau)
    ref = pin.aba(model, pdata, pin_config(model, q), qd, tau)
    np.testing.assert_allclose(ours, ref, rtol=1e-8, atol=1e-8)


@pytest.mark.parametrize("name", ["planar3", "arm6"])
def test_computed_torque_applies_pinocchios_inverse_dynamics_of_v(name: str) -> None:
    arm = load_robot(name)
    model, pdata = pin_model(name)
    centre = tuple(0.1 * (i + 1) for i in range(arm.n))
    control = SerialControl(mode="computed", centre=centre)
    law = control.law(arm)
    assert law is not None
    q, qd, t = np.array(centre) + 0.05, np.full(arm.n, 0.3), 0.7
    qr, qdr, qddr = control.reference(arm, t)
    v = qddr + 20.0 * (qdr - qd) + 100.0 * (qr - q)
    expected = pin.rnea(model, pdata, pin_config(model, q), qd, v)
    np.testing.assert_allclose(law(t, q, qd), expected, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("name", ["planar3", "arm6"])
def test_computed_torque_tracks_the_reference_and_a_dropped_term_shows(name: str) -> None:
    n = load_robot(name).n
    centre = np.array([0.3 * (-1) ** i for i in range(n)])
    start = SerialControl(mode="computed", centre=tuple(centre))
    qr0, qdr0, _ = start.reference(load_robot(name), 0.0)
    arm, state = _run(name, start, qr0, qdr0, 2.0)  # starting on the reference
    qr, _, _ = start.reference(arm, state.t)
    assert not state.stopped
    assert np.max(np.abs(np.array(state.q) - qr)) < 1e-6  # the model is exact
    dropped = SerialControl(mode="computed", centre=tuple(centre), drop=frozenset({"gravity"}))
    arm, state = _run(name, dropped, qr0, qdr0, 2.0)
    qr, _, _ = dropped.reference(arm, state.t)
    # without G the arm sags until the feedback holds the weight: e ≈ Kp⁻¹ H⁻¹ G
    assert np.max(np.abs(np.array(state.q) - qr)) > 1e-3


def test_gravity_compensation_holds_an_arm_at_rest() -> None:
    q0 = np.array([0.4, -0.7, 1.1])
    _, state = _run("planar3", SerialControl(mode="gravity"), q0, np.zeros(3), 1.0)
    np.testing.assert_allclose(state.q, q0, atol=1e-9)
    np.testing.assert_allclose(state.qd, 0.0, atol=1e-9)


def _pd_energy(arm: SerialArm, control: SerialControl, state: FreeState) -> float:
    """T + ½ eᵀ Kp e, e = q* − q: with PD + G it can only fall (dE/dt = −q̇ᵀ Kd q̇)."""
    q, qd = np.array(state.q), np.array(state.qd)
    error = np.array(control.target) - q
    kp, _ = control.pd_gains(arm)
    return serial_energy(arm, q, qd)[0] + 0.5 * float(error @ (kp * error))


def test_pd_gains_are_each_joints_inertia_at_the_target_times_omega_squared() -> None:
    arm = load_robot("arm6")
    model, pdata = pin_model("arm6")
    target = (0.3, 0.2, -0.4, 0.5, -0.6, 0.7)
    control = SerialControl(mode="pd", target=target, pd_omega=4.0, pd_zeta=0.8)
    H = pin.crba(model, pdata, pin_config(model, np.array(target)))
    inertia = np.diag(H)  # crba fills the upper triangle; the diagonal is whole
    kp, kd = control.pd_gains(arm)
    np.testing.assert_allclose(kp, 16.0 * inertia, rtol=1e-9)
    np.testing.assert_allclose(kd, 2.0 * 0.8 * 4.0 * inertia, rtol=1e-9)
    law = control.law(arm)
    assert law is not None
    q, qd = np.zeros(6), np.full(6, 0.2)
    g = pin.computeGeneralizedGravity(model, pdata, pin_config(model, q))
    expected = kp * (np.array(target) - q) - kd * qd + g
    np.testing.assert_allclose(law(0.0, q, qd), expected, rtol=1e-9, atol=1e-9)


def test_pd_with_gravity_holds_its_target_and_only_loses_energy_on_the_way() -> None:
    target = (0.5, -0.4, 0.3)
    control = SerialControl(mode="pd", target=target)  # the app's gains
    arm, state = _run("planar3", control, np.array(target), np.zeros(3), 1.0)
    np.testing.assert_allclose(state.q, target, atol=1e-9)  # at rest at q*: stays
    state = FreeState(0.0, (0.0, 0.0, 0.0), (1.0, -1.0, 2.0))
    law = control.law(arm)
    energies = [_pd_energy(arm, control, state)]
    for _ in range(200):
        dt = min(DT, control.max_step_s(arm, np.array(state.q)))
        state = driven_step(arm, state, dt, law)
        energies.append(_pd_energy(arm, control, state))
    assert np.all(np.diff(energies) <= 1e-9)
    assert energies[-1] < 0.5 * energies[0]


def test_pd_without_gravity_lets_the_arm_sag_from_its_target() -> None:
    target = (0.5, -0.4, 0.3)
    sag = SerialControl(mode="pd", target=target, pd_gravity=False)
    _, state = _run("planar3", sag, np.array(target), np.zeros(3), 0.5)
    assert np.max(np.abs(np.array(state.q) - np.array(target))) > 1e-2


@pytest.mark.parametrize("mode", ["pd", "computed"])
def test_energy_changes_by_the_motors_work(mode: str) -> None:
    """E − E0 = W = ∫ τᵀq̇ dt (the energy balance with motors), to the integrator's
    error, which falls as dt⁴: halving the step cuts it by more than 8."""
    q0, qd0 = np.array([0.2, 0.5, -0.3]), np.array([1.0, -0.5, 0.8])
    control = SerialControl(mode=mode, target=(1.0, 0.0, -1.0), centre=(0.0, 0.5, 0.0))
    arm = load_robot("planar3")
    law = control.law(arm)
    e0 = sum(serial_energy(arm, q0, qd0))
    misses = []
    for dt in (1e-3, 5e-4):
        state = FreeState(0.0, tuple(q0), tuple(qd0))
        for _ in range(round(0.5 / dt)):
            state = driven_step(arm, state, dt, law)
        e1 = sum(serial_energy(arm, np.array(state.q), np.array(state.qd)))
        assert abs(state.work) > 1.0  # the motors really worked
        misses.append(abs(e1 - e0 - state.work))
    assert misses[0] < 1e-5 * abs(state.work)
    assert misses[1] < misses[0] / 8.0


def test_free_motion_does_no_work() -> None:
    _, state = _run("planar3", SerialControl(), np.array([0.5, 0.2, 0.1]), np.zeros(3), 0.5)
    assert state.work == 0.0


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"mode": "fly"}, "mode"),
        ({"drop": {"friction"}}, "drop"),
        ({"pd_omega": -1.0}, "pd_omega"),
        ({"ct_kd": math.inf}, "ct_kd"),
        ({"target": (math.nan,)}, "target"),
        ({"frequency_hz": -2.0}, "frequency_hz"),
    ],
)
def test_a_bad_setting_names_its_field(kwargs: dict[str, object], field: str) -> None:
    with pytest.raises(ValueError, match=rf"^{field}"):
        SerialControl(**kwargs)  # type: ignore[arg-type]


def test_a_vector_of_the_wrong_length_is_refused_when_the_law_is_made() -> None:
    arm = load_robot("planar3")
    with pytest.raises(ValueError, match=r"^target needs 3 entries"):
        SerialControl(mode="pd", target=(0.1, 0.2)).law(arm)
    with pytest.raises(ValueError, match=r"^centre needs 3 entries"):
        SerialControl(mode="computed").law(arm)


def test_the_step_limit_is_what_keeps_a_stiff_pd_loop_stable() -> None:
    """With ω = 100 rad/s, planar3's PD loop decays at several hundred per second:
    1/240 s steps blow up, the law's own step limit does not."""
    arm = load_robot("planar3")
    control = SerialControl(mode="pd", target=(0.5, -0.4, 0.3), pd_omega=100.0)
    assert control.max_step_s(arm, np.zeros(3)) < DT / 3
    law = control.law(arm)
    state = FreeState(0.0, (0.0,) * 3, (0.0,) * 3)
    ran_away = False
    with np.errstate(all="ignore"):
        for _ in range(240):
            try:
                state = driven_step(arm, state, DT, law)
            except ValueError as exc:  # the torques overflowed
                assert "finite torques" in str(exc)
                ran_away = True
                break
    assert ran_away or not np.max(np.abs(np.array(state.q) - (0.5, -0.4, 0.3))) < 1.0
    state = FreeState(0.0, (0.0,) * 3, (0.0,) * 3)
    energies = [_pd_energy(arm, control, state)]
    for _ in range(300):  # the same law, each step within the limit: it settles
        state = driven_step(arm, state, min(DT, control.max_step_s(arm, np.array(state.q))), law)
        energies.append(_pd_energy(arm, control, state))
    assert np.all(np.diff(energies) <= 1e-9)


def test_free_and_gravity_laws_need_no_step_limit() -> None:
    arm = load_robot("arm6")
    for mode in ("zero", "gravity"):
        assert SerialControl(mode=mode).max_step_s(arm, np.zeros(6)) == math.inf
