"""Read-only HTML panels: the five-term torque ledger, the matrix form, the state element.

Each panel is one ``gui.add_html`` handle whose content is rebuilt from
(state, derived) on every change. Symbolic parts are cached MathML strings (see
``app.views.mathml``); only numbers are formatted per update.

Test hooks (kept exactly):
- ``data-testid="tau{i}-{term}"`` with ``data-value`` = repr of the SI value (N·m),
  one element per joint i in 1, 2 and term in TERMS + ("total",);
- ``data-testid="state"`` with ``data-q``, ``data-qd``, ``data-qdd`` (JSON arrays,
  SI, radians), ``data-params`` (JSON object m1 ... g) and ``data-arm`` (JSON: the
  arm's description, ``SerialArm.describe``, with ``key`` "lecture2").
"""

from __future__ import annotations

import functools
import html
import json
import math
import threading
from collections.abc import Callable
from functools import cache
from typing import TYPE_CHECKING, Any, TypeVar

from app.state import TERM_COLOURS, TERM_TITLES, TERMS, ArmState, Derived, recompute
from app.views.a11y import A11Y_HTML
from app.views.mathml import (
    DDOT,
    DOT,
    MINUS,
    fmt,
    math_block,
    math_inline,
    mi,
    mn,
    mo,
    mo_between,
    msub,
    num,
    row,
    sym,
    theta,
)
from app.viser_compat import wire

_T = TypeVar("_T")

if TYPE_CHECKING:
    import viser

__all__ = [
    "PANEL_CSS",
    "PLAYING_OPTION",
    "VALUES_HIDDEN_OPTION",
    "MatrixPanelView",
    "StateView",
    "TorquePanelView",
    "bar_scale",
    "render_matrices",
    "render_state",
    "render_torques",
]

PANEL_CSS = (
    """
<style>
.rdl{font-family:inherit;font-size:14px;line-height:1.35;color:#1d1d22;padding:4px 12px 10px 12px}
.rdl math{font-family:"STIX Two Math","Cambria Math","Latin Modern Math","DejaVu Math TeX Gyre",
 math;font-size:1.12em}
.rdl-top{padding-bottom:0}
.rdl-bottom{padding-top:0;margin-bottom:8px}
.rdl-numeric{margin:0 0 4px 0}
.rdl-sum{font-size:1.07em;line-height:1.6;overflow-wrap:anywhere;font-variant-numeric:tabular-nums}
.rdl-nt{white-space:nowrap}
.rdl-nt sub{font-size:0.75em}
.rdl-entries{font-size:0.93em;border-collapse:collapse;margin:2px 0}
.rdl-entries td{padding:1px 10px 1px 0;font-variant-numeric:tabular-nums}
.rdl-head{display:flex;justify-content:space-between;align-items:baseline;
 border-bottom:1px solid #d5d5db;padding-bottom:2px;margin-bottom:4px}
.rdl-head b{font-size:1.07em}
.rdl-head span{font-size:0.86em;color:#666}
.rdl-formula{margin:6px 0 8px 0;overflow-x:auto;overflow-y:hidden}
.rdl-formula math{font-size:1.2em}
.rdl-fp{white-space:nowrap;display:inline-block;margin:1px 0}
.rdl-t{border-bottom:3px solid var(--c);padding:0 1px}
.rdl-row{display:grid;grid-template-columns:7.2em minmax(40px,1fr) minmax(5.6em,max-content);
 align-items:center;height:1.5em;white-space:nowrap}
.rdl-name{font-size:0.96em;overflow:hidden}
.rdl-sw{display:inline-block;width:11px;height:11px;border-radius:2px;margin-right:6px;
 background:var(--c);vertical-align:-1px}
.rdl-sub{padding:0 2px 5px 19px;font-size:0.93em;color:#333;height:1.4em;white-space:nowrap;
 overflow:hidden}
.rdl-val{text-align:right;font-variant-numeric:tabular-nums;font-weight:600;font-size:1.04em}
.rdl-track{position:relative;height:12px;background:#eeeef2;border-radius:2px;margin:0 4px}
.rdl-zero{position:absolute;left:50%;top:-3px;bottom:-3px;width:1px;background:#777}
.rdl-fill{position:absolute;top:0;bottom:0;background:var(--c);border-radius:1px}
.rdl-total{border-top:1px solid #b9b9c2;font-weight:700;padding-top:3px;height:1.7em}
.rdl-dim{opacity:.18}
.rdl-note{font-size:0.86em;color:#555;margin:4px 0 0 0}
.rdl-mat{margin:6px 0 10px 0;overflow-x:auto;overflow-y:hidden}
.rdl-mat math{font-size:1.08em}
.rdl-defs{font-size:0.93em;margin:4px 0}
.rdl-defs div{margin:3px 0}
.rdl-h3{font-weight:600;font-size:0.93em;margin:10px 0 2px 0;color:#333}
</style>
"""
    + A11Y_HTML
)
"""Shared styles, the live region and the accessibility script (app.views.a11y): sent once
per browser in its own (never updated) HTML element."""

