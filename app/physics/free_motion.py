"""Free motion of any serial arm: no motor torque, only gravity (lecture eq. 13 solved for q̈).

With τ = 0, eq. 13 reads H(q) q̈ + C(q, q̇) + G(q) = 0, so q̈ = −H⁻¹ (C + G). The arm
swings under its own weight and its energy T + V stays constant, which the app shows
as a check. A joint that reaches a limit stops there (an end stop that takes the
joint's speed away), which takes energy out; that is counted and reported.

Nothing here imports viser; the numbers come from ``term_split`` (eq. 13 for n joints).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.physics.rnea import forward_kinematics, newton_euler
from app.physics.serial import SerialArm
from app.physics.split import term_split

__all__ = ["FreeState", "free_acceleration", "free_step", "serial_energy"]


@dataclass(frozen=True)
class FreeState:
    """One instant of a free motion: time (s), q, q̇ (SI, one entry per joint), and
    whether a joint hit its end stop during the last step."""

    t: float
    q: tuple[float, ...]
    qd: tuple[float, ...]
    stopped: bool = False


def free_acceleration(arm: SerialArm, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """q̈ = −H(q)⁻¹ (C(q, q̇) + G(q)): eq. 13 with no motor torque.

    n + 1 Newton–Euler passes at this pose, run as one batch: the pass with the rates
    and gravity (the base accelerating at −g) gives C + G, and the pass with q̈ = e_j,
    no rates and no gravity gives column j of H.
    """
    n = arm.n
    kin = forward_kinematics(arm, np.asarray(q, dtype=float)[None, :])
    rates = np.zeros((n, n + 1))
    rates[:, 0] = qd
    accelerations = np.zeros((n, n + 1))
    accelerations[:, 1:] = np.eye(n)
    base = np.zeros((3, n + 1))
    base[:, 0] = -arm.gravity
    tau = newton_euler(arm, kin, rates, accelerations, base)
    return np.asarray(np.linalg.solve(tau[:, 1:], -tau[:, 0]))


def serial_energy(arm: SerialArm, q: np.ndarray, qd: np.ndarray) -> tuple[float, float]:
    """(T, V) in J: T = ½ q̇ᵀ H q̇, V = −Σ m_i gᵀ c_i (zero at the world origin)."""
    split = term_split(arm, q, qd, np.zeros(arm.n))
    kinetic = 0.5 * float(qd @ split.H @ qd)
    centroids = forward_kinematics(arm, q[None, :]).c[:, :, 0].T  # (n, 3)
    masses = np.array([link.mass for link in arm.links])
    potential = -float(masses @ (centroids @ arm.gravity))
    return kinetic, potential


def _limits(arm: SerialArm) -> tuple[np.ndarray, np.ndarray]:
    lower = np.array([-np.inf if lo is None else lo for lo, _ in arm.limits])
    upper = np.array([np.inf if hi is None else hi for _, hi in arm.limits])
    return lower, upper


def free_step(arm: SerialArm, state: FreeState, dt: float) -> FreeState:
    """One classical Runge–Kutta step of length ``dt`` (s), then the end stops."""
    if not dt > 0.0:
        raise ValueError(f"dt must be > 0 s (got {dt!r})")
    q, qd = np.array(state.q), np.array(state.qd)

    def f(x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return v, free_acceleration(arm, x, v)

    k1 = f(q, qd)
    k2 = f(q + 0.5 * dt * k1[0], qd + 0.5 * dt * k1[1])
    k3 = f(q + 0.5 * dt * k2[0], qd + 0.5 * dt * k2[1])
    k4 = f(q + dt * k3[0], qd + dt * k3[1])
    q = q + dt / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
    qd = qd + dt / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
    lower, upper = _limits(arm)
    hit = (q < lower) | (q > upper)
    if hit.any():
        q = np.clip(q, lower, upper)
        qd = np.where(hit, 0.0, qd)
    return FreeState(state.t + dt, tuple(q.tolist()), tuple(qd.tolist()), bool(hit.any()))
