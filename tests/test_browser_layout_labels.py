"""No label covers another label or an arrow head, in Chromium, in screen space.

In the free-body view at the default state, exploded, and in each of the six
presets (at 1280×800, and in projector mode at 1920×1080): every label the page
draws is boxed as viser's renderer draws it, with the text measured by the page's
own canvas, and every straight arrow's head is boxed from its tip and the rim of
its cone. Positions are the scene as the page was sent it and the camera as it
reported it (tests/test_browser_layout.py has the machinery and says how).
"""

from __future__ import annotations

import json
from typing import Any

import pytest
from test_browser_layout import (
    SceneWire,
    Screen,
    frame_count,
    head_box,
    label_box,
    opened,
    overlap,
    page_boxes,
    settle,
    show_free_body,
    text_metrics,
    wait_reframed,
)

from app.features.fbd import PRESET_BUTTONS
from app.physics.interpretation import PRESETS

MIN_OVERLAP_PX2 = 1.0  # boxes that share more than one square pixel overlap


def _mode(page: Any) -> str:
    return str(json.loads(page.get_by_test_id("state").get_attribute("data-mode")))


def crowding(page: Any, wire: SceneWire) -> list[str]:
    """Every label that overlaps another label or an arrow head other than its own."""
    canvas, _panels = page_boxes(page)
    assert wire.camera is not None
    screen = Screen(wire.camera, canvas)
    labels = wire.labels()
    metrics = text_metrics(page, [(text, scale) for _n, _p, _a, text, scale in labels])
    boxes = [
        (name, text, label_box(screen(p), anchor, width, line))
        for (name, p, anchor, text, _s), (width, line) in zip(labels, metrics, strict=True)
    ]
    heads = [
        (name, head_box(screen, tail, tip, r, length))
        for name, tail, tip, r, length in wire.arrows()
    ]
    problems = []
    for i, (a_name, a_text, a) in enumerate(boxes):
        for b_name, b_text, b in boxes[i + 1 :]:
            if overlap(a, b) > MIN_OVERLAP_PX2:
                problems.append(f"{a_text!r} ({a_name}) overlaps {b_text!r} ({b_name})")
        for h_name, h in heads:
            own = a_name == h_name + "/label"
            if not own and overlap(a, h) > MIN_OVERLAP_PX2:
                problems.append(f"{a_text!r} ({a_name}) covers the head of {h_name}")
    return problems


def _walk(page: Any, wire: SceneWire, what: str) -> list[str]:
    """Default, exploded and each preset; the problems found in each."""
    found = []
    count = frame_count(page)
    show_free_body(page)
    wait_reframed(page, count)
    settle(page, wire)
    names = [n for n, *_ in wire.labels()]
    assert sum("/fbd/" in n for n in names) >= 8, names  # the free-body labels are there
    found += [f"{what} default: {p}" for p in crowding(page, wire)]

    count = frame_count(page)
    page.get_by_label("Exploded (links apart)").check()
    wait_reframed(page, count)
    settle(page, wire)
    found += [f"{what} exploded: {p}" for p in crowding(page, wire)]

    for preset in PRESETS:
        text, _colour = PRESET_BUTTONS[preset]
        count = frame_count(page)
        page.get_by_role("button", name=text).click()
        wait_reframed(page, count)
        settle(page, wire)
        assert _mode(page) == f"interpretation:{preset}"
        names = [n for n, *_ in wire.labels()]
        assert any(n.startswith(f"/interp/{preset}/") for n in names), names
        found += [f"{what} {preset}: {p}" for p in crowding(page, wire)]
    return found


def test_no_label_overlaps_a_label_or_an_arrow_head(
    playwright_instance: Any, app_server: Any
) -> None:
    with opened(playwright_instance, app_server.url, 1280, 800) as (page, wire):
        settle(page, wire)
        problems = _walk(page, wire, "1280x800")
    assert not problems, "; ".join(problems)


@pytest.mark.parametrize("size", [(1920, 1080)], ids=["1920"])
def test_no_label_overlaps_in_projector_mode(
    playwright_instance: Any, app_server: Any, size: tuple[int, int]
) -> None:
    with opened(playwright_instance, app_server.url, *size) as (page, wire):
        settle(page, wire)
        count = frame_count(page)
        page.get_by_label("Large text (projector mode)").check()
        wait_reframed(page, count)
        settle(page, wire)
        problems = _walk(page, wire, "projector")
    assert not problems, "; ".join(problems)
