"""SerialArm.from_urdf against Pinocchio's own URDF parser, and the refusals."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from test_physics_serial_reference import pinocchio_reference

from app.physics import SerialArm, link_wrenches, term_split
from app.physics.urdf import MAX_FILE_BYTES, UrdfError, urdf_problems


def _inertial(mass, xyz="0 0 0", rpy="0 0 0", I=(0.02, 0.001, -0.002, 0.03, 0.003, 0.025)):  # noqa: E741
    ixx, ixy, ixz, iyy, iyz, izz = I
    return (
        f'<inertial><origin xyz="{xyz}" rpy="{rpy}"/><mass value="{mass}"/>'
        f'<inertia ixx="{ixx}" ixy="{ixy}" ixz="{ixz}" iyy="{iyy}" iyz="{iyz}" izz="{izz}"/>'
        "</inertial>"
    )


def _joint(name, kind, parent, child, xyz="0 0 0", rpy="0 0 0", axis="0 0 1", limit=True):
    lim = '<limit lower="-2.5" upper="2.5" effort="50" velocity="3"/>' if limit else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>{lim}</joint>'
    )


def _robot(*parts: str) -> str:
    return '<?xml version="1.0"?>\n<robot name="test">' + "".join(parts) + "</robot>\n"


# a spatial chain: rotated joint origins, tilted axes, inertial origins with rpy,
# off-diagonal tensors, a prismatic and a continuous joint
SPATIAL = _robot(
    '<link name="base"/>',
    '<link name="l1">' + _inertial(2.0, "0.05 0.02 0.1", "0.3 -0.2 0.5") + "</link>",
    '<link name="l2">'
    + _inertial(1.5, "0.2 0 0", "0 0.4 0", (0.01, -0.002, 0.001, 0.04, 0.0, 0.035))
    + "</link>",
    '<link name="l3">' + _inertial(0.8, "0 0.1 -0.05", "1.0 0 -0.3") + "</link>",
    '<link name="l4">'
    + _inertial(
        0.5, "0.05 0.05 0.05", "0.2 0.2 0.2", (0.004, 0.0005, 0.0003, 0.005, -0.0004, 0.006)
    )
    + "</link>",
    _joint("j1", "revolute", "base", "l1", "0 0 0.2", "0 0 0.3", "0 0 1"),
    _joint("j2", "revolute", "l1", "l2", "0.1 0 0.3", "1.5707963 0 0", "0 0.6 0.8"),
    _joint("j3", "prismatic", "l2", "l3", "0.4 0.05 0", "0 -0.7 0.2", "1 0 0"),
    _joint("j4", "continuous", "l3", "l4", "0 0.2 0", "0.4 0.1 -0.9", "0.3 -0.5 0.8", False),
)

# fixed joints: a massive bracket between two moving links, a massless tool frame at the
# tip, a sensor with mass hanging off a side branch, and a fixed mount under the base
FIXED = _robot(
    '<link name="world"/><link name="base"/>',
    '<link name="l1">' + _inertial(2.0, "0 0 0.15") + "</link>",
    '<link name="bracket">' + _inertial(0.7, "0.02 0 0.05", "0.1 0.2 0.3") + "</link>",
    '<link name="sensor">'
    + _inertial(0.3, "0 0.03 0", "0 0 0", (0.001, 0, 0, 0.001, 0, 0.001))
    + "</link>",
    '<link name="l2">' + _inertial(1.2, "0.25 0 0") + "</link>",
    '<link name="tool0"/>',
    _joint("mount", "fixed", "world", "base", "0 0 0.1", "0 0 0.5", limit=False),
    _joint("j1", "revolute", "base", "l1", "0 0 0.1", "0 0 0", "0 0 1"),
    _joint("bolt", "fixed", "l1", "bracket", "0 0 0.3", "0.2 0 0", limit=False),
    _joint("glue", "fixed", "bracket", "sensor", "0.05 0.05 0", "0 0.3 0", limit=False),
    _joint("j2", "revolute", "bracket", "l2", "0 0 0.1", "0 0 0", "0 1 0"),
    _joint("flange", "fixed", "l2", "tool0", "0.5 0 0", "0 0 0", limit=False),
)


def _pinocchio(text: str, gravity):
    # Pinocchio models a continuous joint with cos/sin coordinates; as a revolute joint
    # with wide limits the dynamics are the same and q stays an angle.
    text = text.replace('type="continuous"', 'type="revolute"').replace(
        '<axis xyz="0.3 -0.5 0.8"/></joint>',
        '<axis xyz="0.3 -0.5 0.8"/><limit lower="-10" upper="10" effort="1" velocity="1"/></joint>',
    )
    model = pin.buildModelFromXML(text)
    model.gravity.linear = np.asarray(gravity, dtype=float)
    return model, model.createData()


def _write(tmp_path: Path, text: str, name: str = "robot.urdf") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("text", [SPATIAL, FIXED], ids=["spatial", "fixed-joints"])
def test_urdf_arms_match_pinocchio(tmp_path: Path, text: str) -> None:
    gravity = (0.0, 0.0, -9.81)
    arm = SerialArm.from_urdf(_write(tmp_path, text), gravity=gravity)
    model, data = _pinocchio(text, gravity)
    assert arm.n == model.nv
    assert list(arm.joint_names) == [model.names[i] for i in range(1, model.njoints)]
    rng = np.random.default_rng(3)
    for _ in range(20):
        q, qd, qdd = rng.normal(size=(3, arm.n)) * np.array([[1.0], [2.0], [4.0]])
        ref = pinocchio_reference(model, data, q, qd, qdd)
        t = term_split(arm, q, qd, qdd)
        scale = 1.0 + np.abs(ref["tau"]).max()
        for name, key in (
            ("total", "tau"),
            ("H", "H"),
            ("G", "G"),
            ("C", "C"),
            ("christoffel", "h"),
        ):
            np.testing.assert_allclose(getattr(t, name), ref[key], rtol=1e-9, atol=1e-9 * scale)
        for w, (f_lin, f_ang), R in zip(
            link_wrenches(arm, q, qd, qdd), ref["forces"], ref["rotations"], strict=True
        ):
            np.testing.assert_allclose(R.T @ w.f_in, f_lin, rtol=1e-9, atol=1e-9 * scale)
            np.testing.assert_allclose(R.T @ w.n_in, f_ang, rtol=1e-9, atol=1e-9 * scale)


def test_what_the_loader_reads(tmp_path: Path) -> None:
    arm = SerialArm.from_urdf(_write(tmp_path, SPATIAL))
    assert arm.joint_types == ("revolute", "revolute", "prismatic", "continuous")
    assert arm.link_names == ("l1", "l2", "l3", "l4")
    assert arm.limits[0] == (-2.5, 2.5) and arm.limits[3] == (None, None)
    assert arm.links[2].effort == 50.0 and arm.links[2].velocity == 3.0
    np.testing.assert_allclose(arm.links[1].axis, [0.0, 0.6, 0.8])
    # the tensor as URDF writes it (products as given), turned by the inertial rpy
    l2 = arm.links[1]
    c, s = math.cos(0.4), math.sin(0.4)
    Ry = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    written = np.array([[0.01, -0.002, 0.001], [-0.002, 0.04, 0.0], [0.001, 0.0, 0.035]])
    np.testing.assert_allclose(l2.inertia, Ry @ written @ Ry.T, atol=1e-15)
    np.testing.assert_allclose(l2.com, [0.2, 0, 0])
    np.testing.assert_allclose(arm.gravity, [0, 0, -9.81])


def test_fixed_joints_are_merged_into_the_parent_body(tmp_path: Path) -> None:
    arm = SerialArm.from_urdf(_write(tmp_path, FIXED))
    assert arm.n == 2 and arm.link_names == ("l1", "l2")
    body = arm.links[0]
    assert math.isclose(body.mass, 2.0 + 0.7 + 0.3)
    # the tip is the massless tool frame
    np.testing.assert_allclose(arm.tip, [0.5, 0, 0])
    # the world mount and the base carry no moving mass; the first joint sits 0.2 m up
    np.testing.assert_allclose(arm.links[0].origin[:3, 3], [0, 0, 0.2])


def _problems(tmp_path: Path, text: str) -> list[str]:
    problems, chain = urdf_problems(_write(tmp_path, text))
    assert chain is None
    return problems


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (
            _robot(
                '<link name="b"/>',
                '<link name="l1">' + _inertial(1.0) + "</link>",
                '<link name="l2">' + _inertial(1.0) + "</link>",
                _joint("j1", "revolute", "b", "l1"),
                _joint("j2", "revolute", "b", "l2"),
            ),
            "link 'b': carries 2 moving joints (j1, j2); the robot is a tree",
        ),
        (
            _robot('<link name="b"/>', '<link name="l1"/>', _joint("j1", "revolute", "b", "l1")),
            "link 'l1': inertial is missing",
        ),
        (
            _robot(
                '<link name="b"/>',
                '<link name="l1">' + _inertial(1.0, I=(1, 0, 0, 1, 0, -1)) + "</link>",
                _joint("j1", "revolute", "b", "l1"),
            ),
            "link 'l1': inertial/inertia is not positive definite",
        ),
        (
            _robot(
                '<link name="b"/>',
                '<link name="l1">' + _inertial(1.0, I=(1, 0, 0, 1, 0, 3)) + "</link>",
                _joint("j1", "revolute", "b", "l1"),
            ),
            "link 'l1': inertial/inertia violates the triangle inequality",
        ),
        (
            _robot(
                '<link name="b"/>',
                '<link name="l1">' + _inertial(0.0) + "</link>",
                _joint("j1", "revolute", "b", "l1"),
            ),
            "link 'l1': inertial/mass must be > 0 kg",
        ),
        (
            _robot(
                '<link name="b"/>',
                '<link name="l1">' + _inertial(1.0) + "</link>",
                _joint("j1", "floating", "b", "l1"),
            ),
            "joint 'j1': type 'floating' is not supported",
        ),
        (_robot('<link name="b"/>'), "the robot has no moving joint"),
        (
            _robot(
                '<link name="b"/>',
                '<link name="l1">' + _inertial(1.0) + "</link>",
                _joint("j1", "prismatic", "b", "l1", limit=False),
            ),
            "joint 'j1': limit/lower and limit/upper are required",
        ),
        ("<robot", "not a readable URDF"),
        (
            '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaa">]><robot name="r"/>',
            "may not declare a DOCTYPE",
        ),
    ],
)
def test_bad_files_are_refused_with_the_link_and_field(tmp_path, text, expected) -> None:
    problems = _problems(tmp_path, text)
    assert any(expected in p for p in problems), problems
    with pytest.raises(ValueError, match=r"robot\.urdf"):
        SerialArm.from_urdf(tmp_path / "robot.urdf")


def test_every_problem_is_listed(tmp_path: Path) -> None:
    text = _robot(
        '<link name="b"/>',
        '<link name="l1">' + _inertial(-1.0) + "</link>",
        '<link name="l2">' + _inertial(1.0, I=(1, 0, 0, 1, 0, 3)) + "</link>",
        _joint("j1", "revolute", "b", "l1"),
        _joint("j2", "revolute", "l1", "l2"),
    )
    problems = _problems(tmp_path, text)
    assert any("'l1': inertial/mass" in p for p in problems)
    assert any("'l2': inertial/inertia violates" in p for p in problems)
    with pytest.raises(UrdfError) as info:
        SerialArm.from_urdf(tmp_path / "robot.urdf")
    assert len(info.value.problems) == len(problems)


def test_input_is_bounded(tmp_path: Path) -> None:
    big = tmp_path / "big.urdf"
    big.write_bytes(b" " * (MAX_FILE_BYTES + 1))
    with pytest.raises(ValueError, match="the limit is"):
        SerialArm.from_urdf(big)
    links = "".join(f'<link name="l{i}">' + _inertial(1.0) + "</link>" for i in range(80))
    joints = "".join(_joint(f"j{i}", "revolute", f"l{i}", f"l{i + 1}") for i in range(79))
    with pytest.raises(ValueError, match="80 links; the limit is 64"):
        SerialArm.from_urdf(_write(tmp_path, _robot(links, joints)))
    with pytest.raises(ValueError, match="no such file"):
        SerialArm.from_urdf(tmp_path / "missing.urdf")


def test_locked_joints_become_fixed(tmp_path: Path) -> None:
    text = _robot(
        '<link name="b"/>',
        '<link name="l1">' + _inertial(1.0) + "</link>",
        '<link name="f1">' + _inertial(0.1) + "</link>",
        '<link name="f2">' + _inertial(0.1) + "</link>",
        _joint("j1", "revolute", "b", "l1"),
        _joint("finger1", "prismatic", "l1", "f1", "0 0.1 0", axis="0 1 0"),
        _joint("finger2", "prismatic", "l1", "f2", "0 -0.1 0", axis="0 -1 0"),
    )
    path = _write(tmp_path, text)
    with pytest.raises(ValueError, match="tree, not a serial chain"):
        SerialArm.from_urdf(path)
    arm = SerialArm.from_urdf(path, lock_joints=("finger1", "finger2"))
    assert arm.n == 1 and math.isclose(arm.links[0].mass, 1.2)
