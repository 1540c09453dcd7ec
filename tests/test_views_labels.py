"""Free-body labels in screen space: none overlaps another label or an arrow head.

The arm view and the drawing run on one real viser server (no browser) at the
default state, exploded, and in each of the six presets. Every label's box is
measured in screen pixels: its anchor point projected with the app's opening camera
(a perspective camera 5.2 m in front of the x-y plane, fov 0.7 rad, 800 px high),
and the pixel size viser gives a label of that font scale
(app.views.framing.label_item). The arm view's labels count while their handles
are shown (the free-body view hides C1 and C2 and lays out its own). Arrow heads
are the projected cones of the drawn arrows: the tip, and the base's rim
head_length back from it. tests/test_browser_layout_labels.py checks the same in
Chromium, with the text measured by the browser.
"""

from __future__ import annotations

import math
from typing import Any

import pytest
import viser

from app.features.fbd import FbdView, preset_state, with_exploded, with_mode
from app.physics.interpretation import PRESETS
from app.server import CAMERA_FOV_RAD, CAMERA_LOOK_AT, CAMERA_POSITION
from app.state import ArmState, recompute
from app.views.framing import label_item
from app.views.scene import LINK1, LINK2, ArmSceneView, arm_label_places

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
def views(server: viser.ViserServer) -> tuple[ArmSceneView, FbdView]:
    return ArmSceneView(server.scene, ArmState.default()), FbdView(server.scene, reach=1.4)


_ARM_LABEL_PATHS = {
    "C1": (f"{LINK1}/c1_label",),
    "C2": (f"{LINK2}/c2_label", LINK2),
    "θ2": (f"{LINK1}/theta2_label",),
}


def _arm_label_shown(arm: ArmSceneView, text: str) -> bool:
    """Whether the arm view shows its label ``text`` (it and its parents visible)."""
    paths = _ARM_LABEL_PATHS.get(text.split(" ")[0], ())
    return all(bool(arm.handles[path].visible) for path in paths)


def _head(tail: Any, tip: Any, radius: float, length: float) -> Box:
    """The screen box of an arrow's head: its tip and the rim of its cone's base."""
    dx, dy = tip[0] - tail[0], tip[1] - tail[1]
    n = math.hypot(dx, dy) or 1.0
    back = min(length, n)
    bx, by = tip[0] - back * dx / n, tip[1] - back * dy / n
    px, py = -dy / n * radius, dx / n * radius
    pts = [_project(*tip), _project(bx + px, by + py, tip[2]), _project(bx - px, by - py, tip[2])]
    return (min(p[0] for p in pts), min(p[1] for p in pts),
            max(p[0] for p in pts), max(p[1] for p in pts))  # fmt: skip


def _states() -> list[tuple[str, ArmState]]:
    base = ArmState.default()
    out = [
        ("default", with_mode(base, "fbd")),
        ("exploded", with_exploded(with_mode(base, "fbd"), True)),
    ]
    out += [(preset, preset_state(base, preset)) for preset in PRESETS]
    return out


@pytest.mark.parametrize(("name", "state"), _states(), ids=[n for n, _s in _states()])
def test_no_label_overlaps_a_label_or_an_arrow_head(
    views: tuple[ArmSceneView, FbdView], name: str, state: Any
) -> None:
    arm, view = views
    derived = recompute(state)
    arm.update(state, derived, None)
    view.update(state, derived, None)
    items = view.drawn_items()
    assert items, "nothing drawn"
    labels: list[tuple[str, Box]] = []
    heads: list[tuple[str, Box]] = []
    for path, points, label in items:
        if label is not None:
            (x, y, z), anchor, text, font = label
            labels.append((f"{path} {text!r}", _box(x, y, z, anchor, text, font)))
        if len(points) == 2 and not path.endswith("legend"):  # a straight arrow
            node = view.node(path)
            heads.append((path, _head(*points, node.head_radius, node.head_length)))
    for x, y, anchor, text in arm_label_places(state.params, state.q):
        if _arm_label_shown(arm, text):
            labels.append((f"arm {text!r}", _box(x, y, 0.0, anchor, text, 1.0)))
    # C1 and C2 are named in every state: by the arm view or by this view's tags.
    shown = {text.split("'")[1] for text, _b in labels if "_tag" in text or "arm" in text}
    assert {"C1", "C2"} <= shown, shown
    problems = []
    for i, (a_name, a) in enumerate(labels):
        for b_name, b in labels[i + 1 :]:
            if _overlap(a, b) > 1.0:  # more than one square pixel
                problems.append(f"{a_name} overlaps {b_name}")
        for h_name, h in heads:
            if _overlap(a, h) > 1.0 and not h_name.startswith(a_name.split()[0]):
                problems.append(f"{a_name} covers the head of {h_name}")
    assert not problems, f"{name}: " + "; ".join(problems)
