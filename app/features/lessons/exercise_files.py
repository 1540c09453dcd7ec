"""A step's ``[steps.exercise]``: numeric, symbolic and choice exercises, their tolerances,
per-student ranges and expected mistakes, checked against the core."""

from __future__ import annotations

import difflib
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from app.features.lessons import quantities as _q
from app.features.lessons.arm_quantities import preset_quantities
from app.features.lessons.directives import _closed_form, _resolver, arm_symbols, closed_form_latex
from app.features.lessons.expr import ARM_SYMBOL_NAMES
from app.features.lessons.model import (
    ChoiceExercise,
    ChoiceOption,
    Exercise,
    Mistake,
    NumericExercise,
    Preset,
    Randomize,
    SymbolicExercise,
)
from app.features.lessons.presets import _positive, _within_gui_ranges
from app.features.lessons.reading import (
    DEFAULT_TOLERANCE_ABS,
    DEFAULT_TOLERANCE_REL,
    DEG,
    MAX_MISTAKES,
    _Bad,
    _number,
    _range,
    _Reader,
    _show,
    _text,
    _text_list,
    _type_name,
)
from app.features.lessons.render import render_inline, render_markdown
from app.physics import ArmParams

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
    if preset.arm is not None and kind == "symbolic":
        r.error(
            "exercise.kind",
            "a symbolic exercise needs the lecture arm's closed form; on another arm use "
            "numeric or choice",
        )
        return None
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
    """A numeric exercise on the lecture arm, or on the arm a step names (``arm``):
    the quantity names, the drawn ranges and what the screen may show differ, the
    tolerances, the expected value and the mistakes are read alike."""
    on_arm = preset.arm is not None
    if "quantity" not in raw:
        known = "for example tau2, H11 or h211" if on_arm else ", ".join(_q.QUANTITIES)
        r.error("exercise.quantity", f"missing; {'' if on_arm else 'one of '}{known}")
        return None
    quantity = r.attempt("exercise.quantity", _quantity_reader(preset), raw["quantity"])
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
        if on_arm:
            from app.features.lessons.arm_steps import read_arm_randomize

            randomize = read_arm_randomize(r, raw["randomize"], preset)
        else:
            randomize = _read_randomize(r, raw["randomize"], preset)
    if len(r.errors) > n_errors or quantity is None or prompt is None or solution is None:
        return None
    assert tol_rel is not None and tol_abs is not None
    if not on_arm and not _screen_keeps_it(r, preset, quantity):
        return None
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


def _quantity_reader(preset: Preset) -> Callable[[Any], str]:
    """How a quantity name is read: the lecture arm's names, or those of the step's arm."""
    if preset.arm is None:
        return _quantity
    from app.features.lessons.arm_steps import arm_quantity_reader

    return arm_quantity_reader(preset.arm)


def _screen_keeps_it(r: _Reader, preset: Preset, quantity: str) -> bool:
    """On the lecture arm, nothing on screen may give the answer away: no term panel
    for a torque-side quantity, and no free-body or interpretation view (they label
    their vectors); a box quantity needs the step's box. (A robot room hides its own
    numbers instead: ``RobotState.hidden``.)"""
    source = _q.QUANTITIES[quantity].source
    if source == "box" and preset.box is None:
        r.error("exercise.quantity", f"{quantity} is about Example 1's box: the preset needs a box")
        return False
    if source == "terms" and preset.terms:
        r.error(
            "preset.terms",
            f"the step asks for {quantity} but shows the terms {list(preset.terms)}: "
            "set terms = [] so the panel does not give the answer away",
        )
        return False
    if preset.view not in ("arm", "inertia_box"):
        r.error(
            "preset.view",
            f"a numeric exercise needs the arm view (the {preset.view} view shows values)",
        )
        return False
    return True


def _read_mistakes(r: _Reader, raw: Any, allowed: tuple[str, ...]) -> tuple[Mistake, ...] | None:
    """``mistakes = [{ expr = "...", feedback = "..." }, ...]``: parsed, not yet checked."""
    field = "exercise.mistakes"
    if not isinstance(raw, list) or not raw:
        r.error(field, 'expected a list of tables such as [{ expr = "...", feedback = "..." }]')
        return None
    if len(raw) > MAX_MISTAKES:
        r.error(field, f"at most {MAX_MISTAKES} mistakes per exercise, got {len(raw)}")
        return None
    from app.features.lessons.expr import ExpressionError, parse_expression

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


def joint_ranges(value: Any, n: int = 2) -> tuple[tuple[float, float] | None, ...]:
    """``[[low, high], [], ...]``: one range per joint of an ``n``-joint arm, ``[]``
    keeping the preset's value."""
    if not isinstance(value, list) or len(value) != n:
        got = f"{len(value)} items" if isinstance(value, list) else _type_name(value)
        raise _Bad(f"expected {n} ranges, one per joint ([low, high] or [] to keep), got {got}")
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
            kwargs[key] = r.attempt(where, joint_ranges, value)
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
    from app.features.lessons.exercises import randomized_preset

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
    from app.features.lessons.exercises import symbolic_equal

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
            quantity = r.attempt(where + ".quantity", _quantity_reader(preset), item["quantity"])
            if label is not None and quantity is not None:
                options.append(ChoiceOption(label, quantity))
        quantities = [o.quantity for o in options]
        if len(set(quantities)) != len(quantities):
            r.error("exercise.options", "two options use the same quantity")
    if len(r.errors) > n_errors or prompt is None or solution is None:
        return None
    names = tuple(o.quantity for o in options)
    found = preset_quantities(preset, names)
    values = tuple(found[n] for n in names)
    from app.features.lessons.exercises import decide_choice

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
