"""Playback of a simulated or planned motion for one browser: pure logic, no viser, no threads.

Forward dynamics (what a simulator integrates) gives the motion from the torques,
qdd = H^-1 (tau - C - G); inverse dynamics (eqs. 11-13) gives the torques from a
chosen motion. The player covers both:

- simulation modes ``zero``, ``constant``, ``gravity``, ``pd`` and ``computed`` run
  ``app.physics.simulate`` (fixed-step RK4) under a torque law from
  ``app.physics.control``;
- the ``trajectory`` mode evaluates a reference q(t) and its torques (inverse dynamics,
  vectorised ``torque_terms``).

The motion is computed ahead in chunks of ``CHUNK_S`` seconds and kept as one table
of samples every dt (columns in ``COLUMNS``): q, qd, qdd, tau, the five terms of tau,
the energies, the motors' work and, when there is a reference, the reference angles
and the tracking error. A chunk is requested with ``request()`` (cheap, under the
caller's lock), computed with ``ChunkRequest.compute()`` (pure, may run outside any
lock) and added with ``accept()``. ``advance(seconds)`` moves the playhead.

Energy bookkeeping: E = T + V (``app.physics.energy``), W = the work of the motors,
the integral of tau . qd over time (a fourth-order rule on the samples).
Energy balance says E - E0 = W, so the shown drift

    drift = (E - E0 - W) / max(|E0|, T_max)

(T_max: the largest kinetic energy so far) measures the integrator's error only. In
the free swing W = 0 and it is the relative change of the total energy.

Degrees exist only at the GUI edge: ``SimInput.to_si`` converts display values.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from app.physics import TERM_NAMES, ArmParams, energy, simulate, torque_terms
from app.physics.control import (
    QuinticMove,
    Reference,
    Sinusoid,
    computed_torque,
    constant_torque,
    gravity_compensation,
    pd_control,
)

__all__ = [
    "CHUNK_S",
    "COLUMNS",
    "CSV_COLUMNS",
    "DT_CHOICES_MS",
    "ENERGY_SERIES",
    "LOOKAHEAD_S",
    "MAX_TIME_S",
    "MODES",
    "MODE_FORMULAS",
    "MODE_TITLES",
    "PAGE_S",
    "PLOT_POINTS",
    "QD_LIMIT",
    "RECORD_S",
    "REFERENCE_KINDS",
    "REFERENCE_MODES",
    "REFERENCE_TITLES",
    "SIM_INPUTS",
    "ChunkRequest",
    "Plan",
    "Sample",
    "SimInput",
    "SimPlayer",
    "SimSettings",
    "cumulative_work",
    "phase_series",
    "reference_of",
    "sim_input",
    "torque_law",
    "validate_choice",
    "validate_dt_ms",
    "validate_flag",
    "validate_input",
    "wrap_angle",
]

Pair = tuple[float, float]
TorqueFunction = Callable[[float, Pair, Pair], Sequence[float]]

MODES: tuple[str, ...] = ("zero", "constant", "gravity", "pd", "computed", "trajectory")
MODE_TITLES: dict[str, str] = {
    "zero": "Free swing (τ = 0)",
    "constant": "Constant torque τ",
    "gravity": "Gravity compensation (τ = G)",
    "pd": "PD control to a target",
    "computed": "Computed torque: track q_r(t)",
    "trajectory": "Trajectory: inverse dynamics",
}
"""Dropdown text of each mode."""

MODE_FORMULAS: dict[str, str] = {
    "zero": "τ = 0: nothing drives the joints; a free double pendulum.",
    "constant": "τ = (τ1, τ2), the same torques at every instant.",
    "gravity": "τ = G(q): the motors carry the weights (eqs. 12e, 12f).",
    "pd": "τ = Kp (θ* − θ) − Kd θ̇ (+ G(q) if ticked).",
    "computed": (
        "τ = H(q) v + C(q, q̇) + G(q) with v = q̈_r + Kd (q̇_r − q̇) + Kp (q_r − q); "
        "a ticked term is left out of the model."
    ),
    "trajectory": "q(t) is chosen; τ(t) = H q̈ + C + G follows from it (eqs. 11-13).",
}
"""One line per mode: the torque law in words and symbols."""

REFERENCE_MODES: frozenset[str] = frozenset({"computed", "trajectory"})
"""Modes that follow a reference q_r(t)."""

REFERENCE_KINDS: tuple[str, ...] = ("sinusoid", "quintic")
REFERENCE_TITLES: dict[str, str] = {
    "sinusoid": "Sinusoids",
    "quintic": "Quintic point-to-point move",
}

DT_CHOICES_MS: tuple[str, ...] = ("0.5", "1", "2", "5", "10", "20")
"""Integration steps offered (ms); 1 ms is the default."""

PAGE_S = 5.0
"""Length of one page of the time plots (s); the plots flip to the next page at its end."""
CHUNK_S = 0.25
"""Simulated time computed per chunk (s)."""
LOOKAHEAD_S = 1.0
"""The player keeps at least this much motion computed ahead of the playhead (s)."""
MAX_TIME_S = 600.0
"""Playback stops at this time (s)."""
QD_LIMIT = 100.0
"""Playback stops when a joint turns faster than this (rad/s): a constant torque, for
one, adds energy on every turn, and RK4 at dt = 1 ms loses accuracy far above this."""
PLOT_POINTS = 240
"""At most this many samples per page and series are sent to a plot."""
RECORD_S = 0.01
"""The run's record (``history``, the CSV download) keeps one sample every RECORD_S
of simulated time (s), or every step when dt is longer: at most MAX_TIME_S / RECORD_S
rows of COLUMNS floats, 12.5 MB for a whole 600 s run."""
CSV_COLUMNS: tuple[tuple[str, str], ...] = (
    ("t", "t (s)"),
    ("q1", "theta1 (rad)"),
    ("q2", "theta2 (rad)"),
    ("qd1", "theta1_dot (rad/s)"),
    ("qd2", "theta2_dot (rad/s)"),
    ("qdd1", "theta1_ddot (rad/s^2)"),
    ("qdd2", "theta2_ddot (rad/s^2)"),
    *(
        (f"{name}{j}", f"tau{j}_{name} (N*m)")
        for j in (1, 2)
        for name in ("inertial", "coupling", "centripetal", "coriolis", "gravity")
    ),
    ("tau1", "tau1 (N*m)"),
    ("tau2", "tau2 (N*m)"),
)
"""(column, CSV header) of the download, units in the header; q is unwrapped (rad)."""

_DEG = math.pi / 180.0

ENERGY_SERIES: tuple[str, ...] = ("T", "V", "E", "W")
"""The energy plot's series after t: kinetic, potential, total E = T + V, motor work (J)."""

