"""Inverse dynamics of the 2-DOF arm split into the five term groups (lecture eqs. 11-13).

    tau_i = H_ii qdd_i  +  sum_{j!=i} H_ij qdd_j  +  sum_j h_ijj qd_j^2
            inertial       coupling                 centripetal
          + sum_{j!=k} h_ijk qd_j qd_k  +  G_i
            Coriolis                       gravity

with the Christoffel coefficients h_ijk (first kind, symmetric in j, k). For the
2-DOF arm this is eqs. (11)-(12): h = m2 l1 lc2 sin(theta2), and joint 1's
Coriolis torque is -2 h qd1 qd2 (the corrected eq. 19).
"""

from __future__ import annotations

import math
import struct
from typing import Any, NamedTuple

import numpy as np

from app.physics import _generated_2dof as _gen
from app.physics.params import ArmParams
from app.physics.states import parse_states

__all__ = ["TERM_NAMES", "TorqueTerms", "kernel_constants", "torque_terms"]

TERM_NAMES: tuple[str, ...] = ("inertial", "coupling", "centripetal", "coriolis", "gravity")
"""The five groups in display order; they add up to ``total``."""


class TorqueTerms(NamedTuple):
    """Joint torques split by physical origin, tau = H qdd + C + G (eqs. 11-13).

    Every array is read-only. For a single state the vectors have shape (n,) and H
    has shape (n, n); for a batch of N states they gain a leading axis N.

    - ``inertial``:    H_ii qdd_i
    - ``coupling``:    sum over j != i of H_ij qdd_j
    - ``centripetal``: sum over j of h_ijj qd_j^2
    - ``coriolis``:    sum over j != k of h_ijk qd_j qd_k
    - ``gravity``:     G_i
    - ``total``:       the sum of the five, tau_i (N m)
    - ``H``: inertia matrix; ``C``: velocity-product vector (centripetal + Coriolis);
      ``G``: gravity vector (equal to ``gravity``).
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

    def groups(self) -> dict[str, np.ndarray]:
        """The five groups as a dict, in display order (see TERM_NAMES)."""
        return {name: getattr(self, name) for name in TERM_NAMES}


def _check_params(params: Any) -> ArmParams:
    if not isinstance(params, ArmParams):
        raise TypeError(f"params must be an ArmParams (got {type(params).__name__})")
    return params


def kernel_constants(p: ArmParams) -> dict[str, tuple[float, ...]]:
    """The generated kernels' parameter-only constants, computed once per ArmParams."""
    k = p.__dict__.get("_kernel_constants")
    if k is None:
        k = _gen.prepare(*p.as_tuple())
        object.__setattr__(p, "_kernel_constants", k)
    return k


_terms_scalar = _gen.terms_scalar
_frombuffer = np.frombuffer
_pack18 = struct.Struct("18d").pack
_new_tuple = tuple.__new__


def _single(p: ArmParams, q: list[float], qd: list[float], qdd: list[float]) -> TorqueTerms:
    """One state on plain floats: one small buffer, read-only views into it."""
    k = p.__dict__.get("_kernel_constants") or kernel_constants(p)
    (i1, i2, k1, k2, e1, e2, o1, o2, g1, g2, h11, h12, h21, h22) = _terms_scalar(
        k["terms_scalar"], q[0], q[1], qd[0], qd[1], qdd[0], qdd[1]
    )
    # Packing into bytes and viewing them is the cheapest way to an array here, and the
    # buffer is immutable, so every view below is read-only.
    buf = _frombuffer(
        _pack18(
            i1, i2, k1, k2, e1, e2, o1, o2, g1, g2,
            i1 + k1 + e1 + o1 + g1, i2 + k2 + e2 + o2 + g2,
            h11, h12, h21, h22, e1 + o1, e2 + o2,
        )
    )  # fmt: skip
    gravity = buf[8:10]
    # tuple.__new__ skips the NamedTuple's Python-level constructor (same object)
    return _new_tuple(
        TorqueTerms,
        (
            buf[0:2], buf[2:4], buf[4:6], buf[6:8], gravity, buf[10:12],
            buf[12:16].reshape(2, 2), buf[16:18], gravity,
        ),
    )  # fmt: skip


def _batch(p: ArmParams, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> TorqueTerms:
    """N states at once: the same generated kernel evaluated on columns, no loop over N."""
    out = _gen.terms_array(
        kernel_constants(p)["terms_array"],
        q[:, 0],
        q[:, 1],
        qd[:, 0],
        qd[:, 1],
        qdd[:, 0],
        qdd[:, 1],
    )
    lead = q.shape[:-1]
    vectors = np.empty((6, *lead, 2))
    for k in range(5):  # five groups, two joints each
        vectors[k, ..., 0] = out[2 * k]
        vectors[k, ..., 1] = out[2 * k + 1]
    vectors[5] = vectors[:5].sum(axis=0)
    H = np.empty((*lead, 2, 2))
    H[..., 0, 0] = out[10]
    H[..., 0, 1] = out[11]
    H[..., 1, 0] = out[12]
    H[..., 1, 1] = out[13]
    C = vectors[2] + vectors[3]
    for a in (vectors, H, C):
        a.flags.writeable = False
    inertial, coupling, centripetal, coriolis, gravity, total = vectors
    return TorqueTerms(inertial, coupling, centripetal, coriolis, gravity, total, H, C, gravity)


_NDARRAY = np.ndarray
_FLOAT64 = np.dtype(np.float64)
_PAIR = (2,)
_isfinite = math.isfinite


def _as_pair(x: Any) -> list[float] | None:
    """A (2,) float64 array or a 2-list/tuple of floats as a list; None for anything else."""
    tx = type(x)
    if tx is _NDARRAY:
        if x.shape == _PAIR and x.dtype == _FLOAT64:
            return x.tolist()
        return None
    if (tx is list or tx is tuple) and len(x) == 2:
        a, b = x
        if type(a) is float and type(b) is float:
            return [a, b]
    return None


def torque_terms(params: ArmParams, q: Any, qd: Any, qdd: Any) -> TorqueTerms:
    """Inverse dynamics tau = H(q) qdd + C(q, qd) + G(q) of the 2-DOF arm, in five groups.

    ``q``, ``qd``, ``qdd`` (rad, rad/s, rad/s^2) have shape (2,) or (N, 2); a (2,)
    argument is broadcast against (N, 2) ones. Raises ValueError naming the argument
    for a wrong shape or a non-finite value. Lecture eqs. (11)-(12), split as in (13).
    """
    if type(params) is not ArmParams:
        _check_params(params)
    # Fast path for one state: plain floats, one finiteness check on their sum (a NaN
    # or an infinity anywhere makes the sum non-finite; the slow path then names it).
    a = _as_pair(q)
    if a is not None:
        b = _as_pair(qd)
        if b is not None:
            c = _as_pair(qdd)
            if c is not None and _isfinite(a[0] + a[1] + b[0] + b[1] + c[0] + c[1]):
                return _single(params, a, b, c)
    single, values, _lead = parse_states(2, q=q, qd=qd, qdd=qdd)
    if single:
        return _single(params, *values)
    return _batch(params, *values)
