"""Exercises for one student: per-student numbers, answer checking and plain-words feedback.

- Numeric: the answer is compared with ``torque_terms`` at the student's state,
  within ``NumericExercise.tolerance`` (the tolerance the lesson file writes); an
  answer that matches one of the lesson's ``mistakes`` gets that slip's feedback.
- Symbolic: the answer is read by ``app.features.lessons.expr`` (never eval, with bounds on
  its size, nesting and numbers), compared with the closed form from the core at
  random points with plain floats, and an answer that agrees there is confirmed
  equal by sympy in a child process with limits (``app.features.lessons.sandbox``). Call
  ``check_answer`` off the GUI thread for symbolic answers: it waits for the child.
- Choice: the right option is the one the core says is zero (non-zero, largest,
  smallest) at the step's state.

Randomised numbers come from a generator seeded by the student id, the lesson and
the step, so a reload shows the same arm and the same question.
"""

from __future__ import annotations

import hashlib
import html
import logging
import math
import random
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

from app.features.lessons import quantities as _q
from app.features.lessons.arm_quantities import describe_quantity, preset_quantities
from app.features.lessons.expr import (
    ARM_SYMBOL_NAMES,
    Expr,
    ExpressionError,
    expansion_size,
    parse_expression,
    symbol_latex,
)
from app.features.lessons.model import (
    ChoiceExercise,
    Exercise,
    Mistake,
    NumericExercise,
    Preset,
    Randomize,
    SymbolicExercise,
)
from app.features.lessons.render import math_html
from app.features.lessons.sandbox import TOO_COMPLEX
from app.physics import torque_terms
from app.state import param_input

__all__ = [
    "ExerciseInstance",
    "Feedback",
    "check_answer",
    "decide_choice",
    "instantiate",
    "numeric_mistake_names",
    "numeric_mistake_value",
    "numeric_mistake_values",
    "parse_number",
    "randomized_preset",
    "solution_html",
    "symbolic_equal",
]

log = logging.getLogger(__name__)

DEG = math.pi / 180.0
_TERM_TITLES = ("inertial", "coupling", "centripetal", "Coriolis", "gravity")
ZERO_RTOL = 1e-9
"""A choice value counts as zero when |v| <= ZERO_RTOL * (largest |v| among options, or 1)."""


def _seed(*parts: str) -> int:
    digest = hashlib.sha256("\x1f".join(parts).encode("utf-8")).digest()
    return int.from_bytes(digest[:8], "big")


def _draw(rng: random.Random, lo: float, hi: float, step: float) -> float:
    """A value on the grid lo, lo + step, ... <= hi (lo itself when the range is narrow)."""
    count = math.floor((hi - lo) / step + 1e-9)
    value = lo + step * rng.randint(0, count)
    return round(value, 10)


def randomized_preset(preset: Preset, spec: Randomize, student_id: str) -> Preset:
    """The preset with the ranged values drawn for ``student_id`` (deterministic)."""
    rng = random.Random(_seed("randomize", student_id))

    def joints(
        ranges: tuple[tuple[float, float] | None, ...] | None,
        current: tuple[float, ...],
        step: float,
        to_si: float,
    ) -> tuple[float, ...]:
        if ranges is None:
            return current
        out = []
        for rng_j, value in zip(ranges, current, strict=True):
            if rng_j is None:
                out.append(value)
            else:
                out.append(_draw(rng, rng_j[0], rng_j[1], step) * to_si)
        return tuple(out)

    q = joints(spec.q_deg, preset.q, spec.angle_step, DEG)
    qd = joints(spec.qd_rad_s, preset.qd, spec.rate_step, 1.0)
    qdd = joints(spec.qdd_rad_s2, preset.qdd, spec.rate_step, 1.0)
    changes = {name: _draw(rng, lo, hi, param_input(name).step) for name, (lo, hi) in spec.params}
    params = preset.params.replace(**changes) if changes else preset.params
    return preset.replace(q=q, qd=qd, qdd=qdd, params=params)


