"""The shipped lessons: every file loads, covers the lecture in order, and every expected
answer agrees with an independent derivation written out here from the lecture's
equations (11)-(12), the centroid kinematics (9)-(10) and Example 1's box formulas."""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any

import numpy as np
import pytest
import sympy as sp

from app.features.lessons import instantiate, load_all
from app.features.lessons.directives import _newton_euler_steps
from app.features.lessons.exercises import check_answer
from app.features.lessons.loader import newton_euler_key
from app.features.lessons.model import ChoiceExercise, NumericExercise, Preset, SymbolicExercise
from app.physics.interpretation import PRESETS
from app.resources import data_dir

LESSONS, ERRORS = load_all(data_dir("lessons"))
EXERCISES = [
    (lesson, index, step)
    for lesson in LESSONS
    for index, step in enumerate(lesson.steps)
    if step.exercise is not None
]


def _ids(items: list[tuple]) -> list[str]:
    return [f"{lesson.lesson_id}-step{index + 1}" for lesson, index, _ in items]


# --------------------------------------------------------------------------- reference


LINK3 = {"m3": 0.8, "l3": 0.5, "lc3": 0.25, "I3": 0.017}
THETA3 = math.radians(40.0)


@lru_cache(maxsize=1)
def _three_link_christoffel() -> tuple[tuple[sp.Symbol, ...], Any]:
    """h_ijk of a planar three-link chain by Lagrange, from the kinetic energy written
    out here (centroid velocities by differentiating positions), as one lambdified
    function of (m, l, lc, I, q)."""
    t = sp.Symbol("t")
    m = sp.symbols("m1:4")
    length = sp.symbols("l1:4")
    lc = sp.symbols("lc1:4")
    inertia = sp.symbols("I1:4")
    qs = sp.symbols("q1:4")
    qf = [sp.Function(f"q{i + 1}")(t) for i in range(3)]
    angles = [qf[0], qf[0] + qf[1], qf[0] + qf[1] + qf[2]]
    joint = (sp.Integer(0), sp.Integer(0))
    kinetic = sp.Integer(0)
    for i in range(3):
        cx = joint[0] + lc[i] * sp.cos(angles[i])
        cy = joint[1] + lc[i] * sp.sin(angles[i])
        w = sp.diff(angles[i], t)
        kinetic += m[i] * (sp.diff(cx, t) ** 2 + sp.diff(cy, t) ** 2) / 2 + inertia[i] * w**2 / 2
        joint = (
            joint[0] + length[i] * sp.cos(angles[i]),
            joint[1] + length[i] * sp.sin(angles[i]),
        )
    rates = sp.symbols("u1:4")
    plain = {sp.Derivative(qf[i], t): rates[i] for i in range(3)}
    kinetic = sp.expand(kinetic.subs(plain).subs({qf[i]: qs[i] for i in range(3)}))
    H = [[sp.diff(kinetic, rates[i], rates[j]) for j in range(3)] for i in range(3)]
    h = [
        [
            [
                (sp.diff(H[i][j], qs[k]) + sp.diff(H[i][k], qs[j]) - sp.diff(H[j][k], qs[i])) / 2
                for k in range(3)
            ]
            for j in range(3)
        ]
        for i in range(3)
    ]
    args = (*m, *length, *lc, *inertia, *qs)
    return args, sp.lambdify(args, h, modules="math")


def _three_link_reference(p: Any, t1: float, t2: float) -> dict[str, float]:
    _args, fn = _three_link_christoffel()
    h = fn(
        p.m1, p.m2, LINK3["m3"], p.l1, p.l2, LINK3["l3"], p.lc1, p.lc2, LINK3["lc3"],
        p.I1, p.I2, LINK3["I3"], t1, t2, THETA3,
    )  # fmt: skip
    out = {}
    for i in range(3):
        for j in range(3):
            for k in range(j, 3):
                value = h[i][j][k] if j == k else h[i][j][k] + h[i][k][j]
                out[f"chain3_c{i + 1}_{j + 1}{k + 1}"] = float(value)
    return out


