"""Symbolic Newton-Euler derivation of the 2-DOF arm, step by step (lecture eqs. 1-12, 18-19).

The derivation follows the lecture's route and keeps every intermediate equation
as data, so the lessons can show it one step at a time:

1. eq. (1) (Newton, with the D'Alembert inertial force) and eq. (3) (Euler, moments
   about the centroid) for a generic link i;
2. the same two equations for link 1 and link 2 (eqs. 4a, 4b, 5a, 5b), with the
   free tip (f_23 = 0, N_23 = 0) and the planar simplification omega x (I omega) = 0;
3. eq. (6), N_{i-1,i} = tau_i, and elimination of the coupling forces and moments,
   which gives eqs. (7) and (8);
4. the position vectors (9a-d) and the velocities and accelerations (10a-c),
   obtained here by differentiating the positions in time, so the garbled (10b)
   and (10c) of the printed notes are re-derived rather than copied;
5. substitution of (9) and (10) into (7) and (8), which gives eqs. (11)-(12);
6. the Coriolis torque at joint 1 via eqs. (18)-(19), which contains l1.

The vector steps use non-commutative symbols (so a product keeps its order) and
a ``Cross`` function that is expanded bilinearly. Each vector step is then made
concrete (components in the world frame) to carry the derivation to eq. (11).

This module imports sympy; it is meant for lessons, tests and code generation,
never for a GUI callback.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import sympy as sp
from sympy.printing.latex import LatexPrinter

__all__ = [
    "SYMBOLS",
    "TEX_NAMES",
    "Cross",
    "Step",
    "closed_form_2dof",
    "newton_euler_steps",
    "step_by_label",
]

# --- plain scalar symbols (what the lessons' exercises parse student answers into) ---------

_NAMES = ("m1 m2 l1 l2 lc1 lc2 I1 I2 g theta1 theta2 dtheta1 dtheta2 ddtheta1 ddtheta2").split()
SYMBOLS: dict[str, sp.Symbol] = {name: sp.Symbol(name) for name in _NAMES}
"""Plain sympy symbols (no assumptions) by name, as used in every derived expression."""

m1, m2, l1, l2, lc1, lc2, I1, I2, g = (SYMBOLS[n] for n in _NAMES[:9])
th1, th2, dth1, dth2, ddth1, ddth2 = (SYMBOLS[n] for n in _NAMES[9:])

t = sp.Symbol("t")
_th1_t = sp.Function("theta1")(t)
_th2_t = sp.Function("theta2")(t)


def _to_plain(expr: Any) -> Any:
    """Replace theta_i(t) and its time derivatives by the plain symbols."""
    return expr.subs(
        {
            sp.Derivative(_th1_t, (t, 2)): ddth1,
            sp.Derivative(_th2_t, (t, 2)): ddth2,
            sp.Derivative(_th1_t, t): dth1,
            sp.Derivative(_th2_t, t): dth2,
        }
    ).subs({_th1_t: th1, _th2_t: th2})


# --- vector notation: non-commutative symbols and a bilinear cross product -----------------


class Cross(sp.Function):
    """a x b for vector-valued (non-commutative) symbols; kept unevaluated."""

    nargs = 2
    is_commutative = False

    def _latex(self, printer: Any) -> str:
        parts = []
        for arg in self.args:
            text = printer._print(arg)
            if isinstance(arg, (sp.Add, sp.Mul)):
                text = rf"\left({text}\right)"
            parts.append(text)
        return rf"{parts[0]} \times {parts[1]}"


TEX_NAMES: dict[Any, str] = {}
"""LaTeX names for every symbol used in the steps (pass as ``symbol_names`` to sp.latex)."""

TEX_NAMES.update(
    {
        lc1: r"l_{c1}",
        lc2: r"l_{c2}",
        dth1: r"\dot{\theta}_{1}",
        dth2: r"\dot{\theta}_{2}",
        ddth1: r"\ddot{\theta}_{1}",
        ddth2: r"\ddot{\theta}_{2}",
    }
)


def _vec(name: str, tex: str) -> sp.Symbol:
    sym = sp.Symbol(name, commutative=False)
    TEX_NAMES[sym] = tex
    return sym


def _scalar(name: str, tex: str) -> sp.Symbol:
    sym = sp.Symbol(name)
    TEX_NAMES[sym] = tex
    return sym


# generic link i (eqs. 1 and 3)
_m_i = _scalar("m_i", r"m_{i}")
_f_in = _vec("f_im1_i", r"\mathbf{f}_{i-1,i}")
_f_out = _vec("f_i_ip1", r"\mathbf{f}_{i,i+1}")
_N_in = _vec("N_im1_i", r"\mathbf{N}_{i-1,i}")
_N_out = _vec("N_i_ip1", r"\mathbf{N}_{i,i+1}")
_r_prev = _vec("r_im1_i", r"\mathbf{r}_{i-1,i}")
_r_ci = _vec("r_i_ci", r"\mathbf{r}_{i,Ci}")
_vdot_ci = _vec("vdot_ci", r"\dot{\mathbf{v}}_{ci}")
_I_i = _vec("I_i", r"\mathbf{I}_{i}")
_w_i = _vec("omega_i", r"\boldsymbol{\omega}_{i}")
_wd_i = _vec("omegadot_i", r"\dot{\boldsymbol{\omega}}_{i}")
g_vec = _vec("g_vec", r"\mathbf{g}")

# the 2-DOF arm (eqs. 4-8)
f01 = _vec("f_01", r"\mathbf{f}_{0,1}")
f12 = _vec("f_12", r"\mathbf{f}_{1,2}")
f23 = _vec("f_23", r"\mathbf{f}_{2,3}")
N01 = _vec("N_01", r"N_{0,1}")
N12 = _vec("N_12", r"N_{1,2}")
N23 = _vec("N_23", r"N_{2,3}")
tau1_v = _vec("tau_1", r"\tau_{1}")
tau2_v = _vec("tau_2", r"\tau_{2}")
r01 = _vec("r_01", r"\mathbf{r}_{0,1}")
r12 = _vec("r_12", r"\mathbf{r}_{1,2}")
r0c1 = _vec("r_0c1", r"\mathbf{r}_{0,c1}")
r1c1 = _vec("r_1c1", r"\mathbf{r}_{1,c1}")
r1c2 = _vec("r_1c2", r"\mathbf{r}_{1,c2}")
r2c2 = _vec("r_2c2", r"\mathbf{r}_{2,c2}")
vdot_c1 = _vec("vdot_c1", r"\dot{\mathbf{v}}_{c1}")
vdot_c2 = _vec("vdot_c2", r"\dot{\mathbf{v}}_{c2}")
w1 = _vec("omega_1", r"\omega_{1}")
w2 = _vec("omega_2", r"\omega_{2}")
wd1 = _vec("omegadot_1", r"\dot{\omega}_{1}")
wd2 = _vec("omegadot_2", r"\dot{\omega}_{2}")
f_cor = _vec("f_Cor", r"\mathbf{f}_{Cor}")
r0c2 = _vec("r_0c2", r"\mathbf{r}_{0,c2}")

# scalar names used in the closed form (11)-(12)
tau1, tau2 = _scalar("tau1", r"\tau_{1}"), _scalar("tau2", r"\tau_{2}")
H11s, H12s, H21s, H22s = (
    _scalar(f"H{a}{b}", rf"H_{{{a}{b}}}") for a, b in ((1, 1), (1, 2), (2, 1), (2, 2))
)
hs = _scalar("h", "h")
G1s, G2s = _scalar("G1", r"G_{1}"), _scalar("G2", r"G_{2}")
tau_cor = _scalar("tau_Cor", r"\tau_{Cor}")


def _terms(expr: Any) -> list[tuple[Any, Any]]:
    """Split an expanded vector expression into (commutative coefficient, vector part)."""
    out = []
    for term in sp.Add.make_args(sp.expand(expr)):
        c_part, nc_part = term.args_cnc()
        out.append((sp.Mul(*c_part), sp.Mul(*nc_part)))
    return out


def expand_cross(expr: Any) -> Any:
    """Distribute every Cross over sums and pull scalar factors out (bilinearity)."""
    expr = sp.expand(expr)
    crosses = sorted(expr.atoms(Cross), key=sp.default_sort_key)
    if not crosses:
        return expr
    reps = {}
    for c in crosses:
        a, b = (expand_cross(arg) for arg in c.args)
        reps[c] = sp.Add(*(ca * cb * Cross(va, vb) for ca, va in _terms(a) for cb, vb in _terms(b)))
    return sp.expand(expr.xreplace(reps))


def isolate(eq: sp.Eq, sym: Any) -> Any:
    """Solve a linear vector equation for the symbol ``sym`` (coefficient must be scalar)."""
    coeff = sp.Integer(0)
    rest = []
    for c, v in _terms(eq.lhs - eq.rhs):
        if v == sym:
            coeff += c
        else:
            rest.append(c * v)
    if coeff == 0:
        raise ValueError(f"{sym} does not appear in {eq}")
    return sp.expand(-sp.Add(*rest) / coeff)


# --- the steps --------------------------------------------------------------------------


_RATES = (ddth1, ddth2, dth1, dth2)
# Rate monomials (powers of ddth1, ddth2, dth1, dth2) in the order the lecture writes
# them: accelerations, squares, the mixed product, single rates, then none (gravity).
_RATE_RANK: dict[tuple[int, ...], int] = {
    (1, 0, 0, 0): 0,
    (0, 1, 0, 0): 1,
    (0, 0, 2, 0): 2,
    (0, 0, 0, 2): 3,
    (0, 0, 1, 1): 4,
    (0, 0, 1, 0): 5,
    (0, 0, 0, 1): 6,
    (0, 0, 0, 0): 7,
}
_LINK_OF = {m1: 1, l1: 1, lc1: 1, I1: 1, m2: 2, l2: 2, lc2: 2, I2: 2}


def _term_key(term: Any) -> tuple[Any, ...]:
    """Lecture order of the terms of a scalar sum: by the joint rates they carry
    (eq. 11: theta_ddot 1, theta_ddot 2, squares, theta_dot1 theta_dot2, gravity), then link
    1 before link 2 (eq. 12a: m1 lc1^2 + I1 + m2(...) + I2), mass terms before I_i, and
    terms without a cosine before those with one (eq. 12c: lc2^2 + l1 lc2 cos theta2)."""
    ranks = []
    for part in sp.Add.make_args(sp.expand(term)):
        powers = part.as_powers_dict()
        ranks.append(_RATE_RANK.get(tuple(int(powers.get(r, 0)) for r in _RATES), 8))
    links = [_LINK_OF[s] for s in term.free_symbols if s in _LINK_OF]
    has_inertia = int(bool(term.free_symbols & {I1, I2}))
    has_trig = int(bool(term.atoms(sp.sin, sp.cos)))
    return (min(ranks), max(links, default=0), has_inertia, has_trig)


def _factor_key(factor: Any) -> tuple[int, Any]:
    """Lecture order of the factors of a product: number, masses, H/h/G, lengths,
    I_i, g, bracketed sums, joint rates, then sines and cosines (m2 l1 lc2 sin theta2,
    -2 h theta_dot1 theta_dot2, m1 lc1 g cos theta1)."""
    base = factor.base if factor.is_Pow else factor
    if factor.is_Number:
        rank = 0
    elif base in (m1, m2):
        rank = 1
    elif base in (H11s, H12s, H21s, H22s, hs, G1s, G2s):
        rank = 2
    elif base in (l1, l2, lc1, lc2):
        rank = 3
    elif base in (I1, I2):
        rank = 4
    elif base == g:
        rank = 5
    elif base.is_Add:
        rank = 6
    elif base in _RATES:
        rank = 7 + _RATES.index(base)
    elif isinstance(base, (sp.sin, sp.cos)):
        rank = 11
    else:
        rank = 12
    return (rank, sp.default_sort_key(factor))


class _LecturePrinter(LatexPrinter):
    """sympy's LaTeX printer with sums and products in the lecture's order.

    ``order`` lists, for a vector equation, the symbols that fix its terms' order on
    the slide: a term goes where the first listed symbol it contains stands. Other
    sums use ``_term_key`` and commutative products ``_factor_key``.
    """

    def __init__(self, order: tuple[Any, ...]) -> None:
        super().__init__({"symbol_names": TEX_NAMES})
        self._keys = order

    def _rank(self, term: Any) -> tuple[Any, ...]:
        hits = [i for i, key in enumerate(self._keys) if term.has(key)]
        if hits:
            return (0, min(hits), (), sp.default_sort_key(term))
        return (1, 0, _term_key(term), sp.default_sort_key(term))

    def _as_ordered_terms(self, expr: Any, order: Any = None) -> list[Any]:
        return sorted(sp.Add.make_args(expr), key=self._rank)

    def _print_Mul(self, expr: Any) -> str:
        simple = expr.is_commutative and all(
            not (f.is_Pow and f.exp.is_negative) and not (f.is_Rational and not f.is_Integer)
            for f in expr.args
        )
        if not simple:
            return str(super()._print_Mul(expr))
        coeff, rest = expr.as_coeff_Mul()
        if coeff.is_negative:
            return "- " + self._print(-coeff * rest)
        parts = [] if coeff == 1 else [self._print(coeff)]
        for factor in sorted(sp.Mul.make_args(rest), key=_factor_key):
            tex = self._print(factor)
            parts.append(rf"\left({tex}\right)" if factor.is_Add else tex)
        return " ".join(parts)


def lecture_latex(expr: Any, order: tuple[Any, ...] = ()) -> str:
    """LaTeX of a derivation expression with its terms in the lecture's order."""
    return str(_LecturePrinter(order).doprint(expr))


