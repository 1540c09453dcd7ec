"""Read lesson files (TOML) into validated ``Lesson`` values, with errors that say where.

A lesson file is ``NN_name.toml``::

    title = "The inertia tensor"
    summary = "One line for the lesson list."

    [[steps]]
    title = "..."
    text = '''Markdown with $inline$ and $$display$$ math, {{cf:H12}} directives.'''
    [steps.preset]              # optional; a step without one keeps the previous step's
    view = "arm"                # arm, fbd, inertia_box or interpretation:<preset>
    q_deg = [30, 45]            # degrees; qd_rad_s in rad/s, qdd_rad_s2 in rad/s^2
    terms = ["gravity", "total"]
    [steps.preset.params]       # overrides of ArmParams.default(), SI units
    m2 = 2.0
    [steps.exercise]            # optional: kind = "numeric", "symbolic" or "choice"

Every problem is reported as ``<file>: step <n>: <field>: <message>`` (the step and
field parts are left out when they do not apply). ``load_all`` keeps going after a
broken file, so one bad lesson never hides the others. Expected answers are worked
out here, by the physics core, when the lesson loads.
"""

from __future__ import annotations

import difflib
import math
import re
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path
from typing import Any, TypeVar

from app.lessons import quantities as _q
from app.lessons.expr import ARM_SYMBOL_NAMES
from app.lessons.model import (
    ALL_TERMS,
    VIEWS,
    BoxSpec,
    ChoiceExercise,
    ChoiceOption,
    Exercise,
    Lesson,
    Mistake,
    NumericExercise,
    Preset,
    Randomize,
    Step,
    SymbolicExercise,
)
from app.lessons.render import RenderError, render_inline, render_markdown
from app.physics import ArmParams

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = [
    "LessonError",
    "LessonLoadError",
    "arm_symbols",
    "find_lesson",
    "lesson_files",
    "load_all",
    "load_lesson",
]

_T = TypeVar("_T")

DEFAULT_TOLERANCE_REL = 0.02
"""A numeric exercise's relative tolerance when the file writes neither tolerance."""
DEFAULT_TOLERANCE_ABS = 0.01
"""... and its absolute tolerance then (the two combine as in NumericExercise.tolerance)."""
MAX_FILE_BYTES = 1_000_000
"""Largest lesson file read (bytes); a bigger one is refused before it is read."""
MAX_MISTAKES = 20
"""Most ``mistakes`` entries one exercise may list."""

FILE_NAME = re.compile(r"^(\d{2})_([a-z0-9][a-z0-9_]*)\.toml$")
DEG = math.pi / 180.0


@dataclass(frozen=True)
class LessonError:
    """One problem in a lesson file: where it is and what is wrong."""

    file: str
    step: int | None
    field: str | None
    message: str

    def __str__(self) -> str:
        parts = [self.file]
        if self.step is not None:
            parts.append(f"step {self.step}")
        if self.field:
            parts.append(self.field)
        parts.append(self.message)
        return ": ".join(parts)


class LessonLoadError(ValueError):
    """Raised by ``load_lesson`` with every problem found in the file."""

    def __init__(self, errors: Sequence[LessonError]) -> None:
        self.errors = tuple(errors)
        super().__init__("\n".join(str(e) for e in self.errors))


class _Bad(Exception):
    """Internal: one field is wrong; caught where the error is recorded."""


def _type_name(value: Any) -> str:
    if isinstance(value, bool):
        return "true/false"
    if isinstance(value, int | float):
        return "a number"
    if isinstance(value, str):
        return "text"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