# The shipped arms that lessons open, as their specification states them (not read
# from the URDF files or app.physics): planar3 is the lecture arm with a third bar.
PLANAR3 = {
    "m": (2.0, 1.5, 1.0),
    "l": (0.8, 0.6, 0.4),
    "lc": (0.4, 0.3, 0.2),
    "I": (0.107, 0.045, 0.0135),
}
G = 9.81


def _planar3_reference(preset: Preset) -> dict[str, float]:
    """Coefficients c{i}_{jk} of planar3 from the Lagrange derivation above."""
    _args, fn = _three_link_christoffel()
    a = PLANAR3
    h = fn(*a["m"], *a["l"], *a["lc"], *a["I"], *preset.q)
    out = {}
    for i in range(3):
        for j in range(3):
            for k in range(j, 3):
                value = h[i][j][k] if j == k else h[i][j][k] + h[i][k][j]
                out[f"c{i + 1}_{j + 1}{k + 1}"] = float(value)
    return out


def _elbow3_h11(t2: float, t3: float) -> float:
    """H11 of elbow3 by hand: each link's inertia about the vertical through its
    centroid plus m r^2 (shoulder 0.09 m off the axis, upper arm a 2 kg bar
    0.5 x 0.06 x 0.06 m, forearm a 1.2 kg bar 0.4 x 0.05 x 0.05 m; turret a 3 kg
    cylinder of radius 0.06 m, meshed as a 16-sided prism, whose polar moment is
    m R^2 (2 + cos(2 pi / 16)) / 6). A positive pitch about +y turns x towards -z."""
    turret = 3.0 * 0.06**2 * (2 + math.cos(2 * math.pi / 16)) / 6
    total = turret
    reach = 0.0
    for mass, length, side, angle, start in (
        (2.0, 0.5, 0.06, t2, 0.0),
        (1.2, 0.4, 0.05, t2 + t3, 0.5 * math.cos(t2)),
    ):
        along = mass * (2 * side**2) / 12  # about the bar's own long axis
        across = mass * (length**2 + side**2) / 12
        own = along * math.sin(angle) ** 2 + across * math.cos(angle) ** 2
        reach = start + 0.5 * length * math.cos(angle)
        total += own + mass * (reach**2 + 0.09**2)
    return total


def _elbow3_reference(preset: Preset) -> dict[str, float]:
    _t1, t2, t3 = preset.q
    step = 1e-5
    dh11 = (_elbow3_h11(t2 + step, t3) - _elbow3_h11(t2 - step, t3)) / (2 * step)
    # G_i = dV/dq_i with V = g sum m z_c: the centroids' heights fall as the pitches grow.
    g2 = -G * (2.0 * 0.25 * math.cos(t2) + 1.2 * (0.5 * math.cos(t2) + 0.2 * math.cos(t2 + t3)))
    g3 = -G * 1.2 * 0.2 * math.cos(t2 + t3)
    return {"H11": _elbow3_h11(t2, t3), "h211": -0.5 * dh11, "G1": 0.0, "G2": g2, "G3": g3}


