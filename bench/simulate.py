"""Benchmark the RK4 simulator (run by hand): steps per second and multiple of real time.

    python bench/simulate.py

Runs 10 s of simulated time at dt = 1 ms for the free arm (zero torque) and under
each controller, and prints steps/s and the multiple of real time. As a baseline
measured in the same run it also integrates the same free motion with scipy's
solve_ivp (RK45, rtol 1e-8) on a numpy right-hand side. Target: >= 100x real time
at dt = 1 ms for the headless simulate().
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from app.physics import ArmParams, simulate, torque_terms
from app.physics.control import (
    Sinusoid,
    computed_torque,
    gravity_compensation,
    pd_control,
)


def timed(fn, repeat: int = 3, clock=time.perf_counter) -> float:  # type: ignore[no-untyped-def]
    best = float("inf")
    for _ in range(repeat):
        t0 = clock()
        fn()
        best = min(best, clock() - t0)
    return best


def main() -> None:
    p = ArmParams.default()
    t_end, dt = 10.0, 1e-3
    steps = round(t_end / dt)
    ref = Sinusoid(amplitude=(0.8, 1.0), frequency=(0.5, 0.8), offset=(0.2, 0.3))
    q_ref0, qd_ref0, _ = ref.at_scalar(0.0)
    cases = [
        ("zero torque (free double pendulum)", [0.3, 1.2], [0.0, 0.0], None),
        ("gravity compensation", [0.3, 1.2], [0.0, 0.0], gravity_compensation(p)),
        ("PD to a target + gravity comp", [0.3, 1.2], [0.0, 0.0], pd_control(p, [1.0, -0.5])),
        ("computed torque, sinusoid", list(q_ref0), list(qd_ref0), computed_torque(p, ref)),
    ]
    print(f"simulate(): {t_end:g} s at dt = {dt * 1e3:g} ms = {steps} RK4 steps, best of 3")
    print("  (wall clock; the CPU-time figure excludes time lost to other processes)")
    for name, q0, qd0, law in cases:
        run = lambda q0=q0, qd0=qd0, law=law: simulate(p, q0, qd0, t_end, dt, law)  # noqa: E731
        el = timed(run)
        cpu = timed(run, clock=time.process_time)
        print(f"  {name:36s}: {steps / el:8.0f} steps/s {t_end / el:6.1f}x real time "
              f"(CPU time: {t_end / cpu:6.1f}x)  target >= 100x: "
              f"{'met' if t_end / el >= 100 else 'NOT met'}")  # fmt: skip

    # baseline in the same run: scipy's adaptive RK45 on a numpy right-hand side
    from scipy.integrate import solve_ivp

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        terms = torque_terms(p, y[:2], y[2:], np.zeros(2))
        qdd = np.linalg.solve(terms.H, -(terms.C + terms.G))
        return np.concatenate([y[2:], qdd])

    t_eval = np.arange(steps + 1) * dt
    el = timed(lambda: solve_ivp(rhs, (0.0, t_end), [0.3, 1.2, 0.0, 0.0], rtol=1e-8,
                                 atol=1e-10, t_eval=t_eval), repeat=1)  # fmt: skip
    ours = timed(lambda: simulate(p, [0.3, 1.2], [0.0, 0.0], t_end, dt))
    print("\nbaseline: scipy solve_ivp (RK45, rtol 1e-8) with a numpy right-hand side")
    print(f"  {'free arm, same 10 s':38s}: {t_end / el:7.1f}x real time; simulate() is "
          f"{el / ours:.1f}x faster")  # fmt: skip


if __name__ == "__main__":
    main()
