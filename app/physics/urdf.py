"""``SerialArm.from_urdf``: a serial chain from a URDF file, parsed with yourdfpy.

What is read, in URDF's own conventions:
- joints of type revolute, continuous (revolute without limits) and prismatic; fixed
  joints are merged into their parent body (masses added, centroid and the tensor
  about it combined with the parallel-axis theorem);
- ``<origin xyz rpy>`` of each joint: the pose of the joint frame in the parent link's
  frame, R = Rz(yaw) Ry(pitch) Rx(roll); ``<axis xyz>`` in the joint frame;
- ``<inertial>``: ``<origin>`` (the centroid and the axes of the tensor, in the link
  frame), ``<mass value>``, and ``<inertia ixx ixy ixz iyy iyz izz>``: the tensor
  [[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]] about the centroid (URDF stores
  the products already negated, so they go in the tensor as written);
- ``<limit lower upper effort velocity>``.

Refused, with a message naming the link (or joint) and the field: a file that is too
large or declares entities, more than MAX_LINKS links or MAX_JOINTS moving joints, a
tree that is not a single chain, a moving link without ``<inertial>``, a mass <= 0, and
an inertia that is not positive definite or violates the triangle inequality.
Meshes are not read here (the physics never needs them).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from app.physics.serial import MAX_JOINTS, Link, SerialArm, check_inertia

__all__ = ["MAX_FILE_BYTES", "MAX_LINKS", "UrdfError", "load_urdf", "urdf_problems"]

MAX_FILE_BYTES = 2_000_000
MAX_LINKS = 64


class UrdfError(ValueError):
    """A URDF that cannot be loaded as a serial arm; ``problems`` lists every reason."""

    def __init__(self, path: str, problems: Sequence[str]) -> None:
        self.path = path
        self.problems = list(problems)
        super().__init__(f"{path}: " + "; ".join(self.problems))


def _read(path: Any) -> tuple[str, bytes]:
    name = os.fspath(path)
    p = Path(name)
    if not p.is_file():
        raise UrdfError(name, [f"no such file: {name}"])
    size = p.stat().st_size
    if size > MAX_FILE_BYTES:
        raise UrdfError(name, [f"file is {size} bytes; the limit is {MAX_FILE_BYTES} bytes"])
    data = p.read_bytes()
    if b"<!ENTITY" in data or b"<!DOCTYPE" in data:
        raise UrdfError(name, ["a URDF may not declare a DOCTYPE or XML entities"])
    return name, data


def _parse(name: str, data: bytes) -> Any:
    import io

    import yourdfpy

    try:
        return yourdfpy.URDF.load(
            io.BytesIO(data),
            build_scene_graph=False,
            build_collision_scene_graph=False,
            load_meshes=False,
            load_collision_meshes=False,
        )
    except Exception as exc:  # yourdfpy raises lxml, ValueError and its own errors
        raise UrdfError(name, [f"not a readable URDF ({type(exc).__name__}: {exc})"]) from None


def _transform(T: Any) -> np.ndarray:
    return np.eye(4) if T is None else np.asarray(T, dtype=np.float64)


class _Body:
    """A moving body: one link carried by a moving joint plus its fixed descendants."""

    def __init__(self, link: str) -> None:
        self.link = link
        self.mass = 0.0
        self.first_moment = np.zeros(3)  # sum m_k c_k, in the body (main link) frame
        self.parts: list[tuple[float, np.ndarray, np.ndarray]] = []  # (m, c, I about c)
        self.ends: list[np.ndarray] = []  # origins of fixed descendant frames


def _inertial_problems(link: Any) -> tuple[list[str], tuple[float, np.ndarray, np.ndarray] | None]:
    """Check one link's <inertial>; return (problems, (mass, com, tensor in link axes))."""
    where = f"link {link.name!r}"
    inertial = link.inertial
    if inertial is None:
        return [], None
    problems = []
    mass = inertial.mass
    if mass is None or not np.isfinite(mass) or not mass > 0.0:
        problems.append(f"{where}: inertial/mass must be > 0 kg (got {mass!r})")
    tensor = inertial.inertia
    if tensor is None:
        problems.append(f"{where}: inertial/inertia is missing")
        return problems, None
    tensor = np.asarray(tensor, dtype=np.float64)
    if tensor.shape != (3, 3) or not np.all(np.isfinite(tensor)):
        problems.append(f"{where}: inertial/inertia must be six finite numbers")
        return problems, None
    try:
        check_inertia(f"{where}: inertial/inertia", tensor, strict=True)
    except ValueError as exc:
        problems.append(str(exc))
    if problems:
        return problems, None
    T = _transform(inertial.origin)
    R = T[:3, :3]
    return [], (float(mass), T[:3, 3].copy(), R @ tensor @ R.T)