def decide_choice(ask: str, values: Sequence[float]) -> int:
    """Index of the one option that satisfies ``ask``; ValueError if none or several do."""
    scale = max([abs(v) for v in values] + [1.0])
    zero = [abs(v) <= ZERO_RTOL * scale for v in values]
    if ask in ("zero", "nonzero"):
        hits = [i for i, z in enumerate(zero) if z == (ask == "zero")]
        if len(hits) != 1:
            raise ValueError(f"{len(hits)} options are {ask.replace('non', 'non-')}, not exactly 1")
        return hits[0]
    if ask in ("largest", "smallest"):
        mags = [abs(v) for v in values]
        target = max(mags) if ask == "largest" else min(mags)
        hits = [i for i, m in enumerate(mags) if abs(m - target) <= 1e-6 * scale]
        if len(hits) != 1:
            raise ValueError(f"{len(hits)} options share the {ask} magnitude, not exactly 1")
        return hits[0]
    raise ValueError(f"unknown ask {ask!r}")


@dataclass(frozen=True)
class ExerciseInstance:
    """An exercise as one student sees it: the state, the expected value and the givens."""

    lesson_id: str
    step_index: int
    exercise: Exercise
    preset: Preset
    expected: float | None
    """Numeric: the core's value at ``preset``. None for the other kinds."""
    givens_html: str
    """The numbers a numeric exercise needs, as HTML (empty for the other kinds)."""
    slips: tuple[float | None, ...] = ()
    """Numeric: each of the exercise's ``mistakes`` evaluated at ``preset`` (None where
    one cannot be evaluated), worked out once so that checking needs no physics."""


def instantiate(
    exercise: Exercise, preset: Preset, lesson_id: str, step_index: int, student_id: str
) -> ExerciseInstance:
    """The student's version of an exercise (randomised numbers where the lesson asks)."""
    if isinstance(exercise, NumericExercise):
        if exercise.randomize is not None:
            preset = randomized_preset(
                preset, exercise.randomize, f"{student_id}|{lesson_id}|{step_index}"
            )
        value = preset_quantities(preset, (exercise.quantity,))[exercise.quantity]
        return ExerciseInstance(
            lesson_id,
            step_index,
            exercise,
            preset,
            value,
            givens_html(preset, exercise),
            numeric_mistake_values(exercise.mistakes, preset),
        )
    return ExerciseInstance(lesson_id, step_index, exercise, preset, None, "")


# --------------------------------------------------------------------------- mistakes

_BOX_NAMES = ("box_m", "box_w", "box_l", "box_h")


def numeric_mistake_names(preset: Preset) -> tuple[str, ...]:
    """Names a numeric exercise's ``mistakes`` formula may use at this preset: the arm's
    symbols, every quantity the preset can give, and the box's m, w, l, h on a box step.
    On another arm's step: its joint symbols (``theta1`` ... ``ddtheta{n}``) and its
    quantities (``app.features.lessons.arm_quantities``)."""
    if preset.arm is not None:
        from app.features.lessons.arm_quantities import arm_quantity_names, preset_arm

        arm = preset_arm(preset.arm)
        joints = tuple(f"{d}theta{i}" for d in ("", "d", "dd") for i in range(1, arm.n + 1))
        return (*joints, *arm_quantity_names(arm))
    quantities = [
        name for name, q in _q.QUANTITIES.items() if q.source != "box" or preset.box is not None
    ]
    box = _BOX_NAMES if preset.box is not None else ()
    return (*ARM_SYMBOL_NAMES, *quantities, *box)


def _mistake_env(preset: Preset, names: frozenset[str]) -> dict[str, float]:
    if preset.arm is not None:
        joints: dict[str, float] = {}
        for j, (q, qd, qdd) in enumerate(zip(preset.q, preset.qd, preset.qdd, strict=True)):
            joints.update({f"theta{j + 1}": q, f"dtheta{j + 1}": qd, f"ddtheta{j + 1}": qdd})
        wanted = tuple(n for n in names if n not in joints)
        joints.update(preset_quantities(preset, wanted))
        return joints
    params = preset.params.as_dict()
    env: dict[str, float] = {name: float(value) for name, value in params.items()}
    for j in (0, 1):
        env[f"theta{j + 1}"] = preset.q[j]
        env[f"dtheta{j + 1}"] = preset.qd[j]
        env[f"ddtheta{j + 1}"] = preset.qdd[j]
    if preset.box is not None:
        b = preset.box
        env.update(box_m=b.m, box_w=b.w, box_l=b.l, box_h=b.h)
    wanted = tuple(n for n in names if n in _q.QUANTITIES)
    env.update(_q.evaluate_quantities(preset, wanted))
    return env