def reference(preset: Preset) -> dict[str, float]:
    """Every quantity of app.lessons.quantities, from the lecture's closed form and the
    centroid kinematics, written independently of app.physics (for a step on another
    arm: that arm's quantities the shipped lessons ask for)."""
    if preset.arm == "planar3":
        return _planar3_reference(preset)
    if preset.arm == "elbow3":
        return _elbow3_reference(preset)
    p = preset.params
    t1, t2 = preset.q
    d1, d2 = preset.qd
    a1, a2 = preset.qdd
    c1, s1 = math.cos(t1), math.sin(t1)
    c2, s2 = math.cos(t2), math.sin(t2)
    c12, s12 = math.cos(t1 + t2), math.sin(t1 + t2)
    H11 = p.m1 * p.lc1**2 + p.I1 + p.m2 * (p.l1**2 + p.lc2**2 + 2 * p.l1 * p.lc2 * c2) + p.I2
    H22 = p.m2 * p.lc2**2 + p.I2
    H12 = p.m2 * (p.lc2**2 + p.l1 * p.lc2 * c2) + p.I2
    h = p.m2 * p.l1 * p.lc2 * s2
    G1 = p.m1 * p.lc1 * p.g * c1 + p.m2 * p.g * (p.lc2 * c12 + p.l1 * c1)
    G2 = p.m2 * p.g * p.lc2 * c12
    out = {
        "inertial1": H11 * a1,
        "coupling1": H12 * a2,
        "centripetal1": -h * d2**2,
        "coriolis1": -2 * h * d1 * d2,
        "gravity1": G1,
        "inertial2": H22 * a2,
        "coupling2": H12 * a1,
        "centripetal2": h * d1**2,
        "coriolis2": 0.0,
        "gravity2": G2,
        "H11": H11,
        "H12": H12,
        "H21": H12,
        "H22": H22,
        "G1": G1,
        "G2": G2,
        "C1": -h * d2**2 - 2 * h * d1 * d2,
        "C2": h * d1**2,
    }
    for j in (1, 2):
        out[f"tau{j}"] = sum(
            out[f"{t}{j}"] for t in ("inertial", "coupling", "centripetal", "coriolis", "gravity")
        )
    # Centroid accelerations: second time derivatives of eqs. (9a) and (9d).
    w12, a12 = d1 + d2, a1 + a2
    vdot_c1 = (p.lc1 * (-a1 * s1 - d1**2 * c1), p.lc1 * (a1 * c1 - d1**2 * s1))
    vdot_c2 = (
        p.l1 * (-a1 * s1 - d1**2 * c1) + p.lc2 * (-a12 * s12 - w12**2 * c12),
        p.l1 * (a1 * c1 - d1**2 * s1) + p.lc2 * (a12 * c12 - w12**2 * s12),
    )
    # Newton for each link (eqs. 5a and 4a) with gravity (0, -g).
    f12 = (p.m2 * vdot_c2[0], p.m2 * (vdot_c2[1] + p.g))
    f01 = (f12[0] + p.m1 * vdot_c1[0], f12[1] + p.m1 * (vdot_c1[1] + p.g))
    out.update(
        {
            "vdot_c1_x": vdot_c1[0],
            "vdot_c1_y": vdot_c1[1],
            "vdot_c2_x": vdot_c2[0],
            "vdot_c2_y": vdot_c2[1],
            "f12_x": f12[0],
            "f12_y": f12[1],
            "f01_x": f01[0],
            "f01_y": f01[1],
        }
    )
    # Recursive Newton-Euler (lesson 10): N_{i-1,i} z is the joint torque (eq. 6).
    out["n01_z"], out["n12_z"] = out["tau1"], out["tau2"]
    # Eq. (3): moment about C_i of the force at joint i; the lever runs from C_i to joint i.
    r0c1 = (p.lc1 * c1, p.lc1 * s1)
    r1c2 = (p.lc2 * c12, p.lc2 * s12)
    out["moment_f_in_c1"] = -(r0c1[0] * f01[1] - r0c1[1] * f01[0])
    out["moment_f_in_c2"] = -(r1c2[0] * f12[1] - r1c2[1] * f12[0])
    # A prismatic joint along link 2 carries the component of f12 along (c12, s12).
    out["f12_along_link2"] = f12[0] * c12 + f12[1] * s12
    # Hdot (from H11, H12 above) and the Christoffel C matrix [[-h d2, -h (d1 + d2)], [h d1, 0]].
    hdot = [[-2 * h * d2, -h * d2], [-h * d2, 0.0]]
    cmat = [[-h * d2, -h * (d1 + d2)], [h * d1, 0.0]]
    for i in range(2):
        for j in range(2):
            out[f"Hdot{i + 1}{j + 1}"] = hdot[i][j]
            out[f"skew{i + 1}{j + 1}"] = hdot[i][j] - 2 * cmat[i][j]
    rates = (d1, d2)
    out["qd_Hdot_qd"] = sum(rates[i] * hdot[i][j] * rates[j] for i in range(2) for j in range(2))
    out["qd_skew_qd"] = 0.0
    out["power"] = d1 * out["tau1"] + d2 * out["tau2"]
    # Eq. (18): f_Cor = 2 m2 (theta1_dot z) x (lc2 theta2_dot (-s12, c12)).
    out["fcor_x"] = -2 * p.m2 * p.lc2 * d1 * d2 * c12
    out["fcor_y"] = -2 * p.m2 * p.lc2 * d1 * d2 * s12
    out["fcor_along_link2"] = -2 * p.m2 * p.lc2 * d1 * d2
    out.update(_three_link_reference(p, t1, t2))
    if preset.box is not None:
        b = preset.box
        out.update(
            {
                "box_c_Ixx": b.m / 12 * (b.l**2 + b.h**2),
                "box_c_Iyy": b.m / 12 * (b.w**2 + b.h**2),
                "box_c_Izz": b.m / 12 * (b.w**2 + b.l**2),
                "box_parallel_z": b.m * ((b.w / 2) ** 2 + (b.l / 2) ** 2),
            }
        )
        ixx, iyy, izz = (
            b.m / 3 * (b.l**2 + b.h**2),
            b.m / 3 * (b.w**2 + b.h**2),
            b.m / 3 * (b.l**2 + b.w**2),
        )
        ixy, ixz, iyz = b.m / 4 * b.w * b.l, b.m / 4 * b.h * b.w, b.m / 4 * b.h * b.l
        tensor = np.array([[ixx, -ixy, -ixz], [-ixy, iyy, -iyz], [-ixz, -iyz, izz]])
        for k, value in enumerate(np.linalg.eigvalsh(tensor)):
            out[f"box_principal{k + 1}"] = float(value)
        out.update(
            {
                "box_Ixx": b.m / 3 * (b.l**2 + b.h**2),
                "box_Iyy": b.m / 3 * (b.w**2 + b.h**2),
                "box_Izz": b.m / 3 * (b.l**2 + b.w**2),
                "box_Ixy": b.m / 4 * b.w * b.l,
                "box_Ixz": b.m / 4 * b.h * b.w,
                "box_Iyz": b.m / 4 * b.h * b.l,
            }
        )
    return out


