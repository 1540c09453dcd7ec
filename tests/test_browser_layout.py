"""The 3D view frames the arm in the part of the canvas that no panel covers.

At 1024×768, 1280×800 and 1920×1080, in projector mode, after a window resize and
after "Fit view" (``data-testid="fit-view"``): the arm, every label the browser
draws and every free-body arrow lie inside the canvas and outside every panel.

Everything is measured from what the browser itself sent and was sent:

- the camera is the page's last ``ViewerCameraMessage`` (position, orientation,
  vertical field of view, image size), taken once it has stopped changing;
- the base, both joints and the tip come from forward kinematics written out here,
  with the q and the lengths the page's state element shows;
- the labels and arrows are the scene as the server sent it to this page (the
  websocket's messages decoded here: each node's props, pose and visibility, and its
  parents' poses), so a label's anchor point is where the browser puts it;
- a label's box is what viser 1.1.1's label renderer draws (label/labelLayout.ts):
  the text measured by the page's own canvas in the font viser uses, 12 px ×
  font_screen_scale, with a padding of 0.2 line heights, placed by its anchor;
- the panels are the page's docked panel boxes (``.mantine-Paper-root``).
"""

from __future__ import annotations

import contextlib
import json
import math
import tempfile
from collections.abc import Iterator
from typing import Any

import msgspec
import numpy as np
import pytest
import zstandard
from browser_support import (
    CHROMIUM_ARGS,
    CHROMIUM_PATH,
    dismiss_notifications,
    launch_browser,
    read_state,
    wait_ready,
)

SIZES = [(1024, 768), (1280, 800), (1920, 1080)]
LABEL_FONT = ", ".join(  # viser 1.1.1, label/GlyphAtlas.ts
    [
        "-apple-system",
        "BlinkMacSystemFont",
        '"Segoe UI"',
        '"Roboto"',
        '"Helvetica Neue"',
        "Arial",
        "sans-serif",
    ]
)
EDGE_PX = 1.0  # what a box may stick out over the canvas's edge (rounding)

Box = tuple[float, float, float, float]


# ----------------------------------------------------------------------------- the wire


