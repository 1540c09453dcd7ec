"""Named scalar quantities a lesson exercise may ask about, all taken from the physics core.

A lesson file refers to a quantity by name (``tau2``, ``coriolis1``, ``H12`` ...).
Its value always comes from the physics core at the exercise's state
(``torque_terms``, ``link_wrenches``, ``chain_coefficients``, ``interpret``,
``app.physics.inertia``): the lesson files never contain expected numbers.

The three-link quantities ``chain3_c{i}_{jk}`` are the coefficient of
q̇_j q̇_k in τ_i of eq. (13) for a planar chain whose links 1 and 2 are the step's
arm, with the third link ``LINK3`` added at the tip of link 2 at the relative angle
``THETA3_DEG``; lesson files state these numbers in their text.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from app.features.lessons.model import BoxSpec, Preset
from app.physics import LinkWrench, TorqueTerms, link_wrenches, torque_terms
from app.physics.chain import ChainCoefficients, chain_coefficients
from app.physics.inertia import box_inertia, box_inertia_about_corner, principal_axes

__all__ = [
    "LINK3",
    "QUANTITIES",
    "TERM_KEYS",
    "THETA3_DEG",
    "Quantity",
    "evaluate_quantities",
    "target_latex",
]

LINK3: dict[str, float] = {"m3": 0.8, "l3": 0.5, "lc3": 0.25, "I3": 0.017}
"""The third link of the three-link exercises (kg, m, m, kg m^2)."""
THETA3_DEG = 40.0
"""Its joint angle, relative to link 2, in degrees."""

TERM_KEYS: tuple[str, ...] = ("inertial", "coupling", "centripetal", "coriolis", "gravity")
_TERM_LATEX: dict[str, str] = {
    "inertial": r"\text{inertial}",
    "coupling": r"\text{coupling}",
    "centripetal": r"\text{centripetal}",
    "coriolis": r"\text{Coriolis}",
    "gravity": r"\text{gravity}",
}
_TERM_WORDS: dict[str, str] = {
    "inertial": "inertial term",
    "coupling": "coupling term",
    "centripetal": "centripetal term",
    "coriolis": "Coriolis term",
    "gravity": "gravity term",
}


class _At:
    """The core's results at one state, computed on first use."""

    def __init__(self, preset: Preset) -> None:
        self._args = (preset.params, preset.q, preset.qd, preset.qdd)
        self._box = preset.box
        self._terms: TorqueTerms | None = None
        self._wrenches: tuple[LinkWrench, LinkWrench] | None = None
        self._box_tensor: np.ndarray | None = None
        self._chain2: ChainCoefficients | None = None
        self._chain3: ChainCoefficients | None = None
        self._f_cor: tuple[float, float, float] | None = None

    @property
    def qd(self) -> tuple[float, ...]:
        return self._args[2]

    @property
    def chain2(self) -> ChainCoefficients:
        """H, h_ijk (Christoffel) and G of the two-link arm at q (eq. 13)."""
        if self._chain2 is None:
            p = self._args[0]
            self._chain2 = chain_coefficients(
                (p.m1, p.m2), (p.l1, p.l2), (p.lc1, p.lc2), (p.I1, p.I2), p.g, self._args[1]
            )
        return self._chain2

    @property
    def chain3(self) -> ChainCoefficients:
        """Eq. (13)'s coefficients for the arm with LINK3 added at THETA3_DEG."""
        if self._chain3 is None:
            p, q = self._args[0], self._args[1]
            self._chain3 = chain_coefficients(
                (p.m1, p.m2, LINK3["m3"]),
                (p.l1, p.l2, LINK3["l3"]),
                (p.lc1, p.lc2, LINK3["lc3"]),
                (p.I1, p.I2, LINK3["I3"]),
                p.g,
                (q[0], q[1], math.radians(THETA3_DEG)),
            )
        return self._chain3

    @property
    def f_cor(self) -> tuple[float, float, float]:
        """The Coriolis force on link 2, 2 m2 (omega x v_b) (eq. 18), by the core."""
        if self._f_cor is None:
            from app.physics.interpretation import interpret

            p, q, qd, qdd = self._args
            vector = interpret("coriolis_j1", p, q, qd, qdd).vector("f_cor").vector
            self._f_cor = (float(vector[0]), float(vector[1]), float(vector[2]))
        return self._f_cor

    @property
    def terms(self) -> TorqueTerms:
        if self._terms is None:
            self._terms = torque_terms(*self._args)
        return self._terms

    @property
    def wrenches(self) -> tuple[LinkWrench, LinkWrench]:
        if self._wrenches is None:
            self._wrenches = link_wrenches(*self._args)
        return self._wrenches

    @property
    def box_spec(self) -> BoxSpec:
        if self._box is None:
            raise ValueError("this step has no box")
        return self._box

    @property
    def box_tensor(self) -> np.ndarray:
        """Example 1's tensor about the box's corner (eq. 2 sign convention)."""
        if self._box_tensor is None:
            if self._box is None:
                raise ValueError("this step has no box")
            b = self._box
            self._box_tensor = box_inertia_about_corner(b.m, b.w, b.l, b.h)
        return self._box_tensor


