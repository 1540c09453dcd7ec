"""The formula reader for symbolic answers: it builds the right expressions, refuses code
and malformed input with a clear message, and never evaluates the text."""

from __future__ import annotations

import builtins
import math

import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from app.features.lessons.expr import (
    ARM_SYMBOL_NAMES,
    MAX_DEPTH,
    ExpressionError,
    expansion_size,
    parse_expression,
)
from app.physics.symbolic import SYMBOLS

S = SYMBOLS
m2, l1, lc2, I2, th1, th2 = (S[n] for n in ("m2", "l1", "lc2", "I2", "theta1", "theta2"))


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("m2*(lc2^2 + l1*lc2*cos(theta2)) + I2", m2 * (lc2**2 + l1 * lc2 * sp.cos(th2)) + I2),
        ("m2 lc2**2 + I2", m2 * lc2**2 + I2),  # implicit product, ** for power
        ("2 m2 l1 lc2 sin(θ2)", 2 * m2 * l1 * lc2 * sp.sin(th2)),  # Greek letter alias
        ("m_2 l_c2^2 + I_2", m2 * lc2**2 + I2),  # subscript spellings
        ("-m2^2", -(m2**2)),  # unary minus binds looser than power
        ("2^-1 * m2", m2 / 2),
        ("1/2 m2", m2 / 2),  # left to right: (1/2) m2
        ("m2/2/l1", m2 / (2 * l1)),
        ("0.5*m2 - 1e-1*l1", m2 / 2 - l1 / 10),  # decimals stay exact
        ("sqrt(l1^2 + lc2^2)", sp.sqrt(l1**2 + lc2**2)),
        ("cos(theta1 + theta2)", sp.cos(th1 + th2)),
        ("2(l1 + lc2)", 2 * l1 + 2 * lc2),
        ("m2(l1 + lc2)", m2 * (l1 + lc2)),  # a symbol before a bracket multiplies
        ("pi*m2", sp.pi * m2),
        ("  m2  ", m2),
        ("m2·lc2² + I2", m2 * lc2**2 + I2),  # pasted typography
        ("−m2 × l1", -m2 * l1),
    ],
)
def test_parses_to_the_intended_expression(text: str, expected: sp.Expr) -> None:
    tree = parse_expression(text)
    assert sp.simplify(tree.to_sympy(S) - expected) == 0


def test_float_evaluation_agrees_with_sympy() -> None:
    tree = parse_expression("m2*(lc2^2 + l1*lc2*cos(theta2)) + I2 - sqrt(l1)/2 + tan(theta1)^2")
    env = {"m2": 1.3, "lc2": 0.27, "l1": 0.81, "theta2": 0.7, "I2": 0.05, "theta1": -0.4}
    expr = tree.to_sympy(S)
    assert tree.evaluate(env) == pytest.approx(float(expr.subs({S[k]: v for k, v in env.items()})))
    assert tree.names() == frozenset(env)


@pytest.mark.parametrize(
    "attack",
    [
        "__import__('os').system('id')",
        '__import__("os").system("id")',
        "os.system('id')",
        "eval('1')",
        "exec('x=1')",
        "open('/etc/passwd').read()",
        "m2.__class__",
        "(lambda: 1)()",
        "globals()",
        "[c for c in ().__class__.__bases__]",
        "m2; import os",
        "Symbol('x')",
        "sympify('m2')",
        "m2 if 1 else 2",
        "m2 @ l1",
        "`id`",
        "$(id)",
    ],
)
def test_refuses_code(attack: str, monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[str] = []
    for name in ("eval", "exec", "__import__", "compile"):
        real = getattr(builtins, name)

        def spy(*args: object, _real=real, _name=name, **kwargs: object) -> object:
            calls.append(_name)
            return _real(*args, **kwargs)

        monkeypatch.setattr(builtins, name, spy)
    with pytest.raises(ExpressionError) as info:
        parse_expression(attack)
    message = str(info.value)
    assert "not allowed" in message or "not a symbol or function you can use" in message
    assert calls == [] or set(calls) <= {"__import__"}  # imports of stdlib modules only
    assert "eval" not in calls and "exec" not in calls and "compile" not in calls


def test_injection_message_is_clear() -> None:
    with pytest.raises(ExpressionError) as info:
        parse_expression("__import__('os').system('id')")
    assert str(info.value).startswith("'__import__' is not a symbol or function you can use here.")


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("", "empty"),
        ("   ", "empty"),
        ("m2 +", "ends too early"),
        ("(m2 + l1", "never closed"),
        ("m2 + l1)", "closing bracket"),
        ("cos theta2", "round brackets"),
        ("sin()", "needs an argument"),
        ("()", "Empty brackets"),
        ("m2 ^ theta2", "plain number"),
        ("m2^100", "too large"),
        ("m2^2^3", "plain number"),
        ("m2 * * l1", "missing after"),
        ("i2", "Did you mean I2?"),
        ("L1", "Did you mean l1?"),
        ("theta3", "not a symbol"),
        ("1" * 20, "too long"),
        ("m2 " * 200, "too long"),
        ("(" * 60 + "m2" + ")" * 60, "nested too deeply"),
        ("m2 # comment", "not allowed"),
        ("m2\x00", "U+0000"),
    ],
)
def test_malformed_input_gets_a_message(text: str, fragment: str) -> None:
    with pytest.raises(ExpressionError) as info:
        parse_expression(text)
    assert fragment in str(info.value)


