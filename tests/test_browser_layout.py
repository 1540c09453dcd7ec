"""The 3D view frames the arm in the part of the canvas that no panel covers.

At 1024×768, 1280×800, 1920×1080 and in projector mode, in the arm view and the
free-body view: every known point of the scene, projected with the camera the
browser reports (``data-testid="view-frame"``), lies inside the canvas and outside
every panel's box. The points are the base, both joints and the tip (worked out
here from the page's own state), the free-body arrows' tips (here from
``link_wrenches`` and the page's N-per-metre scale), and every label the server
lays out with its pixel extent. "Fit view" (``data-testid="fit-view"``) frames again.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pytest
from browser_support import dismiss_notifications, launch_browser, open_app, read_state

from app.physics import ArmParams, link_wrenches

SIZES = [(1024, 768), (1280, 800), (1920, 1080)]


def _frame(page: Any) -> dict[str, Any]:
    el = page.get_by_test_id("view-frame")
    return {
        "count": int(el.get_attribute("data-count")),
        "camera": json.loads(el.get_attribute("data-camera")),
        "items": json.loads(el.get_attribute("data-items")),
    }


def _wait_framed(page: Any, after: int = 0) -> dict[str, Any]:
    page.wait_for_function(
        """(after) => { const el = document.querySelector('[data-testid=view-frame]');
            return el && +el.dataset.count > after && el.dataset.camera !== 'null'; }""",
        arg=after,
        timeout=120_000,
        polling=250,
    )
    page.wait_for_timeout(300)
    return _frame(page)


def _projector(camera: dict[str, Any]) -> Any:
    """World point -> canvas pixels (x right, y down) for a perspective camera."""
    eye = np.asarray(camera["position"], dtype=float)
    forward = np.asarray(camera["look_at"], dtype=float) - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, np.asarray(camera["up"], dtype=float))
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    w, h = camera["width"], camera["height"]
    f = 0.5 * h / math.tan(0.5 * camera["fov"])

    def project(p: Any) -> tuple[float, float]:
        d = np.asarray(p, dtype=float) - eye
        z = float(d @ forward)
        assert z > 0, "point behind the camera"
        return 0.5 * w + f * float(d @ right) / z, 0.5 * h - f * float(d @ up) / z

    return project


def _free_area(page: Any) -> tuple[dict[str, float], list[dict[str, float]]]:
    return page.evaluate(
        """() => {
          const box = r => ({x0: r.left, y0: r.top, x1: r.right, y1: r.bottom});
          const canvas = box(document.querySelector('canvas').getBoundingClientRect());
          const panels = [...document.querySelectorAll('.mantine-Paper-root')]
            .map(el => el.getBoundingClientRect())
            .filter(r => r.width > 150 && r.height > 150).map(box);
          return [canvas, panels];
        }"""
    )


def _check(page: Any, frame: dict[str, Any], extra: list[list[float]]) -> None:
    camera = frame["camera"]
    canvas, panels = _free_area(page)
    assert abs(camera["width"] - (canvas["x1"] - canvas["x0"])) <= 2
    assert abs(camera["height"] - (canvas["y1"] - canvas["y0"])) <= 2
    project = _projector(camera)
    problems = []
    points = [[*p, 0.0, 0.0, 0.0, 0.0] for p in extra] + frame["items"]
    for x, y, z, left, right, down, up in points:
        sx, sy = project((x, y, z))
        box = (canvas["x0"] + sx - left, canvas["y0"] + sy - up,
               canvas["x0"] + sx + right, canvas["y0"] + sy + down)  # fmt: skip
        inside = (
            box[0] >= canvas["x0"] - 0.5
            and box[2] <= canvas["x1"] + 0.5
            and box[1] >= canvas["y0"] - 0.5
            and box[3] <= canvas["y1"] + 0.5
        )
        covered = any(
            box[0] < p["x1"] and p["x0"] < box[2] and box[1] < p["y1"] and p["y0"] < box[3]
            for p in panels
        )
        if not inside or covered:
            problems.append((round(x, 3), round(y, 3), [round(b) for b in box]))
    assert not problems, f"outside the free canvas {canvas}: {problems[:6]}"


def _arm_points(state: dict[str, Any]) -> list[list[float]]:
    p = ArmParams(**state["params"])
    q1, q2 = state["q"]
    j2 = (p.l1 * math.cos(q1), p.l1 * math.sin(q1))
    tip = (j2[0] + p.l2 * math.cos(q1 + q2), j2[1] + p.l2 * math.sin(q1 + q2))
    return [[0.0, 0.0, 0.0], [j2[0], j2[1], 0.0], [tip[0], tip[1], 0.0], [0.0, -0.12, 0.0]]


def _arrow_tips(page: Any, state: dict[str, Any]) -> list[list[float]]:
    """Tips of the free-body force arrows (assembled view), from link_wrenches."""
    npm = float(page.get_by_test_id("fbd-scale").get_attribute("data-newton-per-metre"))
    wrenches = link_wrenches(ArmParams(**state["params"]), state["q"], state["qd"], state["qdd"])
    tips = []
    for w in wrenches:
        for point, force in (
            (w.p_joint, w.f_in),
            (w.p_end, w.f_out),
            (w.p_com, w.weight),
            (w.p_com, w.inertial_force),
        ):
            if float(np.linalg.norm(force)) > 1e-9:
                tips.append(
                    [float(point[0] + force[0] / npm), float(point[1] + force[1] / npm), 0.1]
                )
    return tips


@pytest.mark.parametrize(("width", "height"), SIZES)
def test_arm_labels_and_arrows_lie_in_the_free_canvas(
    playwright_instance: Any, app_server: Any, width: int, height: int
) -> None:
    context = launch_browser(playwright_instance, viewport={"width": width, "height": height})
    try:
        page = open_app(context, app_server.url)
        frame = _wait_framed(page)
        state = read_state(page)
        _check(page, frame, _arm_points(state))

        page.get_by_role("tab", name="Free body").click()
        page.get_by_label("3D view").click()
        page.get_by_role("option", name="Free-body diagrams").click()
        frame = _wait_framed(page, frame["count"])
        page.get_by_test_id("fbd-scale").wait_for(state="attached")
        _check(page, frame, _arm_points(state) + _arrow_tips(page, state))

        # Fit view frames again (the same scene, so the same view).
        count = frame["count"]
        page.get_by_test_id("fit-view").click()
        again = _wait_framed(page, count)
        _check(page, again, _arm_points(state) + _arrow_tips(page, state))
        dismiss_notifications(page)
    finally:
        context.close()


def test_projector_mode_keeps_the_arm_in_the_free_canvas(
    playwright_instance: Any, app_server: Any
) -> None:
    context = launch_browser(playwright_instance, viewport={"width": 1920, "height": 1080})
    try:
        page = open_app(context, app_server.url)
        frame = _wait_framed(page)
        page.get_by_label("Large text (projector mode)").check()
        frame = _wait_framed(page, frame["count"])
        state = read_state(page)
        _check(page, frame, _arm_points(state))
        page.get_by_role("tab", name="Free body").click()
        page.get_by_label("3D view").click()
        page.get_by_role("option", name="Free-body diagrams").click()
        frame = _wait_framed(page, frame["count"])
        _check(page, frame, _arm_points(state) + _arrow_tips(page, state))
    finally:
        context.close()