COLUMNS: tuple[str, ...] = (
    "t",
    "q1",
    "q2",
    "qd1",
    "qd2",
    "qdd1",
    "qdd2",
    "tau1",
    "tau2",
    *(f"{name}{j}" for name in TERM_NAMES for j in (1, 2)),
    "T",
    "V",
    "W",
    "Tmax",
    "qr1",
    "qr2",
    "emax",
)
"""The columns of the sample table (SI: s, rad, rad/s, rad/s², N·m, J)."""
_C = {name: i for i, name in enumerate(COLUMNS)}


def wrap_angle(angle: float) -> float:
    """``angle`` (rad) moved by whole turns into [-pi, pi); the dynamics are 2 pi periodic."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


# --------------------------------------------------------------------------- inputs


@dataclass(frozen=True)
class SimInput:
    """One numeric input of the Simulate tab: its range in display units and the unit.

    ``to_si`` multiplies a display value into SI (degrees to radians for angles).
    """

    key: str
    name: str
    unit: str
    minimum: float
    maximum: float
    step: float
    to_si: float = 1.0
    hint: str = ""

    @property
    def label(self) -> str:
        """The widget's label, name first and then the unit, e.g. ``τ1 (N·m)``."""
        return f"{self.name} ({self.unit})"

    def display(self, value_si: float) -> float:
        """An SI value in display units."""
        return value_si / self.to_si


SIM_INPUTS: tuple[SimInput, ...] = (
    SimInput("tau1", "τ1", "N·m", -50.0, 50.0, 0.5, hint="torque of motor 1 on link 1"),
    SimInput("tau2", "τ2", "N·m", -50.0, 50.0, 0.5, hint="torque of motor 2 on link 2"),
    SimInput("target1", "target θ1", "deg", -180.0, 180.0, 1.0, _DEG, "θ1 the PD law drives to"),
    SimInput("target2", "target θ2", "deg", -180.0, 180.0, 1.0, _DEG, "θ2 the PD law drives to"),
    SimInput("pd_kp", "Kp", "N·m/rad", 0.0, 500.0, 1.0, hint="stiffness of the PD law"),
    SimInput("pd_kd", "Kd", "N·m·s/rad", 0.0, 100.0, 0.5, hint="damping of the PD law"),
    SimInput("ct_kp", "Kp", "1/s²", 0.0, 1000.0, 1.0, hint="error feedback on q_r − q"),
    SimInput("ct_kd", "Kd", "1/s", 0.0, 100.0, 0.5, hint="error feedback on q̇_r − q̇"),
    SimInput("amp1", "amplitude θ1", "deg", 0.0, 180.0, 1.0, _DEG),
    SimInput("amp2", "amplitude θ2", "deg", 0.0, 180.0, 1.0, _DEG),
    SimInput("freq1", "frequency θ1", "Hz", 0.0, 3.0, 0.05),
    SimInput("freq2", "frequency θ2", "Hz", 0.0, 3.0, 0.05),
    SimInput("offset1", "offset θ1", "deg", -180.0, 180.0, 1.0, _DEG),
    SimInput("offset2", "offset θ2", "deg", -180.0, 180.0, 1.0, _DEG),
    SimInput("start1", "start θ1", "deg", -180.0, 180.0, 1.0, _DEG),
    SimInput("start2", "start θ2", "deg", -180.0, 180.0, 1.0, _DEG),
    SimInput("end1", "end θ1", "deg", -180.0, 180.0, 1.0, _DEG),
    SimInput("end2", "end θ2", "deg", -180.0, 180.0, 1.0, _DEG),
    SimInput("duration", "move duration", "s", 0.1, 10.0, 0.05),
    SimInput("t_start", "move starts at", "s", 0.0, 10.0, 0.05),
    SimInput("speed", "speed", "× real time", 0.1, 2.0, 0.1),
)
"""Every numeric input, in GUI order."""

