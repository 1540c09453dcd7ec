"""The robot room's 3D view: the robot's meshes, a skeleton, joint axes and free-body vectors.

- Meshes come from the URDF's visuals (parsed with yourdfpy, loaded with trimesh once
  per file and shared by every browser). Each URDF link is a frame node nested in
  its parent's, as the file's tree is, with its visuals under it; a change moves only
  the frames of the joints whose q changed (two setters each). Visuals whose mesh
  file cannot be found (a ``package://`` path, say) are skipped: the skeleton shows
  the arm anyway.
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
import math
import re
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from app.features.robot.model import RobotDerived, RobotState
from app.views.palette import FBD_COLOURS, GHOST_COLOUR, TERM_COLOURS, hex_rgb
from app.viser_compat.colour import line_rgb
from app.viser_compat.wire import set_points, set_pose, set_visible

if TYPE_CHECKING:
    import viser

__all__ = ["ARROW_KINDS", "RobotScene", "arrow_scales"]

log = logging.getLogger(__name__)

AXIS_COLOUR = "#222222"
GYRO_COLOUR = "#8C510A"  # brown: no term and no other arrow uses it
SKELETON_COLOUR = "#4D4D4D"
# faint, so that the free-body arrows inside a link keep their colours through it
MESH_RGBA = (0.72, 0.75, 0.82, 0.22)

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


@dataclass(frozen=True)
class _Joint:
    """One URDF joint as the scene poses it: T_parent_child = origin · motion(q)."""

    name: str
    parent: str
    child: str
    kind: str  # revolute, continuous, prismatic or fixed
    origin: np.ndarray  # 4x4
    axis: np.ndarray  # unit, in the joint frame


@dataclass(frozen=True)
class _Model:
    """A URDF file's tree and meshes: (link -> (vertices, faces, rgba)) per visual."""

    root: str
    joints: tuple[_Joint, ...]
    meshes: dict[str, list[tuple[np.ndarray, np.ndarray, tuple[float, float, float, float]]]]


@cache
def _urdf_model(path: str) -> _Model:
    import trimesh
    import yourdfpy

    urdf = yourdfpy.URDF.load(path, load_meshes=False, build_scene_graph=False)
    robot = urdf.robot
    children = {j.child for j in robot.joints}
    root = next(link.name for link in robot.links if link.name not in children)
    joints = tuple(
        _Joint(
            j.name,
            j.parent,
            j.child,
            j.type,
            np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float),
            np.asarray(j.axis if j.axis is not None else (1.0, 0.0, 0.0), dtype=float)
            / max(float(np.linalg.norm(j.axis if j.axis is not None else (1.0, 0, 0))), 1e-12),
        )
        for j in robot.joints
    )
    folder = Path(path).parent
    meshes: dict[str, list[tuple[np.ndarray, np.ndarray, tuple[float, float, float, float]]]] = {}
    for link in robot.links:
        for visual in link.visuals:
            geometry = visual.geometry
            if geometry is None or geometry.mesh is None:
                continue
            file = folder / geometry.mesh.filename
            if not file.is_file():
                log.info("%s: visual mesh %s not found; skipped", path, geometry.mesh.filename)
                continue
            mesh: Any = trimesh.load(file, force="mesh")
            if geometry.mesh.scale is not None:
                mesh.apply_scale(geometry.mesh.scale)
            if visual.origin is not None:
                mesh.apply_transform(np.asarray(visual.origin, dtype=float))
            meshes.setdefault(link.name, []).append(
                (np.asarray(mesh.vertices, dtype=np.float32), np.asarray(mesh.faces), MESH_RGBA)
            )
    return _Model(root, joints, meshes)


def _motion(joint: _Joint, q: float) -> np.ndarray:
    """origin · (rotation about the axis by q, or translation along it by q)."""
    T = np.eye(4)
    if joint.kind in ("revolute", "continuous"):
        x, y, z = joint.axis
        c, s_, v = math.cos(q), math.sin(q), 1.0 - math.cos(q)
        T[:3, :3] = (
            (c + x * x * v, x * y * v - z * s_, x * z * v + y * s_),
            (y * x * v + z * s_, c + y * y * v, y * z * v - x * s_),
            (z * x * v - y * s_, z * y * v + x * s_, c + z * z * v),
        )
    elif joint.kind == "prismatic":
        T[:3, 3] = q * joint.axis
    return joint.origin @ T


