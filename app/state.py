"""One browser's state and its single recompute.

Data flows one way (see docs/architecture.md):

    control -> ArmState (immutable inputs) -> recompute() -> Derived -> views (read only)

``ArmState`` holds what the user sets: the joint state q, q̇, q̈ (SI: rad, rad/s,
rad/s²), the arm parameters, and the view options (which torque terms are shown,
the scene mode, and free-form options that features add). ``recompute`` calls the
physics core once per change and returns every derived quantity the views draw.
Degrees exist only at the GUI edge (``JointInput.to_si``).

Nothing here imports viser, so the state logic is testable without a server.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
from collections.abc import Hashable, Iterable
from dataclasses import dataclass, field
from typing import Any

from app.inputs import NumberInput, finite_number
from app.physics import (
    TERM_NAMES,
    ArmParams,
    LinkWrench,
    TorqueTerms,
    link_wrenches,
    torque_terms,
)
from app.views.palette import TERM_COLOURS  # the one palette; re-exported here

__all__ = [
    "DEFAULT_QD",
    "DEFAULT_QDD",
    "DEFAULT_Q_DEG",
    "JOINT_INPUTS",
    "PARAM_INPUTS",
    "TERMS",
    "TERM_COLOURS",
    "TERM_TITLES",
    "ArmState",
    "Derived",
    "JointInput",
    "LessonPosition",
    "ParamInput",
    "ViewOptions",
    "format_param",
    "joint_input",
    "param_input",
    "parse_param_text",
    "recompute",
    "validate_joint",
    "validate_param",
]

TERMS: tuple[str, ...] = tuple(TERM_NAMES)
"""The five term groups, in display order (inertial, coupling, centripetal, coriolis, gravity)."""

TERM_TITLES: dict[str, str] = {
    "inertial": "inertial",
    "coupling": "coupling",
    "centripetal": "centripetal",
    "coriolis": "Coriolis",
    "gravity": "gravity",
    "total": "total",
}
"""The name shown on screen for each term key."""


# --------------------------------------------------------------------------- inputs


@dataclass(frozen=True)
class JointInput(NumberInput):
    """One joint-state slider: which entry of q, qd or qdd it sets, and its GUI range.

    ``minimum``/``maximum``/``step`` are in display units (degrees for q); ``to_si``
    multiplies a display value into SI. The label, the conversion and the check of a
    sent value are ``app.inputs.NumberInput``'s.
    """

    key: str  # "q1", "qd2", ...
    group: str  # "q", "qd" or "qdd"
    index: int  # 0 or 1
    symbol: str  # "θ1", "θ̇1", "θ̈1" as printed
    unit: str  # display unit
    minimum: float
    maximum: float
    step: float
    to_si: float

    @property
    def field_name(self) -> str:
        return self.symbol


_DEG = math.pi / 180.0
JOINT_INPUTS: tuple[JointInput, ...] = (
    JointInput("q1", "q", 0, "θ1", "deg", -180.0, 180.0, 1.0, _DEG),
    JointInput("q2", "q", 1, "θ2", "deg", -180.0, 180.0, 1.0, _DEG),
    JointInput("qd1", "qd", 0, "θ\u03071", "rad/s", -10.0, 10.0, 0.1, 1.0),
    JointInput("qd2", "qd", 1, "θ\u03072", "rad/s", -10.0, 10.0, 0.1, 1.0),
    JointInput("qdd1", "qdd", 0, "θ\u03081", "rad/s²", -20.0, 20.0, 0.1, 1.0),
    JointInput("qdd2", "qdd", 1, "θ\u03082", "rad/s²", -20.0, 20.0, 0.1, 1.0),
)
"""The six sliders, in GUI order. Labels begin exactly θ1, θ2, θ̇1, θ̇2, θ̈1, θ̈2."""


@dataclass(frozen=True)
class ParamInput(NumberInput):
    """One arm-parameter number box. The range is the GUI's; ArmParams checks the physics."""

    name: str  # an ArmParams field
    unit: str
    description: str
    minimum: float
    maximum: float
    step: float
    strictly_positive: bool
    to_si: float = 1.0

    @property
    def field_name(self) -> str:
        return self.name


