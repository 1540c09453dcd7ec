"""The 3D scene of one browser: the arm to scale, the world frame, gravity and the angles.

World frame W: x right, y up, z out of the screen; the camera looks from +z. Nodes
are created once under stable paths and then only moved. The tree follows the
arm's kinematic chain, so a joint angle is one orientation update of one frame:

    /world/grid                      grid, 0.2 m cells, 1 m sections (one unlit mesh)
    /world/lines                     x and y axes and the gravity arrow (fixed)
    /world/theta1_arc                θ1's arc at joint 1 (see "Angle arcs" below)
    /world/base                      pedestal and joint 1's pin (one mesh)
    /world/x_label  /world/y_label  /world/gravity_label  /world/theta1_label
    /arm/link1                       frame of link 1: rotated by θ1 about z
      /arm/link1/body                link 1, C1 at (lc1, 0), joint 2's pin at (l1, 0)
      /arm/link1/c1_label  /arm/link1/theta2_label
      /arm/link1/dashes              link 1's dashed continuation beyond joint 2
      /arm/link1/theta2_arc          θ2's arc, a frame at joint 2 (l1, 0)
      /arm/link1/link2               frame of link 2: at (l1, 0), rotated by θ2
        /arm/link1/link2/body        link 2 and C2 at (lc2, 0)
        /arm/link1/link2/c2_label

What a frame costs under software WebGL (SwiftShader), and viser keeps drawing
frames for a quarter of a second after every scene update, so this is paid several
times per slider move: a plain draw call is cheap (tens of microseconds), but every
*instance* of an instanced draw costs about as much as a draw call of its own, and
viser draws each line segment and each label as one instance. So parts that move
together are one mesh (coloured per vertex); arcs get one segment per 9 to 10 degrees
of sweep; and the grid is one unlit mesh of thin strips rather than 42 line segments.

Angle arcs are moved, not redrawn: what a playing motion costs the network is what
each frame sends, and new points for an arc are a raw float array of up to a kilobyte
(viser does not compress its arrays). An arc is drawn from fixed pieces, each an arc
of unit radius turned by its start angle and scaled to the arc's radius
(``ARC_LEVELS``, ``arc_pieces``): 45-degree pieces laid from the zero side, the last
one placed to end at the angle (it overlaps the one before), 15-degree pieces the same
way for sweeps under 45 degrees, and below 15 degrees a short line node with points
(a few segments). The arrowhead is one node at the radius in a frame turned to the
angle, and scaled (smaller for short arcs, mirrored for negative ones). So a frame of
a motion sends, per arc, two orientations (the last piece and the head's frame), and
a visibility change every 45 degrees.

A link's mesh is re-created only when its length or centroid changes ("changing
l1 redraws link 1"); everything else is a pose, points, text or visibility update,
and only values that changed are sent. tests/test_app_scene.py checks that the
composed frames put joint 2 and C1, C2 and the arcs where ``app.physics.link_wrenches``
does.
"""

from __future__ import annotations

import math
from functools import cache
from typing import TYPE_CHECKING, Any

import numpy as np

from app.state import ArmState, Derived
from app.views import meshes
from app.viser_compat import wire
from app.viser_compat.colour import line_rgb

if TYPE_CHECKING:
    import viser

    from app.physics import ArmParams

__all__ = [
    "ANGLE_LABEL_GAP_M",
    "ARC_LEVELS",
    "ARC_SEGMENTS",
    "ARC_STEP",
    "C_LABEL_SIDE_M",
    "LINK1",
    "LINK2",
    "THETA1_ARC",
    "THETA2_ARC",
    "ArmSceneView",
    "angle_radii",
    "arc_pieces",
    "arc_segments",
    "arm_label_places",
    "link1_lines",
    "world_lines",
    "wxyz_about_z",
]

LINK1 = "/arm/link1"
LINK2 = "/arm/link1/link2"
THETA1_ARC = "/world/theta1_arc"
THETA2_ARC = f"{LINK1}/theta2_arc"
_DASHES = f"{LINK1}/dashes"

