"""Inertia tensors: the box of the lecture's Example 1, common shapes, and meshes.

The tensor convention is that of eq. (2): moments of inertia on the diagonal and
the products of inertia negated off it,

    I = [[ Ixx, -Ixy, -Ixz],
         [-Ixy,  Iyy, -Iyz],
         [-Ixz, -Iyz,  Izz]],

with Ixy = integral of x y dm, and so on. Its eigenvalues are the principal moments
and its eigenvectors the principal axes. trimesh is imported only by the mesh
functions.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from app.physics.params import check_positive

__all__ = [
    "box_inertia",
    "box_inertia_about_corner",
    "box_inertia_from_mesh",
    "inertia_from_mesh",
    "parallel_axis",
    "principal_axes",
    "rod_inertia_about_center",
    "rod_inertia_about_end",
    "rotate_inertia",
    "solid_cylinder_inertia",
    "solid_sphere_inertia",
]


def _tensor(value: Any, name: str = "I") -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (3, 3):
        raise ValueError(f"{name} must be a 3x3 inertia tensor (got shape {arr.shape})")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains a non-finite value")
    return arr


def box_inertia_about_corner(m: float, w: float, l: float, h: float) -> np.ndarray:  # noqa: E741
    """Uniform box (sides w along x, l along y, h along z) about a corner, axes along the
    edges (lecture Example 1): Ixx = m/3 (l^2 + h^2), Ixy = m/4 w l, ...; products negated."""
    m = check_positive("m", m, "kg")
    w = check_positive("w", w, "m")
    l = check_positive("l", l, "m")  # noqa: E741
    h = check_positive("h", h, "m")
    ixx, iyy, izz = m / 3 * (l**2 + h**2), m / 3 * (w**2 + h**2), m / 3 * (l**2 + w**2)
    ixy, ixz, iyz = m / 4 * w * l, m / 4 * h * w, m / 4 * h * l
    return np.array([[ixx, -ixy, -ixz], [-ixy, iyy, -iyz], [-ixz, -iyz, izz]])


def box_inertia(m: float, w: float, l: float, h: float) -> np.ndarray:  # noqa: E741
    """Uniform box about its centroid, axes along the edges: diag(m/12 (l^2 + h^2), ...)."""
    m = check_positive("m", m, "kg")
    w = check_positive("w", w, "m")
    l = check_positive("l", l, "m")  # noqa: E741
    h = check_positive("h", h, "m")
    return np.diag([m / 12 * (l**2 + h**2), m / 12 * (w**2 + h**2), m / 12 * (w**2 + l**2)])


def rod_inertia_about_center(m: float, length: float) -> float:
    """Slender rod about an axis through its centre, perpendicular to it: m L^2 / 12."""
    m = check_positive("m", m, "kg")
    length = check_positive("length", length, "m")
    return m * length**2 / 12.0


def rod_inertia_about_end(m: float, length: float) -> float:
    """Slender rod about an axis through one end, perpendicular to it: m L^2 / 3."""
    m = check_positive("m", m, "kg")
    length = check_positive("length", length, "m")
    return m * length**2 / 3.0


def solid_cylinder_inertia(m: float, radius: float, height: float) -> np.ndarray:
    """Solid cylinder, axis along z, about its centroid: Izz = m r^2 / 2,
    Ixx = Iyy = m (3 r^2 + h^2) / 12."""
    m = check_positive("m", m, "kg")
    r = check_positive("radius", radius, "m")
    h = check_positive("height", height, "m")
    side = m * (3 * r**2 + h**2) / 12.0
    return np.diag([side, side, m * r**2 / 2.0])


def solid_sphere_inertia(m: float, radius: float) -> np.ndarray:
    """Solid sphere about its centre: 2/5 m r^2 about every axis."""
    m = check_positive("m", m, "kg")
    r = check_positive("radius", radius, "m")
    return np.eye(3) * (0.4 * m * r**2)


def parallel_axis(I_c: Any, m: float, d: Any) -> Any:
    """Parallel-axis theorem: inertia about a point displaced by d from the centroid.

    Tensor form: I = I_c + m (|d|^2 E - d d^T) for a 3x3 I_c and a 3-vector d. Scalar
    form (one axis): I = I_c + m d^2 for a number I_c and the axis distance d.
    """
    m = check_positive("m", m, "kg")
    if np.ndim(I_c) == 0:
        d_f = float(np.asarray(d, dtype=np.float64))
        if not np.isfinite(d_f) or not np.isfinite(float(I_c)):
            raise ValueError("I_c and d must be finite numbers")
        return float(I_c) + m * d_f**2
    tensor = _tensor(I_c, "I_c")
    dv = np.asarray(d, dtype=np.float64)
    if dv.shape != (3,) or not np.all(np.isfinite(dv)):
        raise ValueError(f"d must be a finite 3-vector (got shape {dv.shape})")
    return tensor + m * (float(dv @ dv) * np.eye(3) - np.outer(dv, dv))


def principal_axes(I: Any) -> tuple[np.ndarray, np.ndarray]:  # noqa: E741
    """Principal moments (ascending) and principal axes (columns) of a symmetric tensor."""
    tensor = _tensor(I)
    if not np.allclose(tensor, tensor.T, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(tensor).max())):
        raise ValueError("I must be symmetric")
    moments, axes = np.linalg.eigh(tensor)
    return moments, axes


def rotate_inertia(I: Any, R: Any) -> np.ndarray:  # noqa: E741
    """The tensor in a frame rotated by R (body axes -> new axes): R I R^T."""
    tensor = _tensor(I)
    rot = _tensor(R, "R")
    if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-9) or np.linalg.det(rot) < 0:
        raise ValueError("R must be a rotation matrix (orthonormal, det +1)")
    return rot @ tensor @ rot.T


def inertia_from_mesh(mesh: Any, m: float, frame: Any = None) -> np.ndarray:
    """Inertia tensor of a uniform solid mesh of mass m about the origin of ``frame``.

    ``frame`` is a 4x4 transform (identity if None): the tensor is taken about its
    origin, in its axes (trimesh ``moment_inertia_frame``). The density is set to
    m / volume. A mesh that is not watertight has no meaningful inertia: ValueError.
    """
    m = check_positive("m", m, "kg")
    if not getattr(mesh, "is_watertight", False):
        raise ValueError("mesh must be watertight (closed) to have a volume and an inertia")
    volume = float(mesh.volume)
    if not volume > 0.0:
        raise ValueError(f"mesh must enclose a positive volume (got {volume!r} m^3)")
    T = np.eye(4) if frame is None else np.asarray(frame, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError(f"frame must be a finite 4x4 transform (got shape {T.shape})")
    mesh = mesh.copy()
    mesh.density = m / volume
    return np.array(mesh.moment_inertia_frame(T), dtype=np.float64)


def box_inertia_from_mesh(m: float, w: float, l: float, h: float) -> np.ndarray:  # noqa: E741
    """Example 1's tensor computed by trimesh from a box mesh with a corner at the origin."""
    import trimesh

    m = check_positive("m", m, "kg")
    w = check_positive("w", w, "m")
    l = check_positive("l", l, "m")  # noqa: E741
    h = check_positive("h", h, "m")
    box = trimesh.creation.box(extents=(w, l, h))  # centred on the origin
    box.apply_translation((w / 2, l / 2, h / 2))  # now spans [0, w] x [0, l] x [0, h]
    return inertia_from_mesh(box, m)