@dataclass(frozen=True)
class Step:
    """One step of a derivation: lecture label (e.g. "(5b)", or ""), caption, equation.

    ``order`` fixes the order of a vector equation's terms as on the slide (see
    ``_LecturePrinter``); scalar equations need none.
    """

    label: str
    caption: str
    expr: Any
    order: tuple[Any, ...] = ()

    @property
    def latex(self) -> str:
        """The equation as LaTeX (vector symbols in bold), terms in the lecture's order."""
        return lecture_latex(self.expr, self.order)


def _euler_eq(
    N_in: Any,
    N_out: Any,
    r_in_c: Any,
    r_c: Any,
    f_in: Any,
    f_out: Any,
    inertia: Any,
    w: Any,
    wd: Any,
) -> sp.Eq:
    """Eq. (3): moments about C_i. r_in_c runs joint i -> C_i, r_c runs joint i+1 -> C_i."""
    return sp.Eq(
        N_in
        - N_out
        - Cross(r_in_c, f_in)
        + Cross(-r_c, -f_out)
        - inertia * wd
        - Cross(w, inertia * w),
        0,
    )


def _newton_eq(f_in: Any, f_out: Any, m: Any, vdot: Any) -> sp.Eq:
    """Eq. (1): forces on link i, with the inertial force -m_i vdot_ci."""
    return sp.Eq(f_in - f_out + m * g_vec - m * vdot, 0)


