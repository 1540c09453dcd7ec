"""Meshes of the arm, drawn to scale from the parameters (trimesh primitives).

Each builder returns a ``trimesh.Trimesh`` in the part's own frame; the scene view
sends the assemblies (parts that move together, coloured per vertex) as binary
glTF, one draw call each, without shadows. trimesh takes about a second to import, so this
module is imported after the server is already answering (see app/server.py).

Frames: a link lies along +x from its joint (x = 0) to its far end (x = l), in the
x-y plane of the arm, with its thickness along z.
"""

from __future__ import annotations

import json
import struct

import numpy as np
import trimesh

__all__ = [
    "BASE_Z",
    "GRID_COLOURS",
    "GRID_LINE_WIDTH",
    "LINK_THICKNESS",
    "LINK_WIDTH",
    "LINK_Z",
    "ROUND_SECTIONS",
    "base_mesh",
    "centroid_mesh",
    "glb_bytes",
    "grid_mesh",
    "joint_mesh",
    "link_mesh",
]

LINK_WIDTH = 0.06  # m, across the link in the arm's plane
LINK_THICKNESS = 0.03  # m, along z
LINK_Z = (0.0, 0.036)  # drawing depth of links 1 and 2: link 2 sits in front of link 1
BASE_Z = -0.05  # the pedestal sits behind link 1
# Round parts: 16 sides keep a 42 mm pin within 0.8 mm of a true circle (a sixth of
# a pixel at the initial zoom). Under software WebGL every triangle costs frame time,
# and the whole scene is drawn again in every frame after a slider move.
ROUND_SECTIONS = 16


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
    near = trimesh.creation.cylinder(radius=radius, height=LINK_THICKNESS, sections=ROUND_SECTIONS)
    far = near.copy()
    far.apply_translation((length, 0.0, 0.0))
    return _join([bar, near, far])


def joint_mesh(radius: float, height: float) -> trimesh.Trimesh:
    """A joint pin: a cylinder about the joint axis z, centred on z = 0."""
    return trimesh.creation.cylinder(
        radius=float(radius), height=float(height), sections=ROUND_SECTIONS
    )


def centroid_mesh(radius: float = 0.02) -> trimesh.Trimesh:
    """A small sphere marking a centroid C_i (80 faces: it is about 8 px across)."""
    return trimesh.creation.icosphere(subdivisions=1, radius=float(radius))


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


# --------------------------------------------------------------------------- assemblies
# Under software WebGL every draw call has a noticeable fixed cost, and the whole
# scene is drawn again after every slider move. So the parts that move together
# are merged into one mesh each, coloured per vertex: the base with joint 1, link 1
# with C1 and joint 2, link 2 with C2.

LINK_COLOURS = ((150, 162, 178), (196, 180, 152))
JOINT_COLOUR = (55, 58, 66)
BASE_COLOUR = (120, 120, 128)
CENTROID_COLOUR = (25, 25, 25)
JOINT2_Z = 0.018  # joint 2's pin spans both links
CENTROID_RADIUS = 0.02


def _coloured(mesh: trimesh.Trimesh, rgb: tuple[int, int, int]) -> trimesh.Trimesh:
    # glTF vertex colours are linear; convert from sRGB so the colours look as chosen.
    linear = [round(255 * (c / 255.0) ** 2.2) for c in rgb]
    mesh.visual = trimesh.visual.ColorVisuals(
        mesh, vertex_colors=np.tile([*linear, 255], (len(mesh.vertices), 1))
    )
    return mesh


def _placed(mesh: trimesh.Trimesh, at: tuple[float, float, float]) -> trimesh.Trimesh:
    mesh.apply_translation(at)
    return mesh


def base_assembly() -> trimesh.Trimesh:
    """The pedestal (behind the arm) and the pin of joint 1, in the world frame."""
    return _join(
        [
            _coloured(_placed(base_mesh(), (0.0, 0.0, BASE_Z)), BASE_COLOUR),
            _coloured(joint_mesh(0.042, 0.08), JOINT_COLOUR),
        ]
    )


