"""The validated, immutable form of a lesson, as the loader builds it from a file.

Inside, everything is SI and radians (``q``, ``qd``, ``qdd``). Lesson files use the
units of the app's sliders and say so in their field names: ``q_deg`` in degrees,
``qd_rad_s`` in rad/s and ``qdd_rad_s2`` in rad/s^2.
Rendered HTML is stored next to the source text so that nothing is converted
while a student is clicking.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

from app.physics import TERM_NAMES, ArmParams
from app.physics.interpretation import PRESETS

__all__ = [
    "ALL_TERMS",
    "INTERPRETATION_PRESETS",
    "ROUND_OFF",
    "VIEWS",
    "BoxSpec",
    "ChoiceExercise",
    "ChoiceOption",
    "Exercise",
    "Lesson",
    "LessonPlace",
    "Mistake",
    "NumericExercise",
    "Preset",
    "Randomize",
    "Step",
    "SymbolicExercise",
]

ALL_TERMS: tuple[str, ...] = tuple(TERM_NAMES)
"""Names a preset may list in ``terms``: the five groups (the app always shows the total)."""

INTERPRETATION_PRESETS: tuple[str, ...] = PRESETS
"""Term-interpretation presets; a step shows one with ``view = "interpretation:<name>"``."""

ROUND_OFF = 1e-9
"""Smallest tolerance of a numeric exercise (absolute): the core's round-off."""

VIEWS: tuple[str, ...] = (
    "arm",
    "fbd",
    "inertia_box",
    *(f"interpretation:{name}" for name in INTERPRETATION_PRESETS),
)
"""Every view a step may ask for."""


@dataclass(frozen=True)
class BoxSpec:
    """The uniform box of Example 1: mass m (kg) and sides w (x), l (y), h (z) in metres."""

    m: float
    w: float
    l: float  # noqa: E741 - the lecture's name for the side along y
    h: float


@dataclass(frozen=True)
class Preset:
    """The scene a step sets up: state (rad, rad/s, rad/s^2), arm, view and visible terms.

    ``arm`` names a shipped robot (``planar3``, ``elbow3`` ...) for a step shown in the
    robot room: then q, qd and qdd have one entry per joint of that arm, ``params``
    is the lecture arm's default (unused) and the view is ``arm``. None: the
    lecture's 2-link arm, with ``params``.
    """

    q: tuple[float, ...]
    qd: tuple[float, ...]
    qdd: tuple[float, ...]
    params: ArmParams
    view: str
    terms: tuple[str, ...]
    box: BoxSpec | None = None
    arm: str | None = None

    def replace(self, **changes: Any) -> Preset:
        """A copy with some fields changed (values must already be valid)."""
        values = {name: getattr(self, name) for name in self.__dataclass_fields__}
        values.update(changes)
        return Preset(**values)


@dataclass(frozen=True)
class Randomize:
    """Per-student ranges for an exercise's numbers; each value is [low, high].

    Values are in the file's units (degrees, rad/s, rad/s^2, SI parameters) and are
    drawn on a grid: ``angle_step`` degrees (default 5), ``rate_step`` rad/s or rad/s^2
    (0.5), and each parameter on the step of its number box in the app, so that what
    the boxes show is exactly what the exercise uses.
    ``None`` in a joint slot keeps the preset's value for that joint.
    """

    q_deg: tuple[tuple[float, float] | None, ...] | None = None
    qd_rad_s: tuple[tuple[float, float] | None, ...] | None = None
    qdd_rad_s2: tuple[tuple[float, float] | None, ...] | None = None
    params: tuple[tuple[str, tuple[float, float]], ...] = ()
    angle_step: float = 5.0
    rate_step: float = 0.5


