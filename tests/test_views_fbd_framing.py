"""Framing without a browser: the camera fit, the page's size report, the panel widths.

Expected values are worked out here with a pinhole camera written in this file.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.features.lecture.projector import PANEL_GAP_PX, PANEL_WIDTHS, panel_widths
from app.views.framing import MARGIN_PX, Item, fit_camera, parse_view_size


def _screen_box(items: list[Item], eye: tuple[float, float, float], w: int, h: int, fov: float):
    """Pixel box (x0, x1, y0, y1; y up) of the items seen from ``eye`` looking down -z."""
    f = 0.5 * h / math.tan(0.5 * fov)
    xs0, xs1, ys0, ys1 = [], [], [], []
    for x, y, z, left, right, down, up in items:
        depth = eye[2] - z
        sx, sy = 0.5 * w + f * (x - eye[0]) / depth, 0.5 * h + f * (y - eye[1]) / depth
        xs0.append(sx - left)
        xs1.append(sx + right)
        ys0.append(sy - down)
        ys1.append(sy + up)
    return min(xs0), max(xs1), min(ys0), max(ys1)


points = st.tuples(
    st.floats(-2.0, 2.0), st.floats(-2.0, 2.0), st.floats(0.0, 60.0), st.floats(0.0, 60.0)
)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(points, min_size=2, max_size=12),
    st.sampled_from([(439, 768), (568, 800), (1152, 1080), (930, 1080)]),
)
def test_the_fit_keeps_every_item_inside_the_view_and_fills_it(
    raw: list[tuple[float, float, float, float]], size: tuple[int, int]
) -> None:
    w, h = size
    items: list[Item] = [(x, y, 0.0, a, b, 0.5 * a, 0.5 * b) for x, y, a, b in raw]
    spread = max(abs(it[0] - jt[0]) + abs(it[1] - jt[1]) for it in items for jt in items)
    position, look_at = fit_camera(items, w, h, 0.7)
    assert look_at[:2] == position[:2] and look_at[2] == 0.0  # straight down -z
    x0, x1, y0, y1 = _screen_box(items, position, w, h, 0.7)
    tol = 0.5
    assert x0 >= MARGIN_PX - tol and x1 <= w - MARGIN_PX + tol
    assert y0 >= MARGIN_PX - tol and y1 <= h - MARGIN_PX + tol
    if spread > 0.05 and 0.6 < position[2] < 59.0:  # not clamped: one side is full
        full_x = (x1 - x0) >= (w - 2 * MARGIN_PX) - 1.0
        full_y = (y1 - y0) >= (h - 2 * MARGIN_PX) - 1.0
        assert full_x or full_y, (x0, x1, y0, y1, position)


def test_labels_wider_than_the_view_still_show_the_arm() -> None:
    arm: list[Item] = [(0.0, 0.0, 0.0, 0, 0, 0, 0), (1.4, 0.0, 0.0, 0, 0, 0, 0)]
    huge: list[Item] = [(0.7, 0.0, 0.0, 400.0, 400.0, 10.0, 10.0)]
    position, _ = fit_camera(arm + huge, 356, 768, 0.7)
    x0, x1, _y0, _y1 = _screen_box(arm, position, 356, 768, 0.7)
    assert x1 - x0 >= 356 - 2 * MARGIN_PX - 1.0  # the arm spans the view, not a dot


@pytest.mark.parametrize(
    ("text", "want"),
    [("1024 768", (1024, 768)), (" 356  768 ", (356, 768)), ("20000 8", (20000, 8))],
)
def test_the_page_size_report_is_read(text: str, want: tuple[int, int]) -> None:
    assert parse_view_size(text) == want


@pytest.mark.parametrize(
    "text",
    ["", "1024", "1024 768 1", "1e3 768", "-5 768", "20001 768", "7 768", "1024.5 768",
     "1024x768", "9" * 40, "NaN 768", "１０２４ 768"],
)  # fmt: skip
def test_anything_else_in_the_size_field_is_ignored(text: str) -> None:
    assert parse_view_size(text) is None


@pytest.mark.parametrize("on", [False, True])
def test_panel_widths_follow_the_window_within_bounds(on: bool) -> None:
    (_r, r_min, r_max), (_c, c_min, c_max) = PANEL_WIDTHS[on]
    last = (0, 0)
    for window in range(800, 2600, 40):
        readout, control = panel_widths(window, on)
        assert r_min <= readout <= r_max and c_min <= control <= c_max
        assert readout >= last[0] and control >= last[1]  # never narrower in a wider window
        last = (readout, control)
    assert panel_widths(None, on) == panel_widths(1920, on)


def test_a_small_screen_keeps_room_for_the_3d_view() -> None:
    readout, control = panel_widths(1024, False)
    assert 1024 - readout - control - PANEL_GAP_PX >= 0.4 * 1024
    assert panel_widths(1920, False) == (440, 320)  # what the app had at full HD
    assert panel_widths(1920, True) == (550, 440)