class SceneWire:
    """The scene as one page was sent it: every node's props, pose and visibility."""

    def __init__(self, page: Any) -> None:
        self.nodes: dict[str, dict[str, Any]] = {}
        self.camera: dict[str, Any] | None = None
        self.camera_changes = 0
        self.windows = 0  # windows of messages received so far
        self._zstd = zstandard.ZstdDecompressor()
        page.on("websocket", self._socket)

    def _socket(self, ws: Any) -> None:
        ws.on("framereceived", self._received)
        ws.on("framesent", self._sent)

    def _sent(self, payload: Any) -> None:
        if not isinstance(payload, bytes | bytearray):
            return
        with contextlib.suppress(msgspec.DecodeError):
            message = msgspec.msgpack.decode(payload)
            if isinstance(message, dict) and message.get("type") == "ViewerCameraMessage":
                if message != self.camera:
                    self.camera_changes += 1
                self.camera = message

    def _received(self, payload: Any) -> None:
        if not isinstance(payload, bytes | bytearray):
            return
        raw = bytes(payload)
        size = int.from_bytes(raw[0:8], "little")
        compressed = int.from_bytes(raw[8:16], "little")
        window = msgspec.msgpack.decode(
            self._zstd.decompress(raw[16 : 16 + compressed], max_output_size=size)
        )
        buffers = []
        offset = 16 + compressed
        for length in window.get("binaryBufferLengths", ()):
            offset += -offset % 8
            buffers.append(raw[offset : offset + length])
            offset += length
        for message in window.get("messages", ()):
            self._apply(_resolve(message, buffers))
        self.windows += 1

    def _apply(self, m: dict[str, Any]) -> None:
        kind, name = m.get("type", ""), m.get("name")
        if not isinstance(name, str) or not name:
            return
        if "props" in m and kind.endswith("Message") and "virtual" in m:
            old = self.nodes.get(name, {})
            self.nodes[name] = {
                "type": kind,
                "props": dict(m["props"]),
                "position": old.get("position", (0.0, 0.0, 0.0)),
                "wxyz": old.get("wxyz", (1.0, 0.0, 0.0, 0.0)),
                "visible": old.get("visible", True),
            }
            return
        node = self.nodes.setdefault(
            name,
            {
                "type": "",
                "props": {},
                "position": (0.0, 0.0, 0.0),
                "wxyz": (1.0, 0.0, 0.0, 0.0),
                "visible": True,
            },
        )
        if kind == "SetPositionMessage":
            node["position"] = tuple(m["position"])
        elif kind == "SetOrientationMessage":
            node["wxyz"] = tuple(m["wxyz"])
        elif kind == "SetSceneNodeVisibilityMessage":
            node["visible"] = bool(m["visible"])
        elif kind == "SceneNodeUpdateMessage":
            node["props"].update(m.get("updates", {}))
        elif kind == "RemoveSceneNodeMessage":
            self.nodes.pop(name, None)

    # ------------------------------------------------------------------ the scene

    def shown(self, name: str) -> bool:
        """The node and every parent are visible."""
        parts = name.split("/")
        for k in range(2, len(parts) + 1):
            node = self.nodes.get("/".join(parts[:k]))
            if node is not None and not node["visible"]:
                return False
        return True

    def to_world(self, name: str, local: Any) -> np.ndarray:
        """A point in node ``name``'s frame, in the world (its pose and its parents')."""
        p = np.asarray(local, dtype=float)
        parts = name.split("/")
        for k in range(len(parts), 1, -1):
            node = self.nodes.get("/".join(parts[:k]))
            if node is None:
                continue
            p = _rotate(node["wxyz"], p) + np.asarray(node["position"], dtype=float)
        return p

    def labels(self) -> list[tuple[str, np.ndarray, str, str, float]]:
        """(name, world anchor point, anchor, text, font scale) of every label on screen."""
        out = []
        for name, node in self.nodes.items():
            props = node["props"]
            if node["type"] != "LabelMessage" or not props.get("text") or not self.shown(name):
                continue
            out.append(
                (
                    name,
                    self.to_world(name, (0.0, 0.0, 0.0)),
                    str(props["anchor"]),
                    str(props["text"]),
                    float(props["font_screen_scale"]),
                )
            )
        return out

    def arrows(self) -> list[tuple[str, np.ndarray, np.ndarray, float, float]]:
        """(name, world tail, world tip, head radius, head length) of every arrow on screen."""
        out = []
        for name, node in self.nodes.items():
            if node["type"] != "ArrowMessage" or not self.shown(name):
                continue
            props = node["props"]
            points = np.asarray(props["points"], dtype=float).reshape(-1, 2, 3)
            scale = props.get("scale", 1.0)
            scale = float(scale) if isinstance(scale, int | float) else 1.0
            for tail, tip in points:
                out.append(
                    (
                        name,
                        self.to_world(name, tail * scale),
                        self.to_world(name, tip * scale),
                        float(props["head_radius"]) * scale,
                        float(props["head_length"]) * scale,
                    )
                )
        return out


def _resolve(value: Any, buffers: list[bytes]) -> Any:
    if isinstance(value, dict):
        if "__binary_index" in value and "dtype" in value:
            return np.frombuffer(buffers[value["__binary_index"]], dtype=np.dtype(value["dtype"]))
        return {k: _resolve(v, buffers) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_resolve(v, buffers) for v in value]
    return value


def _rotate(wxyz: Any, p: np.ndarray) -> np.ndarray:
    w, x, y, z = (float(c) for c in wxyz)
    q = np.array([x, y, z])
    return p + 2.0 * np.cross(q, np.cross(q, p) + w * p)


# ----------------------------------------------------------------------------- camera


class Screen:
    """World points to page pixels through the page's camera (a pinhole model)."""

    def __init__(self, camera: dict[str, Any], canvas: dict[str, float]) -> None:
        self.canvas = canvas
        eye = np.asarray(camera["position"], dtype=float)
        look = np.asarray(camera["look_at"], dtype=float)
        forward = (look - eye) / np.linalg.norm(look - eye)
        right = np.cross(forward, np.asarray(camera["up_direction"], dtype=float))
        right /= np.linalg.norm(right)
        self.eye, self.forward, self.right = eye, forward, right
        self.up = np.cross(right, forward)
        self.focal = 0.5 * canvas["height"] / math.tan(0.5 * float(camera["fov"]))

    def __call__(self, p: Any) -> tuple[float, float]:
        d = np.asarray(p, dtype=float) - self.eye
        depth = float(d @ self.forward)
        assert depth > 0, f"{p} is behind the camera"
        c = self.canvas
        return (
            c["x"] + 0.5 * c["width"] + self.focal * float(d @ self.right) / depth,
            c["y"] + 0.5 * c["height"] - self.focal * float(d @ self.up) / depth,
        )