def numeric_mistake_value(mistake: Mistake, preset: Preset) -> float | None:
    """The number a slip gives at ``preset`` (the student's drawn arm and state);
    None when it cannot be evaluated there."""
    return _safe_eval(mistake.tree, _mistake_env(preset, mistake.tree.names()))


def numeric_mistake_values(mistakes: Sequence[Mistake], preset: Preset) -> tuple[float | None, ...]:
    """``numeric_mistake_value`` of each slip, with the core evaluated once."""
    if not mistakes:
        return ()
    names = frozenset().union(*(m.tree.names() for m in mistakes))
    env = _mistake_env(preset, names)
    return tuple(_safe_eval(m.tree, env) for m in mistakes)


def symbolic_equal(ex: SymbolicExercise, tree: Expr) -> bool | None:
    """Whether ``tree`` equals the exercise's target at every test point (floats only);
    None when it cannot be evaluated at one of them."""
    for env in _points(ex.symbols):
        want = float(ex.expected_fn(*(env[s] for s in ex.symbols)))
        got = _safe_eval(tree, env)
        if got is None:
            return None
        if not math.isclose(got, want, rel_tol=1e-9, abs_tol=1e-12):
            return False
    return True


def _trees_equal(a: Expr, b: Expr, symbols: tuple[str, ...]) -> bool:
    for env in _points(symbols):
        x = _safe_eval(a, env)
        y = _safe_eval(b, env)
        if x is None or y is None or not math.isclose(x, y, rel_tol=1e-9, abs_tol=1e-12):
            return False
    return True


# --------------------------------------------------------------------------- givens


def _fmt(value: float, digits: int = 4) -> str:
    if abs(value) < 1e-12:  # round-off such as cos(90°)
        return "0"
    text = f"{value:.{digits}g}"
    if "e" in text:
        mantissa, exponent = text.split("e")
        return rf"{mantissa} \times 10^{{{int(exponent)}}}"
    return text


_PARAM_LATEX: dict[str, tuple[str, str]] = {
    "m1": ("m_{1}", r"\mathrm{kg}"),
    "m2": ("m_{2}", r"\mathrm{kg}"),
    "l1": ("l_{1}", r"\mathrm{m}"),
    "l2": ("l_{2}", r"\mathrm{m}"),
    "lc1": ("l_{c1}", r"\mathrm{m}"),
    "lc2": ("l_{c2}", r"\mathrm{m}"),
    "I1": ("I_{1}", r"\mathrm{kg\,m^{2}}"),
    "I2": ("I_{2}", r"\mathrm{kg\,m^{2}}"),
    "g": ("g", r"\mathrm{m/s^{2}}"),
}