PARAM_INPUTS: tuple[ParamInput, ...] = (
    ParamInput("m1", "kg", "mass of link 1", 0.0, 50.0, 0.1, True),
    ParamInput("m2", "kg", "mass of link 2", 0.0, 50.0, 0.1, True),
    ParamInput("l1", "m", "length of link 1 (joint 1 to joint 2)", 0.0, 2.0, 0.05, True),
    ParamInput("l2", "m", "length of link 2 (joint 2 to the tip)", 0.0, 2.0, 0.05, True),
    ParamInput("lc1", "m", "joint 1 to centroid C1, 0 ≤ lc1 ≤ l1", 0.0, 2.0, 0.01, False),
    ParamInput("lc2", "m", "joint 2 to centroid C2, 0 ≤ lc2 ≤ l2", 0.0, 2.0, 0.01, False),
    ParamInput("I1", "kg·m²", "moment of inertia of link 1 about C1 (z)", 0.0, 10.0, 0.001, False),
    ParamInput("I2", "kg·m²", "moment of inertia of link 2 about C2 (z)", 0.0, 10.0, 0.001, False),
    ParamInput("g", "m/s²", "gravitational acceleration (0 = no gravity)", 0.0, 30.0, 0.01, False),
)
"""The nine number boxes, in ArmParams field order."""

_JOINTS_BY_KEY = {j.key: j for j in JOINT_INPUTS}
_PARAMS_BY_NAME = {p.name: p for p in PARAM_INPUTS}


def joint_input(key: str) -> JointInput:
    """The JointInput for ``key`` ("q1" ... "qdd2")."""
    return _JOINTS_BY_KEY[key]


def param_input(name: str) -> ParamInput:
    """The ParamInput for an ArmParams field name."""
    return _PARAMS_BY_NAME[name]


def validate_joint(key: str, value: Any) -> float:
    """Check a slider value in display units; return it in SI.

    Raises ValueError whose message begins with the symbol (θ1, θ̇2, ...) for a
    non-number, NaN, inf, or a value outside the slider's range.
    """
    return _JOINTS_BY_KEY[key].check(value)


def validate_param(params: ArmParams, name: str, value: Any) -> ArmParams:
    """``params`` with field ``name`` set to ``value``, or ValueError naming the field.

    The GUI's range is checked first (finite, within [minimum, maximum]); the physics
    (m > 0, l > 0, 0 ≤ lc ≤ l, I ≥ 0, g ≥ 0) is checked by ArmParams itself.
    """
    x = _PARAMS_BY_NAME[name].check(value)
    return params.replace(**{name: x})


MAX_NUMBER_TEXT = 40
"""Longest text a parameter box may hold, in characters (``-1.2345678901234567e-300`` fits)."""

_NUMBER_TEXT = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d{1,3})?")


def parse_param_text(name: str, text: Any) -> float:
    """The number a parameter box's text stands for, or ValueError naming the box.

    Accepts plain and scientific notation exactly as written (``2``, ``-0.5``, ``.25``,
    ``1e9``, ``2.5e-3``; a single comma may stand for the decimal point) and nothing
    else: no units, no spaces inside, no expressions. The exponent has at most three
    digits, so nothing big is ever built. A number sent by a raw client (not text)
    is passed through for ``validate_param`` to judge. The range is not checked here.
    """
    if isinstance(text, bool):
        raise ValueError(f"{name} must be a number (got {text!r})")
    if isinstance(text, (int, float)):
        return float(text)
    if not isinstance(text, str):
        raise ValueError(f"{name} must be a number (got a {type(text).__name__})")
    raw = text.strip()
    if len(raw) > MAX_NUMBER_TEXT:
        raise ValueError(f"{name} must be a number of at most {MAX_NUMBER_TEXT} characters")
    if not raw:
        raise ValueError(f"{name} is empty: type a number such as 2.5 or 1e-3")
    candidate = raw.replace(",", ".", 1) if raw.count(",") == 1 and "." not in raw else raw
    if candidate.lower().lstrip("+-") in ("nan", "inf", "infinity"):
        raise ValueError(f"{name} must be a finite number (got {raw!r})")
    if _NUMBER_TEXT.fullmatch(candidate) is None:
        raise ValueError(f"{name} must be a number such as 2.5 or 1e-3 (got {raw!r})")
    value = float(candidate)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number (got {raw!r})")
    mantissa = candidate.lower().split("e")[0]
    if value == 0.0 and any(c in "123456789" for c in mantissa):
        raise ValueError(f"{name} = {raw} is too small to hold (it would become 0)")
    return value