def label_box(
    at: tuple[float, float], anchor: str, text_px: float, line_px: float, lines: int = 1
) -> Box:
    """The page box of a label's background (viser 1.1.1, label/labelLayout.ts)."""
    pad = 0.2 * line_px
    w, h = text_px + pad, line_px * lines + pad
    vertical, _, horizontal = anchor.partition("-")
    x0 = {"left": 0.0, "right": -w}.get(horizontal, -0.5 * w)
    y0 = {"top": 0.0, "bottom": -h}.get(vertical, -0.5 * h)  # page y grows downwards
    return (at[0] + x0, at[1] + y0, at[0] + x0 + w, at[1] + y0 + h)


def head_box(screen: Screen, tail: np.ndarray, tip: np.ndarray, r: float, length: float) -> Box:
    """The page box around an arrow's head: its tip and the rim of its cone's base."""
    axis = tip - tail
    n = float(np.linalg.norm(axis))
    if n < 1e-9:
        pts = [screen(tip)]
    else:
        u = axis / n
        base = tip - min(length, n) * u
        side = np.cross(u, screen.forward)
        side = side / (float(np.linalg.norm(side)) or 1.0)
        pts = [screen(tip), screen(base + r * side), screen(base - r * side)]
    xs, ys = [p[0] for p in pts], [p[1] for p in pts]
    return (min(xs), min(ys), max(xs), max(ys))


def overlap(a: Box, b: Box) -> float:
    """Area shared by two boxes (0 when apart)."""
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    return max(0.0, w) * max(0.0, h)


# ----------------------------------------------------------------------------- the page


def text_metrics(page: Any, texts: list[tuple[str, float]]) -> list[tuple[float, float]]:
    """(text width, line height) in px of each (text, font scale), measured as viser does."""
    return page.evaluate(
        """([texts, font]) => {
            const ctx = document.createElement('canvas').getContext('2d');
            return texts.map(([text, scale]) => {
                ctx.font = `${12 * scale}px ${font}`;
                const m = ctx.measureText('Mg');
                const line = (m.fontBoundingBoxAscent ?? 9.6 * scale)
                           + (m.fontBoundingBoxDescent ?? 3 * scale);
                return [ctx.measureText(text).width, line];
            });
        }""",
        [[[t, s] for t, s in texts], LABEL_FONT],
    )


def page_boxes(page: Any) -> tuple[dict[str, float], list[Box]]:
    """The canvas's box and the boxes of the panels beside or over it."""
    return page.evaluate(
        """() => {
            const r = document.querySelector('canvas').getBoundingClientRect();
            const panels = [...document.querySelectorAll('.mantine-Paper-root')]
              .map(el => el.getBoundingClientRect())
              .filter(b => b.width > 100 && b.height > 100)
              .map(b => [b.left, b.top, b.right, b.bottom]);
            return [{x: r.left, y: r.top, width: r.width, height: r.height}, panels];
        }"""
    )


def settle(page: Any, wire: SceneWire, timeout_ms: float = 90_000) -> None:
    """Wait until the page's camera has stopped changing and the server has stopped
    sending (1.5 s without a new camera report or window), with the camera reporting
    the canvas's proportions, after the app framed the view at least once."""
    page.wait_for_function(
        "() => +(document.querySelector('[data-testid=view-frame]')?.dataset.count ?? 0) > 0",
        timeout=timeout_ms,
    )
    waited, quiet = 0.0, 0.0
    seen: tuple[int, int] = (-1, -1)
    while waited < timeout_ms:
        page.wait_for_timeout(250)
        waited += 250
        canvas, _panels = page_boxes(page)
        cam = wire.camera
        # The camera reports device pixels (fewer while viser lowers its resolution
        # under load): its image has the canvas's proportions.
        fits = cam is not None and canvas["height"] > 0 and cam["image_height"] > 0
        if fits:
            ratio = cam["image_width"] / cam["image_height"]
            fits = abs(ratio - canvas["width"] / canvas["height"]) <= 0.01 * ratio
        now = (wire.camera_changes, wire.windows)
        if now != seen or not fits:
            seen, quiet = now, 0.0
            continue
        quiet += 250
        if quiet >= 1500:
            return
    raise AssertionError("the camera never settled")