def givens_html(preset: Preset, exercise: NumericExercise) -> str:
    """The numbers the exercise needs, as a compact table: Example 1's box for a box
    quantity, else the state (degrees and radians) and the arm's parameters."""
    if preset.arm is not None:
        return _arm_givens_html(preset)
    rows: list[str] = []
    if _q.QUANTITIES[exercise.quantity].source == "box" and preset.box is not None:
        b = preset.box
        cells = [
            f"<td>{math_html(latex)}</td>"
            for latex in (
                rf"m = {_fmt(b.m)}\,\mathrm{{kg}}",
                rf"w = {_fmt(b.w)}\,\text{{m}}",
                rf"l = {_fmt(b.l)}\,\text{{m}}",
                rf"h = {_fmt(b.h)}\,\text{{m}}",
            )
        ]
        return (
            '<table data-testid="exercise-givens" style="border-collapse:collapse;'
            'font-size:0.92em;margin:0.3em 0;"><tr>' + "".join(cells) + "</tr></table>"
        )
    cells = []
    for j, value in enumerate(preset.q, start=1):
        latex = rf"\theta_{{{j}}} = {_fmt(value / DEG)}^{{\circ}} = {_fmt(value)}\,\mathrm{{rad}}"
        cells.append(f"<td>{math_html(latex)}</td>")
    rows.append("<tr>" + "".join(cells) + "</tr>")
    for sym, values, unit in (
        (r"\dot{\theta}", preset.qd, r"\,\mathrm{rad/s}"),
        (r"\ddot{\theta}", preset.qdd, r"\,\mathrm{rad/s^{2}}"),
    ):
        cells = []
        for j, value in enumerate(values, start=1):
            cells.append(f"<td>{math_html(rf'{sym}_{{{j}}} = {_fmt(value)}{unit}')}</td>")
        rows.append("<tr>" + "".join(cells) + "</tr>")
    params = preset.params.as_dict()
    names = list(params)
    for k in range(0, len(names), 2):
        cells = []
        for name in names[k : k + 2]:
            sym, unit = _PARAM_LATEX[name]
            latex = sym + " = " + _fmt(params[name]) + r"\," + unit
            cells.append(f"<td>{math_html(latex)}</td>")
        rows.append("<tr>" + "".join(cells) + "</tr>")
    return (
        '<table data-testid="exercise-givens" style="border-collapse:collapse;'
        'font-size:0.92em;margin:0.3em 0;">' + "".join(rows) + "</table>"
    )


def _arm_givens_html(preset: Preset) -> str:
    """Another arm's step: its pose, rates and accelerations, and its links (m, l, l_c,
    I for a planar arm; else each link's mass, centroid distance from axis 1 and
    inertia about the parallel line through the centroid, at this pose)."""
    from app.features.lessons.arm_quantities import link_table, planar_links, preset_arm

    assert preset.arm is not None
    arm = preset_arm(preset.arm)
    rows: list[str] = []
    for dots, values in (("", preset.q), (r"\dot", preset.qd), (r"\ddot", preset.qdd)):
        cells = []
        for j, (value, link) in enumerate(zip(values, arm.links, strict=True), start=1):
            letter = rf"{dots}{{\theta}}" if link.revolute else rf"{dots}{{d}}"
            if not dots and link.revolute:
                latex = rf"{letter}_{{{j}}} = {_fmt(value / DEG)}^{{\circ}}"
            else:
                unit = ("rad" if link.revolute else "m") + {"": "", r"\dot": "/s"}.get(
                    dots, "/s^{2}"
                )
                latex = rf"{letter}_{{{j}}} = {_fmt(value)}\,\mathrm{{{unit}}}"
            cells.append(f"<td>{math_html(latex)}</td>")
        rows.append("<tr>" + "".join(cells) + "</tr>")
    planar = planar_links(arm)
    head: tuple[str, ...]
    units: tuple[str, ...]
    if planar is not None:
        head = ("m_i", "l_i", "l_{ci}", "I_i")
        units = (r"\mathrm{kg}", r"\mathrm{m}", r"\mathrm{m}", r"\mathrm{kg\,m^{2}}")
        table: tuple[tuple[float, ...], ...] = planar
    else:
        head = ("m_i", "r_i", "I_{i,b_1}")
        units = (r"\mathrm{kg}", r"\mathrm{m}", r"\mathrm{kg\,m^{2}}")
        table = link_table(arm, preset.q)
    header = (
        "<tr><td></td>"
        + "".join(
            "<td>" + math_html(h + r"\ (" + u + ")") + "</td>"
            for h, u in zip(head, units, strict=True)
        )
        + "</tr>"
    )
    body = "".join(
        f"<tr><td>link {i}</td>" + "".join(f"<td>{math_html(_fmt(v))}</td>" for v in row) + "</tr>"
        for i, row in enumerate(table, start=1)
    )
    note = (
        ""
        if planar is not None
        else '<div class="rdl-note">r<sub>i</sub>: the distance of link i\'s centroid from '
        "joint 1's axis; I<sub>i,b1</sub>: its inertia about the parallel line through its "
        "centroid, at this pose.</div>"
    )
    return (
        '<div data-testid="exercise-givens"><table style="border-collapse:collapse;'
        'font-size:0.92em;margin:0.3em 0;">' + "".join(rows) + "</table>"
        '<table style="border-collapse:collapse;font-size:0.92em;margin:0.3em 0;">'
        + header
        + body
        + "</table>"
        + note
        + "</div>"
    )