def _cross3(a: sp.Matrix, b: sp.Matrix) -> sp.Matrix:
    return sp.Matrix(a).cross(sp.Matrix(b))


def _concrete(expr: Any, values: Mapping[Any, sp.Matrix]) -> sp.Matrix:
    """Replace vector symbols by 3-vectors (Cross -> cross product); returns a Matrix."""
    expr = expand_cross(expr)
    total = sp.zeros(3, 1)
    for c, v in _terms(expr):
        if v == 1:
            if c != 0:
                raise ValueError(f"scalar term {c} in a vector equation")
            continue
        if isinstance(v, Cross):
            vec = _cross3(_concrete(v.args[0], values), _concrete(v.args[1], values))
        elif v in values:
            vec = values[v]
        else:
            raise KeyError(f"no value for {v}")
        total += c * vec
    return total


def _z(expr: Any) -> sp.Matrix:
    return sp.Matrix([0, 0, expr])


def _solve_linear(expr: Any, sym: Any) -> Any:
    """Solve expr = 0 for ``sym``, in which expr is linear with a constant coefficient."""
    expr = sp.expand(expr)
    a = expr.diff(sym)
    if a.free_symbols:
        raise ValueError(f"{sym} enters {expr} non-linearly")
    return sp.expand(-expr.subs(sym, 0) / a)


