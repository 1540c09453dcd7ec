"""The numeric exercises tell right from the classic slips.

Each slip is computed here by hand from the lecture's closed form (eqs. 11-12), at
each student's own drawn arm and state, and typed into ``check_answer``. The shares
the issue measured on the old exercise definitions are reproduced first; then the
shipped exercises must refuse every slip for at least 99 % of 1000 students."""

from __future__ import annotations

import math
import textwrap
from collections.abc import Callable
from pathlib import Path

import pytest

from app.features.lessons import check_answer, instantiate, load_lesson
from app.features.lessons.model import Lesson, NumericExercise, Preset
from app.resources import data_dir

DRAWS = 1000
Slip = Callable[[dict[str, float]], float]


def closed_form(preset: Preset) -> dict[str, float]:
    """Eqs. (11)-(12) for the two-link arm, written out by hand (no app code)."""
    p = preset.params
    t1, t2 = preset.q
    d1, d2 = preset.qd
    a1, a2 = preset.qdd
    c2 = math.cos(t2)
    h11 = p.I1 + p.I2 + p.m1 * p.lc1**2 + p.m2 * (p.l1**2 + p.lc2**2 + 2 * p.l1 * p.lc2 * c2)
    h12 = p.m2 * (p.lc2**2 + p.l1 * p.lc2 * c2) + p.I2
    h22 = p.m2 * p.lc2**2 + p.I2
    h = p.m2 * p.l1 * p.lc2 * math.sin(t2)
    g1 = (p.m1 * p.lc1 + p.m2 * p.l1) * p.g * math.cos(t1) + p.m2 * p.lc2 * p.g * math.cos(t1 + t2)
    g2 = p.m2 * p.lc2 * p.g * math.cos(t1 + t2)
    return {
        "H11": h11,
        "H12": h12,
        "H22": h22,
        "h": h,
        "G1": g1,
        "G2": g2,
        "tau1": h11 * a1 + h12 * a2 - h * d2**2 - 2 * h * d1 * d2 + g1,
        "tau2": h12 * a1 + h22 * a2 + h * d1**2 + g2,
        "m2": p.m2,
        "l1": p.l1,
        "lc2": p.lc2,
        "I2": p.I2,
        "d1": d1,
        "d2": d2,
        "a1": a1,
        "a2": a2,
        "t2": t2,
    }


# The slips of 09:6 (the whole tau1) and 06:14 (tau2), by hand.
TAU1_SLIPS: dict[str, Slip] = {
    "Coriolis term without its factor 2": lambda v: v["tau1"] + v["h"] * v["d1"] * v["d2"],
    "the printed eq. (19), without l1": lambda v: (
        v["tau1"] + 2 * v["h"] * v["d1"] * v["d2"] * (1 - 1 / v["l1"])
    ),
    "flipped velocity signs": lambda v: (
        v["tau1"] + 2 * (v["h"] * v["d2"] ** 2 + 2 * v["h"] * v["d1"] * v["d2"])
    ),
    "H12 written with 2 l1 lc2": lambda v: (
        v["tau1"] + v["m2"] * v["l1"] * v["lc2"] * math.cos(v["t2"]) * v["a2"]
    ),
    "a dropped term (the centripetal one)": lambda v: v["tau1"] + v["h"] * v["d2"] ** 2,
    "5 % too large": lambda v: v["tau1"] * 1.05,
}
TAU2_SLIPS: dict[str, Slip] = {
    "H21 without I2": lambda v: v["tau2"] - v["I2"] * v["a1"],
    "H22 without the parallel-axis term": lambda v: v["tau2"] - v["m2"] * v["lc2"] ** 2 * v["a2"],
    "a dropped term (the centripetal one)": lambda v: v["tau2"] - v["h"] * v["d1"] ** 2,
    "flipped velocity sign": lambda v: v["tau2"] - 2 * v["h"] * v["d1"] ** 2,
    "5 % too small": lambda v: v["tau2"] * 0.95,
}


