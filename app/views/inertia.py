"""Example 1's box in 3D: the box, its corner frame and its principal axes (mode ``inertia_box``).

The box (mass m, sides w along x, l along y, h along z) comes from the state's view
option ``inertia.box`` = (m, w, l, h), which the lessons set. Its tensor about the
corner is computed by trimesh from a box mesh (``app.physics.inertia``), and its
eigenvectors are drawn from the corner as arrows e1, e2, e3 (smallest principal
moment first). Nodes, created once:

    /inertia                 frame at the box's corner (shown only in this mode)
    /inertia/box             the box, translucent, corner at the frame's origin
    /inertia/axes            the corner frame's x, y, z axes (grey)
    /inertia/axes/{x,y,z}    their labels
    /inertia/principal       three arrows along the principal axes e1, e2, e3
    /inertia/principal/e{k}  their labels

The box sits away from the arm; entering the mode turns the camera to an oblique
view of it, leaving the mode puts the camera back where the app starts it.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from app.physics.inertia import box_inertia_from_mesh, principal_axes
from app.state import ArmState, Derived
from app.viser_compat.colour import line_rgbs

if TYPE_CHECKING:
    import viser

__all__ = [
    "BOX_OPTION",
    "CORNER_W",
    "INERTIA_MODE",
    "PRINCIPAL_COLOURS",
    "InertiaBoxView",
    "principal_arrows",
]

INERTIA_MODE = "inertia_box"
BOX_OPTION = "inertia.box"
"""View option key: (m, w, l, h) in kg and m."""
CORNER_W = (3.0, -0.4, 0.0)
"""Where the box's corner sits in the world frame (m): clear of the arm."""
PRINCIPAL_COLOURS = ((0, 114, 178), (213, 94, 0), (0, 158, 115))  # Okabe-Ito, colour-blind safe
_AXIS_COLOUR = (110, 110, 118)
_BOX_COLOUR = (204, 121, 167)
_ARROW_REACH = 1.3  # principal-axis arrows, in units of the box's longest side


def principal_arrows(tensor: np.ndarray, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Principal moments (ascending) and arrow vectors (3, 3), one row per axis.

    Each arrow is a unit eigenvector of ``tensor`` times ``length``, turned to point
    into the box's octant (its components sum to a positive number); row k belongs
    to the k-th smallest moment.
    """
    moments, axes = principal_axes(tensor)
    vectors = axes.T.copy()
    for k in range(3):
        if vectors[k].sum() < 0.0:
            vectors[k] = -vectors[k]
    return moments, vectors * length


class InertiaBoxView:
    """Draws the box and its principal axes while the state's mode is ``inertia_box``."""

    def __init__(self, scene: viser.SceneApi, camera: Any = None) -> None:
        self._scene = scene
        self._camera = camera
        self._box: tuple[float, float, float, float] | None = None
        self._shown = False
        self.frame = scene.add_frame("/inertia", show_axes=False, position=CORNER_W, visible=False)
        self.box = scene.add_box(
            "/inertia/box",
            color=_BOX_COLOUR,
            dimensions=(1.0, 1.0, 1.0),
            opacity=0.35,
            cast_shadow=False,
            receive_shadow=False,
            side="double",
        )
        zero = np.zeros((3, 2, 3), dtype=np.float32)
        self.axes = scene.add_arrows(
            "/inertia/axes",
            points=zero,
            colors=line_rgbs(np.array([_AXIS_COLOUR] * 3)),  # app.viser_compat.colour
            shaft_radius=0.006,
            head_radius=0.018,
            head_length=0.05,
        )
        self.axis_labels = [
            scene.add_label(f"/inertia/axes/{name}", name, font_screen_scale=0.9)
            for name in ("x", "y", "z")
        ]
        self.principal = scene.add_arrows(
            "/inertia/principal",
            points=zero,
            colors=line_rgbs(np.array(PRINCIPAL_COLOURS)),
            shaft_radius=0.012,
            head_radius=0.032,
            head_length=0.08,
        )
        self.principal_labels = [
            scene.add_label(f"/inertia/principal/e{k + 1}", f"e{k + 1}", font_screen_scale=1.1)
            for k in range(3)
        ]
        self.moments: np.ndarray | None = None
        self.arrows: np.ndarray | None = None

    def _draw_box(self, box: tuple[float, float, float, float]) -> None:
        m, w, l, h = box  # noqa: E741
        self.box.dimensions = (w, l, h)
        self.box.position = (w / 2, l / 2, h / 2)
        reach = 1.25 * max(w, l, h)
        ends = np.array([[reach, 0, 0], [0, reach, 0], [0, 0, reach]], dtype=np.float32)
        pts = np.zeros((3, 2, 3), dtype=np.float32)
        pts[:, 1] = ends
        self.axes.points = pts
        for label, end in zip(self.axis_labels, ends, strict=True):
            label.position = tuple(1.08 * end)
        moments, arrows = principal_arrows(
            box_inertia_from_mesh(m, w, l, h), _ARROW_REACH * max(w, l, h)
        )
        ppts = np.zeros((3, 2, 3), dtype=np.float32)
        ppts[:, 1] = arrows
        self.principal.points = ppts
        for label, arrow in zip(self.principal_labels, arrows, strict=True):
            label.position = tuple(arrow * 1.12)
        self.moments, self.arrows = moments, arrows

    def _aim_camera(self, box: tuple[float, float, float, float]) -> None:
        if self._camera is None:
            return
        _m, w, l, h = box  # noqa: E741
        centre = np.array(CORNER_W) + np.array([w, l, h]) * 0.45
        distance = 5.5 * max(w, l, h, 0.25) + 0.8
        direction = np.array([0.6, 0.45, 1.0])
        direction /= math.sqrt(float(direction @ direction))
        self._move_camera(tuple(centre + distance * direction), tuple(centre))

    def _restore_camera(self) -> None:
        from app.server import CAMERA_LOOK_AT, CAMERA_POSITION

        self._move_camera(CAMERA_POSITION, CAMERA_LOOK_AT)

    def _move_camera(self, position: Any, look_at: Any) -> None:
        # viser: set the position first, then look_at, to look at a fixed point.
        if self._camera is None:
            return
        try:
            self._camera.position = position
            self._camera.look_at = look_at
            self._camera.up_direction = (0.0, 1.0, 0.0)
        except (AssertionError, ValueError):
            # The browser has not reported its camera yet; the view is still correct.
            pass

    def update(self, state: ArmState, derived: Derived, previous: ArmState | None) -> None:
        """Show the box in ``inertia_box`` mode (and draw it again if its size changed)."""
        box = state.view.option(BOX_OPTION)
        show = state.view.mode == INERTIA_MODE and box is not None
        changed = show and box != self._box
        if changed:
            self._draw_box(box)
            self._box = box
        if show != self._shown:
            self.frame.visible = show
            if not show:
                self._restore_camera()
            self._shown = show
        if show and (changed or previous is None or previous.view.mode != INERTIA_MODE):
            self._aim_camera(box)
