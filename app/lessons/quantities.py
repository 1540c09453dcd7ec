"""Named scalar quantities a lesson exercise may ask about, all taken from the physics core.

A lesson file refers to a quantity by name (``tau2``, ``coriolis1``, ``H12`` ...).
Its value always comes from ``app.physics.torque_terms`` at the exercise's state:
the lesson files never contain expected numbers.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from app.lessons.model import Preset
from app.physics import LinkWrench, TorqueTerms, link_wrenches, torque_terms
from app.physics.inertia import box_inertia_about_corner, principal_axes

__all__ = ["QUANTITIES", "TERM_KEYS", "Quantity", "evaluate_quantities", "target_latex"]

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
    """``terms`` (torque_terms), ``wrenches`` (link_wrenches) or ``box`` (Example 1)."""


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
    return out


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
}


def target_latex(key: str) -> str:
    """How a symbolic target is written: ``H12`` -> ``H_{12}``, ``h211`` -> ``h_{211}``."""
    if key in _TARGET_LATEX:
        return _TARGET_LATEX[key]
    if len(key) == 4 and key[0] == "h" and key[1:].isdigit():
        return f"h_{{{key[1:]}}}"
    return key
