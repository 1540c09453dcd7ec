"""Read-only HTML of the robot room: the ledger of every joint, the matrices, the state element.

Pure functions of (state, derived); nothing here imports viser. Test hooks (the same
contract as the 2-link arm's panels, for i = 1 ... n):

- ``data-testid="tau{i}-{term}"`` with ``data-value`` = repr of the SI value
  (N·m for a revolute joint, N for a prismatic one), term in TERMS + ("total",);
- ``data-testid="state"`` with ``data-q``, ``data-qd``, ``data-qdd`` (JSON arrays,
  SI) and ``data-arm`` (JSON: the arm's description, ``SerialArm.describe``, plus
  its registry ``key``).

The formula of each joint is lecture eq. 13 split into its five groups, with the
symmetric coefficients h_ijk (Christoffel symbols of the first kind), in MathML.
"""

from __future__ import annotations

import html
import json
import math
from collections.abc import Iterable
from functools import cache, lru_cache

from app.features.robot.model import (
    HIDDEN_BY_CHRISTOFFEL,
    TERMS,
    RobotDerived,
    RobotState,
    describe_arm,
)
from app.physics import SerialArm
from app.state import TERM_TITLES
from app.views.mathml import (
    MINUS,
    fmt,
    fmt_many,
    math_block,
    math_inline,
    mi,
    mn,
    mo,
    mo_between,
    msub,
    msup,
    row,
    sym,
)
from app.views.palette import TERM_COLOURS

__all__ = [
    "ledger_parts",
    "render_ledger",
    "render_matrices",
    "render_state",
    "torque_unit",
]

TITLES = TERM_TITLES

_STYLE = (
    "<style>.rdl-sub.rdl-wrap{white-space:normal;height:auto;overflow-wrap:anywhere;"
    "padding-bottom:4px}.rdl-formula.rdl-eq13{overflow-x:auto}"
    ".rdl-formula.rdl-eq13 math{font-size:1.05em}"
    ".rdl-eq13 .rdl-fp{white-space:nowrap;display:inline-block;margin:2px 0}</style>"
)

EXPANDED_UP_TO = 3
"""Joints up to which the numeric substitution lists every product (beyond: sums only)."""


def torque_unit(joint_type: str) -> str:
    """N for a prismatic joint (a force along b_i), N·m otherwise (eq. 6)."""
    return "N" if joint_type == "prismatic" else "N·m"


def _q(letter: str, dots: int, index: str, power: int = 1) -> str:
    accent = {0: "", 1: "˙", 2: "¨"}[dots]
    base = mi(letter) if not accent else f'<mover accent="true">{mi(letter)}{mo(accent)}</mover>'
    out = msub(base, mn(index) if index.isdigit() else mi(index))
    return msup(out, mn(str(power))) if power > 1 else out


def _sum(under: str) -> str:
    return f"<munder>{mo('∑')}<mrow>{under}</mrow></munder>"


def _chip(term: str, content: str, hidden: bool) -> str:
    cls = "rdl-t rdl-dim" if hidden else "rdl-t"
    return f'<mrow class="{cls}" style="--c:{TERM_COLOURS[term]}">{content}</mrow>'


@cache
def _formula(i: int, letter: str, hidden: frozenset[str]) -> str:
    """τ_i = H_ii q̈_i + Σ_{j≠i} H_ij q̈_j + Σ_j h_ijj q̇_j² + Σ_{j<k} 2 h_ijk q̇_j q̇_k + G_i."""
    s = str(i)
    parts = {
        "inertial": row(sym("H", s + s), _q(letter, 2, s)),
        "coupling": row(
            _sum(row(mi("j"), mo("≠"), mn(s))),
            msub(mi("H"), row(mn(s), mi("j"))),
            _q(letter, 2, "j"),
        ),
        "centripetal": row(
            _sum(mi("j")), msub(mi("h"), row(mn(s), mi("j"), mi("j"))), _q(letter, 1, "j", 2)
        ),
        "coriolis": row(
            _sum(row(mi("j"), mo("<"), mi("k"))),
            mn("2"),
            msub(mi("h"), row(mn(s), mi("j"), mi("k"))),
            _q(letter, 1, "j"),
            _q(letter, 1, "k"),
        ),
        "gravity": sym("G", s),
    }
    # one <math> per term, so that the line breaks between terms in a narrow panel
    # (a browser never breaks inside a <math>); "τ_i =" stays with the first term
    pieces = [
        math_inline(
            sym("τ", s), mo("="), _chip("inertial", parts["inertial"], "inertial" in hidden)
        )
    ]
    pieces += [
        math_inline(mo_between("+"), _chip(term, parts[term], term in hidden)) for term in TERMS[1:]
    ]
    return " ".join(f'<span class="rdl-fp">{piece}</span>' for piece in pieces)