def _planar_trigsimp(expr: Any) -> Any:
    """Bring a coefficient to the lecture's form: cos(theta2), cos(theta1 + theta2), ..."""
    expr = sp.expand(sp.expand_trig(expr))
    out = sp.trigsimp(sp.factor_terms(expr))
    return sp.expand(out)


def _nice(expr: Any) -> Any:
    """Simplify, then rewrite products of trig functions of theta1, theta1+theta2."""
    simple = sp.simplify(_planar_trigsimp(expr))
    # sympy may leave cos(theta1)cos(theta2) - sin(theta1)sin(theta2): fold back into c12
    simple = sp.expand(simple).subs(
        {sp.cos(th1) * sp.cos(th2): sp.cos(th1 + th2) + sp.sin(th1) * sp.sin(th2)}
    )
    return sp.collect(sp.expand(simple), [m1, m2], evaluate=True)


def _clean_polynomial(expr: Any) -> Any:
    """Simplify each coefficient of a polynomial in the joint rates and accelerations."""
    rates = (dth1, dth2, ddth1, ddth2)
    poly = sp.Poly(sp.expand(expr), *rates)
    return sp.Add(
        *(
            _nice(c) * sp.Mul(*(r**p for r, p in zip(rates, monom, strict=True)))
            for monom, c in poly.terms()
        )
    )


