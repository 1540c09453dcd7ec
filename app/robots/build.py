"""Build the shipped robots in assets/robots/: one mesh per link, and a URDF whose inertias
are the mass properties of those meshes.

    python -m app.robots.build [--out DIR]

Each link is one watertight trimesh solid (a box, or a 16-sided cylinder), written in
the link's own frame as an OBJ file. Its ``<inertial>`` is what trimesh computes for
that solid at the link's mass: density = m / volume, the centroid ``center_mass`` and the tensor
``moment_inertia`` (about the centroid, in the link's axes, so rpy = 0). The inertia the
physics uses is therefore the inertia of the shape that is drawn. Numbers are written
with repr(), so reading them back gives the same floats.

The lecture's 2-link arm keeps the app's default numbers (m1 = 2 kg, l1 = 0.8 m, lc1 =
0.4 m, I1 = 0.107 kg m^2, ...): its boxes are sized so that I_zz about the centroid,
m (L^2 + h^2) / 12, is exactly the lecture's I_i.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["ROBOT_SPECS", "RobotSpec", "build_robot", "main", "mesh_of"]

PI = math.pi
CYLINDER_SECTIONS = 16


@dataclass(frozen=True)
class Shape:
    """A box (dims = extents x, y, z) or a cylinder (dims = radius, length) in the link
    frame: centred at ``at``, a cylinder's axis along ``along`` ("x", "y" or "z")."""

    kind: str
    dims: tuple[float, ...]
    at: tuple[float, float, float]
    along: str = "z"


@dataclass(frozen=True)
class LinkSpec:
    name: str
    joint: str
    joint_type: str  # revolute, continuous or prismatic
    xyz: tuple[float, float, float]
    axis: tuple[float, float, float]
    mass: float
    shape: Shape
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    limits: tuple[float, float] | None = (-PI, PI)
    effort: float = 100.0
    velocity: float = 3.0


@dataclass(frozen=True)
class RobotSpec:
    name: str
    title: str
    links: tuple[LinkSpec, ...]
    tip: tuple[float, float, float]
    base: Shape | None = None
    colour: tuple[float, float, float] = (0.55, 0.6, 0.7)
    notes: tuple[str, ...] = field(default_factory=tuple)


def _lecture_box(mass: float, length: float, inertia: float, height: float) -> Shape:
    """A box centred at length/2 whose centroidal I_zz = m (L^2 + h^2) / 12 is ``inertia``."""
    run = math.sqrt(12.0 * inertia / mass - height**2)
    if run > length:
        raise ValueError(f"no box of length <= {length} m has I_zz = {inertia} kg m^2")
    return Shape("box", (run, height, 0.04), (length / 2, 0.0, 0.0))


def _planar(
    name: str,
    title: str,
    m: Sequence[float],
    l: Sequence[float],  # noqa: E741
    I: Sequence[float],  # noqa: E741
    heights: Sequence[float],
) -> RobotSpec:
    links = []
    for i in range(len(m)):
        links.append(
            LinkSpec(
                name=f"link{i + 1}",
                joint=f"joint{i + 1}",
                joint_type="continuous",
                xyz=(l[i - 1] if i else 0.0, 0.0, 0.0),
                axis=(0.0, 0.0, 1.0),
                mass=m[i],
                shape=_lecture_box(m[i], l[i], I[i], heights[i]),
                limits=None,
            )
        )
    return RobotSpec(name, title, tuple(links), tip=(l[-1], 0.0, 0.0))


