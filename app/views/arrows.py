"""Arrow and arc geometry for the free-body views (plain numpy, no viser).

Forces are straight arrows whose length follows a scale in N per metre; moments
about z are arcs whose sweep follows a scale in N m per 90 degrees. Both scales
are "nice" numbers (1, 2 or 5 times a power of ten) chosen so that the biggest
vector gets a readable size, and they only change when a vector crosses a step,
so the legend stays still while a slider moves a little.

An arc is always the same number of line segments (its polyline plus two for the
arrowhead), so a redraw only replaces the points of an existing scene node.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "ARC_SEGMENTS",
    "MAX_SWEEP",
    "MIN_SWEEP",
    "arc_segments",
    "label_anchor",
    "label_box",
    "layout_labels",
    "nice_ceil",
    "rotate_z",
    "wxyz_about_z",
]

ARC_SEGMENTS = 40
"""Segments in an arc's polyline; two more make its arrowhead."""

MAX_SWEEP = 1.5 * math.pi
"""The biggest sweep an arc is drawn with (270 degrees)."""

MIN_SWEEP = math.pi / 4.0
"""The smallest sweep an arc of a non-zero moment is drawn with (45 degrees)."""


def nice_ceil(x: float) -> float:
    """The smallest number of the form {1, 2, 5} x 10^k that is >= x (x > 0), else 1."""
    if not (x > 0.0) or not math.isfinite(x):
        return 1.0
    k = math.floor(math.log10(x))
    for base in (1.0, 2.0, 5.0, 10.0):
        value = base * 10.0**k
        if value >= x * (1.0 - 1e-12):
            return value
    return 10.0 ** (k + 1)  # pragma: no cover - the loop always returns


def rotate_z(angle: float, v: tuple[float, float, float]) -> tuple[float, float, float]:
    """v rotated by ``angle`` (rad) about z."""
    c, s = math.cos(angle), math.sin(angle)
    return (c * v[0] - s * v[1], s * v[0] + c * v[1], v[2])


def wxyz_about_z(angle: float) -> tuple[float, float, float, float]:
    """The unit quaternion (w, x, y, z) of a rotation by ``angle`` (rad) about z."""
    return (math.cos(0.5 * angle), 0.0, 0.0, math.sin(0.5 * angle))


_ARC_T = np.linspace(0.0, 1.0, ARC_SEGMENTS + 1)


def arc_segments(
    center: tuple[float, float, float],
    radius: float,
    start: float,
    sweep: float,
    head: float,
) -> np.ndarray:
    """Line segments of an arc about z with an arrowhead at its end, shape (ARC_SEGMENTS + 2, 2, 3).

    The arc starts at angle ``start`` (rad, from the local x axis) and turns by
    ``sweep`` (rad, counter-clockwise positive), so the head shows the moment's
    sense. ``head`` is the length of the two strokes of the arrowhead. float32,
    the type the scene stores.
    """
    cx, cy, cz = center
    t = start + sweep * _ARC_T
    out = np.empty((ARC_SEGMENTS + 2, 2, 3), dtype=np.float32)
    xs = cx + radius * np.cos(t)
    ys = cy + radius * np.sin(t)
    out[:ARC_SEGMENTS, 0, 0] = xs[:-1]
    out[:ARC_SEGMENTS, 0, 1] = ys[:-1]
    out[:ARC_SEGMENTS, 1, 0] = xs[1:]
    out[:ARC_SEGMENTS, 1, 1] = ys[1:]
    out[:, :, 2] = cz
    # Arrowhead: two strokes back from the end, on either side of the tangent.
    te = start + sweep
    c, s = math.cos(te), math.sin(te)
    ex, ey = cx + radius * c, cy + radius * s
    sense = 1.0 if sweep >= 0.0 else -1.0
    tx, ty = -s * sense, c * sense  # tangent, in the direction of turning
    for k, side in enumerate((1.0, -1.0)):
        out[ARC_SEGMENTS + k, 0, 0] = ex
        out[ARC_SEGMENTS + k, 0, 1] = ey
        out[ARC_SEGMENTS + k, 1, 0] = ex - head * (0.85 * tx + side * 0.5 * c)
        out[ARC_SEGMENTS + k, 1, 1] = ey - head * (0.85 * ty + side * 0.5 * s)
    return out


_ANCHORS = (
    "center-left",  # pointing +x: text to the right of the tip
    "bottom-left",
    "bottom-center",
    "bottom-right",
    "center-right",
    "top-right",
    "top-center",
    "top-left",
)


def label_anchor(dx: float, dy: float) -> str:
    """The label anchor that puts text beyond an arrow tip pointing along (dx, dy).

    viser's anchor names the corner of the text box that sits on the label's
    position: an arrow pointing up-right gets "bottom-left", so the text lies up
    and to the right of the tip, clear of the shaft.
    """
    sector = round(math.atan2(dy, dx) / (math.pi / 4.0)) % 8
    return _ANCHORS[sector]


# Rough size of a viser label at font_screen_scale 0.8, in screen pixels.
CHAR_PX = 4.8
LINE_PX = 12.0
PAD_PX = 4.0


def label_box(
    x: float, y: float, anchor: str, chars: int, m_per_px: float
) -> tuple[float, float, float, float]:
    """The world-space box (x0, y0, x1, y1) a label of ``chars`` characters covers.

    viser anchors name the corner or edge of the text box that sits on (x, y);
    ``m_per_px`` converts the label's fixed screen size to metres in the arm's plane.
    """
    w = (chars * CHAR_PX + PAD_PX) * m_per_px
    h = LINE_PX * m_per_px
    vertical, _, horizontal = anchor.partition("-")
    x0 = {"left": x, "center": x - 0.5 * w, "right": x - w}[horizontal]
    y0 = {"bottom": y, "center": y - 0.5 * h, "top": y - h}[vertical]
    return (x0, y0, x0 + w, y0 + h)


def _overlap(a: tuple[float, float, float, float], b: tuple[float, float, float, float]) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


_TRIES = tuple(
    (dx, dy) for dx in (0.0, 0.5, -0.5) for dy in (0.0, 1.0, -1.0, 2.0, -2.0, 3.0, -3.0, 4.0, -4.0)
)
"""Places a label tries, in order: (fraction of its width, line heights) from its own."""


def layout_labels(
    labels: list[tuple[float, float, str, int]],
    m_per_px: float,
    obstacles: list[tuple[float, float, float, float]] | None = None,
) -> list[tuple[float, float]]:
    """Shifts (dx, dy in m) that keep labels from covering each other, greedily in order.

    ``labels`` are (x, y, anchor, chars) in the world's x-y plane. Each label keeps
    its place if it is free; else it moves by whole line heights (up to four) up or
    down, then also half its width sideways, to the first free place. If none is
    free it stays where it was.
    """
    placed = list(obstacles or ())
    step = LINE_PX * m_per_px
    shifts: list[tuple[float, float]] = []
    for x, y, anchor, chars in labels:
        box = label_box(x, y, anchor, chars, m_per_px)
        width = box[2] - box[0]
        chosen = (0.0, 0.0)
        for fx, fy in _TRIES:
            dx, dy = fx * width, fy * step
            trial = (box[0] + dx, box[1] + dy, box[2] + dx, box[3] + dy)
            if not any(_overlap(trial, other) for other in placed):
                chosen = (dx, dy)
                break
        dx, dy = chosen
        placed.append((box[0] + dx, box[1] + dy, box[2] + dx, box[3] + dy))
        shifts.append(chosen)
    return shifts