_UNIT_TORQUE = "N·m"


# ------------------------------------------------------------------ small helpers


def _short(value: float) -> str:
    """A joint rate for a substitution: at most 3 decimals, no trailing zeros."""
    text = f"{value:.3f}".rstrip("0").rstrip(".")
    if text in ("-0", ""):
        text = "0"
    return text.replace("-", MINUS)


def _chip(term: str, content: str, dim: bool) -> str:
    """A term of the symbolic formula, underlined in its colour (dimmed when hidden)."""
    cls = "rdl-t rdl-dim" if dim else "rdl-t"
    return f'<mrow class="{cls}" style="--c:{TERM_COLOURS[term]}">{content}</mrow>'


def bar_scale(values: list[float]) -> float:
    """A round number (1, 2 or 5 × 10^k N·m) at least as large as every |value|."""
    peak = max((abs(v) for v in values if math.isfinite(v)), default=0.0)
    if peak <= 1e-12:
        return 1.0
    exponent = math.floor(math.log10(peak))
    for mantissa in (1.0, 2.0, 5.0, 10.0):
        candidate = mantissa * 10.0**exponent
        if candidate >= peak * (1.0 - 1e-12):
            return candidate
    return 10.0 ** (exponent + 1)


# ------------------------------------------------------------------ torque panel

# The symbolic term of each joint (lecture eqs. 11-12), as cached MathML. The sign
# that belongs to a term stays inside its chip; "+" between chips is added later.
_TERM_SYMBOLS: dict[tuple[int, str], tuple[str, str]] = {
    # (joint, term): (sign, MathML of the term without its sign)
    (1, "inertial"): ("+", row(sym("H", "11"), theta(1, 2))),
    (1, "coupling"): ("+", row(sym("H", "12"), theta(2, 2))),
    (1, "centripetal"): (MINUS, row(mi("h"), theta(2, 1, 2))),
    (1, "coriolis"): (MINUS, row(mn("2"), mi("h"), theta(1, 1), theta(2, 1))),
    (1, "gravity"): ("+", sym("G", "1")),
    (2, "inertial"): ("+", row(sym("H", "22"), theta(2, 2))),
    (2, "coupling"): ("+", row(sym("H", "21"), theta(1, 2))),
    (2, "centripetal"): ("+", row(mi("h"), theta(1, 1, 2))),
    (2, "coriolis"): ("+", mn("0")),
    (2, "gravity"): ("+", sym("G", "2")),
}


@cache
def _formula(joint: int, hidden: frozenset[str]) -> str:
    """τ_i = (the terms of eq. 11 or 12, each underlined in its colour), cached per hidden set.

    One small <math> per term, so the line breaks between terms in a narrow panel
    (a browser never breaks inside a <math>); "τ_i =" stays with the first term.
    """
    pieces: list[list[str]] = [[sym("τ", str(joint)), mo("=")]]
    for k, term in enumerate(t for t in TERMS if (joint, t) != (2, "coriolis")):
        # joint 2 has no θ̇1θ̇2 product (h_212 = h_221 = 0), so eq. (12) has four terms
        sign, body = _TERM_SYMBOLS[(joint, term)]
        piece = pieces[0] if k == 0 else []
        if k > 0 or sign == MINUS:
            piece.append(mo_between(sign) if k > 0 else mo(sign))
        piece.append(_chip(term, body, term in hidden))
        if k > 0:
            pieces.append(piece)
    return " ".join(f'<span class="rdl-fp">{math_inline(*piece)}</span>' for piece in pieces)


# The ledger's per-term lines are plain HTML, not MathML: a browser lays MathML out
# several times slower, and these lines change on every update. The symbolic
# formulas above them (MathML) only change when a term is shown or hidden.
_HTML_THETA = {0: "θ", 1: "θ\u0307", 2: "θ\u0308"}


def _ht(joint: int, dots: int, power: int = 1) -> str:
    text = f"{_HTML_THETA[dots]}<sub>{joint}</sub>"
    return text + (f"<sup>{power}</sup>" if power > 1 else "")