def format_param(value: float) -> str:
    """A parameter as its box shows it: the shortest text that reads back as ``value``."""
    text = repr(float(value))
    return text[:-2] if text.endswith(".0") else text


# --------------------------------------------------------------------------- state


@dataclass(frozen=True)
class ViewOptions:
    """What the views show; part of the state so that presets and reset cover it.

    - ``visible_terms``: term keys shown in every view (the total is always shown).
    - ``mode``: the scene mode; "arm" is the assembled arm. Features define others
      (e.g. a free-body or interpretation view) and read it in their views.
    - ``extra``: feature options as sorted (key, value) pairs; use ``option`` and
      ``with_option`` rather than touching it directly. Values must be hashable.
    """

    visible_terms: frozenset[str] = frozenset(TERMS)
    mode: str = "arm"
    extra: tuple[tuple[str, Hashable], ...] = ()

    def __post_init__(self) -> None:
        unknown = sorted(set(self.visible_terms) - set(TERMS))
        if unknown:
            raise ValueError(f"visible_terms: unknown term {unknown[0]!r} (known: {TERMS})")
        object.__setattr__(self, "visible_terms", frozenset(self.visible_terms))

    def shows(self, term: str) -> bool:
        """True when ``term`` is visible ("total" always is)."""
        return term == "total" or term in self.visible_terms

    def with_terms(self, terms: Iterable[str]) -> ViewOptions:
        """A copy showing exactly ``terms``."""
        return dataclasses.replace(self, visible_terms=frozenset(terms))

    def with_term(self, term: str, visible: bool) -> ViewOptions:
        """A copy with one term shown or hidden."""
        terms = set(self.visible_terms)
        (terms.add if visible else terms.discard)(term)
        return self.with_terms(terms)

    def option(self, key: str, default: Any = None) -> Any:
        """A feature option, or ``default`` when it was never set."""
        for k, v in self.extra:
            if k == key:
                return v
        return default

    def with_option(self, key: str, value: Hashable) -> ViewOptions:
        """A copy with one feature option set."""
        items = dict(self.extra)
        items[key] = value
        return dataclasses.replace(self, extra=tuple(sorted(items.items())))


DEFAULT_Q_DEG: tuple[float, float] = (30.0, 45.0)
DEFAULT_QD: tuple[float, float] = (1.0, 0.5)
DEFAULT_QDD: tuple[float, float] = (0.5, 1.0)


def _pair(name: str, value: Any) -> tuple[float, float]:
    try:
        a, b = value
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair of numbers (got {value!r})") from None
    return (finite_number(f"{name}[0]", a), finite_number(f"{name}[1]", b))


MAX_LESSON_ID = 255
"""Longest lesson id a position may name: the ids are file stems (``03_inertia_tensor``),
and no file system holds a longer file name."""


@dataclass(frozen=True)
class LessonPosition:
    """Where a browser is in the lessons: the lesson id (file stem) and the 0-based step."""

    lesson_id: str
    step: int

    def __post_init__(self) -> None:
        if not isinstance(self.lesson_id, str) or not 0 < len(self.lesson_id) <= MAX_LESSON_ID:
            raise ValueError(f"lesson_id must be a lesson's id, 1 to {MAX_LESSON_ID} characters")
        if isinstance(self.step, bool) or not isinstance(self.step, int) or self.step < 0:
            raise ValueError(f"step must be a step index >= 0 (got {self.step!r})")


