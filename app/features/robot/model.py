"""The state and the one recompute of a browser that shows a general serial arm.

The lecture's 2-link arm keeps its own house (``app.state``, ``app.session``). Any
other arm (``--arm planar3``, ``--robot PATH.urdf``, the "Arm" chooser) is shown by
the robot room (``app.features.robot.room``), whose data flow is the same:

    slider -> RobotState (immutable, SI) -> recompute_robot() -> RobotDerived -> views

Nothing here imports viser. Degrees exist only at the GUI edge (``JointSpec.to_si``).
The numbers are the five groups of lecture eq. 13 (``app.physics.term_split``) and
the free-body quantities of eqs. 1-10 (``app.physics.link_wrenches``), both from one
``app.physics.split.split_with_wrenches`` call per change.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from app.physics import LinkWrench, SerialArm, SplitTerms
from app.physics.rnea import Kinematics
from app.physics.split import split_with_wrenches
from app.state import JointInput

__all__ = [
    "HIDDEN_MODES",
    "RATE_LIMIT",
    "JointSpec",
    "RobotDerived",
    "RobotState",
    "joint_specs",
    "recompute_robot",
]

TERMS: tuple[str, ...] = ("inertial", "coupling", "centripetal", "coriolis", "gravity")
HIDDEN_MODES: tuple[str, ...] = ("", "all", "christoffel")
"""What a lesson exercise may hide (``RobotState.hidden``)."""
HIDDEN_BY_CHRISTOFFEL: frozenset[str] = frozenset(("centripetal", "coriolis", "total"))
"""The ledger rows the "christoffel" mode hides: with them, h_ijk could be read off."""

RATE_LIMIT = 10.0
"""Largest |q̇_i| a slider offers, rad/s or m/s (as the 2-link arm's sliders)."""
ACCEL_LIMIT = 20.0
"""Largest |q̈_i| a slider offers, rad/s² or m/s²."""

_DEG = math.pi / 180.0
_DEFAULT_Q_DEG = (30.0, 45.0, -30.0, 20.0, -40.0, 25.0, 15.0)
_DEFAULT_QD = (1.0, 0.5, -0.5, 0.8, -0.6, 0.4, 0.3)
_DEFAULT_QDD = (0.5, 1.0, -0.5, 0.3, -0.4, 0.6, 0.2)


@dataclass(frozen=True)
class JointSpec(JointInput):
    """One slider of a joint (the 2-link arm's ``JointInput``, for any joint). ``index``
    is the 0-based joint; degrees for a revolute joint's angle, metres for a prismatic
    joint's travel. ``check(value)`` (``app.inputs.NumberInput``) reads what a browser
    sent: ValueError beginning with the symbol for a non-number, NaN, infinity or a
    value outside the slider's range; else the value in SI."""


def _joint_symbol(joint_type: str, dots: int, i: int) -> str:
    letter = "d" if joint_type == "prismatic" else "θ"
    mark = {0: "", 1: "\u0307", 2: "\u0308"}[dots]
    return f"{letter}{mark}{i}"


def _inward(limit_rad: float, up: bool) -> float:
    tenths = math.degrees(limit_rad) * 10.0
    return (math.ceil(tenths - 1e-9) if up else math.floor(tenths + 1e-9)) / 10.0


@functools.cache
def joint_specs(arm: SerialArm) -> tuple[JointSpec, ...]:
    """Every slider of ``arm``: all angles first, then the rates, then the accelerations.

    A joint's limits (URDF ``<limit>``) bound its angle or travel; a joint without
    limits (continuous) gets ±180°; a prismatic joint without limits gets ±1 m.
    """
    out: list[JointSpec] = []
    for group, dots in (("q", 0), ("qd", 1), ("qdd", 2)):
        for i, (kind, (lower, upper)) in enumerate(zip(arm.joint_types, arm.limits, strict=True)):
            prismatic = kind == "prismatic"
            symbol = _joint_symbol(kind, dots, i + 1)
            if group == "q":
                if prismatic:
                    lo = -1.0 if lower is None else float(lower)
                    hi = 1.0 if upper is None else float(upper)
                    out.append(JointSpec(f"q{i + 1}", group, i, symbol, "m", lo, hi, 0.005, 1.0))
                else:
                    # the limits in degrees, rounded inward to 0.1° (a slider shows them)
                    lo = -180.0 if lower is None else max(-180.0, _inward(lower, up=True))
                    hi = 180.0 if upper is None else min(180.0, _inward(upper, up=False))
                    out.append(JointSpec(f"q{i + 1}", group, i, symbol, "deg", lo, hi, 1.0, _DEG))
            else:
                limit = RATE_LIMIT if group == "qd" else ACCEL_LIMIT
                unit = ("m/s" if prismatic else "rad/s") + ("" if group == "qd" else "²")
                out.append(
                    JointSpec(f"{group}{i + 1}", group, i, symbol, unit, -limit, limit, 0.1, 1.0)
                )
    return tuple(out)


def _vector(name: str, value: Any, n: int) -> tuple[float, ...]:
    try:
        items = [float(v) for v in value]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {n} numbers (got {value!r})") from None
    if len(items) != n:
        raise ValueError(f"{name} must have {n} entries, one per joint (got {len(items)})")
    for k, v in enumerate(items):
        if not math.isfinite(v):
            raise ValueError(f"{name}[{k}] must be a finite number (got {v!r})")
    return tuple(items)


def default_q(arm: SerialArm) -> tuple[float, ...]:
    """A pose that shows every term: the lecture arm's 30°, 45° and so on, inside the limits."""
    out: list[float] = []
    for spec in joint_specs(arm)[: arm.n]:
        if spec.unit == "m":
            value = 0.5 * (spec.minimum + spec.maximum)
        else:
            value = min(max(_DEFAULT_Q_DEG[spec.index % 7], spec.minimum), spec.maximum)
        out.append(value * spec.to_si)
    return tuple(out)


@dataclass(frozen=True)
class RobotState:
    """What one browser set for a general arm: joint state in SI and the view options.

    - ``q`` (rad or m), ``qd``, ``qdd``: one entry per joint, finite floats.
    - ``visible_terms``: the term groups shown (the total is always shown).
    - ``axes``: draw each joint's axis b_i; ``fbd``: draw the free-body vectors.
    - ``hidden``: numbers a lesson exercise keeps off the screen until it is answered
      (``HIDDEN_MODES``): "" none, "all" every torque-side number, "christoffel" the
      velocity products, the totals and the h_ijk (H and G stay).
    """

    arm: SerialArm = field(repr=False)
    q: tuple[float, ...] = ()
    qd: tuple[float, ...] = ()
    qdd: tuple[float, ...] = ()
    visible_terms: frozenset[str] = frozenset(TERMS)
    axes: bool = True
    fbd: bool = True
    hidden: str = ""

    def __post_init__(self) -> None:
        if self.hidden not in HIDDEN_MODES:
            raise ValueError(f"hidden: unknown mode {str(self.hidden)[:20]!r}")
        n = self.arm.n
        for name in ("q", "qd", "qdd"):
            object.__setattr__(self, name, _vector(name, getattr(self, name), n))
        unknown = sorted(set(self.visible_terms) - set(TERMS))
        if unknown:
            raise ValueError(f"visible_terms: unknown term {unknown[0]!r}")
        object.__setattr__(self, "visible_terms", frozenset(self.visible_terms))

    @classmethod
    def default(cls, arm: SerialArm) -> RobotState:
        """The state Reset restores: every joint moving, so all five terms show."""
        n = arm.n
        return cls(
            arm,
            default_q(arm),
            tuple(_DEFAULT_QD[i % 7] for i in range(n)),
            tuple(_DEFAULT_QDD[i % 7] for i in range(n)),
        )

    def replace(self, **changes: Any) -> RobotState:
        """A copy with fields replaced (validated again)."""
        return dataclasses.replace(self, **changes)

    def with_joint(self, spec: JointSpec, value_si: float) -> RobotState:
        """A copy with the entry of one slider set (SI)."""
        values = list(getattr(self, spec.group))
        values[spec.index] = float(value_si)
        return self.replace(**{spec.group: tuple(values)})

    def shows(self, term: str) -> bool:
        """True when ``term`` is visible ("total" always is)."""
        return term == "total" or term in self.visible_terms


@dataclass(frozen=True)
class RobotDerived:
    """Everything the robot room draws, from one ``recompute_robot``.

    - ``split``: the five groups of eq. 13 per joint, H, C, G and h_ijk (``term_split``).
    - ``kin``: world poses of every link (rotation ``R``, joint origin ``p``,
      axis ``b``, centroid ``c``) and the tip.
    - ``links``: the free-body diagrams of every link (eqs. 1-10), world frame.
    """

    split: SplitTerms
    kin: Kinematics
    links: tuple[LinkWrench, ...] = field(repr=False)

    def term(self, joint: int, name: str) -> float:
        """Term ``name`` (a TERMS key or "total") at joint ``joint`` (1-based), N·m or N."""
        return float(getattr(self.split, name)[joint - 1])

    def joint_points(self) -> np.ndarray:
        """(n + 1, 3): each joint's origin in the world, then the tip."""
        return np.vstack([self.kin.p[:, :, 0].T, self.kin.p_tip[:, 0][None]])


def recompute_robot(state: RobotState) -> RobotDerived:
    """The one recompute per change, cached on the physics inputs (sessions that show
    the same arm state share it)."""
    return _recompute(state.arm, state.q, state.qd, state.qdd)


@functools.lru_cache(maxsize=64)
def _recompute(
    arm: SerialArm, q: tuple[float, ...], qd: tuple[float, ...], qdd: tuple[float, ...]
) -> RobotDerived:
    # one forward-kinematics pass (and, for a spatial arm, one Newton-Euler recursion)
    # for the split, the poses and the free-body diagrams
    split, kin, links = split_with_wrenches(arm, q, qd, qdd)
    return RobotDerived(split=split, kin=kin, links=links)


def describe_arm(arm: SerialArm, key: str) -> dict[str, Any]:
    """The arm's description for ``data-arm`` (JSON): its registry key plus ``describe()``."""
    out = arm.describe()
    out["key"] = key
    return out


def sequence_text(values: Sequence[float]) -> str:
    """(0.5, 1) as printed in a note."""
    return "(" + ", ".join(f"{v:g}" for v in values) + ")"