ARC_SEGMENTS = 40  # at most this many segments per angle arc
ARC_STEP = math.pi / 18.0  # one segment per 10 degrees of sweep: off a true circle by
# under 1.2 mm at the largest radius (0.3 m), a quarter of a pixel at the initial zoom.
# Under software WebGL each segment is an instance that costs frame time.
ARC_Z = 0.075  # arcs and their labels are drawn in front of both links
ARC_LEVELS: tuple[tuple[float, int, int], ...] = ((math.pi / 4, 8, 5), (math.pi / 12, 3, 2))
"""The fixed pieces an angle arc is drawn from: (sweep of one piece in rad, how many
pieces, segments per piece). 8 x 45 degrees cover a full turn, 3 x 15 degrees any sweep
under 45 degrees; sweeps under 15 degrees are a short line node with points."""
_HEAD_M = 0.045  # the arrowhead's stroke length on a long arc
_SHORT_SEGMENTS = 2  # a sweep under 15 degrees: two segments, 7.5 degrees at most each

_ARC_COLOUR = (60, 60, 68)
_DASH_COLOUR = (140, 140, 150)
_X_COLOUR = (205, 45, 45)
_Y_COLOUR = (45, 150, 45)
_GRAVITY_COLOUR = (0, 158, 115)  # the gravity term's colour (#009E73)
_GRAVITY_AT = (-0.7, 1.0)  # top left of the initial view
_GRAVITY_LENGTH = 0.3
_AXIS_LENGTH = 0.25
_UNSET = object()


def wxyz_about_z(angle: float) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of a rotation by ``angle`` (rad) about +z."""
    return (math.cos(angle / 2.0), 0.0, 0.0, math.sin(angle / 2.0))


def arc_segments(sweep: float) -> int:
    """How many straight segments draw an arc of ``sweep`` rad (1 to ARC_SEGMENTS)."""
    return max(1, min(ARC_SEGMENTS, math.ceil(abs(sweep) / ARC_STEP - 1e-9)))


def _arc(cx: float, cy: float, radius: float, sweep: float, n: int | None = None) -> np.ndarray:
    """An arc from angle 0 over ``sweep`` (rad, about +z) around (cx, cy), at z = ARC_Z,
    ending in a two-stroke arrowhead that points the way the angle grows.

    Segments (n + 2, 2, 3), float32: the arc in ``n`` segments (default
    ``arc_segments(sweep)``), then the two strokes.
    """
    n = arc_segments(sweep) if n is None else n
    t = np.linspace(0.0, sweep, n + 1)
    xs = cx + radius * np.cos(t)
    ys = cy + radius * np.sin(t)
    out = np.empty((n + 2, 2, 3), dtype=np.float32)
    out[:, :, 2] = ARC_Z
    out[:n, 0, 0], out[:n, 0, 1] = xs[:-1], ys[:-1]
    out[:n, 1, 0], out[:n, 1, 1] = xs[1:], ys[1:]
    direction = 1.0 if sweep >= 0 else -1.0
    tx, ty = -direction * math.sin(sweep), direction * math.cos(sweep)
    rx, ry = math.cos(sweep), math.sin(sweep)
    head = min(0.045, 0.5 * abs(sweep) * radius + 1e-6)
    tip_x, tip_y = float(xs[-1]), float(ys[-1])
    out[n:, 0, 0], out[n:, 0, 1] = tip_x, tip_y
    for k, side in enumerate((1.0, -1.0)):
        out[n + k, 1, 0] = tip_x - head * tx + side * 0.5 * head * rx
        out[n + k, 1, 1] = tip_y - head * ty + side * 0.5 * head * ry
    return out


def _frozen(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


_AXES = _frozen(
    np.array(
        [
            ((0.0, 0.0, -0.02), (_AXIS_LENGTH, 0.0, -0.02)),
            ((0.0, 0.0, -0.02), (0.0, _AXIS_LENGTH, -0.02)),
        ],
        dtype=np.float32,
    )
)
_GX, _GY = _GRAVITY_AT
_GRAVITY_ARROW = _frozen(
    np.array(
        [
            ((_GX, _GY, 0.0), (_GX, _GY - _GRAVITY_LENGTH, 0.0)),
            ((_GX, _GY - _GRAVITY_LENGTH, 0.0), (_GX - 0.025, _GY - _GRAVITY_LENGTH + 0.05, 0.0)),
            ((_GX, _GY - _GRAVITY_LENGTH, 0.0), (_GX + 0.025, _GY - _GRAVITY_LENGTH + 0.05, 0.0)),
        ],
        dtype=np.float32,
    )
)


@cache
def _colours(runs: tuple[tuple[tuple[int, int, int], int], ...]) -> np.ndarray:
    """Colours (N, 2, 3) uint8 for runs of (colour, number of segments), as a line
    node must be given them to show them (app.viser_compat.colour)."""
    rgb = [line_rgb(colour) for colour, count in runs for _ in range(count)]
    flat = np.asarray(rgb, dtype=np.uint8).reshape(-1, 3)
    return _frozen(np.repeat(flat[:, None, :], 2, axis=1))


@cache
def _dashes(l1: float, radius: float) -> np.ndarray:
    """Link 1's dashed continuation beyond joint 2, in link 1's frame."""
    reach = radius + 0.12
    dashes = []
    k = 0
    while 0.02 + 0.05 * k + 0.025 <= reach:
        x0 = l1 + 0.02 + 0.05 * k
        dashes.append(((x0, 0.0, ARC_Z), (x0 + 0.025, 0.0, ARC_Z)))
        k += 1
    return _frozen(np.asarray(dashes, dtype=np.float32).reshape(-1, 2, 3))


def world_lines(g: float) -> tuple[np.ndarray, np.ndarray]:
    """The world frame's fixed lines: x and y axes and gravity's arrow (if g > 0)."""
    parts = [_AXES, _GRAVITY_ARROW] if g > 0.0 else [_AXES]
    runs = ((_X_COLOUR, 1), (_Y_COLOUR, 1), (_GRAVITY_COLOUR, 3 if g > 0.0 else 0))
    return _frozen(np.concatenate(parts)), _colours(runs)


def link1_lines(l1: float, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """In link 1's frame: the dashed continuation of link 1 beyond joint 2, as far as
    θ2's arc of ``radius`` and a little more."""
    dashes = _dashes(l1, radius)
    return dashes, _colours(((_DASH_COLOUR, len(dashes)),))