def urdf_problems(
    path: Any, lock_joints: Sequence[str] = ()
) -> tuple[list[str], dict[str, Any] | None]:
    """Every problem found in a URDF as a serial arm, and the parsed chain when there is none."""
    try:
        name, data = _read(path)
        robot = _parse(name, data).robot
    except UrdfError as exc:
        return exc.problems, None
    problems: list[str] = []
    links = {link.name: link for link in robot.links}
    if len(robot.links) > MAX_LINKS:
        return [f"the robot has {len(robot.links)} links; the limit is {MAX_LINKS}"], None
    locked = set(lock_joints)
    children: dict[str, list[Any]] = {}
    has_parent: set[str] = set()
    for joint in robot.joints:
        where = f"joint {joint.name!r}"
        if joint.parent not in links or joint.child not in links:
            problems.append(f"{where}: parent/child names a link that does not exist")
            continue
        if joint.type not in ("revolute", "continuous", "prismatic", "fixed"):
            problems.append(
                f"{where}: type {joint.type!r} is not supported "
                "(revolute, continuous, prismatic or fixed)"
            )
        if joint.mimic is not None and joint.name not in locked:
            problems.append(f"{where}: mimic joints are not supported")
        if joint.child in has_parent:
            problems.append(f"link {joint.child!r}: has more than one parent joint")
        has_parent.add(joint.child)
        children.setdefault(joint.parent, []).append(joint)
    roots = [n for n in links if n not in has_parent]
    if len(roots) != 1:
        problems.append(f"the robot must have exactly one root link (found {', '.join(roots)})")
    if problems:
        return problems, None
    root = roots[0]

    def moving(joint: Any) -> bool:
        return joint.type != "fixed" and joint.name not in locked

    # walk from the root: fixed joints stay in the current body, moving ones start a new one
    bodies: list[tuple[Any, _Body]] = []  # (moving joint, body); the base has no joint
    base = _Body(root)
    stack: list[tuple[str, _Body, np.ndarray]] = [(root, base, np.eye(4))]
    moving_children: dict[str, list[Any]] = {}
    while stack:
        link_name, body, T = stack.pop()
        link = links[link_name]
        inertial_errors, part = _inertial_problems(link)
        problems += inertial_errors
        if body is not base:
            if part is not None:
                m, c, I = part  # noqa: E741
                R = T[:3, :3]
                body.parts.append((m, T[:3, :3] @ c + T[:3, 3], R @ I @ R.T))
            elif link_name == body.link and not inertial_errors:
                problems.append(
                    f"link {link_name!r}: inertial is missing (a moving link needs "
                    "<inertial> with <mass> and <inertia>)"
                )
            if link_name != body.link:
                body.ends.append(T[:3, 3].copy())
        for joint in children.get(link_name, []):
            J = _transform(joint.origin)
            if moving(joint):
                moving_children.setdefault(body.link, []).append(joint)
                new = _Body(joint.child)
                bodies.append((joint, new))
                stack.append((joint.child, new, np.eye(4)))
            else:
                stack.append((joint.child, body, T @ J))
    for body_link, joints in moving_children.items():
        if len(joints) > 1:
            problems.append(
                f"link {body_link!r}: carries {len(joints)} moving joints "
                f"({', '.join(j.name for j in joints)}); the robot is a tree, not a serial chain"
            )
    if not bodies:
        problems.append("the robot has no moving joint")
    if len(bodies) > MAX_JOINTS:
        problems.append(f"the robot has {len(bodies)} moving joints; the limit is {MAX_JOINTS}")
    if problems:
        return problems, None
    # order the chain from the base; each moving joint's parent link is in the previous body
    # walk again for each moving joint's origin in its parent body's frame
    queue: list[tuple[str, _Body, np.ndarray]] = [(root, base, np.eye(4))]
    order: list[tuple[Any, _Body, np.ndarray]] = []
    by_child = {joint.child: body for joint, body in bodies}
    while queue:
        link_name, body, T = queue.pop()
        for joint in children.get(link_name, []):
            J = _transform(joint.origin)
            if moving(joint):
                order.append((joint, by_child[joint.child], T @ J))
                queue.append((joint.child, by_child[joint.child], np.eye(4)))
            else:
                queue.append((joint.child, body, T @ J))
    out_links = []
    for joint, body, origin in order:
        m = sum(part[0] for part in body.parts)
        if not m > 0.0:
            problems.append(f"link {body.link!r}: inertial/mass must be > 0 kg (got {m!r})")
            continue
        com = np.sum([part[0] * part[1] for part in body.parts], axis=0) / m
        tensor = np.zeros((3, 3))
        for mk, ck, Ik in body.parts:
            dv = ck - com
            tensor += Ik + mk * (float(dv @ dv) * np.eye(3) - np.outer(dv, dv))
        limit = joint.limit
        lower = upper = effort = velocity = None
        if limit is not None:
            effort, velocity = limit.effort, limit.velocity
            if joint.type != "continuous":
                lower, upper = limit.lower, limit.upper
        if joint.type == "prismatic" and (lower is None or upper is None):
            problems.append(f"joint {joint.name!r}: limit/lower and limit/upper are required")
        axis = np.array([1.0, 0.0, 0.0]) if joint.axis is None else np.asarray(joint.axis, float)
        try:
            out_links.append(
                Link(
                    name=body.link,
                    joint=joint.name,
                    joint_type=joint.type,
                    origin=origin,
                    axis=axis,
                    mass=m,
                    com=com,
                    inertia=tensor,
                    lower=lower,
                    upper=upper,
                    effort=effort,
                    velocity=velocity,
                )
            )
        except ValueError as exc:
            problems.append(f"joint {joint.name!r}: {exc}")
    if problems:
        return problems, None
    last = order[-1][1]
    tip = max(last.ends, key=lambda e: float(e @ e)) if last.ends else out_links[-1].com
    return [], {"links": tuple(out_links), "tip": tip, "name": robot.name}


def load_urdf(
    path: Any, gravity: Sequence[float] = (0.0, 0.0, -9.81), lock_joints: Sequence[str] = ()
) -> SerialArm:
    """The serial chain of a URDF file; UrdfError (a ValueError) lists every problem.

    ``lock_joints`` names moving joints to treat as fixed (a gripper's fingers, say).
    """
    problems, chain = urdf_problems(path, lock_joints)
    if chain is None:
        raise UrdfError(os.fspath(path), problems)
    return SerialArm(
        links=chain["links"],
        gravity=np.asarray(gravity, dtype=np.float64),
        tip=chain["tip"],
        name=str(chain["name"] or Path(os.fspath(path)).stem),
    )
