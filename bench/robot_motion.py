"""Cost of one frame of the robot room's motion, per arm and torque law.

A frame (app.features.robot.motion.MotionRun.advance of 1/30 s) takes the law's
stable Runge–Kutta steps (at most 16) and the forward dynamics of the shown state.
For each shipped arm and each law this prints the median milliseconds per frame,
its ratio to a baseline measured in the same run (one ``term_split`` of that arm,
the cost of one slider move's physics), the share of one core a playing room takes
at 30 frames a second, and the simulated seconds per frame against the 1/30 s a
frame stands for (1.00: the motion keeps the clock's pace; less: it plays slower).

Usage: python bench/robot_motion.py [--frames N]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from app.features.robot.model import RobotState
from app.features.robot.motion import FRAME_S, MOTION_MODES, MotionRun, control_for
from app.physics import term_split
from app.physics.serial_control import SerialControl
from app.robots import load_robot

ARMS = ("planar3", "elbow3", "scara", "arm6")


def frame_ms(name: str, mode: str, frames: int) -> tuple[float, float]:
    """(median ms per frame, simulated s per frame) of ``mode`` on arm ``name``."""
    arm = load_robot(name)
    state = RobotState.default(arm)
    run = MotionRun(arm, control_for(mode, arm, state, SerialControl(mode=mode)), state)
    run.advance(FRAME_S)
    samples = []
    t0 = run.free.t
    for _ in range(frames):
        start = time.perf_counter()
        run.advance(FRAME_S)
        samples.append(time.perf_counter() - start)
    return 1e3 * statistics.median(samples), (run.free.t - t0) / frames


def baseline_ms(name: str, repeats: int = 200) -> float:
    arm = load_robot(name)
    state = RobotState.default(arm)
    q, qd, qdd = (np.array(v) for v in (state.q, state.qd, state.qdd))
    term_split(arm, q, qd, qdd)
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        term_split(arm, q, qd, qdd)
        samples.append(time.perf_counter() - start)
    return 1e3 * statistics.median(samples)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=60)
    args = parser.parse_args()
    print(f"robot_motion: {args.frames} frames of 1/30 s per arm and law")
    print("  arm      law       ms/frame  × term_split  core share  sim s / frame s")
    for name in ARMS:
        base = baseline_ms(name)
        for mode in MOTION_MODES:
            ms, sim = frame_ms(name, mode, args.frames)
            share = ms / (1e3 * FRAME_S)
            print(
                f"  {name:<8} {mode:<9} {ms:8.2f}  {ms / base:12.1f}  {share:10.0%}"
                f"  {sim / FRAME_S:15.2f}"
            )
        print(f"  {name:<8} baseline term_split: {base:.3f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