def _wxyz(R: np.ndarray) -> tuple[float, float, float, float]:
    """A rotation matrix as a unit quaternion (w, x, y, z), by Shepperd's method."""
    m = R.tolist()
    trace = m[0][0] + m[1][1] + m[2][2]
    if trace > 0.0:
        k = 0.5 / math.sqrt(trace + 1.0)
        return (0.25 / k, (m[2][1] - m[1][2]) * k, (m[0][2] - m[2][0]) * k, (m[1][0] - m[0][1]) * k)
    if m[0][0] > m[1][1] and m[0][0] > m[2][2]:
        k = 2.0 * math.sqrt(1.0 + m[0][0] - m[1][1] - m[2][2])
        return ((m[2][1] - m[1][2]) / k, 0.25 * k, (m[0][1] + m[1][0]) / k, (m[0][2] + m[2][0]) / k)
    if m[1][1] > m[2][2]:
        k = 2.0 * math.sqrt(1.0 + m[1][1] - m[0][0] - m[2][2])
        return ((m[0][2] - m[2][0]) / k, (m[0][1] + m[1][0]) / k, 0.25 * k, (m[1][2] + m[2][1]) / k)
    k = 2.0 * math.sqrt(1.0 + m[2][2] - m[0][0] - m[1][1])
    return ((m[1][0] - m[0][1]) / k, (m[0][2] + m[2][0]) / k, (m[1][2] + m[2][1]) / k, 0.25 * k)


def reach(derived: RobotDerived) -> float:
    """How far the arm reaches from the world origin (m), at least 0.2 m."""
    points = derived.joint_points()
    return max(0.2, float(np.linalg.norm(points, axis=1).max()))


def vectors(derived: RobotDerived) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """(starts, vectors), each (n, 3), of every kind of free-body arrow."""
    links = derived.links
    joints = np.array([w.p_joint for w in links])
    centroids = np.array([w.p_com for w in links])
    return {
        kind: (joints if kind in ("f_in", "n_in") else centroids,
               np.array([getattr(w, kind) for w in links]))
        for kind in ARROW_KINDS
    }  # fmt: skip


def arrow_scales(
    drawn: dict[str, tuple[np.ndarray, np.ndarray]], length_m: float
) -> tuple[float, float]:
    """Metres per newton and per newton-metre: the largest force (and moment) drawn is
    ``length_m`` long."""

    def largest(kinds: tuple[str, ...]) -> float:
        return max(float(np.sqrt((drawn[k][1] ** 2).sum(axis=1)).max()) for k in kinds)

    return length_m / max(largest(FORCE_KINDS), 1e-9), length_m / max(largest(MOMENT_KINDS), 1e-9)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross products of (K, 3) arrays (numpy's cross is slow on small ones)."""
    return np.stack(
        (
            a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
            a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
            a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0],
        ),
        axis=1,
    )


def arrows(starts: np.ndarray, vectors: np.ndarray, head: float) -> np.ndarray:
    """Shaft and two head strokes of every arrow, (3K, 2, 3): all shafts, then the
    left strokes, then the right ones. A zero vector gives three zero-length segments
    (so the count, and the colours, never change)."""
    return _arrow_segments(starts, vectors, head).reshape(-1, 2, 3)


def _arrow_segments(starts: np.ndarray, vectors: np.ndarray, head: float) -> np.ndarray:
    """(3, K, 2, 3) float32: the shafts, the left and the right strokes of ``arrows``.

    The strokes lie in the plane of the shaft and the side u x z (for an arrow along
    z, u x x); written per component, because numpy's general calls cost more than the
    arithmetic on a few dozen rows."""
    x, y, z = vectors[:, 0], vectors[:, 1], vectors[:, 2]
    length = np.sqrt(x * x + y * y + z * z)
    inv = 1.0 / np.where(length > 1e-12, length, 1.0)
    ux, uy, uz = x * inv, y * inv, z * inv
    across = np.sqrt(ux * ux + uy * uy)  # |u x z|
    flat = across < 1e-6  # along z (or zero): the side is u x x = (0, uz, -uy)
    safe = np.where(flat, 1.0, across)
    side = np.empty_like(vectors)
    side[:, 0] = np.where(flat, 0.0, uy / safe)
    side[:, 1] = np.where(flat, uz, -ux / safe)
    side[:, 2] = np.where(flat, -uy, 0.0)
    h = np.minimum(head, 0.35 * length)
    ends = starts + vectors
    back = ends - (h * inv)[:, None] * vectors
    wing = (0.5 * h)[:, None] * side
    out = np.empty((3, len(vectors), 2, 3), dtype=np.float32)
    out[0, :, 0] = starts
    out[1:, :, 0] = ends  # both strokes start at the tip
    out[0, :, 1] = ends
    out[1, :, 1] = back + wing
    out[2, :, 1] = back - wing
    return out