_TERM_HTML: dict[tuple[int, str], str] = {
    (1, "inertial"): f"<i>H</i><sub>11</sub>{_ht(1, 2)}",
    (1, "coupling"): f"<i>H</i><sub>12</sub>{_ht(2, 2)}",
    (1, "centripetal"): f"−<i>h</i>{_ht(2, 1, 2)}",
    (1, "coriolis"): f"−2<i>h</i>{_ht(1, 1)}{_ht(2, 1)}",
    (1, "gravity"): "<i>G</i><sub>1</sub>",
    (2, "inertial"): f"<i>H</i><sub>22</sub>{_ht(2, 2)}",
    (2, "coupling"): f"<i>H</i><sub>21</sub>{_ht(1, 2)}",
    (2, "centripetal"): f"<i>h</i>{_ht(1, 1, 2)}",
    (2, "coriolis"): "0",
    (2, "gravity"): "<i>G</i><sub>2</sub>",
}


def _hnum(value: float, digits: int = 3) -> str:
    """A factor in a product: negative values in brackets, (−0.255)."""
    text = fmt(value, digits)
    return f"({text})" if text.startswith(MINUS) else text


def _hrate(value: float, power: int = 1) -> str:
    text = _short(value)
    base = f"({text})" if text.startswith(MINUS) else text
    return base + (f"<sup>{power}</sup>" if power > 1 else "")


def _substitution(joint: int, term: str, state: ArmState, derived: Derived) -> str:
    """The term with today's numbers as HTML, e.g. H11 θ̈1 = 2.118 × 0.5."""
    H = derived.terms.H.tolist()
    h = derived.h
    qd1, qd2 = state.qd
    qdd1, qdd2 = state.qdd
    x = " × "
    if joint == 1:
        rhs = {
            "inertial": lambda: _hnum(H[0][0]) + x + _hrate(qdd1),
            "coupling": lambda: _hnum(H[0][1]) + x + _hrate(qdd2),
            "centripetal": lambda: "−" + _hnum(h) + x + _hrate(qd2, 2),
            "coriolis": lambda: "−2" + x + _hnum(h) + x + _hrate(qd1) + x + _hrate(qd2),
            "gravity": lambda: fmt(float(derived.terms.G[0])),
        }[term]()
    else:
        if term == "coriolis":
            return f"0 (no {_ht(1, 1)}{_ht(2, 1)} product at joint 2)"
        rhs = {
            "inertial": lambda: _hnum(H[1][1]) + x + _hrate(qdd2),
            "coupling": lambda: _hnum(H[1][0]) + x + _hrate(qdd1),
            "centripetal": lambda: _hnum(h) + x + _hrate(qd1, 2),
            "gravity": lambda: fmt(float(derived.terms.G[1])),
        }[term]()
    return f"{_TERM_HTML[(joint, term)]} = {rhs}"


def _bar(value: float, scale: float) -> str:
    width = min(50.0, 50.0 * abs(value) / scale)
    left = 50.0 if value >= 0 else 50.0 - width
    return (
        '<div class="rdl-track"><div class="rdl-zero"></div>'
        f'<div class="rdl-fill" style="left:{left:.2f}%;width:{width:.2f}%"></div></div>'
    )


def _value_cell(joint: int, term: str, value: float) -> str:
    return (
        f'<span class="rdl-val" data-testid="tau{joint}-{term}" data-value="{value!r}">'
        f"{fmt(value, 3, sign=True)}</span>"
    )


def hidden_terms(state: ArmState) -> frozenset[str]:
    """The term keys the user has switched off."""
    return frozenset(t for t in TERMS if not state.view.shows(t))


def torque_scale(state: ArmState, derived: Derived) -> float:
    """One bar scale for both joints, over every shown term and the totals."""
    hidden = hidden_terms(state)
    return bar_scale(
        [
            derived.term(j, t)
            for j in (1, 2)
            for t in (*TERMS, "total")
            if t == "total" or t not in hidden
        ]
    )


@cache
def render_formula(joint: int, hidden: frozenset[str]) -> str:
    """Joint i's heading and symbolic formula (eq. 11 or 12): static MathML, cached."""
    return (
        '<div class="rdl rdl-top">'
        f'<div class="rdl-head"><b>Joint {joint}</b>'
        f"<span>torque of motor {joint} on link {joint}, {_UNIT_TORQUE}</span></div>"
        f'<div class="rdl-formula">{_formula(joint, hidden)}</div></div>'
    )


