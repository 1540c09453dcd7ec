"""``robot-dynamics-lab check-robot PATH [PATH ...]``: explain what is wrong with a URDF.

For each file it lists every problem with the link (or joint) and the field: the chain
(one root, a single serial chain once fixed joints are merged, supported joint types),
each moving link's ``<inertial>`` (mass > 0, a positive-definite tensor that obeys the
triangle inequality), joint limits, and the visual meshes (the file exists and can be
read). Notes that are not errors are printed too: a visual mesh that is not watertight,
or whose mass properties differ from the link's ``<inertial>``.

Exit status: 0 when every file is good, 1 when any file has a problem, 2 on bad usage.
A shipped robot's name (``lecture2``, ``elbow3``, ...) may stand in for its path.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["MAX_MESH_BYTES", "check_file", "main"]

MAX_MESH_BYTES = 20_000_000


def _mesh_checks(path: Path, robot: Any) -> tuple[list[str], list[str]]:
    """Problems and notes about the visual meshes of every link."""
    import trimesh

    problems: list[str] = []
    notes: list[str] = []
    for link in robot.links:
        for k, visual in enumerate(link.visuals):
            mesh_geom = visual.geometry.mesh if visual.geometry is not None else None
            if mesh_geom is None:
                continue
            where = f"link {link.name!r}: visual[{k}]/geometry/mesh filename"
            name = mesh_geom.filename or ""
            if "://" in name:
                notes.append(f"{where} {name!r} is a package or web address; not checked")
                continue
            file = (path.parent / name).resolve()
            if not file.is_file():
                problems.append(f"{where} {name!r} does not exist")
                continue
            if file.stat().st_size > MAX_MESH_BYTES:
                problems.append(f"{where} {name!r} is larger than {MAX_MESH_BYTES} bytes")
                continue
            try:
                mesh = trimesh.load_mesh(file, force="mesh")
            except Exception as exc:  # trimesh raises many kinds for a broken file
                problems.append(f"{where} {name!r} cannot be read ({exc})")
                continue
            if not mesh.is_watertight:
                notes.append(
                    f"{where} {name!r} is not watertight (its inertia would be meaningless)"
                )
                continue
            inertial = link.inertial
            if inertial is None or inertial.mass is None or inertial.inertia is None:
                continue
            if visual.origin is not None:
                mesh.apply_transform(np.asarray(visual.origin))
            scale = mesh_geom.scale
            if scale is not None:
                mesh.apply_scale(np.broadcast_to(np.asarray(scale, float), (3,)))
            if not mesh.volume > 0:
                continue
            mesh.density = float(inertial.mass) / mesh.volume
            T = np.eye(4) if inertial.origin is None else np.asarray(inertial.origin)
            R = T[:3, :3]
            urdf_tensor = R @ np.asarray(inertial.inertia) @ R.T
            same_com = np.allclose(mesh.center_mass, T[:3, 3], atol=1e-6)
            same_tensor = np.allclose(
                mesh.moment_inertia,
                urdf_tensor,
                atol=1e-6 * max(1e-12, float(np.abs(urdf_tensor).max())),
            )
            if not (same_com and same_tensor):
                notes.append(
                    f"link {link.name!r}: inertial differs from the mass properties of its "
                    f"visual mesh {name!r} at the same mass (the drawn shape is not the body "
                    "the physics uses)"
                )
    return problems, notes


def check_file(path: Path) -> tuple[list[str], list[str], Any]:
    """(problems, notes, arm or None) for one URDF file."""
    import io

    import yourdfpy

    from app.physics.serial import SerialArm
    from app.physics.urdf import urdf_problems

    problems, chain = urdf_problems(path)
    notes: list[str] = []
    arm = None
    if chain is not None:
        arm = SerialArm(links=chain["links"], tip=chain["tip"], name=str(chain["name"]))
    unreadable = ("file is", "a URDF may", "not a readable", "no such")
    if path.is_file() and not any(p.startswith(unreadable) for p in problems):
        robot = yourdfpy.URDF.load(
            io.BytesIO(path.read_bytes()), build_scene_graph=False, load_meshes=False
        ).robot
        mesh_problems, mesh_notes = _mesh_checks(path, robot)
        problems += mesh_problems
        notes += mesh_notes
    return problems, notes, arm


def _resolve(text: str) -> Path:
    path = Path(text)
    if not path.exists() and "/" not in text and not text.endswith(".urdf"):
        from app.robots import ROBOTS, robot_path

        if text in ROBOTS:
            return robot_path(text)
    return path


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="robot-dynamics-lab check-robot",
        description="Check URDF files as serial arms for the lab; explain every problem.",
    )
    parser.add_argument("paths", nargs="+", metavar="PATH", help="URDF file (or shipped robot)")
    try:
        args = parser.parse_args(list(sys.argv[1:] if argv is None else argv))
    except SystemExit as exc:
        return int(exc.code or 0) if exc.code in (0, None) else 2
    status = 0
    for text in args.paths:
        try:
            path = _resolve(text)
        except Exception as exc:  # MissingExtra for ur5/panda without the extra
            print(f"{text}: error: {exc}")
            status = 1
            continue
        problems, notes, arm = check_file(path)
        for problem in problems:
            print(f"{path}: error: {problem}")
        for note in notes:
            print(f"{path}: note: {note}")
        if problems:
            status = 1
            print(f"{path}: {len(problems)} problem(s)")
        elif arm is not None:
            kinds = ", ".join(
                f"{n} ({t})" for n, t in zip(arm.joint_names, arm.joint_types, strict=True)
            )
            print(f"{path}: OK: {arm.n} joints: {kinds}")
    return status


if __name__ == "__main__":
    raise SystemExit(main())
