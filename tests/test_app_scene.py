"""The 3D scene of a real session: the composed frames put every part where the physics does."""

from __future__ import annotations

import dataclasses
import io
import itertools
import json
import math
import time
from collections.abc import Iterator

import numpy as np
import pytest
import trimesh
from browser_support import RawViserClient

from app.config import AppConfig
from app.physics import ArmParams, link_wrenches
from app.server import LabApp, start
from app.session import Session
from app.state import ArmState
from app.views import meshes
from app.views.scene import (
    ARC_LEVELS,
    LINK1,
    LINK2,
    THETA1_ARC,
    THETA2_ARC,
    angle_radii,
    arc_pieces,
    arm_label_places,
    world_lines,
    wxyz_about_z,
)


@pytest.fixture(scope="module")
def session() -> Iterator[Session]:
    app: LabApp = start(AppConfig(port=0, verbose=False, features=()))
    app.wait_ready()
    client = RawViserClient(app.url)
    try:
        deadline = time.monotonic() + 30
        while not app.sessions and time.monotonic() < deadline:
            time.sleep(0.02)
        yield next(iter(app.sessions.values()))
    finally:
        client.close()
        app.stop()


def _rotation(wxyz: np.ndarray) -> np.ndarray:
    w, x, y, z = (float(v) for v in wxyz)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _world(
    session: Session, path: str, local: tuple[float, float, float] = (0, 0, 0)
) -> np.ndarray:
    """World position of ``local`` in a node's frame, composing every ancestor's pose."""
    handles = session.scene_view.handles
    parts = path.strip("/").split("/")
    chain = ["/" + "/".join(parts[: k + 1]) for k in range(len(parts))]
    point = np.asarray(local, dtype=float)
    for name in reversed(chain):
        handle = handles.get(name)
        if handle is None:
            continue  # a grouping name such as /arm without a node of its own
        point = _rotation(handle.wxyz) @ point + np.asarray(handle.position, dtype=float)
    return point


@pytest.mark.parametrize(
    ("q", "params"),
    [
        ((0.3, 0.9), ArmParams.default()),
        ((-2.5, -1.2), ArmParams.default().replace(l1=1.3, lc1=0.2, l2=0.4, lc2=0.4)),
        ((math.pi, 0.0), ArmParams.default().replace(lc2=0.0)),
    ],
)
def test_frames_put_joint2_and_centroids_where_the_physics_does(
    session: Session, q: tuple[float, float], params: ArmParams
) -> None:
    session.set_state(ArmState(q=q, qd=(0.4, -0.2), qdd=(0.0, 1.0), params=params))
    link1, link2 = link_wrenches(params, q, (0.4, -0.2), (0.0, 1.0))
    # Link 1's frame carries joint 2 at (l1, 0) and C1 at (lc1, 0); link 2's frame
    # has its origin at joint 2, C2 at (lc2, 0) and the tip at (l2, 0).
    np.testing.assert_allclose(
        _world(session, LINK1, (params.l1, 0, 0))[:2], link2.p_joint[:2], atol=1e-12
    )
    np.testing.assert_allclose(_world(session, LINK2)[:2], link2.p_joint[:2], atol=1e-12)
    np.testing.assert_allclose(
        _world(session, LINK1, (params.lc1, 0, 0))[:2], link1.p_com[:2], atol=1e-12
    )
    np.testing.assert_allclose(
        _world(session, LINK2, (params.lc2, 0, 0))[:2], link2.p_com[:2], atol=1e-12
    )
    np.testing.assert_allclose(
        _world(session, LINK2, (params.l2, 0, 0))[:2], link2.p_end[:2], atol=1e-12
    )