_INPUTS = {spec.key: spec for spec in SIM_INPUTS}

# key -> (SimSettings field, index in a pair or None)
_FIELD_OF: dict[str, tuple[str, int | None]] = {
    "tau1": ("tau", 0),
    "tau2": ("tau", 1),
    "target1": ("q_target", 0),
    "target2": ("q_target", 1),
    "pd_kp": ("pd_kp", None),
    "pd_kd": ("pd_kd", None),
    "ct_kp": ("ct_kp", None),
    "ct_kd": ("ct_kd", None),
    "amp1": ("amplitude", 0),
    "amp2": ("amplitude", 1),
    "freq1": ("frequency", 0),
    "freq2": ("frequency", 1),
    "offset1": ("offset", 0),
    "offset2": ("offset", 1),
    "start1": ("q_start", 0),
    "start2": ("q_start", 1),
    "end1": ("q_end", 0),
    "end2": ("q_end", 1),
    "duration": ("duration", None),
    "t_start": ("t_start", None),
    "speed": ("speed", None),
}


def sim_input(key: str) -> SimInput:
    """The SimInput for ``key`` ("tau1", "pd_kp", ...)."""
    return _INPUTS[key]


def _show(value: Any) -> str:
    try:
        return repr(float(value))
    except (TypeError, ValueError, OverflowError):
        return repr(value)


def validate_input(key: str, value: Any) -> float:
    """Check a display value from the browser; return it in SI.

    Raises ValueError whose message begins with the input's name (e.g. ``τ1``) for a
    non-number, NaN, inf or a value outside the input's range.
    """
    spec = _INPUTS[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{spec.name} must be a number (got {value!r})")
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"{spec.name} must be a finite number (got {_show(value)})")
    if not spec.minimum <= x <= spec.maximum:
        raise ValueError(
            f"{spec.name} must be between {spec.minimum:g} and {spec.maximum:g} {spec.unit} "
            f"(got {_show(value)})"
        )
    return x * spec.to_si


def validate_choice(name: str, value: Any, choices: Sequence[str]) -> str:
    """``value`` if it is one of ``choices``, else ValueError naming ``name``."""
    if not isinstance(value, str) or value not in choices:
        shown = ", ".join(repr(c) for c in choices)
        raise ValueError(f"{name} must be one of {shown} (got {value!r})")
    return value


def validate_flag(name: str, value: Any) -> bool:
    """``value`` if it is a bool, else ValueError naming ``name``."""
    if not isinstance(value, bool):
        raise ValueError(f"{name} must be on or off (got {value!r})")
    return value


def validate_dt_ms(value: Any) -> float:
    """The integration step from its dropdown text (ms); returned in s."""
    return float(validate_choice("dt", value, DT_CHOICES_MS)) * 1e-3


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


# --------------------------------------------------------------------------- chunks


def phase_series(rows: np.ndarray, now: np.ndarray | None) -> tuple[np.ndarray, ...]:
    """Phase-plane data of sample ``rows`` (columns ``COLUMNS``) for one uPlot chart:
    (x, y1, y2, y_now), where x is a joint angle in degrees wrapped into [-180, 180)
    (as the sliders show it) and y1, y2, y_now the joint rates in rad/s.

    uPlot shares one x array between its series and wants it ascending, so every state
    is one point: joint 1's (θ1, θ̇1) in y1, joint 2's (θ2, θ̇2) in y2, the two states of
    ``now`` in y_now, NaN in the other series; then all points are sorted by x. The
    chart draws them as dots, which trace the motion's path in the plane.
    """
    q1 = _wrapped_degrees(rows[:, _C["q1"]])
    q2 = _wrapped_degrees(rows[:, _C["q2"]])
    n = len(rows)
    blank = np.full(n, np.nan)
    xs = [q1, q2]
    y1 = [rows[:, _C["qd1"]], blank]
    y2 = [blank, rows[:, _C["qd2"]]]
    y_now = [blank, blank]
    if now is not None:
        xs.append(_wrapped_degrees(np.array([now[_C["q1"]], now[_C["q2"]]])))
        y1.append(np.full(2, np.nan))
        y2.append(np.full(2, np.nan))
        y_now.append(np.array([now[_C["qd1"]], now[_C["qd2"]]]))
    x = np.concatenate(xs)
    order = np.argsort(x, kind="stable")
    return (
        x[order],
        np.concatenate(y1)[order],
        np.concatenate(y2)[order],
        np.concatenate(y_now)[order],
    )


