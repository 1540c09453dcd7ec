"""Meshes of the arm, drawn to scale from the parameters (trimesh primitives).

Each builder returns a ``trimesh.Trimesh`` in the part's own frame; the scene view
sends vertices and faces with ``add_mesh_simple`` (one draw call per part, plain
standard material, no shadows). trimesh takes about a second to import, so this
module is imported after the server is already answering (see app/server.py).

Frames: a link lies along +x from its joint (x = 0) to its far end (x = l), in the
x-y plane of the arm, with its thickness along z.
"""

from __future__ import annotations

import numpy as np
import trimesh

__all__ = [
    "BASE_Z",
    "LINK_THICKNESS",
    "LINK_WIDTH",
    "LINK_Z",
    "base_mesh",
    "centroid_mesh",
    "joint_mesh",
    "link_mesh",
]

LINK_WIDTH = 0.06  # m, across the link in the arm's plane
LINK_THICKNESS = 0.03  # m, along z
LINK_Z = (0.0, 0.036)  # drawing depth of links 1 and 2: link 2 sits in front of link 1
BASE_Z = -0.05  # the pedestal sits behind link 1


def _join(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    """One mesh (one draw call) from several primitives."""
    joined = trimesh.util.concatenate(parts)
    assert isinstance(joined, trimesh.Trimesh)
    return joined


def link_mesh(length: float) -> trimesh.Trimesh:
    """A flat bar of ``length`` along +x with rounded ends centred on both joints."""
    length = float(length)
    radius = LINK_WIDTH / 2.0
    bar = trimesh.creation.box(extents=(length, LINK_WIDTH, LINK_THICKNESS))
    bar.apply_translation((length / 2.0, 0.0, 0.0))
    near = trimesh.creation.cylinder(radius=radius, height=LINK_THICKNESS, sections=24)
    far = near.copy()
    far.apply_translation((length, 0.0, 0.0))
    return _join([bar, near, far])


def joint_mesh(radius: float, height: float) -> trimesh.Trimesh:
    """A joint pin: a cylinder about the joint axis z, centred on z = 0."""
    return trimesh.creation.cylinder(radius=float(radius), height=float(height), sections=32)


def centroid_mesh(radius: float = 0.02) -> trimesh.Trimesh:
    """A small sphere marking a centroid C_i."""
    return trimesh.creation.icosphere(subdivisions=2, radius=float(radius))


def base_mesh(size: float = 0.12) -> trimesh.Trimesh:
    """The fixed base: a triangular pedestal with its apex at joint 1 and a ground bar.

    Drawn behind the arm (the caller places it at z = BASE_Z) so link 1 sweeps in front.
    """
    size = float(size)
    prism = trimesh.creation.cylinder(radius=size, height=0.04, sections=3)
    # trimesh puts the first corner on +x; turn it to +y, then move the apex to the origin.
    prism.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2.0, (0, 0, 1)))
    prism.apply_translation((0.0, -size, 0.0))
    ground = trimesh.creation.box(extents=(2.8 * size, 0.25 * size, 0.05))
    ground.apply_translation((0.0, -1.5 * size - 0.125 * size, 0.0))
    return _join([prism, ground])
