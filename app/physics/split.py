"""``term_split``: the five groups of eq. (13) for any ``SerialArm``, by Newton-Euler passes.

    tau_i = H_ii qdd_i + sum_{j!=i} H_ij qdd_j + sum_j h_ijj qd_j^2
            inertial     coupling                centripetal
          + sum_{j<k} 2 h_ijk qd_j qd_k + G_i                               (13)
            Coriolis                      gravity

with h_ijk the Christoffel symbols of the first kind, symmetric in j and k. The torque
itself is one Newton-Euler pass at the given state; H, G and h_ijk come from passes
with unit accelerations and rates (see ``app.physics.rnea``; ``_split_by_passes`` runs
them literally). ``term_split`` evaluates those passes for every unit vector at once in
their Jacobian form (``_coefficients``), which the tests hold equal to the passes. The
lecture's 2-link arm (``SerialArm.planar`` with n = 2) takes the generated closed form,
``torque_terms``; planar arms of 1, 3 or 4 links take the generated kernels of
``app.physics.chain``.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from app.physics import _generated_chain as _gen
from app.physics.rnea import _cross, forward_kinematics, newton_euler, newton_euler_recursion
from app.physics.serial import SerialArm
from app.physics.states import parse_state, parse_states
from app.physics.terms import TERM_NAMES, torque_terms
from app.physics.wrenches import LinkWrench

__all__ = ["SplitTerms", "serial_link_wrenches", "term_split"]


class SplitTerms(NamedTuple):
    """tau = H qdd + C + G split into five groups, with the coefficients of eq. (13).

    For one state the vectors have shape (n,), H (n, n) and christoffel (n, n, n); a
    batch of N states adds a leading axis N. Every array is read-only.

    - ``inertial``: H_ii qdd_i; ``coupling``: sum_{j!=i} H_ij qdd_j;
    - ``centripetal``: sum_j h_ijj qd_j^2; ``coriolis``: sum_{j<k} 2 h_ijk qd_j qd_k;
    - ``gravity``: G_i; ``total``: tau_i from a Newton-Euler pass at the state (it equals
      the sum of the five groups to round-off);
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
        a.flags.writeable = False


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
    single, values, _lead = parse_states(n, q=q, qd=qd, qdd=qdd)
    planar = arm.planar_params is not None and n in _gen.TERMS and n != 2
    if planar and single:
        return _split_planar_one(arm, *values)
    Q, QD, QDD = (np.atleast_2d(np.asarray(v, dtype=np.float64)) for v in values)
    if planar:
        return _split_planar(arm, Q, QD, QDD, single)
    params = arm.arm_params()
    if params is not None:
        t = torque_terms(
            params, Q[0] if single else Q, QD[0] if single else QD, QDD[0] if single else QDD
        )
        h = _christoffel_2link(arm, Q[0] if single else Q)
        _readonly(h)
        return SplitTerms(*t, christoffel=h)
    return _split(arm, Q, QD, QDD, single)


def _planar_constants(arm: SerialArm) -> tuple[Any, Any]:
    """The generated kernels' constants for a planar arm, computed once per arm."""
    cache: dict[str, Any] = arm._cache  # type: ignore[attr-defined]
    k = cache.get("planar")
    if k is None:
        n = arm.n
        m, lengths, lc, inertia, g = arm.planar_params  # type: ignore[misc]
        prepared = _gen.PREPARE[n](*m, *lengths, *lc, *inertia, *g)
        k = cache["planar"] = (prepared[f"terms_{n}"], prepared[f"coefficients_{n}"])
    return k


def _split_planar_one(
    arm: SerialArm, q: list[float], qd: list[float], qdd: list[float]
) -> SplitTerms:
    """``_split_planar`` for one state given as lists of floats (few numpy calls)."""
    n = arm.n
    terms_k, coef_k = _planar_constants(arm)
    terms = np.array(_gen.TERMS[n](terms_k, *q, *qd, *qdd)[: 5 * n], dtype=np.float64)
    coef = np.array(_gen.COEFFICIENTS[n](coef_k, *q), dtype=np.float64)
    terms.flags.writeable = False
    coef.flags.writeable = False  # the views below are read-only too
    groups = terms.reshape(5, n)
    nn = n * n
    H, h, G = coef[:nn].reshape(n, n), coef[nn : nn + n**3].reshape(n, n, n), coef[nn + n**3 :]
    total = groups.sum(axis=0)
    C = groups[2] + groups[3]
    _readonly(total, C)
    inertial, coupling, centripetal, coriolis, gravity = groups
    return SplitTerms(inertial, coupling, centripetal, coriolis, gravity, total, H, C, G, h)


