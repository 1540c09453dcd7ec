"""Free motion of serial arms (app.physics.free_motion) against Pinocchio's forward dynamics.

Pinocchio's ``aba`` (articulated-body algorithm, a different method from the app's
H⁻¹(C + G)) gives the reference acceleration; its ``computeKineticEnergy`` and
``computePotentialEnergy`` the reference energies.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pin_support import pin_config, pin_model

from app.physics.free_motion import FreeState, free_acceleration, free_step, serial_energy
from app.robots import load_robot

angles = st.floats(-3.0, 3.0, allow_nan=False)
rates = st.floats(-3.0, 3.0, allow_nan=False)


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(["planar3", "elbow3", "arm6"]), st.data())
def test_the_acceleration_is_pinocchios_forward_dynamics(name: str, data: st.DataObject) -> None:
    arm = load_robot(name)
    model, pdata = pin_model(name)
    q = np.array(data.draw(st.lists(angles, min_size=arm.n, max_size=arm.n)))
    qd = np.array(data.draw(st.lists(rates, min_size=arm.n, max_size=arm.n)))
    ours = free_acceleration(arm, q, qd)
    ref = pin.aba(model, pdata, pin_config(model, q), qd, np.zeros(arm.n))
    np.testing.assert_allclose(ours, ref, rtol=1e-8, atol=1e-8)


@pytest.mark.parametrize("name", ["planar3", "elbow3"])
def test_energy_matches_pinocchio_up_to_a_constant(name: str) -> None:
    arm = load_robot(name)
    model, pdata = pin_model(name)
    rng = np.random.default_rng(3)
    offsets = []
    for _ in range(4):
        q, qd = rng.uniform(-1.0, 1.0, size=(2, arm.n))
        kinetic, potential = serial_energy(arm, q, qd)
        config = pin_config(model, q)
        assert kinetic == pytest.approx(pin.computeKineticEnergy(model, pdata, config, qd))
        offsets.append(potential - pin.computePotentialEnergy(model, pdata, config))
    # the two potentials differ by one constant (their zero), whatever the pose
    assert np.ptp(offsets) < 1e-9


def test_a_swing_keeps_its_energy_and_follows_pinocchio() -> None:
    arm = load_robot("planar3")  # continuous joints: no end stop takes energy out
    model, pdata = pin_model("planar3")
    state = FreeState(0.0, (0.3, -0.4, 0.5), (0.0, 0.5, -0.2))
    q, qd = np.array(state.q), np.array(state.qd)
    dt = 1.0 / 240.0
    start = sum(serial_energy(arm, q, qd))

    def acc(x: np.ndarray, v: np.ndarray) -> np.ndarray:
        return np.asarray(pin.aba(model, pdata, pin_config(model, x), v, np.zeros(arm.n)))

    for _ in range(240):  # one second
        state = free_step(arm, state, dt)
        k1 = (qd, acc(q, qd))
        k2 = (qd + 0.5 * dt * k1[1], acc(q + 0.5 * dt * k1[0], qd + 0.5 * dt * k1[1]))
        k3 = (qd + 0.5 * dt * k2[1], acc(q + 0.5 * dt * k2[0], qd + 0.5 * dt * k2[1]))
        k4 = (qd + dt * k3[1], acc(q + dt * k3[0], qd + dt * k3[1]))
        q = q + dt / 6.0 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        qd = qd + dt / 6.0 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    assert state.t == pytest.approx(1.0)
    np.testing.assert_allclose(state.q, q, atol=1e-8)
    np.testing.assert_allclose(state.qd, qd, atol=1e-7)
    end = sum(serial_energy(arm, np.array(state.q), np.array(state.qd)))
    assert abs(end - start) < 1e-5 * (1.0 + abs(start))


def test_an_end_stop_holds_the_joint_at_its_limit() -> None:
    arm = load_robot("scara")  # the quill (joint 3) travels 0 ... 0.15 m and falls
    state = FreeState(0.0, (0.0, 0.0, 0.149, 0.0), (0.0, 0.0, 0.5, 0.0))
    stopped = False
    for _ in range(40):
        state = free_step(arm, state, 1.0 / 120.0)
        stopped = stopped or state.stopped
        assert 0.0 <= state.q[2] <= 0.15
    assert stopped and state.q[2] == pytest.approx(0.15) and state.qd[2] == 0.0


def test_a_step_needs_a_positive_time() -> None:
    arm = load_robot("planar3")
    with pytest.raises(ValueError, match="dt must be > 0 s"):
        free_step(arm, FreeState(0.0, (0.0,) * 3, (0.0,) * 3), 0.0)
