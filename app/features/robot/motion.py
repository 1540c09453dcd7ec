"""The robot room's motion, without viser: a torque law run forward, and what it shows.

A run starts from the pose and rates in the sliders and integrates eq. 13 solved for
q̈ (``app.physics.free_motion.driven_step``) under one of the laws of
``app.physics.serial_control``. Each frame the room shows the true q, q̇ and q̈, so
the ledger's five terms of every joint add up to the torque its motor applies (0 in
the free swing). The run keeps the last ``PLOT_S`` seconds of those terms for the
τ(t) plot, and the reference's tracking error in the computed-torque mode.

Everything here runs under the room's lock; nothing is unbounded: a frame takes at
most ``MAX_STEPS_PER_FRAME`` steps (a busy server or a stiff law plays slower), and a
run whose rates leave ``RUNAWAY_RATE`` (a law left unstable by a dropped term) stops.
"""

from __future__ import annotations

import html
import json
import math
from collections import deque
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from app.features.robot.model import TERMS, RobotState
from app.physics import SerialArm
from app.physics.free_motion import FreeState, driven_step, forward_acceleration, serial_energy
from app.physics.serial_control import SerialControl
from app.physics.split import SplitTerms
from app.state import TERM_TITLES

__all__ = [
    "MOTION_FORMULAS",
    "MOTION_MODES",
    "MOTION_TITLES",
    "MotionRun",
    "plot_series",
    "render_motion",
]

MOTION_MODES: tuple[str, ...] = ("zero", "gravity", "pd", "computed")
MOTION_TITLES: dict[str, str] = {
    "zero": "Free swing (τ = 0)",
    "gravity": "Gravity compensation (τ = G)",
    "pd": "PD control to a target q*",
    "computed": "Computed torque: track q_r(t)",
}
"""The torque-law dropdown's text of each mode."""
MOTION_FORMULAS: dict[str, str] = {
    "zero": "τ = 0: eq. 13 gives q̈ = −H⁻¹(C + G); the arm swings under its own weight.",
    "gravity": "τ = G(q): the motors carry the weights. At rest the arm stays; moving, it coasts.",
    "pd": (
        "τ = K (ω² (q* − q) − 2ω q̇) (+ G(q) if ticked), ω = 5 rad/s, K = each joint's "
        "inertia H_ii at q*: every joint settles in about a second."
    ),
    "computed": (
        "τ = H v + C + G with v = q̈_r + Kd (q̇_r − q̇) + Kp (q_r − q), Kp = 100, Kd = 20: "
        "q_r(t) = the start pose + 20° sin(2π · 0.5 t) (5 cm for a sliding joint). A "
        "ticked term is left out of the model; the tracking error shows what it does."
    ),
}
"""One line per mode: the torque law in words and symbols."""

FRAME_S = 1.0 / 30.0
"""Time between frames (30 a second)."""
STEP_S = 1.0 / 120.0
"""The integrator's longest step (classical Runge–Kutta); a stiff law takes shorter ones."""
MAX_STEPS_PER_FRAME = 16
"""Steps per frame at most: a busy server, or a law that needs short steps, plays slower."""
RUNAWAY_RATE = 1e3
"""|q̇| (rad/s or m/s) beyond which a run is stopped as having run away."""
PLOT_S = 5.0
"""The τ(t) plot shows the last 5 s."""
_PLOT_SAMPLES = round(PLOT_S / FRAME_S) + 1


@dataclass(frozen=True)
class Frame:
    """What one frame of a run gives the room: the state to show, in SI."""

    q: tuple[float, ...]
    qd: tuple[float, ...]
    qdd: tuple[float, ...]


class MotionRun:
    """One run of a torque law from ``start`` (q and q̇ of the sliders)."""

    def __init__(self, arm: SerialArm, control: SerialControl, start: RobotState) -> None:
        self.arm = arm
        self.start = start
        self.control = control
        self._law = control.law(arm)
        self.free = FreeState(0.0, start.q, start.qd)
        self.start_energy = sum(serial_energy(arm, np.array(start.q), np.array(start.qd)))
        self.energy = self.start_energy
        self.stopped = False  # a joint reached its limit
        self.ran_away = False
        self.error: tuple[float, ...] | None = None  # q_r − q (computed torque)
        self._owed_s = 0.0  # motion time not yet stepped (less than one step)
        self._times: deque[float] = deque(maxlen=_PLOT_SAMPLES)
        self._terms: deque[np.ndarray] = deque(maxlen=_PLOT_SAMPLES)  # (n, 6) each

    @property
    def mode(self) -> str:
        return self.control.mode

    def with_control(self, control: SerialControl) -> None:
        """Change the law mid-run (a term ticked or unticked); the motion goes on."""
        self._law = control.law(self.arm)
        self.control = control

    def advance(self, seconds: float) -> Frame | None:
        """Integrate about ``seconds`` of motion (fewer when steps run out); the frame
        to show, or None once the run has run away."""
        if self.ran_away:
            return None
        q = np.array(self.free.q)
        dt = min(STEP_S, self.control.max_step_s(self.arm, q))
        # whole steps; the rest of the frame's time is carried to the next frame, so
        # the motion keeps the wall clock's pace (unless the steps run out)
        self._owed_s += seconds
        steps = min(MAX_STEPS_PER_FRAME, max(1, math.floor(self._owed_s / dt)))
        self._owed_s = max(0.0, self._owed_s - steps * dt)
        if steps == MAX_STEPS_PER_FRAME:
            self._owed_s = 0.0  # out of steps: the motion plays slower, it never catches up
        free = self.free
        with np.errstate(all="ignore"):
            for _ in range(steps):
                try:
                    free = driven_step(self.arm, free, dt, self._law)
                except ValueError:  # the law's torques overflowed
                    self.ran_away = True
                    return None
                self.stopped = self.stopped or free.stopped
                if not _sane(free):
                    self.ran_away = True
                    return None
            q, qd = np.array(free.q), np.array(free.qd)
            tau = np.zeros(self.arm.n) if self._law is None else self._law(free.t, q, qd)
            qdd = forward_acceleration(self.arm, q, qd, tau)
        if not np.all(np.isfinite(qdd)):
            self.ran_away = True
            return None
        self.free = free
        self.energy = sum(serial_energy(self.arm, q, qd))
        if self.mode == "computed":
            qr, _, _ = self.control.reference(self.arm, free.t)
            self.error = tuple((qr - q).tolist())
        return Frame(free.q, free.qd, tuple(qdd.tolist()))

    def record(self, split: SplitTerms) -> None:
        """Keep this frame's five terms and total of every joint for the plot."""
        columns = [np.asarray(getattr(split, t), dtype=float) for t in (*TERMS, "total")]
        self._times.append(self.free.t)
        self._terms.append(np.stack(columns, axis=1))

    def plot_data(self, joint: int) -> tuple[np.ndarray, ...]:
        """uPlot data for joint ``joint`` (1-based): t, the five terms, the total (float32)."""
        if not self._times:
            return tuple(np.zeros(1, dtype=np.float32) for _ in range(7))
        terms = np.stack(self._terms)[:, joint - 1, :]  # (samples, 6)
        t = np.array(self._times, dtype=np.float32)
        return (t, *(terms[:, k].astype(np.float32) for k in range(6)))