@dataclass(frozen=True)
class ArmState:
    """The inputs of one browser, immutable. Change it with ``replace``/``with_joint``.

    ``q`` (rad), ``qd`` (rad/s) and ``qdd`` (rad/s²) are pairs of finite floats;
    ``params`` a validated ArmParams; ``view`` the ViewOptions; ``lesson`` the lesson
    step the browser shows (None: it explores), which a lecture mirrors with the arm.
    The default state moves both joints so that all five terms are visible from the
    first frame.
    """

    q: tuple[float, float] = (DEFAULT_Q_DEG[0] * _DEG, DEFAULT_Q_DEG[1] * _DEG)
    qd: tuple[float, float] = DEFAULT_QD
    qdd: tuple[float, float] = DEFAULT_QDD
    params: ArmParams = field(default_factory=ArmParams.default)
    view: ViewOptions = field(default_factory=ViewOptions)
    lesson: LessonPosition | None = None

    def __post_init__(self) -> None:
        for name in ("q", "qd", "qdd"):
            object.__setattr__(self, name, _pair(name, getattr(self, name)))
        if not isinstance(self.params, ArmParams):
            raise TypeError(f"params must be an ArmParams (got {type(self.params).__name__})")
        if not isinstance(self.view, ViewOptions):
            raise TypeError(f"view must be a ViewOptions (got {type(self.view).__name__})")
        if self.lesson is not None and not isinstance(self.lesson, LessonPosition):
            raise TypeError(
                f"lesson must be a LessonPosition or None (got {type(self.lesson).__name__})"
            )

    @classmethod
    def default(cls) -> ArmState:
        """The state that Reset restores."""
        return cls()

    def replace(self, **changes: Any) -> ArmState:
        """A copy with fields replaced (validated again)."""
        return dataclasses.replace(self, **changes)

    def with_joint(self, key: str, value_si: float) -> ArmState:
        """A copy with one joint entry set, e.g. ``with_joint("qd1", 2.0)`` (SI)."""
        spec = _JOINTS_BY_KEY[key]
        pair = list(getattr(self, spec.group))
        pair[spec.index] = float(value_si)
        return self.replace(**{spec.group: (pair[0], pair[1])})

    def joint(self, key: str) -> float:
        """One joint entry in SI, e.g. ``joint("q2")``."""
        spec = _JOINTS_BY_KEY[key]
        return float(getattr(self, spec.group)[spec.index])


# --------------------------------------------------------------------------- derived


@dataclass(frozen=True)
class Derived:
    """Everything the views draw, computed once per change by ``recompute``.

    - ``terms``: the five-term split, H, C, G and τ (``app.physics.torque_terms``).
    - ``links``: the free-body diagrams of links 1 and 2 (``app.physics.link_wrenches``);
      they also carry the positions p_joint, p_end, p_com in the world frame. Worked
      out on first use, since only the free-body views need them.
    - ``phi``: absolute link angles (θ1, θ1 + θ2) in rad, from the world x axis.
    - ``h``: the coefficient h = m2 l1 lc2 sin θ2 of eqs. (11)-(12), in kg·m², read
      from the core as the centripetal torque at joint 2 for θ̇ = (1, 0) rad/s, q̈ = 0.
    """

    terms: TorqueTerms
    phi: tuple[float, float]
    h: float
    inputs: tuple[ArmParams, tuple[float, float], tuple[float, float], tuple[float, float]] = field(
        repr=False
    )

    @functools.cached_property
    def links(self) -> tuple[LinkWrench, LinkWrench]:
        """Free-body diagrams of links 1 and 2 (lecture eqs. 1-10), from ``inputs``."""
        return link_wrenches(*self.inputs)

    @functools.cached_property
    def _values(self) -> dict[tuple[int, str], float]:
        out: dict[tuple[int, str], float] = {}
        for name in (*TERMS, "total"):
            first, second = getattr(self.terms, name).tolist()
            out[(1, name)], out[(2, name)] = first, second
        return out

    def term(self, joint: int, name: str) -> float:
        """Term ``name`` (a TERMS key or "total") at joint 1 or 2, in N·m."""
        return self._values[(joint, name)]


def recompute(state: ArmState) -> Derived:
    """The one recompute: torque split (lecture eqs. 11-13) and free-body diagrams (eqs. 1-10).

    Cached on the physics inputs (the result is immutable), so sessions that show
    the same arm state, such as a lecture's followers, share one computation.
    """
    return _recompute(state.params, state.q, state.qd, state.qdd)


@functools.lru_cache(maxsize=64)
def _recompute(
    params: ArmParams, q: tuple[float, float], qd: tuple[float, float], qdd: tuple[float, float]
) -> Derived:
    terms = torque_terms(params, q, qd, qdd)
    probe = torque_terms(params, q, _UNIT_QD1, _ZERO)
    return Derived(
        terms=terms,
        phi=(q[0], q[0] + q[1]),
        h=float(probe.centripetal[1]),
        inputs=(params, q, qd, qdd),
    )


_UNIT_QD1 = (1.0, 0.0)
_ZERO = (0.0, 0.0)
