"""Forward dynamics of the 2-DOF arm: fixed-step RK4 and the energy of a state.

The lecture notes that forward dynamics, qdd = H^-1 (tau - C - G), is what a
simulator integrates. The RK4 loop works on plain floats with a generated kernel
(the 2x2 solve written out), so it runs far faster than real time; the five-term
breakdown along the path is computed afterwards in one vectorised call.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.physics import _generated_2dof as _gen
from app.physics.params import ArmParams, check_finite_number
from app.physics.states import parse_state, parse_states
from app.physics.terms import TorqueTerms, kernel_constants, torque_terms

__all__ = ["MAX_STEPS", "SimulationResult", "TorqueFunction", "energy", "simulate"]

TorqueFunction = Callable[[float, tuple[float, float], tuple[float, float]], Sequence[float]]
"""tau = torque(t, q, qd): t in s, q and qd as (joint 1, joint 2) tuples of floats."""

MAX_STEPS = 10_000_000


@dataclass(frozen=True)
class SimulationResult:
    """A simulated motion sampled every dt: arrays are read-only.

    ``t`` (M+1,) in s; ``q``, ``qd``, ``qdd``, ``tau`` (M+1, 2) in rad, rad/s, rad/s^2 and
    N m; ``terms`` is the five-term breakdown of tau along the path (its ``total``
    equals ``tau`` to round-off); ``kinetic`` and ``potential`` (M+1,) in J.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    terms: TorqueTerms
    kinetic: np.ndarray
    potential: np.ndarray

    @property
    def total_energy(self) -> np.ndarray:
        return self.kinetic + self.potential


def _readonly(*arrays: np.ndarray) -> None:
    for a in arrays:
        a.flags.writeable = False


def _step_count(t_end: Any, dt: Any) -> tuple[float, float, int]:
    t_end_f = check_finite_number("t_end", t_end)
    dt_f = check_finite_number("dt", dt)
    if not dt_f > 0.0:
        raise ValueError(f"dt must be > 0 s (got {dt_f!r})")
    if t_end_f < 0.0:
        raise ValueError(f"t_end must be >= 0 s (got {t_end_f!r})")
    ratio = t_end_f / dt_f
    steps = round(ratio)
    if abs(ratio - steps) > 1e-9 * max(1.0, ratio):
        steps = math.ceil(ratio)  # the last sample lands just past t_end
    if steps > MAX_STEPS:
        raise ValueError(f"t_end / dt must be at most {MAX_STEPS} steps (got {steps})")
    return t_end_f, dt_f, steps