def _split_planar(
    arm: SerialArm, Q: np.ndarray, QD: np.ndarray, QDD: np.ndarray, single: bool
) -> SplitTerms:
    """A planar arm of 1, 3 or 4 links: the generated closed form (app.physics.chain).

    The kernels come from the Lagrangian of the chain (app/physics/lagrange.py, checked
    by ``python -m app.physics.codegen --check``); the tests hold them against the
    Newton-Euler passes and Pinocchio at 1e-9. tau is the sum of the five groups.
    """
    n = arm.n
    terms_k, coef_k = _planar_constants(arm)
    N = Q.shape[0]
    if single:
        q = Q[0].tolist()
        raw = _gen.TERMS[n](terms_k, *q, *QD[0].tolist(), *QDD[0].tolist())
        terms = np.array(raw[: 5 * n], dtype=np.float64).reshape(5, 1, n)
        coef = np.array(_gen.COEFFICIENTS[n](coef_k, *q), dtype=np.float64)[:, None]
    else:
        cols = [*Q.T, *QD.T, *QDD.T]
        raw = _gen.TERMS[n](terms_k, *cols)
        terms = np.empty((5 * n, N))
        for i in range(5 * n):
            terms[i] = raw[i]  # a constant term broadcasts
        terms = terms.reshape(5, n, N).transpose(0, 2, 1)
        raw_c = _gen.COEFFICIENTS[n](coef_k, *cols[:n])
        coef = np.empty((len(raw_c), N))
        for i, v in enumerate(raw_c):
            coef[i] = v
    coef = coef.T  # (N, n*n + n**3 + n): H, h_ijk, G, row by row
    H = coef[:, : n * n].reshape(N, n, n)
    h = coef[:, n * n : n * n + n**3].reshape(N, n, n, n)
    G = coef[:, n * n + n**3 :]
    inertial, coupling, centripetal, coriolis, gravity = terms
    total = terms.sum(axis=0)
    out = [inertial, coupling, centripetal, coriolis, gravity, total, H, centripetal + coriolis]
    out = [np.ascontiguousarray(a[0] if single else a) for a in (*out, G, h)]
    _readonly(*out)
    return SplitTerms(*out)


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
    X = np.zeros((3, n, n, N))
    if n > 1:
        ra, rj = c["pair_a"], c["pair_j"]  # the pairs a < j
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


def _split(
    arm: SerialArm, Q: np.ndarray, QD: np.ndarray, QDD: np.ndarray, single: bool
) -> SplitTerms:
    """tau by one Newton-Euler pass at the state; H, G, h_ijk by ``_coefficients``."""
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
    Hd = np.einsum("iin->in", H)
    inertial = Hd * qdd
    coupling = np.einsum("ijn,jn->in", H, qdd) - inertial
    centripetal = np.einsum("ijjn,jn->in", h, qd * qd)
    C = np.einsum("ijkn,jn,kn->in", h, qd, qd)
    coriolis = C - centripetal
    vectors = [inertial, coupling, centripetal, coriolis, G, total]
    if single:
        out = [v[:, 0] for v in vectors] + [H[:, :, 0], C[:, 0], G[:, 0], h[..., 0]]
    else:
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


def _ro(x: np.ndarray) -> np.ndarray:
    out = np.array(x, dtype=np.float64)
    out.flags.writeable = False
    return out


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
    kin = forward_kinematics(arm, Q[None, :])
    # the true accelerations (no base acceleration); gravity is added as the weight
    rec = newton_euler_recursion(arm, kin, QD[:, None], QDD[:, None], None)
    g = np.asarray(arm.gravity)
    p = kin.p[:, :, 0].T  # (n, 3)
    c = kin.c[:, :, 0].T
    b = kin.b[:, :, 0].T
    omega = rec.omega[:, :, 0].T
    omega_dot = rec.omega_dot[:, :, 0].T
    a_c = rec.v_dot_com[:, :, 0].T
    inertia = kin.inertia[:, :, :, 0].transpose(2, 0, 1)  # (n, 3, 3)
    # inward again with the weights: f_{i-1,i} = sum_{k>=i} m_k (vdot_ck - g), and the
    # moments about joint i
    masses = np.array([link.mass for link in arm.links])
    F = masses[:, None] * (a_c - g)
    gyro = -np.cross(omega, np.einsum("iab,ib->ia", inertia, omega))
    alpha = -np.einsum("iab,ib->ia", inertia, omega_dot)
    p_end = np.vstack([p[1:], kin.p_tip[:, 0][None, :]])
    f_in = np.cumsum(F[::-1], axis=0)[::-1]
    # eq. (3) about joint i, unrolled: N_{i-1,i} = sum_{k>=i} [(c_k - p_i) x m_k (vdot_ck - g)
    #   - inertial torque_k]; summed about the origin, then moved to p_i
    n_origin = np.cumsum((np.cross(c, F) - alpha - gyro)[::-1], axis=0)[::-1]
    n_in = n_origin - np.cross(p, f_in)
    out = []
    for i, link in enumerate(arm.links):
        last = i == n - 1
        out.append(
            LinkWrench(
                index=i + 1,
                p_joint=_ro(p[i]),
                p_end=_ro(p_end[i]),
                p_com=_ro(c[i]),
                omega=_ro(omega[i]),
                omega_dot=_ro(omega_dot[i]),
                v_dot_com=_ro(a_c[i]),
                f_in=_ro(f_in[i]),
                n_in=_ro(n_in[i]),
                f_out=_ro(np.zeros(3) if last else -f_in[i + 1]),
                n_out=_ro(np.zeros(3) if last else -n_in[i + 1]),
                weight=_ro(link.mass * g),
                inertial_force=_ro(-link.mass * a_c[i]),
                inertial_torque=_ro(alpha[i] + gyro[i]),
                axis=_ro(b[i]),
                joint_type="prismatic" if not link.revolute else "revolute",
                gyroscopic_torque=_ro(gyro[i]),
            )
        )
    return tuple(out)
