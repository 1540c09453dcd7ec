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
range per joint) or ``choice``, read by the same readers as on the lecture arm
(``exercise_files``) with this arm's quantity names (``arm_quantity_reader``) and
ranges (``read_arm_randomize``); a symbolic exercise needs the lecture arm's closed
form and is refused. Every value must be one the room's sliders can show.

The loader calls these readers with its own ``_Reader``, so each problem is reported
as ``file: step N: field: message``.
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
)
from app.features.lessons.model import (
    ALL_TERMS,
    Preset,
    Randomize,
)
from app.physics import ArmParams

__all__ = ["ARM_PRESET_KEYS", "arm_quantity_reader", "read_arm_preset", "read_arm_randomize"]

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


def arm_quantity_reader(arm_name: str) -> Callable[[Any], str]:
    """The reader of a quantity name on arm ``arm_name`` (``app.features.lessons.
    arm_quantities``), for the exercise readers of ``exercise_files``."""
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


def read_arm_randomize(r: Any, raw: Any, preset: Preset) -> Randomize | None:
    """``[steps.exercise.randomize]`` on another arm: one range per joint, no parameters."""
    from app.features.lessons.exercise_files import joint_ranges
    from app.features.lessons.exercises import randomized_preset
    from app.features.lessons.presets import _positive

    field = "exercise.randomize"
    assert preset.arm is not None
    n = len(preset.q)
    if not isinstance(raw, dict):
        r.error(field, f"expected a table, got {type(raw).__name__}")
        return None

    def ranges(value: Any) -> tuple[tuple[float, float] | None, ...]:
        return joint_ranges(value, n)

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
