"""The robot room's 3D view: the robot's meshes, a skeleton, joint axes and free-body vectors.

- Meshes come from the URDF's visuals through viser's own URDF support
  (``viser.extras.ViserUrdf``), one yourdfpy model per file shared by every browser
  (its configuration is set under a lock, since ViserUrdf poses from it).
- The skeleton joins the joints' origins to the tip; the centroids are dots.
- "joint axes" draws each joint's axis b_i through its origin (τ_i = b_iᵀN_{i−1,i},
  lecture eq. 6, is the moment's component along it).
- "free-body vectors" draws, for every link (lecture eqs. 1 and 3): the force and moment
  from the link before at joint i, the weight m_i g and −m_i v̇_ci at the centroid, and
  the gyroscopic moment −ω_i × (I_i ω_i), the part the planar arm does not have.
  Forces share one scale and moments another, both stated in the Free body tab.

Each kind of line is one line-segments node whose points are replaced on a change,
so a redraw costs a few messages whatever n is.
"""

from __future__ import annotations

import logging
import threading
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from app.features.robot.model import RobotDerived, RobotState
from app.views.palette import FBD_COLOURS, TERM_COLOURS, hex_rgb

if TYPE_CHECKING:
    import viser

__all__ = ["ARROW_KINDS", "RobotScene", "arrow_scales"]

log = logging.getLogger(__name__)

AXIS_COLOUR = "#222222"
GYRO_COLOUR = "#8C510A"  # brown: no term and no other arrow uses it
SKELETON_COLOUR = "#4D4D4D"
MESH_RGBA = (0.72, 0.75, 0.82, 0.4)

ARROW_KINDS: dict[str, tuple[str, str]] = {
    # kind: (colour, caption)
    "f_in": (FBD_COLOURS["f_in"], "f_{i−1,i}: force from the link before, at joint i"),
    "n_in": ("#1B5E9A", "N_{i−1,i}: moment from the link before, at joint i"),
    "weight": (TERM_COLOURS["gravity"], "m_i g: the weight, at C_i"),
    "inertial_force": (FBD_COLOURS["inertial_force"], "−m_i v̇_ci: D'Alembert force, at C_i"),
    "gyroscopic_torque": (GYRO_COLOUR, "−ω_i × (I_i ω_i): gyroscopic moment, at C_i"),
}
_THICK: dict[str, Any] = {"thickness": 3.0, "thickness_units": "screen"}
_THIN: dict[str, Any] = {"thickness": 2.0, "thickness_units": "screen"}
FORCE_KINDS = ("f_in", "weight", "inertial_force")
MOMENT_KINDS = ("n_in", "gyroscopic_torque")


@cache
def _urdf_model(path: str) -> tuple[Any, threading.Lock]:
    import yourdfpy

    model = yourdfpy.URDF.load(path, load_meshes=True, build_scene_graph=True)
    return model, threading.Lock()


def reach(derived: RobotDerived) -> float:
    """How far the arm reaches from the world origin (m), at least 0.2 m."""
    points = derived.joint_points()
    return max(0.2, float(np.linalg.norm(points, axis=1).max()))


def arrow_scales(derived: RobotDerived, length_m: float) -> tuple[float, float]:
    """Metres per newton and per newton-metre: the largest force (and moment) drawn is
    ``length_m`` long."""
    links = derived.links
    forces = [float(np.linalg.norm(getattr(w, k))) for w in links for k in FORCE_KINDS]
    moments = [float(np.linalg.norm(getattr(w, k))) for w in links for k in MOMENT_KINDS]
    return length_m / max(max(forces), 1e-9), length_m / max(max(moments), 1e-9)


def _arrow(start: np.ndarray, vector: np.ndarray, head: float) -> list[np.ndarray]:
    """A shaft and two head strokes, as (3, 2, 3) segments (none for a zero vector)."""
    end = start + vector
    length = float(np.linalg.norm(vector))
    if length < 1e-9:
        return []
    u = vector / length
    side = np.cross(u, [0.0, 0.0, 1.0])
    if np.linalg.norm(side) < 1e-6:
        side = np.cross(u, [1.0, 0.0, 0.0])
    side /= np.linalg.norm(side)
    h = min(head, 0.35 * length)
    back = end - h * u
    return [
        np.array([start, end]),
        np.array([end, back + 0.5 * h * side]),
        np.array([end, back - 0.5 * h * side]),
    ]


def _rgb(colour: str) -> tuple[float, float, float]:
    r, g, b = hex_rgb(colour)
    return (r / 255.0, g / 255.0, b / 255.0)


