"""The Simulate feature's rates, paths and labels."""

from __future__ import annotations

from app.views.palette import GHOST_COLOUR, hex_rgb

FRAME_HZ = 30.0
"""Frames per second while playing."""
CHART_EVERY = 60
"""While playing, the plots are sent again at most every CHART_EVERY-th frame (2 s), and
only when their page changed or grew, with every other point (see ``_light``): they show
the page as computed, without the "now" line, which would cost a full copy of the data
per frame. Pause draws them whole, with the line."""
_STALE_PLAYING_S = 1.0  # a "playing" view option nobody refreshes is cleared after this
STEP_S = 0.01
"""The Step button moves the playhead by this much simulated time (s), a whole number of dt."""
_MAX_FRAME_S = 0.1  # a late frame moves at most this much wall time forward

GHOST_PATHS = ("/sim/ghost/link1", "/sim/ghost/link2", "/sim/ghost/label")
_GHOST_COLOUR = hex_rgb(GHOST_COLOUR)  # violet: no term uses it
_GHOST_OPACITY = 0.45
_GHOST_Z = -0.008  # each ghost link sits just behind its link ...
_GHOST_WIDEN = 1.8  # ... and wider, so a halo shows round the arm where the two coincide

TRAIL_PATH = "/sim/trail"
TRAIL_S = 2.0
"""The tip trail shows the tip's path over this much of the run (s) ..."""
TRAIL_SEGMENTS = 40
"""... as this many segments (one line node; its points are all that change) ..."""
TRAIL_EVERY = 10
"""... sent on every TRAIL_EVERY-th frame while playing (3 Hz: its 40 segments are a
kilobyte of raw floats each time), and at every pause."""
_TRAIL_COLOUR = (120, 120, 135)

SCRUB_LABEL = "look back, t (s)"
"""The scrub slider's label: a time over the paused or finished run."""
CSV_NAME = "motion.csv"
"""The file name of the Download CSV button's file."""

_PLAY, _PAUSE = "Play", "Pause"
_STEP, _BACK = f"Step +{STEP_S * 1e3:g} ms", "Back to t = 0"

_DROP_HINTS = {
    "inertial": "H_ii q̈_i: the joint's own inertia",
    "coupling": "H_ij q̈_j: the other joint's acceleration",
    "centripetal": "h_ijj q̇_j²: squares of the joint rates",
    "coriolis": "h_ijk q̇_j q̇_k (j ≠ k): products of the joint rates",
    "gravity": "G_i: the weights",
}