def arc_pieces(sweep: float) -> tuple[int | None, list[float]]:
    """How an arc from angle 0 over ``sweep`` (rad) is drawn from ``ARC_LEVELS``:
    (level, start angle of each piece), or (None, []) for a sweep under the smallest
    piece (drawn with points).

    Pieces lie side by side from the zero side, all but the last at whole multiples of
    the piece; the last ends at the sweep (it may overlap the one before). Together they
    cover exactly [min(0, sweep), max(0, sweep)], a full turn at most.
    """
    a = min(abs(sweep), 2.0 * math.pi)
    positive = sweep >= 0.0
    for level, (piece, count, _segments) in enumerate(ARC_LEVELS):
        if a < piece - 1e-12:
            continue
        n = max(1, min(count, math.ceil(a / piece - 1e-9)))
        starts = [k * piece if positive else -(k + 1) * piece for k in range(n - 1)]
        starts.append(a - piece if positive else -a)
        return level, starts
    return None, []


@cache
def _piece_lines(level: int) -> tuple[np.ndarray, np.ndarray]:
    """One piece of ``ARC_LEVELS[level]``: an arc of unit radius from angle 0, at ARC_Z."""
    piece, _count, segments = ARC_LEVELS[level]
    t = np.linspace(0.0, piece, segments + 1)
    out = np.empty((segments, 2, 3), dtype=np.float32)
    out[:, :, 2] = ARC_Z
    out[:, 0, 0], out[:, 0, 1] = np.cos(t[:-1]), np.sin(t[:-1])
    out[:, 1, 0], out[:, 1, 1] = np.cos(t[1:]), np.sin(t[1:])
    return _frozen(out), _colours(((_ARC_COLOUR, segments),))


_HEAD = _frozen(
    np.array(
        [((0.0, 0.0, 0.0), (0.5, -1.0, 0.0)), ((0.0, 0.0, 0.0), (-0.5, -1.0, 0.0))], np.float32
    )
)
"""The arrowhead of unit size at the origin for an angle growing towards +y; turned to
the arc's end, scaled by the head's size (and by -1 along y for a negative sweep)."""


