"""The free-body feature's modes, names, scales and state helpers (no viser).

A view mode is ``"fbd"`` (the free-body diagrams of eqs. 1 and 3) or
``"interpretation:<preset>"`` (the vectors of one term's meaning); the drawing's
proportions are fractions of the arm's reach.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from app.physics.interpretation import (
    PRESET_TITLES,
    PRESETS,
    InterpVector,
    special_state,
)
from app.state import TERM_COLOURS, ArmState
from app.units import on_screen
from app.views.arrows import (
    MAX_SWEEP,
    MIN_SWEEP,
    nice_ceil,
)
from app.views.palette import (
    GEOMETRY_COLOUR,
    VELOCITY_COLOUR,
)

FBD_MODE = "fbd"
INTERP_MODE_PREFIX = "interpretation:"
EXPLODED_OPTION = "fbd.exploded"
"""ViewOptions key (bool): draw the links of the free-body view apart."""

FORCE_NAMES: tuple[str, ...] = ("f_in", "f_out", "weight", "inertial_force")
MOMENT_NAMES: tuple[str, ...] = ("n_in", "n_out", "inertial_torque")
FBD_NAMES: tuple[str, ...] = FORCE_NAMES + MOMENT_NAMES


_SUB = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")

# Fractions of the arm's reach R = l1 + l2 that set the drawing's proportions.
_TARGET_FORCE = 0.5  # the biggest force arrow is at most this long
_LEGEND_BAR = 0.2  # length of the legend's reference arrow, in metres
_EXPLODE_GAP = 0.22
_ARC_RADIUS = {"n_in": 0.085, "n_out": 0.125, "inertial_torque": 0.06}
_ARC_START = {"n_in": -0.5 * math.pi, "n_out": 0.5 * math.pi, "inertial_torque": 0.5 * math.pi}
"""Where each arc (and its label) starts, in the link's frame: below or above the link."""
_LABEL_FONT_SCALE = 0.8  # viser font_screen_scale of this view's labels
_LAYOUT_MARGIN = 1.15
"""Labels are laid out as if this much bigger than app.views.arrows estimates them:
viser's label box is 1.34 line heights of the font tall (the estimate takes 1.25),
and a browser's fonts differ in width by a few per cent."""
_DEFAULT_M_PER_PX = 2 * 5.2 * math.tan(0.35) / 800  # the app's opening camera, 800 px high
_Z_LIFT = 0.1  # arrows lie just in front of the arm (the camera looks from +z)


def _sub(i: int) -> str:
    return str(i).translate(_SUB)


def fbd_label(i: int, name: str) -> str:
    """The lecture's symbol for vector ``name`` of link ``i`` (eqs. 1 and 3)."""
    a, b, c = _sub(i - 1), _sub(i), _sub(i + 1)
    return {
        "f_in": f"f{a},{b}",
        "f_out": f"−f{b},{c}",
        "weight": f"m{b}g",
        "inertial_force": f"−m{b}v̇_c{i}",
        "n_in": f"N{a},{b}",
        "n_out": f"−N{b},{c}",
        "inertial_torque": f"−I{b}ω̇{b}",
    }[name]


def interp_mode(preset: str) -> str:
    """The ViewOptions mode that shows interpretation ``preset``."""
    return INTERP_MODE_PREFIX + preset


def preset_of_mode(mode: str) -> str | None:
    """The preset a mode shows, or None if it is not an interpretation mode."""
    if mode.startswith(INTERP_MODE_PREFIX):
        preset = mode[len(INTERP_MODE_PREFIX) :]
        if preset in PRESETS:
            return preset
    return None


def _fmt(x: float) -> str:
    """Three significant digits, no exponent for everyday sizes; -0 shown as 0.

    Negative values carry the minus sign U+2212, as everywhere on screen.
    """
    if x == 0.0 or abs(x) < 5e-13:
        return "0"
    ax = abs(x)
    if 1e-3 <= ax < 1e5:
        digits = max(0, 2 - math.floor(math.log10(ax)))
        text = f"{x:.{digits}f}"
    else:
        text = f"{x:.2e}"
    return text.replace("-", "\u2212")


def _sci1(x: float) -> str:
    """A residual, e.g. 3.0e−15 (two significant digits, U+2212 in the exponent)."""
    return f"{x:.1e}".replace("-", "\u2212")


def _unit(unit: str) -> str:
    """A unit as shown on screen: N·m, not "N m" (app.units)."""
    return on_screen(unit)


def _vector_colour(v: InterpVector) -> str:
    """The colour of an interpretation vector: its term's, else velocity or geometry."""
    if v.kind == "velocity":
        return VELOCITY_COLOUR
    return TERM_COLOURS[v.term] if v.term else GEOMETRY_COLOUR


