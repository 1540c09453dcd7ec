"""Arrow keys on a focused slider move the slider and leave the 3D view alone.

The camera is read from what the page itself reports: viser's viewer sends a
``ViewerCameraMessage`` over its websocket whenever the camera moves, so the test
records every camera pose the browser sends. As a control, the same key pressed with
nothing focused still turns the camera (the keyboard camera keeps working).
"""

from __future__ import annotations

import math
from typing import Any

import msgspec
from browser_support import read_state, slider_thumb, wait_for_state, wait_ready


class CameraLog:
    """Every camera pose (position and orientation) the page sends."""

    def __init__(self, page: Any) -> None:
        self.poses: list[tuple[tuple[float, ...], tuple[float, ...]]] = []
        page.on("websocket", lambda ws: ws.on("framesent", self._frame))

    def _frame(self, payload: Any) -> None:
        if not isinstance(payload, bytes | bytearray):
            return
        try:
            message = msgspec.msgpack.decode(payload)
        except msgspec.DecodeError:
            return
        if isinstance(message, dict) and message.get("type") == "ViewerCameraMessage":
            pose = (tuple(message["position"]), tuple(message["wxyz"]))
            self.poses.append(pose)


def _moved(poses: list[Any], since: int, reference: Any) -> bool:
    def far(a: tuple[float, ...], b: tuple[float, ...]) -> bool:
        return any(abs(x - y) > 1e-6 for x, y in zip(a, b, strict=True))

    return any(far(p[0], reference[0]) or far(p[1], reference[1]) for p in poses[since:])


def test_arrow_keys_on_a_slider_change_it_and_not_the_camera(
    browser_context: Any, app_server: Any
) -> None:
    page = browser_context.new_page()
    try:
        cameras = CameraLog(page)
        page.goto(app_server.url)
        wait_ready(page, timeout=180.0)  # the first page after start-up, on a busy machine
        page.get_by_test_id("key-guard").wait_for(state="attached", timeout=60_000)
        page.wait_for_timeout(1500)  # the first camera messages after load
        assert cameras.poses, "the page never reported its camera"
        settled = cameras.poses[-1]
        count = len(cameras.poses)
        before = read_state(page)

        thumb = slider_thumb(page, "θ1 (")
        thumb.focus()
        start = float(thumb.get_attribute("aria-valuenow"))
        for _ in range(6):
            page.keyboard.down("ArrowRight")
            page.wait_for_timeout(120)  # held long enough for the camera to move
            page.keyboard.up("ArrowRight")
        six = math.radians(start + 6.0)  # six 1° steps
        state = wait_for_state(page, lambda s: abs(s["q"][0] - six) < 1e-9, timeout=20.0)
        page.wait_for_timeout(800)
        assert float(thumb.get_attribute("aria-valuenow")) == start + 6.0
        assert state["q"][1] == before["q"][1]
        assert not _moved(cameras.poses, count, settled), "a slider key turned the camera"

        # control: with nothing focused, the same key still drives the camera
        page.evaluate("() => document.activeElement && document.activeElement.blur()")
        count = len(cameras.poses)
        page.keyboard.down("ArrowRight")
        page.wait_for_timeout(600)
        page.keyboard.up("ArrowRight")
        page.wait_for_timeout(800)
        assert _moved(cameras.poses, count, settled), "the keyboard camera no longer works"
        after = read_state(page)
        assert after["q"] == state["q"]  # ... and that key did not move the slider
    finally:
        page.close()