# --------------------------------------------------------------------------- feedback


@dataclass(frozen=True)
class Feedback:
    """The verdict on one answer: ``status`` and a message in plain words (HTML, escaped)."""

    status: Literal["correct", "wrong", "invalid"]
    html: str

    @property
    def correct(self) -> bool:
        return self.status == "correct"


def _say(status: Literal["correct", "wrong", "invalid"], *parts: str) -> Feedback:
    return Feedback(status, "".join(parts))


_UNIT_SUFFIX = re.compile(r"\s*(n\s*[·*.]?\s*m|nm|kg\s*[·*.]?\s*m\^?2|kg\s*m²)\s*$", re.IGNORECASE)
_NUMBER = re.compile(r"^[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?$")


def parse_number(text: str) -> float:
    """A typed number (``-4.5``, ``4,5``, ``1.2e3``, an optional ``N·m`` unit); ValueError else."""
    if not isinstance(text, str):
        raise ValueError("Type a number.")
    cleaned = _UNIT_SUFFIX.sub("", text.strip().replace("−", "-")).strip()
    if cleaned.count(",") == 1 and "." not in cleaned:
        cleaned = cleaned.replace(",", ".")
    if not cleaned:
        raise ValueError("Type a number first.")
    if len(cleaned) > 40 or not _NUMBER.match(cleaned):
        raise ValueError(
            f"“{text.strip()[:40]}” is not a number. Type digits with a decimal point, "
            "for example -3.25."
        )
    value = float(cleaned)
    if not math.isfinite(value):
        raise ValueError("That number is too large.")
    return value


MAX_ANSWER_LENGTH = 100_000
"""Longest answer text ``check_answer`` reads at all, in characters."""
CHECK_SECONDS = 0.9
"""How long one symbolic check may take in all, reading included (s)."""
_MAX_NUMBER_TEXT = 100


def check_answer(instance: ExerciseInstance, answer: str | int) -> Feedback:
    """Check one answer and say why; never raises, and returns within about a second.

    Reading and bounding the answer and comparing it at test points happen here, in
    bounded time; the one step that needs sympy (confirming that a symbolic answer
    equals its target) runs in a child process of ``app.features.lessons.sandbox`` with CPU
    and memory limits, so this call only waits on a pipe meanwhile. It may be called
    from any thread; the GUI calls it off its own thread for symbolic answers.
    """
    started = time.monotonic()
    try:
        if isinstance(answer, str) and len(answer) > MAX_ANSWER_LENGTH:
            return _say(
                "invalid",
                f"That answer is {len(answer):,} characters long; answers are at most "
                f"{MAX_ANSWER_LENGTH:,}.",
            )
        if not isinstance(answer, str | int) or isinstance(answer, bool):
            return _say("invalid", "Type an answer.")
        exercise = instance.exercise
        if isinstance(exercise, NumericExercise):
            return _check_numeric(instance, exercise, str(answer))
        if isinstance(exercise, SymbolicExercise):
            return _check_symbolic(exercise, str(answer), started + CHECK_SECONDS)
        return _check_choice(exercise, answer)
    except Exception:  # the verdict must never take the page down
        log.exception("checking an answer failed")
        return _say("invalid", "That answer could not be checked. Try writing it differently.")


