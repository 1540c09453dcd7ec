"""The robots that ship with the lab, by name, for ``--arm NAME`` and the arm chooser.

- Built in: "lecture2" (the lecture's 2-link arm), "planar3", "elbow3" (base yaw,
  shoulder pitch, elbow pitch), "scara" (with a prismatic quill) and "arm6" (a 6-DOF
  arm), as URDF files with meshes in assets/robots/ (made by ``python -m app.robots.build``).
- With the optional extra ``[robots]`` (the example-robot-data package): "ur5" and
  "panda" (its two fingers are locked, so the arm is a serial chain of 7 joints).

``load_robot(name)`` returns the ``SerialArm``; a missing extra raises
``MissingExtra`` whose message says how to install it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from pathlib import Path

from app.physics.serial import SerialArm

__all__ = [
    "INSTALL_HINT",
    "ROBOTS",
    "MissingExtra",
    "RobotEntry",
    "load_robot",
    "robot_names",
    "robot_path",
]

INSTALL_HINT = "install with pip install 'robot-dynamics-lab[robots]'"

Z_DOWN = (0.0, 0.0, -9.81)
Y_DOWN = (0.0, -9.81, 0.0)


class MissingExtra(RuntimeError):
    """A robot that needs the optional ``[robots]`` extra, which is not installed."""


@dataclass(frozen=True)
class RobotEntry:
    """One robot of the registry: where its URDF is and how to load it."""

    name: str
    title: str
    gravity: tuple[float, float, float]
    shipped: bool = True
    # for the extra's robots: the URDF's path inside example-robot-data's model folder
    extra_path: str = ""
    lock_joints: tuple[str, ...] = ()


ROBOTS: dict[str, RobotEntry] = {
    "lecture2": RobotEntry("lecture2", "The lecture's 2-link planar arm", Y_DOWN),
    "planar3": RobotEntry("planar3", "A 3-link planar arm", Y_DOWN),
    "elbow3": RobotEntry("elbow3", "Spatial elbow arm (yaw, pitch, pitch)", Z_DOWN),
    "scara": RobotEntry("scara", "SCARA with a prismatic quill", Z_DOWN),
    "arm6": RobotEntry("arm6", "A 6-DOF arm", Z_DOWN),
    "ur5": RobotEntry(
        "ur5",
        "Universal Robots UR5",
        Z_DOWN,
        shipped=False,
        extra_path="ur_description/urdf/ur5_robot.urdf",
    ),
    "panda": RobotEntry(
        "panda",
        "Franka Emika Panda (fingers locked)",
        Z_DOWN,
        shipped=False,
        extra_path="panda_description/urdf/panda.urdf",
        lock_joints=("panda_finger_joint1", "panda_finger_joint2"),
    ),
}


def robot_names(include_extra: bool = True) -> tuple[str, ...]:
    """Names of the robots, shipped ones first."""
    return tuple(n for n, e in ROBOTS.items() if e.shipped or include_extra)


def _entry(name: str) -> RobotEntry:
    entry = ROBOTS.get(name)
    if entry is None:
        raise ValueError(f"arm must be one of {', '.join(ROBOTS)} (got {name!r})")
    return entry


def _extra_urdf(subpath: str) -> Path:
    """The URDF at ``subpath`` inside example-robot-data's "robots" folder."""
    try:
        import example_robot_data  # noqa: F401
    except ModuleNotFoundError:
        raise MissingExtra(
            f"this robot comes with the optional example-robot-data package: {INSTALL_HINT}"
        ) from None
    try:
        from example_robot_data.robots_loader import getModelPath
    except ImportError:  # newer releases keep it in .utils
        from example_robot_data.utils import getModelPath
    return Path(getModelPath(subpath)) / subpath


def robot_path(name: str) -> Path:
    """The URDF file of robot ``name`` (ValueError for an unknown name, MissingExtra)."""
    entry = _entry(name)
    if entry.shipped:
        from app.resources import data_dir

        return data_dir("assets") / "robots" / name / f"{name}.urdf"
    return _extra_urdf(entry.extra_path)


@cache
def load_robot(name: str) -> SerialArm:
    """The SerialArm of robot ``name``, loaded once (SerialArm is immutable)."""
    entry = _entry(name)
    return SerialArm.from_urdf(
        robot_path(name), gravity=entry.gravity, lock_joints=entry.lock_joints
    )