def accepted_shares(lesson: Lesson, step_index: int, slips: dict[str, Slip]) -> dict[str, float]:
    """For each slip: the share of DRAWS students for whom it is accepted as right."""
    step = lesson.steps[step_index]
    exercise = step.exercise
    assert isinstance(exercise, NumericExercise)
    counts = dict.fromkeys(slips, 0)
    for k in range(DRAWS):
        inst = instantiate(exercise, step.preset, lesson.lesson_id, step_index, f"student-{k}")
        values = closed_form(inst.preset)
        assert inst.expected == pytest.approx(values[exercise.quantity], rel=1e-9, abs=1e-9)
        assert check_answer(inst, repr(values[exercise.quantity])).correct
        for name, slip in slips.items():
            counts[name] += check_answer(inst, repr(slip(values))).correct
    return {name: count / DRAWS for name, count in counts.items()}


def shipped(lesson_file: str, quantity: str) -> tuple[Lesson, int]:
    lesson = load_lesson(data_dir("lessons") / lesson_file)
    for index, step in enumerate(lesson.steps):
        if isinstance(step.exercise, NumericExercise) and step.exercise.quantity == quantity:
            return lesson, index
    raise AssertionError(f"no numeric {quantity} in {lesson_file}")


def old_definition(tmp_path: Path, quantity: str, randomize: str) -> Lesson:
    """An exercise as the lessons defined it before: default tolerance, old ranges."""
    body = f"""
    title = "Before"
    [[steps]]
    title = "The exercise as it was"
    text = "As shipped before."
    [steps.preset]
    view = "arm"
    q_deg = [30, 45]
    qd_rad_s = [1.0, 1.0]
    qdd_rad_s2 = [1.0, 1.0]
    terms = []
    [steps.exercise]
    kind = "numeric"
    quantity = "{quantity}"
    prompt = "What is it?"
    solution = "Eq. (11)."
    [steps.exercise.randomize]
    {randomize}
    """
    path = tmp_path / "lessons" / "01_before.toml"
    path.parent.mkdir(exist_ok=True)
    path.write_text(textwrap.dedent(body), encoding="utf-8")
    return load_lesson(path)


OLD_0906 = """q_deg = [[0, 90], [20, 120]]
    qd_rad_s = [[-1.5, 1.5], [-1.5, 1.5]]
    qdd_rad_s2 = [[-1.0, 1.0], [-1.0, 1.0]]
    m1 = [1.5, 3.0]
    m2 = [1.0, 2.5]"""
OLD_0614 = """q_deg = [[0, 90], [20, 120]]
    qd_rad_s = [[0.5, 2.0], [-1.0, 1.0]]
    qdd_rad_s2 = [[-1.0, 1.0], [0.5, 2.0]]
    m2 = [1.0, 2.5]"""


def test_the_issues_measurements_on_the_old_09_6(tmp_path: Path) -> None:
    shares = accepted_shares(old_definition(tmp_path, "tau1", OLD_0906), 0, TAU1_SLIPS)
    # The issue measured 45 %, 68 %, 15 % and 71 % on its own draws; these 1000 draws
    # give about 57 %, 75 %, 27 % and 76 %: the same finding, each slip passes for many.
    assert shares["Coriolis term without its factor 2"] > 0.35
    assert shares["the printed eq. (19), without l1"] > 0.55
    assert shares["flipped velocity signs"] > 0.10
    assert shares["H12 written with 2 l1 lc2"] > 0.55


def test_the_issues_measurement_on_the_old_06_14(tmp_path: Path) -> None:
    shares = accepted_shares(old_definition(tmp_path, "tau2", OLD_0614), 0, TAU2_SLIPS)
    # The issue measured 64 %; these draws give about 70 %.
    assert shares["H21 without I2"] > 0.5


def test_09_6_now_refuses_every_slip_for_99_percent() -> None:
    lesson, index = shipped("09_matrix_form.toml", "tau1")
    shares = accepted_shares(lesson, index, TAU1_SLIPS)
    assert all(share <= 0.01 for share in shares.values()), shares


def test_06_14_now_refuses_every_slip_for_99_percent() -> None:
    lesson, index = shipped("06_example_two_link.toml", "tau2")
    shares = accepted_shares(lesson, index, TAU2_SLIPS)
    assert all(share <= 0.01 for share in shares.values()), shares


