"""Free-body diagrams of both links, and the vectors of the interpretation presets, in 3D.

The free-body view (mode ``"fbd"``) draws, on each link i, the forces of eq. (1)
as straight arrows and the moments of eq. (3) as arcs about z:

    f_in = f_{i-1,i} at joint i      f_out = -f_{i,i+1} at joint i+1
    weight = m_i g at C_i            inertial_force = -m_i v_dot_ci at C_i
    n_in = N_{i-1,i} at joint i      n_out = -N_{i,i+1} at joint i+1
    inertial_torque = -I_i omega_dot_i at C_i

with the values of ``app.physics.link_wrenches``. Each arrow is the scene node
``/fbd/link{i}/{name}``; its label is the child ``.../label``. Arrows live in the
frame ``/fbd/link{i}`` that sits at joint i and turns with the link, so a redraw
only moves two frames and replaces the points of each arrow. In the exploded view
the frame of link 2 is pulled away from joint 2 along the link, so the forces that
the two links exert on each other at joint 2 show on both sides of the gap.

The interpretation view (mode ``"interpretation:<preset>"``) draws the vectors of
``app.physics.interpretation.interpret`` under ``/interp/<preset>/<key>``.

Every scene node is created once; an update sets points, poses, text and
visibility only, and nothing at all while neither mode is shown.
"""

from __future__ import annotations

import dataclasses
import html
import math
import weakref
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import viser

from app.physics import ArmParams, LinkWrench
from app.physics.interpretation import (
    PRESET_TITLES,
    PRESETS,
    Interpretation,
    InterpVector,
    interpret,
    special_state,
)
from app.protocols import LabAPI, SessionAPI
from app.state import TERM_COLOURS, TERM_TITLES, ArmState, Derived
from app.units import on_screen
from app.views.arrows import (
    MAX_SWEEP,
    MIN_SWEEP,
    arc_segments,
    label_anchor,
    label_box,
    layout_labels,
    nice_ceil,
    rotate_z,
    wxyz_about_z,
)
from app.views.palette import (
    FBD_COLOURS,
    GEOMETRY_COLOUR,
    TERM_TEXT,
    VELOCITY_COLOUR,
    hex_rgb,
)
from app.views.scene import C_LABEL_SIDE_M, LINK1, LINK2, arm_label_places
from app.viser_compat import handle_uuid, node_props, scene_handles

__all__ = [
    "EXPLODED_OPTION",
    "FBD_COLOURS",
    "FBD_MODE",
    "FBD_NAMES",
    "FORCE_NAMES",
    "INTERP_MODE_PREFIX",
    "MOMENT_NAMES",
    "PRESET_BUTTONS",
    "PRESET_TERMS",
    "VIEW_CHOICES",
    "FbdFeature",
    "FbdPanel",
    "FbdView",
    "FrameScales",
    "attach",
    "fbd_label",
    "fbd_panel_html",
    "feature_of",
    "frame_scales",
    "install",
    "interp_mode",
    "interp_panel_html",
    "preset_of_mode",
    "preset_state",
    "with_exploded",
    "with_mode",
]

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


# ------------------------------------------------------------------------ panels


def _vec_json(v: Any) -> str:
    """A 3-vector as a JSON array at full precision (what json.dumps writes, faster)."""
    x, y, z = (float(c) for c in v)
    return f"[{x!r}, {y!r}, {z!r}]"


def _residuals(w: LinkWrench) -> tuple[Point, Point]:
    """Sum of the forces, and of the moments about C_i, on link i's diagram (eqs. 1, 3)."""
    fi, fo, wt, fd = w.f_in.tolist(), w.f_out.tolist(), w.weight.tolist(), w.inertial_force.tolist()
    ni, no, nd = w.n_in.tolist(), w.n_out.tolist(), w.inertial_torque.tolist()
    pj, pe, pc = w.p_joint.tolist(), w.p_end.tolist(), w.p_com.tolist()
    force = (
        fi[0] + fo[0] + wt[0] + fd[0],
        fi[1] + fo[1] + wt[1] + fd[1],
        fi[2] + fo[2] + wt[2] + fd[2],
    )
    a = (pj[0] - pc[0], pj[1] - pc[1], pj[2] - pc[2])
    b = (pe[0] - pc[0], pe[1] - pc[1], pe[2] - pc[2])
    mx, my, mz = (
        ni[k]
        + no[k]
        + nd[k]
        + (a[(k + 1) % 3] * fi[(k + 2) % 3] - a[(k + 2) % 3] * fi[(k + 1) % 3])
        + (b[(k + 1) % 3] * fo[(k + 2) % 3] - b[(k + 2) % 3] * fo[(k + 1) % 3])
        for k in range(3)
    )
    return force, (mx, my, mz)


def _row_head(i: int, name: str) -> str:
    return (
        f"<tr data-testid=\"fbd{i}-{name}\" data-value='{{}}'><td>"
        f'<span style="color:{FBD_COLOURS[name]}">■</span> {html.escape(fbd_label(i, name))}</td>'
    )


_ROW_HEADS = {(i, name): _row_head(i, name) for i in (1, 2) for name in FBD_NAMES}
_LINK_HEADS = {
    i: f'<tr><th colspan="3" class="fbd-link">Link {i} (on C{_sub(i)})</th></tr>' for i in (1, 2)
}


def fbd_panel_html(links: tuple[LinkWrench, ...], scales: FrameScales) -> str:
    """The free-body panel: each vector with its world-frame value, and the balance check.

    Every vector has ``data-testid="fbd{i}-{name}"`` and ``data-value`` = its
    world-frame 3-vector as a JSON array at full precision.
    """
    rows = []
    for w in links:
        i = w.index
        rows.append(_LINK_HEADS.get(i) or f"<tr><th colspan='3'>Link {i}</th></tr>")
        for name in FBD_NAMES:
            x, y, z = getattr(w, name).tolist()
            head = _ROW_HEADS.get((i, name)) or _row_head(i, name)
            if name in FORCE_NAMES:
                shown = f"({_fmt(x)}, {_fmt(y)}) N"
                size = f"{_fmt(math.sqrt(x * x + y * y + z * z))} N"
            else:
                shown = f"z {_fmt(z)} N·m"
                size = "↺" if z > 0 else ("↻" if z < 0 else "")
            rows.append(
                head.format(f"[{x!r}, {y!r}, {z!r}]")
                + f'<td style="white-space:nowrap">{shown}</td><td>{size}</td></tr>'
            )
        force_res, moment_res = _residuals(w)
        ok = _norm(force_res) < 1e-9 and _norm(moment_res) < 1e-9
        rows.append(
            f"<tr data-testid=\"fbd{i}-balance\" data-force='{_vec_json(force_res)}'"
            f" data-moment='{_vec_json(moment_res)}' data-ok=\"{str(ok).lower()}\">"
            f"<td>balance</td><td>ΣF = {_sci1(_norm(force_res))} N</td>"
            f"<td>ΣM<sub>C{i}</sub> = {_sci1(_norm(moment_res))} N·m {'✓' if ok else '✗'}</td></tr>"
        )
    return (
        '<div class="fbd-panel" style="font-size:0.8em;padding:0.2em 0.6em">'
        f'<div data-testid="fbd-scale" data-newton-per-metre="{scales.newton_per_metre!r}"'
        f' data-newton-metre-per-quarter="{scales.newton_metre_per_quarter!r}">'
        f"Scale: {html.escape(scales.legend())}</div>"
        '<table style="width:100%;border-collapse:collapse">'
        + "".join(rows)
        + "</table><div>World frame: x right, y up; moments about +z, ↺ positive.</div></div>"
    )


