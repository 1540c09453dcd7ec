"""The 3D scene of a real session: the composed frames put every part where the physics does."""

from __future__ import annotations

import dataclasses
import io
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
    ARC_STEP,
    LINK1,
    LINK2,
    arc_segments,
    arm_label_places,
    link1_lines,
    scene_lines,
    world_lines,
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


def _arc_strokes(points: np.ndarray, centre: np.ndarray, radius: float) -> np.ndarray:
    """The segments of ``points`` whose both ends lie on the circle (the arc, not its head)."""
    r = np.hypot(points[:, :, 0] - centre[0], points[:, :, 1] - centre[1])
    return points[np.all(np.abs(r - radius) < 2e-7, axis=1)]


@pytest.mark.parametrize("q", [(0.0, 0.0), (0.7, -1.9), (-2.8, 3.0), (math.pi, 2 * math.pi)])
def test_theta2_arc_sits_at_joint2_from_link1_to_link2(q: tuple[float, float]) -> None:
    """θ2's arc, sent in world coordinates, is centred on joint 2 (from the physics) and
    sweeps from link 1's direction θ1 to link 2's direction θ1 + θ2 (eqs. 9a-9d)."""
    params = ArmParams.default()
    _link1, link2 = link_wrenches(params, q, (0.0, 0.0), (0.0, 0.0))
    r1, r2 = 0.28, 0.18
    points, colours = scene_lines(q[0], r1, params.g, (params.l1, q[1], r2))
    assert points.shape[1:] == (2, 3) and colours.shape == (*points.shape[:2], 3)
    arc = _arc_strokes(points, link2.p_joint, r2)
    assert len(arc) == arc_segments(q[1])
    start = arc[0, 0, :2] - link2.p_joint[:2]
    end = arc[-1, 1, :2] - link2.p_joint[:2]
    np.testing.assert_allclose(start, r2 * np.array([math.cos(q[0]), math.sin(q[0])]), atol=1e-6)
    q12 = q[0] + q[1]
    np.testing.assert_allclose(end, r2 * np.array([math.cos(q12), math.sin(q12)]), atol=1e-6)
    # The world part is unchanged: the same axes, arrow and θ1 arc come first.
    world, _ = world_lines(q[0], r1, params.g)
    np.testing.assert_array_equal(points[: len(world)], world)
    assert len(points) == len(world) + len(link1_lines(params.l1, q[1], r2)[0])
    # Without link 1's part (the exploded free-body view) only the world lines remain.
    alone, _ = scene_lines(q[0], r1, params.g, None)
    np.testing.assert_array_equal(alone, world)


@pytest.mark.parametrize("sweep", [0.0, 1e-4, 0.3, -1.0, math.pi / 2, -math.pi, 2 * math.pi])
def test_angle_arcs_stay_on_their_circle_with_few_segments(sweep: float) -> None:
    """Each straight segment is within 1.2 mm of the true circle (r = 0.3 m, the largest
    radius) and the arc covers exactly the sweep; one segment per 10 degrees at most."""
    radius = 0.3
    points, _ = world_lines(sweep, radius, 0.0)
    arc = _arc_strokes(points, np.zeros(3), radius)
    n = len(arc)
    assert n == max(1, math.ceil(abs(sweep) / ARC_STEP - 1e-9))
    assert n <= 36 or abs(sweep) > 2 * math.pi
    np.testing.assert_allclose(arc[1:, 0], arc[:-1, 1])  # one connected polyline
    mid = (arc[:, 0, :2] + arc[:, 1, :2]) / 2.0
    assert float(np.max(radius - np.hypot(mid[:, 0], mid[:, 1]))) < 1.2e-3
    angles = np.unwrap(np.arctan2(arc[:, 1, 1], arc[:, 1, 0]))
    assert float(angles[-1]) == pytest.approx(sweep, abs=1e-6)


def test_exploded_view_drops_link1_lines_and_keeps_them_otherwise(session: Session) -> None:
    state = ArmState.default()
    session.set_state(state)
    lines = session.scene_view.handles["/world/lines"]
    assembled = len(lines.points)
    view = dataclasses.replace(state.view, mode="fbd").with_option("fbd.exploded", True)
    session.set_state(state.replace(view=view))
    r1 = min(0.3, max(0.1, 0.35 * state.params.l1))
    world, _ = world_lines(state.q[0], r1, state.params.g)
    assert len(lines.points) == len(world) < assembled
    session.set_state(state)
    assert len(lines.points) == assembled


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