def _wrapped_degrees(angles: np.ndarray) -> np.ndarray:
    """``wrap_angle`` of each angle (rad), in degrees."""
    return np.degrees((angles + math.pi) % (2.0 * math.pi) - math.pi)


def _shifted(law: TorqueFunction, t0: float) -> TorqueFunction:
    """``law`` seen from a chunk that starts at t0: simulate() counts time from 0."""

    def torque(t: float, q: Pair, qd: Pair) -> Sequence[float]:
        return law(t0 + t, q, qd)

    return torque


@dataclass(frozen=True)
class Plan:
    """Everything a chunk depends on: parameters, settings and the laws built from them."""

    params: ArmParams
    settings: SimSettings
    law: TorqueFunction | None
    reference: Reference | None

    @classmethod
    def of(cls, params: ArmParams, settings: SimSettings) -> Plan:
        reference = reference_of(settings) if settings.mode in REFERENCE_MODES else None
        return cls(params, settings, torque_law(params, settings), reference)

    def rows(
        self,
        i0: int,
        q: Pair,
        qd: Pair,
        steps: int,
        work: float = 0.0,
        t_max: float = 0.0,
        e_max: float = 0.0,
    ) -> np.ndarray:
        """Samples i0 ... i0 + steps (a table with COLUMNS) from (q, qd) at t = i0 dt.

        ``work``, ``t_max`` and ``e_max`` carry the running W, T_max and max |q_r - q|
        of the samples before. In the trajectory mode (q, qd) is ignored: the motion is
        the reference.
        """
        dt = self.settings.dt
        n = steps + 1
        times = (i0 + np.arange(n)) * dt
        out = np.empty((n, len(COLUMNS)))
        out[:, _C["t"]] = times
        if self.settings.mode == "trajectory":
            assert self.reference is not None
            q_a, qd_a, qdd_a = self.reference.at(times)
            terms = torque_terms(self.params, q_a, qd_a, qdd_a)
            tau = terms.total
            kinetic, potential = energy(self.params, q_a, qd_a)
        else:
            law = None if self.law is None else _shifted(self.law, i0 * dt)
            result = simulate(self.params, q, qd, steps * dt, dt, law)
            q_a, qd_a, qdd_a, tau, terms = (
                result.q,
                result.qd,
                result.qdd,
                result.tau,
                result.terms,
            )
            kinetic, potential = result.kinetic, result.potential
        out[:, 1:3] = q_a
        out[:, 3:5] = qd_a
        out[:, 5:7] = qdd_a
        out[:, 7:9] = tau
        for k, name in enumerate(TERM_NAMES):
            out[:, 9 + 2 * k : 11 + 2 * k] = getattr(terms, name)
        out[:, _C["T"]] = kinetic
        out[:, _C["V"]] = potential
        power = tau[:, 0] * qd_a[:, 0] + tau[:, 1] * qd_a[:, 1]
        out[:, _C["W"]] = cumulative_work(power, dt, work)
        out[:, _C["Tmax"]] = np.maximum(t_max, np.maximum.accumulate(kinetic))
        if self.reference is not None:
            q_ref = self.reference.at(times)[0]
            out[:, _C["qr1"] : _C["qr2"] + 1] = q_ref
            error = np.abs(q_ref - q_a).max(axis=1)
            out[:, _C["emax"]] = np.maximum(e_max, np.maximum.accumulate(error))
        else:
            out[:, _C["qr1"] : _C["qr2"] + 1] = np.nan
            out[:, _C["emax"]] = np.nan
        return out


@dataclass(frozen=True)
class ChunkRequest:
    """A chunk still to compute: the plan, where it starts, and how many steps."""

    generation: int
    plan: Plan
    i0: int
    q: Pair
    qd: Pair
    steps: int
    work: float
    t_max: float
    e_max: float

    def compute(self) -> np.ndarray:
        """The chunk's samples (pure: safe to run without holding any lock)."""
        return self.plan.rows(
            self.i0, self.q, self.qd, self.steps, self.work, self.t_max, self.e_max
        )


# --------------------------------------------------------------------------- samples