@dataclass(frozen=True)
class Quantity:
    """One scalar from the core: its name, how to write it (LaTeX and words), its unit."""

    name: str
    latex: str
    words: str
    unit: str
    read: Callable[[_At], float]
    source: str = "terms"
    """``terms``: a torque-side value the torque or matrix panel would give away (the
    step must hide them); ``wrenches``: free-body values; ``box``: Example 1's box;
    ``chain``: the three-link arm of eq. (13), shown nowhere else."""


def _vector_entry(field: str, k: int) -> Callable[[_At], float]:
    def read(at: _At) -> float:
        return float(getattr(at.terms, field)[k])

    return read


def _matrix_entry(a: int, b: int) -> Callable[[_At], float]:
    def read(at: _At) -> float:
        return float(at.terms.H[a][b])

    return read


def _wrench_entry(link: int, field: str, axis: int) -> Callable[[_At], float]:
    def read(at: _At) -> float:
        return float(getattr(at.wrenches[link - 1], field)[axis])

    return read


def _box_entry(a: int, b: int) -> Callable[[_At], float]:
    sign = 1.0 if a == b else -1.0  # products of inertia are stored negated (eq. 2)

    def read(at: _At) -> float:
        return sign * float(at.box_tensor[a][b])

    return read


def _box_principal(k: int) -> Callable[[_At], float]:
    def read(at: _At) -> float:
        moments, _axes = principal_axes(at.box_tensor)
        return float(moments[k])

    return read


def _box_centroid_entry(k: int) -> Callable[[_At], float]:
    def read(at: _At) -> float:
        b = at.box_spec
        return float(box_inertia(b.m, b.w, b.l, b.h)[k][k])

    return read


def _box_parallel_z(at: _At) -> float:
    """Corner I_zz minus centroidal I_zz: the m d^2 of the parallel-axis theorem."""
    b = at.box_spec
    return float(at.box_tensor[2][2] - box_inertia(b.m, b.w, b.l, b.h)[2][2])


def _chain3_coefficient(i: int, j: int, k: int) -> Callable[[_At], float]:
    """Coefficient of qd_j qd_k in tau_i (0-based): h_ijj, or h_ijk + h_ikj = 2 h_ijk."""

    def read(at: _At) -> float:
        h = at.chain3.h
        return float(h[i][j][k] if j == k else h[i][j][k] + h[i][k][j])

    return read


def _hdot(at: _At, i: int, j: int) -> float:
    """dH_ij/dt = sum_k dH_ij/dq_k qd_k, with dH_ij/dq_k = h_ijk + h_jik."""
    h = at.chain2.h
    return float(sum((h[i][j][k] + h[j][i][k]) * at.qd[k] for k in range(2)))


def _c_matrix(at: _At, i: int, j: int) -> float:
    """C_ij = sum_k h_ijk qd_k, so that C(q, qd) qd is the velocity vector C."""
    h = at.chain2.h
    return float(sum(h[i][j][k] * at.qd[k] for k in range(2)))