def test_reference_checks_itself() -> None:
    """The reference is not the code under test: check it on a case done by hand."""
    from app.features.lessons.presets import _default_preset

    preset = _default_preset().replace(q=(0.0, 0.0))
    ref = reference(preset)
    p = preset.params
    # Stretched horizontal arm at rest: each weight times its lever arm.
    assert ref["tau2"] == pytest.approx(p.m2 * p.g * p.lc2)
    assert ref["tau1"] == pytest.approx(p.g * (p.m1 * p.lc1 + p.m2 * (p.l1 + p.lc2)))
    assert ref["f01_y"] == pytest.approx((p.m1 + p.m2) * p.g)


# --------------------------------------------------------------------------- files


def test_every_shipped_lesson_loads() -> None:
    assert ERRORS == ()
    assert [lesson.number for lesson in LESSONS] == list(range(1, 12))
    for lesson in LESSONS:
        assert lesson.steps, lesson.lesson_id
        for step in lesson.steps:
            assert step.html.strip(), (lesson.lesson_id, step.title)


def test_lessons_follow_the_lecture_in_order() -> None:
    names = [lesson.name for lesson in LESSONS]
    assert names == [
        "why_dynamics",
        "newton_euler",
        "inertia_tensor",
        "free_body_diagram",
        "joint_torque",
        "example_two_link",
        "general_form",
        "meaning_of_terms",
        "matrix_form",
        "recursive_newton_euler",
        "plane_to_space",
    ]


def _text(lesson_name: str) -> str:
    lesson = next(x for x in LESSONS if x.name == lesson_name)
    return "\n".join(step.title + "\n" + step.text for step in lesson.steps)


