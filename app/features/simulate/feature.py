"""``SimulateFeature``: one browser's Simulate tab, its playback thread and its plots."""

from __future__ import annotations

import html
import logging
import math
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import viser

from app.features.simulate.constants import (
    _BACK,
    _DROP_HINTS,
    _MAX_FRAME_S,
    _PAUSE,
    _PLAY,
    _STALE_PLAYING_S,
    _STEP,
    _TRAIL_COLOUR,
    CHART_EVERY,
    CSV_NAME,
    FRAME_HZ,
    SCRUB_LABEL,
    STEP_S,
    TRAIL_EVERY,
    TRAIL_PATH,
    TRAIL_S,
    TRAIL_SEGMENTS,
)
from app.features.simulate.ghost import GhostArm
from app.features.simulate.html import (
    SIM_CSS,
    _attr,
    _deg_text,
    _energy_table,
    _rest_energy,
    _start_note,
    error_html,
)
from app.features.simulate.plots import (
    _ENERGY_PLOT_SERIES,
    _ERROR_SERIES,
    _PHASE_SCALES,
    _PHASE_SERIES,
    PHASE_TITLE,
    _blank,
    _light,
    _phase_scales,
    _scales,
    _torque_series,
)
from app.protocols import SessionAPI
from app.simulation import (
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
from app.state import TERM_TITLES, TERMS, ArmState, Derived
from app.views.panels import PLAYING_OPTION
from app.viser_compat import wire
from app.viser_compat.colour import line_rgb

# --------------------------------------------------------------------------- feature


log = logging.getLogger(__name__)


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
            line_rgb(_TRAIL_COLOUR),  # app.viser_compat.colour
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