@pytest.mark.parametrize(
    ("q", "params"),
    [
        ((0.5, 0.8), ArmParams.default()),
        ((-2.2, -1.4), ArmParams.default().replace(l1=1.3, lc1=0.2, l2=0.4, lc2=0.4, g=0.0)),
    ],
)
def test_arm_label_places_are_where_the_scene_puts_its_labels(
    session: Session, q: tuple[float, float], params: ArmParams
) -> None:
    """The free-body view lays its labels out around these places, so they must be true."""
    session.set_state(ArmState(q=q, qd=(0.0, 0.0), qdd=(0.0, 0.0), params=params))
    paths = (
        "/world/x_label",
        "/world/y_label",
        "/world/gravity_label",
        f"{LINK1}/c1_label",
        f"{LINK2}/c2_label",
        "/world/theta1_label",
        f"{LINK1}/theta2_label",
    )
    places = arm_label_places(params, q)
    assert len(places) == len(paths)
    handles = session.scene_view.handles
    for path, (x, y, anchor, text) in zip(paths, places, strict=True):
        np.testing.assert_allclose(_world(session, path)[:2], (x, y), atol=1e-12, err_msg=path)
        assert handles[path].anchor == anchor, path
        assert handles[path].text == text, path
    # By hand, for the first case: C1 sits 0.075 m to the left of link 1 at lc1.
    if q == (0.5, 0.8):
        c1 = places[3]
        assert math.isclose(c1[0], 0.4 * math.cos(0.5) - 0.075 * math.sin(0.5), abs_tol=1e-12)
        assert places[5][3] == "θ1 = 29°" and places[6][3] == "θ2 = 46°"


def _part_centre(mesh: trimesh.Trimesh, rgb: tuple[int, int, int]) -> np.ndarray:
    """Centre of the vertices drawn in one colour (the colours are stored linear)."""
    linear = np.array([round(255 * (c / 255.0) ** 2.2) for c in rgb])
    mask = np.all(mesh.visual.vertex_colors[:, :3] == linear, axis=1)
    assert mask.any()
    vertices = mesh.vertices[mask]
    return (vertices.min(axis=0) + vertices.max(axis=0)) / 2.0


def test_link_meshes_put_centroid_and_joint2_at_their_places() -> None:
    link1 = meshes.link1_assembly(0.9, 0.35)
    np.testing.assert_allclose(
        _part_centre(link1, meshes.CENTROID_COLOUR)[:2], (0.35, 0.0), atol=1e-9
    )
    np.testing.assert_allclose(_part_centre(link1, meshes.JOINT_COLOUR)[:2], (0.9, 0.0), atol=1e-9)
    bar = _part_centre(link1, meshes.LINK_COLOURS[0])
    np.testing.assert_allclose(bar[:2], (0.45, 0.0), atol=1e-9)  # from joint 1 to joint 2
    link2 = meshes.link2_assembly(0.5, 0.5)
    np.testing.assert_allclose(
        _part_centre(link2, meshes.CENTROID_COLOUR)[:2], (0.5, 0.0), atol=1e-9
    )
    np.testing.assert_allclose(link2.bounds[1][0], 0.5 + meshes.LINK_WIDTH / 2.0, atol=1e-9)


def test_changing_l1_redraws_link1_only(session: Session) -> None:
    session.set_state(ArmState.default())
    handles = session.scene_view.handles
    body1, body2 = handles[f"{LINK1}/body"], handles[f"{LINK2}/body"]
    session.update(params=ArmState.default().params.replace(l1=1.25))
    new1 = handles[f"{LINK1}/body"]
    assert new1 is not body1
    assert handles[f"{LINK2}/body"] is body2
    glb = trimesh.load(io.BytesIO(new1.glb_data), file_type="glb", force="mesh")
    # The far end is joint 2's pin (radius 36 mm), centred at x = l1.
    assert float(glb.bounds[1][0]) == pytest.approx(1.25 + 0.036)
    # Moving a joint re-creates nothing.
    session.update(q=(0.1, 0.2))
    assert handles[f"{LINK1}/body"] is new1
    assert handles[f"{LINK2}/body"] is body2


def test_gravity_arrow_follows_g(session: Session) -> None:
    session.set_state(ArmState.default())
    handles = session.scene_view.handles
    with_g = len(handles["/world/lines"].points)
    session.update(params=ArmState.default().params.replace(g=0.0))
    assert len(handles["/world/lines"].points) == with_g - 3  # the arrow's three strokes
    assert handles["/world/gravity_label"].text == "g = 0 (no gravity)"