def interp_panel_html(it: Interpretation, scales: FrameScales) -> str:
    """The interpretation panel: the preset's vectors and quantities, and each term check.

    A check row has ``data-testid="interp-check{k}"`` with ``data-built`` (the torque
    built from the vectors) and ``data-expected`` (the term from torque_terms).
    """
    parts = [
        '<div class="interp-panel" style="font-size:0.8em;padding:0.2em 0.6em"'
        f' data-testid="interp" data-preset="{html.escape(it.preset)}">',
        f"<b>{html.escape(it.title)}</b>",
    ]
    if not it.special_case:
        parts.append(
            "<div><i>The state is not the lecture's special case for this term; the vectors"
            " show this term's share only.</i></div>"
        )
    parts.append('<table style="width:100%;border-collapse:collapse">')
    for v in it.vectors:
        colour = _vector_colour(v)
        if v.kind in ("moment", "angular_velocity"):
            shown = f"z {_fmt(v.vector[2])} {_unit(v.unit)}"
        else:
            shown = f"({_fmt(v.vector[0])}, {_fmt(v.vector[1])}) {_unit(v.unit)}"
        parts.append(
            f"<tr data-testid=\"interp-{html.escape(v.key)}\" data-value='{_vec_json(v.vector)}'"
            f" data-point='{_vec_json(v.point)}'>"
            f'<td><span style="color:{colour}">■</span> {html.escape(v.label)}'
            f' <span style="opacity:0.75">{html.escape(v.description)}</span></td>'
            f'<td style="white-space:nowrap">{shown}</td></tr>'
        )
    for label, value, unit in it.quantities:
        parts.append(
            f"<tr><td>{html.escape(label)}</td>"
            f'<td style="white-space:nowrap">{_fmt(value)} {_unit(unit)}</td></tr>'
        )
    parts.append("</table>")
    parts.append('<table style="width:100%;border-collapse:collapse;margin-top:0.3em">')
    parts.append("<tr><th>joint</th><th>built from vectors</th><th>torque_terms</th></tr>")
    for k, c in enumerate(it.checks):
        agree = abs(c.difference) <= 1e-9 * max(1.0, abs(c.expected))
        term = TERM_TITLES.get(c.term, c.term)
        parts.append(
            f'<tr data-testid="interp-check{k}" data-joint="{c.joint}"'
            f' data-term="{html.escape(c.term)}" data-built="{c.built!r}"'
            f' data-expected="{c.expected!r}" data-agree="{str(agree).lower()}">'
            f'<td>τ{_sub(c.joint)} <span style="color:{TERM_COLOURS[c.term]}">{term}</span>'
            f" {html.escape(c.symbol)}</td>"
            f"<td>{_fmt(c.built)} N·m</td><td>{_fmt(c.expected)} N·m {'✓' if agree else '✗'}</td>"
            "</tr>"
            f'<tr><td colspan="3" style="opacity:0.75">{html.escape(c.construction)}</td></tr>'
        )
    parts.append("</table>")
    parts.append(f"<div>Scale: {html.escape(scales.legend())}; lengths r drawn true size.</div>")
    parts.append("</div>")
    return "".join(parts)


# ------------------------------------------------------------------------ 3D nodes

Point = tuple[float, float, float]


class _Labelled:
    """A scene node with a label child; remembers what it last sent so repeats cost nothing.

    viser checks a repeated value only after casting it, which costs about as much
    as sending it, so the comparisons happen here, on plain Python values.
    """

    node: Any
    label: Any
    want: Point
    anchor: str
    text: str

    def _init_cache(self) -> None:
        self.shift: Point = (0.0, 0.0, 0.0)  # the layout's move, parent frame (m)
        self.m_per_px = 0.0  # metres per CSS pixel of the camera the layout was made for
        self._visible: bool | None = None
        self._sent_pos: Point | None = None
        self._sent_anchor = ""
        self._sent_text: str | None = None

    def show(self) -> None:
        if self._visible is not True:
            self.node.visible = True
            self._visible = True

    def hide(self) -> None:
        if self._visible is not False:
            self.node.visible = False
            self._visible = False

    def commit(self, shift: Point = (0.0, 0.0, 0.0), tolerance: float = 0.0) -> None:
        """Set the label: the proposed place moved by ``shift`` (parent frame).

        A move smaller than ``tolerance`` (m, a fraction of a pixel) is not sent.
        """
        self.shift = shift
        w = self.want
        pos = (w[0] + shift[0], w[1] + shift[1], w[2] + shift[2])
        last = self._sent_pos
        if (
            last is None
            or abs(pos[0] - last[0]) > tolerance
            or abs(pos[1] - last[1]) > tolerance
            or pos[2] != last[2]
        ):
            self.label.position = pos
            self._sent_pos = pos
        if self.anchor != self._sent_anchor:
            self.label.anchor = self.anchor
            self._sent_anchor = self.anchor
        if self.text != self._sent_text:
            self.label.text = self.text
            self._sent_text = self.text