@lru_cache(maxsize=1)
def _derive() -> tuple[tuple[Step, ...], dict[str, Any]]:
    steps: list[Step] = []

    def add(label: str, caption: str, expr: Any, order: tuple[Any, ...] = ()) -> Any:
        steps.append(Step(label, caption, expr, order))
        return expr

    # 1. generic link i
    add(
        "(1)",
        "Newton for link i with D'Alembert's inertial force -m_i vdot_ci: the coupling forces "
        "from both neighbours, the weight and the inertial force balance.",
        _newton_eq(_f_in, _f_out, _m_i, _vdot_ci),
        (_f_in, _f_out, g_vec, _vdot_ci),
    )
    add(
        "(3)",
        "Euler for link i, moments about its centroid C_i: coupling moments, moments of the "
        "two coupling forces, and the inertial torque -I w_dot - w x (I w).",
        _euler_eq(_N_in, _N_out, _r_prev + _r_ci, _r_ci, _f_in, _f_out, _I_i, _w_i, _wd_i),
        (_N_in, _N_out, _f_in, _f_out, _wd_i, _w_i, _r_prev, _r_ci),
    )

    # 2. the two links. Planar: w x (I w) = 0 because w is along z; I_i becomes a scalar.
    planar = {Cross(w1, I1 * w1): 0, Cross(w2, I2 * w2): 0}
    e4a = add(
        "(4a)",
        "Eq. (1) for link 1: the base pushes with f_01, link 2 pushes back with -f_12.",
        _newton_eq(f01, f12, m1, vdot_c1),
        (f01, f12, g_vec, vdot_c1),
    )
    e4b_raw = _euler_eq(N01, N12, r0c1, r1c1, f01, f12, I1, w1, wd1)
    e4b = add(
        "(4b)",
        "Eq. (3) for link 1. In the plane the gyroscopic term w1 x (I1 w1) vanishes and the "
        "inertia is the scalar I1 about z; r_0,c1 runs from joint 1 to C1, r_1,c1 from "
        "joint 2 to C1.",
        sp.Eq(expand_cross(e4b_raw.lhs.xreplace(planar)), 0),
        (N01, N12, r1c1, f01, wd1),
    )
    e5a = add(
        "(5a)",
        "Eq. (1) for link 2. Its tip is free, so f_23 = 0.",
        sp.Eq(_newton_eq(f12, f23, m2, vdot_c2).lhs.subs(f23, 0), 0),
        (f12, g_vec, vdot_c2),
    )
    e5b_raw = _euler_eq(N12, N23, r1c2, r2c2, f12, f23, I2, w2, wd2)
    e5b = add(
        "(5b)",
        "Eq. (3) for link 2 with a free tip (f_23 = 0, N_23 = 0); r_1,c2 runs from joint 2 to C2.",
        sp.Eq(expand_cross(e5b_raw.lhs.xreplace(planar).subs({f23: 0, N23: 0})), 0),
        (N12, f12, wd2),
    )
    joint = {N01: tau1_v, N12: tau2_v}
    add(
        "(6)",
        "For revolute joints about z, each motor torque is the z component of the coupling "
        "moment it transmits: N_01 = tau_1 and N_12 = tau_2.",
        sp.Eq(sp.Matrix([N01, N12]), sp.Matrix([tau1_v, tau2_v]), evaluate=False),
    )

    # 3. eliminate the coupling forces and moments
    f12_sol = isolate(e5a, f12)
    add(
        "(5a)",
        "Eq. (5a) solved for the force that link 1 exerts on link 2.",
        sp.Eq(f12, f12_sol),
        (vdot_c2, g_vec),
    )
    e7 = add(
        "(7)",
        "Into (5b): replace N_12 by tau_2 (eq. 6) and f_12 by (5a). No coupling force or "
        "moment is left.",
        sp.Eq(expand_cross(e5b.lhs.subs(joint).subs(f12, f12_sol)), 0),
        (tau2_v, vdot_c2, g_vec, wd2),
    )
    f01_sol = isolate(e4a, f01)
    add(
        "(4a)",
        "Eq. (4a) solved for the force from the base on link 1.",
        sp.Eq(f01, f01_sol),
        (f12, g_vec, vdot_c1),
    )
    e8_a = expand_cross(e4b.lhs.subs(joint).subs(f01, f01_sol))
    add(
        "",
        "Into (4b): replace N_01, N_12 by tau_1, tau_2 and f_01 by (4a).",
        sp.Eq(e8_a, 0),
        (tau1_v, tau2_v, r1c1, f12, g_vec, vdot_c1, wd1),
    )
    e8_b = expand_cross(e8_a.subs(r1c1, r0c1 - r01))
    add(
        "",
        "Along link 1, r_1,c1 = r_0,c1 - r_0,1, so the two moments of f_12 combine into "
        "-r_0,1 x f_12.",
        sp.Eq(e8_b, 0),
        (tau1_v, tau2_v, f12, g_vec, vdot_c1, wd1),
    )
    e8 = add(
        "(8)",
        "Eliminate f_12 with (5a). Again only joint torques and motion remain.",
        sp.Eq(expand_cross(e8_b.subs(f12, f12_sol)), 0),
        (tau1_v, tau2_v, vdot_c1, vdot_c2, r0c1, r01, wd1),
    )

    # 4. kinematics, eqs. (9) and (10), derived by differentiating the positions
    c1t, s1t = sp.cos(_th1_t), sp.sin(_th1_t)
    c12t, s12t = sp.cos(_th1_t + _th2_t), sp.sin(_th1_t + _th2_t)
    pos_t = {
        r0c1: sp.Matrix([lc1 * c1t, lc1 * s1t, 0]),
        r01: sp.Matrix([l1 * c1t, l1 * s1t, 0]),
        r1c2: sp.Matrix([lc2 * c12t, lc2 * s12t, 0]),
    }
    pos_t[r0c2] = pos_t[r01] + pos_t[r1c2]
    pos = {k: _to_plain(v) for k, v in pos_t.items()}

    def vec_sym(name: str, tex: str) -> sp.MatrixSymbol:
        ms = sp.MatrixSymbol(name, 3, 1)
        TEX_NAMES[ms] = tex
        return ms

    for key, label, tex, caption in (
        (r0c1, "(9a)", r"\mathbf{r}_{0,c1}", "Joint 1 to centroid C1."),
        (r01, "(9b)", r"\mathbf{r}_{0,1}", "Joint 1 to joint 2, along link 1."),
        (r1c2, "(9c)", r"\mathbf{r}_{1,c2}", "Joint 2 to centroid C2; link 2 is at theta1+theta2."),
        (r0c2, "(9d)", r"\mathbf{r}_{0,c2}", "Joint 1 to C2: the sum of (9b) and (9c)."),
    ):
        add(label, caption, sp.Eq(vec_sym(str(key), tex), pos[key]))

    omega = {w1: _z(dth1), w2: _z(dth1 + dth2), wd1: _z(ddth1), wd2: _z(ddth1 + ddth2)}
    add(
        "(10a)",
        "Angular velocities and accelerations add up along the chain (theta2 is relative).",
        sp.Eq(
            sp.Matrix(
                [
                    sp.Symbol("omega1"),
                    sp.Symbol("omega2"),
                    sp.Symbol("omegadot1"),
                    sp.Symbol("omegadot2"),
                ]
            ),
            sp.Matrix([dth1, dth1 + dth2, ddth1, ddth1 + ddth2]),
        ),
    )
    TEX_NAMES.update(
        {
            sp.Symbol("omega1"): r"\omega_{1}",
            sp.Symbol("omega2"): r"\omega_{2}",
            sp.Symbol("omegadot1"): r"\dot{\omega}_{1}",
            sp.Symbol("omegadot2"): r"\dot{\omega}_{2}",
        }
    )
    v_c1 = _to_plain(pos_t[r0c1].diff(t))
    a_c1 = _to_plain(pos_t[r0c1].diff(t, 2))
    v_c2 = _to_plain(pos_t[r0c2].diff(t))
    a_c2 = _to_plain(pos_t[r0c2].diff(t, 2))
    add(
        "(10b)",
        "Velocity of C1: the time derivative of (9a).",
        sp.Eq(vec_sym("v_c1", r"\mathbf{v}_{c1}"), v_c1),
    )
    add(
        "(10b)",
        "Acceleration of C1, derived again (the printed slide is garbled): tangential "
        "lc1 theta1_ddot and centripetal -lc1 theta1_dot^2 parts.",
        sp.Eq(vec_sym("vdot_c1", r"\dot{\mathbf{v}}_{c1}"), a_c1),
    )
    add(
        "(10c)",
        "Velocity of C2: the time derivative of (9d).",
        sp.Eq(vec_sym("v_c2", r"\mathbf{v}_{c2}"), v_c2),
    )
    add(
        "(10c)",
        "Acceleration of C2, derived again by differentiating (10c) once more; note the "
        "cross term -2 lc2 theta1_dot theta2_dot (c12, s12), which lies along link 2 and "
        "points from C2 back to joint 2.",
        sp.Eq(vec_sym("vdot_c2", r"\dot{\mathbf{v}}_{c2}"), sp.expand(a_c2)),
    )

    # 5. substitute (9), (10) into (7), (8)
    values: dict[Any, sp.Matrix] = {
        **pos,
        **omega,
        vdot_c1: a_c1,
        vdot_c2: a_c2,
        g_vec: sp.Matrix([0, -g, 0]),
        tau1_v: _z(tau1),
        tau2_v: _z(tau2),
    }
    eq7_z = _concrete(e7.lhs, values)[2]
    eq8_z = _concrete(e8.lhs, values)[2]
    tau2_expr = _clean_polynomial(_solve_linear(eq7_z, tau2))
    tau1_expr = _clean_polynomial(_solve_linear(eq8_z.subs(tau2, tau2_expr), tau1))
    add(
        "(7)",
        "The z component of (7) with (9) and (10) substituted, tidied with trigonometric "
        "identities (e.g. c1 c12 + s1 s12 = c2): tau_2 in joint variables.",
        sp.Eq(tau2, sp.expand(tau2_expr)),
    )
    add(
        "(8)",
        "The z component of (8) with (9), (10) and tau_2 from (7), tidied the same way: "
        "tau_1 in joint variables.",
        sp.Eq(tau1, sp.expand(tau1_expr)),
    )

    # 6. collect into H, h, G (eqs. 11-12)
    def coeff(expr: Any, *syms: Any) -> Any:
        poly = sp.Poly(sp.expand(expr), dth1, dth2, ddth1, ddth2)
        powers = [0, 0, 0, 0]
        for s in syms:
            powers[[dth1, dth2, ddth1, ddth2].index(s)] += 1
        return poly.coeff_monomial(tuple(powers))

    H11 = _nice(coeff(tau1_expr, ddth1))
    H12 = _nice(coeff(tau1_expr, ddth2))
    H21 = _nice(coeff(tau2_expr, ddth1))
    H22 = _nice(coeff(tau2_expr, ddth2))
    h = _nice(coeff(tau2_expr, dth1, dth1))
    G1 = _nice(coeff(tau1_expr))
    G2 = _nice(coeff(tau2_expr))
    cent1 = _nice(coeff(tau1_expr, dth2, dth2))
    cor1 = _nice(coeff(tau1_expr, dth1, dth2))
    cent2 = _nice(coeff(tau2_expr, dth2, dth2))
    cor2 = _nice(coeff(tau2_expr, dth1, dth2))
    check1 = coeff(tau1_expr, dth1, dth1)
    if sp.simplify(cent1 + h) != 0 or sp.simplify(cor1 + 2 * h) != 0:
        raise AssertionError("the velocity terms of tau_1 are not -h, -2h")
    if sp.simplify(cent2) != 0 or sp.simplify(cor2) != 0 or sp.simplify(check1) != 0:
        raise AssertionError("unexpected velocity terms")
    add(
        "(11a)",
        "Collect tau_1 by joint accelerations and velocity products.",
        sp.Eq(tau1, H11s * ddth1 + H12s * ddth2 - hs * dth2**2 - 2 * hs * dth1 * dth2 + G1s),
    )
    add(
        "(11b)",
        "Collect tau_2 the same way; theta2_dot enters only through link 2's own motion.",
        sp.Eq(tau2, H21s * ddth1 + H22s * ddth2 + hs * dth1**2 + G2s),
    )
    for label, lhs, rhs, caption in (
        ("(12a)", H11s, H11, "Inertia seen by joint 1: both links about joint 1 (parallel axis)."),
        ("(12b)", H22s, H22, "Inertia of link 2 about joint 2."),
        ("(12c)", H12s, H12, "Coupling inertia; H21 comes out the same (H is symmetric)."),
        ("(12d)", hs, h, "The velocity-product coefficient h (units kg m^2)."),
        ("(12e)", G1s, G1, "Gravity torque at joint 1 from both weights."),
        ("(12f)", G2s, G2, "Gravity torque at joint 2 from link 2's weight."),
    ):
        add(label, caption, sp.Eq(lhs, rhs))
    cor_term = sp.factor(cor1 * dth1 * dth2)
    add(
        "(11a)",
        "The Coriolis torque at joint 1, read off (11a): -2 h theta1_dot theta2_dot. It "
        "carries l1; the printed eq. (19) drops it, which has the units of a force.",
        sp.Eq(sp.Symbol("tau_Cor"), cor_term),
    )

    # 7. the same Coriolis torque from eqs. (18)-(19)
    v_b = sp.Matrix([-lc2 * dth2 * sp.sin(th1 + th2), lc2 * dth2 * sp.cos(th1 + th2), 0])
    f_cor_val = sp.simplify(2 * m2 * _z(dth1).cross(v_b))
    add(
        "(18)",
        "Coriolis force on link 2: C2 moves at lc2 theta2_dot relative to a frame at joint 2 "
        "turning at theta1_dot.",
        sp.Eq(vec_sym("f_Cor", r"\mathbf{f}_{Cor}"), f_cor_val),
    )
    tau_cor_val = sp.factor(sp.trigsimp(pos[r0c2].cross(f_cor_val)[2]))
    add(
        "(19)",
        "Its moment about joint 1, r_0,c2 x f_Cor. The lever r_0,c2 contains l1, so the "
        "torque is -2 m2 l1 lc2 theta1_dot theta2_dot sin(theta2) = -2 h theta1_dot "
        "theta2_dot. (Erratum: the printed eq. (19) lacks l1.)",
        sp.Eq(tau_cor, tau_cor_val),
    )
    if sp.simplify(tau_cor_val - cor_term) != 0:
        raise AssertionError("eq. (19) does not match the Coriolis term of (11a)")

    closed = {
        "H11": H11,
        "H12": H12,
        "H21": H21,
        "H22": H22,
        "h": h,
        "G1": G1,
        "G2": G2,
        "tau1": sp.expand(tau1_expr),
        "tau2": sp.expand(tau2_expr),
        "vdot_c1": a_c1,
        "vdot_c2": a_c2,
        "eq7": e7,
        "eq8": e8,
        "values": values,
    }
    return tuple(steps), closed


def newton_euler_steps() -> tuple[Step, ...]:
    """Every step of the Newton-Euler derivation of eqs. (11)-(12), in order (cached)."""
    return _derive()[0]


def step_by_label(label: str) -> Step:
    """The last step carrying ``label`` (e.g. "(12d)"); KeyError if none."""
    for step in reversed(newton_euler_steps()):
        if step.label == label:
            return step
    raise KeyError(label)


def closed_form_2dof() -> dict[str, Any]:
    """H11, H12, H21, H22, h, G1, G2, tau1, tau2 as derived by Newton-Euler (eqs. 11-12)."""
    closed = _derive()[1]
    return {k: closed[k] for k in ("H11", "H12", "H21", "H22", "h", "G1", "G2", "tau1", "tau2")}


def concrete(expr: Any) -> sp.Matrix:
    """A vector-notation expression of the 2-DOF steps in world components (eqs. 9-10)."""
    return _concrete(expr, _derive()[1]["values"])
