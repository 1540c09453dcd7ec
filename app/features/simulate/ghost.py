"""``GhostArm``: the translucent arm at the reference q_r(t), created once and then moved."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import viser

from app.features.simulate.constants import _GHOST_COLOUR, _GHOST_OPACITY, _GHOST_WIDEN, _GHOST_Z
from app.physics import ArmParams


def _wxyz(angle: float) -> tuple[float, float, float, float]:
    return (math.cos(angle / 2.0), 0.0, 0.0, math.sin(angle / 2.0))


class GhostArm:
    """The reference arm: two translucent links, created once, then only moved.

    The second link starts at joint 2 of the reference, p_j2 = l1 (cos q_r1, sin q_r1);
    link meshes are made again only when a link length changes.
    """

    def __init__(self, scene: viser.SceneApi, params: ArmParams) -> None:
        self._scene = scene
        self._lengths: tuple[float, float] | None = None
        self.handles: dict[str, Any] = {}
        self._build(params.l1, params.l2)
        self.handles["/sim/ghost/label"] = scene.add_label(
            "/sim/ghost/label",
            "reference q_r(t)",
            position=(0.0, 0.0, 0.0),
            anchor="center-left",
            visible=False,
        )
        self.visible = False

    def _build(self, l1: float, l2: float) -> None:
        from app.views import meshes  # trimesh: imported after the server answers

        old = self._lengths or (None, None)
        for i, length in ((1, l1), (2, l2)):
            if old[i - 1] == length:
                continue
            name = f"/sim/ghost/link{i}"
            previous = self.handles.get(name)
            mesh = meshes.link_mesh(length)
            self.handles[name] = self._scene.add_mesh_simple(
                name,
                np.asarray(mesh.vertices, dtype=np.float32),
                np.asarray(mesh.faces, dtype=np.uint32),
                color=_GHOST_COLOUR,
                opacity=_GHOST_OPACITY,
                cast_shadow=False,
                receive_shadow=False,
                scale=(1.0, _GHOST_WIDEN, 1.0),
                position=previous.position
                if previous is not None
                else (0.0, 0.0, meshes.LINK_Z[i - 1] + _GHOST_Z),
                wxyz=previous.wxyz if previous is not None else (1.0, 0.0, 0.0, 0.0),
                visible=previous.visible if previous is not None else False,
            )
        self._lengths = (l1, l2)

    def show(self, params: ArmParams, q_ref: tuple[float, float] | None) -> None:
        """Put the ghost at ``q_ref`` (rad), or hide it when ``q_ref`` is None."""
        from app.views import meshes

        if self._lengths != (params.l1, params.l2):
            self._build(params.l1, params.l2)
        h = self.handles
        visible = q_ref is not None
        if visible != self.visible:
            for handle in h.values():
                handle.visible = visible
            self.visible = visible
        if q_ref is None:
            return
        phi1, phi2 = q_ref[0], q_ref[0] + q_ref[1]
        x2, y2 = params.l1 * math.cos(phi1), params.l1 * math.sin(phi1)
        h["/sim/ghost/link1"].wxyz = _wxyz(phi1)
        h["/sim/ghost/link2"].position = (x2, y2, meshes.LINK_Z[1] + _GHOST_Z)
        h["/sim/ghost/link2"].wxyz = _wxyz(phi2)
        reach = params.l2 + 0.06  # just beyond the tip, along link 2
        h["/sim/ghost/label"].position = (
            x2 + reach * math.cos(phi2),
            y2 + reach * math.sin(phi2),
            0.1,
        )
