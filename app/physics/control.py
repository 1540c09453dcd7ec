"""Torque laws and reference motions for the simulator (pure functions, no state).

Each controller factory returns a ``torque(t, q, qd) -> (tau1, tau2)`` callable for
``simulate``; q and qd arrive as (joint 1, joint 2) tuples of floats. Computed-torque
control uses the model tau = H v + C + G (eqs. 11-13) with the five term groups, and
any group can be dropped from the controller's model to show what it costs.

Reference trajectories give q, qd, qdd at time t: ``at(t)`` is vectorised (t a number
or an array of N times), ``at_scalar(t)`` is the fast path used inside the RK4 loop.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from app.physics import _generated_2dof as _gen
from app.physics.params import ArmParams, check_finite_number, check_non_negative
from app.physics.terms import TERM_NAMES, kernel_constants

__all__ = [
    "Pair",
    "QuinticMove",
    "Reference",
    "Sinusoid",
    "computed_torque",
    "constant_torque",
    "gravity_compensation",
    "gravity_torque",
    "pd_control",
]

Pair = tuple[float, float]
TorqueLaw = Callable[[float, Pair, Pair], Pair]


def _pair(name: str, value: Any, *, non_negative: bool = False, unit: str = "") -> Pair:
    """A number (same for both joints) or a length-2 sequence, checked and as floats."""
    if isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool):
        values = [value, value]
    else:
        try:
            values = list(value)
        except TypeError:
            raise ValueError(
                f"{name} must be a number or a pair of numbers (got {value!r})"
            ) from None
        if len(values) != 2:
            raise ValueError(f"{name} must have 2 entries, one per joint (got {len(values)})")
    out = []
    for i, v in enumerate(values):
        label = f"{name}[{i}]"
        out.append(
            check_non_negative(label, v, unit) if non_negative else check_finite_number(label, v)
        )
    return out[0], out[1]


def _check_params(params: Any) -> ArmParams:
    if not isinstance(params, ArmParams):
        raise TypeError(f"params must be an ArmParams (got {type(params).__name__})")
    return params


def gravity_torque(params: ArmParams, q: Sequence[float]) -> Pair:
    """G(q) for one configuration (eqs. 12e-12f), in N m."""
    k = kernel_constants(_check_params(params))["gravity_scalar"]
    g1, g2 = _gen.gravity_scalar(k, float(q[0]), float(q[1]))
    return g1, g2


def constant_torque(tau: Any) -> TorqueLaw:
    """tau(t, q, qd) = tau, the same pair of joint torques (N m) at all times."""
    t1, t2 = _pair("tau", tau)

    def torque(t: float, q: Pair, qd: Pair) -> Pair:
        return t1, t2

    return torque


def gravity_compensation(params: ArmParams) -> TorqueLaw:
    """tau = G(q): cancels the weights, so an arm at rest stays at rest."""
    k = kernel_constants(_check_params(params))["gravity_scalar"]
    kernel = _gen.gravity_scalar

    def torque(t: float, q: Pair, qd: Pair) -> Pair:
        g1, g2 = kernel(k, q[0], q[1])
        return g1, g2

    return torque


def pd_control(
    params: ArmParams,
    q_target: Any,
    kp: Any = 100.0,
    kd: Any = 20.0,
    gravity_comp: bool = True,
) -> TorqueLaw:
    """tau = kp (q_target - q) - kd qd (+ G(q) when ``gravity_comp``).

    kp in N m/rad, kd in N m s/rad: a number for both joints or a pair.
    """
    p = _check_params(params)
    r1, r2 = _pair("q_target", q_target)
    p1, p2 = _pair("kp", kp, non_negative=True, unit="N m/rad")
    d1, d2 = _pair("kd", kd, non_negative=True, unit="N m s/rad")
    k = kernel_constants(p)["gravity_scalar"]
    kernel = _gen.gravity_scalar
    comp = bool(gravity_comp)

    def torque(t: float, q: Pair, qd: Pair) -> Pair:
        u1 = p1 * (r1 - q[0]) - d1 * qd[0]
        u2 = p2 * (r2 - q[1]) - d2 * qd[1]
        if comp:
            g1, g2 = kernel(k, q[0], q[1])
            u1 += g1
            u2 += g2
        return u1, u2

    return torque


class Reference(Protocol):
    """A reference motion: q, qd, qdd (rad, rad/s, rad/s^2) at time t."""

    def at(self, t: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...

    def at_scalar(self, t: float) -> tuple[Pair, Pair, Pair]: ...


@dataclass(frozen=True)
class Sinusoid:
    """q_i(t) = offset_i + amplitude_i sin(2 pi frequency_i t + phase_i), per joint.

    amplitude in rad, frequency in Hz (>= 0), offset and phase in rad.
    """

    amplitude: Pair
    frequency: Pair
    offset: Pair = (0.0, 0.0)
    phase: Pair = (0.0, 0.0)
    _w: Pair = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", _pair("amplitude", self.amplitude))
        object.__setattr__(
            self, "frequency", _pair("frequency", self.frequency, non_negative=True, unit="Hz")
        )
        object.__setattr__(self, "offset", _pair("offset", self.offset))
        object.__setattr__(self, "phase", _pair("phase", self.phase))
        f1, f2 = self.frequency
        object.__setattr__(self, "_w", (2.0 * math.pi * f1, 2.0 * math.pi * f2))

    def at_scalar(self, t: float) -> tuple[Pair, Pair, Pair]:
        (a1, a2), (w1, w2) = self.amplitude, self._w
        (o1, o2), (f1, f2) = self.offset, self.phase
        x1, x2 = w1 * t + f1, w2 * t + f2
        s1, s2, c1, c2 = math.sin(x1), math.sin(x2), math.cos(x1), math.cos(x2)
        return (
            (o1 + a1 * s1, o2 + a2 * s2),
            (a1 * w1 * c1, a2 * w2 * c2),
            (-a1 * w1 * w1 * s1, -a2 * w2 * w2 * s2),
        )

    def at(self, t: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        tt = _times(t)
        a, w = np.array(self.amplitude), np.array(self._w)
        x = tt[..., None] * w + np.array(self.phase)
        q = np.array(self.offset) + a * np.sin(x)
        return q, a * w * np.cos(x), -a * w * w * np.sin(x)


@dataclass(frozen=True)
class QuinticMove:
    """Point-to-point move from q_start to q_end in ``duration`` s starting at t_start.

    q = q_start + (q_end - q_start) s(u), u = (t - t_start) / duration, with the quintic
    s(u) = 10 u^3 - 15 u^4 + 6 u^5: zero velocity and acceleration at both ends. Before
    the move the arm holds q_start, after it q_end.
    """

    q_start: Pair
    q_end: Pair
    duration: float
    t_start: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "q_start", _pair("q_start", self.q_start))
        object.__setattr__(self, "q_end", _pair("q_end", self.q_end))
        duration = check_finite_number("duration", self.duration)
        if not duration > 0.0:
            raise ValueError(f"duration must be > 0 s (got {duration!r})")
        object.__setattr__(self, "duration", duration)
        object.__setattr__(self, "t_start", check_finite_number("t_start", self.t_start))

    def _profile(self, u: Any, lib: Any) -> tuple[Any, Any, Any]:
        u = lib.minimum(lib.maximum(u, 0.0), 1.0) if lib is np else min(max(u, 0.0), 1.0)
        T = self.duration
        s = u**3 * (10.0 - 15.0 * u + 6.0 * u * u)
        ds = 30.0 * u * u * (1.0 - u) ** 2 / T
        dds = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (T * T)
        return s, ds, dds

    def at_scalar(self, t: float) -> tuple[Pair, Pair, Pair]:
        s, ds, dds = self._profile((t - self.t_start) / self.duration, math)
        (a1, a2), (b1, b2) = self.q_start, self.q_end
        d1, d2 = b1 - a1, b2 - a2
        return (a1 + d1 * s, a2 + d2 * s), (d1 * ds, d2 * ds), (d1 * dds, d2 * dds)

    def at(self, t: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        tt = _times(t)
        s, ds, dds = self._profile((tt - self.t_start) / self.duration, np)
        a, d = np.array(self.q_start), np.array(self.q_end) - np.array(self.q_start)
        return a + d * s[..., None], d * ds[..., None], d * dds[..., None]


def _times(t: Any) -> np.ndarray:
    tt = np.asarray(t, dtype=np.float64)
    if tt.ndim > 1:
        raise ValueError(f"t must be a number or a 1-D array of times (got shape {tt.shape})")
    if not np.all(np.isfinite(tt)):
        raise ValueError("t contains a non-finite value")
    return tt


def computed_torque(
    params: ArmParams,
    reference: Reference,
    kp: Any = 100.0,
    kd: Any = 20.0,
    drop: Iterable[str] = (),
) -> TorqueLaw:
    """Computed-torque tracking: tau = H v + C + G with v = qdd_r + kd (qd_r - qd) + kp (q_r - q).

    The model is split into the five groups of eq. (13), evaluated at (q, qd, v); any
    names in ``drop`` ("inertial", "coupling", "centripetal", "coriolis", "gravity")
    are left out of the controller's model, so the arm no longer tracks exactly.
    """
    p = _check_params(params)
    dropped = set(drop)
    unknown = sorted(dropped - set(TERM_NAMES))
    if unknown:
        raise ValueError(
            f"drop must name term groups from {', '.join(TERM_NAMES)} (got {unknown[0]!r})"
        )
    keep = [i for i, name in enumerate(TERM_NAMES) if name not in dropped]
    p1, p2 = _pair("kp", kp, non_negative=True, unit="1/s^2")
    d1, d2 = _pair("kd", kd, non_negative=True, unit="1/s")
    k = kernel_constants(p)["terms_scalar"]
    kernel = _gen.terms_scalar
    ref = reference.at_scalar

    def torque(t: float, q: Pair, qd: Pair) -> Pair:
        (r1, r2), (rd1, rd2), (rdd1, rdd2) = ref(t)
        v1 = rdd1 + d1 * (rd1 - qd[0]) + p1 * (r1 - q[0])
        v2 = rdd2 + d2 * (rd2 - qd[1]) + p2 * (r2 - q[1])
        out = kernel(k, q[0], q[1], qd[0], qd[1], v1, v2)
        u1 = u2 = 0.0
        for g in keep:
            u1 += out[2 * g]
            u2 += out[2 * g + 1]
        return u1, u2

    return torque
