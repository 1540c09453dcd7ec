"""Inertia tensors: Example 1 in closed form and from trimesh, shapes, parallel axis."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

from app.physics import (
    box_inertia,
    box_inertia_about_corner,
    box_inertia_from_mesh,
    inertia_from_mesh,
    parallel_axis,
    principal_axes,
    rod_inertia_about_center,
    rod_inertia_about_end,
    rotate_inertia,
    solid_cylinder_inertia,
    solid_sphere_inertia,
)

sizes = st.floats(0.05, 3.0)


def test_example_1_by_hand() -> None:
    m, w, l, h = 6.0, 1.0, 2.0, 3.0  # noqa: E741
    expected = np.array(
        [
            [m / 3 * (l**2 + h**2), -m / 4 * w * l, -m / 4 * h * w],
            [-m / 4 * w * l, m / 3 * (w**2 + h**2), -m / 4 * h * l],
            [-m / 4 * h * w, -m / 4 * h * l, m / 3 * (l**2 + w**2)],
        ]
    )
    np.testing.assert_allclose(box_inertia_about_corner(m, w, l, h), expected)


@settings(max_examples=30, deadline=None)
@given(st.floats(0.1, 20.0), sizes, sizes, sizes)
def test_closed_form_equals_trimesh(m, w, l, h) -> None:  # noqa: E741
    closed = box_inertia_about_corner(m, w, l, h)
    mesh = box_inertia_from_mesh(m, w, l, h)
    np.testing.assert_allclose(mesh, closed, rtol=1e-9, atol=1e-12 * m)


def test_corner_tensor_is_the_centroidal_one_moved_by_the_parallel_axis_theorem() -> None:
    m, w, l, h = 2.0, 0.4, 0.7, 1.1  # noqa: E741
    corner = parallel_axis(box_inertia(m, w, l, h), m, [-w / 2, -l / 2, -h / 2])
    np.testing.assert_allclose(corner, box_inertia_about_corner(m, w, l, h), rtol=1e-12)
    # the scalar form: a rod about its end from the rod about its centre
    assert parallel_axis(rod_inertia_about_center(3.0, 2.0), 3.0, 1.0) == pytest.approx(
        rod_inertia_about_end(3.0, 2.0)
    )


def test_principal_moments_are_the_eigenvalues() -> None:
    tensor = box_inertia_about_corner(2.0, 0.5, 1.0, 1.5)
    moments, axes = principal_axes(tensor)
    np.testing.assert_allclose(np.sort(moments), np.sort(np.linalg.eigvals(tensor).real))
    for k in range(3):  # I a = lambda a for each principal axis
        np.testing.assert_allclose(tensor @ axes[:, k], moments[k] * axes[:, k], atol=1e-12)
    np.testing.assert_allclose(axes.T @ tensor @ axes, np.diag(moments), atol=1e-12)
    # about the centroid the edges are the principal axes
    moments_c, _ = principal_axes(box_inertia(2.0, 0.5, 1.0, 1.5))
    np.testing.assert_allclose(
        np.sort(moments_c), np.sort(np.diag(box_inertia(2.0, 0.5, 1.0, 1.5)))
    )


def test_rotated_box_gives_R_I_RT() -> None:
    m, w, l, h = 1.5, 0.3, 0.8, 0.5  # noqa: E741
    R = trimesh.transformations.rotation_matrix(0.7, [1.0, 2.0, -0.5])[:3, :3]
    box = trimesh.creation.box(extents=(w, l, h))
    T = np.eye(4)
    T[:3, :3] = R
    rotated = box.copy()
    rotated.apply_transform(T)
    about_centroid = inertia_from_mesh(rotated, m)
    np.testing.assert_allclose(about_centroid, rotate_inertia(box_inertia(m, w, l, h), R),
                               atol=1e-12)  # fmt: skip


def test_common_shapes_match_trimesh() -> None:
    m = 2.5
    cyl = trimesh.creation.cylinder(radius=0.2, height=0.9, sections=256)
    np.testing.assert_allclose(inertia_from_mesh(cyl, m), solid_cylinder_inertia(m, 0.2, 0.9),
                               rtol=2e-3, atol=1e-12)  # fmt: skip
    sphere = trimesh.creation.icosphere(subdivisions=5, radius=0.3)
    np.testing.assert_allclose(inertia_from_mesh(sphere, m), solid_sphere_inertia(m, 0.3),
                               rtol=2e-3, atol=1e-12)  # fmt: skip
    assert rod_inertia_about_center(3.0, 2.0) == pytest.approx(1.0)
    assert rod_inertia_about_end(3.0, 2.0) == pytest.approx(4.0)


def test_open_mesh_and_bad_sizes_are_rejected() -> None:
    box = trimesh.creation.box(extents=(1, 1, 1))
    open_box = trimesh.Trimesh(vertices=box.vertices, faces=box.faces[:-2], process=False)
    with pytest.raises(ValueError, match="watertight"):
        inertia_from_mesh(open_box, 1.0)
    with pytest.raises(ValueError, match=r"^w must be > 0 m \(got -1.0\)"):
        box_inertia_about_corner(1.0, -1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match=r"^m must be > 0 kg"):
        box_inertia_from_mesh(0.0, 1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="rotation"):
        rotate_inertia(np.eye(3), np.diag([1.0, 1.0, -1.0]))
