"""A small, safe reader for formulas that students type (symbolic exercises).

The text is split into tokens by a hand-written tokenizer and read by a
recursive-descent parser into a tiny expression tree. Nothing is ever handed to
``eval``, ``exec``, ``sympy.sympify`` or ``parse_expr``: only the names in an
explicit whitelist (the arm's symbols, ``pi`` and four functions) are accepted,
and everything else is refused with a message a student can act on.

Grammar (``^`` and ``**`` both mean power; a space or nothing between two factors
means multiplication, so ``2 m2 lc2^2`` reads as ``2*m2*lc2^2`` and ``m2(l1 + lc2)`` as
``m2*(l1 + lc2)``)::

    sum     := product (("+" | "-") product)*
    product := signed (("*" | "/")? signed)*
    signed  := ("+" | "-") signed | power
    power   := atom (("^" | "**") signed)?
    atom    := NUMBER | NAME | FUNC "(" sum ")" | "(" sum ")"

The tree can be turned into a sympy expression (``to_sympy``), evaluated on
floats without sympy (``evaluate``), and printed as LaTeX (``to_latex``) so the
app can show "we read your answer as ..." without running sympy.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

__all__ = [
    "ARM_SYMBOL_NAMES",
    "FUNCTIONS",
    "MAX_DECIMAL_EXPONENT",
    "MAX_DEPTH",
    "MAX_EXPONENT",
    "MAX_LENGTH",
    "MAX_TERMS",
    "MAX_TOTAL_EXPONENT",
    "MAX_TREE_DEPTH",
    "Expr",
    "ExpressionError",
    "expansion_size",
    "parse_expression",
    "symbol_latex",
]

MAX_LENGTH = 1000
"""Longest formula accepted, in characters."""
MAX_DEPTH = 30
"""Deepest nesting accepted: brackets (plain or a function's) and signs in a row."""
MAX_EXPONENT = 12
"""Largest |exponent| accepted in a power (keeps sympy's work small)."""
MAX_TOTAL_EXPONENT = 24
"""Largest product of the exponents of powers nested in one another: ((x^4)^3)^2 is 24."""
MAX_DECIMAL_EXPONENT = 30
"""Largest |n| in a number written 1.5e<n>: numbers are bounded before they are built."""
MAX_TREE_DEPTH = 150
"""Most operators one chain of the formula may hold (e.g. terms of one sum)."""
MAX_TERMS = 2000
"""Most terms the formula may expand to (an estimate, see ``expansion_size``)."""

ARM_SYMBOL_NAMES: tuple[str, ...] = (
    "m1",
    "m2",
    "l1",
    "l2",
    "lc1",
    "lc2",
    "I1",
    "I2",
    "g",
    "theta1",
    "theta2",
    "dtheta1",
    "dtheta2",
    "ddtheta1",
    "ddtheta2",
)
"""Names a student may use in an answer about the 2-DOF arm (SI units, radians)."""

# Other spellings students reach for, mapped to the canonical name.
_ALIASES: dict[str, str] = {
    "l_c1": "lc1",
    "l_c2": "lc2",
    "m_1": "m1",
    "m_2": "m2",
    "l_1": "l1",
    "l_2": "l2",
    "I_1": "I1",
    "I_2": "I2",
    "θ1": "theta1",
    "θ2": "theta2",
    "θ_1": "theta1",
    "θ_2": "theta2",
    "q1": "theta1",
    "q2": "theta2",
    "qd1": "dtheta1",
    "qd2": "dtheta2",
    "qdd1": "ddtheta1",
    "qdd2": "ddtheta2",
}

FUNCTIONS: tuple[str, ...] = ("sin", "cos", "tan", "sqrt")
_CONSTANTS: tuple[str, ...] = ("pi",)

_LATEX_NAMES: dict[str, str] = {
    "m1": "m_{1}",
    "m2": "m_{2}",
    "l1": "l_{1}",
    "l2": "l_{2}",
    "lc1": "l_{c1}",
    "lc2": "l_{c2}",
    "I1": "I_{1}",
    "I2": "I_{2}",
    "g": "g",
    "theta1": r"\theta_{1}",
    "theta2": r"\theta_{2}",
    "dtheta1": r"\dot{\theta}_{1}",
    "dtheta2": r"\dot{\theta}_{2}",
    "ddtheta1": r"\ddot{\theta}_{1}",
    "ddtheta2": r"\ddot{\theta}_{2}",
    "pi": r"\pi",
}


def symbol_latex(name: str) -> str:
    """How a symbol name is typeset, e.g. ``lc2`` -> ``l_{c2}``."""
    return _LATEX_NAMES.get(name, name)


class ExpressionError(ValueError):
    """The answer could not be read; ``str(err)`` is a message for the student."""

    def __init__(self, message: str, position: int | None = None) -> None:
        super().__init__(message)
        self.position = position


# --------------------------------------------------------------------------- tokens


@dataclass(frozen=True)
class _Token:
    kind: str  # "num", "name", "op", "end"
    text: str
    pos: int  # 1-based column, for messages


_OPERATORS = ("**", "+", "-", "*", "/", "^", "(", ")")
_DIGITS = frozenset("0123456789")
# Characters students paste from formulas, read as their plain-text meaning.
_TYPOGRAPHY = {"−": "-", "·": "*", "×": "*", "²": "^2", "³": "^3"}
_NAME_START = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ_θ")
_NAME_BODY = _NAME_START | set("0123456789")


def _allowed_help(allowed: tuple[str, ...]) -> str:
    return (
        "Use numbers, the symbols "
        + ", ".join(allowed)
        + ", the functions "
        + ", ".join(FUNCTIONS)
        + ", pi, + - * / ^ and round brackets."
    )


def _tokenize(text: str, allowed: tuple[str, ...]) -> list[_Token]:
    tokens: list[_Token] = []
    i = 0
    n = len(text)
    while i < n:
        ch = text[i]
        if ch.isspace():
            i += 1
            continue
        if ch in _DIGITS or (ch == "." and i + 1 < n and text[i + 1] in _DIGITS):
            j = i
            while j < n and text[j] in _DIGITS:
                j += 1
            if j < n and text[j] == ".":
                j += 1
                while j < n and text[j] in _DIGITS:
                    j += 1
            if j < n and text[j] in "eE":
                k = j + 1
                if k < n and text[k] in "+-":
                    k += 1
                if k < n and text[k] in _DIGITS:
                    while k < n and text[k] in _DIGITS:
                        k += 1
                    j = k
            number = text[i:j]
            mantissa, _e, power = number.lower().partition("e")
            if len(mantissa.replace(".", "")) > 15:
                raise ExpressionError(
                    f"The number starting at position {i + 1} is too long (at most 15 digits).",
                    i + 1,
                )
            digits = power.lstrip("+-").lstrip("0")
            if len(digits) > 3 or (digits and int(digits) > MAX_DECIMAL_EXPONENT):
                raise ExpressionError(
                    f"The number starting at position {i + 1} is too large or too small: "
                    f"write powers of ten up to e{MAX_DECIMAL_EXPONENT} or "
                    f"e-{MAX_DECIMAL_EXPONENT}.",
                    i + 1,
                )
            tokens.append(_Token("num", number, i + 1))
            i = j
            continue
        if ch in _NAME_START:
            j = i
            while j < n and text[j] in _NAME_BODY:
                j += 1
            word = text[i:j]
            canonical = _ALIASES.get(word, word)
            if canonical not in allowed and canonical not in FUNCTIONS + _CONSTANTS:
                raise ExpressionError(_unknown_name_message(word, allowed), i + 1)
            tokens.append(_Token("name", canonical, i + 1))
            i = j
            continue
        for op in _OPERATORS:
            if text.startswith(op, i):
                tokens.append(_Token("op", op, i + 1))
                i += len(op)
                break
        else:
            shown = ch if ch.isprintable() else f"U+{ord(ch):04X}"
            raise ExpressionError(
                f"The character {shown!r} at position {i + 1} is not allowed in a formula. "
                + _allowed_help(allowed),
                i + 1,
            )
    tokens.append(_Token("end", "", n + 1))
    return tokens


def _unknown_name_message(word: str, allowed: tuple[str, ...]) -> str:
    known = list(allowed) + list(FUNCTIONS) + list(_CONSTANTS)
    close = difflib.get_close_matches(word, known, n=1, cutoff=0.6)
    if not close:
        lowered = {k.lower(): k for k in known}
        if word.lower() in lowered:
            close = [lowered[word.lower()]]
    hint = f" Did you mean {close[0]}?" if close else ""
    return f"{word!r} is not a symbol or function you can use here.{hint} " + _allowed_help(allowed)


# --------------------------------------------------------------------------- tree


class Expr:
    """A node of a parsed formula (immutable)."""

    def to_sympy(self, symbols: Mapping[str, Any]) -> Any:
        raise NotImplementedError

    def evaluate(self, env: Mapping[str, float]) -> float:
        raise NotImplementedError

    def to_latex(self) -> str:
        raise NotImplementedError

    def names(self) -> frozenset[str]:
        """The symbol names the formula uses (not functions, not pi)."""
        raise NotImplementedError

    def prec(self) -> int:
        """Binding strength for printing: 1 sum, 2 product, 3 unary minus, 4 power, 5 atom."""
        return 5


@dataclass(frozen=True)
class Num(Expr):
    value: Fraction

    def to_sympy(self, symbols: Mapping[str, Any]) -> Any:
        import sympy

        return sympy.Rational(self.value.numerator, self.value.denominator)

    def evaluate(self, env: Mapping[str, float]) -> float:
        return float(self.value)

    def to_latex(self) -> str:
        if self.value.denominator == 1:
            return str(self.value.numerator)
        return _decimal_text(self.value)

    def names(self) -> frozenset[str]:
        return frozenset()


def _decimal_text(value: Fraction) -> str:
    text = f"{float(value):.12g}"
    return text


@dataclass(frozen=True)
class Sym(Expr):
    name: str

    def to_sympy(self, symbols: Mapping[str, Any]) -> Any:
        import sympy

        if self.name == "pi":
            return sympy.pi
        return symbols[self.name]

    def evaluate(self, env: Mapping[str, float]) -> float:
        if self.name == "pi":
            return math.pi
        return float(env[self.name])

    def to_latex(self) -> str:
        return symbol_latex(self.name)

    def names(self) -> frozenset[str]:
        return frozenset() if self.name == "pi" else frozenset({self.name})


_FLOAT_FUNCS: dict[str, Callable[[float], float]] = {
    "sin": math.sin,
    "cos": math.cos,
    "tan": math.tan,
    "sqrt": math.sqrt,
}


@dataclass(frozen=True)
class Call(Expr):
    func: str
    arg: Expr

    def to_sympy(self, symbols: Mapping[str, Any]) -> Any:
        import sympy

        fn = {"sin": sympy.sin, "cos": sympy.cos, "tan": sympy.tan, "sqrt": sympy.sqrt}[self.func]
        return fn(self.arg.to_sympy(symbols))

    def evaluate(self, env: Mapping[str, float]) -> float:
        return _FLOAT_FUNCS[self.func](self.arg.evaluate(env))

    def to_latex(self) -> str:
        inner = self.arg.to_latex()
        if self.func == "sqrt":
            return r"\sqrt{" + inner + "}"
        return "\\" + self.func + r"\left(" + inner + r"\right)"

    def names(self) -> frozenset[str]:
        return self.arg.names()


@dataclass(frozen=True)
class Neg(Expr):
    operand: Expr

    def prec(self) -> int:
        return 3

    def to_sympy(self, symbols: Mapping[str, Any]) -> Any:
        return -self.operand.to_sympy(symbols)

    def evaluate(self, env: Mapping[str, float]) -> float:
        return -self.operand.evaluate(env)

    def to_latex(self) -> str:
        return "-" + _wrap(self.operand, 3)

    def names(self) -> frozenset[str]:
        return self.operand.names()


@dataclass(frozen=True)
class BinOp(Expr):
    op: str  # "+", "-", "*", "/"
    left: Expr
    right: Expr

    def prec(self) -> int:
        return 1 if self.op in "+-" else 2

    def to_sympy(self, symbols: Mapping[str, Any]) -> Any:
        a = self.left.to_sympy(symbols)
        b = self.right.to_sympy(symbols)
        if self.op == "+":
            return a + b
        if self.op == "-":
            return a - b
        if self.op == "*":
            return a * b
        return a / b

    def evaluate(self, env: Mapping[str, float]) -> float:
        a = self.left.evaluate(env)
        b = self.right.evaluate(env)
        if self.op == "+":
            return a + b
        if self.op == "-":
            return a - b
        if self.op == "*":
            return a * b
        return a / b

    def to_latex(self) -> str:
        if self.op == "/":
            return r"\frac{" + self.left.to_latex() + "}{" + self.right.to_latex() + "}"
        # a negated right operand always gets brackets: a (-b), a - (-b), a + (-b)
        right_min = 6 if isinstance(self.right, Neg) else (3 if self.op == "*" else 2)
        if self.op == "*":
            sep = r" \cdot " if isinstance(_leftmost(self.right), Num) else " "
            return _wrap(self.left, 2) + sep + _wrap(self.right, right_min)
        right = (
            _wrap(self.right, right_min)
            if self.op == "-" or right_min == 6
            else (self.right.to_latex())
        )
        return self.left.to_latex() + " " + self.op + " " + right

    def names(self) -> frozenset[str]:
        return self.left.names() | self.right.names()


@dataclass(frozen=True)
class Pow(Expr):
    base: Expr
    exponent: Expr

    def prec(self) -> int:
        return 4

    def to_sympy(self, symbols: Mapping[str, Any]) -> Any:
        return self.base.to_sympy(symbols) ** self.exponent.to_sympy(symbols)

    def evaluate(self, env: Mapping[str, float]) -> float:
        base = self.base.evaluate(env)
        exponent = self.exponent.evaluate(env)
        result: float = base**exponent
        return result

    def to_latex(self) -> str:
        base = self.base
        if isinstance(base, Call) and base.func != "sqrt":
            # sin(x)^2 is printed the textbook way: \sin^{2}(x)
            return (
                "\\"
                + base.func
                + "^{"
                + self.exponent.to_latex()
                + r"}\left("
                + base.arg.to_latex()
                + r"\right)"
            )
        return _wrap(base, 5) + "^{" + self.exponent.to_latex() + "}"

    def names(self) -> frozenset[str]:
        return self.base.names() | self.exponent.names()


def _leftmost(node: Expr) -> Expr:
    while True:
        if isinstance(node, BinOp):
            node = node.left
        elif isinstance(node, Pow):
            node = node.base
        else:
            return node


def _wrap(node: Expr, min_prec: int) -> str:
    text = node.to_latex()
    if node.prec() < min_prec:
        return r"\left(" + text + r"\right)"
    return text


# --------------------------------------------------------------------------- parser


class _Parser:
    def __init__(self, tokens: list[_Token]) -> None:
        self.tokens = tokens
        self.i = 0
        self.depth = 0

    @property
    def tok(self) -> _Token:
        return self.tokens[self.i]

    def _advance(self) -> _Token:
        tok = self.tokens[self.i]
        self.i += 1
        return tok

    def _enter(self) -> None:
        """One level deeper: a bracket, a function's bracket or a sign before a sign."""
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise ExpressionError(
                f"The formula is nested too deeply (at most {MAX_DEPTH} brackets or signs "
                f"inside one another), at position {self.tok.pos}.",
                self.tok.pos,
            )

    def _is(self, *ops: str) -> bool:
        return self.tok.kind == "op" and self.tok.text in ops

    def parse(self) -> Expr:
        if self.tok.kind == "end":
            raise ExpressionError("The answer is empty: type a formula.", 1)
        node = self.sum()
        if self.tok.kind != "end":
            if self._is(")"):
                raise ExpressionError(
                    f"There is a closing bracket at position {self.tok.pos} with no opening "
                    "bracket before it.",
                    self.tok.pos,
                )
            raise ExpressionError(
                f"Unexpected {self.tok.text!r} at position {self.tok.pos}.", self.tok.pos
            )
        return node

    def sum(self) -> Expr:
        node = self.product()
        while self._is("+", "-"):
            op = self._advance().text
            node = BinOp(op, node, self.product())
        return node

    def _starts_atom(self) -> bool:
        tok = self.tok
        return tok.kind in ("num", "name") or (tok.kind == "op" and tok.text == "(")

    def product(self) -> Expr:
        node = self.signed()
        while True:
            if self._is("*", "/"):
                op = self._advance().text
                if self._is("*", "/", "^", "**", ")") or self.tok.kind == "end":
                    raise self._missing_operand(op)
                node = BinOp(op, node, self.signed())
            elif self._starts_atom():
                # implicit multiplication: "2 m2", "m2 lc2^2", "2(l1 + lc2)"
                node = BinOp("*", node, self.power())
            else:
                break
        return node

    def signed(self) -> Expr:
        if self._is("-", "+"):
            negate = self._advance().text == "-"
            self._enter()
            inner = self.signed()
            self.depth -= 1
            return Neg(inner) if negate else inner
        return self.power()

    def power(self) -> Expr:
        base = self.atom()
        if self._is("^", "**"):
            op_tok = self._advance()
            if self.tok.kind == "end" or self._is(")", "*", "/", "^", "**"):
                raise self._missing_operand(op_tok.text)
            exponent = self.signed()
            _check_exponent(exponent, op_tok.pos)
            base = Pow(base, exponent)
            if self._is("^", "**"):
                raise ExpressionError(
                    f"Two powers in a row at position {self.tok.pos}: use brackets, e.g. (x^2)^3.",
                    self.tok.pos,
                )
        return base

    def atom(self) -> Expr:
        tok = self.tok
        if tok.kind == "num":
            self._advance()
            return Num(Fraction(tok.text))
        if tok.kind == "name":
            self._advance()
            if tok.text in FUNCTIONS:
                if not self._is("("):
                    raise ExpressionError(
                        f"Write {tok.text}(...) with round brackets around its argument "
                        f"(position {tok.pos}).",
                        tok.pos,
                    )
                open_tok = self._advance()
                if self._is(")"):
                    raise ExpressionError(
                        f"{tok.text}() at position {tok.pos} needs an argument.", tok.pos
                    )
                self._enter()
                arg = self.sum()
                self._expect_close(open_tok)
                self.depth -= 1
                return Call(tok.text, arg)
            # A symbol is never a function, so "m2(l1 + lc2)" is a product, as on paper.
            return Sym(tok.text)
        if tok.kind == "op" and tok.text == "(":
            open_tok = self._advance()
            if self._is(")"):
                raise ExpressionError(f"Empty brackets at position {tok.pos}.", tok.pos)
            self._enter()
            node = self.sum()
            self._expect_close(open_tok)
            self.depth -= 1
            return node
        if tok.kind == "end":
            raise ExpressionError("The formula ends too early: something is missing at the end.")
        if tok.text == ")":
            raise ExpressionError(
                f"There is a closing bracket at position {tok.pos} where a value was expected.",
                tok.pos,
            )
        raise ExpressionError(
            f"Expected a number, a symbol or '(' at position {tok.pos}, found {tok.text!r}.",
            tok.pos,
        )

    def _expect_close(self, open_tok: _Token) -> None:
        if self._is(")"):
            self._advance()
            return
        raise ExpressionError(
            f"The bracket opened at position {open_tok.pos} is never closed.", open_tok.pos
        )

    def _missing_operand(self, op: str) -> ExpressionError:
        return ExpressionError(
            f"Something is missing after {op!r} at position {self.tok.pos}.", self.tok.pos
        )


def _check_exponent(exponent: Expr, pos: int) -> None:
    """Powers must be plain numbers of modest size (x^2, x^(1/2), x^-1)."""
    value = _constant_value(exponent)
    if value is None:
        raise ExpressionError(
            f"The power at position {pos} must be a plain number such as 2 or 1/2.", pos
        )
    if abs(value) > MAX_EXPONENT:
        raise ExpressionError(
            f"The power at position {pos} is too large (at most {MAX_EXPONENT}).", pos
        )


def _constant_value(node: Expr) -> Fraction | None:
    if isinstance(node, Num):
        return node.value
    if isinstance(node, Neg):
        inner = _constant_value(node.operand)
        return None if inner is None else -inner
    if isinstance(node, BinOp):
        a = _constant_value(node.left)
        b = _constant_value(node.right)
        if a is None or b is None:
            return None
        if node.op == "+":
            return a + b
        if node.op == "-":
            return a - b
        if node.op == "*":
            return a * b
        return None if b == 0 else a / b
    return None


def parse_expression(text: str, allowed: tuple[str, ...] = ARM_SYMBOL_NAMES) -> Expr:
    """Read a typed formula into an expression tree, or raise ExpressionError.

    ``allowed`` is the whitelist of symbol names. The functions sin, cos, tan, sqrt
    and the constant pi are always available. The message of the error says what
    is wrong and where, in words meant for a student.
    """
    if not isinstance(text, str):
        raise ExpressionError("The answer must be text.")
    if len(text) > MAX_LENGTH:
        raise ExpressionError(f"The answer is too long (at most {MAX_LENGTH} characters).")
    text = "".join(_TYPOGRAPHY.get(ch, ch) for ch in text)
    tokens = _tokenize(text, allowed)
    tree = _Parser(tokens).parse()
    _check_size(tree)
    return tree


def _children(node: Expr) -> tuple[Expr, ...]:
    if isinstance(node, BinOp):
        return (node.left, node.right)
    if isinstance(node, Pow):
        return (node.base, node.exponent)
    if isinstance(node, Neg):
        return (node.operand,)
    if isinstance(node, Call):
        return (node.arg,)
    return ()


def _tree_depth(root: Expr) -> int:
    """Depth of the tree, without recursion (the tree may be deep until this says so)."""
    deepest = 0
    stack = [(root, 1)]
    while stack:
        node, depth = stack.pop()
        deepest = max(deepest, depth)
        stack.extend((child, depth + 1) for child in _children(node))
    return deepest


def _saturate(value: int) -> int:
    return min(value, MAX_TERMS + 1)


def expansion_size(node: Expr) -> int:
    """An estimate of how many terms the formula has once multiplied out (capped just
    above ``MAX_TERMS``): sums add, products multiply, an integer power n of t terms
    gives C(t + n - 1, n), and sin/cos of an argument of t terms count 2^(t - 1)."""
    if isinstance(node, Num | Sym):
        return 1
    if isinstance(node, Neg):
        return expansion_size(node.operand)
    if isinstance(node, BinOp):
        a, b = expansion_size(node.left), expansion_size(node.right)
        if node.op in "+-":
            return _saturate(a + b)
        return _saturate(a * b)  # "/" too: the checker multiplies out over a denominator
    if isinstance(node, Pow):
        base = expansion_size(node.base)
        value = _constant_value(node.exponent)
        if value is None or value.denominator != 1:
            return base
        n = abs(value.numerator)
        return _saturate(math.comb(base + n - 1, n)) if n else 1
    if isinstance(node, Call):
        inner = expansion_size(node.arg)
        scale = _integer_weight(node.arg)
        return _saturate(2 ** min(inner - 1 + scale, 40))
    return 1


def _integer_weight(node: Expr) -> int:
    """How large the integer multiples inside a sin/cos argument are: sin(12 x) expands
    to a polynomial of degree 12 in sin x and cos x."""
    if isinstance(node, Num):
        return min(int(abs(node.value)), 40)
    return sum(_integer_weight(child) for child in _children(node))


def _exponent_product(node: Expr) -> Fraction:
    """The largest product of |exponents| along a path of powers nested in one another."""
    if isinstance(node, Pow):
        value = _constant_value(node.exponent)
        here = abs(value) if value is not None else Fraction(1)
        return (here if here > 1 else Fraction(1)) * _exponent_product(node.base)
    best = Fraction(1)
    for child in _children(node):
        best = max(best, _exponent_product(child))
    return best


def _check_size(tree: Expr) -> None:
    if _tree_depth(tree) > MAX_TREE_DEPTH:
        raise ExpressionError(
            f"The formula is too long a chain of operations (at most {MAX_TREE_DEPTH}): "
            "collect terms and simplify it."
        )
    total = _exponent_product(tree)
    if total > MAX_TOTAL_EXPONENT:
        raise ExpressionError(
            f"Powers inside powers multiply: here they reach {float(total):g} "
            f"(at most {MAX_TOTAL_EXPONENT}). Simplify your expression."
        )
    if expansion_size(tree) > MAX_TERMS:
        raise ExpressionError(
            f"Multiplied out, the formula would have more than {MAX_TERMS} terms: "
            "simplify your expression."
        )