@pytest.mark.parametrize(
    ("lesson", "needles"),
    [
        ("why_dynamics", ["Inverse dynamics", "Forward", "controller", "simulator"]),
        ("newton_euler", ["Newton", "Euler", "D'Alembert", r"\mathbf{r}_k \times"]),
        (
            "inertia_tensor",
            ["{{box:corner}}", "{{box:mesh}}", "{{box:principal}}", "Common shapes", "H}_C"],
        ),
        ("free_body_diagram", ["{{ne:1}}", "{{ne:3}}", r"-\mathbf{f}_{i,i+1}"]),
        ("joint_torque", [r"\mathbf{b}_{i-1}^{\top}\,\mathbf{N}_{i-1,i}", "prismatic"]),
        ("general_form", [r"h_{ijk}\,\dot q_j\,\dot q_k", "Christoffel"]),
        ("meaning_of_terms", ["parallel", "{{ne:19}}", "Erratum", "coupling", "gravity"]),
        ("matrix_form", [r"\mathbf{H}(\mathbf{q})\,\ddot{\mathbf{q}}", "positive definite"]),
    ],
)
def test_lesson_covers_its_topic(lesson: str, needles: list[str]) -> None:
    text = _text(lesson)
    for needle in needles:
        assert needle in text, f"{lesson} does not mention {needle!r}"


def test_example_two_shows_every_derivation_step_from_4a_to_12f_in_order() -> None:
    lesson = next(x for x in LESSONS if x.name == "example_two_link")
    import re

    used: list[str] = []
    for step in lesson.steps:
        for arg in re.findall(r"\{\{ne:([^}]+)\}\}", step.text):
            key = newton_euler_key(arg)
            if key not in used:
                used.append(key)
    table = _newton_euler_steps()
    order = [k for k in table if "/" in k]
    start, end = order.index("4a/1"), order.index("12f/1")
    assert used == order[start : end + 1]


def test_every_interpretation_preset_is_shown() -> None:
    views = {step.preset.view for lesson in LESSONS for step in lesson.steps}
    for name in PRESETS:
        assert f"interpretation:{name}" in views
    assert {"arm", "fbd", "inertia_box"} <= views


def test_corrected_eq19_is_taught_and_the_printed_one_is_flagged() -> None:
    text = _text("meaning_of_terms")
    assert "{{ne:19}}" in text and "Erratum" in text and "without $l_1$" in text
    # What {{ne:19}} shows is the corrected torque, with l1 (CONVENTIONS erratum).
    eq19 = _newton_euler_steps()["19/1"].expr
    m2, l1, lc2, d1, d2, th2 = sp.symbols("m2 l1 lc2 dtheta1 dtheta2 theta2")
    assert sp.simplify(eq19.rhs - (-2 * m2 * l1 * lc2 * d1 * d2 * sp.sin(th2))) == 0
    # The default arm never has l1 = 1 m, and the Coriolis exercise keeps l1 away from it.
    lesson = next(x for x in LESSONS if x.name == "meaning_of_terms")
    ex = next(
        s.exercise
        for s in lesson.steps
        if isinstance(s.exercise, NumericExercise) and s.exercise.quantity == "coriolis1"
    )
    assert ex.randomize is not None
    lo, hi = dict(ex.randomize.params)["l1"]
    assert not lo <= 1.0 <= hi


# --------------------------------------------------------------------------- exercises