def _numeric_formula(joint: int, derived: Derived, hidden: frozenset[str]) -> str:
    """τ_i = the five values, signed and coloured, = the total (HTML that wraps).

    Plain HTML rather than MathML: the line breaks between terms when the numbers
    are long, so "= total" never runs out of the panel.
    """
    parts = [f'<span class="rdl-nt">τ<sub>{joint}</sub> =</span>']
    for k, term in enumerate(t for t in TERMS if (joint, t) != (2, "coriolis")):
        value = derived.term(joint, term)
        text = fmt(value, 3)
        negative = text.startswith(MINUS)
        magnitude = text[1:] if negative else text
        op = (MINUS if negative else "+") if (k > 0 or negative) else ""
        dim = " rdl-dim" if term in hidden else ""
        chip = f'<span class="rdl-t{dim}" style="--c:{TERM_COLOURS[term]}">{magnitude}</span>'
        parts.append(f'<span class="rdl-nt">{op + " " if op else ""}{chip}</span>')
    total = fmt(derived.term(joint, "total"), 3)
    parts.append(f'<span class="rdl-nt">= <b>{total}</b></span>')
    return f'<div class="rdl-sum" data-testid="sum-tau{joint}">' + " ".join(parts) + "</div>"


def render_ledger(joint: int, state: ArmState, derived: Derived, scale: float) -> str:
    """Joint i's numbers: τ_i with values substituted, then one row per term and the total."""
    hidden = hidden_terms(state)
    out = [
        '<div class="rdl rdl-bottom">',
        f'<div class="rdl-numeric">{_numeric_formula(joint, derived, hidden)}</div>',
    ]
    for term in TERMS:
        value = derived.term(joint, term)
        style = f"--c:{TERM_COLOURS[term]}" + (";display:none" if term in hidden else "")
        out.append(
            f'<div class="rdl-term" style="{style}"><div class="rdl-row">'
            f'<span class="rdl-name"><span class="rdl-sw"></span>{TERM_TITLES[term]}</span>'
            f"{_bar(value, scale)}{_value_cell(joint, term, value)}</div>"
            f'<div class="rdl-sub">{_substitution(joint, term, state, derived)}</div></div>'
        )
    total = derived.term(joint, "total")
    out.append(
        '<div class="rdl-row rdl-total" style="--c:#000000">'
        f'<span class="rdl-name"><span class="rdl-sw"></span>total τ<sub>{joint}</sub></span>'
        f"{_bar(total, scale)}{_value_cell(joint, 'total', total)}</div>"
    )
    if joint == 2:
        notes = [
            f'<span data-testid="bar-scale" data-value="{scale!r}">Bars: half width = '
            f"{fmt_scale(scale)} {_UNIT_TORQUE}, kept until you press “Rescale bars”.</span>"
        ]
        peak = max(abs(derived.term(j, t)) for j in (1, 2) for t in (*TERMS, "total"))
        if peak > scale * (1.0 + 1e-12):
            notes.append(
                '<b data-testid="bar-beyond">Some values are beyond the bars\' ends '
                "(press Rescale bars).</b>"
            )
        if hidden:
            names = ", ".join(TERM_TITLES[t] for t in TERMS if t in hidden)
            notes.append(f"Hidden: {names} (still counted in τ).")
        notes.append(
            "Velocity terms split with the symmetric Christoffel symbols h<sub>ijk</sub> "
            "(lecture eq. 13); see Matrices."
        )
        out.append('<div class="rdl-note">' + " ".join(notes) + "</div>")
    out.append("</div>")
    return "".join(out)


def fmt_scale(scale: float) -> str:
    """A bar scale for the screen (1, 2 or 5 × 10^k; a true minus in the exponent)."""
    return f"{scale:g}".replace("-", MINUS)


def render_torques(state: ArmState, derived: Derived, scale: float | None = None) -> str:
    """The whole torque panel as one string (formulas and ledgers of both joints)."""
    hidden = hidden_terms(state)
    scale = torque_scale(state, derived) if scale is None else scale
    return "".join(
        render_formula(j, hidden) + render_ledger(j, state, derived, scale) for j in (1, 2)
    )


# ------------------------------------------------------------------ matrix panel


def _column(entries: list[str]) -> str:
    rows = "".join(f"<mtr><mtd>{e}</mtd></mtr>" for e in entries)
    return row(mo("["), f"<mtable>{rows}</mtable>", mo("]"))


def _matrix(entries: list[list[str]]) -> str:
    rows = "".join("<mtr>" + "".join(f"<mtd>{e}</mtd>" for e in r) + "</mtr>" for r in entries)
    return row(mo("["), f'<mtable columnspacing="0.8em">{rows}</mtable>', mo("]"))


def _tint(term: str, content: str, hidden: frozenset[str]) -> str:
    colour = TERM_COLOURS[term]
    cls = ' class="rdl-dim"' if term in hidden else ""
    return f'<mrow{cls} style="color:{colour}">{content}</mrow>'