ROBOT_SPECS: dict[str, RobotSpec] = {
    "lecture2": _planar(
        "lecture2",
        "The lecture's 2-link planar arm",
        (2.0, 1.5),
        (0.8, 0.6),
        (0.107, 0.045),
        (0.1, 0.08),
    ),
    "planar3": _planar(
        "planar3",
        "A 3-link planar arm",
        (2.0, 1.5, 1.0),
        (0.8, 0.6, 0.4),
        (0.107, 0.045, 0.0135),
        (0.1, 0.08, 0.06),
    ),
    "elbow3": RobotSpec(
        "elbow3",
        "A spatial elbow arm: base yaw, shoulder pitch, elbow pitch",
        (
            LinkSpec(
                "turret",
                "base_yaw",
                "revolute",
                (0.0, 0.0, 0.05),
                (0.0, 0.0, 1.0),
                3.0,
                Shape("cylinder", (0.06, 0.3), (0.0, 0.0, 0.15)),
            ),
            LinkSpec(
                "upper_arm",
                "shoulder_pitch",
                "revolute",
                (0.0, 0.09, 0.3),
                (0.0, 1.0, 0.0),
                2.0,
                Shape("box", (0.5, 0.06, 0.06), (0.25, 0.0, 0.0)),
                limits=(-PI / 2, PI / 2),
            ),
            LinkSpec(
                "forearm",
                "elbow_pitch",
                "revolute",
                (0.5, 0.0, 0.0),
                (0.0, 1.0, 0.0),
                1.2,
                Shape("box", (0.4, 0.05, 0.05), (0.2, 0.0, 0.0)),
                limits=(-2.6, 2.6),
            ),
        ),
        tip=(0.4, 0.0, 0.0),
        base=Shape("cylinder", (0.1, 0.05), (0.0, 0.0, 0.025)),
    ),
    "scara": RobotSpec(
        "scara",
        "A SCARA arm: two horizontal revolute joints, a vertical prismatic quill, a wrist",
        (
            LinkSpec(
                "arm1",
                "shoulder",
                "revolute",
                (0.0, 0.0, 0.4),
                (0.0, 0.0, 1.0),
                2.5,
                Shape("box", (0.35, 0.08, 0.05), (0.175, 0.0, 0.0)),
                limits=(-2.5, 2.5),
            ),
            LinkSpec(
                "arm2",
                "elbow",
                "revolute",
                (0.35, 0.0, -0.05),
                (0.0, 0.0, 1.0),
                1.5,
                Shape("box", (0.3, 0.07, 0.04), (0.15, 0.0, 0.0)),
                limits=(-2.5, 2.5),
            ),
            LinkSpec(
                "quill",
                "quill",
                "prismatic",
                (0.3, 0.0, 0.0),
                (0.0, 0.0, -1.0),
                0.5,
                Shape("cylinder", (0.02, 0.3), (0.0, 0.0, 0.0)),
                limits=(0.0, 0.15),
                effort=200.0,
                velocity=0.5,
            ),
            LinkSpec(
                "tool",
                "wrist",
                "revolute",
                (0.0, 0.0, -0.15),
                (0.0, 0.0, 1.0),
                0.3,
                Shape("cylinder", (0.04, 0.03), (0.0, 0.0, -0.015)),
            ),
        ),
        tip=(0.0, 0.0, -0.03),
        base=Shape("cylinder", (0.08, 0.4), (0.0, 0.0, 0.2)),
    ),
    "arm6": RobotSpec(
        "arm6",
        "A 6-DOF arm: base yaw, shoulder and elbow pitch, a roll-pitch-roll wrist",
        (
            LinkSpec(
                "link1",
                "base_yaw",
                "revolute",
                (0.0, 0.0, 0.1),
                (0.0, 0.0, 1.0),
                4.0,
                Shape("cylinder", (0.07, 0.25), (0.0, 0.0, 0.125)),
            ),
            LinkSpec(
                "link2",
                "shoulder",
                "revolute",
                (0.0, 0.11, 0.25),
                (0.0, 1.0, 0.0),
                3.0,
                Shape("box", (0.45, 0.08, 0.08), (0.225, 0.0, 0.0)),
                limits=(-PI / 2, PI / 2),
            ),
            LinkSpec(
                "link3",
                "elbow",
                "revolute",
                (0.45, -0.09, 0.0),
                (0.0, 1.0, 0.0),
                2.0,
                Shape("box", (0.35, 0.06, 0.06), (0.175, 0.0, 0.0)),
                limits=(-2.6, 2.6),
            ),
            LinkSpec(
                "link4",
                "wrist_roll",
                "revolute",
                (0.35, 0.0, 0.0),
                (1.0, 0.0, 0.0),
                0.8,
                Shape("cylinder", (0.04, 0.08), (0.04, 0.0, 0.0), along="x"),
            ),
            # the wrist pitch is written with a rotated origin: z of the joint frame is -y
            LinkSpec(
                "link5",
                "wrist_pitch",
                "revolute",
                (0.08, 0.0, 0.0),
                (0.0, 0.0, 1.0),
                0.5,
                Shape("box", (0.06, 0.06, 0.06), (0.03, 0.0, 0.0)),
                rpy=(PI / 2, 0.0, 0.0),
                limits=(-2.0, 2.0),
            ),
            LinkSpec(
                "link6",
                "flange_roll",
                "revolute",
                (0.06, 0.0, 0.0),
                (1.0, 0.0, 0.0),
                0.2,
                Shape("cylinder", (0.03, 0.02), (0.01, 0.0, 0.0), along="x"),
                rpy=(-PI / 2, 0.0, 0.0),
            ),
        ),
        tip=(0.02, 0.0, 0.0),
        base=Shape("cylinder", (0.1, 0.1), (0.0, 0.0, 0.05)),
    ),
}


def mesh_of(shape: Shape) -> Any:
    """The watertight trimesh solid of a shape, in the link frame."""
    import trimesh

    if shape.kind == "box":
        mesh = trimesh.creation.box(extents=shape.dims)
    elif shape.kind == "cylinder":
        radius, length = shape.dims
        mesh = trimesh.creation.cylinder(radius=radius, height=length, sections=CYLINDER_SECTIONS)
        if shape.along == "x":
            mesh.apply_transform(trimesh.transformations.rotation_matrix(PI / 2, (0, 1, 0)))
        elif shape.along == "y":
            mesh.apply_transform(trimesh.transformations.rotation_matrix(-PI / 2, (1, 0, 0)))
    else:
        raise ValueError(f"shape kind must be box or cylinder (got {shape.kind!r})")
    mesh.apply_translation(shape.at)
    if not mesh.is_watertight:
        raise ValueError(f"the {shape.kind} mesh is not watertight")
    return mesh