def test_09_6_names_each_slip() -> None:
    lesson, index = shipped("09_matrix_form.toml", "tau1")
    step = lesson.steps[index]
    inst = instantiate(step.exercise, step.preset, lesson.lesson_id, index, "student-7")
    values = closed_form(inst.preset)
    said = {name: check_answer(inst, repr(slip(values))).html for name, slip in TAU1_SLIPS.items()}
    assert "factor 2 is missing" in said["Coriolis term without its factor 2"]
    assert "printed eq. (19)" in said["the printed eq. (19), without l1"]
    assert "signs of the velocity terms" in said["flipped velocity signs"]
    assert "belongs to" in said["H12 written with 2 l1 lc2"]
    assert "centripetal term" in said["a dropped term (the centripetal one)"]


def test_03_8_refuses_an_ixy_12_percent_off() -> None:
    lesson, index = shipped("03_inertia_tensor.toml", "box_Ixy")
    step = lesson.steps[index]
    inst = instantiate(step.exercise, step.preset, lesson.lesson_id, index, "student-1")
    box = step.preset.box
    assert box is not None
    ixy = box.m * box.w * box.l / 4  # about the corner: m (w/2)(l/2), by hand
    assert check_answer(inst, repr(ixy)).correct
    for off in (1.12, 0.88, 1.05, 0.95):
        assert check_answer(inst, repr(ixy * off)).status == "wrong"
    centroid = check_answer(inst, "0")
    assert centroid.status == "wrong" and "centroid" in centroid.html


def test_06_14_names_h21_without_i2() -> None:
    lesson, index = shipped("06_example_two_link.toml", "tau2")
    step = lesson.steps[index]
    inst = instantiate(step.exercise, step.preset, lesson.lesson_id, index, "student-3")
    feedback = check_answer(inst, repr(TAU2_SLIPS["H21 without I2"](closed_form(inst.preset))))
    assert feedback.status == "wrong" and "H" in feedback.html and "I" in feedback.html
    assert "21" in feedback.html


def test_sign_feedback_fits_the_quantity() -> None:
    motor = "which way must the motor turn the link"
    lesson, index = shipped("03_inertia_tensor.toml", "box_Ixy")
    step = lesson.steps[index]
    inst = instantiate(step.exercise, step.preset, lesson.lesson_id, index, "s")
    assert inst.expected is not None
    tensor = check_answer(inst, repr(-inst.expected))
    assert tensor.status == "wrong" and "sign" in tensor.html and motor not in tensor.html
    lesson, index = shipped("02_newton_euler.toml", "f12_y")
    step = lesson.steps[index]
    inst = instantiate(step.exercise, step.preset, lesson.lesson_id, index, "s")
    assert inst.expected is not None
    force = check_answer(inst, repr(-inst.expected))
    assert force.status == "wrong" and motor not in force.html
    lesson, index = shipped("04_free_body_diagram.toml", "tau2")
    step = lesson.steps[index]
    inst = instantiate(step.exercise, step.preset, lesson.lesson_id, index, "s")
    assert inst.expected is not None
    torque = check_answer(inst, repr(-inst.expected))
    assert torque.status == "wrong" and motor in torque.html


@pytest.mark.parametrize(
    ("lesson_file", "target", "slip", "said"),
    [
        ("08_meaning_of_terms.toml", "H12", "m2*(lc2^2 + 2 l1 lc2 cos(θ2)) + I2", "belongs to"),
        ("08_meaning_of_terms.toml", "H12", "m2 lc2 (lc2 + l1 cos(θ2))", "without"),
        ("06_example_two_link.toml", "H21", "m2*lc2^2 + m2*l1*lc2*cos(θ2)", "without"),
        ("06_example_two_link.toml", "h", "m2 lc2 sin(θ2)", "includes"),
        ("09_matrix_form.toml", "G2", "m2 g lc2 cos(θ2)", "absolute angle"),
    ],
)
def test_shipped_symbolic_exercises_name_their_slips(
    lesson_file: str, target: str, slip: str, said: str
) -> None:
    from app.features.lessons.model import SymbolicExercise

    lesson = load_lesson(data_dir("lessons") / lesson_file)
    index, step = next(
        (i, s)
        for i, s in enumerate(lesson.steps)
        if isinstance(s.exercise, SymbolicExercise) and s.exercise.target == target
    )
    inst = instantiate(step.exercise, step.preset, lesson.lesson_id, index, "student")
    feedback = check_answer(inst, slip)
    assert feedback.status == "wrong" and said in feedback.html
