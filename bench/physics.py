"""Benchmark the physics core against Pinocchio on the same 2-link arm (run by hand).

    python bench/physics.py

Prints the start-up cost of ``import app.physics``, the time of one ``torque_terms``
call, the time per state over 10,000 states, and the same work done by Pinocchio
(rnea + crba + computeGeneralizedGravity) measured in this run, with the ratios.
Targets: one state within 3x of Pinocchio; over 10,000 states at least 10x faster
per state than a Python loop of Pinocchio calls; start-up well under 2 s.
"""

from __future__ import annotations

import subprocess
import sys
import time
import timeit
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from app.physics import ArmParams, torque_terms


def pinocchio_arm(p: ArmParams):  # type: ignore[no-untyped-def]
    """The same arm built in code: two revolute-z joints, link frames along the link."""
    import pinocchio as pin

    model = pin.Model()
    model.gravity.linear = np.array([0.0, -p.g, 0.0])
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "joint1")
    inertia1 = pin.Inertia(p.m1, np.array([p.lc1, 0.0, 0.0]), np.diag([0.0, 0.0, p.I1]))
    model.appendBodyToJoint(j1, inertia1, pin.SE3.Identity())
    j2 = model.addJoint(
        j1, pin.JointModelRZ(), pin.SE3(np.eye(3), np.array([p.l1, 0, 0])), "joint2"
    )
    inertia2 = pin.Inertia(p.m2, np.array([p.lc2, 0.0, 0.0]), np.diag([0.0, 0.0, p.I2]))
    model.appendBodyToJoint(j2, inertia2, pin.SE3.Identity())
    return pin, model, model.createData()


def best(fn, number: int, repeat: int = 7) -> float:  # type: ignore[no-untyped-def]
    """Best time per call in seconds."""
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def startup_seconds() -> tuple[float, float]:
    root = Path(__file__).resolve().parent.parent
    code = (
        "import time; t = time.perf_counter(); import app.physics; print(time.perf_counter() - t)"
    )
    runs = []
    for _ in range(5):
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             check=True, cwd=root)  # fmt: skip
        runs.append((float(out.stdout), time.perf_counter() - t0))
    return min(r[0] for r in runs), min(r[1] for r in runs)


def main() -> None:
    p = ArmParams.default()
    pin, model, data = pinocchio_arm(p)
    rng = np.random.default_rng(0)
    q, qd, qdd = (rng.normal(size=2) for _ in range(3))

    # agreement first: a benchmark of wrong numbers is worthless
    worst = 0.0
    for _ in range(100):
        a, b, c = (rng.normal(size=2) * 3 for _ in range(3))
        ours = torque_terms(p, a, b, c)
        worst = max(
            worst,
            float(np.abs(ours.total - pin.rnea(model, data, a, b, c)).max()),
            float(np.abs(ours.H - pin.crba(model, data, a)).max()),
            float(np.abs(ours.G - pin.computeGeneralizedGravity(model, data, a)).max()),
        )
    print(f"agreement with Pinocchio over 100 random states: max |difference| = {worst:.2e}")

    def pin_once() -> None:
        pin.rnea(model, data, q, qd, qdd)
        pin.crba(model, data, q)
        pin.computeGeneralizedGravity(model, data, q)

    t_pin = best(pin_once, 20000)
    t_ours = best(lambda: torque_terms(p, q, qd, qdd), 20000)
    q_list, qd_list, qdd_list = q.tolist(), qd.tolist(), qdd.tolist()
    t_ours_list = best(lambda: torque_terms(p, q_list, qd_list, qdd_list), 20000)
    print("\none state")
    print(f"  Pinocchio rnea + crba + gravity : {t_pin * 1e6:8.2f} us per call")
    print(f"  torque_terms (numpy inputs)     : {t_ours * 1e6:8.2f} us per call")
    print(f"  torque_terms (list inputs)      : {t_ours_list * 1e6:8.2f} us per call")
    ratio = t_ours / t_pin
    print(f"  ratio torque_terms / Pinocchio  : {ratio:8.2f}x  (target <= 3x: "
          f"{'met' if ratio <= 3 else 'NOT met'})")  # fmt: skip

    n = 10_000
    Q, QD, QDD = (rng.normal(size=(n, 2)) for _ in range(3))

    def pin_loop() -> None:
        for i in range(n):
            pin.rnea(model, data, Q[i], QD[i], QDD[i])
            pin.crba(model, data, Q[i])
            pin.computeGeneralizedGravity(model, data, Q[i])

    t_loop = best(pin_loop, 1, repeat=5) / n
    t_batch = best(lambda: torque_terms(p, Q, QD, QDD), 5, repeat=5) / n
    print(f"\n{n} states")
    print(f"  Python loop of Pinocchio calls  : {t_loop * 1e9:8.1f} ns per state")
    print(f"  torque_terms on (N, 2) arrays   : {t_batch * 1e9:8.1f} ns per state")
    speedup = t_loop / t_batch
    print(f"  speed-up per state              : {speedup:8.1f}x  (target >= 10x: "
          f"{'met' if speedup >= 10 else 'NOT met'})")  # fmt: skip

    inside, total = startup_seconds()
    print("\nstart-up")
    print(f"  import app.physics              : {inside * 1e3:8.1f} ms (the kernels are generated")
    print(f"  python -c 'import app.physics'  : {total * 1e3:8.1f} ms  code, no sympy at start-up)")
    print(f"  target < 2000 ms                : {'met' if total < 2.0 else 'NOT met'}")


if __name__ == "__main__":
    main()
