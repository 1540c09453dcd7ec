"""Benchmark the physics core against Pinocchio on the same 2-link arm (run by hand).

    python bench/physics.py

Prints the start-up cost of ``import app.physics``, the time of one ``torque_terms``
call, the time per state over 10,000 states, and the same work done by Pinocchio
(rnea + crba + computeGeneralizedGravity) measured in this run, with the ratios.
Targets: one state within 3x of Pinocchio; over 10,000 states at least 10x faster
per state than a Python loop of Pinocchio calls; start-up well under 2 s.

Then the n-joint arms (``term_split`` on a ``SerialArm``: Newton-Euler passes for tau,
H, G and every Christoffel coefficient h_ijk) against Pinocchio's rnea + crba +
computeGeneralizedGravity + computeCoriolisMatrix on the same arm: the planar 3- and
6-link arms and the shipped spatial elbow3 and arm6. Targets: one state at most 4x
Pinocchio; 10,000 states at least 5x faster per state than a Python loop of Pinocchio.
Both sides are timed in alternating order over several repeats; the figures are medians
and each ratio is the median of the ratios within one repeat, so a busy machine slows
both sides alike. ``--serial`` runs only this part.

Times are the processor time of this process (time.process_time), for our code and
Pinocchio alike: on a machine shared with other work, wall-clock time mostly measures
the waits for a core. ``--wall`` measures wall-clock time instead.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
import timeit
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from app.physics import ArmParams, torque_terms

TIMER = time.perf_counter if "--wall" in sys.argv else time.process_time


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
    """Best time per call in seconds: processor time of this process (see the docstring)."""
    return min(timeit.repeat(fn, number=number, repeat=repeat, timer=TIMER)) / number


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

    serial_arms()

    inside, total = startup_seconds()
    print("\nstart-up")
    print(f"  import app.physics              : {inside * 1e3:8.1f} ms (the kernels are generated")
    print(f"  python -c 'import app.physics'  : {total * 1e3:8.1f} ms  code, no sympy at start-up)")
    print(f"  target < 2000 ms                : {'met' if total < 2.0 else 'NOT met'}")


def _serial_cases():  # type: ignore[no-untyped-def]
    """(label, SerialArm, Pinocchio model) for n = 3 and n = 6, planar and spatial."""
    import pinocchio as pin

    from app.physics import SerialArm
    from app.robots import ROBOTS, load_robot, robot_path

    cases = []
    for n in (3, 6):
        m, lengths, lc, inertia = [1.5] * n, [0.5] * n, [0.25] * n, [0.03] * n
        arm = SerialArm.planar(m, lengths, lc, inertia, 9.81)
        model = pin.Model()
        model.gravity.linear = np.array([0.0, -9.81, 0.0])
        parent = 0
        for i in range(n):
            offset = pin.SE3(np.eye(3), np.array([lengths[i - 1] if i else 0.0, 0.0, 0.0]))
            j = model.addJoint(parent, pin.JointModelRZ(), offset, f"joint{i + 1}")
            body = pin.Inertia(m[i], np.array([lc[i], 0, 0]), np.diag([0, inertia[i], inertia[i]]))
            model.appendBodyToJoint(j, body, pin.SE3.Identity())
            parent = j
        cases.append((f"planar, n = {n}", arm, model))
        name = "elbow3" if n == 3 else "arm6"
        model = pin.buildModelFromUrdf(str(robot_path(name)))
        model.gravity.linear = np.array(ROBOTS[name].gravity)
        cases.append((f"{name} (URDF), n = {n}", load_robot(name), model))
    return pin, cases


def paired(first, second, number: int, repeats: int = 7):  # type: ignore[no-untyped-def]
    """Median time per call of two functions measured in alternating order.

    Repeat r times ``first`` then ``second`` (r even) or ``second`` then ``first`` (r
    odd), ``number`` calls each. Returns (median of first, median of second, median of
    the per-repeat ratios second / first): pairing each ratio within one repeat cancels
    most of the drift of a shared machine's load.
    """
    a: list[float] = []
    b: list[float] = []
    for r in range(repeats):
        order = ((first, a), (second, b)) if r % 2 == 0 else ((second, b), (first, a))
        for fn, out in order:
            out.append(timeit.timeit(fn, number=number, timer=TIMER) / number)
    ratios = [y / x for x, y in zip(a, b, strict=True)]
    return statistics.median(a), statistics.median(b), statistics.median(ratios)


def _bench_case(pin, label: str, arm, model, repeats: int) -> dict:  # type: ignore[no-untyped-def]
    from app.physics import term_split

    data = model.createData()
    n = arm.n
    rng = np.random.default_rng(n)
    worst = 0.0
    for _ in range(20):
        a, b, c = (rng.normal(size=n) for _ in range(3))
        t = term_split(arm, a, b, c)
        C_ours = np.einsum("ijk,k->ij", t.christoffel, b)
        worst = max(
            worst,
            float(np.abs(t.total - pin.rnea(model, data, a, b, c)).max()),
            float(np.abs(np.triu(t.H) - np.triu(pin.crba(model, data, a))).max()),
            float(np.abs(t.G - pin.computeGeneralizedGravity(model, data, a)).max()),
            float(np.abs(C_ours - pin.computeCoriolisMatrix(model, data, a, b)).max()),
        )
    q, qd, qdd = (rng.normal(size=n) for _ in range(3))

    def pin_once() -> None:
        pin.rnea(model, data, q, qd, qdd)
        pin.crba(model, data, q)
        pin.computeGeneralizedGravity(model, data, q)
        pin.computeCoriolisMatrix(model, data, q, qd)

    t_pin, t_ours, one = paired(pin_once, lambda: term_split(arm, q, qd, qdd), 1000, repeats)
    N = 10_000
    Q, QD, QDD = (rng.normal(size=(N, n)) for _ in range(3))

    def pin_loop() -> None:
        for i in range(N):
            a, b = Q[i], QD[i]
            pin.rnea(model, data, a, b, QDD[i])
            pin.crba(model, data, a)
            pin.computeGeneralizedGravity(model, data, a)
            pin.computeCoriolisMatrix(model, data, a, b)

    t_loop, t_batch, inverse = paired(pin_loop, lambda: term_split(arm, Q, QD, QDD), 1, repeats)
    t_loop, t_batch, many = t_loop / N, t_batch / N, 1.0 / inverse
    print(f"  {label}  (max |difference| {worst:.1e})")
    print(f"    one state : Pinocchio {t_pin * 1e6:8.1f} us, term_split {t_ours * 1e6:8.1f} us"
          f" -> {one:6.1f}x  (target <= 4x: {'met' if one <= 4 else 'NOT met'})")  # fmt: skip
    print(f"    {N} states: Pinocchio loop {t_loop * 1e6:7.2f} us/state, term_split "
          f"{t_batch * 1e6:7.2f} us/state -> {many:5.2f}x faster  (target >= 5x: "
          f"{'met' if many >= 5 else 'NOT met'})")  # fmt: skip
    return {"label": label, "one": one, "many": many}


def serial_arms(repeats: int = 7) -> None:
    pin, cases = _serial_cases()
    print("\nn-joint arms: term_split vs Pinocchio rnea + crba + gravity + computeCoriolisMatrix")
    print(f"  (medians of {repeats} repeats in alternating order; ratios paired per repeat)")
    for label, arm, model in cases:
        _bench_case(pin, label, arm, model, repeats)


if __name__ == "__main__":
    if "--serial" in sys.argv:
        serial_arms()
    else:
        main()
