"""The modes, their titles and formulas, and the columns of the sample table (no viser)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from app.physics import TERM_NAMES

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
