"""The shipped robots: registry, meshes that carry the inertia, regeneration, the lecture arm."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
import trimesh
from test_physics_serial_reference import pinocchio_reference

from app.physics import ArmParams, SerialArm, link_wrenches, term_split, torque_terms
from app.robots import INSTALL_HINT, ROBOTS, MissingExtra, load_robot, robot_names, robot_path
from app.robots.build import ROBOT_SPECS, build_robot

SHIPPED = robot_names(include_extra=False)


def _inertials(text: str) -> dict[str, tuple[float, list[float], list[float]]]:
    """mass, centroid and (ixx, ixy, ixz, iyy, iyz, izz) of each link, read from URDF text."""
    out = {}
    for name, body in re.findall(r'<link name="([^"]+)">(.*?)</link>', text, re.S):
        m = re.search(r'<origin xyz="([^"]+)"', body)
        mass = re.search(r'<mass value="([^"]+)"', body)
        tensor = re.search(r"<inertia (.*?)/>", body)
        if mass is None or m is None or tensor is None:
            continue
        values = dict(re.findall(r'(i[xyz]{2})="([^"]+)"', tensor.group(1)))
        out[name] = (
            float(mass.group(1)),
            [float(x) for x in m.group(1).split()],
            [float(values[k]) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")],
        )
    return out


def test_registry_lists_the_shipped_robots() -> None:
    assert SHIPPED == ("lecture2", "planar3", "elbow3", "scara", "arm6")
    assert set(robot_names()) == set(SHIPPED) | {"ur5", "panda"}
    kinds = {name: load_robot(name).joint_types for name in SHIPPED}
    assert len(kinds["planar3"]) == 3 and len(kinds["arm6"]) == 6
    assert kinds["elbow3"] == ("revolute",) * 3
    assert kinds["scara"].count("prismatic") == 1
    elbow = load_robot("elbow3")
    np.testing.assert_allclose([k.axis for k in elbow.links], [[0, 0, 1], [0, 1, 0], [0, 1, 0]])
    with pytest.raises(ValueError, match="arm must be one of lecture2"):
        load_robot("nope")


@pytest.mark.parametrize("name", SHIPPED)
def test_each_link_inertia_is_the_inertia_of_its_mesh(name: str) -> None:
    """The committed mesh at the link's mass has the URDF's centroid and tensor (trimesh)."""
    path = robot_path(name)
    inertials = _inertials(path.read_text())
    assert inertials, "no inertial found"
    for link, (mass, com, (ixx, ixy, ixz, iyy, iyz, izz)) in inertials.items():
        mesh = trimesh.load_mesh(path.parent / "meshes" / f"{link}.obj")
        assert mesh.is_watertight and len(mesh.faces) <= 64
        mesh.density = mass / mesh.volume
        np.testing.assert_allclose(mesh.center_mass, com, atol=1e-12)
        tensor = [[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]
        np.testing.assert_allclose(mesh.moment_inertia, tensor, rtol=1e-9, atol=1e-15)
    assert sum(f.stat().st_size for f in (path.parent / "meshes").iterdir()) < 60_000


@pytest.mark.parametrize("name", SHIPPED)
def test_regenerating_gives_the_committed_urdf(tmp_path: Path, name: str) -> None:
    text = build_robot(ROBOT_SPECS[name], tmp_path)
    committed = robot_path(name).read_text()
    fresh, old = _inertials(text), _inertials(committed)
    assert fresh.keys() == old.keys()
    for link in fresh:
        np.testing.assert_allclose(fresh[link][1], old[link][1], rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(fresh[link][2], old[link][2], rtol=1e-12, atol=1e-15)
        assert fresh[link][0] == old[link][0]
    assert text == committed
    for mesh in (robot_path(name).parent / "meshes").iterdir():
        assert (tmp_path / name / "meshes" / mesh.name).read_bytes() == mesh.read_bytes()


def test_the_lecture_arm_urdf_equals_the_built_in_arm() -> None:
    p = ArmParams.default()
    urdf_arm = SerialArm.from_urdf(robot_path("lecture2"), gravity=(0.0, -p.g, 0.0))
    built_in = SerialArm.from_arm_params(p)
    for a, b in zip(urdf_arm.links, built_in.links, strict=True):
        assert math.isclose(a.mass, b.mass)
        np.testing.assert_allclose(a.origin, b.origin, atol=1e-15)
        np.testing.assert_allclose(a.com, b.com, atol=1e-15)
        assert math.isclose(a.inertia[2, 2], b.inertia[2, 2], rel_tol=1e-12)
    np.testing.assert_allclose(urdf_arm.tip, [p.l2, 0, 0])
    rng = np.random.default_rng(11)
    for _ in range(20):
        q, qd, qdd = rng.normal(size=(3, 2)) * 3
        t = term_split(urdf_arm, q, qd, qdd)
        ref = torque_terms(p, q, qd, qdd)
        for field in ref._fields:
            np.testing.assert_allclose(
                getattr(t, field),
                getattr(ref, field),
                rtol=1e-9,
                atol=1e-9 * (1 + np.abs(ref.total).max()),
            )
        for w_urdf, w_p in zip(
            link_wrenches(urdf_arm, q, qd, qdd), link_wrenches(p, q, qd, qdd), strict=True
        ):
            np.testing.assert_allclose(w_urdf.tau, w_p.n_in[2], rtol=1e-9, atol=1e-8)
            np.testing.assert_allclose(w_urdf.f_in, w_p.f_in, rtol=1e-9, atol=1e-8)


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_robots_match_pinocchio(name: str) -> None:
    import pinocchio as pin

    arm = load_robot(name)
    model = pin.buildModelFromUrdf(str(robot_path(name)))
    model.gravity.linear = np.asarray(ROBOTS[name].gravity, dtype=float)
    if model.nq != model.nv:  # continuous joints: Pinocchio uses (cos, sin) coordinates
        text = robot_path(name).read_text().replace('type="continuous"', 'type="revolute"')
        text = text.replace("</child>", "</child>")
        text = re.sub(
            r'(<axis xyz="[^"]+"/>)',
            r'\1<limit lower="-9" upper="9" effort="1" velocity="1"/>',
            text,
        )
        model = pin.buildModelFromXML(text)
        model.gravity.linear = np.asarray(ROBOTS[name].gravity, dtype=float)
    data = model.createData()
    rng = np.random.default_rng(5)
    for _ in range(5):
        q, qd, qdd = rng.normal(size=(3, arm.n))
        ref = pinocchio_reference(model, data, q, qd, qdd)
        t = term_split(arm, q, qd, qdd)
        scale = 1 + np.abs(ref["tau"]).max()
        np.testing.assert_allclose(t.total, ref["tau"], rtol=1e-9, atol=1e-9 * scale)
        np.testing.assert_allclose(t.H, ref["H"], rtol=1e-9, atol=1e-9 * scale)
        np.testing.assert_allclose(t.christoffel, ref["h"], rtol=1e-9, atol=1e-9 * scale)


def test_extra_robots_say_how_to_install_them() -> None:
    try:
        import example_robot_data  # noqa: F401
    except ModuleNotFoundError:
        for name in ("ur5", "panda"):
            with pytest.raises(MissingExtra, match=re.escape(INSTALL_HINT)):
                load_robot(name)
    else:  # the extra is installed: the robots load as serial chains
        assert load_robot("ur5").n == 6
        assert load_robot("panda").n == 7
