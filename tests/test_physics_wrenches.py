"""Free-body diagrams from the Newton-Euler recursion balance and agree with eqs. (11)-(12)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from test_physics_reference import accels, angles, closed_form, rates, valid_params

from app.physics import ArmParams, link_wrenches

pair = st.tuples


def _cross(a, b):
    return np.cross(np.asarray(a), np.asarray(b))


@settings(max_examples=150, deadline=None)
@given(valid_params(), pair(angles, angles), pair(rates, rates), pair(accels, accels))
def test_each_link_balances_and_the_torques_match(p, q, qd, qdd) -> None:
    a = ArmParams(**p)
    w1, w2 = link_wrenches(a, q, qd, qdd)
    ref = closed_form(p, q, qd, qdd)
    scale = 1.0 + max(abs(x) for x in ref["total"]) + 10 * (p["m1"] + p["m2"]) * (1 + p["g"])
    for w in (w1, w2):
        forces = w.f_in + w.f_out + w.weight + w.inertial_force
        moments = (
            w.n_in
            + w.n_out
            + _cross(w.p_joint - w.p_com, w.f_in)
            + _cross(w.p_end - w.p_com, w.f_out)
            + w.inertial_torque
        )
        np.testing.assert_allclose(forces, 0.0, atol=1e-9 * scale)
        np.testing.assert_allclose(moments, 0.0, atol=1e-9 * scale)
        np.testing.assert_allclose(w.force_residual(), 0.0, atol=1e-9 * scale)
        np.testing.assert_allclose(w.moment_residual(), 0.0, atol=1e-9 * scale)
    # eq. (6): the joint torque is the z part of the coupling moment
    assert math.isclose(w1.n_in[2], ref["total"][0], rel_tol=1e-9, abs_tol=1e-9 * scale)
    assert math.isclose(w2.n_in[2], ref["total"][1], rel_tol=1e-9, abs_tol=1e-9 * scale)
    # action and reaction at joint 2; nothing acts on the free tip
    np.testing.assert_array_equal(w1.f_out, -w2.f_in)
    np.testing.assert_array_equal(w1.n_out, -w2.n_in)
    assert not w2.f_out.any() and not w2.n_out.any()


def test_geometry_and_kinematics_of_the_diagram() -> None:
    p = ArmParams.default()
    q, qd, qdd = (0.4, -0.9), (1.2, 0.7), (-2.0, 3.0)
    w1, w2 = link_wrenches(p, q, qd, qdd)
    c1, s1 = math.cos(q[0]), math.sin(q[0])
    c12, s12 = math.cos(q[0] + q[1]), math.sin(q[0] + q[1])
    np.testing.assert_allclose(w1.p_joint, 0.0)
    np.testing.assert_allclose(w1.p_com, [p.lc1 * c1, p.lc1 * s1, 0.0])
    np.testing.assert_allclose(w2.p_joint, [p.l1 * c1, p.l1 * s1, 0.0])
    np.testing.assert_allclose(w1.p_end, w2.p_joint)
    np.testing.assert_allclose(w2.p_com, [p.l1 * c1 + p.lc2 * c12, p.l1 * s1 + p.lc2 * s12, 0])
    np.testing.assert_allclose(w2.p_end, [p.l1 * c1 + p.l2 * c12, p.l1 * s1 + p.l2 * s12, 0])
    # eq. (10b), re-derived: vdot_c1 = lc1 (-qdd1 s1 - qd1^2 c1, qdd1 c1 - qd1^2 s1)
    a1 = p.lc1 * np.array([-qdd[0] * s1 - qd[0] ** 2 * c1, qdd[0] * c1 - qd[0] ** 2 * s1, 0])
    np.testing.assert_allclose(w1.v_dot_com, a1)
    # eq. (10c): acceleration of C2 (joint 2's acceleration plus link 2's rotation about it)
    w, wd = qd[0] + qd[1], qdd[0] + qdd[1]
    a_j2 = p.l1 * np.array([-qdd[0] * s1 - qd[0] ** 2 * c1, qdd[0] * c1 - qd[0] ** 2 * s1, 0])
    a2 = a_j2 + p.lc2 * np.array([-wd * s12 - w**2 * c12, wd * c12 - w**2 * s12, 0])
    np.testing.assert_allclose(w2.v_dot_com, a2)
    np.testing.assert_allclose(w2.omega, [0, 0, w])
    np.testing.assert_allclose(w2.omega_dot, [0, 0, wd])
    np.testing.assert_allclose(w1.weight, [0, -p.m1 * p.g, 0])
    np.testing.assert_allclose(w2.inertial_force, -p.m2 * a2)
    np.testing.assert_allclose(w2.inertial_torque, [0, 0, -p.I2 * wd])


def test_arm_at_rest_carries_its_weight() -> None:
    """Static arm: the base pushes up with the total weight; joint 2 carries link 2."""
    p = ArmParams.default()
    w1, w2 = link_wrenches(p, (0.3, 0.2), (0.0, 0.0), (0.0, 0.0))
    np.testing.assert_allclose(w1.f_in, [0, (p.m1 + p.m2) * p.g, 0], atol=1e-12)
    np.testing.assert_allclose(w2.f_in, [0, p.m2 * p.g, 0], atol=1e-12)
    assert not w1.inertial_force.any() and not w2.inertial_torque.any()