def _add_visuals(scene: Any, node: str, meshes: list[Any]) -> None:
    """The visual meshes of one URDF link, under its frame node."""
    for k, (vertices, faces, rgba) in enumerate(meshes):
        scene.add_mesh_simple(
            f"{node}/mesh{k}", vertices, faces, color=(rgba[0], rgba[1], rgba[2]), opacity=rgba[3]
        )


def _safe(name: str) -> str:
    """A link name as a scene-node name (no slashes or spaces)."""
    return re.sub(r"[^A-Za-z0-9_.-]", "_", name) or "link"


def _rgb(colour: str) -> tuple[int, int, int]:
    """A line's colour: what to send so that the canvas shows ``colour``
    (app.viser_compat.colour)."""
    return line_rgb(hex_rgb(colour))


class RobotScene:
    """Draws one browser's robot; ``update`` only reads (state, derived)."""

    def __init__(
        self, client: viser.ClientHandle, state: RobotState, urdf_path: Path | None
    ) -> None:
        self._client = client
        self._scene = client.scene
        self._arm = state.arm
        self._frames: list[tuple[int, _Joint, Any]] = []  # (joint index, joint, frame)
        self._posed: tuple[float, ...] | None = None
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
        # every free-body arrow in one node: n arrows of each kind, 3 segments each,
        # kind after kind; the colours are set once
        colours = np.concatenate(
            [np.tile(_rgb(colour), (3 * n, 2, 1)) for colour, _ in ARROW_KINDS.values()]
        ).astype(np.uint8)
        self.arrows = scene.add_line_segments(
            "/robot_lines/fbd",
            np.zeros((len(colours), 2, 3), dtype=np.float32),
            colours,
            thickness=3.0,
            thickness_units="screen",
        )
        # the computed torque's reference q_r(t) as a thin skeleton (the ghost arm)
        self.ghost = scene.add_line_segments(
            "/robot_lines/reference", zero, _rgb(GHOST_COLOUR), visible=False, **_THIN
        )
        self.centroids = scene.add_point_cloud(
            "/robot_lines/centroids",
            np.zeros((n, 3)),
            np.tile(np.array(hex_rgb(SKELETON_COLOUR), dtype=np.uint8), (n, 1)),
            point_size=2.5 * self._dot,
            point_shape="circle",
        )
        self.force_scale = 0.0
        self.moment_scale = 0.0
        self._centroids = np.zeros((n, 3), dtype=np.float32)

    def _add_meshes(self, path: Path) -> None:
        try:
            model = _urdf_model(str(path))
        except Exception as exc:  # the skeleton is drawn anyway
            log.warning("the meshes of %s could not be shown: %s", path, exc)
            return
        scene = self._scene
        node = {model.root: "/robot"}
        scene.add_frame("/robot", show_axes=False)
        _add_visuals(scene, "/robot", model.meshes.get(model.root, []))
        index = {name: i for i, name in enumerate(self._arm.joint_names)}
        pending = list(model.joints)
        while pending:  # parents before children, whatever the file's order
            ready = [j for j in pending if j.parent in node]
            if not ready:
                break
            for joint in ready:
                pending.remove(joint)
                path_name = f"{node[joint.parent]}/{_safe(joint.child)}"
                node[joint.child] = path_name
                T = _motion(joint, 0.0)
                frame = scene.add_frame(
                    path_name, show_axes=False, wxyz=_wxyz(T[:3, :3]), position=T[:3, 3]
                )
                _add_visuals(scene, path_name, model.meshes.get(joint.child, []))
                if joint.kind != "fixed" and joint.name in index:
                    self._frames.append((index[joint.name], joint, frame))

    def camera(
        self, derived: RobotDerived
    ) -> tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]:
        """(position, look_at, up) that frames the arm: in front of the plane for a
        planar arm (gravity along −y), from the front-right and above for a spatial one."""
        points = np.vstack([np.zeros((1, 3)), derived.joint_points()])
        centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
        radius = max(0.15, float(np.linalg.norm(points - centre, axis=1).max()))
        # far enough that a sphere round the arm fits the height at a 0.7 rad field of
        # view, with room for the arrows and the meshes
        distance = 1.6 * radius / math.tan(0.35)
        if self.planar:
            view, up = np.array([0.0, 0.0, 1.0]), (0.0, 1.0, 0.0)
        else:
            view, up = np.array([0.55, -0.68, 0.48]), (0.0, 0.0, 1.0)
        view = view / np.linalg.norm(view)
        position = centre + distance * view
        c = (float(centre[0]), float(centre[1]), float(centre[2]))
        return ((float(position[0]), float(position[1]), float(position[2])), c, up)

    @property
    def planar(self) -> bool:
        """True for an arm drawn in the x-y plane with y up (gravity along −y)."""
        g = self._arm.gravity
        return bool(abs(g[1]) > abs(g[2]))

    def update(self, state: RobotState, derived: RobotDerived) -> None:
        """Pose the meshes and redraw the lines for ``state`` (quick writes,
        app.viser_compat.wire: the messages viser's setters would send)."""
        for i, joint, frame in self._frames:
            if self._posed is None or self._posed[i] != state.q[i]:
                T = _motion(joint, state.q[i])
                set_pose(frame, "wxyz", _wxyz(T[:3, :3]))
                set_pose(frame, "position", tuple(T[:3, 3].tolist()))
        self._posed = state.q
        points = derived.joint_points()
        set_points(self.skeleton, np.stack([points[:-1], points[1:]], axis=1).astype(np.float32))
        centroids = np.asarray(derived.kin.c[:, :, 0].T, dtype=np.float32)
        if not np.array_equal(centroids, self._centroids):
            self.centroids.points = centroids
            self._centroids = centroids
        if state.axes:
            b = derived.kin.b[:, :, 0].T
            p = points[:-1]
            half = 0.18 * self.reach_m
            set_points(self.axes, np.stack([p - half * b, p + half * b], axis=1).astype(np.float32))
        set_visible(self.axes, state.axes)
        self._draw_arrows(state, derived)

    def show_reference(self, q: np.ndarray | None) -> None:
        """Draw the skeleton of pose ``q`` (the reference q_r(t)), or hide it (None)."""
        if q is None:
            set_visible(self.ghost, False)
            return
        from app.physics.rnea import forward_kinematics

        kin = forward_kinematics(self._arm, np.asarray(q, dtype=float)[None, :])
        points = np.vstack([kin.p[:, :, 0].T, kin.p_tip[:, 0][None, :]])
        set_points(self.ghost, np.stack([points[:-1], points[1:]], axis=1).astype(np.float32))
        set_visible(self.ghost, True)

    def _draw_arrows(self, state: RobotState, derived: RobotDerived) -> None:
        set_visible(self.arrows, state.fbd)
        if not state.fbd:
            return
        drawn = vectors(derived)
        per_n, per_nm = arrow_scales(drawn, 0.3 * self.reach_m)
        self.force_scale, self.moment_scale = per_n, per_nm
        head = 0.04 * self.reach_m
        starts = np.concatenate([start for start, _ in drawn.values()])
        values = np.concatenate(
            [
                (per_n if kind in FORCE_KINDS else per_nm) * value
                for kind, (_, value) in drawn.items()
            ]
        )
        # one call for every arrow; the node holds, kind after kind (as the colours),
        # that kind's shafts, then its left strokes, then its right strokes
        segments = _arrow_segments(starts, values, head)  # (3, kinds * n, 2, 3)
        n = len(self._arm.links)
        by_kind = segments.reshape(3, -1, n, 2, 3).transpose(1, 0, 2, 3, 4).reshape(-1, 2, 3)
        set_points(self.arrows, by_kind)
