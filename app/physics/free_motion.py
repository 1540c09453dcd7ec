"""Motion of any serial arm under a motor torque law (lecture eq. 13 solved for q̈).

Eq. 13 reads H(q) q̈ + C(q, q̇) + G(q) = τ, so q̈ = H⁻¹ (τ − C − G). With τ = 0 (free
motion) the arm swings under its own weight and its energy T + V stays constant,
which the app shows as a check; with motors, E − E0 = W, the work the motors did
(the integral of τᵀq̇), which the integrator carries along. A joint that reaches a
limit stops there (an end stop that takes the joint's speed away), which takes energy
out; that is counted and reported.

Nothing here imports viser; the numbers come from batched Newton–Euler passes (app.physics.rnea).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from app.physics.rnea import forward_kinematics, newton_euler
from app.physics.serial import SerialArm

__all__ = [
    "Dynamics",
    "FreeState",
    "TorqueLaw",
    "driven_step",
    "dynamics_at",
    "forward_acceleration",
    "free_acceleration",
    "free_step",
    "serial_energy",
]

TorqueLaw = Callable[[float, np.ndarray, np.ndarray], np.ndarray]
"""τ(t, q, q̇): the motors' torques (N·m, or N for a prismatic joint), shape (n,)."""


@dataclass(frozen=True)
class FreeState:
    """One instant of a motion: time (s), q, q̇ (SI, one entry per joint), whether a
    joint hit its end stop during the last step, and the motors' work so far (J)."""

    t: float
    q: tuple[float, ...]
    qd: tuple[float, ...]
    stopped: bool = False
    work: float = 0.0


class Dynamics(NamedTuple):
    """Eq. 13's pieces at one (q, q̇): H (n, n), C + G and G (n,), SI units."""

    H: np.ndarray
    CG: np.ndarray
    G: np.ndarray


_LAST: list[tuple[SerialArm, bytes, Dynamics]] = []


def dynamics_at(arm: SerialArm, q: np.ndarray, qd: np.ndarray) -> Dynamics:
    """H, C + G and G at (q, q̇): n + 2 Newton–Euler passes at this pose, run as one
    batch. The pass with the rates and gravity (the base accelerating at −g) gives
    C + G, the one with gravity alone G, and the one with q̈ = e_j, no rates and no
    gravity column j of H.

    The last answer is kept: a torque law and the forward dynamics of one Runge–Kutta
    stage ask for the same (q, q̇), and the second asks for free.
    """
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    key = q.tobytes() + qd.tobytes()
    last = _LAST[0] if _LAST else None  # one read: another thread may replace it
    if last is not None and last[0] is arm and last[1] == key:
        return last[2]
    n = arm.n
    kin = forward_kinematics(arm, q[None, :])
    rates = np.zeros((n, n + 2))
    rates[:, 0] = qd
    accelerations = np.zeros((n, n + 2))
    accelerations[:, 2:] = np.eye(n)
    base = np.zeros((3, n + 2))
    base[:, 0] = base[:, 1] = -arm.gravity
    passes = newton_euler(arm, kin, rates, accelerations, base)
    out = Dynamics(passes[:, 2:], passes[:, 0], passes[:, 1])
    for array in out:
        array.flags.writeable = False
    _LAST[:] = [(arm, key, out)]
    return out


def forward_acceleration(
    arm: SerialArm, q: np.ndarray, qd: np.ndarray, tau: np.ndarray | None = None
) -> np.ndarray:
    """q̈ = H(q)⁻¹ (τ − C(q, q̇) − G(q)): eq. 13 solved for q̈ (τ = 0 when None)."""
    d = dynamics_at(arm, q, qd)
    rhs = -d.CG if tau is None else np.asarray(tau, dtype=float) - d.CG
    return np.asarray(np.linalg.solve(d.H, rhs))


def free_acceleration(arm: SerialArm, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """q̈ = −H(q)⁻¹ (C(q, q̇) + G(q)): eq. 13 with no motor torque."""
    return forward_acceleration(arm, q, qd)


def serial_energy(arm: SerialArm, q: np.ndarray, qd: np.ndarray) -> tuple[float, float]:
    """(T, V) in J: T = ½ q̇ᵀ H q̇, V = −Σ m_i gᵀ c_i (zero at the world origin)."""
    q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
    H = dynamics_at(arm, q, qd).H  # the frame's forward dynamics asked for it already
    kinetic = 0.5 * float(qd @ H @ qd)
    centroids = forward_kinematics(arm, q[None, :]).c[:, :, 0].T  # (n, 3)
    masses = np.array([link.mass for link in arm.links])
    potential = -float(masses @ (centroids @ arm.gravity))
    return kinetic, potential


def _limits(arm: SerialArm) -> tuple[np.ndarray, np.ndarray]:
    lower = np.array([-np.inf if lo is None else lo for lo, _ in arm.limits])
    upper = np.array([np.inf if hi is None else hi for _, hi in arm.limits])
    return lower, upper


def free_step(arm: SerialArm, state: FreeState, dt: float) -> FreeState:
    """One classical Runge–Kutta step of length ``dt`` (s) with τ = 0, then the end stops."""
    return driven_step(arm, state, dt, None)


def driven_step(arm: SerialArm, state: FreeState, dt: float, law: TorqueLaw | None) -> FreeState:
    """One classical Runge–Kutta step of length ``dt`` (s) under ``law`` (None: τ = 0),
    then the end stops. The motors' work W (dW/dt = τᵀq̇) is integrated with q and q̇."""
    if not dt > 0.0:
        raise ValueError(f"dt must be > 0 s (got {dt!r})")
    q, qd = np.array(state.q), np.array(state.qd)
    t0 = state.t

    def f(t: float, x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        if law is None:
            return v, forward_acceleration(arm, x, v), 0.0
        tau = np.asarray(law(t, x, v), dtype=float)
        if tau.shape != (arm.n,) or not np.all(np.isfinite(tau)):
            raise ValueError(f"the torque law must give {arm.n} finite torques (got {tau!r})")
        return v, forward_acceleration(arm, x, v, tau), float(tau @ v)

    h = 0.5 * dt
    k1 = f(t0, q, qd)
    k2 = f(t0 + h, q + h * k1[0], qd + h * k1[1])
    k3 = f(t0 + h, q + h * k2[0], qd + h * k2[1])
    k4 = f(t0 + dt, q + dt * k3[0], qd + dt * k3[1])
    q = q + dt / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
    qd = qd + dt / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
    work = state.work + dt / 6.0 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
    lower, upper = _limits(arm)
    hit = (q < lower) | (q > upper)
    if hit.any():
        q = np.clip(q, lower, upper)
        qd = np.where(hit, 0.0, qd)
    return FreeState(t0 + dt, tuple(q.tolist()), tuple(qd.tolist()), bool(hit.any()), work)