@dataclass(frozen=True)
class Sample:
    """One instant of the motion, what the views show (SI units).

    ``energy0`` is E at t = 0; ``drift`` = (E - E0 - W) / ``drift_scale`` with
    ``drift_scale`` = max(|E0|, T_max). ``q_ref``/``error`` (q_r - q) are None without
    a reference; ``error_max`` is the largest |q_r - q| so far (rad).
    """

    index: int
    t: float
    q: Pair
    qd: Pair
    qdd: Pair
    tau: Pair
    terms: dict[str, Pair]
    kinetic: float
    potential: float
    work: float
    energy0: float
    drift_scale: float
    q_ref: Pair | None
    error: Pair | None
    error_max: float | None

    @property
    def total_energy(self) -> float:
        """E = T + V (J)."""
        return self.kinetic + self.potential

    @property
    def balance(self) -> float:
        """E - E0 - W (J): zero up to the integration error."""
        return self.total_energy - self.energy0 - self.work

    @property
    def drift(self) -> float:
        """The balance relative to max(|E0|, T_max); 0 when both are 0."""
        return self.balance / self.drift_scale if self.drift_scale > 0.0 else 0.0

    @property
    def q_shown(self) -> Pair:
        """q with each angle wrapped into [-pi, pi) (what the sliders can show)."""
        return (wrap_angle(self.q[0]), wrap_angle(self.q[1]))


def _pair_at(row: np.ndarray, a: str, b: str) -> Pair:
    return (float(row[_C[a]]), float(row[_C[b]]))


# --------------------------------------------------------------------------- player


@dataclass
class _PlotCache:
    key: tuple[int, int, int] = (-1, -1, -1)
    rows: np.ndarray = field(default_factory=lambda: np.empty((0, len(COLUMNS))))