def _factor(value: float) -> str:
    text = fmt(value, 3)
    return f"({text})" if text.startswith(MINUS) else text


def _rate(value: float, power: int = 1) -> str:
    text = f"{value:.3f}".rstrip("0").rstrip(".")
    if text in ("-0", ""):
        text = "0"
    text = text.replace("-", MINUS)
    base = f"({text})" if text.startswith(MINUS) else text
    return base + (f"<sup>{power}</sup>" if power > 1 else "")


def _substitution(i: int, term: str, state: RobotState, derived: RobotDerived) -> str:
    """The group with today's numbers (HTML), e.g. H12 q̈2 + H13 q̈3 = 0.41 × 1 + ..."""
    n = state.arm.n
    a = i - 1
    x = " × "
    if term == "gravity":
        return f"<i>G</i><sub>{i}</sub> = {fmt(float(derived.split.G[a]))}"
    H = derived.split.H
    if term == "inertial":
        return (
            f"<i>H</i><sub>{i}{i}</sub> q̈<sub>{i}</sub> = "
            f"{_factor(float(H[a, a]))}{x}{_rate(state.qdd[a])}"
        )
    if n > EXPANDED_UP_TO:
        return ""
    h = derived.split.christoffel
    products: list[str] = []
    if term == "coupling":
        products = [
            f"{_factor(float(H[a, j]))}{x}{_rate(state.qdd[j])}" for j in range(n) if j != a
        ]
    elif term == "centripetal":
        products = [f"{_factor(float(h[a, j, j]))}{x}{_rate(state.qd[j], 2)}" for j in range(n)]
    elif term == "coriolis":
        products = [
            f"2{x}{_factor(float(h[a, j, k]))}{x}{_rate(state.qd[j])}{x}{_rate(state.qd[k])}"
            for j in range(n)
            for k in range(j + 1, n)
        ]
    if not products:
        return "0 (a one-joint arm has no other joint)"
    return " + ".join(products)


@cache
def _row_head(term: str, dim: bool) -> str:
    """A ledger row's opening: its colour, its name and its swatch (static)."""
    total = " rdl-total" if term == "total" else ""
    return (
        f'<div class="rdl-row{total}{" rdl-dim" if dim else ""}" '
        f'style="--c:{TERM_COLOURS[term]}">'
        f'<span class="rdl-name"><span class="rdl-sw"></span>{TITLES[term]}</span>'
    )


def _bar(value: float, scale: float) -> str:
    width = min(50.0, 50.0 * abs(value) / scale) if scale > 0 else 0.0
    left = 50.0 if value >= 0 else 50.0 - width
    return (
        '<div class="rdl-track"><div class="rdl-zero"></div>'
        f'<div class="rdl-fill" style="left:{left:.2f}%;width:{width:.2f}%"></div></div>'
    )


def _scale_of(magnitudes: Iterable[float]) -> float:
    """Half the bars' width, in N·m: a round number above the largest of the terms'
    ``magnitudes`` (1 at least)."""
    largest = max(1e-9, *magnitudes)
    for step in (1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0):
        if largest <= step:
            return step
    return 10.0 ** math.ceil(math.log10(largest))


def _hides(mode: str, term: str) -> bool:
    """Whether a lesson exercise (``RobotState.hidden``, ``mode``) keeps this ledger
    row's number off the screen."""
    if mode == "all":
        return True
    return mode == "christoffel" and term in HIDDEN_BY_CHRISTOFFEL


HIDDEN_NOTE = (
    '<div class="rdl rdl-note" data-testid="values-hidden">Some numbers are hidden until '
    "you answer the lesson's exercise or show its solution.</div>"
)