def _hdot_entry(i: int, j: int) -> Callable[[_At], float]:
    def read(at: _At) -> float:
        return _hdot(at, i, j)

    return read


def _skew_entry(i: int, j: int) -> Callable[[_At], float]:
    def read(at: _At) -> float:
        return _hdot(at, i, j) - 2.0 * _c_matrix(at, i, j)

    return read


def _qd_form(matrix: Callable[[_At, int, int], float]) -> Callable[[_At], float]:
    def read(at: _At) -> float:
        qd = at.qd
        return float(sum(qd[i] * matrix(at, i, j) * qd[j] for i in range(2) for j in range(2)))

    return read


def _skew(at: _At, i: int, j: int) -> float:
    return _hdot(at, i, j) - 2.0 * _c_matrix(at, i, j)


def _power(at: _At) -> float:
    return float(sum(at.qd[k] * at.terms.total[k] for k in range(2)))


def _f_cor_entry(axis: int) -> Callable[[_At], float]:
    def read(at: _At) -> float:
        return at.f_cor[axis]

    return read


def _f_cor_along_link2(at: _At) -> float:
    """f_Cor . (c12, s12): positive away from joint 2, negative towards it."""
    t = at.wrenches[1]
    d = t.p_com - t.p_joint
    n = float(np.hypot(d[0], d[1]))
    if n == 0.0:
        return 0.0
    return (at.f_cor[0] * float(d[0]) + at.f_cor[1] * float(d[1])) / n


def _f12_along_link2(at: _At) -> float:
    """f_12 . b with b = (c12, s12): what a telescoping (prismatic) joint 2 along link 2
    would have to push with, when it neither slides nor speeds up (tau = b^T f)."""
    w = at.wrenches[1]
    b = w.p_end - w.p_joint
    return float(np.dot(w.f_in, b) / np.linalg.norm(b))


def _moment_about_com(link: int) -> Callable[[_At], float]:
    """z moment about C_i of the force from the previous link: ((p_joint - p_c) x f_in)_z."""

    def read(at: _At) -> float:
        w = at.wrenches[link - 1]
        r = w.p_joint - w.p_com
        return float(r[0] * w.f_in[1] - r[1] * w.f_in[0])

    return read


def _n_in_z(link: int) -> Callable[[_At], float]:
    def read(at: _At) -> float:
        return float(at.wrenches[link - 1].n_in[2])

    return read


