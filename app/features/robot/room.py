"""The robot room: one browser's GUI and scene for a general serial arm (n joints).

Built by the server instead of the 2-link ``Session`` when the browser shows another
arm (``--arm``, ``--robot`` or the "Arm" chooser). The data flow is the lab's:

    slider callback -> RobotRoom.set_state -> recompute_robot (once) -> every view,
    inside one ``client.atomic()``, then one flush.

What it shows: the joint sliders (θi or di, their rates and accelerations; a joint's
URDF limits bound its slider), the ledger of each joint's five terms (eq. 13), the
matrix form with the coefficients h_ijk, the free-body balance of every link
(eqs. 1 and 3), and the 3D view (app.features.robot.scene).
"""

from __future__ import annotations

import contextlib
import functools
import html
import logging
import math
import re
import threading
from collections.abc import Callable, Iterator
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from app.features.robot.model import (
    TERMS,
    JointSpec,
    RobotDerived,
    RobotState,
    joint_specs,
    recompute_robot,
)
from app.features.robot.motion import (
    FRAME_S,
    MOTION_MODES,
    MOTION_TITLES,
    MotionRun,
    control_for,
    plot_series,
    render_motion,
)
from app.features.robot.panels import ledger_parts, render_matrices, render_state, torque_unit
from app.features.robot.scene import ARROW_KINDS, RobotScene, _cross
from app.physics import SerialArm
from app.physics.serial_control import SerialControl
from app.state import TERM_TITLES
from app.views.controls import SentValues, from_student
from app.viser_compat.wire import set_content, set_value

if TYPE_CHECKING:
    import viser

__all__ = ["ARM_LABEL", "RobotRoom", "render_balance"]

log = logging.getLogger(__name__)

ARM_LABEL = "Arm"
"""The chooser's label, in the 2-link house and here."""
READOUT_WIDTH = 440  # px, as the 2-link house's readouts (projector mode widens both)
PLAY_LABEL = "Let it swing (τ = 0)"
"""The start button's label in the free swing (other laws: ``START_LABEL``)."""
START_LABEL = "Start the motion"
PAUSE_LABEL = "Pause"
LAW_LABEL = "Torque law"
PLOT_EVERY_S = 0.25
"""The τ(t) plot is sent at most 4 times a second while a run plays (a class shares
one Wi-Fi: the ledger and the scene go every frame, the plot need not)."""


FREE_SHARE_1920 = (1920.0 - 440.0 - 320.0) / 1920.0
"""The share of a 1920 px window the panels leave free: the camera's own framing is
made for it."""


