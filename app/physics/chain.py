"""Planar chains of n = 1..4 revolute links: eq. (13) with Christoffel coefficients.

    tau_i = sum_j H_ij(q) qdd_j + sum_j sum_k h_ijk(q) qd_j qd_k + G_i(q)      (13)

h_ijk = 1/2 (dH_ij/dq_k + dH_ik/dq_j - dH_jk/dq_i), the Christoffel symbols of the
first kind, symmetric in j and k. Other splits of the velocity terms give the same
sums; this is the one shown. Conventions are those of the 2-DOF arm: q_1 from the
world x-axis, q_i (i > 1) relative to link i-1, gravity (0, -g, 0). The numbers come
from kernels generated from app/physics/lagrange.py; for n = 2 they equal
``torque_terms``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.physics import _generated_chain as _gen
from app.physics.params import check_centroid, check_non_negative, check_positive
from app.physics.states import parse_state, parse_states
from app.physics.terms import TorqueTerms

__all__ = ["MAX_LINKS", "ChainCoefficients", "chain_coefficients", "chain_terms"]

MAX_LINKS = 4


def _check_chain(
    m: Any,
    l: Any,  # noqa: E741
    lc: Any,
    I: Any,  # noqa: E741
    g: Any,
) -> tuple[int, tuple[float, ...]]:
    """Validate the chain parameters; returns n and the flat tuple m.., l.., lc.., I.., g."""
    lists = {}
    for name, seq in (("m", m), ("l", l), ("lc", lc), ("I", I)):
        if isinstance(seq, (str, bytes)) or not isinstance(seq, (Sequence, np.ndarray)):
            raise ValueError(f"{name} must be a sequence of numbers (got {type(seq).__name__})")
        lists[name] = list(seq)
    n = len(lists["m"])
    if not 1 <= n <= MAX_LINKS:
        raise ValueError(f"m must have 1 to {MAX_LINKS} entries, one per link (got {n})")
    for name in ("l", "lc", "I"):
        if len(lists[name]) != n:
            raise ValueError(f"{name} must have {n} entries like m (got {len(lists[name])})")
    ms = [check_positive(f"m{i + 1}", v, "kg") for i, v in enumerate(lists["m"])]
    ls = [check_positive(f"l{i + 1}", v, "m") for i, v in enumerate(lists["l"])]
    lcs = [check_centroid(f"lc{i + 1}", v, f"l{i + 1}", ls[i]) for i, v in enumerate(lists["lc"])]
    Is = [check_non_negative(f"I{i + 1}", v, "kg m^2") for i, v in enumerate(lists["I"])]
    gv = check_non_negative("g", g, "m/s^2")
    return n, (*ms, *ls, *lcs, *Is, gv)


def _columns(x: Any, n: int) -> list[Any]:
    arr = np.asarray(x, dtype=np.float64)
    return [arr[..., i] for i in range(n)]


def _readonly(*arrays: np.ndarray) -> None:
    for a in arrays:
        a.flags.writeable = False


def chain_terms(
    m: Sequence[float],
    l: Sequence[float],  # noqa: E741
    lc: Sequence[float],
    I: Sequence[float],  # noqa: E741
    g: float,
    q: Any,
    qd: Any,
    qdd: Any,
) -> TorqueTerms:
    """Inverse dynamics of an n-link planar chain split into the five groups (eq. 13).

    m, l, lc, I are length-n sequences (kg, m, m, kg m^2), 1 <= n <= 4; q, qd, qdd have
    shape (n,) or (N, n). ValueError names the bad field (m2, lc3, qd, ...).
    """
    n, flat = _check_chain(m, l, lc, I, g)
    _single, values, lead = parse_states(n, q=q, qd=qd, qdd=qdd)
    k = _gen.PREPARE[n](*flat)[f"terms_{n}"]
    cols = [c for v in values for c in _columns(v, n)]
    out = _gen.TERMS[n](k, *cols)
    vectors = np.empty((6, *lead, n))
    for group in range(5):
        for i in range(n):
            vectors[group, ..., i] = out[group * n + i]
    vectors[5] = vectors[:5].sum(axis=0)
    H = np.empty((*lead, n, n))
    for i in range(n):
        for j in range(n):
            H[..., i, j] = out[5 * n + i * n + j]
    C = vectors[2] + vectors[3]
    _readonly(vectors, H, C)
    inertial, coupling, centripetal, coriolis, gravity, total = vectors
    return TorqueTerms(inertial, coupling, centripetal, coriolis, gravity, total, H, C, gravity)


@dataclass(frozen=True)
class ChainCoefficients:
    """The coefficients of eq. (13) at q: H (..., n, n), h (..., n, n, n), G (..., n).

    ``h[..., i, j, k]`` is the Christoffel symbol of the first kind h_ijk (0-based
    indices), symmetric in j and k. For the 2-DOF arm h[0,0,1] = h[0,1,0] = h[0,1,1]
    = -h and h[1,0,0] = h with h = m2 l1 lc2 sin(theta2).
    """

    H: np.ndarray
    h: np.ndarray
    G: np.ndarray


def chain_coefficients(
    m: Sequence[float],
    l: Sequence[float],  # noqa: E741
    lc: Sequence[float],
    I: Sequence[float],  # noqa: E741
    g: float,
    q: Any,
) -> ChainCoefficients:
    """H(q), h_ijk(q) and G(q) of eq. (13) for an n-link planar chain; q (n,) or (N, n)."""
    n, flat = _check_chain(m, l, lc, I, g)
    parsed = parse_state("q", q, n)
    lead = () if type(parsed) is list else (len(parsed),)
    k = _gen.PREPARE[n](*flat)[f"coefficients_{n}"]
    out = _gen.COEFFICIENTS[n](k, *_columns(parsed, n))
    H = np.empty((*lead, n, n))
    h = np.empty((*lead, n, n, n))
    G = np.empty((*lead, n))
    pos = 0
    for i in range(n):
        for j in range(n):
            H[..., i, j] = out[pos]
            pos += 1
    for i in range(n):
        for j in range(n):
            for kk in range(n):
                h[..., i, j, kk] = out[pos]
                pos += 1
    for i in range(n):
        G[..., i] = out[pos]
        pos += 1
    _readonly(H, h, G)
    return ChainCoefficients(H, h, G)
