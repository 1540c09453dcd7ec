"""The 3D scene of one browser: the arm to scale, the world frame, gravity and the angles.

World frame W: x right, y up, z out of the screen; the camera looks from +z. Nodes
are created once under stable paths and then only moved:

    /world/grid  /world/axes  /world/axes/x  /world/axes/y  /world/base
    /world/gravity  /world/gravity_label
    /arm/link1  /arm/link2  /arm/joint1  /arm/joint2  /arm/com1  /arm/com2
    /arm/com1/label  /arm/com2/label
    /angles/theta1  /angles/theta1/label  /angles/theta2  /angles/theta2/label
    /angles/theta2_ref

A link's mesh is re-created only when its length changes ("changing l1 redraws
link 1"); everything else is a position, orientation, text or visibility update.
Positions come from ``Derived.links`` (the physics core), never recomputed here.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from app.state import ArmState, Derived
from app.views import meshes

if TYPE_CHECKING:
    import viser

__all__ = ["ARC_SEGMENTS", "ArmSceneView", "wxyz_about_z"]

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
    """Draws the arm of one browser; create once per session, then ``update`` per change."""

    def __init__(self, scene: viser.SceneApi, state: ArmState) -> None:
        self._scene = scene
        self._lengths: tuple[float, float] | None = None
        self._handles: dict[str, Any] = {}
        self._last: dict[tuple[str, str], Any] = {}
        scene.set_up_direction("+y")
        scene.configure_default_lights(cast_shadow=False)
        self._build_static(state)
        self._build_links(state.params.l1, state.params.l2)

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

    def _build_static(self, state: ArmState) -> None:
        scene = self._scene
        h = self._handles
        h["/world/grid"] = scene.add_grid(
            "/world/grid",
            width=6.0,
            height=6.0,
            plane="xy",
            cell_size=0.1,
            section_size=0.5,
            cell_color=(234, 234, 238),
            section_color=(204, 204, 210),
            shadow_opacity=0.0,
            position=(0.0, 0.0, -0.12),
        )
        h["/world/axes"] = scene.add_frame(
            "/world/axes",
            axes_length=0.25,
            axes_radius=0.006,
            origin_radius=0.001,
            position=(0.0, 0.0, -0.02),
        )
        h["/world/axes/x"] = scene.add_label(
            "/world/axes/x", "x", position=(0.27, -0.02, 0.0), anchor="center-left"
        )
        h["/world/axes/y"] = scene.add_label(
            "/world/axes/y", "y", position=(-0.02, 0.27, 0.0), anchor="bottom-center"
        )
        self._mesh(
            "/world/base", meshes.base_mesh(), _BASE_COLOUR, position=(0.0, 0.0, meshes.BASE_Z)
        )
        self._mesh(
            "/arm/joint1",
            meshes.joint_mesh(0.042, 0.08),
            _JOINT_COLOUR,
            position=(0.0, 0.0, 0.0),
        )
        self._mesh(
            "/arm/joint2",
            meshes.joint_mesh(0.036, 0.1),
            _JOINT_COLOUR,
            position=(0.0, 0.0, 0.018),
        )
        com = meshes.centroid_mesh()
        for i in (1, 2):
            self._mesh(f"/arm/com{i}", com, _COM_COLOUR)
            h[f"/arm/com{i}/label"] = scene.add_label(
                f"/arm/com{i}/label",
                f"C{i}",
                position=(0.0, 0.075, 0.03),
                anchor="center-center",
            )
        zero_arc = _arc_points(0.1, 0.0, 0.0)
        for i in (1, 2):
            h[f"/angles/theta{i}"] = scene.add_line_segments(
                f"/angles/theta{i}",
                zero_arc,
                _ANGLE_COLOURS[i - 1],
                thickness=2.5,
                thickness_units="screen",
                position=(0.0, 0.0, _ARC_Z),
            )
            h[f"/angles/theta{i}/label"] = scene.add_label(
                f"/angles/theta{i}/label",
                f"θ{i}",
                position=(0.0, 0.0, 0.0),
                anchor="center-center",
            )
        # Dashed continuation of link 1 beyond joint 2: theta2 is measured from it.
        dashes = np.array(
            [[[0.02 + 0.05 * k, 0.0, 0.0], [0.045 + 0.05 * k, 0.0, 0.0]] for k in range(6)],
            dtype=np.float32,
        )
        h["/angles/theta2_ref"] = scene.add_line_segments(
            "/angles/theta2_ref",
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
        h["/world/gravity_label"] = scene.add_label(
            "/world/gravity_label",
            "g",
            position=(_GRAVITY_AT[0] + 0.04, _GRAVITY_AT[1] - 0.12, 0.0),
            anchor="center-left",
        )

    def _build_links(self, l1: float, l2: float) -> None:
        old = self._lengths or (None, None)
        for i, length in ((1, l1), (2, l2)):
            if old[i - 1] == length:
                continue
            handle = self._handles.get(f"/arm/link{i}")
            pose = (
                {"position": handle.position, "wxyz": handle.wxyz}
                if handle is not None
                else {"position": (0.0, 0.0, meshes.LINK_Z[i - 1])}
            )
            self._mesh(f"/arm/link{i}", meshes.link_mesh(length), _LINK_COLOURS[i - 1], **pose)
            for key in [k for k in self._last if k[0] == f"/arm/link{i}"]:
                del self._last[key]  # a new node: nothing was set on it yet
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
        """Move every node to match ``derived``; re-create a link only if its length changed."""
        p = state.params
        h = self._handles
        if self._lengths != (p.l1, p.l2):
            self._build_links(p.l1, p.l2)
        if previous is None:
            self._last.clear()
        link1, link2 = derived.links
        phi1, phi2 = derived.phi
        q1, q2 = state.q
        j2x, j2y = float(link2.p_joint[0]), float(link2.p_joint[1])
        put = self._set

        put("/arm/link1", "wxyz", wxyz_about_z(phi1))
        put("/arm/link2", "position", (j2x, j2y, meshes.LINK_Z[1]))
        put("/arm/link2", "wxyz", wxyz_about_z(phi2))
        put("/arm/joint2", "position", (j2x, j2y, 0.018))
        for i, link, phi, q in ((1, link1, phi1, q1), (2, link2, phi2, q2)):
            c = link.p_com
            z_front = meshes.LINK_Z[i - 1] + meshes.LINK_THICKNESS / 2.0
            put(f"/arm/com{i}", "position", (float(c[0]), float(c[1]), z_front))
            # The label goes on the side of the link away from its angle arc.
            side = 1.0 if q >= 0.0 else -1.0
            put(
                f"/arm/com{i}/label",
                "position",
                (-side * 0.075 * math.sin(phi), side * 0.075 * math.cos(phi), 0.03),
            )

        # Angle arcs: theta1 from the x axis at joint 1, theta2 from link 1 at joint 2.
        r1 = min(0.3, max(0.1, 0.35 * p.l1))
        r2 = min(0.25, max(0.08, 0.3 * min(p.l1, p.l2)))
        if self._last.get(("/angles/theta1", "points"), _UNSET) != (r1, q1):
            put("/angles/theta1", "points", _arc_points(r1, 0.0, q1), key=(r1, q1))
        if self._last.get(("/angles/theta2", "points"), _UNSET) != (r2, phi1, q2):
            put("/angles/theta2", "points", _arc_points(r2, phi1, q2), key=(r2, phi1, q2))
        put("/angles/theta2", "position", (j2x, j2y, _ARC_Z))
        label_r1, label_r2 = r1 + 0.07, r2 + 0.07
        mid1, mid2 = q1 / 2.0, phi1 + q2 / 2.0
        put(
            "/angles/theta1/label",
            "position",
            (label_r1 * math.cos(mid1), label_r1 * math.sin(mid1), 0.0),
        )
        put(
            "/angles/theta2/label",
            "position",
            (label_r2 * math.cos(mid2), label_r2 * math.sin(mid2), 0.0),
        )
        put("/angles/theta1/label", "text", f"θ1 = {math.degrees(q1):.0f}°")
        put("/angles/theta2/label", "text", f"θ2 = {math.degrees(q2):.0f}°")
        put("/angles/theta2_ref", "position", (j2x, j2y, _ARC_Z))
        put("/angles/theta2_ref", "wxyz", wxyz_about_z(phi1))
        put("/angles/theta2_ref", "scale", max(0.6, min(1.2, 4.0 * r2)))

        if previous is None or previous.params.g != p.g:
            h["/world/gravity"].visible = p.g > 0.0
            label = h["/world/gravity_label"]
            label.text = f"g = {p.g:.2f} m/s²" if p.g > 0.0 else "g = 0 (no gravity)"

        # The exploded free-body view (app.views.fbd) draws link 2 apart from joint 2;
        # the assembled link 2 and its angle would sit on top of it, so hide them.
        exploded = state.view.mode == "fbd" and bool(state.view.option("fbd.exploded", False))
        for name in ("/arm/link2", "/arm/com2", "/angles/theta2", "/angles/theta2_ref"):
            h[name].visible = not exploded