def uncovered_view(
    position: np.ndarray,
    look_at: np.ndarray,
    up: np.ndarray,
    window_px: float,
    left_px: float,
    right_px: float,
    fov_rad: float,
    height_px: float,
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """A camera (position, look_at) that shows what (position, look_at) frames for a
    1920 px window in the strip between a ``left_px`` and a ``right_px`` panel."""
    free = max(0.05, (window_px - left_px - right_px) / window_px)
    back = look_at + (position - look_at) * max(1.0, FREE_SHARE_1920 / free)
    distance = float(np.linalg.norm(back - look_at))
    forward = (look_at - back) / max(distance, 1e-9)
    right = np.cross(forward, up)
    right /= max(float(np.linalg.norm(right)), 1e-9)
    # the strip's centre is (left - right) / 2 px right of the canvas's centre: the
    # camera moves the other way, so that the arm lands in the strip's middle
    metres_per_px = 2.0 * distance * math.tan(fov_rad / 2.0) / max(height_px, 1.0)
    shift = -0.5 * (left_px - right_px) * metres_per_px * right
    moved_position, moved_look = back + shift, look_at + shift
    return (
        (float(moved_position[0]), float(moved_position[1]), float(moved_position[2])),
        (float(moved_look[0]), float(moved_look[1]), float(moved_look[2])),
    )


_SUBSCRIPT = re.compile(r"_(?:\{([^{}]*)\}|([A-Za-z0-9]+))")


def _subscripts(text: str) -> str:
    """Plain text with ``x_i`` and ``x_{i-1,i}`` subscripts as HTML (escaped)."""
    return _SUBSCRIPT.sub(lambda m: f"<sub>{m.group(1) or m.group(2)}</sub>", html.escape(text))


@functools.cache
def _legend() -> str:
    """The balance tab's key to the arrows' colours (static)."""
    return "".join(
        f'<div><span class="rdl-sw" style="--c:{colour}"></span>{_subscripts(caption)}</div>'
        for colour, caption in ARROW_KINDS.values()
    )


def render_balance(state: RobotState, derived: RobotDerived, scene: RobotScene | None) -> str:
    """Each link's free-body diagram checked (eqs. 1 and 3) and τ_i read off it (eq. 6)."""
    from app.views.mathml import fmt

    links = derived.links
    # one array of the vectors the check needs, (10, n, 3)
    (f_in, f_out, c, weight, inertial_force, n_in, n_out, p_joint, p_end, torque) = np.array(
        [
            (w.f_in, w.f_out, w.p_com, w.weight, w.inertial_force, w.n_in, w.n_out, w.p_joint,
             w.p_end, w.inertial_torque)
            for w in links
        ]
    ).transpose(1, 0, 2)  # fmt: skip
    # eq. 1: f_in + f_out + m g − m v̇_c = 0; eq. 3: the moments about C_i add up to 0
    forces = f_in + f_out + weight + inertial_force
    moments = n_in + n_out + _cross(p_joint - c, f_in) + _cross(p_end - c, f_out) + torque
    force_error = np.sqrt((forces**2).sum(axis=1)).tolist()
    moment_error = np.sqrt((moments**2).sum(axis=1)).tolist()
    rows = []
    kinds = state.arm.joint_types
    for k, w in enumerate(links):
        i = w.index
        kind = kinds[i - 1]
        along = "f" if kind == "prismatic" else "N"
        shown = (
            f'<span data-testid="fbd-tau{i}" data-hidden="1">?</span>'
            if state.hidden  # a lesson exercise asks for a torque-side number
            else f'<span data-testid="fbd-tau{i}" data-value="{w.tau!r}">{fmt(w.tau, 3)}</span>'
        ) + "\u00a0"  # the number keeps its unit on its line
        rows.append(
            f'<tr data-testid="balance-link{i}"><td class="rdl-nt">link {i}</td>'
            f'<td class="rdl-nt">{force_error[k]:.1e}\u00a0N</td>'
            f'<td class="rdl-nt">{moment_error[k]:.1e}\u00a0N·m</td>'
            f"<td>b<sub>{i}</sub>ᵀ{along}<sub>{i - 1},{i}</sub> = "
            f"{shown}{torque_unit(kind)}</td></tr>"
        )
    scales = ""
    if scene is not None and scene.force_scale > 0:
        scales = (
            f"<div class='rdl-note'>Scales: 1 m of arrow = {1.0 / scene.force_scale:.3g} N, "
            f"and {1.0 / scene.moment_scale:.3g} N·m for moments.</div>"
        )
    return (
        '<div class="rdl" data-testid="robot-balance">'
        '<div class="rdl-h3">Every link balances (eqs. 1 and 3)</div>'
        "<table class='rdl-entries'><tr><td></td><td>|Σ f|</td><td>|Σ M about C<sub>i</sub>|</td>"
        "<td>joint torque (eq. 6)</td></tr>" + "".join(rows) + "</table>"
        f'<div class="rdl-h3">The vectors drawn</div><div class="rdl-defs">{_legend()}</div>'
        f"{scales}</div>"
    )


def _pose_text(arm: SerialArm, q: tuple[float, ...]) -> str:
    """(30°, 45°, 0.100 m): a pose as a student reads it."""
    parts = [
        f"{math.degrees(v):.1f}°" if link.revolute else f"{v:.3f} m"
        for v, link in zip(q, arm.links, strict=True)
    ]
    return "(" + ", ".join(parts).replace("-", "−") + ")"


class RobotRoom:
    """State, GUI and scene of one browser showing ``arm``. Thread-safe (``lock``)."""

    def __init__(
        self,
        client: viser.ClientHandle,
        arm: SerialArm,
        key: str,
        *,
        urdf_path: Path | None = None,
        choices: tuple[str, ...] = (),
        on_choose: Callable[[str], object] | None = None,
    ) -> None:
        self.client = client
        self.arm = arm
        self.key = key
        self.lock = threading.RLock()
        self.closed = False
        self._state = RobotState.default(arm)
        self._derived = recompute_robot(self._state)
        self.recomputes = 0
        self._on_choose = on_choose
        self.specs: tuple[JointSpec, ...] = joint_specs(arm)
        self.sliders: dict[str, Any] = {}
        self.toggles: dict[str, Any] = {}
        self._sent = SentValues()  # a slider's value as its student sent it
        self._close_callbacks: list[Callable[[], object]] = []
        self.features: dict[str, Any] = {}
        """What features keep for this browser, by name (``"lesson"``: its lesson panel)."""
        self._views: list[Any] = []  # feature views (a lecture's panels), see add_view
        self._drawn: RobotState | None = None  # the state the last redraw showed
        self._player: threading.Thread | None = None
        self._playing = threading.Event()
        self._run_: MotionRun | None = None
        self._control = SerialControl()  # the law chosen; its vectors are set per run
        self._plot_joint = 1
        self._plotted_at = -math.inf
        self._build(choices, urdf_path)

    # ------------------------------------------------------------------ reading

    @property
    def state(self) -> RobotState:
        return self._state

    @property
    def derived(self) -> RobotDerived:
        return self._derived

    # ------------------------------------------------------------------ changing

    def set_state(self, state: RobotState) -> bool:
        """Make ``state`` current: one recompute, one atomic redraw. False if unchanged."""
        with self.lock:
            if self.closed or state == self._state:
                return False
            self._state = state
            self._derived = recompute_robot(state)
            self.recomputes += 1
            self._draw()
            return True

    def reset(self) -> None:
        """Every joint and option back to the default."""
        self.set_state(RobotState.default(self.arm))

    def close(self) -> None:
        """The browser left or switched arm: stop the swing, run the close hooks."""
        self._playing.clear()
        with self.lock:
            if self.closed:
                return
            self.closed = True
            hooks = [getattr(v, "close", None) for v in self._views]
        for hook in hooks:
            if callable(hook):
                try:
                    hook()
                except Exception:
                    log.exception("a view of the robot room failed to close")
        for callback in self._close_callbacks:
            try:
                callback()
            except Exception:
                log.exception("a close hook of the robot room failed")

    # What projector mode (app.features.lecture.projector) needs of a page, as a Session has it.

    @property
    def gui(self) -> Any:
        return self.client.gui

    @property
    def scene(self) -> Any:
        return self.client.scene

    @contextlib.contextmanager
    def batch(self) -> Iterator[None]:
        """Group GUI and scene updates into one message."""
        with self.lock:
            with self.client.atomic():
                yield
            self.client.flush()

    def redraw(self) -> None:
        with self.lock:
            if not self.closed:
                self._draw()

    def on_close(self, callback: Callable[[], object]) -> None:
        self._close_callbacks.append(callback)

    # What a feature view needs of a page, as a Session has it (a lecture's panels).

    def add_view(self, view: Any, *, draw: bool = True) -> Any:
        """Register ``view``: ``view.update(state, derived, previous)`` runs after every
        redraw (and now, unless ``draw`` is False); ``view.close()`` when the room closes."""
        if not callable(getattr(view, "update", None)):
            raise TypeError(f"{view!r} has no update(state, derived, previous) method")
        with self.lock:
            self._views.append(view)
            if draw and not self.closed:
                with self.client.atomic():
                    view.update(self._state, self._derived, None)
                self.client.flush()
        return view

    def add_tab(self, label: str, icon: Any = None, *, where: str = "controls") -> Any:
        """A new tab (use ``with`` to fill it): in the controls' tab group, or
        ``where="readouts"`` in the readouts panel."""
        if where == "controls":
            return self.tabs.add_tab(label, icon)
        if where == "readouts":
            return self.readouts.add_tab(label, icon)
        raise ValueError(f"where must be 'controls' or 'readouts' (got {where!r})")

    # ------------------------------------------------------------------ motion

    @property
    def playing(self) -> bool:
        return self._playing.is_set()

    @property
    def motion(self) -> MotionRun | None:
        """The current run (None before the first start, or after Reset)."""
        return self._run_

    def toggle_play(self) -> None:
        """Start the chosen torque law from the current pose, or pause it."""
        if self.playing:
            self.pause()
        else:
            self.play()

    def play(self) -> None:
        with self.lock:
            if self.closed or self.playing:
                return
            state, run = self._state, self._run_
            if run is None or run.ran_away or run.free.q != state.q or run.free.qd != state.qd:
                # a new run from what the sliders show
                control = control_for(self._control.mode, self.arm, state, self._control)
                self._run_ = MotionRun(self.arm, control, state)
                self._plotted_at = -math.inf
            self._playing.set()
            self.play_button.label = PAUSE_LABEL
            self._player = threading.Thread(target=self._loop, name="rdl-motion", daemon=True)
            self._player.start()

    def pause(self) -> None:
        self._playing.clear()
        with self.lock:
            if not self.closed:
                self.play_button.label = self._start_label()
                if self._run_ is not None:
                    self._draw_plot(force=True)

    def back_to_start(self) -> None:
        """Pause and put the arm back where the run started."""
        self.pause()
        with self.lock:
            if self._run_ is not None:
                self.set_state(self._run_.start)
                self._run_ = None
                self._show_run()

    def set_control(self, control: SerialControl) -> None:
        """Choose the torque law. Another mode pauses and starts afresh; a term ticked
        or unticked (or PD's G) changes the law of the run in progress."""
        with self.lock:
            if self.closed or control == self._control:
                return
            new_mode = control.mode != self._control.mode
            self._control = control
            if new_mode:
                self.pause()
                self._run_ = None
            elif self._run_ is not None:
                run = self._run_
                target = control.target if len(control.target) == self.arm.n else run.control.target
                run.with_control(replace(control, target=target, centre=run.control.centre))
            with self.client.atomic():
                self._show_run()
                self._show_law_controls()
                self.play_button.label = PAUSE_LABEL if self.playing else self._start_label()
            self.client.flush()

    def set_target_here(self) -> None:
        """PD's target q* becomes the pose in the sliders."""
        with self.lock:
            self.set_control(replace(self._control, target=self._state.q))

    def _start_label(self) -> str:
        return PLAY_LABEL if self._control.mode == "zero" else START_LABEL

    def _loop(self) -> None:
        import time

        last = time.perf_counter()
        while self._playing.is_set() and not self.closed:
            time.sleep(FRAME_S)
            now = time.perf_counter()
            budget = min(now - last, 4 * FRAME_S)  # a late frame does not catch up at once
            last = now
            try:
                self._advance(budget)
            except Exception:
                log.exception("the motion stopped")
                self._playing.clear()

    def _advance(self, seconds: float) -> None:
        with self.lock:
            run = self._run_
            if run is None or not self._playing.is_set() or self.closed:
                return
            frame = run.advance(seconds)
            with self.client.atomic():
                if frame is None:  # ran away: stop, and say why
                    self._playing.clear()
                    self.play_button.label = self._start_label()
                else:
                    # the true rates and accelerations (a slider shows them clipped to its
                    # range), so that each joint's five terms add up to its motor's τ
                    self.set_state(self._state.replace(q=frame.q, qd=frame.qd, qdd=frame.qdd))
                    run.record(self._derived.split)
                self._show_run()
                self._draw_plot()
            self.client.flush()

    def _show_run(self) -> None:
        run = self._run_
        set_content(self.motion_html, render_motion(run, self._control.mode))
        reference = None
        if run is not None and run.mode == "computed" and not run.ran_away:
            qr, _, _ = run.control.reference(self.arm, run.free.t)
            reference = qr
        self.scene_view.show_reference(reference)

    def _draw_plot(self, *, force: bool = False) -> None:
        import time

        run = self._run_
        now = time.monotonic()
        if run is None or (not force and now - self._plotted_at < PLOT_EVERY_S):
            return
        self._plotted_at = now
        self.plot.data = run.plot_data(self._plot_joint)

    def _show_law_controls(self) -> None:
        mode = self._control.mode
        self.gravity_box.visible = mode == "pd"
        self.target_button.visible = mode == "pd"
        for box in self.drop_boxes.values():
            box.visible = mode == "computed"
        target = self._control.target if len(self._control.target) == self.arm.n else None
        if mode == "pd":
            shown = target if target is not None else "the pose in the sliders at the start"
            text = shown if isinstance(shown, str) else _pose_text(self.arm, shown)
            self.target_html.content = (
                f'<div class="rdl rdl-note" data-testid="robot-target">q* = {text}</div>'
            )
        self.target_html.visible = mode == "pd"

    # ------------------------------------------------------------------ building

    def _build(self, choices: tuple[str, ...], urdf_path: Path | None) -> None:
        from app.views.panels import PANEL_CSS

        client, gui, state = self.client, self.client.gui, self._state
        gui.configure_theme(control_width="medium", show_share_button=False, show_logo=False)
        gui.set_panel_label("Robot Dynamics Lab")
        gui.main_panel.dock_right()
        gui.add_html(PANEL_CSS)
        if self._on_choose is not None:  # none in a lecture: the class shares one arm
            options = choices if self.key in choices else (*choices, self.key)
            self.chooser = gui.add_dropdown(
                ARM_LABEL,
                options,
                initial_value=self.key,
                hint="Switch to another arm (the lecture's 2-link arm is lecture2)",
            )
            self.chooser.on_update(self._chosen)
        gui.add_html(
            f'<div class="rdl rdl-note" data-testid="arm-title">{html.escape(self.arm.name)}: '
            f"{self.arm.n} joints ({html.escape(', '.join(self.arm.joint_types))}). "
            "The terms are lecture eq. 13 for n joints.</div>"
        )
        self.error = gui.add_html("", visible=False)
        with gui.add_folder("Joint state  q, q̇, q̈"):
            for spec in self.specs:
                value = spec.display(getattr(state, spec.group)[spec.index])
                handle = gui.add_slider(
                    spec.label,
                    min=spec.minimum,
                    max=spec.maximum,
                    step=spec.step,
                    initial_value=round(min(max(value, spec.minimum), spec.maximum), 9),
                )
                self._sent.watch(spec.key, handle)  # first: on viser's event loop
                handle.on_update(self._slider_callback(spec))
                self.sliders[spec.key] = handle
        tabs = self.tabs = gui.add_tab_group()
        with tabs.add_tab("Show"):
            for term in TERMS:
                box = gui.add_checkbox(TERM_TITLES[term], state.shows(term))
                box.on_update(self._term_callback(term))
                self.toggles[term] = box
            self.axes_box: Any = gui.add_checkbox(
                "joint axes b_i", state.axes, hint="τ_i is the moment's component along b_i (eq. 6)"
            )
            self.axes_box.on_update(lambda e: self._set_flag(e, "axes", bool(self.axes_box.value)))
            self.fbd_box: Any = gui.add_checkbox(
                "free-body vectors", state.fbd, hint="forces and moments on every link"
            )
            self.fbd_box.on_update(lambda e: self._set_flag(e, "fbd", bool(self.fbd_box.value)))
            reset = gui.add_button("Reset")
            reset.on_click(lambda _e: self._reset_clicked())
            fit = gui.add_button("Fit view", hint="Put the camera back in front of the arm")
            fit.on_click(lambda _e: self.frame())
        with tabs.add_tab("Motion"):
            gui.add_html(
                '<div class="rdl rdl-note">A motor torque law drives the arm: eq. 13 solved '
                "for q̈ = H⁻¹(τ − C − G). Each joint's five terms add up to its motor's τ "
                "(0 in the free swing). A joint that reaches its limit stops there.</div>"
            )
            self.law_box: Any = gui.add_dropdown(
                LAW_LABEL,
                [MOTION_TITLES[m] for m in MOTION_MODES],
                initial_value=MOTION_TITLES["zero"],
                hint="what the motors do while the arm moves",
            )
            self.law_box.on_update(lambda _e: self._law_chosen())
            self.gravity_box = gui.add_checkbox(
                "PD adds G(q)", True, hint="without it the arm sags below q*", visible=False
            )
            self.gravity_box.on_update(lambda _e: self._law_option_changed())
            self.target_html = gui.add_html("", visible=False)
            self.target_button = gui.add_button(
                "Target q* = this pose", hint="the pose in the sliders", visible=False
            )
            self.target_button.on_click(lambda _e: self.set_target_here())
            self.drop_boxes: dict[str, Any] = {}
            for term in TERMS:
                box = gui.add_checkbox(
                    f"leave out: {TERM_TITLES[term]}",
                    False,
                    hint="the computed torque's model leaves this term out",
                    visible=False,
                )
                box.on_update(lambda _e: self._law_option_changed())
                self.drop_boxes[term] = box
            self.play_button = gui.add_button(PLAY_LABEL, hint="run the torque law from this pose")
            self.play_button.on_click(lambda _e: self.toggle_play())
            back = gui.add_button("Back to the start", hint="the pose the motion started from")
            back.on_click(lambda _e: self.back_to_start())
            self.motion_html = gui.add_html(render_motion(None))
        self.state_html = gui.add_html(render_state(state, self.key))

        readouts = gui.add_panel()
        self.readouts = readouts
        with readouts.add_tab("Torques"):
            # one element per part (ledger_parts): a change rewrites the rows, and the
            # formulas (MathML) only when the terms shown change
            self.ledger = [gui.add_html(part) for part in ledger_parts(state, self._derived)]
        with readouts.add_tab("Matrices"):
            self.matrices = gui.add_html(render_matrices(state, self._derived))
        with readouts.add_tab("Free body"):
            self.balance = gui.add_html("")
        with readouts.add_tab("τ(t) plots"):
            gui.add_html(
                '<div class="rdl rdl-note">One joint\'s torque over the last 5 s of a motion '
                "(Motion tab), split into the five terms of eq. 13 in their colours; black: "
                "the total, the motor's τ.</div>"
            )
            self.plot_joint_box: Any = gui.add_dropdown(
                "Joint", [f"joint {i}" for i in range(1, self.arm.n + 1)], initial_value="joint 1"
            )
            self.plot_joint_box.on_update(lambda _e: self._plot_joint_chosen())
            self.plot = gui.add_uplot(
                tuple(np.zeros(1, dtype=np.float32) for _ in range(7)),
                cast(Any, plot_series(1, torque_unit(self.arm.joint_types[0]))),
                title="τ1(t) by term",
                scales={"x": {"time": False}},
                axes=({"label": "t (s)"}, {"size": 52}),
                legend={"live": False},
                padding=(10, 16, 0, 0),
                aspect=1.55,
            )
        readouts.dock_left()
        readouts.set_width(READOUT_WIDTH)
        from app.features.lecture.projector import attach
        from app.views.framing import add_view_size_box

        attach(self)  # "Large text (projector mode)", as in the 2-link house
        # The page reports its canvas size (CSS px) into a hidden field, so that the
        # side panels can take a share of a small window, as in the 2-link house.
        self.size_box = add_view_size_box(gui, self.on_close)
        self.size_box.on_update(self._on_size)

        self.scene_view = RobotScene(client, state, urdf_path)
        self._framed = False
        client.scene.set_up_direction("+y" if self.scene_view.planar else "+z")
        client.camera.on_update(self._first_camera)
        with self.lock:
            self._draw()

    def _on_size(self, _event: Any) -> None:
        from app.features.lecture.projector import projector_of
        from app.views.framing import parse_view_size

        size = parse_view_size(str(self.size_box.value))  # None for anything odd
        if size is None or self.closed:
            return
        if projector_of(self).fit_window(size[0]) and self._framed:
            self.frame()  # before the first camera report, that report frames

    def _first_camera(self, _camera: Any) -> None:
        # The browser reports its camera once it has a canvas: only then does
        # setting it stick. Frame the arm the first time.
        if not self._framed and not self.closed:
            self._framed = True
            self.frame()

    def frame(self) -> None:
        """Point the camera at the arm (planar: from the front; spatial: front-right,
        above), in the part of the canvas that no panel covers: further back when the
        panels leave less of the window, and moved toward the wider gap."""
        from app.features.lecture.projector import projector_of

        position, look_at, up = self.scene_view.camera(self._derived)
        camera = self.client.camera
        projector = projector_of(self)
        readouts, controls = projector.widths
        window = projector.window_width
        if window is None:
            try:
                window = float(camera.image_width) + readouts + controls
            except Exception:  # the browser has not reported its canvas yet
                window = None
        if window is not None and window > readouts + controls + 50:
            position, look_at = uncovered_view(
                np.array(position),
                np.array(look_at),
                np.array(up),
                window,
                float(readouts),
                float(controls),
                float(getattr(camera, "fov", 0.7) or 0.7),
                float(getattr(camera, "image_height", 0) or 0) or 0.6 * window,
            )
        with self.client.atomic():
            camera.up_direction = up
            camera.position = position
            camera.look_at = look_at
        self.client.flush()

    def _draw(self) -> None:
        state, derived = self._state, self._derived
        client = self.client
        with client.atomic():
            self.scene_view.update(state, derived)
            # quick writes (app.viser_compat.wire): the same messages as the setters
            for handle, part in zip(self.ledger, ledger_parts(state, derived), strict=True):
                set_content(handle, part)  # writes only a part that changed
            set_content(self.matrices, render_matrices(state, derived))
            set_content(self.balance, render_balance(state, derived, self.scene_view))
            set_content(self.state_html, render_state(state, self.key))
            self._sync_controls(state)
            previous, self._drawn = self._drawn, state
            for view in self._views:
                try:
                    view.update(state, derived, previous)
                except Exception:
                    log.exception("a view of the robot room failed")
        client.flush()

    def _sync_controls(self, state: RobotState) -> None:
        """Controls show the state (after Reset, a refused value, or a motion frame).

        Written without running the controls' callbacks (``set_value``): they would
        ignore a write of the server's own (``from_student``) anyway."""
        for spec in self.specs:
            handle = self.sliders[spec.key]
            shown = spec.display(getattr(state, spec.group)[spec.index])
            # 9 decimals: 30° would otherwise show as 30.000000000000004 (rad -> deg)
            shown = round(min(max(shown, spec.minimum), spec.maximum), 9)
            if abs(float(handle.value) - shown) > 1e-9 * (1.0 + abs(shown)):
                set_value(handle, shown)
        for term, box in self.toggles.items():
            if bool(box.value) != state.shows(term):
                set_value(box, state.shows(term))
        if bool(self.axes_box.value) != state.axes:
            set_value(self.axes_box, state.axes)
        if bool(self.fbd_box.value) != state.fbd:
            set_value(self.fbd_box, state.fbd)

    # ------------------------------------------------------------------ callbacks

    def _show_error(self, message: str | None) -> None:
        from app.views.controls import error_html

        if message is None:
            if self.error.visible:
                self.error.visible = False
            return
        self.error.content = error_html(message)
        self.error.visible = True

    def _slider_callback(self, spec: JointSpec) -> Callable[[Any], None]:
        def callback(event: Any) -> None:
            if not from_student(event):
                return
            value = self._sent.take(spec.key, self.sliders[spec.key])
            if self.playing:  # the student takes the arm: the swing pauses
                self.pause()
            with self.lock:
                try:
                    si = spec.check(value)
                except ValueError as exc:
                    with self.client.atomic():
                        self._show_error(str(exc))
                        self._sync_controls(self._state)
                    self.client.flush()
                    return
                self._show_error(None)
                self.set_state(self._state.with_joint(spec, si))

        return callback

    def _term_callback(self, term: str) -> Callable[[Any], None]:
        def callback(event: Any) -> None:
            if not from_student(event):
                return
            with self.lock:
                terms = set(self._state.visible_terms)
                (terms.add if bool(self.toggles[term].value) else terms.discard)(term)
                self.set_state(self._state.replace(visible_terms=frozenset(terms)))

        return callback

    def _set_flag(self, event: Any, name: str, value: bool) -> None:
        if not from_student(event):
            return
        with self.lock:
            self.set_state(self._state.replace(**{name: value}))

    def _reset_clicked(self) -> None:
        self.pause()
        with self.lock:
            self._run_ = None
            self._show_run()
            self._show_error(None)
            self.reset()

    def _law_chosen(self) -> None:
        titles = {title: mode for mode, title in MOTION_TITLES.items()}
        mode = titles.get(str(self.law_box.value))
        with self.lock:
            if mode is None:  # the browser can send anything
                self._show_error(f"{LAW_LABEL}: unknown choice {str(self.law_box.value)[:40]!r}")
                self.law_box.value = MOTION_TITLES[self._control.mode]
                return
            self._show_error(None)
            self.set_control(replace(self._control, mode=mode))

    def _law_option_changed(self) -> None:
        with self.lock:
            drop = frozenset(t for t, box in self.drop_boxes.items() if bool(box.value))
            self.set_control(
                replace(self._control, pd_gravity=bool(self.gravity_box.value), drop=drop)
            )

    def _plot_joint_chosen(self) -> None:
        value = str(self.plot_joint_box.value)
        options = [f"joint {i}" for i in range(1, self.arm.n + 1)]
        with self.lock:
            if value not in options:
                self._show_error(f"Joint: unknown choice {value[:40]!r}")
                self.plot_joint_box.value = f"joint {self._plot_joint}"
                return
            self._plot_joint = options.index(value) + 1
            i = self._plot_joint
            with self.client.atomic():
                self.plot.series = cast(
                    Any, plot_series(i, torque_unit(self.arm.joint_types[i - 1]))
                )
                self.plot.title = f"τ{i}(t) by term"
                if self._run_ is not None:
                    self._draw_plot(force=True)
            self.client.flush()

    def _chosen(self, _event: Any) -> None:
        choice = str(self.chooser.value)
        if choice == self.key or self._on_choose is None:
            return
        self._on_choose(choice)
