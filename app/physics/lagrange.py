"""Energy-based (Lagrange) derivation for a planar chain of n revolute links, n = 1..4.

This is the second, independent route to the equations of motion: no forces, only
the kinetic and potential energy of the links.

- Centroid of link k: p_ck = sum_{a<k} l_a e(phi_a) + lc_k e(phi_k), with
  phi_a = q_1 + ... + q_a (absolute angle of link a) and e(phi) = (cos phi, sin phi).
- The velocity of C_k is sum_j qd_j z x (p_ck - p_j) for the joints j <= k, so
  |v_ck|^2 = sum_ij qd_i qd_j (p_ck - p_i).(p_ck - p_j); the dot products reduce
  with e(phi_a).e(phi_b) = cos(phi_a - phi_b).
- T = sum_k 1/2 m_k |v_ck|^2 + 1/2 I_k (qd_1 + ... + qd_k)^2, V = sum_k m_k g y_ck.

From these, ``lagrange_torques`` forms d/dt(dL/dqd_i) - dL/dq_i, and
``chain_coefficients_symbolic`` gives H (the Hessian of T in qd), the Christoffel
symbols of the first kind h_ijk = 1/2 (dH_ij/dq_k + dH_ik/dq_j - dH_jk/dq_i) and
G = dV/dq, which assemble into the lecture's eq. (13).

For n = 2 the symbols are those of ``app.physics.symbolic.SYMBOLS``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import Any

import sympy as sp

__all__ = [
    "ChainSymbols",
    "chain_coefficients_symbolic",
    "chain_symbols",
    "eq13_torques",
    "kinetic_energy",
    "lagrange_torques",
    "potential_energy",
]

MAX_LINKS = 4


@dataclass(frozen=True)
class ChainSymbols:
    """The symbols of an n-link chain: parameters, then joint angles and their rates."""

    n: int
    m: tuple[sp.Symbol, ...]
    l: tuple[sp.Symbol, ...]  # noqa: E741
    lc: tuple[sp.Symbol, ...]
    I: tuple[sp.Symbol, ...]  # noqa: E741
    g: sp.Symbol
    q: tuple[sp.Symbol, ...]
    qd: tuple[sp.Symbol, ...]
    qdd: tuple[sp.Symbol, ...]

    @property
    def params(self) -> tuple[sp.Symbol, ...]:
        return (*self.m, *self.l, *self.lc, *self.I, self.g)


def _check_n(n: int) -> None:
    if not (isinstance(n, int) and 1 <= n <= MAX_LINKS):
        raise ValueError(f"n must be an integer from 1 to {MAX_LINKS} (got {n!r})")


def chain_symbols(n: int) -> ChainSymbols:
    """Symbols m1.., l1.., lc1.., I1.., g, theta1.., dtheta1.., ddtheta1.. for n links."""
    _check_n(n)

    def seq(prefix: str) -> tuple[sp.Symbol, ...]:
        return tuple(sp.Symbol(f"{prefix}{i}") for i in range(1, n + 1))

    return ChainSymbols(
        n,
        seq("m"),
        seq("l"),
        seq("lc"),
        seq("I"),
        sp.Symbol("g"),
        seq("theta"),
        seq("dtheta"),
        seq("ddtheta"),
    )


def _lever(s: ChainSymbols, k: int, j: int) -> list[tuple[Any, int]]:
    """p_ck - p_j as (length, link index) pairs: links j..k-1 in full, then lc_k on link k."""
    return [(s.l[a], a) for a in range(j, k)] + [(s.lc[k], k)]


def _cos_between(s: ChainSymbols, a: int, b: int) -> Any:
    """e(phi_a) . e(phi_b) = cos(phi_a - phi_b); phi_a - phi_b = q_{b+1} + ... + q_a."""
    lo, hi = min(a, b), max(a, b)
    return sp.cos(sp.Add(*s.q[lo + 1 : hi + 1]))


@cache
def kinetic_energy(n: int) -> Any:
    """T of the n-link chain (translation of each centroid plus rotation about it)."""
    s = chain_symbols(n)
    T = sp.Integer(0)
    for k in range(n):
        v_sq = sp.Integer(0)
        for i in range(k + 1):
            for j in range(k + 1):
                dot = sp.Add(
                    *(
                        ca * cb * _cos_between(s, a, b)
                        for ca, a in _lever(s, k, i)
                        for cb, b in _lever(s, k, j)
                    )
                )
                v_sq += s.qd[i] * s.qd[j] * dot
        w = sp.Add(*s.qd[: k + 1])
        T += sp.Rational(1, 2) * s.m[k] * v_sq + sp.Rational(1, 2) * s.I[k] * w**2
    return sp.expand(T)


@cache
def potential_energy(n: int) -> Any:
    """V = sum_k m_k g y_ck, zero when every centroid is level with joint 1."""
    s = chain_symbols(n)
    V = sp.Integer(0)
    for k in range(n):
        y = sp.Add(*(c * sp.sin(sp.Add(*s.q[: a + 1])) for c, a in _lever(s, k, 0)))
        V += s.m[k] * s.g * y
    return sp.expand(V)


@cache
def lagrange_torques(n: int) -> tuple[Any, ...]:
    """tau_i = d/dt(dL/dqd_i) - dL/dq_i, with d/dt expanded by the chain rule."""
    s = chain_symbols(n)
    L = kinetic_energy(n) - potential_energy(n)
    out = []
    for i in range(n):
        p_i = sp.diff(L, s.qd[i])
        dp_dt = sp.Add(
            *(sp.diff(p_i, s.q[j]) * s.qd[j] + sp.diff(p_i, s.qd[j]) * s.qdd[j] for j in range(n))
        )
        out.append(sp.expand(dp_dt - sp.diff(L, s.q[i])))
    return tuple(out)


@cache
def chain_coefficients_symbolic(n: int) -> tuple[sp.Matrix, tuple[Any, ...], sp.Matrix]:
    """H (n x n), h[i][j][k] (Christoffel symbols of the first kind) and G (n), eq. (13)."""
    s = chain_symbols(n)
    T = kinetic_energy(n)
    H = sp.Matrix(n, n, lambda i, j: sp.expand(sp.diff(T, s.qd[i], s.qd[j])))
    h = tuple(
        tuple(
            tuple(
                sp.expand(
                    sp.Rational(1, 2)
                    * (
                        sp.diff(H[i, j], s.q[k])
                        + sp.diff(H[i, k], s.q[j])
                        - sp.diff(H[j, k], s.q[i])
                    )
                )
                for k in range(n)
            )
            for j in range(n)
        )
        for i in range(n)
    )
    V = potential_energy(n)
    G = sp.Matrix([sp.expand(sp.diff(V, s.q[i])) for i in range(n)])
    return H, h, G


def eq13_torques(n: int) -> tuple[Any, ...]:
    """tau_i = sum_j H_ij qdd_j + sum_jk h_ijk qd_j qd_k + G_i (lecture eq. 13)."""
    s = chain_symbols(n)
    H, h, G = chain_coefficients_symbolic(n)
    return tuple(
        sp.expand(
            sum(H[i, j] * s.qdd[j] for j in range(n))
            + sum(h[i][j][k] * s.qd[j] * s.qd[k] for j in range(n) for k in range(n))
            + G[i]
        )
        for i in range(n)
    )