def _short_arc(sweep: float, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """An arc under the smallest piece, with its head, around its frame's origin."""
    points = _frozen(_arc(0.0, 0.0, radius, sweep, _SHORT_SEGMENTS))
    return points, _colours(((_ARC_COLOUR, _SHORT_SEGMENTS + 2),))


def _head_size(sweep: float, radius: float) -> float:
    return min(_HEAD_M, 0.5 * abs(sweep) * radius + 1e-6)


C_LABEL_SIDE_M = 0.075
"""How far a centroid label C_i sits beside its link (on the side away from its arc)."""
ANGLE_LABEL_GAP_M = 0.07
"""How far outside its arc an angle label sits."""


def angle_radii(p: ArmParams) -> tuple[float, float]:
    """Radii (m) of the θ1 arc at joint 1 and the θ2 arc at joint 2."""
    return min(0.3, max(0.1, 0.35 * p.l1)), min(0.25, max(0.08, 0.3 * min(p.l1, p.l2)))


def _c_label_side(q: float) -> float:
    return C_LABEL_SIDE_M if q >= 0.0 else -C_LABEL_SIDE_M


def _angle_text(symbol: str, q: float) -> str:
    return f"{symbol} = {math.degrees(q):.0f}°"


def _gravity_text(g: float) -> str:
    return f"g = {g:.2f} m/s²" if g > 0.0 else "g = 0 (no gravity)"


def _fixed_label_places() -> tuple[tuple[float, float, str, str], ...]:
    a = _AXIS_LENGTH
    gx, gy = _GRAVITY_AT
    return (
        (a + 0.02, -0.02, "center-left", "x"),
        (-0.02, a + 0.02, "bottom-center", "y"),
        (gx + 0.04, gy - 0.12, "center-left", "g"),
    )


def arm_label_places(p: ArmParams, q: tuple[float, float]) -> list[tuple[float, float, str, str]]:
    """Where this view's labels sit in the world's x-y plane: (x, y, anchor, text).

    The same places ``ArmSceneView`` gives them (axes, g, C1, C2, θ1, θ2), for views
    that lay their own labels out around them (app.features.fbd).
    """
    q1, q2 = q
    c1, s1 = math.cos(q1), math.sin(q1)
    c12, s12 = math.cos(q1 + q2), math.sin(q1 + q2)
    jx, jy = p.l1 * c1, p.l1 * s1
    r1, r2 = angle_radii(p)
    out = [(x, y, anchor, text) for x, y, anchor, text in _fixed_label_places()]
    out[2] = (out[2][0], out[2][1], out[2][2], _gravity_text(p.g))
    d1, d2 = _c_label_side(q1), _c_label_side(q2)
    out.append((p.lc1 * c1 - d1 * s1, p.lc1 * s1 + d1 * c1, "center-center", "C1"))
    out.append((jx + p.lc2 * c12 - d2 * s12, jy + p.lc2 * s12 + d2 * c12, "center-center", "C2"))
    a1, a2 = r1 + ANGLE_LABEL_GAP_M, r2 + ANGLE_LABEL_GAP_M
    out.append(
        (a1 * math.cos(q1 / 2), a1 * math.sin(q1 / 2), "center-center", _angle_text("θ1", q1))
    )
    h = q1 + q2 / 2
    out.append(
        (jx + a2 * math.cos(h), jy + a2 * math.sin(h), "center-center", _angle_text("θ2", q2))
    )
    return out


class ArmSceneView:
    """Draws the arm of one browser; create once per session, then ``update`` per change.

    ``handles`` maps each path above to its viser handle (features may toggle
    ``visible`` on them, e.g. the free-body view hides the assembled link 2).
    """

    def __init__(self, scene: viser.SceneApi, state: ArmState) -> None:
        self._scene = scene
        self._bodies: dict[str, tuple[float, float]] = {}
        self._handles: dict[str, Any] = {}
        self._last: dict[tuple[str, str], Any] = {}
        scene.set_up_direction("+y")
        scene.configure_default_lights(cast_shadow=False)
        self._build_static()
        self._build_bodies(state)

    @property
    def handles(self) -> dict[str, Any]:
        """Path -> viser handle of every node this view owns."""
        return self._handles

    # ------------------------------------------------------------------ building

    def _glb(self, name: str, mesh: Any, *, unlit: bool = False, **kwargs: Any) -> Any:
        handle = self._scene.add_glb(
            name,
            meshes.glb_bytes(mesh, unlit=unlit),
            cast_shadow=False,
            receive_shadow=False,
            **kwargs,
        )
        self._handles[name] = handle
        for key in [k for k in self._last if k[0] == name]:
            del self._last[key]  # a new node: nothing was set on it yet
        return handle

    def _label(self, name: str, text: str, **kwargs: Any) -> Any:
        handle = self._scene.add_label(name, text, **kwargs)
        self._handles[name] = handle
        return handle

    def _lines(self, name: str, points: np.ndarray, colours: np.ndarray, **kwargs: Any) -> Any:
        handle = self._scene.add_line_segments(
            name, points, colours, thickness_units="screen", **kwargs
        )
        self._handles[name] = handle
        return handle

    def _build_static(self) -> None:
        scene = self._scene
        h = self._handles
        # The grid as one unlit mesh of thin strips: viser's grid node shades every
        # pixel of the canvas, and line segments are one instance each, both of which
        # made each frame (and so each slider move) slower under software WebGL.
        # 0.2 m cells and 1 m sections: a link's length reads off the grid (the
        # default l1 = 0.8 m spans four cells).
        self._glb(
            "/world/grid",
            meshes.grid_mesh(half=2.0, cell=0.2, section=1.0),
            unlit=True,
            position=(0.0, 0.0, -0.12),
        )
        points, colours = world_lines(9.81)
        self._lines("/world/lines", points, colours, thickness=2.5)
        self._glb("/world/base", meshes.base_assembly())
        for name, (x, y, anchor, text) in zip(
            ("/world/x_label", "/world/y_label", "/world/gravity_label"),
            _fixed_label_places(),
            strict=True,
        ):
            self._label(name, text, position=(x, y, 0.0), anchor=anchor)
        self._label("/world/theta1_label", "θ1", anchor="center-center")
        self._build_arc(THETA1_ARC)
        h[LINK1] = scene.add_frame(LINK1, show_axes=False)
        points, colours = link1_lines(0.8, 0.18)
        self._lines(_DASHES, points, colours, thickness=2.5)
        self._build_arc(THETA2_ARC)
        self._label(f"{LINK1}/theta2_label", "θ2", anchor="center-center")
        self._label(f"{LINK1}/c1_label", "C1", anchor="center-center")
        h[LINK2] = scene.add_frame(LINK2, show_axes=False)
        self._label(f"{LINK2}/c2_label", "C2", anchor="center-center")

    def _build_arc(self, name: str) -> None:
        """An angle arc's frame (at the arc's centre) and its pieces, head and short node,
        all hidden until ``_draw_arc`` shows them."""
        self._handles[name] = self._scene.add_frame(name, show_axes=False)
        for level, (_piece, count, _segments) in enumerate(ARC_LEVELS):
            points, colours = _piece_lines(level)
            for k in range(count):
                self._lines(f"{name}/p{level}_{k}", points, colours, thickness=2.5, visible=False)
        head_colours = _colours(((_ARC_COLOUR, 2),))
        self._handles[f"{name}/end"] = self._scene.add_frame(f"{name}/end", show_axes=False)
        self._lines(f"{name}/end/head", _HEAD, head_colours, thickness=2.5, visible=False)
        self._lines(f"{name}/short", *_short_arc(0.0, 0.1), thickness=2.5, visible=False)
        for key in [k for k in self._last if k[0].startswith(name + "/")]:
            del self._last[key]
        for child, handle in self._handles.items():
            if child.startswith(name + "/") and hasattr(handle, "points"):
                self._last[(child, "visible")] = False  # created hidden

    def _build_bodies(self, state: ArmState) -> None:
        p = state.params
        wanted = {f"{LINK1}/body": (p.l1, p.lc1), f"{LINK2}/body": (p.l2, p.lc2)}
        builders = {f"{LINK1}/body": meshes.link1_assembly, f"{LINK2}/body": meshes.link2_assembly}
        for name, (length, centroid) in wanted.items():
            if self._bodies.get(name) != (length, centroid):
                self._glb(name, builders[name](length, centroid))
                self._bodies[name] = (length, centroid)

    # ------------------------------------------------------------------ updating

    def _set(self, name: str, attr: str, value: Any, key: Any = None) -> None:
        """Set ``handle.attr = value`` unless the same value (or ``key``) was set last time.

        A plain compare here skips unchanged values cheaply; changed ones go through
        ``app.viser_compat.wire`` (viser's generic setters cost tens of µs per write).
        """
        marker = value if key is None else key
        slot = (name, attr)
        if self._last.get(slot, _UNSET) == marker:
            return
        handle = self._handles[name]
        if attr in ("wxyz", "position"):
            wire.set_pose(handle, attr, value)
        elif attr == "visible":
            wire.set_visible(handle, bool(value))
        elif attr == "scale":  # rare: a new radius, a short arc's head
            handle.scale = value
        else:
            wire.set_prop(handle, attr, value)
        self._last[slot] = marker

    def _set_lines(self, name: str, key: Any, make: Any) -> None:
        """Send new points (and colours, only if they changed) when ``key`` changed."""
        if self._last.get((name, "points"), _UNSET) == key:
            return
        points, colours = make()
        handle = self._handles[name]
        if points.shape == handle.points.shape:
            wire.set_points(handle, points)
        else:  # a new number of segments (gravity switched on or off): viser's own path
            handle.points = points
        if self._last.get((name, "colors")) is not colours:
            if not np.array_equal(handle.colors, colours):
                handle.colors = colours
            self._last[(name, "colors")] = colours
        self._last[(name, "points")] = key

    def update(self, state: ArmState, derived: Derived, previous: ArmState | None) -> None:
        """Pose the two link frames and redraw the angle arcs and labels for ``state``."""
        p = state.params
        if previous is None:
            self._last.clear()
        self._build_bodies(state)
        q1, q2 = state.q
        put = self._set

        # The chain: link 1 turns by θ1 about joint 1; link 2 sits at (l1, 0) in
        # link 1's frame and turns by θ2 about joint 2 (θ2 is relative, eqs. 9a-9d).
        put(LINK1, "wxyz", wxyz_about_z(q1))
        put(LINK2, "position", (p.l1, 0.0, 0.0))
        put(LINK2, "wxyz", wxyz_about_z(q2))

        # Centroid labels: on the side of each link away from its angle arc.
        for i, frame, lc, q in ((1, LINK1, p.lc1, q1), (2, LINK2, p.lc2, q2)):
            front = meshes.LINK_Z[i - 1] + meshes.LINK_THICKNESS + 0.02
            put(f"{frame}/c{i}_label", "position", (lc, _c_label_side(q), front))

        # Angle arcs: θ1 from the x axis at joint 1, θ2 from link 1 at joint 2.
        r1, r2 = angle_radii(p)
        # The exploded free-body view (app.features.fbd) draws link 2 apart from joint 2;
        # the assembled link 2 and its angle would sit on top of it, so hide them.
        exploded = state.view.mode == "fbd" and bool(state.view.option("fbd.exploded", False))
        self._set_lines("/world/lines", p.g > 0.0, lambda: world_lines(p.g))
        self._set_lines(_DASHES, (p.l1, r2), lambda: link1_lines(p.l1, r2))
        self._draw_arc(THETA1_ARC, q1, r1)
        put(THETA2_ARC, "position", (p.l1, 0.0, 0.0))
        self._draw_arc(THETA2_ARC, q2, r2)
        for name, symbol, cx, radius, q in (
            ("/world/theta1_label", "θ1", 0.0, r1, q1),
            (f"{LINK1}/theta2_label", "θ2", p.l1, r2, q2),
        ):
            at = radius + ANGLE_LABEL_GAP_M
            put(name, "position", (cx + at * math.cos(q / 2.0), at * math.sin(q / 2.0), ARC_Z))
            put(name, "text", _angle_text(symbol, q))
        put("/world/gravity_label", "text", _gravity_text(p.g))

        for name in (LINK2, f"{LINK1}/theta2_label", THETA2_ARC, _DASHES):
            put(name, "visible", not exploded)

    def _draw_arc(self, name: str, sweep: float, radius: float) -> None:
        """Show the arc ``name`` from angle 0 over ``sweep`` at ``radius``: only the pieces
        that moved or appeared and the head are sent (see ``arc_pieces``)."""
        put = self._set
        level, starts = arc_pieces(sweep)
        for lv, (_piece, count, _segments) in enumerate(ARC_LEVELS):
            for k in range(count):
                piece = f"{name}/p{lv}_{k}"
                shown = lv == level and k < len(starts)
                if shown:
                    put(piece, "scale", (radius, radius, 1.0))
                    put(piece, "wxyz", wxyz_about_z(starts[k]))
                put(piece, "visible", shown)
        head = f"{name}/end/head"  # at (r, 0) in a frame turned to the angle
        if level is not None:
            size = _head_size(sweep, radius)
            put(f"{name}/end", "wxyz", wxyz_about_z(sweep))
            put(head, "position", (radius, 0.0, ARC_Z))
            put(head, "scale", (size, size if sweep >= 0.0 else -size, 1.0))
        put(head, "visible", level is not None)
        short = f"{name}/short"
        if level is None:
            self._set_lines(short, (sweep, radius), lambda: _short_arc(sweep, radius))
        put(short, "visible", level is None)