def _build() -> dict[str, Quantity]:
    out: dict[str, Quantity] = {}
    for j in (1, 2):
        k = j - 1
        out[f"tau{j}"] = Quantity(
            f"tau{j}", rf"\tau_{{{j}}}", f"joint torque τ{j}", "N·m", _vector_entry("total", k)
        )
        for term in TERM_KEYS:
            out[f"{term}{j}"] = Quantity(
                f"{term}{j}",
                _TERM_LATEX[term] + rf"_{{{j}}}",
                f"{_TERM_WORDS[term]} of τ{j}",
                "N·m",
                _vector_entry(term, k),
            )
        out[f"C{j}"] = Quantity(
            f"C{j}",
            rf"C_{{{j}}}",
            f"velocity term C{j} (centripetal plus Coriolis)",
            "N·m",
            _vector_entry("C", k),
        )
        out[f"G{j}"] = Quantity(
            f"G{j}", rf"G_{{{j}}}", f"gravity torque G{j}", "N·m", _vector_entry("G", k)
        )
        for i in (1, 2):
            out[f"H{j}{i}"] = Quantity(
                f"H{j}{i}",
                rf"H_{{{j}{i}}}",
                f"inertia-matrix entry H{j}{i}",
                "kg·m²",
                _matrix_entry(j - 1, i - 1),
            )
    # Free-body quantities (eqs. 1, 3, 10): forces from the previous link, centroid accelerations.
    for link, name, latex, source in (
        (1, "f01", r"\mathbf{f}_{0,1}", "the base"),
        (2, "f12", r"\mathbf{f}_{1,2}", "link 1"),
    ):
        for axis, comp in ((0, "x"), (1, "y")):
            out[f"{name}_{comp}"] = Quantity(
                f"{name}_{comp}",
                rf"\left({latex}\right)_{{{comp}}}",
                f"{comp} component of the force that {source} exerts on link {link}",
                "N",
                _wrench_entry(link, "f_in", axis),
                "wrenches",
            )
    for link in (1, 2):
        for axis, comp in ((0, "x"), (1, "y")):
            out[f"vdot_c{link}_{comp}"] = Quantity(
                f"vdot_c{link}_{comp}",
                rf"\dot{{v}}_{{c{link},{comp}}}",
                f"{comp} component of the acceleration of centroid C{link}",
                "m/s²",
                _wrench_entry(link, "v_dot_com", axis),
                "wrenches",
            )
    # Example 1: the box about its corner (moments, products of inertia, principal moments).
    axes = "xyz"
    for a, b in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)):
        sub = axes[a] + axes[b]
        kind = "moment" if a == b else "product"
        out[f"box_I{sub}"] = Quantity(
            f"box_I{sub}",
            rf"I_{{{sub}}}",
            f"{kind} of inertia I{sub} of the box about its corner",
            "kg·m²",
            _box_entry(a, b),
            "box",
        )
    for k in range(3):
        out[f"box_principal{k + 1}"] = Quantity(
            f"box_principal{k + 1}",
            rf"I_{{\mathrm{{p}}{k + 1}}}",
            f"principal moment number {k + 1} (smallest first) of the box about its corner",
            "kg·m²",
            _box_principal(k),
            "box",
        )
    _extend(out)
    return out


