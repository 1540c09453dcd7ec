"""The 3D scene of one browser: the arm to scale, the world frame, gravity and the angles.

World frame W: x right, y up, z out of the screen; the camera looks from +z. Nodes
are created once under stable paths and then only moved. The tree follows the
arm's kinematic chain, so a joint angle is one orientation update of one frame:

    /world/grid  /world/axes (+ /x, /y labels)  /world/base
    /world/gravity  /world/gravity_label
    /arm/joint1                           joint 1 at the origin (fixed)
    /arm/link1                            frame of link 1: rotated by θ1 about z
      /arm/link1/body                     the link's mesh, joint 1 to joint 2 along +x
      /arm/link1/com1  (+ /label "C1")    centroid C1 at (lc1, 0)
      /arm/link1/joint2                   joint 2 at (l1, 0)
      /arm/link1/theta2_ref               dashed continuation of link 1 past joint 2
      /arm/link1/theta2  (+ /label)       arc of θ2, measured from link 1
      /arm/link1/link2                    frame of link 2: at (l1, 0), rotated by θ2
        /arm/link1/link2/body             link 2's mesh
        /arm/link1/link2/com2  (+ /label) centroid C2 at (lc2, 0)
    /angles/theta1  (+ /label)            arc of θ1, measured from the x axis

A link's mesh is re-created only when its length changes ("changing l1 redraws
link 1"); everything else is a position, orientation, text or visibility update,
and only values that changed are sent. tests/test_app_scene.py checks that the
composed frames put joint 2 and C1, C2 where ``app.physics.link_wrenches`` does.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from app.state import ArmState, Derived
from app.views import meshes

if TYPE_CHECKING:
    import viser

__all__ = ["ARC_SEGMENTS", "LINK1", "LINK2", "ArmSceneView", "wxyz_about_z"]

LINK1 = "/arm/link1"
LINK2 = "/arm/link1/link2"

ARC_SEGMENTS = 40  # segments per angle arc (fixed, so every update has the same size)
_ARC_Z = 0.075  # arcs and their labels are drawn in front of both links

_LINK_COLOURS = ((150, 162, 178), (196, 180, 152))
_JOINT_COLOUR = (55, 58, 66)
_BASE_COLOUR = (120, 120, 128)
_COM_COLOUR = (25, 25, 25)
_ANGLE_COLOURS = ((70, 70, 78), (70, 70, 78))
_GRAVITY_COLOUR = (0, 158, 115)  # the gravity term's colour (#009E73)
_GRAVITY_AT = (-0.7, 1.0, 0.0)  # top left of the initial view
_UNSET = object()
_ARC_T = np.linspace(0.0, 1.0, ARC_SEGMENTS + 1)


def wxyz_about_z(angle: float) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of a rotation by ``angle`` (rad) about +z."""
    return (math.cos(angle / 2.0), 0.0, 0.0, math.sin(angle / 2.0))


def _grid_lines(half: float, cell: float, section: float) -> tuple[np.ndarray, np.ndarray]:
    """Segments (N, 2, 3) and colours (N, 2, 3) of a square grid in the x-y plane."""
    n = round(half / cell)
    ticks = np.arange(-n, n + 1) * cell
    every = round(section / cell)
    segments, colours = [], []
    for k, t in zip(range(-n, n + 1), ticks, strict=True):
        colour = (204, 204, 210) if k % every == 0 else (232, 232, 236)
        segments.append(((t, -half, 0.0), (t, half, 0.0)))
        segments.append(((-half, t, 0.0), (half, t, 0.0)))
        colours += [(colour, colour), (colour, colour)]
    return np.asarray(segments, dtype=np.float32), np.asarray(colours, dtype=np.uint8)


def _arc_points(radius: float, start: float, sweep: float) -> np.ndarray:
    """Line segments (ARC_SEGMENTS + 2, 2, 3) of an arc from ``start`` over ``sweep``
    (rad, about +z, centred on the origin), ending in a two-stroke arrowhead."""
    t = start + sweep * _ARC_T
    pts = np.stack([radius * np.cos(t), radius * np.sin(t), np.zeros_like(t)], axis=1)
    segs = np.empty((ARC_SEGMENTS + 2, 2, 3), dtype=np.float32)
    segs[:ARC_SEGMENTS, 0] = pts[:-1]
    segs[:ARC_SEGMENTS, 1] = pts[1:]
    # Arrowhead at the end, pointing along the direction of increasing angle.
    end = pts[-1]
    direction = 1.0 if sweep >= 0 else -1.0
    tangent = direction * np.array([-math.sin(t[-1]), math.cos(t[-1]), 0.0])
    radial = np.array([math.cos(t[-1]), math.sin(t[-1]), 0.0])
    head = min(0.045, 0.5 * abs(sweep) * radius + 1e-6)
    for k, side in enumerate((1.0, -1.0)):
        segs[ARC_SEGMENTS + k, 0] = end
        segs[ARC_SEGMENTS + k, 1] = end - head * tangent + side * 0.5 * head * radial
    return segs


