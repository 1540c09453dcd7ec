"""torque_terms and chain_terms against independent formulas and physical properties."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_physics_reference import (
    accels,
    angles,
    closed_form,
    energy_reference,
    rates,
    valid_params,
)

from app.physics import (
    TERM_NAMES,
    ArmParams,
    chain_coefficients,
    chain_terms,
    energy,
    torque_terms,
)
from app.physics.wrenches import chain_link_wrenches

pair = st.tuples


def _close(a, b, scale=1.0):
    np.testing.assert_allclose(np.asarray(a, dtype=float), np.asarray(b, dtype=float),
                               rtol=1e-9, atol=1e-9 * scale)  # fmt: skip


@settings(max_examples=200, deadline=None)
@given(valid_params(), pair(angles, angles), pair(rates, rates), pair(accels, accels))
def test_groups_match_the_independent_closed_form(p, q, qd, qdd) -> None:
    terms = torque_terms(ArmParams(**p), q, qd, qdd)
    ref = closed_form(p, q, qd, qdd)
    scale = 1.0 + max(abs(x) for x in ref["total"])
    for name in (*TERM_NAMES, "total"):
        _close(getattr(terms, name), ref[name], scale)
    _close(terms.H, ref["H"], scale)
    _close(terms.G, ref["gravity"], scale)
    _close(terms.C, np.add(ref["centripetal"], ref["coriolis"]), scale)


@settings(max_examples=100, deadline=None)
@given(valid_params(), pair(angles, angles), pair(rates, rates), pair(accels, accels))
def test_five_groups_add_up_and_H_is_symmetric_positive_definite(p, q, qd, qdd) -> None:
    t = torque_terms(ArmParams(**p), q, qd, qdd)
    parts = sum(getattr(t, name) for name in TERM_NAMES)
    _close(parts, t.total, 1.0 + np.abs(t.total).max())
    _close(t.H @ np.asarray(qdd) + t.C + t.G, t.total, 1.0 + np.abs(t.total).max())
    assert np.array_equal(t.H, t.H.T)
    assert np.all(np.linalg.eigvalsh(t.H) > 0.0)


@settings(max_examples=100, deadline=None)
@given(valid_params(), pair(angles, angles), pair(rates, rates))
def test_Hdot_minus_2C_is_skew_symmetric(p, q, qd) -> None:
    """C as a matrix from the Christoffel symbols: C_ij = sum_k h_ijk qd_k."""
    a = ArmParams(**p)
    args = ([a.m1, a.m2], [a.l1, a.l2], [a.lc1, a.lc2], [a.I1, a.I2], a.g)
    coeffs = chain_coefficients(*args, q)
    C_mat = np.einsum("ijk,k->ij", coeffs.h, qd)
    # the matrix reproduces the velocity-product vector of torque_terms
    t = torque_terms(a, q, qd, (0.0, 0.0))
    _close(C_mat @ np.asarray(qd), t.C, 1.0 + np.abs(t.C).max())
    # Hdot along the motion by a central difference of H(q)
    eps = 1e-6
    qv, qdv = np.asarray(q), np.asarray(qd)
    H_plus = torque_terms(a, qv + eps * qdv, qd, (0.0, 0.0)).H
    H_minus = torque_terms(a, qv - eps * qdv, qd, (0.0, 0.0)).H
    Hdot = (H_plus - H_minus) / (2 * eps)
    N = Hdot - 2 * C_mat
    scale = 1.0 + np.abs(Hdot).max() + np.abs(C_mat).max()
    np.testing.assert_allclose(N + N.T, 0.0, atol=1e-6 * scale)


@settings(max_examples=100, deadline=None)
@given(valid_params(), pair(angles, angles), pair(rates, rates), pair(accels, accels))
def test_power_equals_rate_of_change_of_energy(p, q, qd, qdd) -> None:
    """qd . tau = dE/dt along any motion through (q, qd) with acceleration qdd."""
    a = ArmParams(**p)
    tau = torque_terms(a, q, qd, qdd).total
    qv, qdv, qddv = map(np.asarray, (q, qd, qdd))
    eps = 1e-6

    def E(x, v):
        T, V = energy_reference(p, x, v)
        return T + V

    dE = (E(qv + eps * qdv, qdv + eps * qddv) - E(qv - eps * qdv, qdv - eps * qddv)) / (2 * eps)
    assert math.isclose(float(qdv @ tau), dE, rel_tol=1e-5, abs_tol=1e-5 * (1 + abs(dE)))


@settings(max_examples=50, deadline=None)
@given(valid_params(), pair(angles, angles), pair(rates, rates))
def test_energy_matches_the_geometry(p, q, qd) -> None:
    T, V = energy(ArmParams(**p), q, qd)
    T_ref, V_ref = energy_reference(p, q, qd)
    assert math.isclose(T, T_ref, rel_tol=1e-9, abs_tol=1e-9)
    assert math.isclose(V, V_ref, rel_tol=1e-9, abs_tol=1e-9)


def test_vectorised_equals_single_state() -> None:
    rng = np.random.default_rng(1)
    a = ArmParams.default()
    q, qd, qdd = rng.normal(size=(3, 50, 2)) * (3.0, 5.0)
    batch = torque_terms(a, q, qd, qdd)
    for i in range(50):
        single = torque_terms(a, q[i], qd[i], qdd[i])
        for name in batch._fields:
            np.testing.assert_allclose(getattr(batch, name)[i], getattr(single, name), rtol=1e-12,
                                       atol=1e-12)  # fmt: skip
    assert batch.total.shape == (50, 2) and batch.H.shape == (50, 2, 2)
    # a single state broadcasts against a batch
    mixed = torque_terms(a, q, qd[0], qdd[0])
    np.testing.assert_allclose(mixed.total[7], torque_terms(a, q[7], qd[0], qdd[0]).total)
    # energies are vectorised as well
    T, _V = energy(a, q, qd)
    assert T.shape == (50,) and math.isclose(T[3], energy(a, q[3], qd[3])[0], rel_tol=1e-12)


def test_results_are_read_only() -> None:
    t = torque_terms(ArmParams.default(), [0.1, 0.2], [0.3, 0.4], [0.5, 0.6])
    with pytest.raises(ValueError):
        t.total[0] = 1.0
    tb = torque_terms(ArmParams.default(), [[0.1, 0.2]], [0.3, 0.4], [0.5, 0.6])
    with pytest.raises(ValueError):
        tb.H[0, 0, 0] = 1.0


def test_inputs_of_many_kinds_agree() -> None:
    a = ArmParams.default()
    ref = torque_terms(a, np.array([0.1, 0.2]), np.array([0.3, 0.4]), np.array([0.5, 0.6]))
    for q in ([0.1, 0.2], (0.1, 0.2), np.array([0.1, 0.2], dtype=np.float32).astype(float),
              [np.float64(0.1), 0.2]):  # fmt: skip
        assert np.allclose(torque_terms(a, q, (0.3, 0.4), [0.5, 0.6]).total, ref.total)
    assert np.allclose(torque_terms(a, [0, 0], [0, 0], [0, 0]).total,
                       torque_terms(a, [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]).total)  # fmt: skip


@settings(max_examples=50, deadline=None)
@given(valid_params(), pair(angles, angles), pair(rates, rates), pair(accels, accels))
def test_chain_with_two_links_equals_torque_terms(p, q, qd, qdd) -> None:
    a = ArmParams(**p)
    chain = chain_terms([a.m1, a.m2], [a.l1, a.l2], [a.lc1, a.lc2], [a.I1, a.I2], a.g, q, qd, qdd)
    arm = torque_terms(a, q, qd, qdd)
    for name in arm._fields:
        _close(getattr(chain, name), getattr(arm, name), 1.0 + np.abs(arm.total).max())


def test_one_link_chain_is_a_pendulum() -> None:
    m, l, lc, I, g = 1.3, 0.9, 0.35, 0.02, 9.81  # noqa: E741
    q, qd, qdd = np.array([[0.4], [2.0]]), np.array([[1.5], [-3.0]]), np.array([[2.5], [0.7]])
    t = chain_terms([m], [l], [lc], [I], g, q, qd, qdd)
    expected = (I + m * lc**2) * qdd[:, 0] + m * g * lc * np.cos(q[:, 0])
    np.testing.assert_allclose(t.total[:, 0], expected, rtol=1e-12)
    assert np.all(t.centripetal == 0.0) and np.all(t.coriolis == 0.0)


@pytest.mark.parametrize("n", [3, 4])
def test_longer_chains_match_the_newton_euler_recursion(n: int) -> None:
    """For 3 and 4 links, eq. (13) with Christoffel symbols equals the force recursion."""
    rng = np.random.default_rng(n)
    for _ in range(20):
        m = rng.uniform(0.2, 3.0, n)
        l = rng.uniform(0.2, 1.0, n)  # noqa: E741
        lc = l * rng.uniform(0.0, 1.0, n)
        I = rng.uniform(0.0, 0.2, n)  # noqa: E741
        g = 9.81
        q, qd, qdd = rng.normal(size=(3, n)) * np.array([[2.0], [3.0], [5.0]])
        t = chain_terms(m, l, lc, I, g, q, qd, qdd)
        wrenches = chain_link_wrenches(m, l, lc, I, g, q, qd, qdd)
        tau_ne = np.array([w.n_in[2] for w in wrenches])
        np.testing.assert_allclose(t.total, tau_ne, rtol=1e-9, atol=1e-9)
        c = chain_coefficients(m, l, lc, I, g, q)
        np.testing.assert_allclose(c.H, c.H.T, atol=1e-12)
        np.testing.assert_allclose(c.h, np.swapaxes(c.h, 1, 2), atol=1e-12)  # symmetric in j, k
        eq13 = c.H @ qdd + np.einsum("ijk,j,k->i", c.h, qd, qd) + c.G
        np.testing.assert_allclose(eq13, t.total, rtol=1e-9, atol=1e-9)
        assert np.all(np.linalg.eigvalsh(t.H) > -1e-12)


def test_chain_coefficients_of_the_two_link_arm() -> None:
    """h_ijk (Christoffel) of the 2-DOF arm: -h, -h, -h at joint 1 and +h at joint 2."""
    a = ArmParams.default()
    q = (0.3, 0.7)
    c = chain_coefficients([a.m1, a.m2], [a.l1, a.l2], [a.lc1, a.lc2], [a.I1, a.I2], a.g, q)
    h = a.m2 * a.l1 * a.lc2 * math.sin(q[1])
    expected = np.array([[[0.0, -h], [-h, -h]], [[h, 0.0], [0.0, 0.0]]])
    np.testing.assert_allclose(c.h, expected, atol=1e-12)
