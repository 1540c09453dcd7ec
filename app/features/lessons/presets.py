"""A step's ``[steps.preset]``: the state, the arm, the view, the terms and the box, checked
against what the app's own sliders and boxes can show."""

from __future__ import annotations

import difflib
from collections.abc import Callable
from typing import Any

from app.features.lessons.model import (
    ALL_TERMS,
    VIEWS,
    BoxSpec,
    Preset,
)
from app.features.lessons.reading import (
    DEG,
    _Bad,
    _number,
    _pair,
    _Reader,
    _text,
    _text_list,
    _type_name,
)
from app.physics import ArmParams

# --------------------------------------------------------------------------- preset


_PRESET_KEYS = ("view", "q_deg", "qd_rad_s", "qdd_rad_s2", "params", "terms", "box")


def _default_preset() -> Preset:
    return Preset(
        q=(0.0, 0.0),
        qd=(0.0, 0.0),
        qdd=(0.0, 0.0),
        params=ArmParams.default(),
        view="arm",
        terms=ALL_TERMS,
        box=None,
    )


def _read_preset(r: _Reader, raw: Any) -> Preset | None:
    if not isinstance(raw, dict):
        r.error("preset", f"expected a table, got {_type_name(raw)}")
        return None
    if "arm" in raw and raw["arm"] != "lecture2":  # another arm: the robot room
        from app.features.lessons.arm_steps import read_arm_preset

        return read_arm_preset(r, raw)
    r.unknown_keys("preset.", raw, (*_PRESET_KEYS, "arm"))
    base = _default_preset()
    ok = True

    def get(key: str, parse: Callable[[Any], Any], default: Any) -> Any:
        nonlocal ok
        if key not in raw:
            return default
        value = r.attempt(f"preset.{key}", parse, raw[key])
        if value is None:
            ok = False
            return default
        return value

    view = get("view", _view, base.view)
    q_deg = get("q_deg", _pair, (0.0, 0.0))
    qd = get("qd_rad_s", _pair, (0.0, 0.0))
    qdd = get("qdd_rad_s2", _pair, (0.0, 0.0))
    terms = get("terms", _terms, base.terms)
    params = base.params
    if "params" in raw:
        parsed = _read_params(r, raw["params"], "preset.params", base.params)
        if parsed is None:
            ok = False
        else:
            params = parsed
    box = None
    if "box" in raw:
        box = _read_box(r, raw["box"])
        ok = ok and box is not None
    if ok and view == "inertia_box" and box is None:
        r.error("preset.box", "the inertia_box view needs a box: [steps.preset.box] m, w, l, h")
        ok = False
    if ok and box is not None and view != "inertia_box":
        r.error("preset.box", f"a box is only shown by the inertia_box view (view is {view!r})")
        ok = False
    if not ok:
        return None
    preset = Preset(
        q=(q_deg[0] * DEG, q_deg[1] * DEG),
        qd=qd,
        qdd=qdd,
        params=params,
        view=view,
        terms=terms,
        box=box,
    )
    if not _within_gui_ranges(r, preset, "preset"):
        return None
    if view.startswith("interpretation:"):
        from app.physics.interpretation import is_special_case

        name = view.split(":", 1)[1]
        if not is_special_case(name, preset.qd, preset.qdd):
            r.error(
                "preset.view",
                f"{view} needs the lecture's special case for {name}: set qd_rad_s and "
                "qdd_rad_s2 so only the rates/accelerations of that term are non-zero",
            )
            return None
    return preset


_JOINT_FIELDS = (("q", "q_deg", DEG), ("qd", "qd_rad_s", 1.0), ("qdd", "qdd_rad_s2", 1.0))


def _within_gui_ranges(r: _Reader, preset: Preset, prefix: str) -> bool:
    """The preset must be reachable with the app's own sliders and boxes (app.state)."""
    from app.state import validate_joint, validate_param

    ok = True
    for group, field, to_file in _JOINT_FIELDS:
        for index, value in enumerate(getattr(preset, group)):
            try:
                validate_joint(f"{group}{index + 1}", value / to_file)
            except ValueError as exc:
                r.error(f"{prefix}.{field}", str(exc))
                ok = False
    for name, value in preset.params.as_dict().items():
        try:
            validate_param(preset.params, name, value)
        except ValueError as exc:
            r.error(f"{prefix}.params.{name}", str(exc))
            ok = False
    return ok


def _view(value: Any) -> str:
    view = _text(value)
    if view not in VIEWS:
        close = difflib.get_close_matches(view, VIEWS, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise _Bad(f"unknown view {view!r}{hint}; known views: {', '.join(VIEWS)}")
    return view


def _terms(value: Any) -> tuple[str, ...]:
    names = _text_list(value)
    for name in names:
        if name not in ALL_TERMS:
            raise _Bad(f"unknown term {name!r}; known terms: {', '.join(ALL_TERMS)}")
    if len(set(names)) != len(names):
        raise _Bad("a term is listed twice")
    return tuple(t for t in ALL_TERMS if t in names)  # display order


def _read_params(r: _Reader, raw: Any, field: str, base: ArmParams) -> ArmParams | None:
    if not isinstance(raw, dict):
        r.error(field, f"expected a table, got {_type_name(raw)}")
        return None
    changes: dict[str, float] = {}
    ok = True
    for key, value in raw.items():
        if key not in ArmParams.FIELDS:
            close = difflib.get_close_matches(key, ArmParams.FIELDS, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            r.error(f"{field}.{key}", f"not an arm parameter{hint}; known: {ArmParams.FIELDS}")
            ok = False
            continue
        number = r.attempt(f"{field}.{key}", _number, value)
        if number is None:
            ok = False
        else:
            changes[key] = number
    if not ok:
        return None
    try:
        return base.replace(**changes)
    except ValueError as exc:
        message = str(exc)
        culprit = message.split(" ", 1)[0]
        name = f"{field}.{culprit}" if culprit in ArmParams.FIELDS else field
        r.error(name, message)
        return None


def _read_box(r: _Reader, raw: Any) -> BoxSpec | None:
    if not isinstance(raw, dict):
        r.error("preset.box", f"expected a table, got {_type_name(raw)}")
        return None
    keys = ("m", "w", "l", "h")
    r.unknown_keys("preset.box.", raw, keys)
    values: dict[str, float] = {}
    for key in keys:
        if key not in raw:
            r.error(f"preset.box.{key}", "missing (m in kg, sides w, l, h in m)")
            continue
        number = r.attempt(f"preset.box.{key}", _positive, raw[key])
        if number is not None:
            values[key] = number
    if len(values) != len(keys):
        return None
    return BoxSpec(**values)


def _positive(value: Any) -> float:
    out = _number(value)
    if out <= 0.0:
        raise _Bad(f"must be > 0, got {out:g}")
    return out