class ArmSceneView:
    """Draws the arm of one browser; create once per session, then ``update`` per change.

    ``handles`` maps each path above to its viser handle (features may toggle
    ``visible`` on them, e.g. the free-body view hides the assembled link 2).
    """

    def __init__(self, scene: viser.SceneApi, state: ArmState) -> None:
        self._scene = scene
        self._lengths: tuple[float, float] | None = None
        self._handles: dict[str, Any] = {}
        self._last: dict[tuple[str, str], Any] = {}
        scene.set_up_direction("+y")
        scene.configure_default_lights(cast_shadow=False)
        self._build_static()
        self._build_links(state.params.l1, state.params.l2)

    @property
    def handles(self) -> dict[str, Any]:
        """Path -> viser handle of every node this view owns."""
        return self._handles

    # ------------------------------------------------------------------ building

    def _mesh(self, name: str, mesh: Any, color: tuple[int, int, int], **pose: Any) -> Any:
        handle = self._scene.add_mesh_simple(
            name,
            np.asarray(mesh.vertices, dtype=np.float32),
            np.asarray(mesh.faces, dtype=np.uint32),
            color=color,
            cast_shadow=False,
            receive_shadow=False,
            **pose,
        )
        self._handles[name] = handle
        return handle

    def _label(self, name: str, text: str, **kwargs: Any) -> Any:
        handle = self._scene.add_label(name, text, **kwargs)
        self._handles[name] = handle
        return handle

    def _build_static(self) -> None:
        scene = self._scene
        h = self._handles
        # The grid as plain line segments: viser's grid node shades every pixel of the
        # canvas, which made each frame (and so each slider move) far slower under
        # software WebGL; lines cost only the pixels they cover.
        points, colours = _grid_lines(half=3.0, cell=0.1, section=0.5)
        h["/world/grid"] = scene.add_line_segments(
            "/world/grid",
            points,
            colours,
            thickness=1.0,
            thickness_units="screen",
            position=(0.0, 0.0, -0.12),
        )
        h["/world/axes"] = scene.add_frame(
            "/world/axes",
            axes_length=0.25,
            axes_radius=0.006,
            origin_radius=0.001,
            position=(0.0, 0.0, -0.02),
        )
        self._label("/world/axes/x", "x", position=(0.27, -0.02, 0.0), anchor="center-left")
        self._label("/world/axes/y", "y", position=(-0.02, 0.27, 0.0), anchor="bottom-center")
        self._mesh(
            "/world/base", meshes.base_mesh(), _BASE_COLOUR, position=(0.0, 0.0, meshes.BASE_Z)
        )
        self._mesh("/arm/joint1", meshes.joint_mesh(0.042, 0.08), _JOINT_COLOUR)
        h[LINK1] = scene.add_frame(LINK1, show_axes=False)
        h[LINK2] = scene.add_frame(LINK2, show_axes=False)
        self._mesh(f"{LINK1}/joint2", meshes.joint_mesh(0.036, 0.1), _JOINT_COLOUR)
        com = meshes.centroid_mesh()
        for i, frame in ((1, LINK1), (2, LINK2)):
            self._mesh(f"{frame}/com{i}", com, _COM_COLOUR)
            self._label(
                f"{frame}/com{i}/label",
                f"C{i}",
                position=(0.0, 0.075, 0.03),
                anchor="center-center",
            )
        zero_arc = _arc_points(0.1, 0.0, 0.0)
        for i, name in ((1, "/angles/theta1"), (2, f"{LINK1}/theta2")):
            h[name] = scene.add_line_segments(
                name,
                zero_arc,
                _ANGLE_COLOURS[i - 1],
                thickness=2.5,
                thickness_units="screen",
                position=(0.0, 0.0, _ARC_Z),
            )
            self._label(f"{name}/label", f"θ{i}", anchor="center-center")
        # Dashed continuation of link 1 beyond joint 2: theta2 is measured from it.
        dashes = np.array(
            [[[0.02 + 0.05 * k, 0.0, 0.0], [0.045 + 0.05 * k, 0.0, 0.0]] for k in range(6)],
            dtype=np.float32,
        )
        h[f"{LINK1}/theta2_ref"] = scene.add_line_segments(
            f"{LINK1}/theta2_ref",
            dashes,
            (110, 110, 118),
            thickness=1.5,
            thickness_units="screen",
        )
        h["/world/gravity"] = scene.add_arrows(
            "/world/gravity",
            np.array([[[0.0, 0.0, 0.0], [0.0, -0.3, 0.0]]], dtype=np.float32),
            _GRAVITY_COLOUR,
            shaft_radius=0.008,
            head_radius=0.025,
            head_length=0.06,
            position=_GRAVITY_AT,
        )
        self._label(
            "/world/gravity_label",
            "g",
            position=(_GRAVITY_AT[0] + 0.04, _GRAVITY_AT[1] - 0.12, 0.0),
            anchor="center-left",
        )

    def _build_links(self, l1: float, l2: float) -> None:
        old = self._lengths or (None, None)
        for i, length, frame in ((1, l1, LINK1), (2, l2, LINK2)):
            if old[i - 1] == length:
                continue
            name = f"{frame}/body"
            self._mesh(
                name,
                meshes.link_mesh(length),
                _LINK_COLOURS[i - 1],
                position=(0.0, 0.0, meshes.LINK_Z[i - 1]),
            )
        self._lengths = (l1, l2)

    # ------------------------------------------------------------------ updating

    def _set(self, name: str, attr: str, value: Any, key: Any = None) -> None:
        """Set ``handle.attr = value`` unless the same value (or ``key``) was set last time.

        viser compares poses with numpy on every assignment; a plain tuple compare
        here skips the unchanged ones cheaply.
        """
        marker = value if key is None else key
        slot = (name, attr)
        if self._last.get(slot, _UNSET) == marker:
            return
        setattr(self._handles[name], attr, value)
        self._last[slot] = marker

    def update(self, state: ArmState, derived: Derived, previous: ArmState | None) -> None:
        """Pose the two link frames, the centroids and the angle arcs for ``state``."""
        p = state.params
        if self._lengths != (p.l1, p.l2):
            self._build_links(p.l1, p.l2)
        if previous is None:
            self._last.clear()
        q1, q2 = state.q
        put = self._set

        # The chain: link 1 turns by θ1 about joint 1; link 2 sits at (l1, 0) in
        # link 1's frame and turns by θ2 about joint 2 (θ2 is relative, eqs. 9a-9d).
        put(LINK1, "wxyz", wxyz_about_z(q1))
        put(LINK2, "position", (p.l1, 0.0, 0.0))
        put(LINK2, "wxyz", wxyz_about_z(q2))
        put(f"{LINK1}/joint2", "position", (p.l1, 0.0, 0.018))
        for i, frame, lc, q in ((1, LINK1, p.lc1, q1), (2, LINK2, p.lc2, q2)):
            z_front = meshes.LINK_Z[i - 1] + meshes.LINK_THICKNESS / 2.0
            put(f"{frame}/com{i}", "position", (lc, 0.0, z_front))
            # The label goes on the side of the link away from its angle arc.
            side = 1.0 if q >= 0.0 else -1.0
            put(f"{frame}/com{i}/label", "position", (0.0, side * 0.075, 0.03))

        # Angle arcs: θ1 from the x axis at joint 1, θ2 from link 1 at joint 2.
        r1 = min(0.3, max(0.1, 0.35 * p.l1))
        r2 = min(0.25, max(0.08, 0.3 * min(p.l1, p.l2)))
        for name, radius, q in (("/angles/theta1", r1, q1), (f"{LINK1}/theta2", r2, q2)):
            if self._last.get((name, "points"), _UNSET) != (radius, q):
                put(name, "points", _arc_points(radius, 0.0, q), key=(radius, q))
            label_r, mid = radius + 0.07, q / 2.0
            put(
                f"{name}/label", "position", (label_r * math.cos(mid), label_r * math.sin(mid), 0.0)
            )
            put(f"{name}/label", "text", f"θ{name[-1]} = {math.degrees(q):.0f}°")
        put(f"{LINK1}/theta2", "position", (p.l1, 0.0, _ARC_Z))
        put(f"{LINK1}/theta2_ref", "position", (p.l1, 0.0, _ARC_Z))
        put(f"{LINK1}/theta2_ref", "scale", max(0.6, min(1.2, 4.0 * r2)))

        if previous is None or previous.params.g != p.g:
            self._handles["/world/gravity"].visible = p.g > 0.0
            self._handles["/world/gravity_label"].text = (
                f"g = {p.g:.2f} m/s²" if p.g > 0.0 else "g = 0 (no gravity)"
            )

        # The exploded free-body view (app.views.fbd) draws link 2 apart from joint 2;
        # the assembled link 2 and its angle would sit on top of it, so hide them.
        exploded = state.view.mode == "fbd" and bool(state.view.option("fbd.exploded", False))
        for name in (LINK2, f"{LINK1}/theta2", f"{LINK1}/theta2_ref"):
            put(name, "visible", not exploded)
