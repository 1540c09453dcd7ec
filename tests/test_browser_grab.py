"""Grab the arm in headless Chromium: drag the tip's handle with the real mouse.

The handle is found on screen from the camera the page itself reports (viser's
``ViewerCameraMessage``: position, orientation, vertical field of view, image size),
projected here with a pinhole model. The expected joint angles come from forward
kinematics written out in this file, not from app.physics.ik.
"""

from __future__ import annotations

import math
from typing import Any

import msgspec
from browser_support import read_state, slider_thumb, wait_for_state, wait_ready

TIP_SCALE = 0.22  # the tip handle's size in m (app/views/grab.py)
HANDLE_Z = 0.08


def tip(l1: float, l2: float, q1: float, q2: float) -> tuple[float, float]:
    return (
        l1 * math.cos(q1) + l2 * math.cos(q1 + q2),
        l1 * math.sin(q1) + l2 * math.sin(q1 + q2),
    )


class Camera:
    """The last camera the page sent, and the canvas's box on the page."""

    def __init__(self, page: Any) -> None:
        self.message: dict[str, Any] | None = None
        page.on("websocket", lambda ws: ws.on("framesent", self._frame))

    def _frame(self, payload: Any) -> None:
        if not isinstance(payload, bytes | bytearray):
            return
        try:
            message = msgspec.msgpack.decode(payload)
        except msgspec.DecodeError:
            return
        if isinstance(message, dict) and message.get("type") == "ViewerCameraMessage":
            self.message = message

    def straight(self) -> bool:
        """Whether the last camera the page reported looks straight down -z."""
        if self.message is None:
            return False
        w, a, b, c = self.message["wxyz"]
        return abs(abs(a) - 1.0) < 1e-6 and abs(w) < 1e-6 and abs(b) < 1e-6 and abs(c) < 1e-6

    def wait_straight(self, page: Any, timeout_s: float = 30.0) -> None:
        """Wait until the page reports the app's framed view: on a loaded machine the
        camera may still be moving there when the page first shows."""
        for _ in range(int(timeout_s / 0.1)):
            if self.straight():
                return
            page.wait_for_timeout(100)
        raise AssertionError(f"the camera never settled on the framed view: {self.message}")

    def project(self, box: dict[str, float], x: float, y: float, z: float) -> tuple[float, float]:
        """Page pixel of the world point (x, y, z); the view looks straight down -z."""
        m = self.message
        assert m is not None
        # the camera looks along -z with x right and y up in the world (the app's view)
        assert self.straight(), m["wxyz"]
        cx, cy, cz = m["position"]
        focal = 0.5 * box["height"] / math.tan(m["fov"] / 2.0)
        depth = cz - z
        return (
            box["x"] + box["width"] / 2.0 + focal * (x - cx) / depth,
            box["y"] + box["height"] / 2.0 - focal * (y - cy) / depth,
        )

    def pixels_per_m(self, box: dict[str, float], z: float) -> float:
        m = self.message
        assert m is not None
        return 0.5 * box["height"] / math.tan(m["fov"] / 2.0) / (m["position"][2] - z)


def drag_tip(page: Any, camera: Camera, x0: float, y0: float, move: tuple[float, float]) -> None:
    """Press on the tip handle's x-y square at (x0, y0) and drag it by ``move`` (m)."""
    camera.wait_straight(page)
    box = page.evaluate(
        "() => { const r = document.querySelector('canvas').getBoundingClientRect();"
        " return {x: r.x, y: r.y, width: r.width, height: r.height}; }"
    )
    sx, sy = camera.project(box, x0, y0, HANDLE_Z)
    per_m = camera.pixels_per_m(box, HANDLE_Z)
    # the handle's x-y plane square sits a quarter of its size up and right of its centre
    offset = 0.24 * TIP_SCALE * per_m
    grab = (sx + offset, sy - offset)
    page.mouse.move(*grab)
    page.wait_for_timeout(300)
    page.mouse.down()
    for k in range(1, 21):
        page.mouse.move(grab[0] + per_m * move[0] * k / 20, grab[1] - per_m * move[1] * k / 20)
        page.wait_for_timeout(40)
    page.mouse.up()


def test_dragging_the_tip_moves_the_arm_by_inverse_kinematics(
    browser_context: Any, app_server: Any
) -> None:
    page = browser_context.new_page()
    try:
        camera = Camera(page)
        page.goto(app_server.url)
        wait_ready(page, timeout=180.0)
        page.wait_for_timeout(2500)
        start = read_state(page)
        p = start["params"]
        move = (-0.35, -0.2)  # m, toward joint 1 and down: still within reach
        x0, y0 = tip(p["l1"], p["l2"], *start["q"])
        target = (x0 + move[0], y0 + move[1])

        def reached(s: dict[str, Any]) -> bool:
            x, y = tip(p["l1"], p["l2"], *s["q"])
            return math.hypot(x - target[0], y - target[1]) < 0.01

        # On a loaded machine the handle may not be drawn yet, or the view may still be
        # settling, when a drag lands, and the first mouse moves of a drag can go by
        # before the handle takes hold: a drag that moved nothing, or that left the tip
        # short of the target, is tried again from where the tip is then, toward the
        # same target, with the camera the page reports (at most three drags).
        for attempt in range(3):
            before = read_state(page)
            x0, y0 = tip(p["l1"], p["l2"], *before["q"])
            drag_tip(page, camera, x0, y0, (target[0] - x0, target[1] - y0))
            try:
                wait_for_state(page, lambda s, b=before: s["q"] != b["q"], timeout=6.0)
                wait_for_state(page, reached, timeout=10.0)
                break
            except TimeoutError:
                assert attempt < 2, ("three drags of the tip's handle missed", read_state(page))
                page.wait_for_timeout(2000)

        page.wait_for_timeout(500)
        state = read_state(page)
        assert reached(state), (state["q"], target)
        assert math.sin(state["q"][1]) * math.sin(start["q"][1]) > 0  # the elbow stayed on its side
        assert state["qd"] == start["qd"] and state["params"] == p
        shown = float(slider_thumb(page, "θ1 (").get_attribute("aria-valuenow"))
        assert abs(shown - math.degrees(state["q"][0])) <= 0.5 + 1e-9  # the slider followed
        shown2 = float(slider_thumb(page, "θ2 (").get_attribute("aria-valuenow"))
        assert abs(shown2 - math.degrees(state["q"][1])) <= 0.5 + 1e-9
    finally:
        page.close()