def _norm(v: Any) -> float:
    return math.sqrt(float(v[0]) ** 2 + float(v[1]) ** 2 + float(v[2]) ** 2)


# ------------------------------------------------------------------------ scales


@dataclass(frozen=True)
class FrameScales:
    """The drawing scales: N per metre for forces, N m per 90 degrees for arcs."""

    newton_per_metre: float
    newton_metre_per_quarter: float

    def force_length(self, magnitude: float) -> float:
        return magnitude / self.newton_per_metre

    def sweep(self, moment_z: float) -> float:
        """Signed sweep (rad) of the arc for moment ``moment_z`` (N m), capped at 270 deg."""
        s = 0.5 * math.pi * moment_z / self.newton_metre_per_quarter
        return max(-MAX_SWEEP, min(MAX_SWEEP, s))

    def drawn_sweep(self, moment_z: float) -> float:
        """The sweep as drawn: at least 45 deg, so that a small moment's sense shows."""
        s = self.sweep(moment_z)
        return math.copysign(max(abs(s), MIN_SWEEP), s)

    def legend(self) -> str:
        bar = _LEGEND_BAR * self.newton_per_metre
        return (
            f"arrows: {_LEGEND_BAR:g} m = {_fmt(bar)} N ({_fmt(self.newton_per_metre)} N per m)"
            f" · arcs: 90° = {_fmt(self.newton_metre_per_quarter)} N·m (drawn 45° at least)"
        )


def frame_scales(max_force: float, max_moment: float, reach: float) -> FrameScales:
    """Nice scales so the biggest force is at most 0.5 R long and the biggest arc 270 deg."""
    npm = nice_ceil(max_force / (_TARGET_FORCE * reach)) if max_force > 0 else 1.0
    nmq = nice_ceil(max_moment / 3.0) if max_moment > 0 else 1.0
    return FrameScales(npm, nmq)


def _hidden(magnitude: float, biggest: float) -> bool:
    """A vector too small to draw: zero, or round-off next to the biggest one."""
    return magnitude <= 1e-12 + 1e-9 * biggest


# ------------------------------------------------------------------------ GUI and wiring

VIEW_CHOICES: tuple[tuple[str, str], ...] = (
    ("Arm only", "arm"),
    ("Free-body diagrams", FBD_MODE),
    *((f"Meaning: {PRESET_TITLES[p]}", interp_mode(p)) for p in PRESETS),
)
"""(dropdown label, ViewOptions mode) of the 3D view selector."""

PRESET_TERMS: dict[str, str] = {
    "inertia_h11": "inertial",
    "coupling_h12": "coupling",
    "centripetal_j2": "centripetal",
    "centripetal_j1": "centripetal",
    "coriolis_j1": "coriolis",
    "gravity": "gravity",
}
"""The torque term each preset explains (its button wears that term's colour)."""

PRESET_BUTTONS: dict[str, tuple[str, str]] = {
    "inertia_h11": ("H11 θ̈1 · inertia", TERM_COLOURS["inertial"]),
    "coupling_h12": ("H12 θ̈2 · coupling", TERM_COLOURS["coupling"]),
    "centripetal_j2": ("h θ̇1² · centripetal at joint 2", TERM_COLOURS["centripetal"]),
    "centripetal_j1": ("−h θ̇2² · centripetal at joint 1", TERM_COLOURS["centripetal"]),
    "coriolis_j1": ("−2h θ̇1θ̇2 · Coriolis", TERM_COLOURS["coriolis"]),
    "gravity": ("G1, G2 · gravity", TERM_COLOURS["gravity"]),
}
"""Button text and exact term colour (#RRGGBB, app.views.palette) per preset."""


def preset_state(state: ArmState, preset: str) -> ArmState:
    """``state`` moved to the lecture's special case for ``preset``, showing its vectors."""
    q, qd, qdd = special_state(preset, state.q, state.qd, state.qdd)
    view = dataclasses.replace(state.view, mode=interp_mode(preset))
    return state.replace(q=q, qd=qd, qdd=qdd, view=view)


def with_mode(state: ArmState, mode: str) -> ArmState:
    """``state`` with the 3D view switched to ``mode``."""
    return state.replace(view=dataclasses.replace(state.view, mode=mode))


def with_exploded(state: ArmState, exploded: bool) -> ArmState:
    """``state`` with the free-body view assembled (False) or exploded (True)."""
    return state.replace(view=state.view.with_option(EXPLODED_OPTION, bool(exploded)))