def _sq(letter: str, sub: str) -> str:
    """A squared subscripted symbol, e.g. l_c1²."""
    index = mn(sub) if sub.isdigit() else mi(sub, normal=True)
    return f"<msubsup>{mi(letter)}{index}{mn('2')}</msubsup>"


_SPACE = '<mspace width="0.17em"></mspace>'


def _fn(name: str, *arg: str) -> str:
    """cos θ2, sin θ2, cos(θ1 + θ2): an upright function name and a thin space."""
    return row(mi(name, normal=True), _SPACE, *arg)


_QDD = f'<mover accent="true">{mi("q")}{mo(DDOT)}</mover>'
_QD = f'<mover accent="true">{mi("q")}{mo(DOT)}</mover>'
_Q12 = row(mo("("), sym("θ", "1"), mo("+"), sym("θ", "2"), mo(")"))

_MATRIX_SYMBOLIC = math_block(
    mi("τ"),
    mo("="),
    row(mi("H"), mo("("), mi("q"), mo(")")),
    _QDD,
    mo("+"),
    row(mi("C"), mo("("), mi("q"), mo(","), _QD, mo(")")),
    mo("+"),
    row(mi("G"), mo("("), mi("q"), mo(")")),
)

_DEFINITIONS: tuple[tuple[str, str], ...] = (
    (
        sym("H", "11"),
        row(
            sym("m", "1"),
            _sq("l", "c1"),
            mo("+"),
            sym("I", "1"),
            mo("+"),
            sym("m", "2"),
            mo("("),
            _sq("l", "1"),
            mo("+"),
            _sq("l", "c2"),
            mo("+"),
            mn("2"),
            sym("l", "1"),
            sym("l", "c2"),
            _fn("cos", sym("θ", "2")),
            mo(")"),
            mo("+"),
            sym("I", "2"),
        ),
    ),
    (
        row(sym("H", "12"), mo("="), sym("H", "21")),
        row(
            sym("m", "2"),
            mo("("),
            _sq("l", "c2"),
            mo("+"),
            sym("l", "1"),
            sym("l", "c2"),
            _fn("cos", sym("θ", "2")),
            mo(")"),
            mo("+"),
            sym("I", "2"),
        ),
    ),
    (sym("H", "22"), row(sym("m", "2"), _sq("l", "c2"), mo("+"), sym("I", "2"))),
    (mi("h"), row(sym("m", "2"), sym("l", "1"), sym("l", "c2"), _fn("sin", sym("θ", "2")))),
    (
        sym("G", "1"),
        row(
            sym("m", "1"),
            sym("l", "c1"),
            mi("g"),
            _fn("cos", sym("θ", "1")),
            mo("+"),
            sym("m", "2"),
            mi("g"),
            mo("("),
            sym("l", "c2"),
            _fn("cos", _Q12),
            mo("+"),
            sym("l", "1"),
            _fn("cos", sym("θ", "1")),
            mo(")"),
        ),
    ),
    (sym("G", "2"), row(sym("m", "2"), mi("g"), sym("l", "c2"), _fn("cos", _Q12))),
)


def _partial(num_sym: str, den_sym: str) -> str:
    return f"<mfrac><mrow><mo>∂</mo>{num_sym}</mrow><mrow><mo>∂</mo>{den_sym}</mrow></mfrac>"


_CHRISTOFFEL = math_inline(
    sym("h", "ijk"),
    mo("="),
    "<mfrac><mn>1</mn><mn>2</mn></mfrac>",
    mo("("),
    _partial(sym("H", "ij"), sym("q", "k")),
    mo("+"),
    _partial(sym("H", "ik"), sym("q", "j")),
    mo(MINUS),
    _partial(sym("H", "jk"), sym("q", "i")),
    mo(")"),
)


def _qd(index: str, power: int = 1) -> str:
    """q̇_j (or q̇_j²) as MathML."""
    dotted = f'<mover accent="true">{mi("q")}{mo(DOT)}</mover>'
    sub = mi(index)
    if power == 1:
        return msub(dotted, sub)
    return f"<msubsup>{dotted}{sub}{mn(str(power))}</msubsup>"


_SUM_C = math_inline(
    sym("C", "i"),
    mo("="),
    msub(mo("Σ"), mi("j,k", normal=True)),
    sym("h", "ijk"),
    _qd("j"),
    _qd("k"),
)
_SUM_CENT = math_inline(msub(mo("Σ"), mi("j")), sym("h", "ijj"), _qd("j", 2))
_SUM_COR = math_inline(msub(mo("Σ"), mi("j≠k", normal=True)), sym("h", "ijk"), _qd("j"), _qd("k"))
_COR1 = math_inline(mo(MINUS), mn("2"), mi("h"), theta(1, 1), theta(2, 1))