def _check_numeric(instance: ExerciseInstance, ex: NumericExercise, answer: str) -> Feedback:
    latex, unit_text, _source = describe_quantity(instance.preset.arm, ex.quantity)
    if len(answer) > _MAX_NUMBER_TEXT:
        return _say("invalid", "That is not a number: type one number, for example -3.25.")
    try:
        value = parse_number(answer)
    except ValueError as exc:
        return _say("invalid", html.escape(str(exc)))
    expected = instance.expected
    assert expected is not None
    tolerance = ex.tolerance(expected)
    name = math_html(latex)
    unit = html.escape(unit_text)
    if abs(value - expected) <= tolerance:
        return _say("correct", f"Right: {name} = {_plain(expected)} {unit}.")
    slips = instance.slips
    if len(slips) != len(ex.mistakes):
        slips = numeric_mistake_values(ex.mistakes, instance.preset)
    # The nearest slip within its tolerance names the mistake.
    matches = [
        (abs(value - slip), k)
        for k, slip in enumerate(slips)
        if slip is not None and abs(value - slip) <= ex.tolerance(slip)
    ]
    if matches:
        mistake = ex.mistakes[min(matches)[1]]
        return _say(
            "wrong", f"Not yet: {html.escape(_plain(value))} {unit}. ", mistake.feedback_html
        )
    if abs(expected) > tolerance and abs(value + expected) <= tolerance:
        hint = (
            _sign_hint(ex.quantity)
            if instance.preset.arm is None
            else "Check the sign of each contribution against the joint's positive direction."
        )
        return _say("wrong", "The size is right but the sign is not. ", hint)
    if abs(expected) > tolerance and abs(value) > tolerance:
        ratio = value / expected
        if abs(ratio - 180.0 / math.pi) < 0.02 * ratio or abs(ratio - math.pi / 180.0) < 0.0005:
            return _say(
                "wrong",
                "It looks like degrees and radians got mixed up: the formulas need rad and rad/s.",
            )
    direction = "too large" if value > expected else "too small"
    return _say(
        "wrong",
        f"Not yet: {html.escape(_plain(value))} {unit} is {direction}. "
        "Check each contribution once more; the hint can help.",
    )


def _sign_hint(quantity: str) -> str:
    """Where to look for a wrong sign, in the quantity's own terms."""
    source = _q.QUANTITIES[quantity].source
    if source == "box":
        if quantity in ("box_Ixy", "box_Ixz", "box_Iyz"):
            return (
                "The exercise asks for the product of inertia itself, the integral of the "
                "two coordinates times dm; eq. (2) puts it into the tensor with a minus sign."
            )
        return "A moment of inertia is never negative."
    if quantity.startswith("f"):
        return (
            "Which way does this force push the link? Its components are along the base "
            "frame's x and y axes."
        )
    if quantity.startswith("vdot"):
        return (
            "Which way does the centroid accelerate? The components are along the base "
            "frame's x and y axes."
        )
    if quantity in ("H11", "H22"):
        return "A diagonal entry of H is never negative: check the sign of each term."
    if quantity.startswith("H"):
        return "Check the sign of each term."
    return "Positive means counter-clockwise: which way must the motor turn the link?"


def _plain(value: float) -> str:
    if abs(value) < 1e-12:  # round-off such as cos(90°)
        return "0"
    return f"{value:.4g}".replace("-", "−")


def _check_choice(ex: ChoiceExercise, answer: str | int) -> Feedback:
    try:
        index = int(answer)
    except (TypeError, ValueError):
        return _say("invalid", "Pick one of the options.")
    if not 0 <= index < len(ex.options):
        return _say("invalid", "Pick one of the options.")
    if index == ex.correct_index:
        return _say("correct", "Right.")
    value = ex.values[index]
    if ex.ask == "zero":
        why = f"that one is not zero here: it is {_plain(value)} at this state."
    elif ex.ask == "nonzero":
        why = "that one is zero at this state."
    else:
        why = f"its size here is {_plain(abs(value))}, which is not the {ex.ask}."
    return _say("wrong", "Not this one: " + html.escape(why))


# --------------------------------------------------------------------------- symbolic

# Ranges for the random test points: positive masses, lengths and inertias, any angle.
_SAMPLE_RANGES: dict[str, tuple[float, float]] = {
    "m1": (0.5, 3.0),
    "m2": (0.5, 3.0),
    "l1": (0.4, 1.6),
    "l2": (0.4, 1.6),
    "lc1": (0.1, 0.4),
    "lc2": (0.1, 0.4),
    "I1": (0.01, 0.3),
    "I2": (0.01, 0.3),
    "g": (3.0, 12.0),
    "theta1": (-3.0, 3.0),
    "theta2": (-3.0, 3.0),
    "dtheta1": (-2.0, 2.0),
    "dtheta2": (-2.0, 2.0),
    "ddtheta1": (-2.0, 2.0),
    "ddtheta2": (-2.0, 2.0),
}
_N_POINTS = 8
_SHIFT = 0.731
"""How far a symbol is moved to see whether a formula depends on it."""


