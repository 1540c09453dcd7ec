"""``SimSettings``: what the Simulate tab set (mode, torques, gains, reference, step), the
torque law and reference it gives, and the motors' work along a run."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.physics import TERM_NAMES, ArmParams
from app.physics.control import (
    QuinticMove,
    Reference,
    Sinusoid,
    computed_torque,
    constant_torque,
    gravity_compensation,
    pd_control,
)
from app.simulation.inputs import _FIELD_OF, validate_choice
from app.simulation.table import _DEG, MODES, REFERENCE_KINDS, Pair, TorqueFunction

# --------------------------------------------------------------------------- settings


def _pair(name: str, value: Any) -> Pair:
    try:
        a, b = value
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair of numbers (got {value!r})") from None
    out = (float(a), float(b))
    if not all(math.isfinite(v) for v in out):
        raise ValueError(f"{name} must be finite (got {value!r})")
    return out


@dataclass(frozen=True)
class SimSettings:
    """What the Simulate tab sets, in SI (rad, s, N·m); immutable.

    ``mode`` is one of MODES; ``drop`` names the term groups left out of the
    computed-torque model; ``reference`` picks the q_r(t) of the computed-torque and
    trajectory modes; ``dt`` is the integration step and ``speed`` the playback rate.
    """

    mode: str = "zero"
    tau: Pair = (10.0, 1.0)
    q_target: Pair = (60.0 * _DEG, -30.0 * _DEG)
    pd_kp: float = 20.0
    pd_kd: float = 4.0
    pd_gravity: bool = True
    ct_kp: float = 100.0
    ct_kd: float = 20.0
    drop: frozenset[str] = frozenset()
    reference: str = "sinusoid"
    amplitude: Pair = (45.0 * _DEG, 60.0 * _DEG)
    frequency: Pair = (0.5, 0.8)
    offset: Pair = (30.0 * _DEG, 45.0 * _DEG)
    q_start: Pair = (-45.0 * _DEG, 60.0 * _DEG)
    q_end: Pair = (75.0 * _DEG, -45.0 * _DEG)
    duration: float = 1.5
    t_start: float = 0.5
    dt: float = 1e-3
    speed: float = 1.0

    def __post_init__(self) -> None:
        validate_choice("mode", self.mode, MODES)
        validate_choice("reference", self.reference, REFERENCE_KINDS)
        object.__setattr__(self, "drop", frozenset(self.drop))
        unknown = sorted(self.drop - set(TERM_NAMES))
        if unknown:
            raise ValueError(f"drop: unknown term {unknown[0]!r} (known: {TERM_NAMES})")
        for name in ("tau", "q_target", "amplitude", "frequency", "offset", "q_start", "q_end"):
            object.__setattr__(self, name, _pair(name, getattr(self, name)))
        for name in ("pd_kp", "pd_kd", "ct_kp", "ct_kd", "duration", "t_start", "dt", "speed"):
            value = float(getattr(self, name))
            if not math.isfinite(value):
                raise ValueError(f"{name} must be finite (got {value!r})")
            object.__setattr__(self, name, value)
        if not self.dt > 0.0:
            raise ValueError(f"dt must be > 0 s (got {self.dt!r})")
        if not self.duration > 0.0:
            raise ValueError(f"duration must be > 0 s (got {self.duration!r})")
        object.__setattr__(self, "pd_gravity", bool(self.pd_gravity))

    def replace(self, **changes: Any) -> SimSettings:
        """A copy with fields replaced (checked again)."""
        return dataclasses.replace(self, **changes)

    def value(self, key: str) -> float:
        """The SI value behind a numeric input, e.g. ``value("target1")`` in rad."""
        name, index = _FIELD_OF[key]
        current = getattr(self, name)
        return float(current if index is None else current[index])

    def with_value(self, key: str, value_si: float) -> SimSettings:
        """A copy with one numeric input set (SI)."""
        name, index = _FIELD_OF[key]
        if index is None:
            return self.replace(**{name: float(value_si)})
        pair = list(getattr(self, name))
        pair[index] = float(value_si)
        return self.replace(**{name: (pair[0], pair[1])})

    def with_drop(self, term: str, dropped: bool) -> SimSettings:
        """A copy with one term left out of (or put back into) the computed-torque model."""
        terms = set(self.drop)
        (terms.add if dropped else terms.discard)(term)
        return self.replace(drop=frozenset(terms))


def reference_of(settings: SimSettings) -> Reference:
    """The reference q_r(t) the settings describe (sinusoids or a quintic move)."""
    if settings.reference == "sinusoid":
        return Sinusoid(
            amplitude=settings.amplitude, frequency=settings.frequency, offset=settings.offset
        )
    return QuinticMove(
        q_start=settings.q_start,
        q_end=settings.q_end,
        duration=settings.duration,
        t_start=settings.t_start,
    )


def torque_law(params: ArmParams, settings: SimSettings) -> TorqueFunction | None:
    """The controller of ``settings.mode``, or None for zero torque and the trajectory mode.

    zero: None; constant: tau; gravity: G(q); pd: Kp (q* - q) - Kd qd (+ G(q));
    computed: H v + C + G without the groups in ``settings.drop``.
    """
    mode = settings.mode
    if mode in ("zero", "trajectory"):
        return None
    if mode == "constant":
        return constant_torque(settings.tau)
    if mode == "gravity":
        return gravity_compensation(params)
    if mode == "pd":
        return pd_control(
            params, settings.q_target, settings.pd_kp, settings.pd_kd, settings.pd_gravity
        )
    return computed_torque(
        params, reference_of(settings), settings.ct_kp, settings.ct_kd, drop=settings.drop
    )


def cumulative_work(power: np.ndarray, dt: float, start: float = 0.0) -> np.ndarray:
    """start + the integral of ``power`` (samples every dt) from the first sample to each.

    Each interval uses the cubic through four neighbouring samples (exact for cubics,
    fourth order overall): h/24 (-f_k-1 + 13 f_k + 13 f_k+1 - f_k+2) inside, and the
    one-sided h/24 (9 f_0 + 19 f_1 - 5 f_2 + f_3) and its mirror image at the two ends,
    so a chunk needs no samples from its neighbours. Fewer than four samples: the
    three-point rule, or the trapezoid for two.
    """
    f = np.asarray(power, dtype=np.float64)
    n = len(f) - 1
    out = np.empty(max(n + 1, 0))
    if n < 0:
        return out
    out[0] = start
    if n == 0:
        return out
    pieces = np.empty(n)
    if n == 1:
        pieces[0] = 0.5 * dt * (f[0] + f[1])
    elif n == 2:
        pieces[0] = dt / 12.0 * (5.0 * f[0] + 8.0 * f[1] - f[2])
        pieces[1] = dt / 12.0 * (-f[0] + 8.0 * f[1] + 5.0 * f[2])
    else:
        h = dt / 24.0
        pieces[0] = h * (9.0 * f[0] + 19.0 * f[1] - 5.0 * f[2] + f[3])
        pieces[1 : n - 1] = h * (-f[: n - 2] + 13.0 * f[1 : n - 1] + 13.0 * f[2:n] - f[3:])
        pieces[n - 1] = h * (f[n - 3] - 5.0 * f[n - 2] + 19.0 * f[n - 1] + 9.0 * f[n])
    out[1:] = start + np.cumsum(pieces)
    return out
