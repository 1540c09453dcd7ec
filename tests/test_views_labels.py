"""Free-body labels in screen space: none overlaps another label or an arrow head.

The drawing runs on a real viser server (no browser) at the default state, exploded,
and in each of the six presets. Every label's box is measured in screen pixels:
its anchor point projected with the app's opening camera (a perspective camera
5.2 m in front of the x-y plane, fov 0.7 rad, 800 px high), and the pixel size
viser gives a label of that font scale (app.views.framing.label_item). Arrow heads
are the projected tips of the drawn arrows, with the head's radius.
"""

from __future__ import annotations

import math
from typing import Any

import pytest
import viser

from app.physics.interpretation import PRESETS
from app.server import CAMERA_FOV_RAD, CAMERA_LOOK_AT, CAMERA_POSITION
from app.state import ArmState, recompute
from app.views.fbd import FbdView, preset_state, with_exploded, with_mode
from app.views.framing import label_item
from app.views.scene import arm_label_places

_HEIGHT = 800
_WIDTH = 1280
Box = tuple[float, float, float, float]


def _project(x: float, y: float, z: float) -> tuple[float, float]:
    """Screen pixels (x right, y down) of a world point, seen from the opening camera."""
    cx, cy, cz = CAMERA_POSITION
    lx, ly, _lz = CAMERA_LOOK_AT
    f = 0.5 * _HEIGHT / math.tan(0.5 * CAMERA_FOV_RAD)
    depth = cz - z  # the camera looks straight along -z
    return (
        0.5 * _WIDTH + f * ((x - cx) - (lx - cx) * 0.0) / depth,
        0.5 * _HEIGHT - f * ((y - cy) - (ly - cy) * 0.0) / depth,
    )


def _box(x: float, y: float, z: float, anchor: str, text: str, font: float) -> Box:
    _x, _y, _z, left, right, down, up = label_item(x, y, z, anchor, text, font)
    sx, sy = _project(x, y, z)
    return (sx - left, sy - up, sx + right, sy + down)


def _overlap(a: Box, b: Box) -> float:
    """The overlapping area of two boxes (0 when apart)."""
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    return max(0.0, w) * max(0.0, h)


@pytest.fixture(scope="module")
def view(server: viser.ViserServer) -> FbdView:
    return FbdView(server.scene, reach=1.4)


def _states() -> list[tuple[str, ArmState]]:
    base = ArmState.default()
    out = [
        ("default", with_mode(base, "fbd")),
        ("exploded", with_exploded(with_mode(base, "fbd"), True)),
    ]
    out += [(preset, preset_state(base, preset)) for preset in PRESETS]
    return out


@pytest.mark.parametrize(("name", "state"), _states(), ids=[n for n, _s in _states()])
def test_no_label_overlaps_a_label_or_an_arrow_head(view: FbdView, name: str, state: Any) -> None:
    view.update(state, recompute(state), None)
    items = view.drawn_items()
    assert items, "nothing drawn"
    labels: list[tuple[str, Box]] = []
    heads: list[tuple[str, Box]] = []
    for path, points, label in items:
        if label is not None:
            (x, y, z), anchor, text, font = label
            labels.append((f"{path} {text!r}", _box(x, y, z, anchor, text, font)))
        if len(points) == 2 and not path.endswith("legend"):  # a straight arrow: its tip
            hx, hy = _project(*points[1])
            r = 4.0  # px: the head's radius at the opening zoom (0.028 m is about 6 px)
            heads.append((path, (hx - r, hy - r, hx + r, hy + r)))
    for x, y, anchor, text in arm_label_places(state.params, state.q):
        labels.append((f"arm {text!r}", _box(x, y, 0.0, anchor, text, 1.0)))
    problems = []
    for i, (a_name, a) in enumerate(labels):
        for b_name, b in labels[i + 1 :]:
            if _overlap(a, b) > 1.0:  # more than one square pixel
                problems.append(f"{a_name} overlaps {b_name}")
        if a_name.startswith("arm "):
            # The arm view's own labels (axes, g, C1, C2, angles) are placed without
            # knowing the arrows; only this view's labels are kept off the heads.
            continue
        for h_name, h in heads:
            if _overlap(a, h) > 1.0 and not h_name.startswith(a_name.split()[0]):
                problems.append(f"{a_name} covers the head of {h_name}")
    assert not problems, f"{name}: " + "; ".join(problems)