def _points(symbols: tuple[str, ...]) -> list[dict[str, float]]:
    rng = random.Random(20240601)
    return [
        {name: rng.uniform(*_SAMPLE_RANGES[name]) for name in symbols} for _ in range(_N_POINTS)
    ]


def _safe_eval(node: Expr, env: dict[str, float]) -> float | None:
    try:
        value = node.evaluate(env)
    except (ArithmeticError, ValueError, TypeError):
        return None
    if isinstance(value, complex) or not math.isfinite(value):
        return None
    return float(value)


def _pretty_names(names: Sequence[str]) -> str:
    return ", ".join(math_html(symbol_latex(n)) for n in sorted(names))


def _expected_value(ex: SymbolicExercise, env: dict[str, float]) -> float | None:
    try:
        value = float(ex.expected_fn(*(env[s] for s in ex.symbols)))
    except (ArithmeticError, ValueError, TypeError):
        return None
    return value if math.isfinite(value) else None


def _depends(fn: Callable[[dict[str, float]], float | None], name: str, points: list) -> bool:
    """Whether ``fn`` changes when the symbol ``name`` alone is moved (decided numerically
    at the test points: sin^2 + cos^2 does not depend on its angle)."""
    for env in points[:4]:
        moved = dict(env)
        moved[name] = env[name] + _SHIFT
        a, b = fn(env), fn(moved)
        if a is None or b is None:
            continue
        if not math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12):
            return True
    return False


def _check_symbolic(ex: SymbolicExercise, answer: str, deadline: float) -> Feedback:
    try:
        tree = parse_expression(answer, ex.symbols)
    except ExpressionError as exc:
        return _say("invalid", html.escape(str(exc)))
    read_as = "We read your answer as " + math_html(tree.to_latex()) + ". "
    target = math_html(_q.target_latex(ex.target))
    points = _points(ex.symbols)
    ratios: list[float] = []
    agree = True
    for env in points:
        want = _expected_value(ex, env)
        got = _safe_eval(tree, env)
        if got is None:
            return _say(
                "wrong",
                read_as,
                "It cannot be evaluated for some valid arms (a division by zero, the "
                "square root of a negative number or a number too large).",
            )
        if want is None or not math.isclose(got, want, rel_tol=1e-9, abs_tol=1e-12):
            agree = False
        if want:
            ratios.append(got / want)
    if not agree:
        return _symbolic_hint(ex, tree, read_as, target, points, ratios)
    from app.features.lessons.sandbox import Verdict, get_pool

    expected_srepr = ex.expected_srepr or _srepr(ex.expected)
    verdict = get_pool().equivalent(
        answer, ex.symbols, expected_srepr, deadline=deadline, cost=expansion_size(tree)
    )
    if verdict is Verdict.EQUAL:
        return _say("correct", read_as, f"Right: that is {target}.")
    if verdict is Verdict.DIFFERENT:
        return _say(
            "wrong",
            read_as,
            f"It agrees with {target} at the test points, but it is not equal to it for "
            "every arm. Try the hint.",
        )
    if verdict is Verdict.BUSY:
        return _say("invalid", read_as, "The checker is busy: press Check again in a moment.")
    return _say("invalid", read_as, html.escape(TOO_COMPLEX.capitalize()) + ".")


def _srepr(expected: Any) -> str:
    import sympy  # only for an exercise built without the loader

    return str(sympy.srepr(expected))