class _Reader:
    """Collects the errors of one file; each getter names the field it reads."""

    def __init__(self, file: str) -> None:
        self.file = file
        self.errors: list[LessonError] = []
        self.step: int | None = None

    def error(self, field: str | None, message: str) -> None:
        self.errors.append(LessonError(self.file, self.step, field, message))

    def attempt(self, field: str, fn: Callable[..., _T], *args: Any) -> _T | None:
        """Return ``fn(*args)``; record a _Bad / ValueError under ``field`` and return None."""
        try:
            return fn(*args)
        except _Bad as exc:
            self.error(field, str(exc))
        except (ValueError, RenderError) as exc:
            self.error(field, str(exc))
        return None

    def unknown_keys(self, prefix: str, table: Mapping[str, Any], known: Sequence[str]) -> None:
        for key in table:
            if key not in known:
                close = difflib.get_close_matches(key, known, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                known_list = ", ".join(known)
                self.error(f"{prefix}{key}", f"unknown field{hint}; known fields are: {known_list}")


def _text(value: Any, *, allow_empty: bool = False) -> str:
    if not isinstance(value, str):
        raise _Bad(f"expected text, got {_type_name(value)}")
    if not allow_empty and not value.strip():
        raise _Bad("must not be empty")
    return value


def _text_or_empty(value: Any) -> str:
    return _text(value, allow_empty=True)


def _number(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _Bad(f"expected a number, got {_type_name(value)} {_show(value)}")
    out = float(value)
    if not math.isfinite(out):
        raise _Bad(f"expected a finite number, got {out!r}")
    return out


def _pair(value: Any) -> tuple[float, float]:
    if not isinstance(value, list):
        raise _Bad(f"expected 2 numbers, got {_type_name(value)} {_show(value)}")
    if len(value) != 2:
        raise _Bad(f"expected 2 numbers, got {len(value)}")
    out = []
    for index, item in enumerate(value):
        try:
            out.append(_number(item))
        except _Bad as exc:
            raise _Bad(f"item {index + 1}: {exc}") from None
    return out[0], out[1]


def _range(value: Any) -> tuple[float, float]:
    lo, hi = _pair(value)
    if lo > hi:
        raise _Bad(f"the range [{lo:g}, {hi:g}] is empty (low > high)")
    return lo, hi


def _text_list(value: Any) -> tuple[str, ...]:
    if not isinstance(value, list):
        raise _Bad(f"expected a list of text, got {_type_name(value)}")
    out = []
    for index, item in enumerate(value):
        if not isinstance(item, str):
            raise _Bad(f"item {index + 1}: expected text, got {_type_name(item)}")
        out.append(item)
    return tuple(out)


# --------------------------------------------------------------------------- core lookups


_CLOSED_FORM_LABELS: dict[str, str] = {
    "tau1": "11a",
    "tau2": "11b",
    "H11": "12a",
    "H22": "12b",
    "H12": "12c",
    "H21": "12c",
    "h": "12d",
    "G1": "12e",
    "G2": "12f",
}


@lru_cache(maxsize=1)
def _closed_form() -> dict[str, Any]:
    """Eqs. (11)-(12) from the core, plus the Christoffel coefficients h_ijk of eq. (13)
    for the 2-DOF arm (``h111`` ... ``h222``, 1-based indices)."""
    from app.physics.lagrange import chain_coefficients_symbolic
    from app.physics.symbolic import closed_form_2dof

    forms = dict(closed_form_2dof())
    forms.update(_centroid_accelerations())
    _H, h, _G = chain_coefficients_symbolic(2)
    for i in range(2):
        for j in range(2):
            for k in range(2):
                forms[f"h{i + 1}{j + 1}{k + 1}"] = h[i][j][k]
    return forms


def _centroid_accelerations() -> dict[str, Any]:
    """``vdot_c1_x`` ... ``vdot_c2_y``: the centroids' accelerations (eq. 10, re-derived:
    the positions of eq. 9 differentiated twice in time by the chain rule), so a
    student can type an acceleration derivation and have it checked."""
    import sympy

    from app.physics.symbolic import SYMBOLS as S

    q = (S["theta1"], S["theta2"])
    qd = (S["dtheta1"], S["dtheta2"])
    qdd = (S["ddtheta1"], S["ddtheta2"])
    a12 = q[0] + q[1]
    positions = {
        1: (S["lc1"] * sympy.cos(q[0]), S["lc1"] * sympy.sin(q[0])),
        2: (
            S["l1"] * sympy.cos(q[0]) + S["lc2"] * sympy.cos(a12),
            S["l1"] * sympy.sin(q[0]) + S["lc2"] * sympy.sin(a12),
        ),
    }

    def d_dt(expr: Any, rates: tuple[Any, ...], next_rates: tuple[Any, ...]) -> Any:
        """Time derivative of ``expr`` in q and ``rates`` (chain rule)."""
        out = sum(sympy.diff(expr, qi) * qdi for qi, qdi in zip(q, qd, strict=True))
        out += sum(sympy.diff(expr, r) * nr for r, nr in zip(rates, next_rates, strict=True))
        return out

    forms: dict[str, Any] = {}
    for link, (x, y) in positions.items():
        for comp, p in (("x", x), ("y", y)):
            velocity = d_dt(p, (), ())
            forms[f"vdot_c{link}_{comp}"] = sympy.expand(d_dt(velocity, qd, qdd))
    return forms


@lru_cache(maxsize=1)
def arm_symbols() -> dict[str, Any]:
    """The sympy symbols of the core by name (m1 ... ddtheta2), for answers and targets."""
    from app.physics.symbolic import SYMBOLS

    if isinstance(SYMBOLS, Mapping):
        table = {str(k): v for k, v in SYMBOLS.items()}
    else:
        table = {str(s): s for s in SYMBOLS}
    missing = [name for name in ARM_SYMBOL_NAMES if name not in table]
    if missing:
        raise RuntimeError(f"app.physics.symbolic.SYMBOLS lacks {missing}")
    return table


@lru_cache(maxsize=1)
def _newton_euler_steps() -> dict[str, Any]:
    """The derivation's steps keyed ``LABEL`` (first use of a label), ``LABEL/k`` (k-th
    use, 1-based) and ``/k`` (k-th unlabelled step); labels without brackets."""
    from app.physics.symbolic import newton_euler_steps

    table: dict[str, Any] = {}
    seen: dict[str, int] = {}
    for step in newton_euler_steps():
        label = str(step.label).strip().strip("()")
        seen[label] = seen.get(label, 0) + 1
        table[f"{label}/{seen[label]}"] = step
        if label and seen[label] == 1:
            table[label] = step
    return table


def newton_euler_key(key: str) -> str:
    """The canonical ``LABEL/k`` form of a ``{{ne:...}}`` argument."""
    return key if "/" in key else f"{key}/1"


@lru_cache(maxsize=64)
def closed_form_latex(key: str) -> str:
    """``H_{12} = ...`` for a closed-form entry, its terms in the lecture's order (at
    load time, once)."""
    from app.physics.symbolic import lecture_latex

    expr = _closed_form()[key]
    return _q.target_latex(key) + " = " + lecture_latex(expr)


def _resolve_directive(kind: str, arg: str) -> tuple[str, str]:
    """Text directives: ``{{cf:KEY}}`` a closed-form entry (eqs. 11-12) and ``{{ne:LABEL}}``
    a step of the Newton-Euler derivation of Example 2 (see ``_newton_euler_steps``)."""
    if kind == "cf":
        if arg not in _closed_form():
            known = ", ".join(sorted(_closed_form()))
            raise RenderError(f"{{{{cf:{arg}}}}}: no closed-form entry {arg!r} (known: {known})")
        return closed_form_latex(arg), _CLOSED_FORM_LABELS.get(arg, "")
    if kind == "ne":
        steps = _newton_euler_steps()
        if arg not in steps:
            known = ", ".join(k for k in steps if "/" in k)
            raise RenderError(f"{{{{ne:{arg}}}}}: no derivation step {arg!r} (known: {known})")
        label = arg.split("/", 1)[0]
        return str(steps[arg].latex), label
    raise RenderError(f"unknown directive {{{{{kind}:{arg}}}}} (use cf:, ne: or box:)")


def _matrix_latex(m: Any) -> str:
    rows = [" & ".join(_num_latex(float(v)) for v in row) for row in m]
    return r"\begin{bmatrix}" + r" \\ ".join(rows) + r"\end{bmatrix}"


def _num_latex(value: float) -> str:
    if abs(value) < 5e-13:
        value = 0.0
    text = f"{value:.4g}"
    if "e" in text:
        mantissa, exponent = text.split("e")
        return rf"{mantissa} \times 10^{{{int(exponent)}}}"
    return text


def _box_directive(arg: str, preset: Preset) -> tuple[str, str]:
    """``{{box:corner}}`` Example 1's tensor in closed form, ``{{box:mesh}}`` the same from
    the trimesh box, ``{{box:principal}}`` its principal moments and axes; numbers from
    app.physics.inertia for the step's box."""
    from app.physics.inertia import (
        box_inertia_about_corner,
        box_inertia_from_mesh,
        principal_axes,
    )

    box = preset.box
    if box is None:
        raise RenderError(f"{{{{box:{arg}}}}} needs a box in the step's preset")
    if arg == "corner":
        tensor = box_inertia_about_corner(box.m, box.w, box.l, box.h)
        return r"{}^{A}\mathbf{I}_{\text{closed form}} = " + _matrix_latex(
            tensor
        ) + r"\,\mathrm{kg\,m^{2}}", ""
    if arg == "mesh":
        tensor = box_inertia_from_mesh(box.m, box.w, box.l, box.h)
        return r"{}^{A}\mathbf{I}_{\text{mesh}} = " + _matrix_latex(
            tensor
        ) + r"\,\mathrm{kg\,m^{2}}", ""
    if arg == "principal":
        moments, axes = principal_axes(box_inertia_about_corner(box.m, box.w, box.l, box.h))
        values = ",\\ ".join(_num_latex(float(v)) for v in moments)
        return (
            r"\left(I_{\mathrm{p}1}, I_{\mathrm{p}2}, I_{\mathrm{p}3}\right) = "
            rf"\left({values}\right)"
            r"\,\mathrm{kg\,m^{2}},\qquad"
            r"\begin{bmatrix}\mathbf{e}_{1} & \mathbf{e}_{2} & \mathbf{e}_{3}\end{bmatrix} = "
            + _matrix_latex(axes)
        ), ""
    raise RenderError(f"{{{{box:{arg}}}}}: use box:corner, box:mesh or box:principal")


def _resolver(preset: Preset) -> Callable[[str, str], tuple[str, str]]:
    def resolve(kind: str, arg: str) -> tuple[str, str]:
        if kind == "box":
            return _box_directive(arg, preset)
        return _resolve_directive(kind, arg)

    return resolve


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
        from app.lessons.arm_steps import read_arm_preset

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


# --------------------------------------------------------------------------- exercises


_COMMON_EXERCISE_KEYS = ("kind", "prompt", "hints", "solution")
_KIND_KEYS: dict[str, tuple[str, ...]] = {
    "numeric": ("quantity", "tolerance_rel", "tolerance_abs", "randomize", "mistakes"),
    "symbolic": ("target", "symbols", "mistakes"),
    "choice": ("ask", "options"),
}


def _md(r: _Reader, field: str, value: Any, preset: Preset) -> str | None:
    if value is None:
        r.error(field, "missing")
        return None
    text = r.attempt(field, _text, value)
    if text is None:
        return None
    return r.attempt(field, render_markdown, text, _resolver(preset))


def _read_exercise(r: _Reader, raw: Any, preset: Preset) -> Exercise | None:
    if not isinstance(raw, dict):
        r.error("exercise", f"expected a table, got {_type_name(raw)}")
        return None
    kind = raw.get("kind")
    if kind is None:
        r.error("exercise.kind", "missing (numeric, symbolic or choice)")
        return None
    if kind not in _KIND_KEYS:
        r.error("exercise.kind", f"unknown kind {_show(kind)}; use numeric, symbolic or choice")
        return None
    r.unknown_keys("exercise.", raw, _COMMON_EXERCISE_KEYS + _KIND_KEYS[kind])
    n_errors = len(r.errors)
    prompt = _md(r, "exercise.prompt", raw.get("prompt"), preset)
    solution = _md(r, "exercise.solution", raw.get("solution"), preset)
    hints: tuple[str, ...] = ()
    if "hints" in raw:
        texts = r.attempt("exercise.hints", _text_list, raw["hints"])
        if texts is not None:
            rendered = [
                _md(r, f"exercise.hints[{i + 1}]", text, preset) for i, text in enumerate(texts)
            ]
            hints = tuple(h for h in rendered if h is not None)
    if preset.arm is not None:
        from app.lessons.arm_steps import read_arm_exercise

        return read_arm_exercise(r, raw, preset, kind, prompt, hints, solution, n_errors)
    if kind == "numeric":
        return _numeric(r, raw, preset, prompt, hints, solution, n_errors)
    if kind == "symbolic":
        return _symbolic(r, raw, prompt, hints, solution, n_errors)
    return _choice(r, raw, preset, prompt, hints, solution, n_errors)


def _quantity(value: Any) -> str:
    name = _text(value)
    if name not in _q.QUANTITIES:
        close = difflib.get_close_matches(name, list(_q.QUANTITIES), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise _Bad(f"unknown quantity {name!r}{hint}; known: {', '.join(_q.QUANTITIES)}")
    return name


def _numeric(
    r: _Reader,
    raw: dict[str, Any],
    preset: Preset,
    prompt: str | None,
    hints: tuple[str, ...],
    solution: str | None,
    n_errors: int,
) -> NumericExercise | None:
    if "quantity" not in raw:
        r.error("exercise.quantity", f"missing; one of {', '.join(_q.QUANTITIES)}")
        return None
    quantity = r.attempt("exercise.quantity", _quantity, raw["quantity"])
    # The tolerance that is written is the one used; the defaults apply only when
    # neither is written (lessons/README.md, "Tolerances").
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
    source = _q.QUANTITIES[quantity].source
    if source == "box" and preset.box is None:
        r.error("exercise.quantity", f"{quantity} is about Example 1's box: the preset needs a box")
        return None
    # Nothing on screen may give the answer away: no term panel for a torque-side
    # quantity, and no free-body or interpretation view (they label their vectors).
    if source == "terms" and preset.terms:
        r.error(
            "preset.terms",
            f"the step asks for {quantity} but shows the terms {list(preset.terms)}: "
            "set terms = [] so the panel does not give the answer away",
        )
        return None
    if preset.view not in ("arm", "inertia_box"):
        r.error(
            "preset.view",
            f"a numeric exercise needs the arm view (the {preset.view} view shows values)",
        )
        return None
    expected = _q.evaluate_quantities(preset, (quantity,))[quantity]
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
    from app.lessons.exercises import numeric_mistake_names, numeric_mistake_value

    allowed = numeric_mistake_names(preset)
    mistakes = _read_mistakes(r, raw["mistakes"], allowed)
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


def _read_mistakes(r: _Reader, raw: Any, allowed: tuple[str, ...]) -> tuple[Mistake, ...] | None:
    """``mistakes = [{ expr = "...", feedback = "..." }, ...]``: parsed, not yet checked."""
    field = "exercise.mistakes"
    if not isinstance(raw, list) or not raw:
        r.error(field, 'expected a list of tables such as [{ expr = "...", feedback = "..." }]')
        return None
    if len(raw) > MAX_MISTAKES:
        r.error(field, f"at most {MAX_MISTAKES} mistakes per exercise, got {len(raw)}")
        return None
    from app.lessons.expr import ExpressionError, parse_expression

    n_errors = len(r.errors)
    out: list[Mistake] = []
    for index, item in enumerate(raw):
        where = f"{field}[{index + 1}]"
        if not isinstance(item, dict):
            r.error(where, f"expected a table with expr and feedback, got {_type_name(item)}")
            continue
        r.unknown_keys(where + ".", item, ("expr", "feedback"))
        for key in ("expr", "feedback"):
            if key not in item:
                r.error(f"{where}.{key}", "missing")
        if "expr" not in item or "feedback" not in item:
            continue
        text = r.attempt(where + ".expr", _text, item["expr"])
        feedback = r.attempt(where + ".feedback", _text, item["feedback"])
        if text is None or feedback is None:
            continue
        try:
            tree = parse_expression(text, allowed)
        except ExpressionError as exc:
            r.error(where + ".expr", str(exc))
            continue
        html = r.attempt(where + ".feedback", render_inline, feedback)
        if html is not None:
            out.append(Mistake(expr=text, feedback_html=html, tree=tree))
    if len(r.errors) > n_errors:
        return None
    return tuple(out)


def _tolerance(value: Any, upper: float) -> float:
    out = _number(value)
    if not 0.0 < out <= upper:
        raise _Bad(f"must be > 0 and <= {upper:g}, got {out:g}")
    return out


_RANDOMIZE_KEYS = ("q_deg", "qd_rad_s", "qdd_rad_s2", "angle_step", "rate_step")


def _joint_ranges(value: Any) -> tuple[tuple[float, float] | None, tuple[float, float] | None]:
    if not isinstance(value, list) or len(value) != 2:
        got = f"{len(value)} items" if isinstance(value, list) else _type_name(value)
        raise _Bad(f"expected 2 ranges, one per joint ([low, high] or [] to keep), got {got}")
    out: list[tuple[float, float] | None] = []
    for index, item in enumerate(value):
        if item == []:
            out.append(None)
            continue
        try:
            out.append(_range(item))
        except _Bad as exc:
            raise _Bad(f"joint {index + 1}: {exc}") from None
    return out[0], out[1]


def _multiple(value: float, step: float) -> bool:
    ratio = value / step
    return abs(ratio - round(ratio)) < 1e-9 * max(1.0, abs(ratio))


def _on_gui_grid(r: _Reader, spec: Randomize, field: str) -> bool:
    """Drawn values must be ones the app's sliders and boxes show exactly."""
    from app.state import joint_input, param_input

    ok = True
    for name, step, gui in (
        ("angle_step", spec.angle_step, joint_input("q1").step),
        ("rate_step", spec.rate_step, joint_input("qd1").step),
    ):
        if not _multiple(step, gui):
            r.error(
                f"{field}.{name}", f"must be a multiple of the slider step {gui:g}, got {step:g}"
            )
            ok = False
    for key, step in (
        ("q_deg", spec.angle_step),
        ("qd_rad_s", spec.rate_step),
        ("qdd_rad_s2", spec.rate_step),
    ):
        for j, rng in enumerate(getattr(spec, key) or ()):
            if rng is not None and not _multiple(rng[0], step):
                r.error(
                    f"{field}.{key}",
                    f"joint {j + 1}: the low end {rng[0]:g} is not on the grid of {step:g}",
                )
                ok = False
    for name, (lo, _hi) in spec.params:
        step = param_input(name).step
        if not _multiple(lo, step):
            r.error(
                f"{field}.{name}", f"the low end {lo:g} is not a multiple of the box step {step:g}"
            )
            ok = False
    return ok


def _read_randomize(r: _Reader, raw: Any, preset: Preset) -> Randomize | None:
    field = "exercise.randomize"
    if not isinstance(raw, dict):
        r.error(field, f"expected a table, got {_type_name(raw)}")
        return None
    n_errors = len(r.errors)
    kwargs: dict[str, Any] = {}
    params: list[tuple[str, tuple[float, float]]] = []
    for key, value in raw.items():
        where = f"{field}.{key}"
        if key in ("q_deg", "qd_rad_s", "qdd_rad_s2"):
            kwargs[key] = r.attempt(where, _joint_ranges, value)
        elif key in ("angle_step", "rate_step"):
            kwargs[key] = r.attempt(where, _positive, value)
        elif key in ArmParams.FIELDS:
            rng = r.attempt(where, _range, value)
            if rng is not None:
                params.append((key, rng))
        else:
            known = list(_RANDOMIZE_KEYS) + list(ArmParams.FIELDS)
            close = difflib.get_close_matches(key, known, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            r.error(where, f"unknown field{hint}; known: {', '.join(known)}")
    if len(r.errors) > n_errors:
        return None
    spec = Randomize(params=tuple(params), **kwargs)
    if not _on_gui_grid(r, spec, field):
        return None
    # Both corners of every parameter range must give a valid arm.
    from app.lessons.exercises import randomized_preset

    for corner in (0, 1):
        values = {name: rng[corner] for name, rng in spec.params}
        try:
            preset.params.replace(**values)
        except ValueError as exc:
            r.error(field, f"the {'low' if corner == 0 else 'high'} end of the ranges: {exc}")
            return None
    lows = {name: rng[0] for name, rng in spec.params}
    highs = {name: rng[1] for name, rng in spec.params}
    for lc, length in (("lc1", "l1"), ("lc2", "l2")):
        lc_max = highs.get(lc, getattr(preset.params, lc))
        l_min = lows.get(length, getattr(preset.params, length))
        if lc_max > l_min:
            r.error(
                field, f"{lc} can reach {lc_max:g} m but {length} can be as short as {l_min:g} m"
            )
            return None
    for probe in ("probe-a", "probe-b", "probe-c"):
        try:
            sample = randomized_preset(preset, spec, probe)
        except ValueError as exc:
            r.error(field, f"a sampled arm is not valid: {exc}")
            return None
        if not _within_gui_ranges(r, sample, field):
            return None
    # The grid's extreme values must also be reachable with the sliders.
    for key, to_si in (("q_deg", DEG), ("qd_rad_s", 1.0), ("qdd_rad_s2", 1.0)):
        ranges = getattr(spec, key)
        if ranges is None:
            continue
        group = key.split("_", 1)[0]
        for corner in (0, 1):
            pair = list(getattr(preset, group))
            for j, rng_j in enumerate(ranges):
                if rng_j is not None:
                    pair[j] = rng_j[corner] * to_si
            if not _within_gui_ranges(r, preset.replace(**{group: (pair[0], pair[1])}), field):
                return None
    return spec


def _symbolic(
    r: _Reader,
    raw: dict[str, Any],
    prompt: str | None,
    hints: tuple[str, ...],
    solution: str | None,
    n_errors: int,
) -> SymbolicExercise | None:
    if "target" not in raw:
        r.error("exercise.target", "missing; a closed-form entry such as H12, h or G2")
        return None
    forms = _closed_form()
    target = r.attempt("exercise.target", _text, raw["target"])
    if target is not None and target not in forms:
        r.error("exercise.target", f"unknown target {target!r}; known: {', '.join(forms)}")
        target = None
    symbols: tuple[str, ...] = ARM_SYMBOL_NAMES
    if "symbols" in raw:
        listed = r.attempt("exercise.symbols", _text_list, raw["symbols"])
        if listed is not None:
            unknown = [s for s in listed if s not in ARM_SYMBOL_NAMES]
            if unknown:
                r.error("exercise.symbols", f"unknown symbols {unknown}; known: {ARM_SYMBOL_NAMES}")
            else:
                symbols = tuple(listed)
    if len(r.errors) > n_errors or target is None or prompt is None or solution is None:
        return None
    import sympy

    table = arm_symbols()
    expected = forms[target]
    names = frozenset(str(s) for s in expected.free_symbols)
    missing = sorted(names - set(symbols))
    if missing:
        r.error("exercise.symbols", f"{target} needs {missing}, which the list leaves out")
        return None
    fn = sympy.lambdify([table[s] for s in symbols], expected, modules="math")
    exercise = SymbolicExercise(
        kind="symbolic",
        prompt_html=prompt,
        hints_html=hints,
        solution_html=solution,
        target=target,
        symbols=symbols,
        expected_latex=closed_form_latex(target),
        expected_names=names,
        expected=expected,
        expected_fn=fn,
        expected_srepr=sympy.srepr(expected),
    )
    if "mistakes" not in raw:
        return exercise
    mistakes = _read_mistakes(r, raw["mistakes"], symbols)
    if mistakes is None:
        return None
    from app.lessons.exercises import symbolic_equal

    for index, mistake in enumerate(mistakes):
        if symbolic_equal(exercise, mistake.tree) is not False:
            r.error(
                f"exercise.mistakes[{index + 1}].expr",
                f"{mistake.expr!r} equals {target} (or cannot be evaluated): it is not a slip",
            )
            return None
    return replace(exercise, mistakes=mistakes)


_ASKS = ("zero", "nonzero", "largest", "smallest")


def _choice(
    r: _Reader,
    raw: dict[str, Any],
    preset: Preset,
    prompt: str | None,
    hints: tuple[str, ...],
    solution: str | None,
    n_errors: int,
) -> ChoiceExercise | None:
    ask: Any = raw.get("ask")
    if ask not in _ASKS:
        got = "missing" if ask is None else f"got {_show(ask)}"
        r.error("exercise.ask", f"{got}; use one of {', '.join(_ASKS)}")
    options_raw = raw.get("options")
    options: list[ChoiceOption] = []
    if not isinstance(options_raw, list) or len(options_raw) < 2:
        r.error(
            "exercise.options", "expected a list of at least 2 options ([[steps.exercise.options]])"
        )
    else:
        for index, item in enumerate(options_raw):
            where = f"exercise.options[{index + 1}]"
            if not isinstance(item, dict):
                r.error(where, f"expected a table with label and quantity, got {_type_name(item)}")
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
            quantity = r.attempt(where + ".quantity", _quantity, item["quantity"])
            if label is not None and quantity is not None:
                options.append(ChoiceOption(label, quantity))
        quantities = [o.quantity for o in options]
        if len(set(quantities)) != len(quantities):
            r.error("exercise.options", "two options use the same quantity")
    if len(r.errors) > n_errors or prompt is None or solution is None:
        return None
    names = tuple(o.quantity for o in options)
    found = _q.evaluate_quantities(preset, names)
    values = tuple(found[n] for n in names)
    from app.lessons.exercises import decide_choice

    try:
        correct = decide_choice(ask, values)
    except ValueError as exc:
        shown = ", ".join(f"{n} = {v:.6g}" for n, v in zip(names, values, strict=True))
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


# --------------------------------------------------------------------------- files


_LESSON_KEYS = ("title", "summary", "steps")
_STEP_KEYS = ("title", "text", "preset", "exercise")


def _display_name(path: Path) -> str:
    return f"{path.parent.name}/{path.name}" if path.parent.name else path.name


def _parse_file(path: Path, r: _Reader) -> Lesson | None:
    match = FILE_NAME.match(path.name)
    if not match:
        r.error(None, "file name must look like 03_inertia.toml (two digits, _, lower-case name)")
        return None
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            r.error(
                None,
                f"the file is {size:,} bytes; a lesson file may be at most "
                f"{MAX_FILE_BYTES:,} bytes",
            )
            return None
        with path.open("rb") as handle:
            data = handle.read(MAX_FILE_BYTES + 1)
        if len(data) > MAX_FILE_BYTES:  # it grew while being read
            r.error(None, f"a lesson file may be at most {MAX_FILE_BYTES:,} bytes")
            return None
        raw = tomllib.loads(data.decode("utf-8"))
    except RecursionError:
        r.error(None, "arrays or tables are nested too deeply to read")
        return None
    except UnicodeDecodeError as exc:
        r.error(None, f"not UTF-8 text ({exc.reason} at byte {exc.start})")
        return None
    except tomllib.TOMLDecodeError as exc:
        r.error(None, f"TOML syntax error: {exc}")
        return None
    except OSError as exc:
        r.error(None, f"cannot read the file ({exc.strerror})")
        return None
    r.unknown_keys("", raw, _LESSON_KEYS)
    title = r.attempt("title", _text, raw["title"]) if "title" in raw else None
    if "title" not in raw:
        r.error("title", "missing")
    summary = ""
    if "summary" in raw:
        summary = r.attempt("summary", _text_or_empty, raw["summary"]) or ""
    steps_raw = raw.get("steps")
    if not isinstance(steps_raw, list) or not steps_raw:
        r.error("steps", "expected at least one [[steps]] table")
        return None
    steps: list[Step] = []
    preset = _default_preset()
    for index, step_raw in enumerate(steps_raw):
        r.step = index + 1
        step, preset = _parse_step(r, step_raw, preset)
        if step is not None:
            steps.append(step)
    r.step = None
    if r.errors or title is None:
        return None
    return Lesson(
        number=int(match.group(1)),
        name=match.group(2),
        title=title,
        summary=summary,
        steps=tuple(steps),
        path=str(path),
    )


def _parse_step(r: _Reader, raw: Any, previous: Preset) -> tuple[Step | None, Preset]:
    if not isinstance(raw, dict):
        r.error(None, f"expected a table, got {_type_name(raw)}")
        return None, previous
    n_errors = len(r.errors)
    r.unknown_keys("", raw, _STEP_KEYS)
    title = r.attempt("title", _text, raw["title"]) if "title" in raw else None
    if "title" not in raw:
        r.error("title", "missing")
    text = r.attempt("text", _text, raw["text"]) if "text" in raw else None
    if "text" not in raw:
        r.error("text", "missing")
    preset = previous
    if "preset" in raw:
        parsed = _read_preset(r, raw["preset"])
        if parsed is not None:
            preset = parsed
    html = None
    if text is not None:
        html = r.attempt("text", render_markdown, text, _resolver(preset))
    exercise = None
    if "exercise" in raw and len(r.errors) == n_errors:
        exercise = _read_exercise(r, raw["exercise"], preset)
    if len(r.errors) > n_errors or title is None or text is None or html is None:
        return None, preset
    return Step(title=title, text=text, html=html, preset=preset, exercise=exercise), preset


def lesson_files(directory: Path) -> list[Path]:
    """The ``*.toml`` files of a lesson directory, in name order."""
    return sorted(p for p in Path(directory).glob("*.toml") if p.is_file())


def load_lesson(path: Path | str) -> Lesson:
    """Load one lesson file; raises LessonLoadError listing every problem."""
    path = Path(path)
    r = _Reader(_display_name(path))
    try:
        lesson = _parse_file(path, r)
    except RecursionError:
        r.error(None, "values are nested too deeply to read")
        lesson = None
    if lesson is None or r.errors:
        raise LessonLoadError(r.errors or [LessonError(r.file, None, None, "could not be loaded")])
    return lesson


def load_all(directory: Path | str) -> tuple[tuple[Lesson, ...], tuple[LessonError, ...]]:
    """Load every lesson of a directory; broken files are reported and skipped.

    Returns the good lessons in file order and the errors of the bad ones. Two files
    with the same number are both reported. A missing directory is one error.
    """
    directory = Path(directory)
    if not directory.is_dir():
        return (), (LessonError(str(directory), None, None, "lesson directory not found"),)
    lessons: list[Lesson] = []
    errors: list[LessonError] = []
    for path in lesson_files(directory):
        try:
            lessons.append(load_lesson(path))
        except LessonLoadError as exc:
            errors.extend(exc.errors)
        except RecursionError:
            message = "values are nested too deeply to read"
            errors.append(LessonError(_display_name(path), None, None, message))
    good: list[Lesson] = []
    for lesson in lessons:
        clash = False
        for what in ("number", "name"):
            mine = getattr(lesson, what)
            others = [
                Path(o.path).name for o in lessons if o is not lesson and getattr(o, what) == mine
            ]
            if others:
                clash = True
                errors.append(
                    LessonError(
                        _display_name(Path(lesson.path)),
                        None,
                        None,
                        f"the lesson {what} {mine} is also used by {', '.join(others)}",
                    )
                )
        if not clash:
            good.append(lesson)
    return tuple(good), tuple(errors)


def find_lesson(lessons: Sequence[Lesson], name: str) -> Lesson | None:
    """The lesson called ``name``: its file stem (``03_inertia``), its name (``inertia``)
    or its number (``3`` or ``03``). None when nothing matches."""
    wanted = name.strip().lower().removesuffix(".toml")
    for lesson in lessons:
        if wanted in (lesson.lesson_id, lesson.name):
            return lesson
    if wanted.isdigit():
        for lesson in lessons:
            if lesson.number == int(wanted):
                return lesson
    return None
