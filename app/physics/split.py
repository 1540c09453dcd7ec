"""``term_split``: the five groups of eq. (13) for any ``SerialArm``, by Newton-Euler passes.

    tau_i = H_ii qdd_i + sum_{j!=i} H_ij qdd_j + sum_j h_ijj qd_j^2
            inertial     coupling                centripetal
          + sum_{j<k} 2 h_ijk qd_j qd_k + G_i                               (13)
            Coriolis                      gravity

with h_ijk the Christoffel symbols of the first kind, symmetric in j and k. The torque
itself is one Newton-Euler pass at the given state; H, G and h_ijk come from passes
with unit accelerations and rates (see ``app.physics.rnea``; ``_split_by_passes`` runs
them literally). ``term_split`` evaluates those passes for every unit vector at once in
their Jacobian form (``_coefficients``), which the tests hold equal to the passes; one
state of a spatial arm takes ``_split_one``: the recursion of eqs. 1-10 on plain floats
(which also gives the free-body diagrams, ``split_with_wrenches``) and the same Jacobian
form as n x n matrix products (``_coefficients_one``). The
lecture's 2-link arm (``SerialArm.planar`` with n = 2) takes the generated closed form,
``torque_terms``. Arms whose joints all turn about world z (every ``SerialArm.planar``,
and planar URDFs) take the same Jacobian form written out in two dimensions
(``_plane_one``, ``_plane_batch``): O(n^2) operations per state instead of O(n^3).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from app.physics.rnea import (
    Kinematics,
    _cross,
    forward_kinematics,
    newton_euler,
)
from app.physics.serial import SerialArm
from app.physics.states import parse_state, parse_states
from app.physics.terms import TERM_NAMES, torque_terms
from app.physics.wrenches import LinkWrench

__all__ = ["SplitTerms", "serial_link_wrenches", "split_with_wrenches", "term_split"]


class SplitTerms(NamedTuple):
    """tau = H qdd + C + G split into five groups, with the coefficients of eq. (13).

    For one state the vectors have shape (n,), H (n, n) and christoffel (n, n, n); a
    batch of N states adds a leading axis N. Every array is read-only.

    - ``inertial``: H_ii qdd_i; ``coupling``: sum_{j!=i} H_ij qdd_j;
    - ``centripetal``: sum_j h_ijj qd_j^2; ``coriolis``: sum_{j<k} 2 h_ijk qd_j qd_k;
    - ``gravity``: G_i; ``total``: tau_i, from a Newton-Euler pass at the state for
      spatial arms and as the sum of the five groups for the 2-link and planar routes
      (the two agree to round-off; the tests hold both against Pinocchio's rnea);
    - ``H``, ``C`` (the velocity-product vector, centripetal + Coriolis), ``G``;
    - ``christoffel[..., i, j, k]`` = h_ijk (0-based), symmetric in j and k. The
      Coriolis matrix of the skew-symmetry property is C_ij = sum_k h_ijk qd_k.
    """

    inertial: np.ndarray
    coupling: np.ndarray
    centripetal: np.ndarray
    coriolis: np.ndarray
    gravity: np.ndarray
    total: np.ndarray
    H: np.ndarray
    C: np.ndarray
    G: np.ndarray
    christoffel: np.ndarray

    def groups(self) -> dict[str, np.ndarray]:
        """The five groups as a dict, in display order (see TERM_NAMES)."""
        return {name: getattr(self, name) for name in TERM_NAMES}


def _pass_patterns(n: int) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """Unit rates e_j + e_k for j <= k, as an (n, P) array, and the (j, k) of each column."""
    pairs = [(j, kk) for j in range(n) for kk in range(j, n)]
    qd = np.zeros((n, len(pairs)))
    for col, (j, kk) in enumerate(pairs):
        qd[j, col] += 1.0
        qd[kk, col] += 1.0 if kk != j else 0.0
    return qd, pairs


def _patterns(arm: SerialArm) -> dict[str, Any]:
    cache: dict[str, Any] = arm._cache  # type: ignore[attr-defined]
    pat = cache.get("split")
    if pat is None:
        n = arm.n
        qd_unit, pairs = _pass_patterns(n)
        # accelerations: pass 0 is gravity alone, passes 1..n have qdd = e_j
        qdd_acc = np.zeros((n, n + 1, 1))
        qdd_acc[:, 1:, 0] = np.eye(n)
        a0 = np.zeros((3, n + 1, 1))
        a0[:, 0, 0] = -np.asarray(arm.gravity)
        diag = [col for col, (j, kk) in enumerate(pairs) if j == kk]
        jj = np.array([diag[j] for j, _ in pairs])
        kk_ = np.array([diag[kk] for _, kk in pairs])
        P = len(pairs)
        # all passes of one state together: [state | gravity, e_j (qdd) | e_j + e_k (qd)]
        qd_all = np.zeros((n, 1 + (n + 1) + P))
        qd_all[:, n + 2 :] = qd_unit
        qdd_all = np.zeros_like(qd_all)
        qdd_all[:, 2 : n + 2] = np.eye(n)
        a0_all = np.zeros((3, 1 + (n + 1) + P))
        a0_all[:, 0:2] = -np.asarray(arm.gravity)[:, None]
        J = np.array([j for j, _ in pairs])
        K = np.array([kk for _, kk in pairs])
        pat = {
            "qd_all": qd_all,
            "qdd_all": qdd_all,
            "a0_all": a0_all,
            "J": J,
            "K": K,
            "off": np.flatnonzero(J != K),
            "qd_unit": qd_unit[:, :, None],
            "pairs": pairs,
            "qdd_acc": qdd_acc,
            "a0_acc": a0,
            "a0": -np.asarray(arm.gravity).reshape(3, 1, 1),
            "diag": np.array(diag),
            "jj": jj,
            "kk": kk_,
        }
        cache["split"] = pat
    return pat


def _readonly(*arrays: np.ndarray) -> None:
    for a in arrays:
        a.setflags(write=False)


def _christoffel_2link(arm: SerialArm, q: np.ndarray) -> np.ndarray:
    m, lengths, lc, _I, _g = arm.planar_params  # type: ignore[misc]
    h = m[1] * lengths[0] * lc[1] * np.sin(q[..., 1])
    out = np.zeros((*q.shape[:-1], 2, 2, 2))
    out[..., 0, 0, 1] = out[..., 0, 1, 0] = out[..., 0, 1, 1] = -h
    out[..., 1, 0, 0] = h
    return out


def term_split(arm: SerialArm, q: Any, qd: Any, qdd: Any) -> SplitTerms:
    """The five groups of eq. (13), tau, H, C, G and h_ijk for ``arm``.

    ``q``, ``qd``, ``qdd`` (rad or m, per second, per second squared) have shape (n,) or
    (N, n); a single state broadcasts against a batch. ValueError names a bad argument.
    """
    if not isinstance(arm, SerialArm):
        raise TypeError(f"arm must be a SerialArm (got {type(arm).__name__})")
    n = arm.n
    route = arm._cache.get("route") or _route(arm)  # type: ignore[attr-defined]
    kind, k = route
    f64 = _F64
    if (
        type(q) is np.ndarray
        and type(qd) is np.ndarray
        and type(qdd) is np.ndarray
        and q.shape == qd.shape == qdd.shape == (n,)
        and q.dtype is f64
        and qd.dtype is f64
        and qdd.dtype is f64
    ):
        # one state as float64 vectors, the common case: checked here (parse_states
        # names the culprit when a value is not finite)
        values = [q.tolist(), qd.tolist(), qdd.tolist()]
        single = math.isfinite(sum(values[0]) + sum(values[1]) + sum(values[2]))
        if not single:
            single, values, _lead = parse_states(n, q=q, qd=qd, qdd=qdd)
    else:
        single, values, _lead = parse_states(n, q=q, qd=qd, qdd=qdd)
    if kind == "plane":
        if single:
            return _plane_one(k, *values)
        return _plane_batch(k, *values)
    Q, QD, QDD = (np.atleast_2d(np.asarray(v, dtype=np.float64)) for v in values)
    if kind == "two":
        t = torque_terms(
            k, Q[0] if single else Q, QD[0] if single else QD, QDD[0] if single else QDD
        )
        h = _christoffel_2link(arm, Q[0] if single else Q)
        _readonly(h)
        return SplitTerms(*t, christoffel=h)
    if single:
        return _split_one(arm, Q[0], QD[0], QDD[0])[0]
    return _split(arm, Q, QD, QDD)


_F64 = np.dtype(np.float64)


def _route(arm: SerialArm) -> tuple[str, Any]:
    """How ``term_split`` evaluates ``arm``, decided once per arm.

    - "two": the lecture's 2-link arm (``SerialArm.planar`` with n = 2) takes the
      generated closed form ``torque_terms`` with its ``ArmParams``;
    - "plane": every joint turns about world z (``_plane_constants``);
    - "general": the Jacobian form of the passes (``_split``).
    """
    params = arm.arm_params()
    route: tuple[str, Any]
    if params is not None:
        route = ("two", params)
    else:
        plane = _plane_constants(arm)
        route = ("general", None) if plane is None else ("plane", plane)
    arm._cache["route"] = route  # type: ignore[attr-defined]
    return route


CHUNK = 512
"""States per block of a batch (the arrays of a block stay small enough for the cache)."""


def _passes(
    arm: SerialArm, Q: np.ndarray, QD: np.ndarray, QDD: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """tau (N, n), [G | H columns] (N, n, n+1) and the unit-rate passes (N, n, P)."""
    pat = _patterns(arm)
    n = arm.n
    kin = forward_kinematics(arm, Q)
    if Q.shape[0] == 1:
        # one state: every pass in one call (fewer numpy calls is what counts here)
        qd_all = pat["qd_all"].copy()
        qdd_all = pat["qdd_all"].copy()
        qd_all[:, 0] = QD[0]
        qdd_all[:, 0] = QDD[0]
        out = newton_euler(arm, kin, qd_all, qdd_all, pat["a0_all"])
        return out[None, :, 0], out[None, :, 1 : n + 2], out[None, :, n + 2 :]
    # the torque at the state: one pass with qd, qdd and gravity
    tau = newton_euler(arm, kin, QD.T[:, None, :], QDD.T[:, None, :], pat["a0"])[:, 0, :]
    # gravity (pass 0) and the columns of H (passes 1..n): no rates
    acc = newton_euler(arm, kin, None, pat["qdd_acc"], pat["a0_acc"])
    # unit rates e_j + e_k, no acceleration, no gravity
    vel = newton_euler(arm, kin, pat["qd_unit"], None, None)
    return tau.T, acc.transpose(2, 0, 1), vel.transpose(2, 0, 1)


def _split_by_passes(
    arm: SerialArm, Q: np.ndarray, QD: np.ndarray, QDD: np.ndarray, single: bool
) -> SplitTerms:
    """The definition: tau, H, G and every h_ijk from Newton-Euler passes (module docstring).

    ``term_split`` takes the equal, faster ``_split``; the tests hold the two together.
    """
    n = arm.n
    N = Q.shape[0]
    pat = _patterns(arm)
    if N <= CHUNK:
        total, acc, vel = _passes(arm, Q, QD, QDD)
    else:
        total = np.empty((N, n))
        acc = np.empty((N, n, n + 1))
        vel = np.empty((N, n, len(pat["pairs"])))
        for s in range(0, N, CHUNK):
            e = min(N, s + CHUNK)
            total[s:e], acc[s:e], vel[s:e] = _passes(arm, Q[s:e], QD[s:e], QDD[s:e])
    G = acc[:, :, 0]
    H = acc[:, :, 1:]  # H[:, i, j]: torque i of the pass with qdd = e_j
    # c(e_j + e_k) = h_.jj + h_.kk + 2 h_.jk: every Christoffel coefficient exactly
    diag = vel[:, :, pat["diag"]]  # h_ijj, (N, i, j)
    hv = 0.5 * (vel - diag[:, :, pat["J"]] - diag[:, :, pat["K"]])
    hv[:, :, pat["diag"]] = diag
    h = np.empty((N, n, n, n))
    J, K = pat["J"], pat["K"]
    h[:, :, J, K] = hv
    h[:, :, K, J] = hv
    inertial = np.einsum("nii,ni->ni", H, QDD)
    coupling = np.einsum("nij,nj->ni", H, QDD) - inertial
    centripetal = np.einsum("nij,nj->ni", diag, QD * QD)
    off = pat["off"]
    coriolis = 2.0 * np.einsum("nip,np->ni", hv[:, :, off], QD[:, J[off]] * QD[:, K[off]])
    C = centripetal + coriolis
    H = np.ascontiguousarray(H)
    out = [inertial, coupling, centripetal, coriolis, G, total, H, C, G, h]
    if single:
        out = [a[0] for a in out]
    out[8] = out[4]
    _readonly(*out)
    return SplitTerms(*out)


def _jacobian_constants(arm: SerialArm) -> dict[str, Any]:
    """Index arrays and masks of the Jacobian form, built once per arm."""
    cache: dict[str, Any] = arm._cache  # type: ignore[attr-defined]
    k = cache.get("jacobian")
    if k is None:
        n = arm.n
        idx = np.arange(n)
        rev = np.array([1.0 if link.revolute else 0.0 for link in arm.links])
        k = {
            "rev": rev[:, None],
            "pri": (1.0 - rev)[:, None],
            "mass": np.array([link.mass for link in arm.links])[:, None, None],
            # below[l, j] = 1 where joint j is at or before link l (j <= l)
            "below": (idx[None, :] <= idx[:, None]).astype(float)[:, :, None],
            "lo": np.minimum(idx[:, None], idx[None, :]),
            "hi": np.maximum(idx[:, None], idx[None, :]),
            "g": np.asarray(arm.gravity, dtype=float),
            "has_prismatic": bool((rev == 0.0).any()),
            "pair_a": np.array([a for a in range(n) for j in range(a + 1, n)], dtype=int),
            "pair_j": np.array([j for a in range(n) for j in range(a + 1, n)], dtype=int),
            # le[k, i] = [k <= i], lt[k, i] = [k < i], over (k, i, j, N)
            "le": (idx[:, None] <= idx[None, :]).astype(float)[:, :, None, None],
            "lt": (idx[:, None] < idx[None, :]).astype(float)[:, :, None, None],
        }
        cache["jacobian"] = k
    return k


def _coefficients(arm: SerialArm, kin: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """H (n, n, N), G (n, N) and h_ijk (n, n, n, N), equal to the Newton-Euler passes.

    The passes are linear in qdd and quadratic in qd, so they are written once for all
    unit vectors with the Jacobians of the links (w_j = b_j for a revolute joint, 0 for
    a prismatic one; Jv_lj = w_j x (c_l - p_j) + b_j for a prismatic j; zero for j > l):

    - the pass with qdd = e_j: H_ij = sum_l m_l Jv_li . Jv_lj + w_i . Ic_max(i,j) w_j,
      with Ic_k = sum_{l >= k} I_l (the composite rotational inertia);
    - the gravity pass: G_j = -g . sum_l m_l Jv_lj;
    - the rate passes: c_i(qd) = sum_jk h_ijk qd_j qd_k with the Christoffel symbols
      h_ijk = (dH_ij/dq_k + dH_ik/dq_j - dH_jk/dq_i) / 2, where, from the chain's
      kinematics, dJv_li/dq_k = w_min(i,k) x Jv_l,max(i,k) and the rotational part of
      dH_ij/dq_k is -(B_kij + B_kji), B_kij = [i <= k] (w_k x w_i) . Ic_max(k,j) w_j.

    The state axis N is the last one (numpy's inner loops run along it). The tests
    (tests/test_physics_serial.py) hold these against the passes (``_split_by_passes``)
    and Pinocchio at 1e-9.
    """
    c = _jacobian_constants(arm)
    n = arm.n
    b, p, com = kin.b, kin.p, kin.c  # (3, n, N)
    N = b.shape[2]
    w = b * c["rev"]  # (3, n, N): the rotational Jacobian columns
    # Jv[:, l, j, :] = w_j x (c_l - p_j) + (1 - sigma_j) b_j, zero for j > l
    d = com[:, :, None, :] - p[:, None, :, :]  # (3, l, j, N)
    Jv = _cross(w[:, None], d)
    if c["has_prismatic"]:
        Jv += (b * c["pri"])[:, None]
    Jv *= c["below"]
    mJv = Jv * c["mass"]
    H = np.einsum("alin,aljn->ijn", mJv, Jv)
    G = -np.einsum("a,aljn->jn", c["g"], mJv)
    # composite rotational inertia Ic_k = sum_{l >= k} I_l, taken at max(i, j)
    Ic = np.cumsum(kin.inertia[:, :, ::-1], axis=2)[:, :, ::-1]  # (3, 3, n, N)
    Icw = np.einsum("abijn,bjn->aijn", Ic[:, :, c["hi"]], w)  # Ic_max(i,j) w_j
    H += np.einsum("ain,aijn->ijn", w, Icw)
    # translational part of dH_ij/dq_k: A_kij + A_kji, with A_kij = w_lo . X_hi,j
    # (lo, hi = min, max of k, i) and X_aj = sum_l m_l Jv_la x Jv_lj, antisymmetric
    # (one state takes _coefficients_one): the pairs a < j, then the antisymmetric copy
    X = np.zeros((3, n, n, N))
    if n > 1:
        ra, rj = c["pair_a"], c["pair_j"]
        Xu = _cross(mJv[:, :, ra], Jv[:, :, rj]).sum(axis=1)  # (3, pairs, N)
        X[:, ra, rj] = Xu
        X[:, rj, ra] = -Xu
    E = np.einsum("akn,aijn->kijn", w, X)  # w_k . X_ij; A_kij = E_lo,hi,j
    D = E * c["le"] + (E * c["lt"]).transpose(1, 0, 2, 3)
    # rotational part: -(B_kij + B_kji)
    ww = _cross(w[:, :, None], w[:, None, :]) * c["below"]  # [i <= k] w_k x w_i
    D -= np.einsum("akin,akjn->kijn", ww, Icw)
    dH = D + D.transpose(0, 2, 1, 3)  # dH[k, i, j] = dH_ij / dq_k
    h = dH.transpose(1, 2, 0, 3) + dH.transpose(1, 0, 2, 3)  # [i, j, k]: dH_ij/dq_k + dH_ik/dq_j
    h -= dH
    h *= 0.5
    return H, G, h


def _coefficients_one(arm: SerialArm, kin: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``_coefficients`` for one state, with the state axis dropped: H (n, n), G (n,)
    and h_ijk (n, n, n). The same formulas, written as products of n x n matrices
    (numpy's fixed cost per call outweighs the arithmetic at this size)."""
    c = _jacobian_constants(arm)
    n = arm.n
    b = kin.b[:, :, 0].T  # (n, 3)
    p = kin.p[:, :, 0].T
    com = kin.c[:, :, 0].T
    rev = c["rev"][:, 0]
    below = c["below"][:, :, 0]  # [j <= l]
    w = b * rev[:, None]  # the rotational Jacobian columns w_j
    d = com[:, None, :] - p[None, :, :]  # d[l, j] = c_l - p_j
    w0, w1, w2 = w[None, :, 0], w[None, :, 1], w[None, :, 2]
    d0, d1, d2 = d[..., 0], d[..., 1], d[..., 2]
    # Jv[l, j] = w_j x (c_l - p_j) + (1 - sigma_j) b_j, zero for j > l: per component
    J = np.stack((w1 * d2 - w2 * d1, w2 * d0 - w0 * d2, w0 * d1 - w1 * d0))  # (3, l, j)
    if c["has_prismatic"]:
        J += (b * c["pri"]).T[:, None, :]
    J *= below
    mJ = J * c["mass"][:, 0, 0][None, :, None]
    # H_ij = sum_l m_l Jv_li . Jv_lj, G_j = -g . sum_l m_l Jv_lj
    H = mJ[0].T @ J[0] + mJ[1].T @ J[1] + mJ[2].T @ J[2]
    G = -(c["g"] @ mJ.sum(axis=1))
    # + w_i . Ic_max(i,j) w_j, Ic_k = sum_{l >= k} I_l
    inertia = kin.inertia[:, :, :, 0].transpose(2, 0, 1)  # (n, 3, 3)
    Ic = np.cumsum(inertia[::-1], axis=0)[::-1]
    Icw = (Ic[c["hi"]] @ w[None, :, :, None])[..., 0]  # (i, j, 3): Ic_max(i,j) w_j
    H += (Icw * w[:, None, :]).sum(axis=2)
    # X_aj = sum_l m_l Jv_la x Jv_lj (antisymmetric), E_kij = w_k . X_ij
    X = np.stack(
        (
            mJ[1].T @ J[2] - mJ[2].T @ J[1],
            mJ[2].T @ J[0] - mJ[0].T @ J[2],
            mJ[0].T @ J[1] - mJ[1].T @ J[0],
        ),
        axis=2,
    )  # (a, j, 3)
    E = (X.reshape(n * n, 3) @ w.T).T.reshape(n, n, n)  # E[k, i, j]
    le, lt = c["le"][:, :, 0, 0], c["lt"][:, :, 0, 0]
    D = E * le[:, :, None] + (E * lt[:, :, None]).transpose(1, 0, 2)
    # rotational part: -(B_kij + B_kji), B_kij = [i <= k] (w_k x w_i) . Ic_max(k,j) w_j
    wk, wi = w[:, None, :], w[None, :, :]
    ww = (
        np.stack(
            (
                wk[..., 1] * wi[..., 2] - wk[..., 2] * wi[..., 1],
                wk[..., 2] * wi[..., 0] - wk[..., 0] * wi[..., 2],
                wk[..., 0] * wi[..., 1] - wk[..., 1] * wi[..., 0],
            ),
            axis=2,
        )
        * below[:, :, None]
    )  # (k, i, 3)
    D -= ww @ Icw.transpose(0, 2, 1)  # [k, i, j] = (w_k x w_i) . Icw[k, j]
    dH = D + D.transpose(0, 2, 1)  # dH[k, i, j] = dH_ij / dq_k
    h = dH.transpose(1, 2, 0) + dH.transpose(1, 0, 2)
    h -= dH
    h *= 0.5
    return H, G, h


def _assemble_one(
    total: np.ndarray,
    H: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
) -> SplitTerms:
    """``_assemble`` for one state (no state axis)."""
    n = len(qd)
    inertial = np.diagonal(H) * qdd
    coupling = H @ qdd - inertial
    centripetal = h.reshape(n, n * n)[:, :: n + 1] @ (qd * qd)  # h_ijj
    C = (h.reshape(n * n, n) @ qd).reshape(n, n) @ qd
    coriolis = C - centripetal
    G = np.array(G)
    out = [inertial, coupling, centripetal, coriolis, G, np.array(total), H, C, G, h]
    _readonly(*out)
    return SplitTerms(*out)


def _split_one(
    arm: SerialArm, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
) -> tuple[SplitTerms, Kinematics, tuple[LinkWrench, ...]]:
    """One state of a spatial arm: the poses, the recursion of eqs. 1-10 (the
    diagrams, and tau_i = b_i . N_i of eq. 6) and H, G, h_ijk in their Jacobian form."""
    kin = forward_kinematics(arm, q[None, :])
    links, taus = _wrenches(arm, kin, qd, qdd)
    H, G, h = _coefficients_one(arm, kin)
    return _assemble_one(taus, H, G, h, qd, qdd), kin, links


def _split(arm: SerialArm, Q: np.ndarray, QD: np.ndarray, QDD: np.ndarray) -> SplitTerms:
    """A batch (N, n): tau by one Newton-Euler pass per state; H, G, h_ijk by
    ``_coefficients`` (one state takes ``_split_one``)."""
    n = arm.n
    N = Q.shape[0]
    pat = _patterns(arm)
    qd, qdd = QD.T, QDD.T  # (n, N)

    def block(s: slice) -> tuple[np.ndarray, ...]:
        kin = forward_kinematics(arm, Q[s])
        tau = newton_euler(arm, kin, qd[:, None, s], qdd[:, None, s], pat["a0"])
        return (tau[:, 0, :], *_coefficients(arm, kin))

    if N <= CHUNK:
        total, H, G, h = block(slice(None))
    else:
        total, H, G = np.empty((n, N)), np.empty((n, n, N)), np.empty((n, N))
        h = np.empty((n, n, n, N))
        for s in range(0, N, CHUNK):
            sl = slice(s, min(N, s + CHUNK))
            total[:, sl], H[:, :, sl], G[:, sl], h[..., sl] = block(sl)
    return _assemble(total, H, G, h, qd, qdd)


def _assemble(
    total: np.ndarray,
    H: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
) -> SplitTerms:
    """The five groups of eq. (13) for a batch from tau (n, N), H, G, h_ijk (state axis
    last), as (N, ...) arrays."""
    Hd = np.einsum("iin->in", H)
    inertial = Hd * qdd
    coupling = np.einsum("ijn,jn->in", H, qdd) - inertial
    centripetal = np.einsum("ijjn,jn->in", h, qd * qd)
    C = np.einsum("ijkn,jn,kn->in", h, qd, qd)
    coriolis = C - centripetal
    vectors = [inertial, coupling, centripetal, coriolis, G, total]
    out = [np.ascontiguousarray(v.T) for v in vectors]
    out += [
        np.ascontiguousarray(H.transpose(2, 0, 1)),
        np.ascontiguousarray(C.T),
        out[4],
        np.ascontiguousarray(h.transpose(3, 0, 1, 2)),
    ]
    out[8] = out[4]
    _readonly(*out)
    return SplitTerms(*out)


# --- arms that move in a plane --------------------------------------------------------
_PLANE_TOL = 1e-12


def _plane_constants(arm: SerialArm) -> dict[str, Any] | None:
    """The 2-D description of an arm whose joints all turn about world z; else None.

    Every joint revolute about +z or -z of its frame, every joint origin rotated about
    z only: the links then move in planes z = const, and each torque about z depends
    on the xy-parts of the points, the links' I_zz and the xy-part of gravity. Link i's
    angle is theta_i = theta_{i-1} + phi_i + s_i q_i (phi_i the origin's angle about z,
    s_i = +-1 the axis's direction). Computed once per arm.
    """
    cache: dict[str, Any] = arm._cache  # type: ignore[attr-defined]
    if "plane" in cache:
        k: dict[str, Any] | None = cache["plane"]
        return k
    k = None
    links = arm.links
    flat = all(
        link.revolute
        and abs(abs(float(link.axis[2])) - 1.0) <= _PLANE_TOL
        and abs(float(link.origin[2, 2]) - 1.0) <= _PLANE_TOL
        for link in links
    )
    if flat:
        n = arm.n
        sign = [1.0 if link.axis[2] > 0 else -1.0 for link in links]
        phi = [math.atan2(float(link.origin[1, 0]), float(link.origin[0, 0])) for link in links]
        tx = [float(link.origin[0, 3]) for link in links]
        ty = [float(link.origin[1, 3]) for link in links]
        cx = [float(link.com[0]) for link in links]
        cy = [float(link.com[1]) for link in links]
        mass = [float(link.mass) for link in links]
        izz = [float(link.inertia[2, 2]) for link in links]
        # the distal links' mass M_j = m_j + ... + m_n
        M = list(itertools.accumulate(mass[::-1]))[::-1]
        idx = np.arange(n)
        # christoffel[i, j, k] = s_i s_j s_k Y(max(j, k), i) = s_i s_j s_k Yt[i n + max(j, k)]
        ii, jj, kk = np.meshgrid(idx, idx, idx, indexing="ij")
        gather = (ii * n + np.maximum(jj, kk)).ravel()
        s = np.array(sign, dtype=float)
        col = (slice(None), None)
        above = (idx[None, :] > idx[:, None]).astype(float)  # [a, b] = 1 where b > a
        batch = {
            "sign": s[col],
            "phi": np.array(phi)[col],
            "cx": np.array(cx)[col],
            "cy": np.array(cy)[col],
            "mass": np.array(mass)[col],
            "tx": np.array(tx[1:])[col],
            "ty": np.array(ty[1:])[col],
            "M_out": np.array(M[1:])[col],
            # K_j + Izz_j's own terms: m_j |com_j|^2 + izz_j + M_{j+1} |t_{j+1}|^2
            "kz0": np.array(
                [
                    mass[j] * (cx[j] ** 2 + cy[j] ** 2)
                    + izz[j]
                    + (M[j + 1] * (tx[j + 1] ** 2 + ty[j + 1] ** 2) if j + 1 < n else 0.0)
                    for j in range(n)
                ]
            )[col],
            "above": above[:, :, None],
            "above_eq": (above + np.eye(n))[:, :, None],
            "ss": (s[:, None] * s[None, :])[:, :, None],
            "sjk": np.broadcast_to(s[None, :, None] * s[None, None, :], (n, n, n)).ravel(),
            "gx": float(arm.gravity[0]),
            "gy": float(arm.gravity[1]),
        }
        args = (
            *phi,
            *sign,
            *tx[1:],
            *ty[1:],
            *cx,
            *cy,
            *mass,
            *M[1:],
            *batch["kz0"][:, 0].tolist(),
            batch["gx"],
            batch["gy"],
        )
        k = {
            "n": n,
            "kernel": _plane_kernel(
                n,
                all(v > 0 for v in sign),
                frozenset(
                    name
                    for name, value in (
                        *((f"phi{i}", phi[i]) for i in range(n)),
                        *((f"tx{i}", tx[i]) for i in range(1, n)),
                        *((f"ty{i}", ty[i]) for i in range(1, n)),
                        *((f"cx{i}", cx[i]) for i in range(n)),
                        *((f"cy{i}", cy[i]) for i in range(n)),
                        ("gx", batch["gx"]),
                        ("gy", batch["gy"]),
                    )
                    if value == 0.0
                ),
            ),
            "args": args,
            "batch": batch,
            "all_plus": all(v > 0 for v in sign),
            "gather": gather,
            # the kernel returns 7 vectors, H and then Yt
            "gather_one": (gather + 7 * n + n * n).reshape(n, n, n),
            "sjk_one": batch["sjk"].reshape(n, n, n),
        }
    cache["plane"] = k
    return k


def _plane_one(k: dict[str, Any], q: list[float], qd: list[float], qdd: list[float]) -> SplitTerms:
    """One state of a planar arm in plain floats (numpy only holds the results).

    With p_j the joint points, e_j = c_j - p_j, and for the links j..n the first moment
    D_j = sum_{l>=j} m_l (c_l - p_j) and K_j = sum_{l>=j} m_l |c_l - p_j|^2 (both by one
    inward sweep), the Jacobian form of the passes (``_coefficients``) becomes

        H_ab  = s_a s_b (K_L + Izz_L + (p_L - p_a') . D_L),   L = max(a, b), a' = min(a, b)
        h_ijk = s_i s_j s_k Y(max(j, k), i),   Y(m, i) = D_L x (p_m - p_i),  L = max(m, i)
        G_j   = -s_j g . (z x D_j)

    (Izz_L summed over the links L..n; x the 2-D cross product). So the n^3 Christoffel
    symbols take n^2 numbers, and the whole split O(n^2) operations, written out
    as straight-line code per n (``_plane_source``).
    """
    n = k["n"]
    nn = n * n
    flat = np.array(k["kernel"](k["args"], q, qd, qdd), dtype=np.float64)
    flat.setflags(write=False)  # and so every view of it
    h = flat.take(k["gather_one"])  # (n, n, n)
    if not k["all_plus"]:
        h *= k["sjk_one"]  # the kernel's Yt holds s_i already
    h.setflags(write=False)
    inertial, coupling, cent, cor, G, total, C = flat[: 7 * n].reshape(7, n)
    H = flat[7 * n : 7 * n + nn].reshape(n, n)
    return SplitTerms(inertial, coupling, cent, cor, G, total, H, C, G, h)


def _products(terms: Sequence[tuple[str, str, str]], zero: frozenset[str]) -> str:
    """The sum of signed products ("+" or "-", a, b) as code, leaving out the products
    with a factor known to be zero ("0.0" when none is left)."""
    out = ""
    for sign, a, b in terms:
        if a in zero or b in zero:
            continue
        if out:
            out += f" {sign} {a} * {b}"
        else:
            out = f"{a} * {b}" if sign == "+" else f"-{a} * {b}"
    return out or "0.0"


def _plane_source(n: int, plus: bool, zero: frozenset[str] = frozenset()) -> str:
    """Straight-line Python for one state of an n-link planar arm (see ``_plane_one``).

    The code depends only on n, on whether every joint turns about +z and on which of
    the arm's geometric constants are zero (``zero``: names such as "ty1", "cy0",
    "phi2", "gx"; SerialArm.planar's arms have no origin angles, offsets across the
    link or centroids off it); the numbers come in as the tuple ``k``
    (``_plane_constants``). Unrolled, the sums cost no loop or list overhead: one state
    takes a few hundred float operations.
    """
    zero = zero | {"px0", "py0"}
    r = range(n)
    names = [f"phi{i}" for i in r] + [f"sg{i}" for i in r]
    names += [f"tx{i}" for i in r[1:]] + [f"ty{i}" for i in r[1:]]
    names += [f"cx{i}" for i in r] + [f"cy{i}" for i in r] + [f"m{i}" for i in r]
    names += [f"Mo{i}" for i in r[1:]] + [f"k0_{i}" for i in r] + ["gx", "gy"]
    qs = ", ".join(f"q{i}" for i in r)
    L = [f"def plane_{n}(k, q, qd, qdd):", f"    {', '.join(names)}, = k"]
    L += [
        f"    {qs}, = q",
        f"    {qs.replace('q', 'qd')}, = qd",
        f"    {qs.replace('q', 'qdd')}, = qdd",
    ]
    L += ["    px0 = py0 = 0.0"]
    for i in r:
        turn = f"q{i}" if plus else f"sg{i} * q{i}"
        if f"phi{i}" not in zero:
            turn = f"phi{i} + {turn}"
        if i:
            c_, s_ = f"c{i - 1}", f"s{i - 1}"
            rx = _products([("+", c_, f"tx{i}"), ("-", s_, f"ty{i}")], zero)
            ry = _products([("+", s_, f"tx{i}"), ("+", c_, f"ty{i}")], zero)
            L += [f"    rx{i} = {rx}", f"    ry{i} = {ry}"]
            L += [f"    px{i} = rx{i}", f"    py{i} = ry{i}"] if i == 1 else [
                f"    px{i} = px{i - 1} + rx{i}",
                f"    py{i} = py{i - 1} + ry{i}",
            ]  # fmt: skip
            L += [f"    th += {turn}"]
        else:
            L += [f"    th = {turn}"]
        ex = _products([("+", f"c{i}", f"cx{i}"), ("-", f"s{i}", f"cy{i}")], zero)
        ey = _products([("+", f"s{i}", f"cx{i}"), ("+", f"c{i}", f"cy{i}")], zero)
        L += [
            f"    c{i} = cos(th)",
            f"    s{i} = sin(th)",
            f"    ex{i} = {ex}",
            f"    ey{i} = {ey}",
        ]
    last = n - 1
    L += [
        f"    Dx{last} = m{last} * ex{last}",
        f"    Dy{last} = m{last} * ey{last}",
        f"    K{last} = k0_{last}",
    ]
    for j in range(last - 1, -1, -1):
        o = j + 1
        L += [
            f"    K{j} = K{o} + k0_{j} + 2.0 * (rx{o} * Dx{o} + ry{o} * Dy{o})",
            f"    Dx{j} = Dx{o} + m{j} * ex{j} + Mo{o} * rx{o}",
            f"    Dy{j} = Dy{o} + m{j} * ey{j} + Mo{o} * ry{o}",
        ]
    H: dict[tuple[int, int], str] = {}
    Y: dict[tuple[int, int], str] = {}  # Y[(i, m)] = Yt[i, m] = Y(m, i)
    for a in r:
        H[a, a] = f"K{a}"
        Y[a, a] = "0.0"
        for b in range(a + 1, n):
            L += [
                f"    ux = px{b}" + ("" if a == 0 else f" - px{a}"),
                f"    uy = py{b}" + ("" if a == 0 else f" - py{a}"),
                f"    H{a}_{b} = K{b} + ux * Dx{b} + uy * Dy{b}",
                f"    Y{a}_{b} = Dx{b} * uy - Dy{b} * ux",
            ]
            if not plus:
                L += [
                    f"    H{a}_{b} *= sg{a} * sg{b}",
                    f"    Y{a}_{b} *= sg{a}",
                    f"    Y{b}_{a} = -Y{a}_{b} * sg{a} * sg{b}",
                ]
                Y[b, a] = f"Y{b}_{a}"
            else:
                Y[b, a] = f"-Y{a}_{b}"
            H[a, b] = H[b, a] = f"H{a}_{b}"
            Y[a, b] = f"Y{a}_{b}"
    for j in r:
        gravity = _products([("+", "gx", f"Dy{j}"), ("-", "gy", f"Dx{j}")], zero)
        if plus:
            L += [f"    G{j} = {gravity}", f"    v{j} = qd{j}"]
        else:
            L += [f"    G{j} = sg{j} * ({gravity})", f"    v{j} = sg{j} * qd{j}"]
        L += [f"    w{j} = v{j} * v{j}"]
        if j == 0:
            L += ["    u0 = 0.0", "    acc = v0"]
        else:
            L += [f"    u{j} = 2.0 * v{j} * acc"] + ([f"    acc += v{j}"] if j < last else [])
    out: dict[str, list[str]] = {name: [] for name in ("I", "P", "E", "O", "G", "T", "C")}
    for i in r:
        cent = " + ".join(f"{Y[i, m]} * w{m}" for m in r if m != i) or "0.0"
        cor = " + ".join(f"{Y[i, m]} * u{m}" for m in r if m != i and m > 0) or "0.0"
        coupling = " + ".join(f"{H[i, j]} * qdd{j}" for j in r if j != i) or "0.0"
        L += [
            f"    I{i} = {H[i, i]} * qdd{i}",
            f"    P{i} = {coupling}",
            f"    E{i} = {cent}",
            f"    O{i} = {cor}",
            f"    C{i} = E{i} + O{i}",
            f"    T{i} = I{i} + P{i} + C{i} + G{i}",
        ]
        for key in out:
            out[key].append(f"{key}{i}")
    flat = [v for key in ("I", "P", "E", "O", "G", "T", "C") for v in out[key]]
    flat += [H[a, b] for a in r for b in r]
    flat += [Y[a, b] for a in r for b in r]
    L += [f"    return [{', '.join(flat)}]"]
    return "\n".join(L) + "\n"


_PLANE_KERNELS: dict[tuple[int, bool, frozenset[str]], Any] = {}
_MAX_PLANE_KERNELS = 256


def _plane_kernel(n: int, plus: bool, zero: frozenset[str]) -> Any:
    """The compiled ``_plane_source``, kept per process (at most 256 of them)."""
    key = (n, plus, zero)
    fn = _PLANE_KERNELS.get(key)
    if fn is None:
        namespace: dict[str, Any] = {"cos": math.cos, "sin": math.sin}
        exec(compile(_plane_source(n, plus, zero), f"<planar kernel n={n}>", "exec"), namespace)
        fn = namespace[f"plane_{n}"]
        if len(_PLANE_KERNELS) < _MAX_PLANE_KERNELS:
            _PLANE_KERNELS[key] = fn
    return fn


def plane_chunk(n: int) -> int:
    """States per block of ``_plane_batch`` for n links: a power of two up to 4096, with
    the block's (n, n, B) arrays near 1 MiB and its gather index (B n^3) at most 8 MiB.
    Long blocks pay numpy's per-call cost once for many states."""
    limit = min(147_456 // (n * n), 1_048_576 // n**3)
    return int(min(4096, 2 ** int(math.log2(limit))))


_FLAT_GATHERS: dict[int, np.ndarray] = {}


def _flat_gather(n: int, gather: np.ndarray) -> np.ndarray:
    """For a block of ``plane_chunk(n)`` states: state b's Christoffel block is the flat
    Y2[b n^2 + gather] (Y2 of shape (B, n^2)). Depends on n only; kept per process."""
    index = _FLAT_GATHERS.get(n)
    if index is None:
        B = plane_chunk(n)
        index = _FLAT_GATHERS[n] = (np.arange(B)[:, None] * (n * n) + gather[None, :]).ravel()
    return index


def _plane_batch(k: dict[str, Any], Q: np.ndarray, QD: np.ndarray, QDD: np.ndarray) -> SplitTerms:
    """``_plane_one`` for N states, in blocks (``plane_chunk``); in a block the states are last."""
    n = k["n"]
    N = Q.shape[0]
    vectors = np.empty((7, N, n))
    H = np.empty((N, n * n))
    h = np.empty((N, n**3))
    q, qd, qdd = (np.ascontiguousarray(x.T) for x in (Q, QD, QDD))  # (n, N), rows contiguous
    chunk = plane_chunk(n)
    for s in range(0, N, chunk):
        e = min(N, s + chunk)
        _plane_block(k, q[:, s:e], qd[:, s:e], qdd[:, s:e], vectors[:, s:e], H[s:e], h[s:e])
    vectors.setflags(write=False)
    H = H.reshape(N, n, n)
    h = h.reshape(N, n, n, n)
    _readonly(H, h)
    inertial, coupling, cent, cor, G, total, C = vectors
    return SplitTerms(inertial, coupling, cent, cor, G, total, H, C, G, h)


def _suffix_rows(x: np.ndarray) -> np.ndarray:
    """x_j + x_{j+1} + ... + x_{n-1} along axis 0, in place (row by row: numpy's cumsum
    along the first axis is several times slower for short columns)."""
    for j in range(x.shape[0] - 2, -1, -1):
        x[j] += x[j + 1]
    return x


def _prefix_rows(x: np.ndarray) -> np.ndarray:
    """x_0 + ... + x_j along axis 0, in place."""
    for j in range(1, x.shape[0]):
        x[j] += x[j - 1]
    return x


def _plane_block(
    k: dict[str, Any],
    q: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
    vectors: np.ndarray,
    H_out: np.ndarray,
    h_out: np.ndarray,
) -> None:
    """One block of ``_plane_batch``: q, qd, qdd (n, B); fills the (B, ...) outputs.

    The pair values are outer sums over the links, (n, n, B) with the states last:
    U_ab = (K_b + Izz_b + p_b . D_b) - x_a Dx_b - y_a Dy_b, which is H_ab for a <= b,
    and V_ab = D_b x p_b - y_a Dx_b + x_a Dy_b, which is Y(b, a) for a < b.
    """
    n = k["n"]
    B = q.shape[1]
    b = k["batch"]
    sign = b["sign"]
    th = _prefix_rows(b["phi"] + sign * q)
    c, s = np.cos(th), np.sin(th)
    ex = c * b["cx"] - s * b["cy"]
    ey = s * b["cx"] + c * b["cy"]
    px = np.zeros((n, B))
    py = np.zeros((n, B))
    # inward sums: D_j = sum_{l>=j} m_l e_l + sum_{l>j} M_l r_l, r_l = p_l - p_{l-1}
    Dx = b["mass"] * ex
    Dy = b["mass"] * ey
    kz = np.empty((n, B))
    kz[:] = b["kz0"]
    if n > 1:
        tx, ty, M_out = b["tx"], b["ty"], b["M_out"]
        rx = c[:-1] * tx - s[:-1] * ty
        ry = s[:-1] * tx + c[:-1] * ty
        px[1:] = rx
        py[1:] = ry
        _prefix_rows(px)
        _prefix_rows(py)
        Dx[:-1] += M_out * rx
        Dy[:-1] += M_out * ry
    _suffix_rows(Dx)
    _suffix_rows(Dy)
    if n > 1:
        kz[:-1] += 2.0 * (rx * Dx[1:] + ry * Dy[1:])
    Kz = _suffix_rows(kz)  # K_j + Izz summed over links j..n
    U = px[:, None] * Dx
    U += py[:, None] * Dy
    np.subtract(Kz + px * Dx + py * Dy, U, out=U)  # [a, b]
    H = U * b["above_eq"]  # (n, n, 1): 1 where a <= b
    H += (U * b["above"]).transpose(1, 0, 2)  # below the diagonal: the mirror image
    V = px[:, None] * Dy
    V -= py[:, None] * Dx
    V += Dx * py - Dy * px  # [a, b], valid for b > a
    V *= b["above"]
    Yt = V - V.transpose(1, 0, 2)  # Yt[i, m] = Y(m, i), antisymmetric
    G = b["gx"] * Dy - b["gy"] * Dx
    if k["all_plus"]:
        v = qd
    else:
        v = sign * qd
        G *= sign
        H *= b["ss"]
        Yt *= sign[:, None]  # the factor s_i of h_ijk; s_j s_k below
    acc = np.zeros((n, B))
    acc[1:] = v[:-1]
    _prefix_rows(acc)
    acc *= v
    acc *= 2.0
    cent = np.einsum("imn,mn->in", Yt, v * v)
    cor = np.einsum("imn,mn->in", Yt, acc)
    inertial = np.einsum("iin->in", H) * qdd
    coupling = np.einsum("ijn,jn->in", H, qdd) - inertial
    Cv = cent + cor
    total = inertial + coupling + Cv + G
    for row, x in enumerate((inertial, coupling, cent, cor, G, total, Cv)):
        vectors[row] = x.T
    H_out[:] = H.reshape(n * n, B).T
    Y2 = np.ascontiguousarray(Yt.reshape(n * n, B).T)  # (B, n*n): Y2[:, i n + m]
    # one flat gather (a gather along axis 1 pays per short row): state b's block of
    # h is Y2[b, gather], at offset b n^2 in the flat Y2
    index = _flat_gather(n, k["gather"])[: B * n**3]
    np.take(Y2.reshape(-1), index, out=h_out.reshape(-1), mode="clip")
    if not k["all_plus"]:
        h_out *= b["sjk"]  # Y2 holds s_i already


def serial_link_wrenches(arm: SerialArm, q: Any, qd: Any, qdd: Any) -> tuple[LinkWrench, ...]:
    """The free-body diagram of each of the n links of ``arm`` at one state (eqs. 1, 3, 6)."""
    n = arm.n
    states = []
    for name, value in (("q", q), ("qd", qd), ("qdd", qdd)):
        parsed = parse_state(name, value, n)
        if type(parsed) is not list:
            raise ValueError(
                f"{name} must have shape ({n},): link_wrenches takes one state "
                f"(got {np.shape(parsed)})"
            )
        states.append(np.asarray(parsed, dtype=np.float64))
    Q, QD, QDD = states
    return _wrenches(arm, forward_kinematics(arm, Q[None, :]), QD, QDD)[0]


def split_with_wrenches(
    arm: SerialArm, q: Any, qd: Any, qdd: Any
) -> tuple[SplitTerms, Kinematics, tuple[LinkWrench, ...]]:
    """``term_split``, the link poses and ``link_wrenches`` of one state, together.

    One forward-kinematics pass serves all three; for a spatial arm the one Newton-Euler
    recursion that draws the free-body diagrams (eqs. 1-10) also gives tau_i = b_i . N_i
    (eq. 6), so the split's torque is not a second pass. The results equal the three
    separate calls (tests/test_physics_serial.py).
    """
    if not isinstance(arm, SerialArm):
        raise TypeError(f"arm must be a SerialArm (got {type(arm).__name__})")
    n = arm.n
    single, values, _lead = parse_states(n, q=q, qd=qd, qdd=qdd)
    if not single:
        raise ValueError(f"split_with_wrenches takes one state of shape ({n},)")
    Q, QD, QDD = (np.asarray(v, dtype=np.float64) for v in values)
    kind, _k = arm._cache.get("route") or _route(arm)  # type: ignore[attr-defined]
    if kind == "general":
        return _split_one(arm, Q, QD, QDD)
    kin = forward_kinematics(arm, Q[None, :])
    links, _taus = _wrenches(arm, kin, QD, QDD)
    return term_split(arm, Q, QD, QDD), kin, links


def _wrenches(
    arm: SerialArm, kin: Kinematics, QD: np.ndarray, QDD: np.ndarray
) -> tuple[tuple[LinkWrench, ...], np.ndarray]:
    """The free-body diagrams of one state from its poses ``kin``, and tau (n,).

    The lecture's recursion (eqs. 1-10) for one state, on plain floats: numpy's fixed
    cost per call is larger than the arithmetic on n 3-vectors, and the batched
    recursion of ``app.physics.rnea`` would spend it some forty times. Outward:
    omega_i, omega_dot_i, the joint's and the centroid's accelerations (no base
    acceleration: gravity enters as the weight). Inward: f_{i-1,i} = sum_{k>=i}
    m_k (vdot_ck - g), and N_{i-1,i} about joint i, from the moments about the
    origin (eq. 3 unrolled). The tests hold every field against Pinocchio.
    """
    P = kin.p[:, :, 0].T.tolist()  # joint origins p_i, world frame
    C = kin.c[:, :, 0].T.tolist()  # centroids c_i
    B = kin.b[:, :, 0].T.tolist()  # joint axes b_i
    inertia = kin.inertia[:, :, :, 0].transpose(2, 0, 1).tolist()  # I_i about c_i, world
    tip = kin.p_tip[:, 0].tolist()
    gx, gy, gz = (float(v) for v in arm.gravity)
    links = arm.links
    n = len(links)
    qd, qdd = QD.tolist(), QDD.tolist()
    omegas, omega_dots, accels = [], [], []
    wx = wy = wz = 0.0  # omega_{i-1}
    dwx = dwy = dwz = 0.0  # omega_dot_{i-1}
    jx = jy = jz = 0.0  # acceleration of joint i-1's origin
    px = py = pz = 0.0  # p_{i-1}
    for i, link in enumerate(links):
        bx, by, bz = B[i]
        x, y, z = P[i]
        rx, ry, rz = x - px, y - py, z - pz  # r_i = p_i - p_{i-1}
        # joint i's origin moves with link i-1: a_i = a_{i-1} + wd x r + w x (w x r)
        cx, cy, cz = wy * rz - wz * ry, wz * rx - wx * rz, wx * ry - wy * rx  # w x r
        jx += dwy * rz - dwz * ry + wy * cz - wz * cy
        jy += dwz * rx - dwx * rz + wz * cx - wx * cz
        jz += dwx * ry - dwy * rx + wx * cy - wy * cx
        if link.revolute:
            s1, s2 = qd[i], qdd[i]
            # omega_dot_i = omega_dot_{i-1} + b qdd + omega_{i-1} x b qd
            dwx += bx * s2 + (wy * bz - wz * by) * s1
            dwy += by * s2 + (wz * bx - wx * bz) * s1
            dwz += bz * s2 + (wx * by - wy * bx) * s1
            wx, wy, wz = wx + bx * s1, wy + by * s1, wz + bz * s1
        else:
            # sliding along b: + b dd + 2 omega_{i-1} x b d
            s1, s2 = 2.0 * qd[i], qdd[i]
            jx += bx * s2 + (wy * bz - wz * by) * s1
            jy += by * s2 + (wz * bx - wx * bz) * s1
            jz += bz * s2 + (wx * by - wy * bx) * s1
        dx, dy, dz = C[i][0] - x, C[i][1] - y, C[i][2] - z  # c_i - p_i
        cx, cy, cz = wy * dz - wz * dy, wz * dx - wx * dz, wx * dy - wy * dx  # w x d
        accels.append(
            (
                jx + dwy * dz - dwz * dy + wy * cz - wz * cy,
                jy + dwz * dx - dwx * dz + wz * cx - wx * cz,
                jz + dwx * dy - dwy * dx + wx * cy - wy * cx,
            )
        )
        omegas.append((wx, wy, wz))
        omega_dots.append((dwx, dwy, dwz))
        px, py, pz = x, y, z
    fields: list[tuple[Any, ...]] = []  # per link, from the tip inward
    taus = [0.0] * n
    fx = fy = fz = 0.0  # f_{i,i+1}, summed inward
    mx = my = mz = 0.0  # the moments about the origin, summed inward
    for i in range(n - 1, -1, -1):
        link = links[i]
        m = link.mass
        vx, vy, vz = accels[i]
        Fx, Fy, Fz = m * (vx - gx), m * (vy - gy), m * (vz - gz)
        (i00, i01, i02), (i10, i11, i12), (i20, i21, i22) = inertia[i]
        wx, wy, wz = omegas[i]
        dwx, dwy, dwz = omega_dots[i]
        lx, ly, lz = (  # I omega
            i00 * wx + i01 * wy + i02 * wz,
            i10 * wx + i11 * wy + i12 * wz,
            i20 * wx + i21 * wy + i22 * wz,
        )
        gyro = (-(wy * lz - wz * ly), -(wz * lx - wx * lz), -(wx * ly - wy * lx))
        alpha = (  # -I omega_dot
            -(i00 * dwx + i01 * dwy + i02 * dwz),
            -(i10 * dwx + i11 * dwy + i12 * dwz),
            -(i20 * dwx + i21 * dwy + i22 * dwz),
        )
        x, y, z = P[i]
        cx, cy, cz = C[i]
        if i + 1 < n:  # what link i+1 exerts: -f_{i,i+1}, and -N_{i,i+1} about p_{i+1}
            qx, qy, qz = P[i + 1]
            out_f = (-fx, -fy, -fz)
            out_n = (
                -(mx - (qy * fz - qz * fy)),
                -(my - (qz * fx - qx * fz)),
                -(mz - (qx * fy - qy * fx)),
            )
        else:
            out_f = out_n = (0.0, 0.0, 0.0)
        fx, fy, fz = fx + Fx, fy + Fy, fz + Fz
        mx += cy * Fz - cz * Fy - alpha[0] - gyro[0]
        my += cz * Fx - cx * Fz - alpha[1] - gyro[1]
        mz += cx * Fy - cy * Fx - alpha[2] - gyro[2]
        nx, ny, nz = mx - (y * fz - z * fy), my - (z * fx - x * fz), mz - (x * fy - y * fx)
        bx, by, bz = B[i]
        taus[i] = bx * nx + by * ny + bz * nz if link.revolute else bx * fx + by * fy + bz * fz
        end = P[i + 1] if i + 1 < n else tip
        fields.append(
            (
                P[i], end, C[i], omegas[i], omega_dots[i], accels[i], (fx, fy, fz),
                (nx, ny, nz), out_f, out_n, (m * gx, m * gy, m * gz),
                (-m * vx, -m * vy, -m * vz),
                (alpha[0] + gyro[0], alpha[1] + gyro[1], alpha[2] + gyro[2]), B[i], gyro,
            )
        )  # fmt: skip
    # every field of every link in one read-only block (15, n, 3): link i's vectors are
    # views into it, and nobody can change a diagram once drawn
    block = np.array(fields[::-1]).transpose(1, 0, 2)
    block.flags.writeable = False
    out = []
    for i, link in enumerate(links):
        v = block[:, i]
        out.append(
            LinkWrench(
                i + 1, v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8], v[9], v[10],
                v[11], v[12], axis=v[13],
                joint_type="revolute" if link.revolute else "prismatic",
                tau=taus[i], gyroscopic_torque=v[14],
            )
        )  # fmt: skip
    return tuple(out), np.array(taus)


def _rows_cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (n, 3) arrays (np.cross's general path costs more)."""
    out = np.empty_like(a)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out
