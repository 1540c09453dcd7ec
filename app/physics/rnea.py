"""Spatial recursive Newton-Euler for a ``SerialArm``, numpy-vectorised (lecture eqs. 1-10, 13).

Every vector is in the world frame. For joint i with world axis b_i through the point
p_i (the origin of link i's frame) and link i's centroid c_i:

outward, from the fixed base (eqs. 9-10 in three dimensions)
    omega_i     = omega_{i-1} + b_i qd_i                               (revolute)
    omegadot_i  = omegadot_{i-1} + b_i qdd_i + omega_{i-1} x b_i qd_i  (revolute)
    a_i         = a_{i-1} + omegadot_{i-1} x r_i + omega_{i-1} x (omega_{i-1} x r_i)
                  [+ b_i qdd_i + 2 omega_{i-1} x b_i qd_i             (prismatic)]
    vdot_ci     = a_i + omegadot_i x d_i + omega_i x (omega_i x d_i)
with r_i = p_i - p_{i-1}, d_i = c_i - p_i and a_0 = -g (gravity enters as a base
acceleration, which adds -m_i g to every link's inertial force);

inward, from the free tip (eqs. 1 and 3)
    f_{i-1,i} = m_i vdot_ci + f_{i,i+1}
    N_{i-1,i} = I_i omegadot_i + omega_i x (I_i omega_i) + d_i x m_i vdot_ci
                + N_{i,i+1} + (p_{i+1} - p_i) x f_{i,i+1}
    tau_i     = b_i . N_{i-1,i} (revolute),  b_i . f_{i-1,i} (prismatic)     (eq. 6)

``omega_i x (I_i omega_i)`` is the gyroscopic moment, zero for a planar arm.

Each sum over the links in the recursion is a prefix sum, so the recursion is written
with cumulative sums along the link axis: the numpy calls do not grow with n, and
the batch of states and the batch of "passes" are array axes too. Moments are
accumulated about the world origin, N^O_i = N_{i-1,i} + p_i x f_{i-1,i}, which turns
the inward sum into a plain suffix sum; tau_i = b_i . N^O_i + (p_i x b_i) . f_{i-1,i}.

The coefficients of eq. (13) come from passes of this same recursion:
- H_{:,j}: qd = 0, qdd = e_j, no gravity;
- G: qd = qdd = 0 with gravity;
- h_{ijk} (Christoffel, first kind, symmetric in j, k): qdd = 0, no gravity. The pass
  with qd = e_j gives c_i = h_ijj; with qd = e_j + e_k it gives h_ijj + h_ikk + 2 h_ijk,
  so every coefficient follows exactly from the n (n + 1) / 2 passes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from app.physics.serial import SerialArm

__all__ = [
    "Kinematics",
    "Recursion",
    "forward_kinematics",
    "newton_euler",
    "newton_euler_recursion",
]


@dataclass(frozen=True)
class Kinematics:
    """World-frame geometry of every link for a batch of N configurations.

    Vector arrays have shape (3, n, N) (component first); ``R`` is (n, N, 3, 3);
    ``inertia`` is the world tensor about the centroid, (3, 3, n, N).
    """

    R: np.ndarray
    p: np.ndarray
    b: np.ndarray
    c: np.ndarray
    inertia: np.ndarray
    p_tip: np.ndarray  # (3, N): the far end of the last link


def _arm_constants(arm: SerialArm) -> dict[str, Any]:
    """Per-arm arrays for the recursion, computed once and kept on the arm."""
    cache: dict[str, Any] = arm._cache  # type: ignore[attr-defined]
    k = cache.get("rnea")
    if k is not None:
        return k
    n = arm.n
    rot0, rotk, rotk2, trans, axis, com, inertia = [], [], [], [], [], [], []
    for link in arm.links:
        a = link.axis
        K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
        Ro = link.origin[:3, :3]
        rot0.append(Ro)
        if link.revolute:
            rotk.append(Ro @ K)
            rotk2.append(Ro @ K @ K)
        else:
            rotk.append(np.zeros((3, 3)))
            rotk2.append(np.zeros((3, 3)))
        trans.append(link.origin[:3, 3])
        axis.append(a)
        com.append(link.com)
        inertia.append(link.inertia)
    revolute = np.array([1.0 if link.revolute else 0.0 for link in arm.links])
    k = {
        "n": n,
        "rot0": np.array(rot0),
        "rotk": np.array(rotk),
        "rotk2": np.array(rotk2),
        "trans": np.array(trans),
        "axis": np.array(axis),
        "com": np.array(com),
        "inertia": np.array(inertia),
        "mass": np.array([link.mass for link in arm.links]).reshape(n, 1, 1),
        "rev": revolute.reshape(n, 1, 1),
        "pri": (1.0 - revolute).reshape(n, 1, 1),
        "has_prismatic": bool((revolute == 0.0).any()),
        "gravity": np.array(arm.gravity),
        "tip": np.array(arm.tip),
        "frame0": np.array([link.origin for link in arm.links]),
        # a prismatic joint slides its frame along origin rotation times axis
        "slide": np.array(
            [
                np.zeros(3) if link.revolute else link.origin[:3, :3] @ link.axis
                for link in arm.links
            ]
        ),
    }
    cache["rnea"] = k
    return k


_EYE3 = np.eye(3)[None]
_EYE3.flags.writeable = False


def forward_kinematics(arm: SerialArm, q: np.ndarray) -> Kinematics:
    """Poses of every link for q of shape (N, n): T_i = T_{i-1} origin_i joint_i(q_i)."""
    k = _arm_constants(arm)
    n = k["n"]
    N = q.shape[0]
    if N == 1:
        return _forward_kinematics_one(k, q[0])
    R = np.empty((n, N, 3, 3))
    p = np.empty((n, N, 3))
    R_prev: np.ndarray = _EYE3  # (1, 3, 3): broadcasts against the (N, 3, 3) joints
    p_prev = np.zeros((N, 3))
    s = np.sin(q)
    cm = 1.0 - np.cos(q)
    for i, link in enumerate(arm.links):
        if link.revolute:
            # origin rotation times the Rodrigues rotation about the axis
            local = (
                k["rot0"][i]
                + s[:, i, None, None] * k["rotk"][i]
                + cm[:, i, None, None] * k["rotk2"][i]
            )
            offset = k["trans"][i]
        else:
            local = k["rot0"][i][None]
            offset = k["trans"][i] + q[:, i, None] * (k["rot0"][i] @ k["axis"][i])
        if offset.ndim == 1:
            p[i] = p_prev + R_prev @ offset
        else:
            p[i] = p_prev + (R_prev @ offset[:, :, None])[:, :, 0]
        R[i] = R_prev @ local
        R_prev, p_prev = R[i], p[i]
    # world axis (fixed in link i's frame), centroid, and tensor R I R^T
    b = np.einsum("inab,ib->ain", R, k["axis"])
    c = np.einsum("inab,ib->ain", R, k["com"]) + p.transpose(2, 0, 1)
    inertia = (R @ k["inertia"][:, None] @ R.swapaxes(-1, -2)).transpose(2, 3, 0, 1)
    p_tip = np.einsum("nab,b->an", R[-1], k["tip"]) + p[-1].T
    return Kinematics(R=R, p=p.transpose(2, 0, 1), b=b, c=c, inertia=inertia, p_tip=p_tip)


def _forward_kinematics_one(k: dict[str, Any], q: np.ndarray) -> Kinematics:
    """``forward_kinematics`` for one configuration with few numpy calls.

    Every joint's 4x4 transform (origin times joint motion) is built at once; the chain
    is then n - 1 products of 4x4 matrices.
    """
    n = k["n"]
    s = np.sin(q)[:, None, None]
    cm = 1.0 - np.cos(q)[:, None, None]
    A = k["frame0"].copy()  # (n, 4, 4): origin_i at q_i = 0
    A[:, :3, :3] += s * k["rotk"] + cm * k["rotk2"]
    if k["has_prismatic"]:
        A[:, :3, 3] += q[:, None] * k["slide"]
    T = np.empty((n, 4, 4))
    T[0] = A[0]
    for i in range(1, n):
        np.matmul(T[i - 1], A[i], out=T[i])
    R = T[:, :3, :3]
    p = T[:, :3, 3]
    b = R @ k["axis"][:, :, None]  # (n, 3, 1)
    c = R @ k["com"][:, :, None]
    c += p[:, :, None]
    inertia = R @ k["inertia"] @ R.transpose(0, 2, 1)
    p_tip = R[-1] @ k["tip"] + p[-1]
    return Kinematics(
        R=R[:, None],
        p=p.T[:, :, None],
        b=b.transpose(1, 0, 2),
        c=c.transpose(1, 0, 2),
        inertia=inertia.transpose(1, 2, 0)[..., None],
        p_tip=p_tip[:, None],
    )


_SMALL = 4096
"""Arrays up to this size take one numpy call (cumsum, einsum) where long ones take several."""

_LEVI_CIVITA = np.zeros((3, 3, 3))
_LEVI_CIVITA[0, 1, 2] = _LEVI_CIVITA[1, 2, 0] = _LEVI_CIVITA[2, 0, 1] = 1.0
_LEVI_CIVITA[0, 2, 1] = _LEVI_CIVITA[2, 1, 0] = _LEVI_CIVITA[1, 0, 2] = -1.0
_LEVI_CIVITA.flags.writeable = False


def _cross(a: Any, b: Any) -> np.ndarray:
    """Cross product of component-first arrays (3, ...), broadcasting the rest."""
    if a.size <= _SMALL and b.size <= _SMALL:  # one call for short arrays
        return np.einsum("ijk,j...,k...->i...", _LEVI_CIVITA, a, b)
    a0, a1, a2 = a
    b0, b1, b2 = b
    x = a1 * b2
    out = np.empty((3, *x.shape))
    np.subtract(x, a2 * b1, out=out[0])
    np.subtract(a2 * b0, a0 * b2, out=out[1])
    np.subtract(a0 * b1, a1 * b0, out=out[2])
    return out


def _matvec(M: np.ndarray, v: np.ndarray) -> np.ndarray:
    """M v for component-first M (3, 3, ...) and v (3, ...)."""
    if M.size <= _SMALL and v.size <= _SMALL:
        return np.einsum("ij...,j...->i...", M, v)
    return M[:, 0] * v[0] + M[:, 1] * v[1] + M[:, 2] * v[2]


def _prefix(x: np.ndarray, inplace: bool = False) -> np.ndarray:
    """Sums over links 1..i (axis 1): the outward sums of the recursion.

    Written as n - 1 additions of whole link slabs: numpy's cumsum along a middle axis
    runs an inner loop of length n per element, which is slow for big batches.
    """
    if x.size <= _SMALL:  # one call beats n - 1 when the slabs are short
        return np.cumsum(x, axis=1)
    out = x if inplace else x.copy()
    for i in range(1, out.shape[1]):
        out[:, i] += out[:, i - 1]
    return out


def _suffix(x: np.ndarray, inplace: bool = False) -> np.ndarray:
    """Sums over links i..n (axis 1): the inward sums of the recursion."""
    if x.size <= _SMALL:
        return np.cumsum(x[:, ::-1], axis=1)[:, ::-1]
    out = x if inplace else x.copy()
    for i in range(out.shape[1] - 2, -1, -1):
        out[:, i] += out[:, i + 1]
    return out


def _shift_out(x: np.ndarray) -> np.ndarray:
    """x_{i-1} along the link axis (axis 1), zero for the first link."""
    out = np.zeros_like(x)
    out[:, 1:] = x[:, :-1]
    return out


@dataclass(frozen=True)
class Recursion:
    """Everything one batch of Newton-Euler passes computes (shapes (3, n, P, N) or (n, P, N)).

    ``f`` and ``n_joint`` are f_{i-1,i} and N_{i-1,i} (the latter about p_i);
    ``v_dot_com`` is the centroid acceleration measured with the base acceleration
    ``a0`` that was passed (the true acceleration when a0 = 0).
    """

    tau: np.ndarray
    omega: np.ndarray
    omega_dot: np.ndarray
    v_dot_com: np.ndarray
    f: np.ndarray
    n_joint: np.ndarray


def newton_euler(
    arm: SerialArm,
    kin: Kinematics,
    qd: np.ndarray | None,
    qdd: np.ndarray | None,
    a0: np.ndarray | None,
) -> np.ndarray:
    """Newton-Euler passes for every configuration of ``kin``; tau of shape (n, P, N).

    ``qd``, ``qdd`` have shape (n, P, N) (P passes per configuration) or are None for
    zero; ``a0`` is the base acceleration, shape (3, P, N) or broadcastable, or None.
    For a single configuration (N = 1) they may have shape (n, P), ``a0`` (3, P), and
    tau then has shape (n, P): the pass axis is then the innermost one, which is what
    keeps numpy's loops long.
    """
    out: np.ndarray = _recursion(arm, kin, qd, qdd, a0, False)
    return out


def newton_euler_recursion(
    arm: SerialArm,
    kin: Kinematics,
    qd: np.ndarray | None,
    qdd: np.ndarray | None,
    a0: np.ndarray | None,
) -> Recursion:
    """Like ``newton_euler``, returning every quantity of the recursion."""
    out: Recursion = _recursion(arm, kin, qd, qdd, a0, True)
    return out


def _recursion(
    arm: SerialArm,
    kin: Kinematics,
    qd: np.ndarray | None,
    qdd: np.ndarray | None,
    a0: np.ndarray | None,
    full: bool,
) -> Any:
    k = _arm_constants(arm)
    lead = qd if qd is not None else qdd
    ndim = 3 if lead is None else lead.ndim
    per_link = (-1,) + (1,) * (ndim - 1)
    rev, pri = k["rev"].reshape(per_link), k["pri"].reshape(per_link)
    mass = k["mass"].reshape(per_link)
    if ndim == 2:
        # one configuration, passes (n, P): the pass axis is the last (and longest) axis
        b, p, c = kin.b[:, :, :1], kin.p[:, :, :1], kin.c[:, :, :1]  # (3, n, 1)
        I = kin.inertia[:, :, :, :1]  # noqa: E741
    else:
        b = kin.b[:, :, None, :]  # (3, n, 1, N)
        p = kin.p[:, :, None, :]
        c = kin.c[:, :, None, :]
        I = kin.inertia[:, :, :, None, :]  # noqa: E741
    d = c - p
    r = p - _shift_out(p)
    omega: np.ndarray | None
    omega_prev: np.ndarray | None
    omega_dot: np.ndarray | None
    omega_dot_prev: np.ndarray | None
    if qd is not None:
        w_rel = b * (qd * rev)  # b_i qd_i for revolute joints
        omega = _prefix(w_rel)
        omega_prev = omega - w_rel
    else:
        omega = omega_prev = None
    # angular acceleration
    terms = []
    if qdd is not None:
        terms.append(b * (qdd * rev))
    if omega_prev is not None:
        terms.append(_cross(omega_prev, w_rel))
    if terms:
        wd_rel = terms[0] if len(terms) == 1 else terms[0] + terms[1]
        omega_dot = _prefix(wd_rel)
        omega_dot_prev = omega_dot - wd_rel
    else:
        omega_dot = omega_dot_prev = None
    # linear acceleration of each joint point
    acc = []
    if omega_dot_prev is not None:
        acc.append(_cross(omega_dot_prev, r))
    if omega_prev is not None:
        acc.append(_cross(omega_prev, _cross(omega_prev, r)))
    if k["has_prismatic"]:
        if qdd is not None:
            acc.append(b * (qdd * pri))
        if omega_prev is not None:
            acc.append(2.0 * _cross(omega_prev, b * (qd * pri)))
    a_joint: Any = _prefix(sum(acc[1:], acc[0]), inplace=True) if acc else 0.0
    if a0 is not None:
        a_joint = a_joint + a0[:, None]
    v_dot_com = a_joint
    if omega_dot is not None:
        v_dot_com = v_dot_com + _cross(omega_dot, d)
    if omega is not None:
        v_dot_com = v_dot_com + _cross(omega, _cross(omega, d))
    if isinstance(v_dot_com, float):  # no rates, accelerations or gravity: all zero
        shape = (3, *lead.shape) if lead is not None else (3, k["n"], 1, 1)
        v_dot_com = np.zeros(shape)
    # inward: forces and moments (about the world origin) from the tip down
    F = mass * v_dot_com
    moment = _cross(c, F)
    if omega_dot is not None:
        moment = moment + _matvec(I, omega_dot)
    if omega is not None:
        moment = moment + _cross(omega, _matvec(I, omega))
    f = _suffix(F, inplace=True)
    n_origin = _suffix(moment, inplace=True)
    pb = _cross(p, b)
    tau = (b * n_origin).sum(axis=0) * rev + ((pb * rev + b * pri) * f).sum(axis=0)
    if not full:
        return tau
    if omega is None:
        omega = np.zeros_like(F)
    if omega_dot is None:
        omega_dot = np.zeros_like(F)
    n_joint = n_origin - _cross(p, f)
    return Recursion(tau, omega, omega_dot, v_dot_com, f, n_joint)