def _extend(out: dict[str, Quantity]) -> None:
    """Quantities of the lessons' later steps: recursive Newton-Euler, eq. (3), a
    prismatic joint, the box about its centroid, three links, Hdot - 2C, the Coriolis
    force and the power of the motors."""
    for link, name in ((1, "n01_z"), (2, "n12_z")):
        out[name] = Quantity(
            name,
            rf"\left(\mathbf{{N}}_{{{link - 1},{link}}}\right)_{{z}}",
            f"z component of the moment on link {link} from "
            + ("the base" if link == 1 else "link 1"),
            "N·m",
            _n_in_z(link),
            "terms",  # equals the joint torque that the torque panel shows
        )
        out[f"moment_f_in_c{link}"] = Quantity(
            f"moment_f_in_c{link}",
            rf"\left[-\mathbf{{r}} \times \mathbf{{f}}_{{{link - 1},{link}}}\right]_{{z}}",
            f"z moment about C{link} of the force on link {link} at joint {link}",
            "N·m",
            _moment_about_com(link),
            "wrenches",
        )
    out["f12_along_link2"] = Quantity(
        "f12_along_link2",
        r"\mathbf{b}^{\top}\mathbf{f}_{1,2}",
        "component of f_12 along link 2 (a prismatic joint's force)",
        "N",
        _f12_along_link2,
        "wrenches",
    )
    for k, letter in enumerate("xyz"):
        out[f"box_c_I{letter}{letter}"] = Quantity(
            f"box_c_I{letter}{letter}",
            rf"I_{{{letter}{letter}}}^{{C}}",
            f"moment of inertia I{letter}{letter} of the box about its centroid",
            "kg·m²",
            _box_centroid_entry(k),
            "box",
        )
    out["box_parallel_z"] = Quantity(
        "box_parallel_z",
        r"m d^{2}",
        "parallel-axis part of the corner Izz (corner Izz minus centroidal Izz)",
        "kg·m²",
        _box_parallel_z,
        "box",
    )
    for i in range(3):
        for j in range(3):
            for k in range(j, 3):
                name = f"chain3_c{i + 1}_{j + 1}{k + 1}"
                rates = (
                    rf"\dot q_{{{j + 1}}}^{{2}}"
                    if j == k
                    else rf"\dot q_{{{j + 1}}}\dot q_{{{k + 1}}}"
                )
                out[name] = Quantity(
                    name,
                    rf"[\tau_{{{i + 1}}}]_{{{rates}}}",
                    f"coefficient of q̇{j + 1}q̇{k + 1} in τ{i + 1} of the three-link arm",
                    "kg·m²",
                    _chain3_coefficient(i, j, k),
                    "chain",
                )
    for i in range(2):
        for j in range(2):
            out[f"Hdot{i + 1}{j + 1}"] = Quantity(
                f"Hdot{i + 1}{j + 1}",
                rf"\dot H_{{{i + 1}{j + 1}}}",
                f"rate of change of H{i + 1}{j + 1}",
                "kg·m²/s",
                _hdot_entry(i, j),
                "terms",
            )
            out[f"skew{i + 1}{j + 1}"] = Quantity(
                f"skew{i + 1}{j + 1}",
                rf"(\dot{{\mathbf{{H}}}} - 2\mathbf{{C}})_{{{i + 1}{j + 1}}}",
                f"entry {i + 1}{j + 1} of Hdot - 2C",
                "kg·m²/s",
                _skew_entry(i, j),
                "terms",
            )
    out["qd_skew_qd"] = Quantity(
        "qd_skew_qd",
        r"\dot{\mathbf{q}}^{\top}(\dot{\mathbf{H}} - 2\mathbf{C})\dot{\mathbf{q}}",
        "the rates' quadratic form of Hdot - 2C",
        "kg·m²/s³",
        _qd_form(_skew),
        "terms",
    )
    out["qd_Hdot_qd"] = Quantity(
        "qd_Hdot_qd",
        r"\dot{\mathbf{q}}^{\top}\dot{\mathbf{H}}\dot{\mathbf{q}}",
        "the rates' quadratic form of Hdot",
        "kg·m²/s³",
        _qd_form(_hdot),
        "terms",
    )
    out["power"] = Quantity(
        "power",
        r"\dot{\mathbf{q}}^{\top}\boldsymbol{\tau}",
        "power the two motors deliver",
        "W",
        _power,
        "terms",
    )
    for axis, comp in ((0, "x"), (1, "y")):
        out[f"fcor_{comp}"] = Quantity(
            f"fcor_{comp}",
            rf"\left(\mathbf{{f}}_{{Cor}}\right)_{{{comp}}}",
            f"{comp} component of the Coriolis force on link 2",
            "N",
            _f_cor_entry(axis),
            "terms",
        )
    out["fcor_along_link2"] = Quantity(
        "fcor_along_link2",
        r"\mathbf{f}_{Cor}\cdot\mathbf{e}_{2}",
        "component of the Coriolis force along link 2, away from joint 2",
        "N",
        _f_cor_along_link2,
        "terms",
    )


QUANTITIES: dict[str, Quantity] = _build()
"""Every quantity name a lesson may use, in a stable order."""


def evaluate_quantities(preset: Preset, names: tuple[str, ...]) -> dict[str, float]:
    """Values of the named quantities at the preset's state (SI units, radians), by the core."""
    at = _At(preset)
    return {name: QUANTITIES[name].read(at) for name in names}


_TARGET_LATEX: dict[str, str] = {
    "tau1": r"\tau_{1}",
    "tau2": r"\tau_{2}",
    "H11": r"H_{11}",
    "H22": r"H_{22}",
    "H12": r"H_{12}",
    "H21": r"H_{21}",
    "h": "h",
    "G1": r"G_{1}",
    "G2": r"G_{2}",
    **{
        f"vdot_c{link}_{comp}": rf"\dot{{v}}_{{c{link},{comp}}}"
        for link in (1, 2)
        for comp in ("x", "y")
    },
}


def target_latex(key: str) -> str:
    """How a symbolic target is written: ``H12`` -> ``H_{12}``, ``h211`` -> ``h_{211}``."""
    if key in _TARGET_LATEX:
        return _TARGET_LATEX[key]
    if len(key) == 4 and key[0] == "h" and key[1:].isdigit():
        return f"h_{{{key[1:]}}}"
    return key