def mass_properties(mesh: Any, mass: float) -> tuple[np.ndarray, np.ndarray]:
    """Centroid and centroidal tensor (link axes) of a watertight mesh of mass ``mass``."""
    if not mesh.is_watertight:
        raise ValueError("a mesh that is not watertight has no meaningful inertia")
    mesh.density = mass / mesh.volume
    return np.array(mesh.center_mass, dtype=float), np.array(mesh.moment_inertia, dtype=float)


def _f(x: float) -> str:
    x = float(x)
    return "0" if x == 0.0 else repr(x)


def _v(xs: Sequence[float] | np.ndarray) -> str:
    return " ".join(_f(x) for x in xs)


def _visual(mesh_file: str, colour: Sequence[float]) -> str:
    return (
        "    <visual>\n"
        '      <origin xyz="0 0 0" rpy="0 0 0"/>\n'
        f'      <geometry><mesh filename="{mesh_file}"/></geometry>\n'
        f'      <material name="grey"><color rgba="{_v(colour)} 1"/></material>\n'
        "    </visual>\n"
    )


def _export(mesh: Any, path: Path) -> None:
    """Wavefront OBJ with 17 decimals: reading it back gives the vertices to ~1e-17 m, so
    the inertia of the file is the inertia written in the URDF (STL would round to float32)."""
    from trimesh.exchange.obj import export_obj

    text = export_obj(
        mesh,
        include_normals=False,
        include_color=False,
        include_texture=False,
        digits=17,
        header="generated by python -m app.robots.build",
    )
    path.write_text(text)


def build_robot(spec: RobotSpec, out: Path) -> str:
    """Write the meshes of ``spec`` under out/NAME/meshes/ and return the URDF text."""
    folder = out / spec.name
    (folder / "meshes").mkdir(parents=True, exist_ok=True)
    parts = [
        '<?xml version="1.0"?>\n',
        f"<!-- GENERATED by python -m app.robots.build: {spec.title}. Do not edit. -->\n",
        f'<robot name="{spec.name}">\n',
    ]
    if spec.base is not None:
        base_mesh = mesh_of(spec.base)
        _export(base_mesh, folder / "meshes" / "base.obj")
        parts.append('  <link name="base">\n' + _visual("meshes/base.obj", (0.3, 0.3, 0.3)))
        parts.append("  </link>\n")
    else:
        parts.append('  <link name="base"/>\n')
    parent = "base"
    for link in spec.links:
        mesh = mesh_of(link.shape)
        mesh_file = f"meshes/{link.name}.obj"
        _export(mesh, folder / mesh_file)
        com, tensor = mass_properties(mesh, link.mass)
        parts.append(
            f'  <link name="{link.name}">\n'
            "    <inertial>\n"
            f'      <origin xyz="{_v(com)}" rpy="0 0 0"/>\n'
            f'      <mass value="{_f(link.mass)}"/>\n'
            f'      <inertia ixx="{_f(tensor[0, 0])}" ixy="{_f(tensor[0, 1])}" '
            f'ixz="{_f(tensor[0, 2])}" iyy="{_f(tensor[1, 1])}" iyz="{_f(tensor[1, 2])}" '
            f'izz="{_f(tensor[2, 2])}"/>\n'
            "    </inertial>\n" + _visual(mesh_file, spec.colour) + "  </link>\n"
        )
        limit = ""
        if link.joint_type != "continuous":
            lower, upper = link.limits if link.limits is not None else (-PI, PI)
            limit = (
                f'    <limit lower="{_f(lower)}" upper="{_f(upper)}" '
                f'effort="{_f(link.effort)}" velocity="{_f(link.velocity)}"/>\n'
            )
        parts.append(
            f'  <joint name="{link.joint}" type="{link.joint_type}">\n'
            f'    <parent link="{parent}"/>\n    <child link="{link.name}"/>\n'
            f'    <origin xyz="{_v(link.xyz)}" rpy="{_v(link.rpy)}"/>\n'
            f'    <axis xyz="{_v(link.axis)}"/>\n' + limit + "  </joint>\n"
        )
        parent = link.name
    parts.append(
        '  <link name="tip"/>\n'
        '  <joint name="tip_fixed" type="fixed">\n'
        f'    <parent link="{parent}"/>\n    <child link="tip"/>\n'
        f'    <origin xyz="{_v(spec.tip)}" rpy="0 0 0"/>\n'
        "  </joint>\n"
        "</robot>\n"
    )
    text = "".join(parts)
    (folder / f"{spec.name}.urdf").write_text(text)
    return text


def main(argv: Sequence[str] | None = None) -> int:
    from app.resources import data_dir

    parser = argparse.ArgumentParser(
        prog="python -m app.robots.build",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--out", type=Path, default=None, help="folder (default assets/robots)")
    args = parser.parse_args(argv)
    out = args.out if args.out is not None else data_dir("assets") / "robots"
    for spec in ROBOT_SPECS.values():
        build_robot(spec, out)
        print(f"wrote {out / spec.name / (spec.name + '.urdf')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