class SimPlayer:
    """One browser's motion: the sample table, the playhead and the bookkeeping.

    Not thread-safe by itself: the caller serialises calls (the session lock). Only
    ``ChunkRequest.compute`` may run concurrently.

    - ``origin``: (q0, qd0) the simulation modes start from; the reference modes start
      on the reference at t = 0.
    - ``restart()``: back to t = 0 with the current settings.
    - ``change(settings)``: new settings; at t = 0 (or when entering the trajectory
      mode, whose motion would jump) the run starts again at t = 0, otherwise the
      motion continues from the current instant under the new law ("continued").
    """

    def __init__(
        self, params: ArmParams, settings: SimSettings, q0: Sequence[float], qd0: Sequence[float]
    ) -> None:
        if not isinstance(params, ArmParams):
            raise TypeError(f"params must be an ArmParams (got {type(params).__name__})")
        if not isinstance(settings, SimSettings):
            raise TypeError(f"settings must be SimSettings (got {type(settings).__name__})")
        self.params = params
        self.origin: tuple[Pair, Pair] = (_pair("q0", q0), _pair("qd0", qd0))
        self.settings = settings
        self.plan = Plan.of(params, settings)
        self.generation = 0
        self._rows = np.empty((0, len(COLUMNS)))
        self._base = 0  # global index of self._rows[0]
        self._index = 0
        self._clock = 0.0
        self._energy0 = 0.0
        self._plot = _PlotCache()
        self.halted: str | None = None
        """Why playback stopped by itself (too fast, or MAX_TIME_S), else None."""
        self.restart()

    # ------------------------------------------------------------------ reading

    @property
    def dt(self) -> float:
        """The integration step (s)."""
        return self.settings.dt

    @property
    def index(self) -> int:
        """The playhead: the sample shown now (t = index dt)."""
        return self._index

    @property
    def time(self) -> float:
        """The time of the sample shown now (s)."""
        return self._index * self.dt

    @property
    def end_index(self) -> int:
        """The last sample computed so far."""
        return self._base + len(self._rows) - 1

    @property
    def max_index(self) -> int:
        """The sample at MAX_TIME_S."""
        return round(MAX_TIME_S / self.dt)

    def start_state(self) -> tuple[Pair, Pair]:
        """(q, qd) at t = 0: the origin, or the reference's start in the reference modes."""
        if self.plan.reference is not None:
            q, qd, _qdd = self.plan.reference.at_scalar(0.0)
            return (float(q[0]), float(q[1])), (float(qd[0]), float(qd[1]))
        return self.origin

    def sample(self, index: int | None = None) -> Sample:
        """The sample at ``index`` (default: the playhead); it must be computed already."""
        i = self._index if index is None else int(index)
        if not self._base <= i <= self.end_index:
            raise IndexError(f"sample {i} is not computed (have {self._base}..{self.end_index})")
        return self._sample_of(i, self._rows[i - self._base])

    def recorded(self, t: float) -> Sample:
        """The recorded sample nearest to ``t`` (s) between t = 0 and the playhead (the
        scrub slider); ``t`` outside that range is clamped."""
        rows = self.history()
        times = rows[:, _C["t"]]
        k = int(np.clip(np.searchsorted(times, float(t)), 0, len(times) - 1))
        if k > 0 and abs(times[k - 1] - t) <= abs(times[k] - t):
            k -= 1
        return self._sample_of(round(float(times[k]) / self.dt), rows[k])

    def _sample_of(self, i: int, row: np.ndarray) -> Sample:
        has_ref = self.plan.reference is not None
        q_ref = _pair_at(row, "qr1", "qr2") if has_ref else None
        q = _pair_at(row, "q1", "q2")
        return Sample(
            index=i,
            t=float(row[_C["t"]]),
            q=q,
            qd=_pair_at(row, "qd1", "qd2"),
            qdd=_pair_at(row, "qdd1", "qdd2"),
            tau=_pair_at(row, "tau1", "tau2"),
            terms={name: _pair_at(row, f"{name}1", f"{name}2") for name in TERM_NAMES},
            kinetic=float(row[_C["T"]]),
            potential=float(row[_C["V"]]),
            work=float(row[_C["W"]]),
            energy0=self._energy0,
            drift_scale=max(abs(self._energy0), float(row[_C["Tmax"]])),
            q_ref=q_ref,
            error=(q_ref[0] - q[0], q_ref[1] - q[1]) if q_ref is not None else None,
            error_max=float(row[_C["emax"]]) if has_ref else None,
        )

    def column(self, name: str) -> np.ndarray:
        """A read-only view of one column of the computed samples (from ``base``)."""
        view = self._rows[:, _C[name]]
        view.flags.writeable = False
        return view

    @property
    def base(self) -> int:
        """Global index of the oldest sample kept."""
        return self._base

    # ------------------------------------------------------------------ moving

    def restart(self) -> None:
        """Back to t = 0 with the current settings: compute the first chunk, playhead at 0."""
        self.generation += 1
        q, qd = self.start_state()
        rows = self.plan.rows(0, q, qd, self._chunk_steps())
        self._rows = rows
        self._base = 0
        self._index = 0
        self._clock = 0.0
        self._energy0 = float(rows[0, _C["T"]] + rows[0, _C["V"]])
        self._plot = _PlotCache()
        self.halted = None
        self._record: list[np.ndarray] = [rows[:1].copy()]
        self._recorded = 0  # the last index recorded

    def change(self, settings: SimSettings) -> str:
        """Take new settings; returns "restarted" (t = 0) or "continued" (from now)."""
        if not isinstance(settings, SimSettings):
            raise TypeError(f"settings must be SimSettings (got {type(settings).__name__})")
        old = self.settings
        self.settings = settings
        self.plan = Plan.of(self.params, settings)
        jump = settings.mode == "trajectory" and (
            old.mode != "trajectory" or reference_of(old) != reference_of(settings)
        )
        if self._index == 0 or settings.dt != old.dt or jump:
            self.restart()
            return "restarted"
        self._branch()
        return "continued"

    def _branch(self) -> None:
        """Forget the samples after the playhead and compute on from it with the new plan."""
        self.generation += 1
        self.halted = None
        keep = self._index - self._base + 1
        self._rows = self._rows[:keep]
        self._plot = _PlotCache()
        request = self.request(force=True)
        assert request is not None
        self.accept(request, request.compute())

    def _chunk_steps(self) -> int:
        return max(3, round(CHUNK_S / self.dt))

    def advance(self, seconds: float) -> int:
        """Move the playhead forward by ``seconds`` of simulated time (fractions carry over).

        Computes missing samples on the spot; stops at MAX_TIME_S. Returns the number of
        samples moved.
        """
        seconds = float(seconds)
        if not math.isfinite(seconds) or seconds < 0.0:
            raise ValueError(f"seconds must be a finite number >= 0 (got {seconds!r})")
        self._clock += seconds
        target = min(self.max_index, math.floor(self._clock / self.dt + 1e-9))
        return self._move_to(target)

    def step(self, steps: int = 1) -> int:
        """Move the playhead forward by ``steps`` samples (each dt); returns the count moved."""
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 0:
            raise ValueError(f"steps must be a whole number >= 0 (got {steps!r})")
        moved = self._move_to(min(self.max_index, self._index + steps))
        self._clock = self._index * self.dt
        return moved

    def _move_to(self, target: int) -> int:
        before = self._index
        if self.halted is not None:
            return 0
        while self.end_index < target:
            request = self.request(force=True)
            assert request is not None
            self.accept(request, request.compute())
        target = max(self._index, target)
        # stop at the first sample that turns faster than QD_LIMIT
        lo, hi = self._index - self._base, target - self._base
        rates = np.abs(self._rows[lo : hi + 1, _C["qd1"] : _C["qd2"] + 1]).max(axis=1)
        fast = np.flatnonzero(rates > QD_LIMIT)
        if len(fast):
            target = self._base + lo + int(fast[0])
            self.halted = (
                f"stopped at t = {target * self.dt:.3f} s: a joint turns faster than "
                f"{QD_LIMIT:g} rad/s"
            )
        elif target >= self.max_index:
            self.halted = f"stopped at t = {MAX_TIME_S:g} s, the end of a run"
        self._index = target
        self._keep_record(target)
        self._trim()
        return self._index - before

    # ------------------------------------------------------------------ chunks

    def wanted_end(self) -> int:
        """The sample the player wants computed: the end of this page, and LOOKAHEAD_S ahead."""
        page_end = round(self.page()[1] / self.dt)
        ahead = self._index + round(LOOKAHEAD_S / self.dt)
        return min(self.max_index + 1, max(page_end, ahead))

    def request(self, *, force: bool = False) -> ChunkRequest | None:
        """The next chunk to compute, or None when enough is computed (unless ``force``)."""
        if not force and self.end_index >= self.wanted_end():
            return None
        row = self._rows[-1]
        return ChunkRequest(
            generation=self.generation,
            plan=self.plan,
            i0=self.end_index,
            q=_pair_at(row, "q1", "q2"),
            qd=_pair_at(row, "qd1", "qd2"),
            steps=self._chunk_steps(),
            work=float(row[_C["W"]]),
            t_max=float(row[_C["Tmax"]]),
            e_max=float(row[_C["emax"]]) if self.plan.reference is not None else 0.0,
        )

    def accept(self, request: ChunkRequest, rows: np.ndarray) -> bool:
        """Append a computed chunk; False (and nothing changes) if it is out of date."""
        if request.generation != self.generation or request.i0 != self.end_index:
            return False
        # The chunk's first row is the current last row, recomputed under the chunk's plan.
        self._rows = np.concatenate([self._rows[:-1], rows])
        return True

    # ------------------------------------------------------------------ the record

    @property
    def record_stride(self) -> int:
        """Samples between two recorded ones (RECORD_S / dt, at least 1)."""
        return max(1, round(RECORD_S / self.dt))

    def _keep_record(self, target: int) -> None:
        """Record the samples on the grid of ``record_stride`` that the playhead passed."""
        stride = self.record_stride
        first = (self._recorded // stride + 1) * stride
        if first <= target:
            picks = np.arange(first, target + 1, stride)
            self._record.append(self._rows[picks - self._base].copy())
            self._recorded = int(picks[-1])

    def history(self) -> np.ndarray:
        """The recorded samples from t = 0 to the playhead (rows of COLUMNS, SI), one
        every ``record_stride`` samples and the playhead's last; read-only."""
        parts = list(self._record)
        if self._index > self._recorded:  # the playhead between two recorded samples
            parts.append(self._rows[self._index - self._base][None, :])
        rows = np.concatenate(parts)
        rows.flags.writeable = False
        return rows

    def csv(self) -> str:
        """The record as CSV text: q, qd, qdd and the five terms of tau per joint over t,
        with units in the header (``CSV_COLUMNS``), one row per recorded sample."""
        rows = self.history()
        lines = [",".join(header for _name, header in CSV_COLUMNS)]
        columns = [_C[name] for name, _header in CSV_COLUMNS]
        for row in rows[:, columns]:
            lines.append(",".join(repr(float(v)) for v in row))
        return "\n".join(lines) + "\n"

    def _trim(self) -> None:
        """Drop samples before the current page (the plots show only this page)."""
        first = round(self.page()[0] / self.dt)
        drop = first - self._base
        if drop > 0:
            self._rows = self._rows[drop:]
            self._base = first

    # ------------------------------------------------------------------ plots

    def page(self) -> tuple[float, float]:
        """The time range (s) of the plot page that holds the playhead."""
        k = math.floor(self.time / PAGE_S + 1e-9)
        return (k * PAGE_S, (k + 1) * PAGE_S)

    def _page_rows(self) -> np.ndarray:
        """The samples of this page that are computed, thinned to about PLOT_POINTS."""
        start, end = self.page()
        i_start = round(start / self.dt)
        i_end = min(self.end_index, round(end / self.dt))
        key = (i_start, i_end, self.generation)
        if self._plot.key != key:
            stride = max(1, math.ceil(round(PAGE_S / self.dt) / PLOT_POINTS))
            first = i_start - self._base
            last = i_end - self._base
            picks = np.arange(first, last + 1, stride)
            if picks[-1] != last:
                picks = np.append(picks, last)
            self._plot = _PlotCache(key, self._rows[picks])
        return self._plot.rows

    def plot_torques(self, joint: int, *, marker: bool = True) -> tuple[np.ndarray, ...]:
        """(t, five terms in TERM_NAMES order, total, marker) of joint 1 or 2 for this page.

        The playhead's sample appears twice so that the marker series (NaN elsewhere)
        draws a vertical line there from the smallest to the largest value shown.
        With ``marker=False`` (while playing) the page is given as computed and the
        marker series is all NaN.
        """
        if joint not in (1, 2):
            raise ValueError(f"joint must be 1 or 2 (got {joint!r})")
        names = [f"{name}{joint}" for name in TERM_NAMES] + [f"tau{joint}"]
        return self._with_marker(names, scale=1.0, marker=marker)

    def plot_energy(self, *, marker: bool = True) -> tuple[np.ndarray, ...]:
        """(t, T, V, E = T + V, W, marker) in J for this page (see ``plot_torques``)."""
        return self._with_marker(list(ENERGY_SERIES), scale=1.0, marker=marker)

    def plot_error(self, *, marker: bool = True) -> tuple[np.ndarray, ...]:
        """(t, e1, e2, marker) with e = q_r - q in degrees, for this page."""
        if self.plan.reference is None:
            raise ValueError("there is no reference in this mode")
        return self._with_marker(["e1", "e2"], scale=180.0 / math.pi, marker=marker)

    def plot_phase(self, *, marker: bool = True) -> tuple[np.ndarray, ...]:
        """The phase plane of this page as computed (like ``plot_torques``): (θ in
        degrees, θ̇1, θ̇2, now) for a uPlot chart of dots (see ``phase_series``), with the
        playhead's two states as the "now" dots (``marker=False``, while playing: none).
        """
        rows = self._page_rows()
        now = self._rows[self._index - self._base] if marker else None
        return phase_series(rows, now)

    def plot_recorded_phase(self, sample: Sample) -> tuple[np.ndarray, ...]:
        """Like ``plot_phase`` for the page holding a recorded ``sample`` (the scrub
        slider): the record of that page, the "now" dots at the sample."""
        k = math.floor(sample.t / PAGE_S + 1e-9)
        rows = self.history()
        times = rows[:, _C["t"]]
        page = rows[(times >= k * PAGE_S - 1e-12) & (times <= (k + 1) * PAGE_S + 1e-12)]
        stride = max(1, math.ceil(len(page) / PLOT_POINTS))
        return phase_series(page[::stride], rows[np.argmin(np.abs(times - sample.t))])

    def plot_recorded(self, joint: int, sample: Sample) -> tuple[np.ndarray, ...]:
        """Like ``plot_torques`` for the page holding a recorded ``sample`` (the scrub
        slider): the record of that page, up to the playhead, with the line at it."""
        if joint not in (1, 2):
            raise ValueError(f"joint must be 1 or 2 (got {joint!r})")
        return self._recorded_series(
            [f"{name}{joint}" for name in TERM_NAMES] + [f"tau{joint}"], sample
        )

    def plot_recorded_energy(self, sample: Sample) -> tuple[np.ndarray, ...]:
        """Like ``plot_energy`` for the page holding a recorded ``sample``."""
        return self._recorded_series(list(ENERGY_SERIES), sample)

    def _recorded_series(self, names: list[str], sample: Sample) -> tuple[np.ndarray, ...]:
        k = math.floor(sample.t / PAGE_S + 1e-9)
        rows = self.history()
        times = rows[:, _C["t"]]
        page = rows[(times >= k * PAGE_S - 1e-12) & (times <= (k + 1) * PAGE_S + 1e-12)]
        stride = max(1, math.ceil(len(page) / PLOT_POINTS))
        picks = page[::stride]
        now = rows[np.argmin(np.abs(times - sample.t))][None, :]
        return self._marked(picks, now, sample.t, names, 1.0)

    def recorded_page(self, sample: Sample) -> tuple[float, float]:
        """The plot page that holds a recorded ``sample``."""
        k = math.floor(sample.t / PAGE_S + 1e-9)
        return (k * PAGE_S, (k + 1) * PAGE_S)

    def page_end_computed(self) -> int:
        """The last computed sample of this page (what a plot of the page can show)."""
        return min(self.end_index, round(self.page()[1] / self.dt))

    def _series(self, rows: np.ndarray, name: str) -> np.ndarray:
        if name == "E":
            return rows[:, _C["T"]] + rows[:, _C["V"]]
        if name in ("e1", "e2"):
            j = name[1]
            return rows[:, _C[f"qr{j}"]] - rows[:, _C[f"q{j}"]]
        return rows[:, _C[name]]

    def _with_marker(
        self, names: list[str], scale: float, *, marker: bool = True
    ) -> tuple[np.ndarray, ...]:
        rows = self._page_rows()
        if not marker:
            values = [scale * self._series(rows, name) for name in names]
            return (rows[:, _C["t"]], *values, np.full(len(rows), np.nan))
        now = self._rows[self._index - self._base][None, :]
        return self._marked(rows, now, self.time, names, scale)

    def _marked(
        self, rows: np.ndarray, now: np.ndarray, time: float, names: list[str], scale: float
    ) -> tuple[np.ndarray, ...]:
        """``rows`` with the row ``now`` put in twice at ``time``, and the marker series."""
        t = rows[:, _C["t"]]
        at = int(np.searchsorted(t, time, side="left"))
        merged = np.concatenate([rows[:at], now, now, rows[at:]])
        values = [scale * self._series(merged, name) for name in names]
        shown = np.concatenate(values)
        shown = shown[np.isfinite(shown)]
        lo, hi = (float(shown.min()), float(shown.max())) if len(shown) else (0.0, 0.0)
        if hi - lo < 1e-9:
            lo, hi = lo - 1.0, hi + 1.0
        line = np.full(len(merged), np.nan)
        line[at], line[at + 1] = lo, hi
        return (merged[:, _C["t"]], *values, line)
