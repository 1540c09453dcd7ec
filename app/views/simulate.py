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

The motion comes from ``app.sim_player.SimPlayer`` (chunks computed with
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
"""

from __future__ import annotations

import functools
import html
import logging
import math
import threading
import time
import weakref
from collections.abc import Callable
from typing import Any

import numpy as np
import viser

from app.physics import ArmParams, energy
from app.protocols import LabAPI, SessionAPI
from app.sim_player import (
    COLUMNS,
    DT_CHOICES_MS,
    MODE_FORMULAS,
    MODE_TITLES,
    MODES,
    PAGE_S,
    RECORD_S,
    REFERENCE_KINDS,
    REFERENCE_MODES,
    REFERENCE_TITLES,
    Sample,
    SimPlayer,
    SimSettings,
    reference_of,
    sim_input,
    validate_choice,
    validate_dt_ms,
    validate_flag,
    validate_input,
)
from app.state import TERM_COLOURS, TERM_TITLES, TERMS, ArmState, Derived
from app.views.controls import error_html as _plain_error_html
from app.views.palette import GHOST_COLOUR, TRACKING_COLOURS, hex_rgb
from app.views.panels import PLAYING_OPTION
from app.viser_compat import wire

__all__ = [
    "CHART_EVERY",
    "CSV_NAME",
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

log = logging.getLogger(__name__)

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

SIM_CSS = """
<style>
.rdl-sim{font-size:13px;line-height:1.35;color:#1d1d22;padding:2px 10px 6px 10px}
.rdl-sim table{width:100%;border-collapse:collapse}
.rdl-sim td{padding:1px 2px;white-space:nowrap}
.rdl-sim td.v{text-align:right;font-variant-numeric:tabular-nums;font-weight:600}
.rdl-sim .h{font-weight:600;margin:4px 0 2px 0;border-bottom:1px solid #d5d5db}
.rdl-sim .n{font-size:11.5px;color:#555;margin-top:3px;white-space:normal}
.rdl-sim .time{font-size:15px;font-weight:700;font-variant-numeric:tabular-nums}
.rdl-sim .st{float:right;font-size:12px;color:#555;margin-top:2px}
</style>
"""


def _num(value: float, digits: int = 4) -> str:
    text = f"{value:.{digits}f}"
    if text.lstrip("-").strip("0.") == "":
        text = text.lstrip("-")
    return text.replace("-", "−")


def _sci(value: float) -> str:
    if value == 0.0:
        return "0"
    return f"{value:.2e}".replace("-", "−")


def error_html(message: str) -> str:
    """The message box under a field, with units in the screen's style (N·m)."""
    return _plain_error_html(message.replace("N m", "N·m"))


def _start_note(settings: SimSettings) -> str:
    """What a reference mode does to the joint state: it starts on q_r(0), q̇_r(0)."""
    try:
        q, qd, _qdd = reference_of(settings).at_scalar(0.0)
    except (ValueError, ArithmeticError):
        return ""
    deg = 180.0 / math.pi
    return (
        '<div class="n" data-testid="sim-start-note" role="note"'
        f' data-q="{_attr([float(q[0]), float(q[1])])}"'
        f' data-qd="{_attr([float(qd[0]), float(qd[1])])}">'
        "<b>The run starts on the reference</b>: the sliders are set to θ1 = "
        f"{_num(float(q[0]) * deg, 1)}°, θ2 = {_num(float(q[1]) * deg, 1)}°, θ̇1 = "
        f"{_num(float(qd[0]), 3)} rad/s, θ̇2 = {_num(float(qd[1]), 3)} rad/s (q_r(0), q̇_r(0)).</div>"
    )


def _deg_text(value_rad: float) -> str:
    """An angle error in degrees: 4 decimals, or 3 significant digits when tiny."""
    value = value_rad * 180.0 / math.pi
    if value != 0.0 and abs(value) < 1e-3:
        return _sci(value)
    return _num(value, 4)


def _attr(value: object) -> str:
    return html.escape(repr(value), quote=True)


@functools.lru_cache(maxsize=16)
def _rest_energy(
    params: ArmParams, q: tuple[float, float], qd: tuple[float, float]
) -> tuple[float, float]:
    """(T, V) in J of the arm at rest in the playback sense (no run yet)."""
    return energy(params, q, qd)


@functools.lru_cache(maxsize=16)
def _energy_table(
    kinetic: float,
    potential: float,
    e0: float,
    work: float,
    scale: float,
    drift: float,
    balance: float,
    playing: bool = False,
) -> str:
    """The energy table (J) without its closing tag; the same numbers give the same
    string, so a lecture's followers share one rendering."""
    total = kinetic + potential
    rows = [
        ("kinetic T", "sim-energy-kinetic", kinetic, "J"),
        ("potential V", "sim-energy-potential", potential, "J"),
        ("total E = T + V", "sim-energy-total", total, "J"),
        ("E at t = 0, E₀", "sim-energy-initial", e0, "J"),
        ("motor work W = ∫ τ·q̇ dt", "sim-energy-work", work, "J"),
    ]
    body = "".join(
        f'<tr><td>{name}</td><td class="v" data-testid="{tid}" data-value="{_attr(v)}">'
        f"{_num(v)}</td><td>{unit}</td></tr>"
        for name, tid, v, unit in rows
    )
    body += (
        f'<tr><td>drift (E − E₀ − W) / E_ref</td><td class="v" data-testid="sim-energy-drift"'
        f' data-value="{_attr(drift)}" data-scale="{_attr(scale)}"'
        f' data-balance="{_attr(balance)}">{_sci(drift)}</td><td>(relative)</td></tr>'
    )
    if playing:  # the explanation is static: shown when paused
        return f'<div class="rdl-sim"><div class="h">Energy</div><table>{body}</table>'
    return (
        '<div class="rdl-sim"><div class="h">Energy</div>'
        f"<table>{body}</table>"
        f'<div class="n">E_ref = max(|E₀|, largest T so far) = {_num(scale)} J. '
        "V = 0 with both centroids level with joint 1. Exactly, E − E₀ = W; the "
        "drift is the numerical error of RK4 and of the integral W.</div>"
    )


def _wxyz(angle: float) -> tuple[float, float, float, float]:
    return (math.cos(angle / 2.0), 0.0, 0.0, math.sin(angle / 2.0))


class GhostArm:
    """The reference arm: two translucent links, created once, then only moved.

    The second link starts at joint 2 of the reference, p_j2 = l1 (cos q_r1, sin q_r1);
    link meshes are made again only when a link length changes.
    """

    def __init__(self, scene: viser.SceneApi, params: ArmParams) -> None:
        self._scene = scene
        self._lengths: tuple[float, float] | None = None
        self.handles: dict[str, Any] = {}
        self._build(params.l1, params.l2)
        self.handles["/sim/ghost/label"] = scene.add_label(
            "/sim/ghost/label",
            "reference q_r(t)",
            position=(0.0, 0.0, 0.0),
            anchor="center-left",
            visible=False,
        )
        self.visible = False

    def _build(self, l1: float, l2: float) -> None:
        from app.views import meshes  # trimesh: imported after the server answers

        old = self._lengths or (None, None)
        for i, length in ((1, l1), (2, l2)):
            if old[i - 1] == length:
                continue
            name = f"/sim/ghost/link{i}"
            previous = self.handles.get(name)
            mesh = meshes.link_mesh(length)
            self.handles[name] = self._scene.add_mesh_simple(
                name,
                np.asarray(mesh.vertices, dtype=np.float32),
                np.asarray(mesh.faces, dtype=np.uint32),
                color=_GHOST_COLOUR,
                opacity=_GHOST_OPACITY,
                cast_shadow=False,
                receive_shadow=False,
                scale=(1.0, _GHOST_WIDEN, 1.0),
                position=previous.position
                if previous is not None
                else (0.0, 0.0, meshes.LINK_Z[i - 1] + _GHOST_Z),
                wxyz=previous.wxyz if previous is not None else (1.0, 0.0, 0.0, 0.0),
                visible=previous.visible if previous is not None else False,
            )
        self._lengths = (l1, l2)

    def show(self, params: ArmParams, q_ref: tuple[float, float] | None) -> None:
        """Put the ghost at ``q_ref`` (rad), or hide it when ``q_ref`` is None."""
        from app.views import meshes

        if self._lengths != (params.l1, params.l2):
            self._build(params.l1, params.l2)
        h = self.handles
        visible = q_ref is not None
        if visible != self.visible:
            for handle in h.values():
                handle.visible = visible
            self.visible = visible
        if q_ref is None:
            return
        phi1, phi2 = q_ref[0], q_ref[0] + q_ref[1]
        x2, y2 = params.l1 * math.cos(phi1), params.l1 * math.sin(phi1)
        h["/sim/ghost/link1"].wxyz = _wxyz(phi1)
        h["/sim/ghost/link2"].position = (x2, y2, meshes.LINK_Z[1] + _GHOST_Z)
        h["/sim/ghost/link2"].wxyz = _wxyz(phi2)
        reach = params.l2 + 0.06  # just beyond the tip, along link 2
        h["/sim/ghost/label"].position = (
            x2 + reach * math.cos(phi2),
            y2 + reach * math.sin(phi2),
            0.1,
        )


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
    """A series drawn as dots only (no line): see ``app.sim_player.phase_series``."""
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


# --------------------------------------------------------------------------- feature


class SimulateFeature:
    """The Simulate tab, its plots and ghost, and the playback thread of one session.

    Public actions (each takes the session lock): ``play()``, ``pause()``, ``step()``,
    ``back_to_start()``, ``set_settings(settings)``. Read ``settings``, ``player``,
    ``playing`` and ``message``.
    """

    def __init__(self, session: SessionAPI) -> None:
        self._session = session
        self.settings = SimSettings()
        self.player: SimPlayer | None = None
        self.playing = False
        self._button_playing: bool | None = None  # what the Play button shows
        self.message = ""
        self.frames = 0
        self._thread: threading.Thread | None = None
        self._stop: threading.Event | None = None
        self._pushing = False
        self._writing = False
        self._known: tuple[Any, ...] | None = None
        self._hidden: frozenset[str] = frozenset()
        self._page: tuple[float, float] | None = None
        self._chart_key: tuple[Any, ...] | None = None
        self._chart_frame = -(10**9)
        self._stale_timer: threading.Timer | None = None
        self._stale_state: ArmState | None = None
        self.scrubbed: Sample | None = None
        """The recorded sample the scrub slider shows, None while the playhead is shown."""
        self._shown: dict[str, str] = {}
        self.inputs: dict[str, Any] = {}
        self.errors: dict[str, Any] = {}
        self.drops: dict[str, Any] = {}
        self.folders: dict[str, Any] = {}
        self.plots: dict[str, Any] = {}
        self.ghost = GhostArm(session.scene, session.state.params)
        self.trail = session.scene.add_line_segments(
            TRAIL_PATH,
            np.zeros((TRAIL_SEGMENTS, 2, 3), dtype=np.float32),
            _TRAIL_COLOUR,
            thickness=2.0,
            thickness_units="screen",
            visible=False,
        )
        self._trail_key: tuple[Any, ...] | None = None
        with session.add_tab("Simulate", viser.Icon.PLAYER_PLAY, where="controls"):
            self._build_controls()
        with session.add_tab("τ(t) plots", viser.Icon.CHART_LINE, where="readouts"):
            self._build_plots()
        self._sync_visibility()

    # ------------------------------------------------------------------ building

    def _slot(self, key: str) -> None:
        self.errors[key] = self._session.gui.add_html("", visible=False)

    def _slider(self, key: str) -> None:
        spec = sim_input(key)
        handle = self._session.gui.add_slider(
            spec.label,
            min=spec.minimum,
            max=spec.maximum,
            step=spec.step,
            initial_value=round(spec.display(self.settings.value(key)), 9),
            hint=spec.hint or None,
        )
        handle.on_update(self._input_callback(key))
        self.inputs[key] = handle
        self._slot(key)

    def _build_controls(self) -> None:
        gui = self._session.gui
        s = self.settings
        gui.add_html(SIM_CSS)
        self.mode = gui.add_dropdown(
            "Mode",
            [MODE_TITLES[m] for m in MODES],
            initial_value=MODE_TITLES[s.mode],
            hint="How the joint torques are made",
        )
        self.mode.on_update(self._mode_callback)
        self._slot("mode")
        self.formula = gui.add_html("")
        self.play_button = gui.add_button(_PLAY, icon=viser.Icon.PLAYER_PLAY, color="green")
        self.play_button.on_click(lambda _e: self._locked(self._toggle))
        self.transport = gui.add_button_group("Playback", [_STEP, _BACK])
        self.transport.on_click(self._transport_callback)
        self._slot("transport")
        self.download = gui.add_button(
            "Download CSV",
            icon=viser.Icon.DOWNLOAD,
            hint="q(t), q̇(t), q̈(t) and the five terms of τ(t) per joint, t = 0 to now",
        )
        self.download.on_click(lambda _e: self.send_csv())
        self._slot("download")
        self.trail_box = gui.add_checkbox(
            "tip trail", True, hint=f"The tip's path over the last {TRAIL_S:g} s of the run"
        )
        self.trail_box.on_update(self._trail_callback)
        self._slot("trail")
        self.scrub = gui.add_slider(
            SCRUB_LABEL,
            min=0.0,
            max=RECORD_S,
            step=RECORD_S,
            initial_value=0.0,
            hint="Look back over this run: the arm, the ledger and the plots follow; "
            "Play and Step go on from its end",
            visible=False,
        )
        self.scrub.on_update(self._scrub_callback)
        self._slot("scrub")
        self._slider("speed")
        self.status = gui.add_html("")
        self.readout = gui.add_html("")
        self.plots["energy"] = gui.add_uplot(
            _blank(6),
            _ENERGY_PLOT_SERIES,
            title="energy over time, J",
            scales=_scales((0.0, PAGE_S)),
            axes=({"label": "t (s)"}, {"size": 52}),
            legend={"live": False},
            padding=(10, 16, 0, 0),
            aspect=1.9,
        )
        self.phase = gui.add_uplot(
            _blank(4),
            _PHASE_SERIES,
            title=PHASE_TITLE,
            scales=_PHASE_SCALES,
            axes=({"label": "θ (deg)"}, {"size": 52}),
            legend={"live": False},
            padding=(10, 16, 0, 0),
            aspect=1.6,
        )

        with gui.add_folder("Constant torque") as folder:
            self.folders["constant"] = folder
            for key in ("tau1", "tau2"):
                self._slider(key)
        with gui.add_folder("PD law") as folder:
            self.folders["pd"] = folder
            for key in ("target1", "target2", "pd_kp", "pd_kd"):
                self._slider(key)
            self.pd_gravity = gui.add_checkbox(
                "+ gravity compensation G(q)", s.pd_gravity, hint="Add G(q) to the PD torque"
            )
            self.pd_gravity.on_update(self._flag_callback("pd_gravity"))
            self._slot("pd_gravity")
        with gui.add_folder("Computed-torque law") as folder:
            self.folders["computed"] = folder
            for key in ("ct_kp", "ct_kd"):
                self._slider(key)
            gui.add_html(
                '<div class="rdl-sim">Leave a term out of the controller\'s model '
                "(the arm itself keeps every term):</div>"
            )
            for term in TERMS:
                box = gui.add_checkbox(
                    f"no {TERM_TITLES[term]}",
                    term in s.drop,
                    hint=f"The controller's model leaves out {_DROP_HINTS[term]}",
                )
                box.on_update(self._drop_callback(term))
                self.drops[term] = box
                self._slot(f"drop-{term}")
        with gui.add_folder("Reference q_r(t)") as folder:
            self.folders["reference"] = folder
            self.reference = gui.add_dropdown(
                "Reference",
                [REFERENCE_TITLES[k] for k in REFERENCE_KINDS],
                initial_value=REFERENCE_TITLES[s.reference],
            )
            self.reference.on_update(self._reference_callback)
            self._slot("reference")
            with gui.add_folder("Sinusoids: q_i = offset + A sin(2π f t)") as sub:
                self.folders["sinusoid"] = sub
                for key in ("amp1", "amp2", "freq1", "freq2", "offset1", "offset2"):
                    self._slider(key)
            with gui.add_folder("Quintic move") as sub:
                self.folders["quintic"] = sub
                for key in ("start1", "start2", "end1", "end2", "duration", "t_start"):
                    self._slider(key)
        with gui.add_folder("Integration", expand_by_default=False) as folder:
            self.folders["integration"] = folder
            self.dt = gui.add_dropdown(
                "dt (ms)",
                list(DT_CHOICES_MS),
                initial_value=f"{s.dt * 1e3:g}",
                hint="RK4 step; changing it restarts at t = 0",
            )
            self.dt.on_update(self._dt_callback)
            self._slot("dt")
            gui.add_html(
                '<div class="rdl-sim"><div class="n">Fixed-step RK4 on q̈ = H⁻¹(τ − C − G). '
                "A larger dt shows a larger energy drift. Moving a joint slider or an arm "
                "parameter pauses; Play then starts again at t = 0 from that state.</div></div>"
            )

    def _build_plots(self) -> None:
        gui = self._session.gui
        gui.add_html(
            '<div class="rdl-sim"><div class="n">Joint torques over time, split into the five '
            "terms (eqs. 11-13) in their colours; black: the total τ. The dashed line is the "
            f"current time. A page shows {PAGE_S:g} s; hidden terms (Show tab) are left out. "
            "Press Play or Step in the Simulate tab to draw them.</div></div>"
        )
        page = (0.0, PAGE_S)
        for joint in (1, 2):
            self.plots[f"tau{joint}"] = gui.add_uplot(
                _blank(8),
                _torque_series(joint, self._hidden),
                title=f"τ{joint}(t), N·m",
                scales=_scales(page),
                axes=({"label": "t (s)"}, {"size": 52}),
                legend={"live": False},
                padding=(10, 16, 0, 0),
                aspect=1.55,
            )
        self.plots["error"] = gui.add_uplot(
            _blank(4),
            _ERROR_SERIES,
            title="tracking error q_r − q, deg",
            scales=_scales(page),
            axes=({"label": "t (s)"}, {"size": 52}),
            legend={"live": False},
            padding=(10, 16, 0, 0),
            aspect=1.9,
            visible=False,
        )
        self._page = page

    # ------------------------------------------------------------------ callbacks

    def _locked(self, action: Callable[[], None]) -> None:
        session = self._session
        with session.lock:
            if session.closed:
                return
            with session.batch():
                action()

    def _show_error(self, key: str, message: str) -> None:
        slot = self.errors[key]
        slot.content = error_html(message)
        slot.visible = True

    def _clear_error(self, key: str) -> None:
        slot = self.errors[key]
        if slot.visible:
            slot.visible = False
            slot.content = ""

    def _guarded(self, key: str, read: Callable[[], SimSettings | None]) -> None:
        """Run ``read`` (validate and build new settings) under the lock; show its error."""
        session = self._session
        with session.lock:
            if self._writing or session.closed:
                return
            with session.batch():
                try:
                    settings = read()
                except ValueError as exc:
                    self._show_error(key, str(exc))
                    return
                self._clear_error(key)
                if settings is not None:
                    self.set_settings(settings)

    def _input_callback(self, key: str) -> Callable[[Any], None]:
        def callback(_event: Any) -> None:
            self._guarded(
                key,
                lambda: self.settings.with_value(key, validate_input(key, self.inputs[key].value)),
            )

        return callback

    def _flag_callback(self, name: str) -> Callable[[Any], None]:
        def callback(_event: Any) -> None:
            self._guarded(
                name,
                lambda: self.settings.replace(
                    **{name: validate_flag("gravity compensation", self.pd_gravity.value)}
                ),
            )

        return callback

    def _drop_callback(self, term: str) -> Callable[[Any], None]:
        def callback(_event: Any) -> None:
            label = f"no {TERM_TITLES[term]}"
            self._guarded(
                f"drop-{term}",
                lambda: self.settings.with_drop(term, validate_flag(label, self.drops[term].value)),
            )

        return callback

    def _mode_callback(self, _event: Any) -> None:
        titles = {v: k for k, v in MODE_TITLES.items()}

        def read() -> SimSettings:
            title = validate_choice("Mode", self.mode.value, [MODE_TITLES[m] for m in MODES])
            return self.settings.replace(mode=titles[title])

        self._guarded("mode", read)

    def _reference_callback(self, _event: Any) -> None:
        kinds = {v: k for k, v in REFERENCE_TITLES.items()}

        def read() -> SimSettings:
            shown = [REFERENCE_TITLES[k] for k in REFERENCE_KINDS]
            title = validate_choice("Reference", self.reference.value, shown)
            return self.settings.replace(reference=kinds[title])

        self._guarded("reference", read)

    def _trail_callback(self, _event: Any) -> None:
        def read() -> None:
            validate_flag("tip trail", self.trail_box.value)
            self._draw_trail(self.scrubbed)

        self._guarded("trail", read)

    def _draw_trail(self, sample: Sample | None = None) -> None:
        """The tip's path over the last TRAIL_S of the run, up to ``sample`` (default:
        the playhead), from the run's record; hidden when switched off or without a run."""
        player = self.player
        visible = bool(self.trail_box.value) and player is not None and player.time > 0.0
        if visible and player is not None:
            rows = player.history()
            t_end = player.time if sample is None else sample.t
            t = rows[:, COLUMNS.index("t")]
            keep = rows[(t >= t_end - TRAIL_S - 1e-9) & (t <= t_end + 1e-9)]
            q1 = keep[:, COLUMNS.index("q1")]
            q2 = keep[:, COLUMNS.index("q2")]
            p = player.params
            x = p.l1 * np.cos(q1) + p.l2 * np.cos(q1 + q2)
            y = p.l1 * np.sin(q1) + p.l2 * np.sin(q1 + q2)
            picks = np.linspace(0, len(x) - 1, TRAIL_SEGMENTS + 1).round().astype(int)
            xyz = np.stack([x[picks], y[picks], np.full(len(picks), 0.06)], axis=1)
            points = np.stack([xyz[:-1], xyz[1:]], axis=1).astype(np.float32)
            points.flags.writeable = False
            wire.set_points(self.trail, points)
        wire.set_visible(self.trail, visible)

    def _scrub_callback(self, _event: Any) -> None:
        def read() -> None:
            player = self.player
            value = self.scrub.value
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"{SCRUB_LABEL} must be a number (got {value!r})")
            t = float(value)
            if player is None or self.playing:
                return  # nothing recorded to look at, or the frames move on anyway
            end = player.time
            if not (math.isfinite(t) and -1e-9 <= t <= end + RECORD_S):
                raise ValueError(f"{SCRUB_LABEL} must be between 0 and {end:.3f} s (got {t!r})")
            self.show_recorded(t)

        self._guarded("scrub", read)

    def show_recorded(self, t: float) -> None:
        """Show the recorded instant nearest to ``t`` (s) of this run: the arm, the panels,
        the time and the plots' line; the run itself stays where it is."""
        session = self._session
        with session.lock, session.batch():
            player = self.player
            if player is None or self.playing:
                return
            sample = player.recorded(t)
            self._show_sample(sample)
            self.scrubbed = sample
            self._draw_trail(sample)
            self._draw_status(sample)
            page = player.recorded_page(sample)
            if page != self._page:
                for handle in self.plots.values():
                    handle.scales = _scales(page)
                self._page = page
            for joint in (1, 2):
                self.plots[f"tau{joint}"].data = player.plot_recorded(joint, sample)
            self.plots["energy"].data = player.plot_recorded_energy(sample)
            self._draw_phase(player.plot_recorded_phase(sample))

    def _sync_scrub(self) -> None:
        """The scrub slider: hidden while playing or without a run, else over 0..now."""
        player = self.player
        visible = player is not None and not self.playing and player.time > 0.0
        self._writing = True
        try:
            if visible and player is not None:
                end = round(player.time, 9)
                if self.scrub.max != end:
                    self.scrub.max = end
                if self.scrubbed is None and self.scrub.value != end:
                    self.scrub.value = end
            if self.scrub.visible != visible:
                self.scrub.visible = visible
        finally:
            self._writing = False

    def _dt_callback(self, _event: Any) -> None:
        self._guarded("dt", lambda: self.settings.replace(dt=validate_dt_ms(self.dt.value)))

    def _transport_callback(self, event: Any) -> None:
        value = event.target.value

        def read() -> None:
            choice = validate_choice("Playback", value, [_STEP, _BACK])
            if choice == _STEP:
                self.step()
            else:
                self.back_to_start()

        self._guarded("transport", read)

    # ------------------------------------------------------------------ actions

    def _ensure_player(self) -> SimPlayer | None:
        if self.player is None:
            state = self._session.state
            try:
                self.player = SimPlayer(state.params, self.settings, state.q, state.qd)
            except ValueError as exc:
                self._fail(str(exc))
                return None
        return self.player

    def _fail(self, message: str) -> None:
        self.message = message
        self._halt()
        self._draw_status()

    def set_settings(self, settings: SimSettings) -> None:
        """Use ``settings`` (validated already); see the module docstring for the effect."""
        session = self._session
        with session.lock, session.batch():
            if not isinstance(settings, SimSettings):
                raise TypeError(f"settings must be SimSettings (got {type(settings).__name__})")
            old = self.settings
            self.settings = settings
            if old.mode != settings.mode:
                self.message = ""
            self._sync_visibility()
            if settings.replace(speed=old.speed) == old:  # only the speed changed
                self._draw_status()
                return
            player = self._ensure_player()
            if player is None:
                return
            if player.settings != settings:
                try:
                    player.change(settings)
                except ValueError as exc:
                    self.player = None
                    self._fail(f"the simulation stopped: {exc}")
                    return
            self._push(charts=True)
            self._fill_later()

    def play(self) -> None:
        """Start (or go on) playing; a run that stopped by itself starts again at t = 0."""
        session = self._session
        with session.lock, session.batch():
            if self.playing or session.closed:
                return
            player = self._ensure_player()
            if player is None:
                return
            if player.halted is not None:
                player.restart()
            self.message = ""
            self._halt()  # a filler still computing ahead gives way
            self.playing = True
            self._push(charts=True)
            self._start_thread(self._run)

    def _start_thread(self, target: Callable[[threading.Event], None]) -> None:
        stop = threading.Event()
        thread = threading.Thread(target=target, args=(stop,), name="rdl-simulate", daemon=True)
        self._stop, self._thread = stop, thread
        thread.start()

    def _fill_later(self) -> None:
        """While paused, compute the rest of the plot page in the background."""
        player = self.player
        if not self.playing and player is not None and player.request() is not None:
            self._halt()
            self._start_thread(self._run_filler)

    def pause(self) -> None:
        """Stop playing (the thread ends by itself); the playhead stays."""
        with self._session.lock, self._session.batch():
            if self.playing:
                self._halt()
                self._push(charts=True)  # the full panels and the plots' "now" line come back
                self._fill_later()

    def _toggle(self) -> None:
        if self.playing:
            self.pause()
        else:
            self.play()

    def step(self) -> None:
        """Pause and move the playhead by STEP_S (a whole number of dt, at least one)."""
        with self._session.lock, self._session.batch():
            self._halt()
            player = self._ensure_player()
            if player is None:
                return
            try:
                player.step(max(1, round(STEP_S / player.dt)))
            except ValueError as exc:
                self._fail(f"the simulation stopped: {exc}")
                return
            self.message = player.halted or ""
            self._push(charts=True)
            self._fill_later()

    def back_to_start(self) -> None:
        """Pause and go back to t = 0 of this run (its initial state, current settings)."""
        with self._session.lock, self._session.batch():
            self._halt()
            player = self._ensure_player()
            if player is None:
                return
            try:
                player.restart()
            except ValueError as exc:
                self._fail(f"the simulation stopped: {exc}")
                return
            self.message = ""
            self._push(charts=True)
            self._fill_later()

    def send_csv(self) -> bool:
        """Send this run's record (``SimPlayer.csv``) to the browser as ``motion.csv``;
        without a run, say so under the button. Returns True when a file went out."""
        session = self._session
        with session.lock:
            if session.closed:
                return False
            player = self.player
            if player is None:
                with session.batch():
                    self._show_error("download", "Download CSV: no run yet; press Play or Step")
                return False
            text = player.csv()
            with session.batch():
                self._clear_error("download")
        session.client.send_file_download(CSV_NAME, text.encode("utf-8"), save_immediately=True)
        return True

    def _halt(self) -> None:
        """Signal the thread to end (never waits: it may be waiting for the lock we hold)."""
        if self._stop is not None:
            self._stop.set()
        self._stop = None
        self.playing = False

    # ------------------------------------------------------------------ the thread

    def _run(self, stop: threading.Event) -> None:
        period = 1.0 / FRAME_HZ
        last = time.monotonic()
        deadline = last
        while not stop.is_set():
            self._fill(stop)
            deadline += period
            delay = deadline - time.monotonic()
            if delay > 0.0:
                if stop.wait(delay):
                    break
            else:
                deadline = time.monotonic()
            now = time.monotonic()
            elapsed, last = min(now - last, _MAX_FRAME_S), now
            session = self._session
            with session.lock:
                if stop.is_set() or session.closed:
                    break
                try:
                    with session.one_window():  # one pre-encoded window per frame
                        self._tick(elapsed)
                except Exception:  # a failing frame must not leave a zombie "playing"
                    log.exception("simulation frame failed")
                    self._halt()
                    break

    def _run_filler(self, stop: threading.Event) -> None:
        """Paused: compute chunk after chunk up to the end of the page, redrawing the plots."""
        session = self._session
        count = 0
        while self._fill(stop):
            count += 1
            if count % 4 == 0:
                with session.lock:
                    if stop.is_set() or session.closed:
                        return
                    with session.batch():
                        self._draw_charts()
        with session.lock:
            if count and not stop.is_set() and not session.closed:
                with session.batch():
                    self._draw_charts()

    def _fill(self, stop: threading.Event) -> bool:
        """Compute one chunk ahead, outside the lock, if the player wants one (True if so)."""
        session = self._session
        with session.lock:
            player = self.player
            if stop.is_set() or player is None or session.closed:
                return False
            request = player.request()
        if request is None:
            return False
        try:
            rows = request.compute()
        except ValueError:
            return False  # the frame that reaches it computes again and reports the error
        with session.lock:
            if self.player is player and not stop.is_set():
                return player.accept(request, rows)
        return False

    def _tick(self, elapsed: float) -> None:
        player = self.player
        if player is None:
            self._halt()
            return
        try:
            player.advance(elapsed * self.settings.speed)
        except ValueError as exc:
            self.message = f"the simulation stopped: {exc}"
            self._halt()
            self._set_playing_view(False)
            self._draw_status()
            self._draw_charts()
            return
        self.frames += 1
        if player.halted is not None:
            self.message = player.halted
            self._halt()
        self._push(charts=True)

    # ------------------------------------------------------------------ drawing

    def _push(self, *, charts: bool) -> None:
        """Show the playhead's sample: the session's state first, then this tab's readouts."""
        player = self.player
        if player is None:
            return
        sample = player.sample()
        self.scrubbed = None
        self._show_sample(sample)
        self._draw_status(sample)
        self._sync_scrub()
        if not self.playing or self.frames % TRAIL_EVERY == 0:
            self._draw_trail()
        if charts:
            self._draw_charts()

    def _show_sample(self, sample: Sample) -> None:
        """Put ``sample`` in the session's state (every view shows it) and the ghost."""
        session = self._session
        q = sample.q_shown
        self._known = (q, sample.qd, sample.qdd, session.state.params)
        view = session.state.view
        if bool(view.option(PLAYING_OPTION, False)) != self.playing:
            view = view.with_option(PLAYING_OPTION, self.playing)
        self._pushing = True
        try:
            session.update(q=q, qd=sample.qd, qdd=sample.qdd, view=view)
        finally:
            self._pushing = False
        player = self.player
        if player is not None:
            computed = self.settings.mode == "computed"
            self.ghost.show(player.params, sample.q_ref if computed else None)

    def _set_playing_view(self, playing: bool) -> None:
        """Set the ``PLAYING_OPTION`` view option of the session's state (light panels)."""
        session = self._session
        view = session.state.view
        if bool(view.option(PLAYING_OPTION, False)) == playing:
            return
        self._pushing = True
        try:
            session.update(view=view.with_option(PLAYING_OPTION, playing))
        finally:
            self._pushing = False

    def _watch_stale_playing(self, state: ArmState) -> None:
        """A state marked "playing" came from elsewhere (a presenter this browser follows):
        clear the mark once no new state has come for a while (the follower left, or the
        presenter's page went away), so the full panels come back."""
        self._stale_state = state
        if self._stale_timer is not None or self._session.closed:
            return
        timer = threading.Timer(_STALE_PLAYING_S, self._clear_stale_playing)
        timer.daemon = True
        self._stale_timer = timer
        timer.start()

    def _clear_stale_playing(self) -> None:
        session = self._session
        with session.lock:
            self._stale_timer = None
            if session.closed or self.playing:
                return
            state = session.state
            if not state.view.option(PLAYING_OPTION, False):
                return
            if state is not self._stale_state:  # still changing: look again later
                self._watch_stale_playing(state)
                return
            with session.batch():
                self._set_playing_view(False)

    def _set_html(self, name: str, handle: Any, content: str) -> None:
        if self._shown.get(name) != content:
            wire.set_content(handle, content)
            self._shown[name] = content

    def _draw_status(self, sample: Sample | None = None) -> None:
        player = self.player
        if sample is None and player is not None:
            sample = player.sample()
        state = self._session.state
        if sample is None:
            kinetic, potential = _rest_energy(state.params, state.q, state.qd)
            t, work, e0, scale, drift, balance = 0.0, 0.0, kinetic + potential, 0.0, 0.0, 0.0
            scale = max(abs(e0), kinetic)
        else:
            kinetic, potential = sample.kinetic, sample.potential
            t, work, e0 = sample.t, sample.work, sample.energy0
            scale, drift, balance = sample.drift_scale, sample.drift, sample.balance
        status = "playing" if self.playing else ("paused" if player is not None else "ready")
        badge = {"playing": "▶ playing", "paused": "paused", "ready": "ready (t = 0)"}[status]
        self._draw_play_button()
        dt_ms = self.settings.dt * 1e3
        page = player.page() if player is not None else (0.0, PAGE_S)
        out = [
            '<div class="rdl-sim">',
            f'<span class="st" data-testid="sim-status" data-value="{status}">{badge}</span>',
            f'<span class="time" data-testid="sim-time" data-value="{_attr(t)}">'
            f"t = {t:.3f} s</span>",
            f'<div class="n">speed {self.settings.speed:.1f}× real time, dt = {dt_ms:g} ms, '
            f"plot page {page[0]:g}–{page[1]:g} s</div>",
        ]
        if self.message:
            out.append(error_html(self.message))
        out.append("</div>")
        self._set_html("status", self.status, "".join(out))

        energy_html = _energy_table(
            kinetic, potential, e0, work, scale, drift, balance, self.playing
        )
        if self.settings.mode == "computed":
            energy_html += self._tracking_html(sample)
        energy_html += "</div>"
        self._set_html("readout", self.readout, energy_html)

    def _tracking_html(self, sample: Sample | None) -> str:
        if sample is None or sample.error is None:
            e1 = e2 = now = worst = 0.0
        else:
            e1, e2 = sample.error
            now = max(abs(e1), abs(e2))
            worst = sample.error_max or 0.0
        dropped = ", ".join(TERM_TITLES[t] for t in TERMS if t in self.settings.drop)
        model = f"model without: {dropped}" if dropped else "full model"
        return (
            '<div class="h">Tracking error e = q_r − q</div><table>'
            f"<tr><td>e1, e2 now</td><td class='v'>{_deg_text(e1)}, "
            f"{_deg_text(e2)}</td><td>°</td></tr>"
            f'<tr><td>largest |e| now</td><td class="v" data-testid="sim-tracking-error" '
            f'data-value="{_attr(now)}" data-max="{_attr(worst)}">{_deg_text(now)}</td>'
            "<td>°</td></tr>"
            f"<tr><td>largest |e| so far</td><td class='v'>{_deg_text(worst)}</td><td>°</td></tr>"
            f'</table><div class="n">Controller: {html.escape(model)}.</div>'
        )

    def _draw_charts(self) -> None:
        player = self.player
        reference_mode = self.settings.mode == "computed"
        if self.plots["error"].visible != reference_mode:
            self.plots["error"].visible = reference_mode
        if player is None:
            for joint in (1, 2):
                self.plots[f"tau{joint}"].data = _blank(8)
            self.plots["error"].data = _blank(4)
            self.plots["energy"].data = _blank(6)
            self._draw_phase(_blank(4))
            return
        page = player.page()
        playing = self.playing
        if playing:
            key = (page, player.page_end_computed(), player.generation, reference_mode)
            if key == self._chart_key:
                return
            if page == self._page and self.frames - self._chart_frame < CHART_EVERY:
                return
            self._chart_key, self._chart_frame = key, self.frames
        else:
            self._chart_key = None
        if page != self._page:
            for handle in self.plots.values():
                handle.scales = _scales(page)
            self._page = page
        # float32 while playing (half the bytes); paused, the exact values for reading off
        shape = _light if playing else tuple
        for joint in (1, 2):
            self.plots[f"tau{joint}"].data = shape(player.plot_torques(joint, marker=not playing))
        self.plots["energy"].data = shape(player.plot_energy(marker=not playing))
        self._draw_phase(shape(player.plot_phase(marker=not playing)))
        if reference_mode and player.plan.reference is not None:
            self.plots["error"].data = shape(player.plot_error(marker=not playing))

    def _draw_phase(self, data: tuple[np.ndarray, ...]) -> None:
        """The phase chart's data, and its θ̇ range when that changed (same window)."""
        scales = _phase_scales(data)
        if self.phase.scales != scales:
            self.phase.scales = scales
        self.phase.data = data

    def _sync_visibility(self) -> None:
        mode = self.settings.mode
        wanted = {
            "constant": mode == "constant",
            "pd": mode == "pd",
            "computed": mode == "computed",
            "reference": mode in REFERENCE_MODES,
            "sinusoid": self.settings.reference == "sinusoid",
            "quintic": self.settings.reference == "quintic",
        }
        for name, visible in wanted.items():
            if self.folders[name].visible != visible:
                self.folders[name].visible = visible
        note = _start_note(self.settings) if mode in REFERENCE_MODES else ""
        self._set_html(
            "formula",
            self.formula,
            f'<div class="rdl-sim"><div class="n">{html.escape(MODE_FORMULAS[mode])}</div>'
            f"{note}</div>",
        )

    def _write_widgets(self) -> None:
        """Make every widget show ``settings`` (a listener never sets what it listens to)."""
        s = self.settings
        self._writing = True
        try:
            if self.mode.value != MODE_TITLES[s.mode]:
                self.mode.value = MODE_TITLES[s.mode]
            if self.reference.value != REFERENCE_TITLES[s.reference]:
                self.reference.value = REFERENCE_TITLES[s.reference]
            dt_text = f"{s.dt * 1e3:g}"
            if self.dt.value != dt_text:
                self.dt.value = dt_text
            for key, handle in self.inputs.items():
                shown = round(sim_input(key).display(s.value(key)), 9)
                if float(handle.value) != shown:
                    handle.value = shown
            if not bool(self.trail_box.value):  # Reset everything: the trail is on again
                self.trail_box.value = True
            if bool(self.pd_gravity.value) != s.pd_gravity:
                self.pd_gravity.value = s.pd_gravity
            for term, box in self.drops.items():
                if bool(box.value) != (term in s.drop):
                    box.value = term in s.drop
            for key in list(self.errors):
                self._clear_error(key)
        finally:
            self._writing = False

    def _draw_play_button(self) -> None:
        playing = bool(self.playing)
        if self._button_playing is playing:
            return  # drawn already (this runs on every update of every session)
        self._button_playing = playing
        label, icon, colour = (
            (_PAUSE, viser.Icon.PLAYER_PAUSE, "orange")
            if playing
            else (_PLAY, viser.Icon.PLAYER_PLAY, "green")
        )
        if self.play_button.label != label:
            self.play_button.label = label
            self.play_button.icon = icon
            self.play_button.color = colour

    # ------------------------------------------------------------------ view protocol

    def update(self, state: ArmState, derived: Derived, previous: ArmState | None) -> None:
        """React to a change made elsewhere: pause and forget the run if the arm moved."""
        self._draw_play_button()
        if self._pushing:
            return
        key = (state.q, state.qd, state.qdd, state.params)
        moved = self._known is not None and key != self._known
        self._known = key
        had_run = self.player is not None
        if moved:
            was_playing = self.playing
            self._halt()
            self.player = None
            if was_playing:
                self.message = "paused: the arm was moved; Play starts again at t = 0 from there"
        if not self.playing and state.view.option(PLAYING_OPTION, False):
            self._watch_stale_playing(state)
        if moved:
            self.scrubbed = None
            self._sync_scrub()
            self._draw_trail()
        hidden = frozenset(t for t in TERMS if not state.view.shows(t))
        if hidden != self._hidden:
            self._hidden = hidden
            for joint in (1, 2):
                self.plots[f"tau{joint}"].series = _torque_series(joint, hidden)
        if moved or previous is None:
            self._draw_status()  # the energy of the new state, t = 0
            if had_run or previous is None:  # the plots of the old run go
                self._draw_charts()
            reference = reference_of(self.settings) if self.settings.mode == "computed" else None
            self.ghost.show(
                state.params,
                None if reference is None else reference.at_scalar(self.player_time())[0],
            )
        self._draw_play_button()

    def player_time(self) -> float:
        """The playhead's time (s); 0 without a run."""
        return self.player.time if self.player is not None else 0.0

    def reset(self) -> None:
        """Reset everything: stop, default settings, widgets back (before the full redraw)."""
        self._halt()
        self.player = None
        self.message = ""
        self.settings = SimSettings()
        self._known = None
        self.scrubbed = None
        self._sync_scrub()
        self._draw_trail()
        self._write_widgets()
        self._sync_visibility()

    def close(self) -> None:
        """The page went away: end the thread and wait for it (briefly)."""
        with self._session.lock:
            self._halt()
            thread, self._thread = self._thread, None
            if self._stale_timer is not None:
                self._stale_timer.cancel()
                self._stale_timer = None
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=2.0)

    @property
    def thread(self) -> threading.Thread | None:
        """The playback thread of the last Play (it may have ended)."""
        return self._thread


def attach(session: SessionAPI) -> SimulateFeature:
    """Add the Simulate feature to one browser's session."""
    with session.lock:
        feature = SimulateFeature(session)
        session.add_view(feature)
        session.on_close(feature.close)
    _FEATURES[session] = feature
    # The feature refers to the session, so the weak key alone would never expire.
    session.on_close(lambda: _FEATURES.pop(session, None))
    return feature


_FEATURES: weakref.WeakKeyDictionary[Any, SimulateFeature] = weakref.WeakKeyDictionary()


def feature_of(session: SessionAPI) -> SimulateFeature | None:
    """The Simulate feature attached to ``session``, if any."""
    return _FEATURES.get(session)


def install(app: LabAPI) -> None:
    """Feature entry point (``app.views.simulate:install``): attach to every new session."""
    app.on_session(attach)
