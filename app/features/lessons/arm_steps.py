"""Lesson steps on another serial arm: ``arm = "planar3"`` in a step's preset.

Such a step is shown in the robot room (app.features.robot) with the arm live, and its
exercise asks about that arm (``app.features.lessons.arm_quantities``). The file's fields keep
their units in their names and have one entry per joint::

    [steps.preset]
    arm = "planar3"              # a shipped robot of revolute joints
    q_deg = [30, 45, -30]        # one angle per joint, degrees
    qd_rad_s = [1.0, 0.0, 0.5]   # rad/s (optional, zeros)
    qdd_rad_s2 = [0, 0, 0]       # rad/s^2 (optional, zeros)
    terms = ["centripetal"]      # optional, as for the lecture arm

Exercises are ``numeric`` (any quantity of the arm; ``randomize`` draws the joints, one
range per joint) or ``choice``; a symbolic exercise needs the lecture arm's closed form
and is refused here. Every value must be one the room's sliders can show.

The loader (app.features.lessons.loader) calls these readers with its own ``_Reader``, so each
problem is reported as ``file: step N: field: message``.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable
from typing import Any

from app.features.lessons.arm_quantities import (
    arm_quantity,
    arm_quantity_names,
    preset_arm,
    preset_quantities,
)
from app.features.lessons.model import (
    ALL_TERMS,
    ChoiceExercise,
    ChoiceOption,
    NumericExercise,
    Preset,
    Randomize,
)
from app.physics import ArmParams

__all__ = ["ARM_PRESET_KEYS", "read_arm_exercise", "read_arm_preset"]

ARM_PRESET_KEYS = ("arm", "view", "q_deg", "qd_rad_s", "qdd_rad_s2", "terms")
"""The fields a preset that names an arm may have."""
_DEG = math.pi / 180.0
_JOINTS = (("q", "q_deg", _DEG), ("qd", "qd_rad_s", 1.0), ("qdd", "qdd_rad_s2", 1.0))
_RANDOMIZE_KEYS = ("q_deg", "qd_rad_s", "qdd_rad_s2", "angle_step", "rate_step")


def _specs(arm_name: str) -> dict[str, Any]:
    from app.features.robot.model import joint_specs

    return {spec.key: spec for spec in joint_specs(preset_arm(arm_name))}


def _arm_name(value: Any) -> str:
    from app.features.lessons.reading import _Bad
    from app.robots import robot_names

    names = robot_names(include_extra=False)
    if not isinstance(value, str) or value not in names:
        shown = repr(value)[:40]
        close = difflib.get_close_matches(str(value), names, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise _Bad(f"unknown arm {shown}{hint}; shipped arms: {', '.join(names)}")
    arm = preset_arm(value)
    if any(kind == "prismatic" for kind in arm.joint_types):
        raise _Bad(
            f"{value} has a prismatic joint; lesson steps take arms of revolute joints "
            "(their fields are in degrees and rad/s)"
        )
    return value


def _vector(n: int) -> Callable[[Any], tuple[float, ...]]:
    from app.features.lessons.reading import _Bad, _number

    def parse(value: Any) -> tuple[float, ...]:
        if not isinstance(value, list) or len(value) != n:
            got = f"{len(value)} numbers" if isinstance(value, list) else type(value).__name__
            raise _Bad(f"expected {n} numbers, one per joint, got {got}")
        out = []
        for index, item in enumerate(value):
            try:
                out.append(_number(item))
            except _Bad as exc:
                raise _Bad(f"item {index + 1}: {exc}") from None
        return tuple(out)

    return parse


def _within_sliders(r: Any, preset: Preset, prefix: str) -> bool:
    """Every joint value must be one the room's own sliders can show."""
    assert preset.arm is not None
    specs = _specs(preset.arm)
    ok = True
    for group, field, to_file in _JOINTS:
        for index, value in enumerate(getattr(preset, group)):
            spec = specs[f"{group}{index + 1}"]
            try:  # the room's own check of a slider value (app.inputs.NumberInput)
                spec.check_display(round(value / to_file, 9))
            except ValueError as exc:
                r.error(f"{prefix}.{field}", f"joint {index + 1}: {exc}")
                ok = False
    return ok


def read_arm_preset(r: Any, raw: dict[str, Any]) -> Preset | None:
    """A preset that names an arm; None (errors recorded on ``r``) when it is not valid."""
    from app.features.lessons.presets import _terms

    r.unknown_keys("preset.", raw, ARM_PRESET_KEYS)
    name = r.attempt("preset.arm", _arm_name, raw["arm"])
    if name is None:
        return None
    n = preset_arm(name).n
    ok = True
    values: dict[str, tuple[float, ...]] = {}
    for group, field, to_si in _JOINTS:
        if field not in raw:
            values[group] = (0.0,) * n
            continue
        parsed = r.attempt(f"preset.{field}", _vector(n), raw[field])
        if parsed is None:
            ok = False
            continue
        values[group] = tuple(v * to_si for v in parsed)
    view = raw.get("view", "arm")
    if view != "arm":
        r.error("preset.view", f"a step on another arm shows the arm view (got {str(view)[:40]!r})")
        ok = False
    terms = ALL_TERMS
    if "terms" in raw:
        parsed_terms = r.attempt("preset.terms", _terms, raw["terms"])
        ok = ok and parsed_terms is not None
        terms = parsed_terms or ALL_TERMS
    if not ok:
        return None
    preset = Preset(
        q=values["q"],
        qd=values["qd"],
        qdd=values["qdd"],
        params=ArmParams.default(),
        view="arm",
        terms=terms,
        arm=name,
    )
    return preset if _within_sliders(r, preset, "preset") else None


