"""The equations lesson text may insert from the core: ``{{cf:..}}`` (eqs. 11-13),
``{{ne:..}}`` (the Newton-Euler derivation of Example 2) and ``{{box:..}}`` (Example 1)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from functools import lru_cache
from typing import Any

from app.features.lessons import quantities as _q
from app.features.lessons.expr import ARM_SYMBOL_NAMES
from app.features.lessons.model import (
    Preset,
)
from app.features.lessons.render import RenderError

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