def link1_assembly(l1: float, lc1: float) -> trimesh.Trimesh:
    """Link 1 in its own frame: the bar, C1 at (lc1, 0) and the pin of joint 2 at (l1, 0)."""
    front = LINK_Z[0] + LINK_THICKNESS / 2.0
    return _join(
        [
            _coloured(_placed(link_mesh(l1), (0.0, 0.0, LINK_Z[0])), LINK_COLOURS[0]),
            _coloured(_placed(centroid_mesh(CENTROID_RADIUS), (lc1, 0.0, front)), CENTROID_COLOUR),
            _coloured(_placed(joint_mesh(0.036, 0.1), (l1, 0.0, JOINT2_Z)), JOINT_COLOUR),
        ]
    )


def link2_assembly(l2: float, lc2: float) -> trimesh.Trimesh:
    """Link 2 in its own frame (origin at joint 2): the bar and C2 at (lc2, 0)."""
    front = LINK_Z[1] + LINK_THICKNESS / 2.0
    return _join(
        [
            _coloured(_placed(link_mesh(l2), (0.0, 0.0, LINK_Z[1])), LINK_COLOURS[1]),
            _coloured(_placed(centroid_mesh(CENTROID_RADIUS), (lc2, 0.0, front)), CENTROID_COLOUR),
        ]
    )


GRID_COLOURS = ((232, 232, 236), (204, 204, 210))  # cell lines, section lines
GRID_LINE_WIDTH = 0.005  # m: about one pixel at the initial zoom


def grid_mesh(
    half: float, cell: float, section: float, width: float = GRID_LINE_WIDTH
) -> trimesh.Trimesh:
    """A square grid in the x-y plane as thin flat strips (two triangles per line).

    Strips rather than viser line segments: under software WebGL every line segment
    is an instance with a fixed cost in every frame, while a mesh of any number of
    strips is one plain draw call. Section lines lie 1 mm in front of cell lines so
    the crossings do not flicker.
    """
    n = round(half / cell)
    every = round(section / cell)
    w = width / 2.0
    vertices: list[tuple[float, float, float]] = []
    colours: list[tuple[int, int, int]] = []
    for k in range(-n, n + 1):
        t = k * cell
        major = k % every == 0
        z = 0.001 if major else 0.0
        rgb = GRID_COLOURS[1 if major else 0]
        for x0, y0, x1, y1 in ((t - w, -half, t + w, half), (-half, t - w, half, t + w)):
            vertices += [(x0, y0, z), (x1, y0, z), (x1, y1, z), (x0, y1, z)]
            colours += [rgb] * 4
    quads = np.arange(len(vertices), dtype=np.int64).reshape(-1, 4)
    faces = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    mesh = trimesh.Trimesh(np.asarray(vertices), faces, process=False)
    linear = [[round(255 * (c / 255.0) ** 2.2) for c in rgb] + [255] for rgb in colours]
    mesh.visual = trimesh.visual.ColorVisuals(mesh, vertex_colors=np.asarray(linear))
    return mesh


def glb_bytes(mesh: trimesh.Trimesh, *, unlit: bool = False) -> bytes:
    """The mesh as binary glTF with normals, vertex colours and a matte material.

    trimesh writes no material for vertex-coloured meshes, and glTF's default one is
    fully metallic (dark without an environment map), so a dielectric material is
    added to the JSON chunk. ``unlit`` shows the vertex colours as they are
    (KHR_materials_unlit) on both sides of each face, for flat drawings such as the
    grid.
    """
    data = mesh.export(file_type="glb", include_normals=not unlit)
    assert isinstance(data, bytes)
    json_length = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20 : 20 + json_length])
    doc["materials"] = [{"pbrMetallicRoughness": {"metallicFactor": 0.0, "roughnessFactor": 0.65}}]
    if unlit:
        doc["materials"][0]["extensions"] = {"KHR_materials_unlit": {}}
        doc["materials"][0]["doubleSided"] = True
        doc["extensionsUsed"] = sorted({*doc.get("extensionsUsed", []), "KHR_materials_unlit"})
    for m in doc["meshes"]:
        for primitive in m["primitives"]:
            primitive["material"] = 0
    text = json.dumps(doc, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)  # chunks are 4-byte aligned
    rest = data[20 + json_length :]
    body = struct.pack("<I4s", len(text), b"JSON") + text + rest
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body