class _Arrow(_Labelled):
    """One straight arrow with a label child; a redraw sets points, label position and text.

    The label sits just beyond the tip (``label_at=1``) or beside the middle of the
    shaft (``label_at=0.5``, used for position vectors that end where others start).
    """

    def __init__(
        self,
        scene: viser.SceneApi,
        path: str,
        colour: str,
        size: float,
        *,
        thin: bool = False,
        label_at: float = 1.0,
    ) -> None:
        self.node = scene.add_arrows(
            path,
            points=np.array([[[0.0, 0.0, 0.0], [1e-3, 0.0, 0.0]]], dtype=np.float32),
            colors=hex_rgb(colour),
            shaft_radius=(0.0035 if thin else 0.0075) * size,
            head_radius=(0.01 if thin else 0.02) * size,
            head_length=(0.028 if thin else 0.05) * size,
            visible=False,
        )
        self.label = scene.add_label(path + "/label", "", font_screen_scale=_LABEL_FONT_SCALE)
        self.head_radius = (0.01 if thin else 0.02) * size
        self.head_length = (0.028 if thin else 0.05) * size
        self.pad = 0.02 * size
        self.label_at = label_at
        self.points = np.zeros((1, 2, 3), dtype=np.float32)
        self.want: Point = (0.0, 0.0, 0.0)
        self.anchor = "center-left"
        self.text = ""
        self._init_cache()

    def draw(self, tail: Point, delta: Point, text: str, world_dir: tuple[float, float]) -> None:
        """Draw from ``tail`` along ``delta`` (parent frame); ``world_dir`` picks the anchor.

        The label's place is only proposed here (``want``); ``commit`` sets it once
        the layout pass has moved it clear of the other labels.
        """
        pts = self.points
        pts[0, 0] = tail
        pts[0, 1] = (tail[0] + delta[0], tail[1] + delta[1], tail[2] + delta[2])
        self.node.points = pts
        n = math.hypot(delta[0], delta[1]) or 1.0
        ux, uy = delta[0] / n, delta[1] / n
        t = self.label_at
        if t >= 1.0:  # beyond the tip
            px, py = ux, uy
            anchor = label_anchor(*world_dir)
        else:  # beside the shaft, on its left
            px, py = -uy, ux
            wx, wy = world_dir
            anchor = label_anchor(-wy, wx)
        self.want = (
            tail[0] + t * delta[0] + self.pad * px,
            tail[1] + t * delta[1] + self.pad * py,
            tail[2],
        )
        self.anchor = anchor
        self.text = text
        self.show()


class _Arc(_Labelled):
    """A moment arc about z with an arrowhead, and a label where the arc starts."""

    def __init__(
        self, scene: viser.SceneApi, path: str, colour: str, size: float, radius: float
    ) -> None:
        self.radius = radius
        self.start = 0.0
        self.head = 0.035 * size
        self.center: Point = (0.0, 0.0, 0.0)
        self.node = scene.add_line_segments(
            path,
            points=arc_segments(self.center, radius, 0.0, 1.0, self.head).astype(np.float32),
            colors=hex_rgb(colour),
            thickness=0.0075 * size,
            visible=False,
        )
        self.label = scene.add_label(path + "/label", "", font_screen_scale=_LABEL_FONT_SCALE)
        self.pad = 0.025 * size
        self.want: Point = (0.0, 0.0, 0.0)
        self.anchor = "center-left"
        self.text = ""
        self._init_cache()

    def place(self, center: Point, start: float) -> None:
        """Set the centre and the start angle (rad, parent frame) of the arc and its label."""
        self.center, self.start = center, start
        r = self.radius + self.pad
        self.want = (center[0] + r * math.cos(start), center[1] + r * math.sin(start), center[2])

    def draw(self, sweep: float, text: str, frame_angle: float) -> None:
        """Sweep ``sweep`` rad from the start; ``frame_angle`` turns parent to world."""
        self.node.points = arc_segments(self.center, self.radius, self.start, sweep, self.head)
        a = self.start + frame_angle
        self.anchor = label_anchor(math.cos(a), math.sin(a))
        self.text = text
        self.show()