def test_angle_labels_show_the_angles_in_degrees(session: Session) -> None:
    session.set_state(ArmState.default().replace(q=(math.radians(-40.0), math.radians(125.0))))
    handles = session.scene_view.handles
    assert handles["/world/theta1_label"].text == "θ1 = -40°"
    assert handles[f"{LINK1}/theta2_label"].text == "θ2 = 125°"


def _shown(session: Session, path: str) -> bool:
    handles = session.scene_view.handles
    parts = path.strip("/").split("/")
    chain = ["/" + "/".join(parts[: k + 1]) for k in range(len(parts))]
    return all(bool(handles[n].visible) for n in chain if n in handles)


def _world_lines(session: Session, under: str) -> np.ndarray:
    """Every shown line segment of the nodes under ``under``, in world coordinates:
    each node's points scaled by its scale, then every pose up the tree applied."""
    handles = session.scene_view.handles
    out = []
    for path, handle in handles.items():
        if not path.startswith(under + "/") or not hasattr(handle, "points"):
            continue
        if not _shown(session, path):
            continue
        points = np.asarray(handle.points, dtype=float).reshape(-1, 3)
        points = points * np.broadcast_to(np.asarray(handle.scale, dtype=float), (3,))
        parts = path.strip("/").split("/")
        chain = ["/" + "/".join(parts[: k + 1]) for k in range(len(parts))]
        for name in reversed(chain):
            node = handles.get(name)
            if node is None:
                continue
            points = points @ _rotation(node.wxyz).T + np.asarray(node.position, dtype=float)
        out.append(points.reshape(-1, 2, 3))
    return np.concatenate(out) if out else np.empty((0, 2, 3))


def _arc_strokes(points: np.ndarray, centre: np.ndarray, radius: float) -> np.ndarray:
    """The segments of ``points`` whose both ends lie on the circle (the arc, not its head)."""
    r = np.hypot(points[:, :, 0] - centre[0], points[:, :, 1] - centre[1])
    return points[np.all(np.abs(r - radius) < 1e-6, axis=1)]


def _check_arc(
    strokes: np.ndarray, centre: np.ndarray, radius: float, start: float, sweep: float
) -> None:
    """The strokes lie on the circle, each within 1.2 mm of it, and together cover the
    angles from ``start`` over ``sweep`` (a full turn at most) and nothing else."""
    assert len(strokes) > 0
    rel = strokes[:, :, :2] - centre[:2]
    mid = rel.mean(axis=1)
    assert float(np.max(radius - np.hypot(mid[:, 0], mid[:, 1]))) < 1.2e-3
    # Angles measured from the start, the way the angle grows (wrapped into one turn).
    sign = 1.0 if sweep >= 0 else -1.0
    ang = np.mod(sign * (np.arctan2(rel[..., 1], rel[..., 0]) - start) + 1e-7, 2 * math.pi) - 1e-7
    span = min(abs(sweep), 2 * math.pi)
    lo, hi = ang.min(axis=1), ang.max(axis=1)
    wraps = hi - lo > math.pi  # a full turn: the stroke that ends back at the start
    lo, hi = np.where(wraps, hi, lo), np.where(wraps, 2 * math.pi, hi)
    if span < 2 * math.pi - 1e-6:
        assert float(ang.max()) <= span + 1e-6
        assert math.isclose(float(lo.min()), 0.0, abs_tol=1e-6)
        assert math.isclose(float(hi.max()), span, abs_tol=1e-6)
    for a in np.linspace(0.0, span, 181)[1:-1]:  # no gap anywhere along the sweep
        assert bool(np.any((lo <= a + 1e-9) & (a - 1e-9 <= hi))), a