@lru_cache(maxsize=256)
def _joint_head(arm: SerialArm, i: int, hidden: frozenset[str]) -> str:
    """Joint i's heading and eq. 13's formula: static MathML, drawn in an element of
    its own so that a change of state does not lay the formula out again."""
    kind = arm.joint_types[i - 1]
    letter = "d" if kind == "prismatic" else "θ"
    name = html.escape(arm.joint_names[i - 1])
    return (
        f'<div class="rdl rdl-top" data-testid="ledger-joint{i}">'
        f'<div class="rdl-head"><b>τ<sub>{i}</sub> at joint {i}</b>'
        f"<span>{name}, {html.escape(kind)}, {torque_unit(kind)}</span></div>"
        f'<div class="rdl-formula rdl-eq13">{_formula(i, letter, hidden)}</div></div>'
    )


@lru_cache(maxsize=256)
def _rows_template(n: int, i: int, hidden: frozenset[str], mode: str) -> tuple[str, str]:
    """Joint i's ledger rows as one %-template, and per row what fills it.

    The markup is static for an arm size, the terms dimmed and the lesson's hiding
    ``mode``; an update only formats its numbers into it. The second string has one
    letter per row: "v" a value row (bar left, width, data-value, the shown number),
    "s" a value row with a substitution line after it, "m" a row a lesson masks."""
    out = [f'<div class="rdl rdl-bottom" data-testid="ledger-rows{i}">']
    kinds = []
    for term in (*TERMS, "total"):
        dim = term in hidden
        head = _row_head(term, dim).replace("%", "%%")
        if _hides(mode, term):
            out.append(
                f"{head}{_bar(0.0, 1.0)}".replace("%", "%%")
                + f'<span class="rdl-val" data-testid="tau{i}-{term}" data-hidden="1">'
                "?</span></div>"
            )
            kinds.append("m")
            continue
        out.append(
            f'{head}<div class="rdl-track"><div class="rdl-zero"></div>'
            '<div class="rdl-fill" style="left:%.2f%%;width:%.2f%%"></div></div>'
            f'<span class="rdl-val" data-testid="tau{i}-{term}" data-value="%r">%s</span></div>'
        )
        # every group has a substitution line but, past EXPANDED_UP_TO joints, the sums
        if term != "total" and (n <= EXPANDED_UP_TO or term in ("inertial", "gravity")):
            out.append(f'<div class="rdl-sub rdl-wrap{" rdl-dim" if dim else ""}">%s</div>')
            kinds.append("s")
        else:
            kinds.append("v")
    out.append("</div>")
    return "".join(out), "".join(kinds)


def ledger_parts(state: RobotState, derived: RobotDerived) -> tuple[str, ...]:
    """The ledger as the room draws it, one HTML element each: a head (its style, and
    the note while a lesson exercise hides numbers), then per joint the heading with
    eq. 13's formula (static) and the five groups with bars and the total; the last
    joint's rows end with the note on h_ijk and the bars' scale. 1 + 2n strings."""
    arm = state.arm
    n = arm.n
    hidden = frozenset(t for t in TERMS if not state.shows(t))
    split = derived.split
    terms = (*TERMS, "total")
    columns = [getattr(split, term).tolist() for term in terms]
    scale = _scale_of(abs(v) for column in columns for v in column)
    shown = fmt_many([v for column in columns for v in column], 3, sign=True)
    parts = [_STYLE + (HIDDEN_NOTE if state.hidden else "")]
    for i in range(1, n + 1):
        template, kinds = _rows_template(n, i, hidden, state.hidden)
        fill: list[object] = []
        for k, (term, kind) in enumerate(zip(terms, kinds, strict=True)):
            if kind == "m":  # a lesson exercise asks for it: no number, no bar
                continue
            value = columns[k][i - 1]
            width = min(50.0, 50.0 * abs(value) / scale)
            fill += (50.0 if value >= 0 else 50.0 - width, width, value, shown[k * n + i - 1])
            if kind == "s":
                fill.append(_substitution(i, term, state, derived))
        parts += (_joint_head(arm, i, hidden), template % tuple(fill))
    parts[-1] += (
        '<div class="rdl rdl-note">h<sub>ijk</sub> are the symmetric coefficients '
        "½(∂H<sub>ij</sub>/∂q<sub>k</sub> + ∂H<sub>ik</sub>/∂q<sub>j</sub> − "
        "∂H<sub>jk</sub>/∂q<sub>i</sub>) (Christoffel symbols of the first kind), so "
        f"Coriolis sums j &lt; k with a factor 2. Bars: half width = {scale:g} N·m.</div>"
    )
    return tuple(parts)


