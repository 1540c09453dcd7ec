"""Line colours on the real canvas: a line shows the palette's colour (headless Chromium).

viser's canvas treats a line node's colours as linear light and tone-maps them, so a
colour sent as it is shows paler (app.viser_compat.colour). Here a bare viser server
draws thick lines of every colour the app gives its lines, each sent through
``line_rgb``, plus two lines sent unchanged; the screenshot must hold a patch of each
palette colour, and the unchanged lines must show the washed-out colour the model of
the canvas predicts (so the model, and the need for it, are both checked).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from browser_support import dismiss_notifications

from app.features.robot.scene import ARROW_KINDS, AXIS_COLOUR, SKELETON_COLOUR
from app.views.palette import GHOST_COLOUR, TERM_COLOURS, hex_rgb
from app.viser_compat import TESTED
from app.viser_compat.colour import line_rgb, line_rgbs, shown_by_line

WANTED = sorted(
    {
        *(colour for colour, _ in ARROW_KINDS.values()),
        *(TERM_COLOURS[t] for t in ("inertial", "coupling", "centripetal", "coriolis")),
        SKELETON_COLOUR,
        AXIS_COLOUR,
        GHOST_COLOUR,
    }
)
RAW = [(140, 81, 10), (128, 128, 128)]  # sent unchanged
TOLERANCE = 10  # per channel, of 255
# the canvas cannot show #E69F00's zero blue next to its red: it shows (230, 159, 32)
TOLERANCES = {"#E69F00": 34}
MIN_PIXELS = 300  # a line is about 30 x 120 pixels


# What headless Chromium showed for lines sent unchanged (sent -> shown), measured with
# viser 1.1.1 on a white background: the data the model of the canvas was fitted to.
MEASURED = [
    ((8, 8, 8), (33, 33, 33)),
    ((16, 16, 16), (60, 60, 60)),
    ((32, 32, 32), (101, 101, 101)),
    ((64, 64, 64), (152, 152, 152)),
    ((128, 128, 128), (197, 197, 197)),
    ((192, 192, 192), (216, 216, 216)),
    ((255, 255, 255), (226, 226, 226)),
    ((58, 143, 208), (163, 203, 218)),
    ((27, 94, 154), (114, 178, 205)),
    ((140, 81, 10), (204, 170, 67)),
    ((213, 94, 0), (226, 181, 45)),
    ((204, 121, 167), (219, 195, 210)),
    ((0, 114, 178), (70, 191, 211)),
    ((230, 159, 0), (226, 209, 73)),
]


def test_the_model_of_the_canvas_matches_what_it_showed() -> None:
    for sent, shown in MEASURED:
        model = shown_by_line(np.array(sent)).astype(int)
        assert np.abs(model - np.array(shown)).max() <= 1, (sent, shown, model)


def test_line_rgb_undoes_the_canvas_within_its_gamut() -> None:
    rng = np.random.default_rng(7)
    wanted = rng.integers(0, 256, size=(3000, 3))
    shown = shown_by_line(line_rgbs(wanted)).astype(int)
    # the canvas reaches colours of modest saturation up to about 220 a channel
    inside = (wanted.max(axis=1) <= 220) & (np.ptp(wanted, axis=1) <= 80)
    assert inside.sum() > 300
    assert np.abs(shown[inside] - wanted[inside]).max() <= 5
    # the palette's line colours: sent unchanged they show 70-110 off, compensated <= 32
    for colour in WANTED:
        rgb = np.array(hex_rgb(colour))
        plain = np.abs(shown_by_line(rgb).astype(int) - rgb).max()
        fixed = np.abs(shown_by_line(line_rgbs(rgb)).astype(int) - rgb).max()
        assert fixed <= min(32, plain // 2), (colour, plain, fixed)


def _count_near(image: np.ndarray, rgb: tuple[int, int, int], tolerance: int = TOLERANCE) -> int:
    return int((np.abs(image - np.array(rgb)).max(axis=2) <= tolerance).sum())


def _shows(image: np.ndarray, colour: str) -> bool:
    return _count_near(image, hex_rgb(colour), TOLERANCES.get(colour, TOLERANCE)) >= MIN_PIXELS


@pytest.mark.skipif(not TESTED, reason="the compensation is for the pinned viser only")
def test_lines_show_the_palette_colours(browser_context: Any, server: Any) -> None:
    import io

    from PIL import Image

    handles = []
    rows = [(line_rgb(hex_rgb(c)), False) for c in WANTED] + [(c, True) for c in RAW]
    for k, (rgb, _raw) in enumerate(rows):
        y = 1.5 - 0.25 * k
        points = np.array([[[-1.6, y, 0.0], [-0.6, y, 0.0]]], dtype=np.float32)
        handles.append(
            server.scene.add_line_segments(
                f"/colour_test/l{k}",
                points,
                np.array([[rgb, rgb]], dtype=np.uint8),
                thickness=16.0,
                thickness_units="screen",
            )
        )

    @server.on_client_connect
    def _frame(client: Any) -> None:
        client.camera.position = (-1.1, -0.1, 6.5)
        client.camera.look_at = (-1.1, -0.1, 0.0)
        client.camera.up_direction = (0.0, 1.0, 0.0)

    page = browser_context.new_page()
    try:
        page.goto(f"http://127.0.0.1:{server.get_port()}/")
        page.wait_for_selector("canvas", timeout=60_000)
        dismiss_notifications(page)
        image = np.zeros((1, 1, 3), dtype=int)
        # software WebGL may take a few frames: wait until every line is drawn
        for _ in range(60):
            page.wait_for_timeout(500)
            shot = page.screenshot()
            image = np.asarray(Image.open(io.BytesIO(shot)).convert("RGB")).astype(int)
            if all(_shows(image, c) for c in WANTED):
                break
        for colour in WANTED:
            assert _shows(image, colour), (
                f"{colour}: the canvas does not show it for line_rgb({colour})"
            )
        for raw in RAW:
            predicted = tuple(int(v) for v in shown_by_line(np.array(raw)))
            assert _count_near(image, predicted) >= MIN_PIXELS, (raw, predicted)
            # and that washed-out colour is far from the one sent
            assert max(abs(a - b) for a, b in zip(predicted, raw, strict=True)) > 40
    finally:
        page.close()
        for handle in handles:
            handle.remove()
