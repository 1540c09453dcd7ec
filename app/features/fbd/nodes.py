"""The scene nodes of the free-body drawing: arrows, arcs, the C_i tags and the
ghost of link 2, each created once and then only moved, re-pointed or relabelled."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import viser

from app.features.fbd.model import _LABEL_FONT_SCALE, _Z_LIFT
from app.views.arrows import (
    arc_segments,
    label_anchor,
    rotate_z,
)
from app.views.palette import (
    hex_rgb,
)
from app.views.scene import C_LABEL_SIDE_M
from app.viser_compat import node_props
from app.viser_compat.colour import line_rgb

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
            colors=line_rgb(hex_rgb(colour)),  # app.viser_compat.colour (arrows too)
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
            colors=line_rgb(hex_rgb(colour)),  # app.viser_compat.colour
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
