"""The symbolic derivations: Newton-Euler steps, Lagrange, eq. (13) and the generated code."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from app.physics import _generated_2dof, _generated_chain, _generated_steps
from app.physics.lagrange import (
    chain_coefficients_symbolic,
    eq13_torques,
    kinetic_energy,
    lagrange_torques,
    potential_energy,
)
from app.physics.symbolic import SYMBOLS, closed_form_2dof, concrete, newton_euler_steps

S = SYMBOLS
m1, m2, l1, lc1, lc2, I1, I2, g = (S[k] for k in ("m1", "m2", "l1", "lc1", "lc2", "I1", "I2", "g"))
th1, th2, dth1, dth2, ddth1, ddth2 = (
    S[k] for k in ("theta1", "theta2", "dtheta1", "dtheta2", "ddtheta1", "ddtheta2")
)

# the closed forms of the conventions (lecture eqs. 11-12, corrected eq. 19), typed here
H11 = m1 * lc1**2 + I1 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * sp.cos(th2)) + I2
H22 = m2 * lc2**2 + I2
H12 = m2 * (lc2**2 + l1 * lc2 * sp.cos(th2)) + I2
h = m2 * l1 * lc2 * sp.sin(th2)
G1 = m1 * lc1 * g * sp.cos(th1) + m2 * g * (lc2 * sp.cos(th1 + th2) + l1 * sp.cos(th1))
G2 = m2 * g * lc2 * sp.cos(th1 + th2)
TAU1 = H11 * ddth1 + H12 * ddth2 - h * dth2**2 - 2 * h * dth1 * dth2 + G1
TAU2 = H12 * ddth1 + H22 * ddth2 + h * dth1**2 + G2
EXPECTED = {"H11": H11, "H12": H12, "H21": H12, "H22": H22, "h": h, "G1": G1, "G2": G2,
            "tau1": TAU1, "tau2": TAU2}  # fmt: skip


def _zero(expr) -> bool:
    return sp.simplify(sp.expand_trig(sp.expand(expr))) == 0


def test_symbols_are_plain_and_named() -> None:
    names = "m1 m2 l1 l2 lc1 lc2 I1 I2 g theta1 theta2 dtheta1 dtheta2 ddtheta1 ddtheta2".split()
    assert sorted(SYMBOLS) == sorted(names)
    for name, sym in SYMBOLS.items():
        assert sym == sp.Symbol(name)  # no assumptions: a parsed student answer matches


def test_newton_euler_gives_the_closed_forms() -> None:
    derived = closed_form_2dof()
    assert set(derived) == set(EXPECTED)
    for key, expected in EXPECTED.items():
        assert _zero(derived[key] - expected), key
        assert derived[key].free_symbols <= set(SYMBOLS.values())


def test_lagrange_agrees_with_newton_euler() -> None:
    derived = closed_form_2dof()
    tau_l = lagrange_torques(2)
    assert _zero(tau_l[0] - derived["tau1"]) and _zero(tau_l[1] - derived["tau2"])
    # H is the Hessian of T in the rates, h and G follow from the Lagrange torques
    T = kinetic_energy(2)
    for (i, j), key in {(0, 0): "H11", (0, 1): "H12", (1, 0): "H21", (1, 1): "H22"}.items():
        assert _zero(sp.diff(T, (dth1, dth2)[i], (dth1, dth2)[j]) - derived[key])
    assert _zero(sp.diff(tau_l[1], dth1, 2) / 2 - derived["h"])
    assert _zero(tau_l[0].subs({dth1: 0, dth2: 0, ddth1: 0, ddth2: 0}) - derived["G1"])
    assert _zero(tau_l[1].subs({dth1: 0, dth2: 0, ddth1: 0, ddth2: 0}) - derived["G2"])
    assert _zero(sp.diff(potential_energy(2), th2) - derived["G2"])


def test_eq13_reduces_to_eqs_11_12_for_two_links() -> None:
    H, hh, G = chain_coefficients_symbolic(2)
    assert _zero(H[0, 1] - H12) and _zero(H[0, 0] - H11) and _zero(H[1, 1] - H22)
    assert _zero(hh[0][1][1] + h) and _zero(hh[1][0][0] - h)
    assert _zero(hh[0][0][1] + hh[0][1][0] + 2 * h)  # Coriolis at joint 1: -2h
    assert _zero(G[0] - G1) and _zero(G[1] - G2)
    tau = eq13_torques(2)
    assert _zero(tau[0] - TAU1) and _zero(tau[1] - TAU2)


def test_eq13_equals_lagrange_for_three_links() -> None:
    for a, b in zip(eq13_torques(3), lagrange_torques(3), strict=True):
        assert sp.expand(a - b) == 0


def test_steps_follow_the_lecture() -> None:
    steps = newton_euler_steps()
    labels = [s.label for s in steps]
    for label in ("(1)", "(3)", "(4a)", "(4b)", "(5a)", "(5b)", "(6)", "(7)", "(8)", "(9a)",
                  "(9d)", "(10a)", "(10b)", "(10c)", "(11a)", "(11b)", "(12a)", "(12f)",
                  "(18)", "(19)"):  # fmt: skip
        assert label in labels, label
    assert labels.index("(1)") < labels.index("(4a)") < labels.index("(7)") < labels.index("(11a)")
    for s in steps:
        assert s.caption and isinstance(s.latex, str) and s.latex
        with pytest.raises(AttributeError):
            s.label = "x"  # type: ignore[misc]
    latex = {s.label: s.latex for s in steps}
    assert r"\mathbf{f}_{i-1,i}" in latex["(1)"] and r"\times" in latex["(3)"]


def test_eliminated_equations_hold_for_the_motion() -> None:
    """(7) and (8), made concrete with (9)-(10), hold with the derived torques (z part)."""
    derived = closed_form_2dof()
    for step in newton_euler_steps():
        if step.label in ("(7)", "(8)") and isinstance(step.expr, sp.Eq) and step.expr.rhs == 0:
            z = concrete(step.expr.lhs)[2]
            z = z.subs({sp.Symbol("tau1"): derived["tau1"], sp.Symbol("tau2"): derived["tau2"]})
            assert _zero(z), step.label


def test_the_derivation_shows_the_erratum_of_eq_19() -> None:
    steps = {s.label: s for s in newton_euler_steps()}
    cor = steps["(19)"]
    assert isinstance(cor.expr, sp.Eq)
    assert _zero(cor.expr.rhs - (-2 * m2 * l1 * lc2 * sp.sin(th2) * dth1 * dth2))
    assert l1 in cor.expr.rhs.free_symbols
    assert "l1" in cor.caption and "erratum" in cor.caption.lower()
    # the Coriolis term read off eq. (11a) also carries l1
    cor_11a = [s for s in newton_euler_steps() if s.label == "(11a)" and "Coriolis" in s.caption]
    assert cor_11a and l1 in cor_11a[0].expr.rhs.free_symbols


def test_generated_steps_match_the_live_derivation() -> None:
    """Labels and captions exactly; the LaTeX text may vary between sympy versions."""
    live = [(s.label, s.caption) for s in newton_euler_steps()]
    assert [row[:2] for row in _generated_steps.STEPS] == live
    assert all(row[2] for row in _generated_steps.STEPS)


def _exec_module(text: str) -> dict:
    namespace: dict = {}
    exec(compile(text, "<generated>", "exec"), namespace)
    return namespace


def test_generated_2dof_kernels_equal_a_fresh_build_numerically() -> None:
    """Rebuild from sympy and compare numbers (not text, so a sympy upgrade is harmless)."""
    from app.physics.codegen import build_2dof

    fresh = _exec_module(build_2dof())
    rng = np.random.default_rng(7)
    for _ in range(20):
        params = tuple(rng.uniform(0.1, 2.0, 9))
        state = tuple(rng.normal(size=6) * 3)
        k_old, k_new = _generated_2dof.prepare(*params), fresh["prepare"](*params)
        n_state = {"terms_scalar": 6, "accel_scalar": 6, "energy_scalar": 4, "gravity_scalar": 2}
        for name, n_args in n_state.items():
            old = getattr(_generated_2dof, name)(k_old[name], *state[:n_args])
            new = fresh[name](k_new[name], *state[:n_args])
            np.testing.assert_allclose(old, new, rtol=1e-12, atol=1e-12)


def test_generated_chain_kernels_equal_a_fresh_build_numerically() -> None:
    from app.physics.codegen import build_chain

    fresh = _exec_module(build_chain())
    rng = np.random.default_rng(8)
    for n in range(1, 5):
        params = tuple(rng.uniform(0.1, 2.0, 4 * n + 1))
        state = tuple(rng.normal(size=3 * n))
        k_old, k_new = _generated_chain.PREPARE[n](*params), fresh["PREPARE"][n](*params)
        old = _generated_chain.TERMS[n](k_old[f"terms_{n}"], *state)
        new = fresh["TERMS"][n](k_new[f"terms_{n}"], *state)
        np.testing.assert_allclose(np.array(old, dtype=float), np.array(new, dtype=float),
                                   rtol=1e-12, atol=1e-12)  # fmt: skip
        old = _generated_chain.COEFFICIENTS[n](k_old[f"coefficients_{n}"], *state[:n])
        new = fresh["COEFFICIENTS"][n](k_new[f"coefficients_{n}"], *state[:n])
        np.testing.assert_allclose(np.array(old, dtype=float), np.array(new, dtype=float),
                                   rtol=1e-12, atol=1e-12)  # fmt: skip


def test_derivation_steps_need_no_sympy_and_match() -> None:
    from app.physics import derivation_steps

    steps = derivation_steps()
    assert [(s.label, s.caption) for s in steps] == [
        (s.label, s.caption) for s in newton_euler_steps()
    ]
    assert any("l1" in s.caption and s.label == "(19)" for s in steps)