def _sane(free: FreeState) -> bool:
    values = np.array((*free.q, *free.qd, free.work))
    return bool(np.all(np.isfinite(values)) and np.max(np.abs(free.qd)) < RUNAWAY_RATE)


def plot_series(joint: int, unit: str) -> tuple[dict[str, Any], ...]:
    """uPlot series of joint ``joint``'s plot: the five terms in their colours, the total."""
    from app.views.palette import TERM_COLOURS

    series: list[dict[str, Any]] = [{"label": "t (s)"}]
    for term in TERMS:
        series.append({"label": TERM_TITLES[term], "stroke": TERM_COLOURS[term], "width": 1.6})
    series.append({"label": f"τ{joint} ({unit})", "stroke": TERM_COLOURS["total"], "width": 2.4})
    return tuple(series)


def _error_text(arm: SerialArm, error: tuple[float, ...]) -> str:
    parts = []
    for i, (value, link) in enumerate(zip(error, arm.links, strict=True), start=1):
        shown = f"{math.degrees(value):+.2f}°" if link.revolute else f"{1e3 * value:+.1f} mm"
        parts.append(f"e<sub>{i}</sub> = {shown.replace('-', '−')}")
    return ", ".join(parts)


def render_motion(run: MotionRun | None, mode: str = "zero") -> str:
    """The status of a run: t, E = T + V against E0 + W, the tracking error, and why
    a run stopped. ``data-*`` carry the numbers (SI) for tests."""
    formula = html.escape(MOTION_FORMULAS[mode])
    if run is None:
        return (
            f'<div class="rdl" data-testid="robot-motion" data-t="0" data-mode="{mode}">'
            f"<div class='rdl-note'>{formula}</div>"
            "<div class='rdl-note'>Press the button to start from the pose in the sliders."
            "</div></div>"
        )
    free = run.free
    drift = run.energy - run.start_energy - free.work
    driven = run.mode != "zero"
    if run.ran_away:
        note = (
            "The motion ran away (a joint rate passed 1000 per second) and was stopped: "
            "without the term left out, this feedback is unstable for this arm."
        )
    elif run.stopped:
        note = "A joint reached its limit and stopped: the stop took energy out."
    elif driven:
        note = (
            "Energy balance: E − E0 = W, the work the motors did (∫ τᵀq̇ dt); what is left "
            "over is the integrator's error."
        )
    else:
        note = (
            "For the real arm E = T + V stays the same (energy balance): the change shown "
            "is the integrator's error (Runge–Kutta), largest when a light link whips round."
        )
    work = f"<div>W = {_num(free.work)} J (the motors' work)</div>" if driven else ""
    error = ""
    errors_attr = ""
    if run.error is not None:
        error = f"<div>tracking error q_r − q: {_error_text(run.arm, run.error)}</div>"
        errors_attr = f' data-errors="{html.escape(json.dumps(list(run.error)), quote=True)}"'
    ran = ' data-ran-away="true"' if run.ran_away else ""
    return (
        f'<div class="rdl" data-testid="robot-motion" data-t="{free.t!r}" data-mode="{run.mode}"'
        f' data-energy="{run.energy!r}" data-start-energy="{run.start_energy!r}"'
        f' data-work="{free.work!r}"{errors_attr}{ran}>'
        f"<div class='rdl-note'>{formula}</div>"
        f"<div>t = {free.t:.2f} s</div><div>E = T + V = {_num(run.energy)} J "
        f"(at the start {_num(run.start_energy)} J)</div>{work}"
        f"<div>E − E0 − W = {_small(drift)} J</div>{error}"
        f"<div class='rdl-note'>{note}</div></div>"
    )


def _num(value: float) -> str:
    from app.views.mathml import fmt

    return fmt(value, 4)


def _small(value: float) -> str:
    text = f"{value:+.1e}"
    return text.replace("-", "−")


def control_for(mode: str, arm: SerialArm, start: RobotState, base: SerialControl) -> SerialControl:
    """The law of ``mode`` for a run from ``start``: the reference is centred on the
    start pose; the PD target, the G option and the dropped terms come from ``base``."""
    target = base.target if len(base.target) == arm.n else start.q
    return replace(base, mode=mode, target=target, centre=start.q)
