"""Hand-built MathML for the torque panels.

viser's markdown has no LaTeX renderer, but browsers render MathML natively, so the
panels are HTML with MathML inside (``gui.add_html``). Every symbolic fragment here
is a plain string built once at import; a per-update render only joins cached
fragments with formatted numbers, which costs microseconds (converting LaTeX on
every update would cost milliseconds).
"""

from __future__ import annotations

import html
import re
from collections.abc import Sequence
from functools import cache

__all__ = [
    "DDOT",
    "DOT",
    "MINUS",
    "coeff",
    "fmt",
    "fmt_many",
    "math_block",
    "math_inline",
    "mi",
    "mn",
    "mo",
    "mo_between",
    "msub",
    "msup",
    "num",
    "row",
    "sym",
    "theta",
]

DOT = "\u02d9"  # ˙ (one time derivative)
DDOT = "\u00a8"  # ¨ (two time derivatives)
MINUS = "\u2212"  # − (typographic minus)
_NUMERIC = re.compile(r"[0-9.+\u2212\u2007-]+")


@cache
def mi(text: str, *, normal: bool = False) -> str:
    """An identifier; single Latin letters are italic unless ``normal``. Greek letters
    are upright (many fonts draw an italic θ like ϑ, which students misread)."""
    greek = len(text) == 1 and "\u0391" <= text <= "\u03c9"
    variant = ' mathvariant="normal"' if (normal or greek) and len(text) == 1 else ""
    return f"<mi{variant}>{html.escape(text)}</mi>"


def mn(text: str) -> str:
    """A number (digits, sign, point); anything else is escaped."""
    if text.isdigit() or _NUMERIC.fullmatch(text):
        return f"<mn>{text}</mn>"
    return f"<mn>{html.escape(text)}</mn>"


@cache
def mo(text: str) -> str:
    """An operator."""
    return f"<mo>{html.escape(text)}</mo>"


@cache
def mo_between(text: str) -> str:
    """A binary operator (+, −) that starts its own <math>: without ``form="infix"`` it
    would be drawn as a prefix sign, with no space after it (a line of formulas that
    wraps between terms is one <math> per term)."""
    return f'<mo form="infix" lspace="0.22em" rspace="0.22em">{html.escape(text)}</mo>'


def row(*parts: str) -> str:
    """Group fragments."""
    return "<mrow>" + "".join(parts) + "</mrow>"


def msub(base: str, sub: str) -> str:
    """``base`` with a subscript."""
    return f"<msub>{base}{sub}</msub>"


def msup(base: str, sup: str) -> str:
    """``base`` with a superscript."""
    return f"<msup>{base}{sup}</msup>"


@cache
def theta(joint: int, dots: int = 0, power: int = 1) -> str:
    """θ_i with 0, 1 or 2 dots (an accent over the θ), optionally squared: θ1, θ̇2, θ̇1²."""
    base = mi("θ")
    if dots:
        base = f'<mover accent="true">{base}{mo(DOT if dots == 1 else DDOT)}</mover>'
    if power == 1:
        return msub(base, mn(str(joint)))
    return f"<msubsup>{base}{mn(str(joint))}{mn(str(power))}</msubsup>"


@cache
def sym(letter: str, sub: str = "") -> str:
    """A subscripted symbol such as H11, G1, τ2, l_c2 (``sub`` may be empty)."""
    if not sub:
        return mi(letter)
    return msub(mi(letter), mn(sub) if sub.isdigit() else mi(sub, normal=len(sub) > 1))


def math_inline(*parts: str) -> str:
    """An inline <math> element."""
    return "<math>" + "".join(parts) + "</math>"


def math_block(*parts: str) -> str:
    """A display-style <math> element."""
    return '<math display="block">' + "".join(parts) + "</math>"


_SPECS = {d: f".{d}f" for d in range(10)}
_PERCENT = {d: f"%.{d}f\x1f" for d in range(10)}  # fmt_many
_ZEROS = {format(0.0, spec): d for d, spec in _SPECS.items()}  # "0.000" -> 3
_NOT_FINITE = frozenset(("nan", "inf", "-inf"))


def fmt(value: float, digits: int = 3, *, sign: bool = False) -> str:
    """A number for the screen: fixed decimals, a true minus sign, no "−0.000".

    ``sign`` adds "+" to positive values (for ledgers that line up).
    """
    return _finish(format(float(value), _SPECS[digits]), sign)


def fmt_many(values: Sequence[float], digits: int = 3, *, sign: bool = False) -> list[str]:
    """``fmt`` of every value, the digits of all of them written by one call (a panel
    of dozens of numbers per update spends less on the calls)."""
    if not values:
        return []
    texts = (_PERCENT[digits] * len(values) % tuple(values)).split("\x1f")
    texts.pop()
    return [_finish(text, sign) for text in texts]


def _finish(text: str, sign: bool) -> str:
    """``fmt`` from the fixed-point text: the minus sign, zeros and non-finite values."""
    if text[0] == "-":
        body = text[1:]
        if body not in _ZEROS:  # a value that rounds to zero shows without its sign
            return "—" if text in _NOT_FINITE else MINUS + body
        text = body
    elif text in _NOT_FINITE:
        return "—"
    if text in _ZEROS:
        return ("\u2007" if sign else "") + text  # figure space keeps columns aligned
    return ("+" + text) if sign else text


def num(value: float, digits: int = 3) -> str:
    """A signed number as MathML: a leading minus becomes an operator."""
    text = fmt(value, digits)
    if text.startswith(MINUS):
        return row(mo(MINUS), mn(text[1:]))
    return mn(text)


def coeff(value: float, digits: int = 3) -> str:
    """A number that multiplies something: negative values are bracketed, (−0.231)."""
    text = fmt(value, digits)
    if text.startswith(MINUS):
        return row(mo("("), mo(MINUS), mn(text[1:]), mo(")"))
    return mn(text)