_STATIC_MATRIX_NOTES = (
    '<div class="rdl-h3">How C is split into centripetal and Coriolis</div><div class="rdl-defs">'
    f"<div>{_SUM_C}, with the symmetric Christoffel symbols of the first kind "
    "(lecture eq. 13):</div>"
    f"<div>{_CHRISTOFFEL}</div>"
    f"<div>centripetal = {_SUM_CENT}, Coriolis = {_SUM_COR}. "
    "For this arm h<sub>112</sub> = h<sub>121</sub> = −h, so joint 1 gets "
    f"{_COR1} (the corrected eq. 19); h<sub>212</sub> = h<sub>221</sub> = 0, so joint 2 "
    "has no Coriolis term. Other splits of C give the same sums.</div></div>"
)


def render_matrices(state: ArmState, derived: Derived) -> str:
    """τ = H q̈ + C + G with numbers, H q̈ and C split by term, and the entries of eqs. 11-12."""
    t = derived.terms
    hidden = frozenset(x for x in TERMS if not state.view.shows(x))
    H = t.H

    def vec(term: str | None, values: Any) -> str:
        a, b = values.tolist() if hasattr(values, "tolist") else values
        column = _column([num(float(a), 3), num(float(b), 3)])
        return column if term is None else _tint(term, column, hidden)

    h_list = H.tolist()

    def entry(term: str, r: int, c: int) -> str:
        return _tint(term, num(h_list[r][c], 3), hidden)

    h_matrix = _matrix(
        [
            [entry("inertial", 0, 0), entry("coupling", 0, 1)],
            [entry("coupling", 1, 0), entry("inertial", 1, 1)],
        ]
    )
    hq = (t.inertial[0] + t.coupling[0], t.inertial[1] + t.coupling[1])
    line1 = math_block(
        vec(None, t.total),
        mo("="),
        vec(None, hq),
        mo("+"),
        vec(None, t.C),
        mo("+"),
        vec("gravity", t.G),
    )
    line2 = math_block(
        mi("H"), _QDD, mo("="), h_matrix, vec(None, state.qdd), mo("="), vec(None, hq)
    )
    line3 = math_block(
        mi("H"),
        _QDD,
        mo("="),
        vec("inertial", t.inertial),
        mo("+"),
        vec("coupling", t.coupling),
    )
    line4 = math_block(
        mi("C"),
        mo("="),
        vec("centripetal", t.centripetal),
        mo("+"),
        vec("coriolis", t.coriolis),
    )
    p = state.params
    q1, q2 = state.q
    values = (
        ("H<sub>11</sub>", f"{fmt(H[0, 0], 4)} kg·m²"),
        ("H<sub>12</sub> = H<sub>21</sub>", f"{fmt(H[0, 1], 4)} kg·m²"),
        ("H<sub>22</sub>", f"{fmt(H[1, 1], 4)} kg·m²"),
        ("h", f"{fmt(derived.h, 4)} kg·m²"),
        ("G<sub>1</sub>", f"{fmt(t.G[0], 3)} N·m"),
        ("G<sub>2</sub>", f"{fmt(t.G[1], 3)} N·m"),
    )
    entries = "".join(f"<tr><td>{name}</td><td>{value}</td></tr>" for name, value in values)
    return (
        '<div class="rdl rdl-top">'
        '<div class="rdl-h3">Matrix form</div>'
        f'<div class="rdl-mat">{_MATRIX_SYMBOLIC}</div>'
        '<div class="rdl-note">With the numbers (gravity in green):</div>'
        f'<div class="rdl-mat">{line1}</div>'
        f'<div class="rdl-mat">{line2}</div>'
        f'<div class="rdl-mat">{line3}</div>'
        f'<div class="rdl-mat">{line4}</div>'
        '<div class="rdl-note">Diagonal of H: inertial (blue); off-diagonal: coupling (pink). '
        "τ, C, G in N·m; H in kg·m²; q̈ in rad/s². "
        f"Now θ1 = {fmt(math.degrees(q1), 1)}°, θ2 = {fmt(math.degrees(q2), 1)}°, "
        f"g = {p.g:g} m/s².</div>"
        f'<table class="rdl-entries">{entries}</table></div>'
    )


MATRIX_DEFINITIONS = (
    '<div class="rdl rdl-bottom"><div class="rdl-h3">The entries (eqs. 11–12)</div>'
    '<div class="rdl-defs">'
    + "".join(f"<div>{math_inline(lhs, mo('='), rhs)}</div>" for lhs, rhs in _DEFINITIONS)
    + f"</div>{_STATIC_MATRIX_NOTES}</div>"
)
"""The symbolic entries of H, h and G and how C is split: static, sent once."""


