"""The uPlot series of the τ(t), tracking-error, energy and phase-plane plots (no viser)."""

from __future__ import annotations

from typing import Any

import numpy as np

from app.state import TERM_COLOURS, TERM_TITLES, TERMS
from app.views.palette import TRACKING_COLOURS

# --------------------------------------------------------------------------- plots


def _torque_series(joint: int, hidden: frozenset[str]) -> tuple[dict[str, Any], ...]:
    series: list[dict[str, Any]] = [{"label": "t (s)"}]
    for term in TERMS:
        series.append(
            {
                "label": TERM_TITLES[term],
                "stroke": TERM_COLOURS[term],
                "width": 1.6,
                "show": term not in hidden,
            }
        )
    series.append({"label": f"τ{joint}", "stroke": TERM_COLOURS["total"], "width": 2.4})
    series.append(
        {"label": "now", "stroke": "#7a7a7a", "width": 1.2, "dash": (5, 4), "auto": False}
    )
    return tuple(series)


_ERROR_SERIES: tuple[dict[str, Any], ...] = (
    {"label": "t (s)"},
    {"label": "e1 = θr1 − θ1", "stroke": TRACKING_COLOURS[0], "width": 1.8},
    {"label": "e2 = θr2 − θ2", "stroke": TRACKING_COLOURS[1], "width": 1.8, "dash": (6, 3)},
    {"label": "now", "stroke": "#7a7a7a", "width": 1.2, "dash": (5, 4), "auto": False},
)


PHASE_TITLE = "phase plane: θ̇ (rad/s) versus θ (deg)"
"""The phase-plane chart's title (shown above it)."""


def _dots(colour: str, size: float) -> dict[str, Any]:
    """A series drawn as dots only (no line): see ``app.simulation.phase_series``."""
    return {
        "stroke": colour,
        "width": 0,
        "points": {"show": True, "size": size, "width": 1, "stroke": colour, "fill": colour},
    }


_PHASE_SERIES: tuple[dict[str, Any], ...] = (
    {"label": "θ (deg)"},
    {"label": "joint 1", **_dots(TRACKING_COLOURS[0], 3.0)},
    {"label": "joint 2", **_dots("#D55E00", 3.0)},
    {"label": "now", **_dots("#000000", 9.0)},
)
_PHASE_SCALES: dict[str, Any] = {"x": {"time": False, "range": (-180.0, 180.0)}}


def _phase_scales(data: tuple[np.ndarray, ...]) -> dict[str, Any]:
    """The phase chart's scales: θ over a whole turn, θ̇ from -R to R with R the first of
    1, 2, 5, 10, 20, 50, ... rad/s above the fastest rate shown (so the range changes
    seldom and θ̇ = 0 stays in the middle). Given, not found by uPlot: every series has
    NaN where the others have a dot, and uPlot's own range of such a series is NaN."""
    rates = np.concatenate([np.asarray(a, dtype=float) for a in data[1:]])
    rates = rates[np.isfinite(rates)]
    fastest = 1.1 * float(np.max(np.abs(rates))) if len(rates) else 0.0
    reach = 1.0
    while reach < fastest and reach < 1e6:
        reach *= 2.5 if str(int(reach))[0] == "2" else 2.0
    return {**_PHASE_SCALES, "y": {"auto": False, "range": (-reach, reach)}}


_ENERGY_PLOT_SERIES: tuple[dict[str, Any], ...] = (
    {"label": "t (s)"},
    {"label": "kinetic T", "stroke": "#0072B2", "width": 1.6},
    {"label": "potential V", "stroke": "#009E73", "width": 1.6},
    {"label": "E = T + V", "stroke": "#000000", "width": 2.2},
    {"label": "motor work W", "stroke": "#CC79A7", "width": 1.6, "dash": (6, 3)},
    {"label": "now", "stroke": "#7a7a7a", "width": 1.2, "dash": (5, 4), "auto": False},
)


def _scales(page: tuple[float, float]) -> dict[str, Any]:
    return {"x": {"time": False, "range": page}}


def _light(data: tuple[np.ndarray, ...]) -> tuple[np.ndarray, ...]:
    """Plot data while playing: every other point (the last one kept) as float32, a
    quarter of the bytes (a page of 240 points is still 24 points a second of it)."""
    n = len(data[0])
    keep = np.unique(np.append(np.arange(0, n, 2), n - 1)) if n > 2 else np.arange(n)
    return tuple(np.asarray(np.asarray(a)[keep], dtype=np.float32) for a in data)


def _blank(series_count: int) -> tuple[np.ndarray, ...]:
    return tuple(np.zeros(1) for _ in range(series_count))