class RobotScene:
    """Draws one browser's robot; ``update`` only reads (state, derived)."""

    def __init__(
        self, client: viser.ClientHandle, state: RobotState, urdf_path: Path | None
    ) -> None:
        self._client = client
        self._scene = client.scene
        self._arm = state.arm
        self._urdf: Any = None
        self._urdf_lock: threading.Lock | None = None
        self._urdf_order: list[int] = []
        derived0 = None
        if urdf_path is not None:
            self._add_meshes(urdf_path)
        from app.features.robot.model import recompute_robot

        derived0 = recompute_robot(state)
        self.reach_m = reach(derived0)
        width = 0.012 * self.reach_m
        self._dot = max(0.008, width)
        n = self._arm.n
        zero = np.zeros((1, 2, 3))
        scene = self._scene
        self.skeleton = scene.add_line_segments(
            "/robot_lines/skeleton",
            zero,
            _rgb(SKELETON_COLOUR),
            thickness=3.0,
            thickness_units="screen",
        )
        self.axes = scene.add_line_segments("/robot_lines/axes", zero, _rgb(AXIS_COLOUR), **_THIN)
        self.arrows = {
            kind: scene.add_line_segments(
                f"/robot_lines/fbd/{kind}",
                zero,
                _rgb(colour),
                thickness=3.0,
                thickness_units="screen",
            )
            for kind, (colour, _caption) in ARROW_KINDS.items()
        }
        self.centroids = scene.add_point_cloud(
            "/robot_lines/centroids",
            np.zeros((n, 3)),
            np.tile(np.array(hex_rgb(SKELETON_COLOUR), dtype=np.uint8), (n, 1)),
            point_size=2.5 * self._dot,
            point_shape="circle",
        )
        self.force_scale = 0.0
        self.moment_scale = 0.0

    def _add_meshes(self, path: Path) -> None:
        try:
            from viser.extras import ViserUrdf

            model, lock = _urdf_model(str(path))
            with lock:
                # see-through, so that the free-body vectors inside the links show
                self._urdf = ViserUrdf(
                    self._client, model, root_node_name="/robot", mesh_color_override=MESH_RGBA
                )
            names = list(self._urdf.get_actuated_joint_names())
            self._urdf_order = [self._arm.joint_names.index(name) for name in names]
            self._urdf_lock = lock
        except Exception as exc:  # the skeleton is drawn anyway
            log.warning("the meshes of %s could not be shown: %s", path, exc)
            self._urdf = None

    def camera(
        self, derived: RobotDerived
    ) -> tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]:
        """(position, look_at, up) that frames the arm: in front of the plane for a
        planar arm (gravity along −y), from the front-right and above for a spatial one."""
        r = self.reach_m
        if self.planar:
            return ((0.2 * r, 0.1 * r, 3.4 * r), (0.2 * r, 0.1 * r, 0.0), (0.0, 1.0, 0.0))
        return ((2.0 * r, -2.4 * r, 1.6 * r), (0.1 * r, 0.0, 0.3 * r), (0.0, 0.0, 1.0))

    @property
    def planar(self) -> bool:
        """True for an arm drawn in the x-y plane with y up (gravity along −y)."""
        g = self._arm.gravity
        return bool(abs(g[1]) > abs(g[2]))

    def update(self, state: RobotState, derived: RobotDerived) -> None:
        """Pose the meshes and redraw the lines for ``state``."""
        if self._urdf is not None and self._urdf_lock is not None:
            q = np.array([state.q[i] for i in self._urdf_order])
            with self._urdf_lock:
                self._urdf.update_cfg(q)
        points = derived.joint_points()
        self.skeleton.points = np.stack([points[:-1], points[1:]], axis=1).astype(np.float32)
        self.centroids.points = np.asarray(derived.kin.c[:, :, 0].T, dtype=np.float32)
        if state.axes:
            b = derived.kin.b[:, :, 0].T
            p = points[:-1]
            half = 0.18 * self.reach_m
            self.axes.points = np.stack([p - half * b, p + half * b], axis=1).astype(np.float32)
        self.axes.visible = state.axes
        self._draw_arrows(state, derived)

    def _draw_arrows(self, state: RobotState, derived: RobotDerived) -> None:
        for handle in self.arrows.values():
            handle.visible = state.fbd
        if not state.fbd:
            return
        per_n, per_nm = arrow_scales(derived, 0.3 * self.reach_m)
        self.force_scale, self.moment_scale = per_n, per_nm
        head = 0.04 * self.reach_m
        for kind, handle in self.arrows.items():
            scale = per_n if kind in FORCE_KINDS else per_nm
            segments: list[np.ndarray] = []
            for w in derived.links:
                at = w.p_joint if kind in ("f_in", "n_in") else w.p_com
                segments += _arrow(np.asarray(at), scale * np.asarray(getattr(w, kind)), head)
            drawn = np.array(segments) if segments else np.zeros((1, 2, 3))
            handle.points = drawn.astype(np.float32)