@pytest.mark.parametrize(("lesson", "index", "step"), EXERCISES, ids=_ids(EXERCISES))
def test_exercise_expected_answer_matches_independent_derivation(lesson, index, step) -> None:
    ex = step.exercise
    rel = 1e-9
    if isinstance(ex, NumericExercise):
        ref = reference(step.preset)
        assert ex.expected == pytest.approx(ref[ex.quantity], rel=rel, abs=1e-12)
        for student in ("student-aaaa", "student-bbbb", "student-cccc"):
            inst = instantiate(ex, step.preset, lesson.lesson_id, index, student)
            assert inst.expected == pytest.approx(
                reference(inst.preset)[ex.quantity], rel=rel, abs=1e-12
            )
            assert check_answer(inst, f"{inst.expected:.6g}").correct
    elif isinstance(ex, ChoiceExercise):
        ref = reference(step.preset)
        values = [ref[o.quantity] for o in ex.options]
        assert values == pytest.approx(list(ex.values), rel=rel, abs=1e-12)
        scale = max([abs(v) for v in values] + [1.0])
        if ex.ask == "zero":
            expected = [i for i, v in enumerate(values) if abs(v) < 1e-9 * scale]
        elif ex.ask == "nonzero":
            expected = [i for i, v in enumerate(values) if abs(v) >= 1e-9 * scale]
        elif ex.ask == "largest":
            expected = [max(range(len(values)), key=lambda i: abs(values[i]))]
        else:
            expected = [min(range(len(values)), key=lambda i: abs(values[i]))]
        assert expected == [ex.correct_index]
    else:
        assert isinstance(ex, SymbolicExercise)
        m2, l1, lc2, th2 = (sp.Symbol(n) for n in ("m2", "l1", "lc2", "theta2"))
        I2, g, th1 = sp.Symbol("I2"), sp.Symbol("g"), sp.Symbol("theta1")
        m1, lc1 = sp.Symbol("m1"), sp.Symbol("lc1")
        d1, dd1, dd2 = (sp.Symbol(n) for n in ("dtheta1", "ddtheta1", "ddtheta2"))
        d2 = sp.Symbol("dtheta2")
        by_hand = {
            "H22": m2 * lc2**2 + I2,
            "H12": m2 * (lc2**2 + l1 * lc2 * sp.cos(th2)) + I2,
            "H21": m2 * (lc2**2 + l1 * lc2 * sp.cos(th2)) + I2,
            "h": m2 * l1 * lc2 * sp.sin(th2),
            "h211": m2 * l1 * lc2 * sp.sin(th2),
            "G2": m2 * g * lc2 * sp.cos(th1 + th2),
            "G1": m1 * lc1 * g * sp.cos(th1)
            + m2 * g * (lc2 * sp.cos(th1 + th2) + l1 * sp.cos(th1)),
            "tau2": (m2 * (lc2**2 + l1 * lc2 * sp.cos(th2)) + I2) * dd1
            + (m2 * lc2**2 + I2) * dd2
            + m2 * l1 * lc2 * sp.sin(th2) * d1**2
            + m2 * g * lc2 * sp.cos(th1 + th2),
            # eq. (10), written out by hand: the y component of C2's acceleration
            "vdot_c2_y": l1 * (dd1 * sp.cos(th1) - d1**2 * sp.sin(th1))
            + lc2 * ((dd1 + dd2) * sp.cos(th1 + th2) - (d1 + d2) ** 2 * sp.sin(th1 + th2)),
        }
        assert ex.expected.free_symbols
        assert sp.simplify(ex.expected - by_hand[ex.target]) == 0


def test_randomised_numbers_are_per_student_and_stable() -> None:
    lesson, index, step = next(
        item
        for item in EXERCISES
        if isinstance(item[2].exercise, NumericExercise) and item[2].exercise.randomize
    )
    a1 = instantiate(step.exercise, step.preset, lesson.lesson_id, index, "student-one-1")
    a2 = instantiate(step.exercise, step.preset, lesson.lesson_id, index, "student-one-1")
    others = {
        instantiate(step.exercise, step.preset, lesson.lesson_id, index, f"student-{k:04d}").preset
        for k in range(8)
    }
    assert a1.preset == a2.preset and a1.expected == a2.expected
    assert len(others) > 1


def test_no_expected_number_is_typed_into_a_lesson_file() -> None:
    """Exercises name a quantity or target; the numbers come from the core."""
    from app.features.lessons.loader import tomllib

    for lesson in LESSONS:
        with open(lesson.path, "rb") as fh:
            raw = tomllib.load(fh)
        for step in raw["steps"]:
            ex = step.get("exercise")
            if ex is None:
                continue
            for key in ("answer", "expected", "correct", "value"):
                assert key not in ex, (lesson.lesson_id, key)