def arm_points(page: Any) -> list[tuple[str, np.ndarray]]:
    """Base, joints and tip, by forward kinematics from the page's state."""
    state = read_state(page)
    p = state["params"]
    q1, q2 = state["q"]
    j2 = np.array([p["l1"] * math.cos(q1), p["l1"] * math.sin(q1), 0.0])
    tip = j2 + np.array([p["l2"] * math.cos(q1 + q2), p["l2"] * math.sin(q1 + q2), 0.0])
    return [("joint 1", np.zeros(3)), ("joint 2", j2), ("tip", tip)]


def shown_boxes(page: Any, wire: SceneWire) -> tuple[Screen, list[tuple[str, Box]]]:
    """Every drawn thing to keep in the free canvas, as page boxes."""
    canvas, _panels = page_boxes(page)
    assert wire.camera is not None
    screen = Screen(wire.camera, canvas)
    out: list[tuple[str, Box]] = []
    for name, p in arm_points(page):
        x, y = screen(p)
        out.append((name, (x, y, x, y)))
    labels = wire.labels()
    metrics = text_metrics(page, [(text, scale) for _n, _p, _a, text, scale in labels])
    for (name, p, anchor, text, _scale), (width, line) in zip(labels, metrics, strict=True):
        out.append((f"label {text!r} ({name})", label_box(screen(p), anchor, width, line)))
    for name, tail, tip, r, length in wire.arrows():
        x, y = screen(tail)
        out.append((f"arrow {name} tail", (x, y, x, y)))
        out.append((f"arrow {name} head", head_box(screen, tail, tip, r, length)))
    return screen, out


def check_free(page: Any, wire: SceneWire, what: str) -> int:
    """Assert every drawn thing lies in the canvas and off every panel; return the count."""
    canvas, panels = page_boxes(page)
    _screen, boxes = shown_boxes(page, wire)
    c = (canvas["x"], canvas["y"], canvas["x"] + canvas["width"], canvas["y"] + canvas["height"])
    problems = []
    for name, b in boxes:
        if b[0] < c[0] - EDGE_PX or b[1] < c[1] - EDGE_PX or b[2] > c[2] + EDGE_PX:
            problems.append(f"{name} {[round(v) for v in b]} leaves the canvas {c}")
        elif b[3] > c[3] + EDGE_PX:
            problems.append(f"{name} {[round(v) for v in b]} leaves the canvas {c}")
        for panel in panels:
            if overlap(b, tuple(panel)) > 0.0 or (
                b[0] == b[2] and panel[0] < b[0] < panel[2] and panel[1] < b[1] < panel[3]
            ):
                problems.append(f"{name} {[round(v) for v in b]} is under a panel {panel}")
    assert not problems, f"{what}: " + "; ".join(problems[:8])
    return len(boxes)


@contextlib.contextmanager
def opened(
    playwright: Any, url: str, width: int, height: int, density: float = 1.0
) -> Iterator[tuple[Any, SceneWire]]:
    """A page on the app in a window of this size (CSS px) and pixel density."""
    if density == 1.0:
        context = launch_browser(playwright, viewport={"width": width, "height": height})
    else:  # a high-density screen: the camera reports twice the CSS pixels
        context = playwright.chromium.launch_persistent_context(
            tempfile.mkdtemp(prefix="rdl-chromium-"),
            executable_path=CHROMIUM_PATH,
            headless=True,
            args=CHROMIUM_ARGS,
            viewport={"width": width, "height": height},
            device_scale_factor=density,
        )
    try:
        page = context.new_page()
        wire = SceneWire(page)
        page.goto(url)
        wait_ready(page, timeout=180.0)
        dismiss_notifications(page)
        yield page, wire
    finally:
        context.close()


def show_free_body(page: Any) -> None:
    page.get_by_role("tab", name="Free body").click()
    page.get_by_label("3D view").click()
    page.get_by_role("option", name="Free-body diagrams").click()
    page.wait_for_function(
        "() => document.querySelector('[data-testid=fbd-scale]') !== null", timeout=30_000
    )