def _check_head(points: np.ndarray, centre: np.ndarray, radius: float, end: float) -> None:
    """Two strokes leave the arc's end and go off the circle (the arrowhead)."""
    tip = centre[:2] + radius * np.array([math.cos(end), math.sin(end)])
    at_tip = np.linalg.norm(points[:, 0, :2] - tip, axis=1) < 1e-6
    off = np.abs(np.hypot(*(points[:, 1, :2] - centre[:2]).T) - radius) > 1e-4
    assert int(np.sum(at_tip & off)) == 2


@pytest.mark.parametrize(
    "q",
    [(0.0, 0.0), (0.7, -1.9), (-2.8, 3.0), (math.pi, 2 * math.pi), (0.2, 0.1), (1.0, -0.5)],
)
def test_theta2_arc_sits_at_joint2_from_link1_to_link2(
    session: Session, q: tuple[float, float]
) -> None:
    """θ2's arc, as the browser composes it, is centred on joint 2 (from the physics) and
    sweeps from link 1's direction θ1 to link 2's direction θ1 + θ2 (eqs. 9a-9d)."""
    params = ArmParams.default()
    session.set_state(ArmState.default().replace(q=q))
    _link1, link2 = link_wrenches(params, q, (0.0, 0.0), (0.0, 0.0))
    _r1, r2 = angle_radii(params)
    points = _world_lines(session, THETA2_ARC)
    if q[1] != 0.0:
        _check_arc(_arc_strokes(points, link2.p_joint, r2), link2.p_joint, r2, q[0], q[1])
        _check_head(points, link2.p_joint, r2, q[0] + q[1])
    # Nothing of θ2's arc is elsewhere: every point is on its circle or the head.
    reach = np.hypot(*(points[:, :, :2] - link2.p_joint[:2]).reshape(-1, 2).T)
    assert float(reach.max()) < r2 + 0.05


@pytest.mark.parametrize(
    "sweep", [0.0, 1e-4, 0.2, 0.3, -1.0, math.pi / 4, math.pi / 2, -math.pi, 2 * math.pi, 7.0]
)
def test_angle_arcs_stay_on_their_circle_with_few_segments(session: Session, sweep: float) -> None:
    """θ1's arc: each straight segment is within 1.2 mm of the true circle, each spans
    10 degrees at most, and the arc covers exactly the sweep (a full turn at most)."""
    params = ArmParams.default()
    session.set_state(ArmState.default().replace(q=(sweep, 0.5)))
    r1, _r2 = angle_radii(params)
    points = _world_lines(session, THETA1_ARC)
    arc = _arc_strokes(points, np.zeros(3), r1)
    a, b = arc[:, 0, :2], arc[:, 1, :2]
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    steps = np.abs(np.arctan2(cross, np.sum(a * b, axis=1)))
    assert float(steps.max()) <= math.radians(10.0) + 1e-6
    assert len(arc) <= 40
    if abs(sweep) > 1e-3:
        _check_arc(arc, np.zeros(3), r1, 0.0, sweep)
        _check_head(points, np.zeros(3), r1, sweep)


@pytest.mark.parametrize(
    "sweep", [1e-6, 0.25, 0.2618, 0.27, 0.9, -0.9, 0.7854, 3.3, -6.0, 6.283, 20.0]
)
def test_arc_pieces_cover_the_sweep_exactly(sweep: float) -> None:
    level, starts = arc_pieces(sweep)
    a = min(abs(sweep), 2 * math.pi)
    if level is None:
        assert a < ARC_LEVELS[-1][0] and starts == []
        return
    piece, count, _segments = ARC_LEVELS[level]
    assert a >= piece - 1e-12 and 1 <= len(starts) <= count
    lo, hi = (0.0, a) if sweep >= 0 else (-a, 0.0)
    assert min(starts) == pytest.approx(lo, abs=1e-12)
    assert max(starts) + piece == pytest.approx(hi, abs=1e-12)
    ends = sorted((s0, s0 + piece) for s0 in starts)
    for (_a0, a1), (b0, _b1) in itertools.pairwise(ends):
        assert b0 <= a1 + 1e-12  # no gap between neighbours
    # Only the last piece depends on the sweep: the others sit at whole pieces.
    for s0 in starts[:-1]:
        assert (s0 / piece) == pytest.approx(round(s0 / piece), abs=1e-12)