def render_ledger(state: RobotState, derived: RobotDerived) -> str:
    """One block per joint: eq. 13's formula, the five groups with bars, and the total
    (``ledger_parts`` as one string)."""
    return "".join(ledger_parts(state, derived))


def _matrix(rows: list[list[str]]) -> str:
    body = "".join("<mtr>" + "".join(f"<mtd>{c}</mtd>" for c in r) + "</mtr>" for r in rows)
    return f"<mrow>{mo('[')}<mtable>{body}</mtable>{mo(']')}</mrow>"


def _mn(text: str) -> str:
    """A number ``fmt`` wrote, as MathML (``app.views.mathml.num``, written out: fmt
    gives digits, a point and a minus sign only, so there is nothing to escape)."""
    if text.startswith(MINUS):
        return f"<mrow><mo>{MINUS}</mo><mn>{text[1:]}</mn></mrow>"
    return f"<mn>{text}</mn>"


def render_matrices(state: RobotState, derived: RobotDerived) -> str:
    """τ = H q̈ + C + G (eq. 13 in matrix form) with today's numbers, and the h_ijk."""
    n = state.arm.n
    split = derived.split
    if state.hidden == "all":
        return (
            '<div class="rdl" data-testid="robot-matrices">'
            '<div class="rdl-h3">τ = H q̈ + C(q, q̇) + G(q) (eq. 13), SI units</div>'
            f"{HIDDEN_NOTE}</div>"
        )
    veiled = state.hidden == "christoffel"
    # every number of the equation formatted in one call: H row by row, C, G, tau, qdd
    numbers = [_mn(text) for text in fmt_many(
        [*split.H.ravel().tolist(), *split.C.tolist(), *split.G.tolist(),
         *split.total.tolist(), *state.qdd]
    )]  # fmt: skip
    H = [numbers[r * n : (r + 1) * n] for r in range(n)]
    nn = n * n
    col = [[mi("?") if veiled else v] for v in numbers[nn : nn + n]]
    grav = [[v] for v in numbers[nn + n : nn + 2 * n]]
    tau = [[mi("?") if veiled else v] for v in numbers[nn + 2 * n : nn + 3 * n]]
    qdd = [[v] for v in numbers[nn + 3 * n :]]
    eq = math_block(
        _matrix(tau),
        mo("="),
        _matrix(H),
        _matrix(qdd),
        mo("+"),
        _matrix(col),
        mo("+"),
        _matrix(grav),
    )
    table = HIDDEN_NOTE if veiled else ""
    if n <= EXPANDED_UP_TO and not veiled:
        cells = []
        for i in range(n):
            for j in range(n):
                for k in range(j, n):
                    value = float(split.christoffel[i, j, k])
                    name = f"h<sub>{i + 1}{j + 1}{k + 1}</sub>"
                    cells.append(f"<tr><td>{name}</td><td>{fmt(value, 4)}</td></tr>")
        table = (
            '<div class="rdl-h3">The coefficients h<sub>ijk</sub> (kg·m², j ≤ k)</div>'
            f'<table class="rdl-entries" data-testid="christoffel">{"".join(cells)}</table>'
        )
    return (
        '<div class="rdl" data-testid="robot-matrices">'
        '<div class="rdl-h3">τ = H q̈ + C(q, q̇) + G(q) (eq. 13), SI units</div>'
        f'<div class="rdl-mat">{eq}</div>'
        "<div class='rdl-note'>H: the inertia matrix (symmetric, positive definite); "
        "C: every velocity product, centripetal plus Coriolis; G: gravity.</div>"
        f"{table}</div>"
    )


def render_state(state: RobotState, key: str) -> str:
    """The hidden test and automation element: the browser's state in SI and the arm."""

    def attr(value: object) -> str:
        return html.escape(json.dumps(value), quote=True)

    return (
        '<div data-testid="state" style="display:none"'
        f' data-q="{attr(list(state.q))}" data-qd="{attr(list(state.qd))}"'
        f' data-qdd="{attr(list(state.qdd))}"'
        f' data-terms="{attr(sorted(state.visible_terms))}"'
        f' data-hidden="{html.escape(state.hidden)}"'
        f' data-arm="{_arm_attr(state.arm, key)}"></div>'
    )


@lru_cache(maxsize=32)
def _arm_attr(arm: SerialArm, key: str) -> str:
    """``data-arm``, escaped: it only changes with the arm, so it is built once."""
    return html.escape(json.dumps(describe_arm(arm, key)), quote=True)