@dataclass(frozen=True)
class Mistake:
    """A slip the lesson's author expects, and what a student who makes it is told.

    Numeric exercise: ``expr`` is a formula in the arm's symbols (``m1`` ... ``ddtheta2``,
    at the student's own drawn state), the quantity names (``tau1``, ``coriolis1``,
    ``H12`` ..., from the core at that state) and, for a box step, ``box_m``,
    ``box_w``, ``box_l``, ``box_h``; its value is the number the slip gives. An answer
    within the exercise's tolerance of that value (and not of the right one) gets
    ``feedback_html``.
    Symbolic exercise: ``expr`` is a formula in the exercise's symbols; an answer
    equal to it as a function (at the checker's test points) gets ``feedback_html``.
    """

    expr: str
    feedback_html: str
    tree: Any = field(compare=False, repr=False)
    """``expr`` read by ``app.features.lessons.expr.parse_expression``."""


@dataclass(frozen=True)
class NumericExercise:
    """Predict one quantity (e.g. ``tau2``) at the step's state; checked against the core."""

    kind: Literal["numeric"]
    prompt_html: str
    hints_html: tuple[str, ...]
    solution_html: str
    quantity: str
    tolerance_rel: float
    tolerance_abs: float
    randomize: Randomize | None
    expected: float
    """The core's value at the base preset (before per-student randomisation)."""
    mistakes: tuple[Mistake, ...] = ()
    """Expected slips, checked in order after the right answer (see ``Mistake``)."""

    def tolerance(self, expected: float) -> float:
        """How far an answer may be from ``expected`` and still count (see lessons/README.md):
        the larger of ``tolerance_abs`` and ``tolerance_rel * |expected|``, never below
        ``ROUND_OFF`` so that a right 0 is not refused for the core's round-off."""
        return max(self.tolerance_abs, self.tolerance_rel * abs(expected), ROUND_OFF)


@dataclass(frozen=True)
class SymbolicExercise:
    """Type a closed-form entry (``H12``, ``h``, ``G2`` ...) as a formula."""

    kind: Literal["symbolic"]
    prompt_html: str
    hints_html: tuple[str, ...]
    solution_html: str
    target: str
    symbols: tuple[str, ...]
    expected_latex: str
    expected_names: frozenset[str]
    expected: Any = field(compare=False, repr=False)
    """The sympy expression from ``app.physics.symbolic.closed_form_2dof()``."""
    expected_fn: Any = field(compare=False, repr=False)
    """``expected`` as a plain float function of the symbols in ``symbols`` order."""
    expected_srepr: str = field(default="", compare=False, repr=False)
    """``sympy.srepr(expected)``: how the checker's child process rebuilds ``expected``."""
    mistakes: tuple[Mistake, ...] = ()
    """Expected slips, matched by equality as functions (see ``Mistake``)."""


@dataclass(frozen=True)
class ChoiceOption:
    """One option: its rendered label and the quantity the core evaluates for it."""

    label_html: str
    quantity: str


@dataclass(frozen=True)
class ChoiceExercise:
    """Pick the option whose quantity is zero (or non-zero, largest, smallest) at the state."""

    kind: Literal["choice"]
    prompt_html: str
    hints_html: tuple[str, ...]
    solution_html: str
    ask: Literal["zero", "nonzero", "largest", "smallest"]
    options: tuple[ChoiceOption, ...]
    values: tuple[float, ...]
    """Each option's value at the preset's state, by the core."""
    correct_index: int
    """Index into ``options``, decided by the core from ``values``."""


Exercise = NumericExercise | SymbolicExercise | ChoiceExercise


@dataclass(frozen=True)
class Step:
    """One screen of a lesson: title, rendered text, preset and an optional exercise."""

    title: str
    text: str
    html: str
    preset: Preset
    exercise: Exercise | None


@dataclass(frozen=True)
class Lesson:
    """A lesson file: ``number`` and ``name`` come from the file name ``NN_name.toml``."""

    number: int
    name: str
    title: str
    summary: str
    steps: tuple[Step, ...]
    path: str

    @property
    def lesson_id(self) -> str:
        """The file's stem, e.g. ``03_inertia``; the key used in the progress store."""
        return f"{self.number:02d}_{self.name}"


@dataclass(frozen=True)
class LessonPlace:
    """Where a student is, carried across an arm switch: a step on another arm opens
    the robot room there, and a step on the lecture arm brings the 2-link house back."""

    lesson_id: str
    step_index: int
    student_id: str
    storage_ok: bool = True
    """Whether the browser keeps its id in local storage (else a reload starts afresh)."""
