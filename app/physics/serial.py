"""Serial chains of n rigid links: the description that ``term_split`` and ``link_wrenches`` use.

A ``SerialArm`` is immutable. Link i is carried by joint i; both are described in the
frame of link i - 1 (the world frame for i = 1), as URDF does it:

- ``origin``: the 4x4 pose of joint i's frame in link i-1's frame at q_i = 0;
- ``axis``: the unit joint axis b_i in joint i's frame;
- ``joint_type``: "revolute" (rotation q_i about b_i; "continuous" is a revolute joint
  without limits) or "prismatic" (translation q_i along b_i);
- ``mass``, ``com`` (the centroid in link i's frame) and ``inertia``, the full 3x3 tensor
  about the centroid in link i's axes (diagonal moments, negated products off it).

Link i's frame is joint i's frame moved by q_i. Units are SI. Gravity is a world vector:
(0, -g, 0) for the lecture's planar arms (x right, y up, z out of the screen), and
(0, 0, -9.81) by default for URDF robots (z up).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from app.physics.params import (
    ArmParams,
    check_centroid,
    check_finite_number,
    check_non_negative,
    check_positive,
)

__all__ = ["JOINT_TYPES", "MAX_JOINTS", "Link", "SerialArm", "check_inertia"]

MAX_JOINTS = 12
"""The largest chain accepted (a bound on work per call; real arms have 6 or 7 joints)."""

MAX_PLANAR_LINKS = 6

JOINT_TYPES = ("revolute", "continuous", "prismatic")

_INERTIA_RTOL = 1e-9


def _readonly(a: Any, shape: tuple[int, ...], name: str) -> np.ndarray:
    try:
        arr = np.array(a, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of numbers of shape {shape}") from None
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape} (got {arr.shape})")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains a non-finite value")
    arr.flags.writeable = False
    return arr


def check_inertia(name: str, inertia: np.ndarray, *, strict: bool) -> None:
    """Raise ValueError naming ``name`` unless the tensor is a physical inertia tensor.

    Symmetric; eigenvalues (principal moments) > 0 (``strict``) or >= 0; and each
    principal moment at most the sum of the other two (the triangle inequality).
    """
    scale = float(np.abs(inertia).max()) or 1.0
    if not np.allclose(inertia, inertia.T, rtol=0.0, atol=_INERTIA_RTOL * scale):
        raise ValueError(f"{name} must be symmetric (got {inertia.tolist()})")
    moments = np.linalg.eigvalsh(inertia)
    tol = _INERTIA_RTOL * scale
    if strict and not moments.min() > tol:
        raise ValueError(
            f"{name} is not positive definite: its principal moments are "
            f"{', '.join(f'{v:.6g}' for v in moments)} kg m^2"
        )
    if moments.min() < -tol:
        raise ValueError(
            f"{name} has a negative principal moment: "
            f"{', '.join(f'{v:.6g}' for v in moments)} kg m^2"
        )
    a, b, c = moments
    if c > a + b + tol:
        raise ValueError(
            f"{name} violates the triangle inequality: the principal moments "
            f"{a:.6g}, {b:.6g}, {c:.6g} kg m^2 need {c:.6g} <= {a:.6g} + {b:.6g} "
            "(no rigid body has this inertia)"
        )


@dataclass(frozen=True)
class Link:
    """Joint i and the body it carries (see the module docstring for the frames)."""

    name: str
    joint: str
    joint_type: str
    origin: np.ndarray
    axis: np.ndarray
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    lower: float | None = None
    upper: float | None = None
    effort: float | None = None
    velocity: float | None = None

    def __post_init__(self) -> None:
        where = f"link {self.name!r}"
        if not isinstance(self.name, str) or not self.name:
            raise ValueError("link name must be a non-empty string")
        if not isinstance(self.joint, str) or not self.joint:
            raise ValueError(f"{where}: joint name must be a non-empty string")
        if self.joint_type not in JOINT_TYPES:
            raise ValueError(
                f"{where}: joint type must be one of {', '.join(JOINT_TYPES)} "
                f"(got {self.joint_type!r})"
            )
        origin = _readonly(self.origin, (4, 4), f"{where}: origin")
        rot = origin[:3, :3]
        if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-9) or np.linalg.det(rot) < 0:
            raise ValueError(f"{where}: origin must hold a rotation (orthonormal, det +1)")
        if not np.array_equal(origin[3], [0.0, 0.0, 0.0, 1.0]):
            raise ValueError(f"{where}: origin's last row must be 0 0 0 1")
        axis = np.array(_readonly(self.axis, (3,), f"{where}: axis"))
        norm = float(np.linalg.norm(axis))
        if not norm > 1e-12:
            raise ValueError(f"{where}: axis must be a non-zero vector (got {axis.tolist()})")
        axis = axis / norm
        axis.flags.writeable = False
        mass = check_positive(f"{where}: mass", self.mass, "kg")
        com = _readonly(self.com, (3,), f"{where}: com")
        inertia = np.array(_readonly(self.inertia, (3, 3), f"{where}: inertia"))
        check_inertia(f"{where}: inertia", inertia, strict=False)
        inertia = 0.5 * (inertia + inertia.T)
        inertia.flags.writeable = False
        limits = {}
        for key in ("lower", "upper", "effort", "velocity"):
            value = getattr(self, key)
            limits[key] = None if value is None else check_finite_number(f"{where}: {key}", value)
        if limits["lower"] is not None and limits["upper"] is not None:
            if limits["lower"] > limits["upper"]:
                raise ValueError(
                    f"{where}: joint limits need lower <= upper "
                    f"(got lower {limits['lower']!r}, upper {limits['upper']!r})"
                )
        for key, value in (
            ("origin", origin),
            ("axis", axis),
            ("mass", mass),
            ("com", com),
            ("inertia", inertia),
            *limits.items(),
        ):
            object.__setattr__(self, key, value)

    @property
    def revolute(self) -> bool:
        """True for revolute and continuous joints, False for prismatic ones."""
        return self.joint_type != "prismatic"


@dataclass(frozen=True, eq=False)
class SerialArm:
    """An immutable serial chain of n = len(links) joints (1 <= n <= MAX_JOINTS).

    ``gravity`` is the world gravity vector (m/s^2). ``tip`` is the far end of the last
    link in its own frame (for drawing its free-body diagram). ``planar`` holds
    (m, l, lc, I, g) when the arm was built by ``SerialArm.planar``.
    """

    links: tuple[Link, ...]
    gravity: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -9.81]))
    tip: np.ndarray = field(default_factory=lambda: np.zeros(3))
    name: str = "arm"
    planar_params: tuple[tuple[float, ...], ...] | None = None

    def __post_init__(self) -> None:
        links = tuple(self.links)
        if not 1 <= len(links) <= MAX_JOINTS:
            raise ValueError(f"links must hold 1 to {MAX_JOINTS} links (got {len(links)})")
        for i, link in enumerate(links):
            if not isinstance(link, Link):
                raise ValueError(f"links[{i}] must be a Link (got {type(link).__name__})")
        for what, names in (("link", [k.name for k in links]), ("joint", [k.joint for k in links])):
            if len(set(names)) != len(names):
                raise ValueError(f"{what} names must be unique (got {', '.join(names)})")
        gravity = _readonly(self.gravity, (3,), "gravity")
        tip = _readonly(self.tip, (3,), "tip")
        object.__setattr__(self, "links", links)
        object.__setattr__(self, "gravity", gravity)
        object.__setattr__(self, "tip", tip)
        object.__setattr__(self, "_cache", {})

    # --- what the app shows -------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of joints (and of moving links)."""
        return len(self.links)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(k.joint for k in self.links)

    @property
    def link_names(self) -> tuple[str, ...]:
        return tuple(k.name for k in self.links)

    @property
    def joint_types(self) -> tuple[str, ...]:
        return tuple(k.joint_type for k in self.links)

    @property
    def limits(self) -> tuple[tuple[float | None, float | None], ...]:
        """(lower, upper) of each joint (rad or m); None where the joint has no limit."""
        return tuple((k.lower, k.upper) for k in self.links)

    def arm_params(self) -> ArmParams | None:
        """The ArmParams of a planar 2-link arm built by ``planar``; None otherwise."""
        if self.planar_params is None or self.n != 2:
            return None
        m, l, lc, I, g = self.planar_params  # noqa: E741
        return ArmParams(
            m1=m[0], m2=m[1], l1=l[0], l2=l[1], lc1=lc[0], lc2=lc[1], I1=I[0], I2=I[1], g=g[0]
        )

    def describe(self) -> dict[str, Any]:
        """A JSON-ready description: name, n, joints (name, type, axis, limits), links."""
        return {
            "name": self.name,
            "n": self.n,
            "gravity": self.gravity.tolist(),
            "joints": [
                {
                    "name": k.joint,
                    "type": k.joint_type,
                    "axis": k.axis.tolist(),
                    "lower": k.lower,
                    "upper": k.upper,
                }
                for k in self.links
            ],
            "links": [
                {
                    "name": k.name,
                    "mass": k.mass,
                    "com": k.com.tolist(),
                    "inertia": k.inertia.tolist(),
                }
                for k in self.links
            ],
        }

    # --- constructors -------------------------------------------------------------------
    @classmethod
    def planar(
        cls,
        m: Sequence[float],
        l: Sequence[float],  # noqa: E741 (the lecture's letter)
        lc: Sequence[float],
        I: Sequence[float],  # noqa: E741
        g: float = 9.81,
        name: str = "planar",
    ) -> SerialArm:
        """A planar arm of n = 1..6 revolute links about +z, angles relative as in the lecture.

        q_1 is measured from the world x-axis, q_i (i > 1) from link i-1; joint 1 is at
        the origin, joint i+1 at distance l_i along link i, the centroid at lc_i from joint
        i; I_i is the centroidal moment about z. Gravity is (0, -g, 0). Each link is a thin
        body along its centre line: its tensor is diag(0, I_i, I_i), of which only I_zz
        acts in the plane. ValueError names the bad field (m2, lc3, g, ...).
        """
        lists: dict[str, list[Any]] = {}
        for key, seq in (("m", m), ("l", l), ("lc", lc), ("I", I)):
            if isinstance(seq, (str, bytes)) or not isinstance(seq, (Sequence, np.ndarray)):
                raise ValueError(f"{key} must be a sequence of numbers (got {type(seq).__name__})")
            lists[key] = list(seq)
        n = len(lists["m"])
        if not 1 <= n <= MAX_PLANAR_LINKS:
            raise ValueError(f"m must have 1 to {MAX_PLANAR_LINKS} entries, one per link (got {n})")
        for key in ("l", "lc", "I"):
            if len(lists[key]) != n:
                raise ValueError(f"{key} must have {n} entries like m (got {len(lists[key])})")
        ms = [check_positive(f"m{i + 1}", v, "kg") for i, v in enumerate(lists["m"])]
        ls = [check_positive(f"l{i + 1}", v, "m") for i, v in enumerate(lists["l"])]
        lcs = [
            check_centroid(f"lc{i + 1}", v, f"l{i + 1}", ls[i]) for i, v in enumerate(lists["lc"])
        ]
        Is = [check_non_negative(f"I{i + 1}", v, "kg m^2") for i, v in enumerate(lists["I"])]
        gv = check_non_negative("g", g, "m/s^2")
        links = []
        for i in range(n):
            origin = np.eye(4)
            if i > 0:
                origin[0, 3] = ls[i - 1]
            links.append(
                Link(
                    name=f"link{i + 1}",
                    joint=f"joint{i + 1}",
                    joint_type="revolute",
                    origin=origin,
                    axis=np.array([0.0, 0.0, 1.0]),
                    mass=ms[i],
                    com=np.array([lcs[i], 0.0, 0.0]),
                    inertia=np.diag([0.0, Is[i], Is[i]]),
                )
            )
        return cls(
            links=tuple(links),
            gravity=np.array([0.0, -gv, 0.0]),
            tip=np.array([ls[-1], 0.0, 0.0]),
            name=name,
            planar_params=(tuple(ms), tuple(ls), tuple(lcs), tuple(Is), (gv,)),
        )

    @classmethod
    def from_arm_params(cls, p: ArmParams) -> SerialArm:
        """The lecture's 2-link arm as a SerialArm (same numbers as ``torque_terms``)."""
        return cls.planar(
            (p.m1, p.m2), (p.l1, p.l2), (p.lc1, p.lc2), (p.I1, p.I2), p.g, name="lecture2"
        )

    @classmethod
    def from_urdf(
        cls,
        path: Any,
        gravity: Sequence[float] = (0.0, 0.0, -9.81),
        lock_joints: Sequence[str] = (),
    ) -> SerialArm:
        """Load a serial chain from a URDF file (see ``app.physics.urdf.load_urdf``)."""
        from app.physics.urdf import load_urdf

        return load_urdf(path, gravity=gravity, lock_joints=lock_joints)

    def with_gravity(self, gravity: Sequence[float]) -> SerialArm:
        """The same arm under another world gravity vector."""
        return SerialArm(self.links, np.asarray(gravity, dtype=float), self.tip, self.name, None)

    def __repr__(self) -> str:
        return f"SerialArm(name={self.name!r}, n={self.n}, joints={list(self.joint_types)})"


def rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix of ``angle`` (rad) about the unit ``axis`` (Rodrigues)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)
