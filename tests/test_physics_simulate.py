"""Forward dynamics (RK4), energy, and the controllers of the simulation mode."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from test_physics_reference import closed_form, energy_reference

from app.physics import ArmParams, simulate
from app.physics.control import (
    QuinticMove,
    Sinusoid,
    computed_torque,
    constant_torque,
    gravity_compensation,
    gravity_torque,
    pd_control,
)

P = ArmParams.default()
PD = P.as_dict()


def _rhs_reference(p: dict, torque=None):
    """qdd from the independent closed form: solve H qdd = tau - C - G."""

    def f(t, y):
        q, qd = y[:2], y[2:]
        tau = np.zeros(2) if torque is None else np.asarray(torque(t, tuple(q), tuple(qd)))
        ref = closed_form(p, q, qd, (0.0, 0.0))
        H = np.array(ref["H"])
        bias = np.add(np.add(ref["centripetal"], ref["coriolis"]), ref["gravity"])
        return np.concatenate([qd, np.linalg.solve(H, tau - bias)])

    return f


def test_free_pendulum_conserves_energy() -> None:
    r = simulate(P, [0.3, 1.2], [0.5, -1.0], 10.0, 1e-3)
    E = r.kinetic + r.potential
    assert r.t.shape == (10001,) and r.t[-1] == pytest.approx(10.0)
    drift = np.abs(E - E[0]).max() / max(abs(E[0]), r.kinetic.max())
    assert drift < 1e-6
    # the recorded energies are those of the independent formula
    for i in (0, 5000, 10000):
        T, V = energy_reference(PD, r.q[i], r.qd[i])
        assert r.kinetic[i] == pytest.approx(T, rel=1e-9, abs=1e-12)
        assert r.potential[i] == pytest.approx(V, rel=1e-9, abs=1e-12)


def test_agrees_with_solve_ivp() -> None:
    q0, qd0 = [0.8, -0.4], [0.0, 1.5]
    r = simulate(P, q0, qd0, 2.0, 1e-3)
    ref = solve_ivp(_rhs_reference(PD), (0.0, 2.0), [*q0, *qd0], method="DOP853",
                    rtol=1e-10, atol=1e-12, t_eval=r.t[::100])  # fmt: skip
    np.testing.assert_allclose(r.q[::100], ref.y[:2].T, atol=1e-8)
    np.testing.assert_allclose(r.qd[::100], ref.y[2:].T, atol=1e-7)


def test_agrees_with_solve_ivp_under_a_torque_law() -> None:
    law = pd_control(P, [1.0, -0.5], kp=30.0, kd=5.0)
    r = simulate(P, [0.0, 0.0], [0.0, 0.0], 2.0, 1e-3, law)
    ref = solve_ivp(_rhs_reference(PD, law), (0.0, 2.0), [0, 0, 0, 0], method="DOP853",
                    rtol=1e-10, atol=1e-12, t_eval=r.t[::100])  # fmt: skip
    np.testing.assert_allclose(r.q[::100], ref.y[:2].T, atol=1e-8)


def test_recorded_torque_accelerations_and_terms_are_consistent() -> None:
    law = constant_torque([2.0, -1.0])
    r = simulate(P, [0.2, 0.3], [0.0, 0.0], 0.5, 1e-3, law)
    np.testing.assert_allclose(r.tau, np.tile([2.0, -1.0], (len(r.t), 1)))
    np.testing.assert_allclose(r.terms.total, r.tau, atol=1e-9)  # inverse of forward dynamics
    # qdd matches a finite difference of the recorded velocity
    fd = (r.qd[2:] - r.qd[:-2]) / (2e-3)
    np.testing.assert_allclose(r.qdd[1:-1], fd, rtol=1e-3, atol=2e-3)
    with pytest.raises(ValueError):
        r.q[0, 0] = 1.0


def test_gravity_compensation_holds_the_arm_still() -> None:
    for q0 in ([0.3, 0.5], [-1.2, 2.0], [math.pi / 2, 0.0]):
        r = simulate(P, q0, [0.0, 0.0], 5.0, 1e-3, gravity_compensation(P))
        np.testing.assert_allclose(r.q, np.tile(q0, (len(r.t), 1)), atol=1e-10)
        np.testing.assert_allclose(r.qd, 0.0, atol=1e-10)
    ref = closed_form(PD, (0.3, 0.5), (0, 0), (0, 0))["gravity"]
    assert gravity_torque(P, (0.3, 0.5)) == pytest.approx(ref)


def test_pd_control_reaches_the_target() -> None:
    r = simulate(P, [0.0, 0.0], [0.0, 0.0], 6.0, 1e-3, pd_control(P, [0.7, -0.4]))
    np.testing.assert_allclose(r.q[-1], [0.7, -0.4], atol=1e-4)
    # without gravity compensation a PD law sags below the target
    r2 = simulate(P, [0.0, 0.0], [0.0, 0.0], 6.0, 1e-3,
                  pd_control(P, [0.7, -0.4], gravity_comp=False))  # fmt: skip
    assert np.abs(r2.q[-1] - [0.7, -0.4]).max() > 0.05


FAST = Sinusoid(amplitude=(1.0, 1.2), frequency=(1.0, 1.6), offset=(0.3, 0.2))


def _tracking_error(reference, drop=()) -> float:
    q0, qd0, _ = reference.at_scalar(0.0)
    r = simulate(P, q0, qd0, 4.0, 1e-3, computed_torque(P, reference, drop=drop))
    q_ref, _, _ = reference.at(r.t)
    return float(np.abs(r.q - q_ref).max())


def test_computed_torque_with_the_full_model_tracks_the_reference() -> None:
    assert _tracking_error(FAST) < 1e-6
    move = QuinticMove(q_start=(0.0, 0.0), q_end=(1.2, -0.8), duration=1.5, t_start=0.5)
    assert _tracking_error(move) < 1e-6


def test_dropping_a_term_costs_tracking_accuracy() -> None:
    full = _tracking_error(FAST)
    no_coriolis = _tracking_error(FAST, drop=("coriolis",))
    assert no_coriolis > 100 * full and no_coriolis > 1e-4
    for name in ("inertial", "coupling", "centripetal", "gravity"):
        assert _tracking_error(FAST, drop=(name,)) > 100 * full, name
    with pytest.raises(ValueError, match="drop must name term groups"):
        computed_torque(P, FAST, drop=("friction",))


def test_reference_derivatives_are_consistent() -> None:
    move = QuinticMove(q_start=(0.1, -0.2), q_end=(1.0, 0.5), duration=2.0, t_start=0.3)
    for ref in (FAST, move):
        t = np.linspace(0.0, 3.0, 30001)
        q, qd, qdd = ref.at(t)
        assert q.shape == qd.shape == qdd.shape == (30001, 2)
        np.testing.assert_allclose(np.gradient(q, t, axis=0)[1:-1], qd[1:-1], atol=2e-3)
        np.testing.assert_allclose(np.gradient(qd, t, axis=0)[1:-1], qdd[1:-1], atol=2e-2)
        for i in (0, 7777, 30000):
            scalar = ref.at_scalar(float(t[i]))
            np.testing.assert_allclose(np.array(scalar), np.array([q[i], qd[i], qdd[i]]),
                                       atol=1e-12)  # fmt: skip
    q, qd, qdd = move.at(np.array([0.0, 0.3, 2.3, 5.0]))
    np.testing.assert_allclose(q[[0, 1]], [[0.1, -0.2]] * 2)
    np.testing.assert_allclose(q[[2, 3]], [[1.0, 0.5]] * 2)
    np.testing.assert_allclose(qd[[1, 2]], 0.0, atol=1e-12)
    np.testing.assert_allclose(qdd[[1, 2]], 0.0, atol=1e-12)


def test_controller_inputs_are_validated() -> None:
    with pytest.raises(ValueError, match=r"^kp\[1\] must be >= 0"):
        pd_control(P, [0, 0], kp=[1.0, -2.0])
    with pytest.raises(ValueError, match=r"^q_target must have 2 entries"):
        pd_control(P, [0, 0, 0])
    with pytest.raises(ValueError, match=r"^frequency\[0\] must be >= 0 Hz"):
        Sinusoid(amplitude=(1, 1), frequency=(-1, 1))
    with pytest.raises(ValueError, match=r"^duration must be > 0 s"):
        QuinticMove((0, 0), (1, 1), 0.0)
    with pytest.raises(ValueError, match=r"^amplitude\[1\] must be a finite number"):
        Sinusoid(amplitude=(1, math.nan), frequency=(1, 1))


def test_singular_inertia_is_reported() -> None:
    """Point masses with link 1 massless at joint 1: H is singular with the arm straight."""
    p = ArmParams(m1=1.0, m2=1.0, l1=1.0, l2=1.0, lc1=0.0, lc2=1.0, I1=0.0, I2=0.0, g=9.81)
    with pytest.raises(ValueError, match="singular"):
        simulate(p, [0.0, 0.0], [0.0, 0.0], 0.1, 1e-3)