_UNIT_BAR_VERTICES = np.array(
    [[x, y, z] for x in (0.0, 1.0) for y in (-0.5, 0.5) for z in (-0.5, 0.5)], dtype=np.float32
)
_UNIT_BAR_FACES = np.array(
    [
        [0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
        [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3],
    ],
    dtype=np.uint32,
)  # fmt: skip


class _Tag(_Labelled):
    """The name of a link's centroid (C1, C2) in the free-body view.

    The arm view puts its own C_i labels beside the links without knowing the
    arrows (C2 sat on the head of f₁,₂); while the free-body view is shown they are
    hidden and these take their place, laid out with the arrows' labels so that no
    arrow head is covered.
    """

    def __init__(self, scene: viser.SceneApi, path: str, text: str) -> None:
        self.label = scene.add_label(
            path, text, font_screen_scale=_LABEL_FONT_SCALE, anchor="center-center", visible=False
        )
        self.node = self.label
        self.want: Point = (0.0, 0.0, 0.0)
        self.anchor = "center-center"
        self.text = text
        self._init_cache()
        self._sent_text = text
        self._sent_anchor = self.anchor

    def place(self, lc: float, q: float) -> None:
        """Beside the link at its centroid, on the side the arm view uses (away from
        the angle's arc: app.views.scene)."""
        side = C_LABEL_SIDE_M if q >= 0.0 else -C_LABEL_SIDE_M
        self.want = (lc, side, _Z_LIFT)
        self.show()


class _LinkGhost:
    """A translucent bar for one link of the exploded view, with its joints and C_i marked.

    Shown only when exploded (the arm view then hides its own link 2).
    """

    def __init__(self, scene: viser.SceneApi, path: str, i: int, size: float) -> None:
        self.root = scene.add_frame(path, show_axes=False, visible=False)
        self.width = 0.035 * size
        self.bar = scene.add_mesh_simple(
            path + "/bar",
            _UNIT_BAR_VERTICES,
            _UNIT_BAR_FACES,
            color=(205, 205, 210),
            opacity=0.55,
            cast_shadow=False,
            receive_shadow=False,
        )
        dot = 0.012 * size
        self.joint = scene.add_icosphere(
            path + "/joint", radius=dot, color=(60, 60, 60), cast_shadow=False
        )
        self.end = scene.add_icosphere(
            path + "/end", radius=dot, color=(60, 60, 60), cast_shadow=False
        )
        self.com = scene.add_icosphere(
            path + "/com", radius=dot * 1.3, color=(20, 20, 20), cast_shadow=False
        )
        # C2's name is the link's tag (``_Tag``), laid out with the arrows' labels.

    def fit(self, length: float, lc: float) -> None:
        self.bar.scale = (length, self.width, 0.5 * self.width)
        self.end.position = (length, 0.0, 0.0)
        self.com.position = (lc, 0.0, 0.0)


_HEAD_PX = 6.0  # half the size of the box kept clear around an arrow head, in pixels


def _head_boxes(
    arrows: list[tuple[_Arrow, Point, float]], m: float
) -> list[tuple[float, float, float, float]]:
    """World boxes around the heads of ``arrows`` (node, frame origin, frame angle), so
    that no label is laid over an arrow head. ``m`` is metres per pixel."""
    out = []
    r = _HEAD_PX * m
    for node, origin, phi in arrows:
        tail, tip = node.points[0, 0], node.points[0, 1]
        x, y, _z = rotate_z(phi, (float(tip[0]), float(tip[1]), 0.0))
        x, y = origin[0] + x, origin[1] + y
        # The cone reaches head_length back from the tip, head_radius to each side.
        dx, dy, _ = rotate_z(phi, (float(tip[0] - tail[0]), float(tip[1] - tail[1]), 0.0))
        n = math.hypot(dx, dy) or 1.0
        props = node_props(node.node)
        length = float(getattr(props, "head_length", node.head_length))  # projector mode
        radius = float(getattr(props, "head_radius", node.head_radius))  # makes them bigger
        back = min(length, n)
        bx, by = x - back * dx / n, y - back * dy / n
        w = radius + r
        out.append((min(x, bx) - w, min(y, by) - w, max(x, bx) + w, max(y, by) + w))
    return out


def _node_items(
    path: str, node: _Arrow | _Arc, origin: Point, angle: float
) -> list[tuple[str, list[Point], tuple[Point, str, str, float] | None]]:
    """One drawn arrow or arc (if visible) in world coordinates; see FbdView.drawn_items."""
    if node._visible is not True:
        return []
    c, s = math.cos(angle), math.sin(angle)

    def world(p: Any) -> Point:
        x, y, z = float(p[0]), float(p[1]), float(p[2])
        return (origin[0] + c * x - s * y, origin[1] + s * x + c * y, origin[2] + z)

    raw = np.asarray(node.node.points, dtype=np.float64).reshape(-1, 3)
    points = [world(p) for p in raw]
    label = None
    if node._sent_pos is not None and node.text:
        props = node_props(node.label)
        scale = float(getattr(props, "font_screen_scale", _LABEL_FONT_SCALE))
        label = (world(node._sent_pos), node.anchor, node.text, scale)
    return [(path, points, label)]


def _free_angle(a: float, b: float) -> float:
    """The direction (rad) farthest from both directions a and b: opposite their bisector."""
    x, y = math.cos(a) + math.cos(b), math.sin(a) + math.sin(b)
    if math.hypot(x, y) < 1e-6:  # a and b opposite: either side is free
        return a + 0.5 * math.pi
    return math.atan2(-y, -x)


class FbdView:
    """The free-body and interpretation drawings for one browser.

    ``update(state, derived, previous)`` reads ``state.view.mode``: ``"fbd"`` shows
    the free-body diagrams, ``"interpretation:<preset>"`` the preset's vectors, and
    any other mode hides both (and costs nothing). ``fbd_html`` and ``interp_html``
    hold the latest panel HTML for the GUI part of the feature. ``reach`` (m) sets
    the size of heads, arcs and gaps; the arrows' lengths follow the scales.
    """

    def __init__(self, scene: viser.SceneApi, reach: float = 1.4, camera: Any = None) -> None:
        self.scene = scene
        self.camera = camera
        self.px_scale = 1.0  # the camera's pixels per CSS pixel (app.views.framing sets it)
        self.size = reach
        self.root = scene.add_frame("/fbd", show_axes=False, visible=False)
        self.interp_root = scene.add_frame("/interp", show_axes=False, visible=False)
        self.link_frames: list[viser.FrameHandle] = []
        self._frame_poses: list[tuple[Point, tuple[float, float, float, float]] | None] = [
            None,
            None,
        ]
        self.arrows: dict[str, _Arrow] = {}
        self.arcs: dict[str, _Arc] = {}
        self.tags: list[_Tag] = []
        self._arm_tags_hidden = False
        for i in (1, 2):
            base = f"/fbd/link{i}"
            self.link_frames.append(scene.add_frame(base, show_axes=False))
            if i == 2:  # only link 2 moves when exploded; link 1 stays on the arm's link 1
                self.ghost = _LinkGhost(scene, f"{base}/ghost", i, reach)
            self.tags.append(_Tag(scene, f"{base}/c_tag", f"C{i}"))
            for name in FORCE_NAMES:
                path = f"{base}/{name}"
                self.arrows[path] = _Arrow(scene, path, FBD_COLOURS[name], reach)
            for name in MOMENT_NAMES:
                path = f"{base}/{name}"
                self.arcs[path] = _Arc(
                    scene, path, FBD_COLOURS[name], reach, _ARC_RADIUS[name] * reach
                )
        self.interp_tags = [_Tag(scene, f"/interp/c{i}_tag", f"C{i}") for i in (1, 2)]
        self.legend = _Arrow(scene, "/fbd/legend", "#000000", reach)
        self.interp_legend = _Arrow(scene, "/interp/legend", "#000000", reach)
        self._interp_nodes: dict[str, dict[str, _Arrow | _Arc]] = {}
        self._last: tuple[ArmState, Derived] | None = None
        self._params: ArmParams | None = None
        self._mode: str | None = None
        self._drawn_key: tuple[Any, ...] | None = None
        self._exploded: bool | None = None
        self.scales = FrameScales(1.0, 1.0)
        self.interp_scales = FrameScales(1.0, 1.0)
        self.fbd_html = ""
        self.interp_html = ""
        self.interpretation: Interpretation | None = None

    def node(self, path: str) -> Any:
        """The viser handle drawn at scene path ``path`` (e.g. "/fbd/link1/f_in")."""
        if path in self.arrows:
            return self.arrows[path].node
        if path in self.arcs:
            return self.arcs[path].node
        parts = path.split("/")
        if len(parts) == 4 and parts[1] == "interp" and parts[2] in self._interp_nodes:
            return self._interp_nodes[parts[2]][parts[3]].node
        raise KeyError(path)

    def label(self, path: str) -> Any:
        """The label handle of the arrow or arc at ``path``."""
        if path in self.arrows:
            return self.arrows[path].label
        if path in self.arcs:
            return self.arcs[path].label
        parts = path.split("/")
        return self._interp_nodes[parts[2]][parts[3]].label

    def drawn_items(self) -> list[tuple[str, list[Point], tuple[Point, str, str, float] | None]]:
        """What this view shows now, in world coordinates, for framing the camera:
        (path, points of the arrow or arc, (label position, anchor, text, font scale)).

        Nothing while neither drawing is shown.
        """
        out: list[tuple[str, list[Point], tuple[Point, str, str, float] | None]] = []
        mode = self._mode or ""
        preset = preset_of_mode(mode)
        if mode == FBD_MODE:
            for k in (0, 1):
                pose = self._frame_poses[k]
                if pose is None:
                    continue
                origin, wxyz = pose
                angle = 2.0 * math.atan2(wxyz[3], wxyz[0])
                base = f"/fbd/link{k + 1}/"
                nodes: list[tuple[str, _Arrow | _Arc]] = [
                    (path, arrow) for path, arrow in self.arrows.items() if path.startswith(base)
                ]
                nodes += [(path, arc) for path, arc in self.arcs.items() if path.startswith(base)]
                for path, node in nodes:
                    out += _node_items(path, node, origin, angle)
                tag = self.tags[k]
                if tag._visible is True and tag._sent_pos is not None:
                    c, s = math.cos(angle), math.sin(angle)
                    x, y, z = tag._sent_pos
                    at = (origin[0] + c * x - s * y, origin[1] + s * x + c * y, origin[2] + z)
                    out.append((base + "c_tag", [], (at, tag.anchor, tag.text, self._tag_font())))
            out += _node_items("/fbd/legend", self.legend, (0.0, 0.0, 0.0), 0.0)
        elif preset is not None:
            for key, node in self._interp_nodes.get(preset, {}).items():
                out += _node_items(f"/interp/{preset}/{key}", node, (0.0, 0.0, 0.0), 0.0)
            for i, tag in enumerate(self.interp_tags, start=1):
                if tag._visible is True and tag._sent_pos is not None:
                    label = (tag._sent_pos, tag.anchor, tag.text, self._tag_font())
                    out.append((f"/interp/c{i}_tag", [], label))
            out += _node_items("/interp/legend", self.interp_legend, (0.0, 0.0, 0.0), 0.0)
        return out

    def frame_items(self) -> list[tuple[Point, str, str, float, tuple[float, float]]]:
        """Every label shown, for framing the camera: (the place it was proposed, before
        the layout moved it, in the world; anchor; text; font scale; the layout's move
        in CSS pixels, x right and y up).

        The move is what the layout found at the camera it was made for; as pixels it
        does not grow when the camera zooms out (in metres it would, and framing for
        it would zoom out further: the labels crowd more the smaller the arm).
        """
        out = []
        for path, _points, label in self.drawn_items():
            if label is None:
                continue
            node = self._labelled(path)
            if node is None or node.m_per_px <= 0.0:
                out.append((label[0], label[1], label[2], label[3], (0.0, 0.0)))
                continue
            (x, y, z), anchor, text, font = label
            angle = self._frame_angle(path)
            sx, sy, _ = rotate_z(angle, node.shift)
            px = (sx / node.m_per_px, sy / node.m_per_px)
            out.append(((x - sx, y - sy, z), anchor, text, font, px))
        return out

    def _labelled(self, path: str) -> _Labelled | None:
        if path in self.arrows:
            return self.arrows[path]
        if path in self.arcs:
            return self.arcs[path]
        if path.endswith("c_tag") and path.startswith("/fbd/link"):
            return self.tags[int(path[len("/fbd/link")]) - 1]
        if path.startswith("/interp/c") and path.endswith("_tag"):
            return self.interp_tags[int(path[len("/interp/c")]) - 1]
        parts = path.split("/")
        if len(parts) == 4 and parts[1] == "interp":
            return self._interp_nodes.get(parts[2], {}).get(parts[3])
        return None

    def _frame_angle(self, path: str) -> float:
        """The turn of the frame a node at ``path`` is drawn in (its parent link's)."""
        for k in (0, 1):
            if path.startswith(f"/fbd/link{k + 1}/"):
                pose = self._frame_poses[k]
                if pose is not None:
                    return 2.0 * math.atan2(pose[1][3], pose[1][0])
        return 0.0

    # -------------------------------------------------------------- geometry

    def _fit(self, p: ArmParams) -> None:
        if p == self._params:
            return
        self._params = p
        self.ghost.fit(p.l2, p.lc2)
        for i, (length, lc) in ((1, (p.l1, p.lc1)), (2, (p.l2, p.lc2))):
            base = f"/fbd/link{i}"
            self.arcs[f"{base}/n_in"].place((0.0, 0.0, _Z_LIFT), _ARC_START["n_in"])
            self.arcs[f"{base}/n_out"].place((length, 0.0, _Z_LIFT), _ARC_START["n_out"])
            self.arcs[f"{base}/inertial_torque"].place(
                (lc, 0.0, _Z_LIFT), _ARC_START["inertial_torque"]
            )

    # -------------------------------------------------------------- updates

    def update(self, state: ArmState, derived: Derived, previous: ArmState | None = None) -> None:
        """Redraw for this state; a no-op while the mode shows neither drawing."""
        self._last = (state, derived)
        mode = state.view.mode
        preset = preset_of_mode(mode)
        show_fbd = mode == FBD_MODE
        key = (mode, state.q, state.qd, state.qdd, state.params, state.view.option(EXPLODED_OPTION))
        if previous is not None and key == self._drawn_key:
            return  # e.g. a term toggle: nothing this view draws has changed
        self._drawn_key = key
        if mode != self._mode:
            self.root.visible = show_fbd
            self._hide_arm_tags(show_fbd or preset is not None)
            self.interp_root.visible = preset is not None
            for name, nodes in self._interp_nodes.items():
                if name != preset:
                    for node in nodes.values():
                        node.hide()
            self._mode = mode
        if show_fbd:
            self._update_fbd(state, derived)
        elif preset is not None:
            self._update_interp(preset, state, derived)

    def relayout(self) -> bool:
        """Lay the labels out again for the camera as it is now (the view framer moved
        it); False while neither drawing is shown."""
        last = self._last
        if last is None or not self.drawn_items():
            return False
        self._drawn_key = None
        self.update(last[0], last[1], None)
        return True

    def _hide_arm_tags(self, hide: bool) -> None:
        """Hide (or show again) the arm view's C1 and C2 labels: the tags replace them."""
        if hide == self._arm_tags_hidden:
            return
        handles = scene_handles(self.scene)
        for path in (f"{LINK1}/c1_label", f"{LINK2}/c2_label"):
            handle = handles.get(path)
            if handle is not None:
                handle.visible = not hide
        self._arm_tags_hidden = hide

    def _update_fbd(self, state: ArmState, derived: Derived) -> None:
        p = state.params
        self._fit(p)
        links = derived.links
        max_f = max(_norm(getattr(w, n)) for w in links for n in FORCE_NAMES)
        max_m = max(abs(float(getattr(w, n)[2])) for w in links for n in MOMENT_NAMES)
        scales = frame_scales(max_f, max_m, p.l1 + p.l2)  # lengths follow the arm's reach
        self.scales = scales
        exploded = bool(state.view.option(EXPLODED_OPTION, False))
        if exploded != self._exploded:
            self.ghost.root.visible = exploded
            self._exploded = exploded
        per_metre = 1.0 / scales.newton_per_metre
        frames: list[tuple[Point, float]] = []
        for k, w in enumerate(links):
            i = k + 1
            phi = derived.phi[k]
            origin = (float(w.p_joint[0]), float(w.p_joint[1]), 0.0)
            if exploded and i == 2:
                gap = _EXPLODE_GAP * (p.l1 + p.l2)
                origin = (origin[0] + gap * math.cos(phi), origin[1] + gap * math.sin(phi), 0.0)
            pose = (origin, wxyz_about_z(phi))
            if pose != self._frame_poses[k]:
                frame = self.link_frames[k]
                frame.position, frame.wxyz = pose
                self._frame_poses[k] = pose
            length, lc = (p.l1, p.lc1) if i == 1 else (p.l2, p.lc2)
            tails = {
                "f_in": (0.0, 0.0, _Z_LIFT),
                "f_out": (length, 0.0, _Z_LIFT),
                "weight": (lc, 0.0, _Z_LIFT),
                "inertial_force": (lc, 0.0, _Z_LIFT),
            }
            base = f"/fbd/link{i}"
            for name in FORCE_NAMES:
                v = getattr(w, name)
                arrow = self.arrows[f"{base}/{name}"]
                mag = _norm(v)
                if _hidden(mag, max_f):
                    arrow.hide()
                    continue
                vx, vy = float(v[0]), float(v[1])
                local = rotate_z(-phi, (vx * per_metre, vy * per_metre, 0.0))
                arrow.draw(tails[name], local, f"{fbd_label(i, name)} {_fmt(mag)} N", (vx, vy))
            for name in MOMENT_NAMES:
                mz = float(getattr(w, name)[2])
                arc = self.arcs[f"{base}/{name}"]
                if _hidden(abs(mz), max_m):
                    arc.hide()
                    continue
                arc.draw(scales.drawn_sweep(mz), f"{fbd_label(i, name)} {_fmt(mz)} N·m", phi)
            self.tags[k].place(lc, state.q[k])
            frames.append((origin, phi))
        self._layout_fbd(links, frames, max_f, max_m, (state.q[0], state.q[1]))
        self._draw_legend(self.legend, scales, p)
        self.fbd_html = fbd_panel_html(links, scales)

    def _layout_fbd(
        self,
        links: tuple[LinkWrench, ...],
        frames: list[tuple[Point, float]],
        max_f: float,
        max_m: float,
        q: tuple[float, float] | None = None,
    ) -> None:
        """Move the labels of visible arrows clear of each other and of the arrow heads:
        the centroids' tags first, then forces, then moments."""
        items: list[tuple[_Labelled, Point, float]] = []
        boxes: list[tuple[float, float, str, int]] = []
        for k, tag in enumerate(self.tags):
            origin, phi = frames[k]
            wx, wy, _ = rotate_z(phi, tag.want)
            boxes.append((origin[0] + wx, origin[1] + wy, tag.anchor, len(tag.text)))
            items.append((tag, origin, phi))
        for names in (FORCE_NAMES, MOMENT_NAMES):
            for k, w in enumerate(links):
                origin, phi = frames[k]
                for name in names:
                    path = f"/fbd/link{k + 1}/{name}"
                    node: _Arrow | _Arc = (
                        self.arrows[path] if path in self.arrows else self.arcs[path]
                    )
                    v = getattr(w, name)
                    size = _norm(v) if name in FORCE_NAMES else abs(float(v[2]))
                    if _hidden(size, max_f if name in FORCE_NAMES else max_m):
                        continue
                    wx, wy, _ = rotate_z(phi, node.want)
                    boxes.append((origin[0] + wx, origin[1] + wy, node.anchor, len(node.text)))
                    items.append((node, origin, phi))
        m_css = self._m_per_px()
        m = m_css * self._label_scale() * _LAYOUT_MARGIN
        obstacles = self._obstacles(links, m, self._params, q, skip=("C1", "C2"))
        obstacles += _head_boxes(
            [(node, origin, phi) for node, origin, phi in items if isinstance(node, _Arrow)], m
        )
        shifts = layout_labels(boxes, m, obstacles)
        for (placed, _origin, phi), (dx, dy) in zip(items, shifts, strict=True):
            shift = rotate_z(-phi, (dx, dy, 0.0)) if dx or dy else (0.0, 0.0, 0.0)
            placed.commit(shift, 0.3 * m)
            placed.m_per_px = m_css

    @staticmethod
    def _obstacles(
        links: tuple[LinkWrench, ...],
        m: float,
        p: ArmParams | None = None,
        q: tuple[float, float] | None = None,
        skip: tuple[str, ...] = (),
    ) -> list[tuple[float, float, float, float]]:
        """Boxes to keep labels off: joints and centroids, and the arm view's own labels
        (axes, g, C_i, the angles; app.views.scene.arm_label_places says where) but
        those named in ``skip`` (hidden meanwhile).

        ``m`` is metres per pixel for this view's labels; the arm view's are drawn
        at font scale 1.0 against these 0.8, so their boxes are a quarter bigger.
        """
        out = []
        for w in links:
            for pt in (w.p_joint, w.p_com):
                x, y = float(pt[0]), float(pt[1])
                out.append((x - 6 * m, y - 6 * m, x + 6 * m, y + 6 * m))
        if p is not None and q is not None:
            big = m / _LABEL_FONT_SCALE
            for x, y, anchor, text in arm_label_places(p, q):
                if text not in skip:
                    out.append(label_box(x, y, anchor, len(text), big))
        return out

    def _tag_font(self) -> float:
        props = node_props(self.tags[0].label)
        value = getattr(props, "font_screen_scale", _LABEL_FONT_SCALE)
        return float(value) if isinstance(value, (int, float)) else _LABEL_FONT_SCALE

    def _label_scale(self) -> float:
        """How much bigger than created this view's labels are drawn now (projector mode)."""
        for arrow in self.arrows.values():
            scale = node_props(arrow.label)
            value = getattr(scale, "font_screen_scale", None)
            if isinstance(value, (int, float)) and value > 0:
                return float(value) / _LABEL_FONT_SCALE
            break
        return 1.0

    def _m_per_px(self) -> float:
        """Metres per screen pixel in the arm's plane, from the browser's camera if known."""
        cam = self.camera
        try:
            if cam is not None and cam.update_timestamp != 0.0:
                d = float(np.linalg.norm(np.asarray(cam.position) - np.asarray(cam.look_at)))
                # The camera reports device pixels; labels are sized in CSS pixels.
                h = max(1.0, int(cam.image_height) / (self.px_scale or 1.0))
                return 2.0 * d * math.tan(0.5 * float(cam.fov)) / h
        except (AttributeError, AssertionError, TypeError, ValueError):
            pass
        return _DEFAULT_M_PER_PX

    def _draw_legend(self, arrow: _Arrow, scales: FrameScales, p: ArmParams) -> None:
        reach = p.l1 + p.l2
        tail = (-0.6 * reach, -0.35 * reach, _Z_LIFT)
        bar = _LEGEND_BAR * scales.newton_per_metre
        text = f"scale: {_LEGEND_BAR:g} m = {_fmt(bar)} N"
        arrow.draw(tail, (_LEGEND_BAR, 0.0, 0.0), text, (1.0, 0.0))
        arrow.commit()

    # -------------------------------------------------------------- interpretation

    def _interp_nodes_for(self, preset: str, it: Interpretation) -> dict[str, _Arrow | _Arc]:
        nodes = self._interp_nodes.get(preset)
        if nodes is not None:
            return nodes
        nodes = {}
        arcs_at: dict[Point, int] = {}
        for v in it.vectors:
            path = f"/interp/{preset}/{v.key}"
            colour = _vector_colour(v)
            if v.kind in ("moment", "angular_velocity"):
                # Arcs about the same point get growing radii so they do not overlap.
                k = arcs_at.get(v.point, 0)
                arcs_at[v.point] = k + 1
                radius = (0.09 + 0.04 * k) * self.size
                nodes[v.key] = _Arc(self.scene, path, colour, self.size, radius)
            else:
                position = v.kind == "position"
                nodes[v.key] = _Arrow(
                    self.scene,
                    path,
                    colour,
                    self.size,
                    thin=position,
                    label_at=0.5 if position else 1.0,
                )
        self._interp_nodes[preset] = nodes
        return nodes

    def _update_interp(self, preset: str, state: ArmState, derived: Derived) -> None:
        it = interpret(preset, state.params, state.q, state.qd, state.qdd, terms=derived.terms)
        self.interpretation = it
        nodes = self._interp_nodes_for(preset, it)
        forces = [v.magnitude for v in it.vectors if v.kind == "force"]
        moments = [abs(v.vector[2]) for v in it.vectors if v.kind == "moment"]
        speeds = [v.magnitude for v in it.vectors if v.kind == "velocity"]
        max_f = max(forces, default=0.0)
        max_m = max(moments, default=0.0)
        reach = state.params.l1 + state.params.l2
        scales = frame_scales(max_f, max_m, reach)
        self.interp_scales = scales
        metre_per_mps = 1.0 / nice_ceil(max(speeds, default=0.0) / (0.25 * reach))
        phi1, phi2 = derived.phi
        # Arcs start where no link is: at joint 1 away from the base post and link 1,
        # at joint 2 away from both links.
        start_j1 = _free_angle(-0.5 * math.pi, phi1)
        start_j2 = _free_angle(phi1 + math.pi, phi2)
        drawn: list[_Labelled] = []
        for k, tag in enumerate(self.interp_tags):
            # In the world frame: beside link k+1 at C_k+1, as in the free-body view.
            phi = derived.phi[k]
            side = C_LABEL_SIDE_M if state.q[k] >= 0.0 else -C_LABEL_SIDE_M
            c = derived.links[k].p_com
            tag.want = (
                float(c[0]) - side * math.sin(phi),
                float(c[1]) + side * math.cos(phi),
                _Z_LIFT,
            )
            tag.show()
            drawn.append(tag)
        arcs_at: dict[Point, int] = {}
        for v in it.vectors:
            node = nodes[v.key]
            if isinstance(node, _Arc):
                at_base = abs(v.point[0]) + abs(v.point[1]) < 1e-12
                start = start_j1 if at_base else start_j2
                k = arcs_at.get(v.point, 0)  # the k-th arc about a point: its label further round
                arcs_at[v.point] = k + 1
                node.place((v.point[0], v.point[1], _Z_LIFT), start + 0.3 * math.pi * k)
                ok = self._draw_interp_arc(node, v, scales, max_m)
            else:
                ok = self._draw_interp_arrow(node, v, scales, metre_per_mps, max_f)
            if ok:
                drawn.append(node)
        boxes = [(n.want[0], n.want[1], n.anchor, len(n.text)) for n in drawn]
        m_css = self._m_per_px()
        m = m_css * self._label_scale() * _LAYOUT_MARGIN
        obstacles = self._obstacles(
            derived.links, m, state.params, (state.q[0], state.q[1]), skip=("C1", "C2")
        )
        obstacles += _head_boxes(
            [(n, (0.0, 0.0, 0.0), 0.0) for n in drawn if isinstance(n, _Arrow)], m
        )
        shifts = layout_labels(boxes, m, obstacles)
        for placed, (dx, dy) in zip(drawn, shifts, strict=True):
            placed.commit((dx, dy, 0.0), 0.3 * m)
            placed.m_per_px = m_css
        self._draw_legend(self.interp_legend, scales, state.params)
        self.interp_html = interp_panel_html(it, scales)

    @staticmethod
    def _draw_interp_arc(node: _Arc, v: InterpVector, scales: FrameScales, max_m: float) -> bool:
        mz = v.vector[2]
        biggest = max_m if v.kind == "moment" else abs(mz)
        if _hidden(abs(mz), biggest):
            node.hide()
            return False
        if v.kind == "moment":
            sweep = scales.drawn_sweep(mz)
        else:  # an angular velocity: a quarter turn that shows the sense only
            sweep = math.copysign(0.5 * math.pi, mz)
        node.draw(sweep, f"{v.label} {_fmt(mz)} {_unit(v.unit)}", 0.0)
        return True

    @staticmethod
    def _draw_interp_arrow(
        node: _Arrow, v: InterpVector, scales: FrameScales, metre_per_mps: float, max_f: float
    ) -> bool:
        if v.kind == "force":
            factor, biggest = 1.0 / scales.newton_per_metre, max_f
        elif v.kind == "velocity":
            factor, biggest = metre_per_mps, v.magnitude
        else:  # a position vector, drawn true length
            factor, biggest = 1.0, v.magnitude
        if _hidden(v.magnitude, biggest):
            node.hide()
            return False
        tail = (v.point[0], v.point[1], _Z_LIFT)
        delta = (v.vector[0] * factor, v.vector[1] * factor, 0.0)
        text = f"{v.label} {_fmt(v.magnitude)} {_unit(v.unit)}"
        node.draw(tail, delta, text, (v.vector[0], v.vector[1]))
        return True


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


_HINT_HTML = (
    '<div style="font-size:0.8em;padding:0.2em 0.6em;color:#444">Choose "Free-body'
    ' diagrams" or a preset above to see the vectors and their values here.</div>'
)


def _preset_text_css(buttons: dict[str, Any]) -> str:
    rules = "".join(
        f'[id="{handle_uuid(button)}"]{{color:{TERM_TEXT[PRESET_TERMS[preset]]} !important}}'
        for preset, button in buttons.items()
    )
    return f'<style data-rdl="preset-text">{rules}</style>'


class FbdPanel:
    """The free-body tab: view selector, exploded toggle, preset buttons and the tables.

    Widgets write the state only through ``session.apply``; as a view it keeps them
    in line with the state (a listener never sets what it listens to).
    """

    def __init__(self, session: SessionAPI, drawing: FbdView) -> None:
        self._session = session
        self._drawing = drawing
        self._writing = False
        gui = session.gui
        labels = [label for label, _mode in VIEW_CHOICES]
        self._mode_of = dict(VIEW_CHOICES)
        self._label_of = {mode: label for label, mode in VIEW_CHOICES}
        self.selector = gui.add_dropdown(
            "3D view", labels, initial_value=labels[0], hint="What the 3D scene draws"
        )
        self.selector.on_update(self._on_select)
        self.exploded = gui.add_checkbox(
            "Exploded (links apart)",
            False,
            hint="Draw link 2 apart from link 1 so both sides of joint 2 show",
        )
        self.exploded.on_update(self._on_exploded)
        gui.add_html(
            '<div style="font-size:0.8em;padding:0.3em 0.6em 0 0.6em">'
            "What each term means: one click sets the lecture's special case.</div>"
        )
        self.buttons: dict[str, Any] = {}
        for preset in PRESETS:
            text, colour = PRESET_BUTTONS[preset]
            button = gui.add_button(text, color=hex_rgb(colour), hint=PRESET_TITLES[preset])
            button.on_click(self._preset_callback(preset))
            self.buttons[preset] = button
        # Text on each button in black or white, whichever reads better on its colour.
        gui.add_html(_preset_text_css(self.buttons))
        self.table = gui.add_html(_HINT_HTML)
        self._shown = _HINT_HTML

    def _on_select(self, _event: Any) -> None:
        session = self._session
        with session.lock:
            if self._writing or session.closed:
                return
            mode = self._mode_of.get(str(self.selector.value))
            if mode is None:  # not one of the options (only a raw client can send that)
                self._show_mode(session.state)
                return
            with session.batch():
                session.apply(lambda s: with_mode(s, mode))

    def _show_mode(self, state: ArmState) -> None:
        """Put the selector on the state's mode (left alone for modes it does not list)."""
        label = self._label_of.get(state.view.mode)
        if label is not None and self.selector.value != label:
            writing, self._writing = self._writing, True
            try:
                self.selector.value = label
            finally:
                self._writing = writing

    def _on_exploded(self, _event: Any) -> None:
        session = self._session
        with session.lock:
            if self._writing or session.closed:
                return
            value = bool(self.exploded.value)
            with session.batch():
                session.apply(lambda s: with_exploded(s, value))

    def _preset_callback(self, preset: str) -> Callable[[Any], None]:
        def callback(_event: Any) -> None:
            session = self._session
            with session.lock:
                if session.closed:
                    return
                with session.batch():
                    session.apply(lambda s: preset_state(s, preset))

        return callback

    def update(self, state: ArmState, derived: Derived, previous: ArmState | None) -> None:
        """Widgets follow the state; the table shows the drawing's latest panel."""
        self._writing = True
        try:
            self._show_mode(state)
            exploded = bool(state.view.option(EXPLODED_OPTION, False))
            if bool(self.exploded.value) != exploded:
                self.exploded.value = exploded
        finally:
            self._writing = False
        mode = state.view.mode
        if mode == FBD_MODE:
            content = self._drawing.fbd_html
        elif preset_of_mode(mode) is not None:
            content = self._drawing.interp_html
        else:
            content = _HINT_HTML
        if content != self._shown:
            self.table.content = content
            self._shown = content


@dataclass(frozen=True)
class FbdFeature:
    """What ``attach`` adds to a session: the 3D drawing and the tab's panel."""

    drawing: FbdView
    panel: FbdPanel


def attach(session: SessionAPI) -> FbdFeature:
    """Add the free-body feature to one browser's session (a "Free body" readouts tab)."""
    p = session.state.params
    with session.lock:
        drawing = FbdView(session.scene, reach=p.l1 + p.l2, camera=session.client.camera)
        with session.add_tab("Free body", where="readouts"):
            panel = FbdPanel(session, drawing)
        # The drawing first: the panel shows the HTML the drawing has just made.
        session.add_view(drawing)
        session.add_view(panel)
    feature = FbdFeature(drawing, panel)
    _FEATURES[session] = feature
    # The feature refers to the session, so the weak key alone would never expire.
    session.on_close(lambda: _FEATURES.pop(session, None))
    return feature


_FEATURES: weakref.WeakKeyDictionary[Any, FbdFeature] = weakref.WeakKeyDictionary()


def feature_of(session: SessionAPI) -> FbdFeature | None:
    """The free-body feature attached to ``session``, if any."""
    return _FEATURES.get(session)


def install(app: LabAPI) -> None:
    """Feature entry point (``app.views.fbd:install``): attach to every new session."""
    app.on_session(attach)