# ------------------------------------------------------------------ state element


def render_state(state: ArmState) -> str:
    """The hidden test/automation element: the browser's state in SI."""

    def attr(value: object) -> str:
        return html.escape(json.dumps(value), quote=True)

    return (
        '<div data-testid="state" style="display:none"'
        f' data-q="{attr(list(state.q))}" data-qd="{attr(list(state.qd))}"'
        f' data-qdd="{attr(list(state.qdd))}" data-params="{attr(state.params.as_dict())}"'
        f' data-mode="{attr(state.view.mode)}"'
        f' data-terms="{attr(sorted(state.view.visible_terms))}"'
        f' data-arm="{attr(_arm_description(state.params))}"></div>'
    )


@functools.lru_cache(maxsize=16)
def _arm_description(params: Any) -> dict[str, Any]:
    """The lecture arm as ``data-arm`` describes every arm (app.features.robot.panels)."""
    from app.physics import SerialArm

    out = SerialArm.from_arm_params(params).describe()
    out["key"] = "lecture2"
    return out


# ------------------------------------------------------------------ the views


def _shared(render: Callable[[ArmState], _T]) -> Callable[[ArmState], _T]:
    """``render(state)`` remembered for the last few states, for every browser at once.

    The panels are functions of the state alone (derived = recompute(state)), so
    sessions showing the same state -- a lecture's followers -- render it once.
    """
    return functools.lru_cache(maxsize=16)(render)


class _HtmlView:
    """A view that owns one HTML handle and re-renders it when its content changes."""

    def __init__(self, gui: viser.GuiApi) -> None:
        self._last = ""
        self.handle = gui.add_html("")

    def _render(self, state: ArmState, derived: Derived) -> str:
        raise NotImplementedError

    def update(self, state: ArmState, derived: Derived, previous: ArmState | None) -> None:
        content = self._render(state, derived)
        if content != self._last:
            wire.set_content(self.handle, content)
            self._last = content


VALUES_HIDDEN_OPTION = "values.hidden"
"""View option: while True (a lesson exercise asks for one of these numbers), the torque
and matrix panels show a note instead of their numbers."""
_VALUES_HIDDEN_HTML = (
    '<div class="rdl" data-testid="values-hidden"><p>The numbers are hidden until you '
    "solve the lesson's exercise or show its solution.</p></div>"
)


@functools.lru_cache(maxsize=16)
def _torque_contents(state: ArmState, scale: float) -> tuple[str, str, str, str]:
    """Formula and ledger of joints 1 and 2 for ``state`` with bars of half width ``scale``."""
    hidden = hidden_terms(state)
    formulas = (render_formula(1, hidden), render_formula(2, hidden))
    if state.view.option(VALUES_HIDDEN_OPTION, False):  # a lesson exercise asks for them
        return (formulas[0], _VALUES_HIDDEN_HTML, formulas[1], "")
    derived = recompute(state)
    if state.view.option(PLAYING_OPTION, False):  # a motion plays: light rows only
        return (
            formulas[0],
            render_playing_ledger(1, state, derived, scale),
            formulas[1],
            render_playing_ledger(2, state, derived, scale),
        )
    return (
        formulas[0],
        render_ledger(1, state, derived, scale),
        formulas[1],
        render_ledger(2, state, derived, scale),
    )


class TorquePanelView:
    """Per joint: the symbolic τ_i (MathML, redrawn only when the shown terms change),
    then τ_i with numbers, each term's value, substitution and signed bar.

    The bars keep one scale (half width in N·m) so that poses can be compared: it is
    chosen at the first drawing and after Reset, and changes only when the student
    presses "Rescale bars". Below the ledgers, a polite live region states both
    totals for screen readers; the page updates it once a value has settled
    (app.views.a11y), not on every frame of a drag.
    """

    def __init__(self, gui: viser.GuiApi) -> None:
        self._handles = []
        for _joint in (1, 2):
            self._handles.append(gui.add_html(""))  # formula
            self._handles.append(gui.add_html(""))  # ledger
        self._last: list[str | None] = [None] * 4
        self._lock = threading.RLock()
        self.scale: float | None = None
        self._state: ArmState | None = None
        self._derived: Derived | None = None
        self.rescale_button = gui.add_button(
            "Rescale bars", hint="Fit the bars' scale to the values shown now"
        )
        self.rescale_button.on_click(lambda _event: self.rescale())
        self.totals = gui.add_html("")
        self._last_totals = ""

    def rescale(self) -> None:
        """Fit the bar scale to the values shown now and redraw the ledgers."""
        with self._lock:
            if self._state is None or self._derived is None:
                return
            self.scale = torque_scale(self._state, self._derived)
            self._draw(self._state)

    def reset(self) -> None:
        """Reset: the next drawing chooses the scale again."""
        with self._lock:
            self.scale = None

    def update(self, state: ArmState, derived: Derived, previous: ArmState | None) -> None:
        with self._lock:
            self._state, self._derived = state, derived
            if self.scale is None:
                self.scale = torque_scale(state, derived)
            self._draw(state)

    def _draw(self, state: ArmState) -> None:
        assert self.scale is not None
        for k, content in enumerate(_torque_contents(state, self.scale)):
            if self._last[k] is not content and self._last[k] != content:
                wire.set_content(self._handles[k], content)
                self._last[k] = content
        totals = _totals_html(state)
        if totals != self._last_totals:
            wire.set_content(self.totals, totals)
            self._last_totals = totals


