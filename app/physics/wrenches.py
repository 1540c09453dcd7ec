"""Free-body quantities of each link by the Newton-Euler recursion (lecture eqs. 1-10).

Kinematics go outward from the fixed base (angular velocities and accelerations,
centroid accelerations, eqs. 9-10), then the coupling forces and moments go inward
from the free tip (eqs. 1 and 3 solved for f_{i-1,i} and N_{i-1,i}). Nothing here
uses the closed form of eqs. (11)-(12), so the joint torques found this way are an
independent check of it: tau_i is the z component of N_{i-1,i} (eq. 6).

All vectors are 3-vectors in the world frame (x right, y up, z out of the screen).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, overload

import numpy as np

from app.physics.params import ArmParams
from app.physics.serial import SerialArm
from app.physics.states import parse_state

__all__ = ["LinkWrench", "chain_link_wrenches", "link_wrenches"]

Vec = tuple[float, float, float]


def _cross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _add(*vs: Vec) -> Vec:
    return (sum(v[0] for v in vs), sum(v[1] for v in vs), sum(v[2] for v in vs))


def _sub(a: Vec, b: Vec) -> Vec:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _scale(s: float, a: Vec) -> Vec:
    return (s * a[0], s * a[1], s * a[2])


def _point_accel(a_origin: Vec, omega: Vec, omega_dot: Vec, r: Vec) -> Vec:
    """Acceleration of a point at r from a point of the same rigid link (eq. 10)."""
    return _add(a_origin, _cross(omega_dot, r), _cross(omega, _cross(omega, r)))


def _vec(a: Vec) -> np.ndarray:
    out = np.array(a, dtype=np.float64)
    out.flags.writeable = False
    return out


@dataclass(frozen=True)
class LinkWrench:
    """The free-body diagram of link ``index`` (1-based); world-frame 3-vectors, SI units.

    - ``p_joint``: joint i (where link i-1 acts); ``p_end``: the link's far end (joint
      i+1, or the tip); ``p_com``: centroid C_i.
    - ``omega``, ``omega_dot``: angular velocity and acceleration of the link (eq. 9).
    - ``v_dot_com``: acceleration of C_i (eq. 10).
    - ``f_in`` = f_{i-1,i} and ``n_in`` = N_{i-1,i}: force and moment on link i from
      link i-1 (or the base), acting at ``p_joint``. ``n_in[2]`` is tau_i (eq. 6).
    - ``f_out`` = -f_{i,i+1} and ``n_out`` = -N_{i,i+1}: from link i+1, acting at
      ``p_end``; zero for the last link.
    - ``weight`` = m_i g (the vector (0, -m_i g, 0)), acting at C_i.
    - ``inertial_force`` = -m_i v_dot_ci and ``inertial_torque`` =
      -I_i omega_dot_i - omega_i x (I_i omega_i) (D'Alembert terms, at C_i).
    - ``axis`` = b_i, the joint axis in the world frame; ``joint_type`` "revolute" or
      "prismatic"; ``tau`` = b_i . n_in (revolute) or b_i . f_in (prismatic), eq. (6).
    - ``gyroscopic_torque`` = -omega_i x (I_i omega_i), the part of ``inertial_torque``
      that vanishes for a planar arm.

    With these, the diagram balances (eqs. 1 and 3): the forces add up to zero and
    so do the moments about C_i.
    """

    index: int
    p_joint: np.ndarray
    p_end: np.ndarray
    p_com: np.ndarray
    omega: np.ndarray
    omega_dot: np.ndarray
    v_dot_com: np.ndarray
    f_in: np.ndarray
    n_in: np.ndarray
    f_out: np.ndarray
    n_out: np.ndarray
    weight: np.ndarray
    inertial_force: np.ndarray
    inertial_torque: np.ndarray
    axis: np.ndarray = field(default_factory=lambda: _vec((0.0, 0.0, 1.0)))
    joint_type: str = "revolute"
    tau: float = float("nan")
    gyroscopic_torque: np.ndarray = field(default_factory=lambda: _vec((0.0, 0.0, 0.0)))

    def __post_init__(self) -> None:
        if math.isnan(self.tau):
            # tau_i = b_i . N_{i-1,i} (revolute) or b_i . f_{i-1,i} (prismatic), eq. (6)
            along = self.f_in if self.joint_type == "prismatic" else self.n_in
            object.__setattr__(self, "tau", float(np.dot(self.axis, along)))

    def force_residual(self) -> np.ndarray:
        """f_in + f_out + weight + inertial_force; zero to round-off (eq. 1)."""
        return self.f_in + self.f_out + self.weight + self.inertial_force

    def moment_residual(self) -> np.ndarray:
        """Moments about C_i of everything on the diagram; zero to round-off (eq. 3)."""
        return (
            self.n_in
            + self.n_out
            + np.cross(self.p_joint - self.p_com, self.f_in)
            + np.cross(self.p_end - self.p_com, self.f_out)
            + self.inertial_torque
        )


def chain_link_wrenches(
    m: Sequence[float],
    l: Sequence[float],  # noqa: E741 (the lecture's letter)
    lc: Sequence[float],
    I: Sequence[float],  # noqa: E741
    g: float,
    q: Sequence[float],
    qd: Sequence[float],
    qdd: Sequence[float],
) -> tuple[LinkWrench, ...]:
    """Newton-Euler recursion for a planar chain of revolute joints about z (unchecked input).

    q_1 is measured from the world x-axis, q_i (i > 1) from link i-1. Gravity (0, -g, 0).
    """
    n = len(m)
    z: Vec = (0.0, 0.0, 1.0)
    g_vec: Vec = (0.0, -g, 0.0)
    # Outward: kinematics of each link (eqs. 9-10).
    p_joint: Vec = (0.0, 0.0, 0.0)
    a_joint: Vec = (0.0, 0.0, 0.0)  # the base does not move
    phi = w = wd = 0.0
    kin = []
    for i in range(n):
        phi += q[i]
        w += qd[i]
        wd += qdd[i]
        e: Vec = (math.cos(phi), math.sin(phi), 0.0)
        r_com = _scale(lc[i], e)  # joint i -> C_i
        r_end = _scale(l[i], e)  # joint i -> joint i+1
        omega = _scale(w, z)
        omega_dot = _scale(wd, z)
        a_com = _point_accel(a_joint, omega, omega_dot, r_com)
        a_end = _point_accel(a_joint, omega, omega_dot, r_end)
        p_com = _add(p_joint, r_com)
        p_end = _add(p_joint, r_end)
        kin.append((p_joint, p_end, p_com, omega, omega_dot, a_com))
        p_joint, a_joint = p_end, a_end
    # Inward: forces and moments from the tip down to the base (eqs. 1 and 3).
    f_next: Vec = (0.0, 0.0, 0.0)  # f_{i,i+1}
    n_next: Vec = (0.0, 0.0, 0.0)  # N_{i,i+1}
    out: list[LinkWrench] = []
    for i in reversed(range(n)):
        pj, pe, pc, omega, omega_dot, a_com = kin[i]
        weight = _scale(m[i], g_vec)
        inertial_force = _scale(-m[i], a_com)
        # Planar link: only I_zz acts, and omega x (I omega) = 0 since omega is along z.
        i_omega = _scale(I[i], omega)
        inertial_torque = _sub(_scale(-I[i], omega_dot), _cross(omega, i_omega))
        # eq. (1): f_{i-1,i} - f_{i,i+1} + m_i g - m_i v_dot_ci = 0
        f_in = _sub(f_next, _add(weight, inertial_force))
        # eq. (3) about C_i: N_{i-1,i} - N_{i,i+1} + (p_j - p_c) x f_{i-1,i}
        #                    - (p_e - p_c) x f_{i,i+1} + inertial torque = 0
        n_in = _sub(
            _add(n_next, _cross(_sub(pe, pc), f_next)),
            _add(_cross(_sub(pj, pc), f_in), inertial_torque),
        )
        out.append(
            LinkWrench(
                index=i + 1,
                p_joint=_vec(pj),
                p_end=_vec(pe),
                p_com=_vec(pc),
                omega=_vec(omega),
                omega_dot=_vec(omega_dot),
                v_dot_com=_vec(a_com),
                f_in=_vec(f_in),
                n_in=_vec(n_in),
                f_out=_vec(_scale(-1.0, f_next)),
                n_out=_vec(_scale(-1.0, n_next)),
                weight=_vec(weight),
                inertial_force=_vec(inertial_force),
                inertial_torque=_vec(inertial_torque),
            )
        )
        f_next, n_next = f_in, n_in
    return tuple(reversed(out))


@overload
def link_wrenches(
    params: ArmParams, q: Any, qd: Any, qdd: Any
) -> tuple[LinkWrench, LinkWrench]: ...


@overload
def link_wrenches(params: SerialArm, q: Any, qd: Any, qdd: Any) -> tuple[LinkWrench, ...]: ...


def link_wrenches(params: Any, q: Any, qd: Any, qdd: Any) -> tuple[LinkWrench, ...]:
    """Free-body diagrams of every link for one state, by the Newton-Euler recursion.

    ``params`` is the 2-link arm's ArmParams (links 1 and 2) or any ``SerialArm`` (n
    links, spatial recursion of ``app.physics.rnea``). ``q``, ``qd``, ``qdd`` have shape
    (n,) (rad or m, per s, per s^2). Raises ValueError naming the argument for a wrong
    shape, a batch, or a non-finite value.
    """
    if isinstance(params, SerialArm):
        from app.physics.split import serial_link_wrenches

        return serial_link_wrenches(params, q, qd, qdd)
    if not isinstance(params, ArmParams):
        raise TypeError(f"params must be an ArmParams or a SerialArm (got {type(params).__name__})")
    states = []
    for name, value in (("q", q), ("qd", qd), ("qdd", qdd)):
        parsed = parse_state(name, value, 2)
        if type(parsed) is not list:
            raise ValueError(
                f"{name} must have shape (2,): link_wrenches takes one state "
                f"(got {np.shape(parsed)})"
            )
        states.append(parsed)
    p = params
    w1, w2 = chain_link_wrenches(
        (p.m1, p.m2), (p.l1, p.l2), (p.lc1, p.lc2), (p.I1, p.I2), p.g, *states
    )
    return w1, w2