def test_a_frame_of_a_motion_sends_poses_not_points(session: Session) -> None:
    """Moving both joints by a few degrees (as a frame of a motion does) changes no line
    node's points: the arcs' pieces and heads only turn."""
    session.set_state(ArmState.default().replace(q=(1.0, -1.4)))
    handles = session.scene_view.handles
    lines = {n: h.points for n, h in handles.items() if hasattr(h, "points")}
    session.update(q=(1.05, -1.35))
    for name, points in lines.items():
        assert handles[name].points is points, name
    np.testing.assert_allclose(handles[f"{THETA2_ARC}/end"].wxyz, wxyz_about_z(-1.35), atol=1e-7)
    np.testing.assert_allclose(handles[f"{THETA1_ARC}/end"].wxyz, wxyz_about_z(1.05), atol=1e-7)


def test_exploded_view_hides_link1_lines_and_keeps_them_otherwise(session: Session) -> None:
    state = ArmState.default()
    session.set_state(state)
    handles = session.scene_view.handles
    world, _ = world_lines(state.params.g)
    assert len(handles["/world/lines"].points) == len(world)
    assert _shown(session, f"{THETA2_ARC}/end/head") and _shown(session, f"{LINK1}/dashes")
    view = dataclasses.replace(state.view, mode="fbd").with_option("fbd.exploded", True)
    session.set_state(state.replace(view=view))
    assert not _shown(session, f"{THETA2_ARC}/end/head")
    assert not _shown(session, f"{LINK1}/dashes")
    assert len(handles["/world/lines"].points) == len(world)
    assert _shown(session, f"{THETA1_ARC}/end/head")
    session.set_state(state)
    assert _shown(session, f"{THETA2_ARC}/end/head") and _shown(session, f"{LINK1}/dashes")


def test_grid_is_one_unlit_mesh_of_strips_on_the_cells() -> None:
    mesh = meshes.grid_mesh(half=2.0, cell=0.2, section=1.0)
    assert len(mesh.faces) == 2 * 2 * 21  # two triangles per line, 21 lines each way
    strips = mesh.vertices.reshape(-1, 4, 3)
    centres = strips.mean(axis=1)
    spans = strips.max(axis=1) - strips.min(axis=1)
    along_y = spans[:, 1] > spans[:, 0]  # vertical lines: constant x
    xs = np.sort(centres[along_y, 0])
    np.testing.assert_allclose(xs, np.linspace(-2.0, 2.0, 21), atol=1e-9)
    np.testing.assert_allclose(spans[along_y, 0], meshes.GRID_LINE_WIDTH, atol=1e-9)
    np.testing.assert_allclose(spans[along_y, 1], 4.0 + 0.0, atol=meshes.GRID_LINE_WIDTH)
    # Section lines (every 1 m) are darker than cell lines.
    linear = mesh.visual.vertex_colors[::4, :3].astype(int)
    section = np.isclose(np.abs(centres[:, 0] * along_y + centres[:, 1] * ~along_y) % 1.0, 0.0)
    dark = [round(255 * (c / 255.0) ** 2.2) for c in meshes.GRID_COLOURS[1]]
    light = [round(255 * (c / 255.0) ** 2.2) for c in meshes.GRID_COLOURS[0]]
    assert (linear[section] == dark).all() and (linear[~section] == light).all()
    glb = meshes.glb_bytes(mesh, unlit=True)
    doc = json.loads(glb[20 : 20 + int.from_bytes(glb[12:16], "little")])
    assert doc["materials"][0]["extensions"] == {"KHR_materials_unlit": {}}
    assert "KHR_materials_unlit" in doc["extensionsUsed"]
    back = trimesh.load(io.BytesIO(glb), file_type="glb", force="mesh")
    assert len(back.faces) == len(mesh.faces)
