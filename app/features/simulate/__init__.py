"""The Simulate feature: torque modes, playback, time plots of the five terms, energy, ghost arm.

One ``SimulateFeature`` per browser (``attach``) adds

- a "Simulate" tab in the controls: the mode (zero torque, constant τ, gravity
  compensation, PD to a target, computed-torque tracking, trajectory by inverse
  dynamics), its settings, playback (play/pause, step, back to t = 0, speed, dt),
  the time, the energy panel and the tracking error;
- in the Simulate tab under the energy plot, the phase plane (θ̇ versus θ of both
  joints, as dots; the black dots are now), which follows play, pause and look-back
  as the other plots do;
- a "τ(t) plots" tab in the readouts: uPlot charts of τ1(t) and τ2(t) split into the
  five terms in the term colours, a dashed line at the current time, and the
  tracking error in computed-torque mode;
- a translucent ghost arm (scene nodes ``/sim/ghost/link1``, ``/sim/ghost/link2``,
  ``/sim/ghost/label``, created once and then only moved) at the reference q_r(t).

The motion comes from ``app.simulation.SimPlayer`` (chunks computed with
``app.physics.simulate``, never sympy). While playing, a thread of this session
moves the playhead ``FRAME_HZ`` times a second and pushes each frame through the
session's normal path, ``session.update(q=..., qd=..., qdd=...)``, so the torque
panel, the free-body arrows and every other view show the same instant. Angles are
wrapped into [-180°, 180°) on the way (the dynamics are periodic in them). The
thread ends on pause and when the page goes away (``session.on_close``).

While a motion plays, each frame is one pre-encoded window (``session.one_window``)
and the panels are light: the state carries the view option
``app.views.panels.PLAYING_OPTION``, under which the ledger shows each term's value
and bar without the substituted MathML lines and the matrix panel a note, and the
energy table leaves out its explanation. Sliders, arm, labels, ledger, energy and time
all come from the frame's one sample. The plots (τ(t), energy, phase plane) are sent at
most once a second while playing, as the page computed so far, without the "now"
line (a moving line would need the whole data again every frame); pausing brings back
the full panels and the line. A lecture's followers get the same option with the
presenter's state; a follower whose state stops changing drops it after
``_STALE_PLAYING_S``.

Reading a run: the player records one sample every ``RECORD_S`` (10 ms);
"Download CSV" sends that record (``SimPlayer.csv``: q, q̇, q̈ and the five terms of τ
per joint, units in the header), and the "look back" slider, shown while paused,
shows any recorded instant (arm, panels, time and the plots' line) without moving the
run: Play and Step go on from its end.

What changes do to a run:

- joint state or arm parameters changed elsewhere (sliders, Reset, a lesson):
  playback pauses and the next Play starts a new run at t = 0 from that state;
- a Simulate setting changed at t = 0: the run is rebuilt at t = 0 with it;
- a Simulate setting changed later: the motion continues from the current instant
  under the new law (the samples already drawn stay) - except dt and entering the
  trajectory mode (whose motion would jump), which restart at t = 0.

Every value from the browser is validated here (NaN, inf, out of range, unknown
choices); a bad one shows a message under its field naming it and changes nothing.

Test hooks (``data-testid``, ``data-value`` in SI): ``sim-time`` (s), ``sim-status``
("playing", "paused", "ready"), ``sim-energy-kinetic``, ``sim-energy-potential``,
``sim-energy-total``, ``sim-energy-initial``, ``sim-energy-work`` (J),
``sim-energy-drift`` (relative; ``data-scale`` J and ``data-balance`` J), and
``sim-tracking-error`` (rad, largest joint error now; ``data-max`` so far).

The feature's rooms: ``constants``, ``html`` (the tab's HTML; no viser), ``plots``
(the plot series; no viser), ``ghost`` (the ghost arm) and ``feature``
(``SimulateFeature``). The playback itself is ``app.simulation``, without viser.
"""

from __future__ import annotations

from typing import Any

from app.features.simulate.constants import (
    CHART_EVERY,
    CSV_NAME,
    FRAME_HZ,
    GHOST_PATHS,
    SCRUB_LABEL,
    STEP_S,
    TRAIL_PATH,
)
from app.features.simulate.feature import SimulateFeature
from app.features.simulate.ghost import GhostArm
from app.features.simulate.plots import PHASE_TITLE
from app.protocols import LabAPI, SessionAPI

__all__ = [
    "CHART_EVERY",
    "CSV_NAME",
    "FEATURE_KEY",
    "FRAME_HZ",
    "GHOST_PATHS",
    "PHASE_TITLE",
    "SCRUB_LABEL",
    "STEP_S",
    "TRAIL_PATH",
    "GhostArm",
    "SimulateFeature",
    "attach",
    "feature_of",
    "install",
]

FEATURE_KEY = "simulate"
"""Where a session keeps this feature (``session.features``)."""


def attach(session: SessionAPI) -> SimulateFeature:
    """Add the Simulate feature to one browser's session."""
    with session.lock:
        feature = SimulateFeature(session)
        session.add_view(feature)
        session.on_close(feature.close)
    session.features[FEATURE_KEY] = feature
    return feature


def feature_of(session: Any) -> SimulateFeature | None:
    """The Simulate feature attached to ``session``, if any."""
    found = getattr(session, "features", {}).get(FEATURE_KEY)
    return found if isinstance(found, SimulateFeature) else None


def install(app: LabAPI) -> None:
    """Feature entry point (``app.features.simulate:install``): attach to every new session."""
    app.on_session(attach)
