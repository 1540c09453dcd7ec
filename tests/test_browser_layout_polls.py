"""The presenter's poll histogram is readable: one row per option, its text across the
panel and a bar with the count under it, in Chromium at the widths the panel has
(270 px on a small screen, 320 px, 440 px in projector mode, with its style sheet).

The HTML and style sheets are the app's own (``histogram_html``, ``POLL_CSS``,
``PROJECTOR_CSS``), laid out by the browser inside a box as wide as the panel.
"""

from __future__ import annotations

import html
from typing import Any

import pytest
from browser_support import launch_browser

from app.features.lecture.polls import POLL_CSS, histogram_html, typed_poll
from app.features.lecture.projector import PROJECTOR_CSS
from app.features.lecture.store import Poll

OPTIONS = [
    "The inertial torque H11 θ̈1 of link 1",
    "Coriolis: −2h θ̇1 θ̇2, which vanishes when either joint is still",
    "Gravity",
    "The centripetal term −h θ̇2², from link 2 swinging about joint 2",
]


def _poll() -> Poll:
    text, question_html, options, correct = typed_poll(
        "Which term is zero at rest?", "\n".join(OPTIONS), "B"
    )
    return Poll(3, 1, "typed", text, question_html, options, correct, "revealed")  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def page(playwright_instance: Any) -> Any:
    context = launch_browser(playwright_instance)
    try:
        yield context.new_page()
    finally:
        context.close()


def _layout(page: Any, width: int, projector: bool, counts: list[int]) -> list[dict[str, Any]]:
    body = histogram_html(_poll(), counts, show_correct=True)
    css = POLL_CSS + (PROJECTOR_CSS if projector else "")
    # The panel: a Mantine paper of this width holding the presenter's card.
    page.set_content(
        f"<!doctype html><html><head><meta charset=utf-8>{css}</head><body style='margin:0'>"
        f"<div class='mantine-Paper-root' style='width:{width}px'><div class='rdl-poll'>"
        f"{body}</div></div></body></html>"
    )
    return page.evaluate(
        """() => [...document.querySelectorAll('[data-testid^=poll-row-]')].map(row => {
            const box = el => { const r = el.getBoundingClientRect();
                                return {x0: r.left, x1: r.right, y0: r.top, y1: r.bottom}; };
            const text = row.querySelector('.rdl-htext');
            const lineHeight = parseFloat(getComputedStyle(text).lineHeight);
            return {row: box(row), text: box(text), lines: text.getBoundingClientRect().height
                    / lineHeight, track: box(row.querySelector('.rdl-htrack')),
                    bar: box(row.querySelector('.rdl-bar')),
                    count: box(row.querySelector('[data-testid^=poll-count-]')),
                    countText: row.querySelector('[data-testid^=poll-count-]').textContent,
                    words: text.textContent, correct: row.dataset.correct,
                    panel: box(document.querySelector('.rdl-poll'))};
        })"""
    )


@pytest.mark.parametrize(
    ("width", "projector"), [(270, False), (320, False), (440, True)], ids=["270", "320", "proj"]
)
def test_each_option_is_one_row_with_its_text_across_the_panel(
    page: Any, width: int, projector: bool
) -> None:
    counts = [4, 9, 0, 2]
    rows = _layout(page, width, projector, counts)
    assert len(rows) == len(OPTIONS)
    for k, row in enumerate(rows):
        panel = row["panel"]
        inner = panel["x1"] - panel["x0"]
        # The text uses the panel's width: no narrow column.
        assert row["text"]["x1"] - row["text"]["x0"] >= 0.85 * inner, (k, row)
        # A long option wraps onto few lines: one at most per 30 characters at 270 px.
        assert row["lines"] <= max(1.05, len(OPTIONS[k]) / 30 + 1.05), (k, row)
        assert html.unescape(row["words"]).startswith("ABCD"[k] + " " + OPTIONS[k][:10])
        # Rows follow one another; the bar and its count lie under the text, side by side.
        if k:
            assert row["row"]["y0"] >= rows[k - 1]["row"]["y1"] - 0.5
        for part in ("track", "count"):
            assert row[part]["y0"] >= row["text"]["y1"] - 0.5, (k, part, row)
            assert row[part]["x1"] <= panel["x1"] + 0.5
        assert row["count"]["x0"] >= row["track"]["x1"] - 0.5
        assert abs(
            (row["count"]["y0"] + row["count"]["y1"]) - (row["track"]["y0"] + row["track"]["y1"])
        ) <= 2 * (row["count"]["y1"] - row["count"]["y0"])
        assert row["countText"] == str(counts[k])
        # Bars in proportion to the counts (the biggest fills its track).
        track = row["track"]["x1"] - row["track"]["x0"]
        assert track >= 0.5 * inner
        bar = row["bar"]["x1"] - row["bar"]["x0"]
        assert abs(bar - track * counts[k] / max(counts)) <= 1.5, (k, bar, track)
    assert [r["correct"] for r in rows] == ["0", "1", "0", "0"]