def simulate(
    params: ArmParams,
    q0: Any,
    qd0: Any,
    t_end: float,
    dt: float,
    torque: TorqueFunction | None = None,
) -> SimulationResult:
    """Integrate qdd = H^-1 (tau - C - G) with fixed-step classical RK4 from (q0, qd0).

    ``torque(t, q, qd)`` gives the joint torques (N m), or None for zero torque (a free
    double pendulum). Samples are at t = 0, dt, 2 dt, ... up to t_end. Raises ValueError
    for bad input, a singular inertia matrix or a motion that blows up.
    """
    if not isinstance(params, ArmParams):
        raise TypeError(f"params must be an ArmParams (got {type(params).__name__})")
    q_init = parse_state("q0", q0, 2)
    qd_init = parse_state("qd0", qd0, 2)
    for name, value in (("q0", q_init), ("qd0", qd_init)):
        if type(value) is not list:
            raise ValueError(f"{name} must have shape (2,) (got {np.shape(value)})")
    if torque is not None and not callable(torque):
        raise ValueError(f"torque must be a callable (t, q, qd) -> tau or None (got {torque!r})")
    _t_end, h, steps = _step_count(t_end, dt)
    k = kernel_constants(params)["accel_scalar"]
    accel = _gen.accel_scalar
    a1, a2 = q_init
    b1, b2 = qd_init
    n = steps + 1
    # one row per sample: q1 q2 qd1 qd2 qdd1 qdd2 tau1 tau2, converted to an array at the end
    rows: list[list[float]] = [[]] * n
    half = 0.5 * h
    sixth = h / 6.0
    t = 0.0
    try:
        if torque is None:
            # the whole loop runs inside one generated function (no calls per step)
            free = _gen.rk4_free(kernel_constants(params)["rk4_free"], h, steps, a1, a2, b1, b2)
        else:
            for i in range(steps):
                t = i * h
                s1, s2 = torque(t, (a1, a2), (b1, b2))
                c1, c2 = accel(k, a1, a2, b1, b2, s1, s2)
                rows[i] = [a1, a2, b1, b2, c1, c2, s1, s2]
                p1, p2 = a1 + half * b1, a2 + half * b2
                v1, v2 = b1 + half * c1, b2 + half * c2
                s1, s2 = torque(t + half, (p1, p2), (v1, v2))
                d1, d2 = accel(k, p1, p2, v1, v2, s1, s2)
                p1, p2 = a1 + half * v1, a2 + half * v2
                w1, w2 = b1 + half * d1, b2 + half * d2
                s1, s2 = torque(t + half, (p1, p2), (w1, w2))
                e1, e2 = accel(k, p1, p2, w1, w2, s1, s2)
                p1, p2 = a1 + h * w1, a2 + h * w2
                u1, u2 = b1 + h * e1, b2 + h * e2
                s1, s2 = torque(t + h, (p1, p2), (u1, u2))
                f1, f2 = accel(k, p1, p2, u1, u2, s1, s2)
                a1 += sixth * (b1 + 2.0 * (v1 + w1) + u1)
                a2 += sixth * (b2 + 2.0 * (v2 + w2) + u2)
                b1 += sixth * (c1 + 2.0 * (d1 + e1) + f1)
                b2 += sixth * (c2 + 2.0 * (d2 + e2) + f2)
            t = steps * h
            s1, s2 = torque(t, (a1, a2), (b1, b2))
            c1, c2 = accel(k, a1, a2, b1, b2, s1, s2)
            rows[steps] = [a1, a2, b1, b2, c1, c2, s1, s2]
    except ZeroDivisionError:
        raise ValueError(
            f"the inertia matrix H became singular near t = {t:.6g} s "
            "(a massless link: check lc and I)"
        ) from None
    except OverflowError:
        raise ValueError(f"the motion blew up near t = {t:.6g} s (dt too large?)") from None
    except (TypeError, ValueError) as exc:
        if torque is None:
            raise
        raise ValueError(f"torque(t, q, qd) must return two finite numbers ({exc})") from None
    if torque is None:
        data = np.zeros((n, 8))
        data[:, :6] = free
    else:
        data = np.array(rows, dtype=np.float64)
    if not np.all(np.isfinite(data)):
        bad = int(np.argmax(~np.all(np.isfinite(data), axis=1)))
        raise ValueError(f"the motion or the torque became non-finite near t = {bad * h:.6g} s")
    times = np.arange(n) * h
    _readonly(data, times)  # before slicing, so the views are read-only too
    q = data[:, 0:2]
    qd = data[:, 2:4]
    qdd = data[:, 4:6]
    tau = data[:, 6:8]
    terms = torque_terms(params, q, qd, qdd)
    kinetic, potential = energy(params, q, qd)
    return SimulationResult(times, q, qd, qdd, tau, terms, kinetic, potential)


def energy(params: ArmParams, q: Any, qd: Any) -> tuple[Any, Any]:
    """Kinetic and potential energy (J) of one state (floats) or N states (arrays (N,)).

    T = sum 1/2 m_i |v_ci|^2 + 1/2 I_i w_i^2; V = sum m_i g y_ci, zero when both
    centroids are level with joint 1.
    """
    if not isinstance(params, ArmParams):
        raise TypeError(f"params must be an ArmParams (got {type(params).__name__})")
    single, values, _lead = parse_states(2, q=q, qd=qd)
    consts = kernel_constants(params)
    if single:
        (a1, a2), (b1, b2) = values
        T, V = _gen.energy_scalar(consts["energy_scalar"], a1, a2, b1, b2)
        return T, V
    qa, qda = values
    T, V = _gen.energy_array(consts["energy_array"], qa[:, 0], qa[:, 1], qda[:, 0], qda[:, 1])
    T = np.broadcast_to(T, qa.shape[:1]).copy()
    V = np.broadcast_to(V, qa.shape[:1]).copy()
    _readonly(T, V)
    return T, V