def frame_count(page: Any) -> int:
    return int(page.get_by_test_id("view-frame").get_attribute("data-count"))


def wait_reframed(page: Any, after: int) -> None:
    page.wait_for_function(
        "(n) => +document.querySelector('[data-testid=view-frame]').dataset.count > n",
        arg=after,
        timeout=60_000,
    )


# ----------------------------------------------------------------------------- tests


CASES = [(w, h, 1.0) for w, h in SIZES] + [(1280, 800, 2.0)]


@pytest.mark.parametrize(
    ("width", "height", "density"),
    CASES,
    ids=[f"{w}x{h}" + ("@2x" if d != 1.0 else "") for w, h, d in CASES],
)
def test_arm_labels_and_arrows_lie_in_the_free_canvas(
    playwright_instance: Any, app_server: Any, width: int, height: int, density: float
) -> None:
    with opened(playwright_instance, app_server.url, width, height, density) as (page, wire):
        settle(page, wire)
        canvas, panels = page_boxes(page)
        # Two docked panels leave the 3D view at least 40% of the window.
        assert len(panels) >= 2, panels
        assert canvas["width"] >= 0.4 * width, (canvas, panels)
        names = [text for _n, _p, _a, text, _s in wire.labels()]
        assert {"C1", "C2", "x", "y"} <= set(names), names
        check_free(page, wire, f"arm view at {width}x{height}")

        count = frame_count(page)
        show_free_body(page)
        wait_reframed(page, count)
        settle(page, wire)
        n = check_free(page, wire, f"free-body view at {width}x{height}")
        assert len(wire.arrows()) >= 6 and n > 20

        # Exploded: link 2 moves away from joint 2, and the view frames it again.
        count = frame_count(page)
        page.get_by_label("Exploded (links apart)").check()
        wait_reframed(page, count)
        settle(page, wire)
        check_free(page, wire, f"exploded free-body view at {width}x{height}")

        # Fit view frames again after the student has moved the camera away.
        canvas, _ = page_boxes(page)
        page.mouse.move(canvas["x"] + canvas["width"] / 2, canvas["y"] + canvas["height"] / 2)
        page.mouse.wheel(0, -1500)  # zoom in until the drawing spills over the edges
        page.wait_for_timeout(800)
        count = frame_count(page)
        page.get_by_test_id("fit-view").click()
        wait_reframed(page, count)
        settle(page, wire)
        check_free(page, wire, f"after Fit view at {width}x{height}")


def test_a_resized_window_is_framed_again(playwright_instance: Any, app_server: Any) -> None:
    with opened(playwright_instance, app_server.url, 1920, 1080) as (page, wire):
        settle(page, wire)
        show_free_body(page)
        settle(page, wire)
        check_free(page, wire, "free-body view at 1920x1080")
        wide, _ = page_boxes(page)
        page.set_viewport_size({"width": 1024, "height": 768})
        settle(page, wire)
        small, _ = page_boxes(page)
        assert small["width"] >= 0.4 * 1024, small  # the panels narrowed with the window
        assert small["width"] < wide["width"]
        check_free(page, wire, "free-body view resized to 1024x768")


@pytest.mark.parametrize(("width", "height"), [(1920, 1080), (1280, 800)], ids=["1920", "1280"])
def test_projector_mode_keeps_everything_in_the_free_canvas(
    playwright_instance: Any, app_server: Any, width: int, height: int
) -> None:
    with opened(playwright_instance, app_server.url, width, height) as (page, wire):
        settle(page, wire)
        count = frame_count(page)
        page.get_by_label("Large text (projector mode)").check()
        wait_reframed(page, count)
        settle(page, wire)
        scales = [scale for _n, _p, _a, _t, scale in wire.labels()]
        assert scales and min(scales) * 12.0 >= 16.0 - 1e-9, scales  # labels ≥ 16 px
        check_free(page, wire, f"projector mode, arm view at {width}x{height}")
        count = frame_count(page)
        show_free_body(page)
        wait_reframed(page, count)
        settle(page, wire)
        check_free(page, wire, f"projector mode, free-body view at {width}x{height}")
        doc = json.dumps(sorted(t for _n, _p, _a, t, _s in wire.labels()), ensure_ascii=False)
        assert "N·m" in doc  # the moment labels are among the checked ones