@_shared
def _totals_html(state: ArmState) -> str:
    """The totals for the live region, as data the page announces once they settle."""
    if state.view.option(VALUES_HIDDEN_OPTION, False):
        text = "Torque values are hidden for the lesson's exercise."
    else:
        derived = recompute(state)
        t1 = fmt(derived.term(1, "total"), 3)
        t2 = fmt(derived.term(2, "total"), 3)
        text = f"Joint torques: τ1 = {t1} {_UNIT_TORQUE}, τ2 = {t2} {_UNIT_TORQUE}."
    return (
        f'<div data-testid="torque-totals" data-text="{html.escape(text, quote=True)}"'
        ' style="display:none"></div>'
    )


class MatrixPanelView(_HtmlView):
    """τ = H(q) q̈ + C(q, q̇) + G(q) as numbers, then (static) the entries and the split of C."""

    def __init__(self, gui: viser.GuiApi) -> None:
        super().__init__(gui)
        self.definitions = gui.add_html(MATRIX_DEFINITIONS)

    def _render(self, state: ArmState, derived: Derived) -> str:
        return _matrix_content(state)


class StateView(_HtmlView):
    """The ``data-testid="state"`` element."""

    def _render(self, state: ArmState, derived: Derived) -> str:
        return _state_content(state)


_state_content = _shared(render_state)


@_shared
def _matrix_content(state: ArmState) -> str:
    if state.view.option(VALUES_HIDDEN_OPTION, False):
        return _VALUES_HIDDEN_HTML
    if state.view.option(PLAYING_OPTION, False):
        return _PLAYING_MATRIX_HTML
    return render_matrices(state, recompute(state))


# ------------------------------------------------------------------ while a motion plays

PLAYING_OPTION = "motion.playing"
"""View option: True while the Simulate tab plays a motion. The ledger then shows only
each term's value and bar (no substituted formula, no MathML to lay out again 30 times
a second) and the matrix panel a note; the full panels come back on pause. Both are
drawn from the same state as the arm, so every frame shows one instant."""
_PLAYING_MATRIX_HTML = (
    '<div class="rdl" data-testid="matrices-playing"><p>A motion is playing. Pause it to '
    "read H, C and G at that instant.</p></div>"
)


def render_playing_ledger(joint: int, state: ArmState, derived: Derived, scale: float) -> str:
    """Joint i's ledger while a motion plays: one row per shown term (value and bar) and
    the total; the same ``data-testid`` hooks as ``render_ledger``."""
    hidden = hidden_terms(state)
    out = ['<div class="rdl rdl-bottom" data-playing="1">']
    for term in (*TERMS, "total"):
        if term in hidden:
            continue
        value = derived.term(joint, term)
        name = f"total τ<sub>{joint}</sub>" if term == "total" else TERM_TITLES[term]
        colour = TERM_COLOURS.get(term, "#000000")
        cls = "rdl-row rdl-total" if term == "total" else "rdl-row"
        width = min(50.0, 50.0 * abs(value) / scale)
        left = 50.0 if value >= 0 else 50.0 - width
        out.append(  # the bar of _bar with fewer digits, the value to 9 significant digits
            f'<div class="{cls}" style="--c:{colour}"><span class="rdl-name">'
            f'<span class="rdl-sw"></span>{name}</span><div class="rdl-track">'
            f'<div class="rdl-zero"></div><div class="rdl-fill" style="left:{left:.1f}%;'
            f'width:{width:.1f}%"></div></div><span class="rdl-val" '
            f'data-testid="tau{joint}-{term}" data-value="{value:.9g}">'
            f"{fmt(value, 3, sign=True)}</span></div>"
        )
    if joint == 2:
        out.append(
            f'<div class="rdl-note">Bars: half width = {scale:g} {_UNIT_TORQUE}. '
            "Pause to see each term worked out.</div>"
        )
    out.append("</div>")
    return "".join(out)