def test_only_whitelisted_symbols_when_restricted() -> None:
    parse_expression("m2*lc2^2 + I2", allowed=("m2", "lc2", "I2"))
    with pytest.raises(ExpressionError):
        parse_expression("m2*lc2^2 + I2 + g", allowed=("m2", "lc2", "I2"))


def test_latex_round_trip_is_valid_mathml() -> None:
    from app.features.lessons.render import math_html

    for text in ("m2*(lc2^2 + l1*lc2*cos(theta2)) + I2", "-(l1 - -lc2)/2", "sin(theta2)^2"):
        html = math_html(parse_expression(text).to_latex())
        assert html.startswith("<math")


@settings(max_examples=400, deadline=None)
@given(st.text(max_size=80))
def test_any_text_either_parses_or_raises_expression_error(text: str) -> None:
    try:
        tree = parse_expression(text)
    except ExpressionError as exc:
        assert str(exc)
        return
    assert tree.names() <= set(ARM_SYMBOL_NAMES)


_ALPHABET = [*"+-*/^() .0123456789", "m2", "l1", "lc2", "theta2", "cos", "sin", "**", "pi"]


@settings(max_examples=400, deadline=None)
@given(st.lists(st.sampled_from(_ALPHABET), max_size=25))
def test_formula_like_text_never_crashes(tokens: list[str]) -> None:
    text = " ".join(tokens)
    try:
        tree = parse_expression(text)
    except ExpressionError:
        return
    env = {"m2": 1.5, "l1": 0.8, "lc2": 0.3, "theta2": 0.7}
    try:
        value = tree.evaluate(env)
    except (ArithmeticError, ValueError):
        return
    if isinstance(value, float) and math.isfinite(value):
        expr = tree.to_sympy(S)
        assert complex(expr.subs({S[k]: v for k, v in env.items()})) == pytest.approx(value)


# --------------------------------------------------------------------------- bounds


def test_honest_nesting_parses() -> None:
    # Ten plain bracket pairs (and a function's brackets inside them) are honest nesting.
    assert parse_expression("(" * 10 + "m2" + ")" * 10).names() == {"m2"}
    assert parse_expression("(" * 10 + "sin(theta2)" + ")" * 10).names() == {"theta2"}
    assert parse_expression("-(-(-(l1)))").evaluate({"l1": 2.0}) == -2.0
    text = "(" * MAX_DEPTH + "m2" + ")" * MAX_DEPTH
    assert parse_expression(text).names() == {"m2"}
    with pytest.raises(ExpressionError, match="nested too deeply"):
        parse_expression("(" * (MAX_DEPTH + 1) + "m2" + ")" * (MAX_DEPTH + 1))


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("1e99999999", "too large or too small"),
        ("1e9999999", "too large or too small"),
        ("1e99999", "too large or too small"),
        ("2.5E-400", "too large or too small"),
        ("9" * 5000, "too long"),
        ("h*((sin(θ2)^2+cos(θ2)^2)^12)^12", "Powers inside powers"),
        ("((m2^12)^12)^12", "Powers inside powers"),
        ("(m1+m2+l1+l2+lc1+lc2)^12", "more than"),
        ("(m1+m2)^12*(l1+l2)^12*(lc1+lc2)^12", "more than"),
        ("sin(12*theta1+12*theta2)^12", "more than"),
        ("+".join(["m2"] * 300), "too long a chain"),
        ("-" * 200 + "m2", "nested too deeply"),
    ],
)
def test_big_numbers_and_big_expansions_are_refused_before_they_are_built(
    text: str, fragment: str
) -> None:
    with pytest.raises(ExpressionError) as info:
        parse_expression(text.replace("h*", "l1*"))
    assert fragment in str(info.value)


def test_reasonable_numbers_and_powers_are_read_exactly() -> None:
    assert parse_expression("1.5e3").evaluate({}) == 1500.0
    assert parse_expression("2.5E-3 m2").evaluate({"m2": 2.0}) == 0.005
    assert parse_expression("(lc2^2)^12").evaluate({"lc2": 1.1}) == pytest.approx(1.1**24)
    assert expansion_size(parse_expression("(sin(θ1)^2 + cos(θ1)^2)^12")) == 13
    assert expansion_size(parse_expression("m2*(lc2^2 + l1*lc2*cos(theta2)) + I2")) == 3