def _symbolic_hint(
    ex: SymbolicExercise,
    tree: Expr,
    read_as: str,
    target: str,
    points: list[dict[str, float]],
    ratios: list[float],
) -> Feedback:
    """Why a formula that differs from the target at the test points is wrong."""
    for mistake in ex.mistakes:
        if _trees_equal(tree, mistake.tree, ex.symbols):
            return _say("wrong", read_as, mistake.feedback_html)
    if ratios and len(ratios) == len(points):
        if all(math.isclose(r, -1.0, rel_tol=1e-9) for r in ratios):
            return _say("wrong", read_as, "It is the right expression with the wrong sign.")
        if all(math.isclose(r, ratios[0], rel_tol=1e-9) for r in ratios):
            factor = _plain(ratios[0])
            return _say(
                "wrong", read_as, f"It is {html.escape(factor)} times {target}: check the factors."
            )

    def answer_fn(env: dict[str, float]) -> float | None:
        return _safe_eval(tree, env)

    def target_fn(env: dict[str, float]) -> float | None:
        return _expected_value(ex, env)

    # Dependence is decided on the values, not on the names that are written.
    names = sorted(tree.names())
    extra = [
        n for n in names if _depends(answer_fn, n, points) and not _depends(target_fn, n, points)
    ]
    if extra:
        return _say(
            "wrong",
            read_as,
            f"It depends on {_pretty_names(extra)}, but {target} does not depend on "
            f"{'it' if len(extra) == 1 else 'them'}.",
        )
    missing = [
        n
        for n in ex.symbols
        if _depends(target_fn, n, points) and not _depends(answer_fn, n, points)
    ]
    if missing:
        return _say(
            "wrong",
            read_as,
            f"{target} depends on {_pretty_names(missing)}, but your formula does not.",
        )
    return _say(
        "wrong",
        read_as,
        f"It uses the right symbols but is not equal to {target}. Try the hint.",
    )


# --------------------------------------------------------------------------- solutions


def solution_html(instance: ExerciseInstance) -> str:
    """The lesson's worked solution plus the answer from the core, for "Show solution"."""
    ex = instance.exercise
    parts = [ex.solution_html]
    if isinstance(ex, NumericExercise) and instance.preset.arm is not None:
        assert instance.expected is not None
        latex, unit, _source = describe_quantity(instance.preset.arm, ex.quantity)
        parts.append(
            "<p>"
            + math_html(rf"{latex} = {_fmt(instance.expected)}\,\mathrm{{{_unit(unit)}}}")
            + "</p>"
        )
    elif isinstance(ex, NumericExercise):
        assert instance.expected is not None
        quantity = _q.QUANTITIES[ex.quantity]
        p = instance.preset
        terms = torque_terms(p.params, p.q, p.qd, p.qdd)
        parts.append(
            "<p>"
            + math_html(
                rf"{quantity.latex} = {_fmt(instance.expected)}\,\mathrm{{{_unit(quantity.unit)}}}"
            )
            + "</p>"
        )
        if ex.quantity.startswith("tau"):
            j = int(ex.quantity[-1]) - 1
            values = [float(getattr(terms, t)[j]) for t in _q.TERM_KEYS]
            scale = max([abs(v) for v in values] + [1.0])
            pieces = []
            for k, (name, value) in enumerate(zip(_TERM_TITLES, values, strict=True)):
                if abs(value) < 1e-12 * scale:
                    value = 0.0  # round-off, e.g. cos(90°)
                sign = "-" if value < 0 else "+"
                number = rf"\underbrace{{{_fmt(abs(value))}}}_{{\text{{{name}}}}}"
                if k == 0:
                    pieces.append(("-" if value < 0 else "") + number)
                else:
                    pieces.append(f" {sign} {number}")
            parts.append(
                "<p>" + math_html(rf"\tau_{{{j + 1}}} = " + "".join(pieces), display=True) + "</p>"
            )
    elif isinstance(ex, SymbolicExercise):
        parts.append(math_html(ex.expected_latex, display=True))
    else:
        option = ex.options[ex.correct_index]
        parts.append(f"<p>The answer is: {option.label_html}</p>")
        rows = "".join(
            f"<li>{o.label_html}: {html.escape(_plain(v))}</li>"
            for o, v in zip(ex.options, ex.values, strict=True)
        )
        parts.append(f"<p>The values at this state, from the core:</p><ul>{rows}</ul>")
    return "".join(parts)


def _unit(unit: str) -> str:
    return {"N·m": r"N\,m", "kg·m²": r"kg\,m^{2}", "N": "N", "kg": "kg", "m": "m"}.get(unit, unit)