def _arm_quantity_name(arm_name: str) -> Callable[[Any], str]:
    from app.features.lessons.reading import _Bad, _text

    arm = preset_arm(arm_name)

    def parse(value: Any) -> str:
        name = _text(value)
        if arm_quantity(arm, name) is None:
            names = arm_quantity_names(arm)
            close = difflib.get_close_matches(name, names, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise _Bad(
                f"unknown quantity {name[:40]!r} for {arm_name} ({arm.n} joints){hint}; "
                "use tau{i}, inertial{i} ... gravity{i}, H{ij}, C{i}, G{i}, h{ijk}, "
                "c{i}_{jk} (j <= k) or link{i}_m, link{i}_r1, link{i}_I1"
            )
        return name

    return parse


def read_arm_exercise(
    r: Any,
    raw: dict[str, Any],
    preset: Preset,
    kind: str,
    prompt: str | None,
    hints: tuple[str, ...],
    solution: str | None,
    n_errors: int,
) -> NumericExercise | ChoiceExercise | None:
    """The exercise of a step on another arm (numeric or choice)."""
    assert preset.arm is not None
    if kind == "symbolic":
        r.error(
            "exercise.kind",
            "a symbolic exercise needs the lecture arm's closed form; on another arm use "
            "numeric or choice",
        )
        return None
    if kind == "numeric":
        return _numeric(r, raw, preset, prompt, hints, solution, n_errors)
    return _choice(r, raw, preset, prompt, hints, solution, n_errors)


def _numeric(
    r: Any,
    raw: dict[str, Any],
    preset: Preset,
    prompt: str | None,
    hints: tuple[str, ...],
    solution: str | None,
    n_errors: int,
) -> NumericExercise | None:
    from dataclasses import replace

    from app.features.lessons.exercise_files import _read_mistakes, _tolerance
    from app.features.lessons.reading import DEFAULT_TOLERANCE_ABS, DEFAULT_TOLERANCE_REL

    assert preset.arm is not None
    if "quantity" not in raw:
        r.error("exercise.quantity", "missing; for example tau2, H11 or h211")
        return None
    quantity = r.attempt("exercise.quantity", _arm_quantity_name(preset.arm), raw["quantity"])
    tol_rel: float | None = 0.0
    tol_abs: float | None = 0.0
    if "tolerance_rel" not in raw and "tolerance_abs" not in raw:
        tol_rel, tol_abs = DEFAULT_TOLERANCE_REL, DEFAULT_TOLERANCE_ABS
    if "tolerance_rel" in raw:
        tol_rel = r.attempt("exercise.tolerance_rel", _tolerance, raw["tolerance_rel"], 0.5)
    if "tolerance_abs" in raw:
        tol_abs = r.attempt("exercise.tolerance_abs", _tolerance, raw["tolerance_abs"], 1e6)
    randomize = None
    if "randomize" in raw:
        randomize = _read_randomize(r, raw["randomize"], preset)
    if len(r.errors) > n_errors or quantity is None or prompt is None or solution is None:
        return None
    assert tol_rel is not None and tol_abs is not None
    expected = preset_quantities(preset, (quantity,))[quantity]
    exercise = NumericExercise(
        kind="numeric",
        prompt_html=prompt,
        hints_html=hints,
        solution_html=solution,
        quantity=quantity,
        tolerance_rel=tol_rel,
        tolerance_abs=tol_abs,
        randomize=randomize,
        expected=expected,
    )
    if "mistakes" not in raw:
        return exercise
    from app.features.lessons.exercises import numeric_mistake_names, numeric_mistake_value

    mistakes = _read_mistakes(r, raw["mistakes"], numeric_mistake_names(preset))
    if mistakes is None:
        return None
    tolerance = exercise.tolerance(expected)
    for index, mistake in enumerate(mistakes):
        value = numeric_mistake_value(mistake, preset)
        where = f"exercise.mistakes[{index + 1}].expr"
        if value is None:
            r.error(where, f"{mistake.expr!r} cannot be evaluated at the step's preset")
            return None
        if abs(value - expected) <= tolerance:
            r.error(
                where,
                f"{mistake.expr!r} gives {value:.6g}, within the tolerance of the right "
                f"answer {expected:.6g} at the step's preset",
            )
            return None
    return replace(exercise, mistakes=mistakes)


def _read_randomize(r: Any, raw: Any, preset: Preset) -> Randomize | None:
    from app.features.lessons.exercises import randomized_preset
    from app.features.lessons.presets import _positive
    from app.features.lessons.reading import _Bad, _range

    field = "exercise.randomize"
    assert preset.arm is not None
    n = len(preset.q)
    if not isinstance(raw, dict):
        r.error(field, f"expected a table, got {type(raw).__name__}")
        return None

    def ranges(value: Any) -> tuple[tuple[float, float] | None, ...]:
        if not isinstance(value, list) or len(value) != n:
            raise _Bad(f"expected {n} ranges, one per joint ([low, high] or [] to keep)")
        out: list[tuple[float, float] | None] = []
        for index, item in enumerate(value):
            if item == []:
                out.append(None)
                continue
            try:
                out.append(_range(item))
            except _Bad as exc:
                raise _Bad(f"joint {index + 1}: {exc}") from None
        return tuple(out)

    n_errors = len(r.errors)
    kwargs: dict[str, Any] = {}
    for key, value in raw.items():
        where = f"{field}.{key}"
        if key in ("q_deg", "qd_rad_s", "qdd_rad_s2"):
            kwargs[key] = r.attempt(where, ranges, value)
        elif key in ("angle_step", "rate_step"):
            kwargs[key] = r.attempt(where, _positive, value)
        else:
            close = difflib.get_close_matches(key, _RANDOMIZE_KEYS, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            r.error(
                where,
                f"unknown field{hint}; on another arm only the joints are drawn: "
                f"{', '.join(_RANDOMIZE_KEYS)}",
            )
    if len(r.errors) > n_errors:
        return None
    spec = Randomize(**kwargs)
    for name, step, slider in (
        ("angle_step", spec.angle_step, 1.0),
        ("rate_step", spec.rate_step, 0.1),
    ):
        ratio = step / slider
        if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):
            r.error(
                f"{field}.{name}", f"must be a multiple of the slider step {slider:g}, got {step:g}"
            )
            return None
    for corner in (0, 1):
        values: dict[str, tuple[float, ...]] = {}
        for group, key, to_si in _JOINTS:
            spans = getattr(spec, key)
            if spans is None:
                continue
            current = list(getattr(preset, group))
            for j, span in enumerate(spans):
                if span is not None:
                    current[j] = span[corner] * to_si
            values[group] = tuple(current)
        if values and not _within_sliders(r, preset.replace(**values), field):
            return None
    randomized_preset(preset, spec, "probe")
    return spec


def _choice(
    r: Any,
    raw: dict[str, Any],
    preset: Preset,
    prompt: str | None,
    hints: tuple[str, ...],
    solution: str | None,
    n_errors: int,
) -> ChoiceExercise | None:
    from app.features.lessons.exercise_files import _ASKS
    from app.features.lessons.exercises import decide_choice
    from app.features.lessons.reading import _text
    from app.features.lessons.render import render_inline

    assert preset.arm is not None
    ask: Any = raw.get("ask")
    if ask not in _ASKS:
        got = "missing" if ask is None else f"got {str(ask)[:40]!r}"
        r.error("exercise.ask", f"{got}; use one of {', '.join(_ASKS)}")
    options_raw = raw.get("options")
    options: list[ChoiceOption] = []
    if not isinstance(options_raw, list) or not 2 <= len(options_raw) <= 8:
        r.error(
            "exercise.options", "expected a list of 2 to 8 options ([[steps.exercise.options]])"
        )
    else:
        parse_quantity = _arm_quantity_name(preset.arm)
        for index, item in enumerate(options_raw):
            where = f"exercise.options[{index + 1}]"
            if not isinstance(item, dict):
                r.error(
                    where, f"expected a table with label and quantity, got {type(item).__name__}"
                )
                continue
            r.unknown_keys(where + ".", item, ("label", "quantity"))
            label = None
            if item.get("label") is None:
                r.error(where + ".label", "missing")
            else:
                text = r.attempt(where + ".label", _text, item["label"])
                if text is not None:
                    label = r.attempt(where + ".label", render_inline, text)
            if "quantity" not in item:
                r.error(where + ".quantity", "missing")
                continue
            quantity = r.attempt(where + ".quantity", parse_quantity, item["quantity"])
            if label is not None and quantity is not None:
                options.append(ChoiceOption(label, quantity))
        names = [o.quantity for o in options]
        if len(set(names)) != len(names):
            r.error("exercise.options", "two options use the same quantity")
    if len(r.errors) > n_errors or prompt is None or solution is None:
        return None
    names_t = tuple(o.quantity for o in options)
    found = preset_quantities(preset, names_t)
    values = tuple(found[n] for n in names_t)
    try:
        correct = decide_choice(ask, values)
    except ValueError as exc:
        shown = ", ".join(f"{n} = {v:.6g}" for n, v in zip(names_t, values, strict=True))
        r.error("exercise.options", f"{exc} at the step's state ({shown})")
        return None
    return ChoiceExercise(
        kind="choice",
        prompt_html=prompt,
        hints_html=hints,
        solution_html=solution,
        ask=ask,
        options=tuple(options),
        values=values,
        correct_index=correct,
    )
