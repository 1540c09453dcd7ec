"""The robot room's motion without a browser (app.features.robot.motion.MotionRun):
each law keeps the clock's pace, every frame is the law's own forward dynamics, the
plot keeps what was shown, and a run that runs away stops and says so."""

from __future__ import annotations

import numpy as np
import pytest

from app.features.robot.model import TERMS, RobotState, recompute_robot
from app.features.robot.motion import (
    FRAME_S,
    MOTION_MODES,
    PLOT_S,
    MotionRun,
    control_for,
    render_motion,
)
from app.physics.free_motion import FreeState, forward_acceleration
from app.physics.serial_control import SerialControl
from app.robots import load_robot


def _run(name: str, mode: str) -> MotionRun:
    arm = load_robot(name)
    start = RobotState.default(arm)
    return MotionRun(arm, control_for(mode, arm, start, SerialControl(mode=mode)), start)


@pytest.mark.parametrize("mode", MOTION_MODES)
def test_a_second_of_frames_is_a_second_of_motion_and_each_frame_is_the_laws_dynamics(
    mode: str,
) -> None:
    run = _run("planar3", mode)
    law = run.control.law(run.arm)
    for _ in range(30):
        frame = run.advance(FRAME_S)
        assert frame is not None
    assert run.free.t == pytest.approx(1.0, abs=FRAME_S)  # the clock's pace
    q, qd = np.array(frame.q), np.array(frame.qd)
    tau = np.zeros(3) if law is None else law(run.free.t, q, qd)
    np.testing.assert_allclose(frame.qdd, forward_acceleration(run.arm, q, qd, tau), atol=1e-9)
    # what the ledger then shows: the five terms of every joint add up to its motor's τ
    shown = recompute_robot(RobotState(run.arm, frame.q, frame.qd, frame.qdd))
    np.testing.assert_allclose(shown.split.total, tau, atol=1e-8)


def test_the_plot_keeps_the_last_five_seconds_of_what_was_shown() -> None:
    run = _run("planar3", "computed")
    for _ in range(200):  # more than 5 s
        frame = run.advance(FRAME_S)
        assert frame is not None
        run.record(recompute_robot(RobotState(run.arm, frame.q, frame.qd, frame.qdd)).split)
    t, *columns = run.plot_data(2)
    assert len(columns) == len(TERMS) + 1
    assert t[-1] - t[0] == pytest.approx(PLOT_S, abs=2 * FRAME_S)
    np.testing.assert_allclose(sum(columns[:-1]), columns[-1], atol=1e-3)  # float32
    assert run.error is not None and len(run.error) == 3


def test_a_run_whose_rates_run_away_stops_and_says_so() -> None:
    run = _run("planar3", "zero")
    run.free = FreeState(0.0, run.free.q, (2e3, 0.0, 0.0))  # far past RUNAWAY_RATE
    assert run.advance(FRAME_S) is None
    assert run.ran_away and run.advance(FRAME_S) is None  # it stays stopped
    html = render_motion(run, "zero")
    assert 'data-ran-away="true"' in html and "ran away" in html
