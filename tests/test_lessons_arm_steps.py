"""Lesson steps on another arm (``arm = "planar3"``): the loader reads them and names
every mistake's file, step and field; the quantities they ask about agree with
independent formulas; the room hides what would give an answer away."""

from __future__ import annotations

import math
import random
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_lessons_loader import errors_of, write

from app.features.lessons import load_lesson
from app.features.lessons.arm_quantities import (
    arm_quantity,
    arm_quantity_names,
    evaluate_arm_quantities,
    link_table,
    planar_links,
    preset_arm,
)
from app.features.lessons.exercises import check_answer, instantiate
from app.features.lessons.model import NumericExercise
from app.features.lessons.room_panel import hide_mode

ARM_LESSON = """
title = "Three links"

[[steps]]
title = "Open it"
text = "The arm."
[steps.preset]
arm = "planar3"
q_deg = [30, 60, 40]
qd_rad_s = [1.0, 0.5, 0.0]

[[steps]]
title = "A coefficient"
text = "Ask."
[steps.exercise]
kind = "numeric"
quantity = "c3_12"
tolerance_rel = 0.01
prompt = "What is it?"
solution = "This."
mistakes = [{ expr = "c3_12/2", feedback = "Half." }]
[steps.exercise.randomize]
q_deg = [[], [0, 90], [20, 60]]

[[steps]]
title = "Back"
text = "The lecture arm."
[steps.preset]
q_deg = [30, 45]
"""


def test_an_arm_step_loads_and_the_next_step_inherits_it(tmp_path: Path) -> None:
    lesson = load_lesson(write(tmp_path, "01_three.toml", ARM_LESSON))
    first, second, third = lesson.steps
    assert first.preset.arm == "planar3"
    assert first.preset.q == pytest.approx(tuple(math.radians(v) for v in (30, 60, 40)))
    assert first.preset.qd == (1.0, 0.5, 0.0) and first.preset.qdd == (0.0, 0.0, 0.0)
    assert second.preset == first.preset  # no preset: the previous step's arm and pose
    assert third.preset.arm is None and len(third.preset.q) == 2
    ex = second.exercise
    assert isinstance(ex, NumericExercise)
    # 2 h312 = 2 m3 l2 lc3 sin q3 for planar3 (m3 = 1, l2 = 0.6, lc3 = 0.2), by hand
    assert ex.expected == pytest.approx(2 * 1.0 * 0.6 * 0.2 * math.sin(math.radians(40)))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            ('arm = "planar3"', 'arm = "planer3"'),
            "step 1: preset.arm: unknown arm 'planer3' (did you mean 'planar3'?)",
        ),
        (('arm = "planar3"', 'arm = "scara"'), "step 1: preset.arm: scara has a prismatic joint"),
        (
            ("q_deg = [30, 60, 40]", "q_deg = [30, 60]"),
            "step 1: preset.q_deg: expected 3 numbers, one per joint, got 2 numbers",
        ),
        (
            ("q_deg = [30, 60, 40]", "q_deg = [30, 60, 400]"),
            "step 1: preset.q_deg: joint 3: θ3 must be between -180 and 180 deg (got 400.0)",
        ),
        (
            ("qd_rad_s = [1.0, 0.5, 0.0]", "qd_rad_s = [1.0, 0.5, 0.0]\nm2 = 2.0"),
            "step 1: preset.m2: unknown field",
        ),
        (
            ('quantity = "c3_12"', 'quantity = "c4_12"'),
            "step 2: exercise.quantity: unknown quantity 'c4_12' for planar3 (3 joints)",
        ),
        (
            ('quantity = "c3_12"', 'quantity = "c3_21"'),
            "step 2: exercise.quantity: unknown quantity 'c3_21'",
        ),
        (
            ("q_deg = [[], [0, 90], [20, 60]]", "q_deg = [[], [0, 90]]"),
            "step 2: exercise.randomize.q_deg: expected 3 ranges, one per joint",
        ),
        (
            ("q_deg = [[], [0, 90], [20, 60]]", "q_deg = [[], [0, 90], [20, 60]]\nl1 = [0.5, 1]"),
            "step 2: exercise.randomize.l1: unknown field",
        ),
        (
            ('kind = "numeric"', 'kind = "symbolic"'),
            "step 2: exercise.kind: a symbolic exercise needs the lecture arm's closed form",
        ),
        (
            ('expr = "c3_12/2"', 'expr = "c3_12*1.001"'),
            "step 2: exercise.mistakes[1].expr: 'c3_12*1.001' gives",
        ),
    ],
)
def test_a_broken_arm_step_names_its_step_and_field(
    tmp_path: Path, change: tuple[str, str], message: str
) -> None:
    old, new = change
    assert old in ARM_LESSON
    errors = errors_of(write(tmp_path, "01_three.toml", ARM_LESSON.replace(old, new)))
    assert any(e.startswith("lessons/01_three.toml: " + message) for e in errors), errors


def test_each_student_gets_a_pose_of_their_own_checked_at_that_pose(tmp_path: Path) -> None:
    lesson = load_lesson(write(tmp_path, "01_three.toml", ARM_LESSON))
    step = lesson.steps[1]
    poses = set()
    for k in range(20):
        inst = instantiate(step.exercise, step.preset, lesson.lesson_id, 1, f"student-{k}")
        q3 = inst.preset.q[2]
        assert math.radians(20) <= q3 <= math.radians(60)
        assert inst.preset.q[0] == step.preset.q[0]  # [] keeps the preset's value
        poses.add(inst.preset.q)
        right = 2 * 1.0 * 0.6 * 0.2 * math.sin(q3)
        assert inst.expected == pytest.approx(right, rel=1e-12)
        assert check_answer(inst, f"{right:.6f}").correct
        slip = check_answer(inst, f"{right / 2:.6f}")
        assert slip.status == "wrong" and "Half." in slip.html
        assert check_answer(inst, "1e999").status == "invalid"
        assert "theta" not in inst.givens_html  # the givens are typeset, not raw names
    assert len(poses) > 5


def test_quantity_names_are_exactly_those_of_the_arm() -> None:
    arm = preset_arm("planar3")
    names = arm_quantity_names(arm)
    assert all(arm_quantity(arm, name) is not None for name in names)
    for bad in ("tau4", "H14", "h400", "c1_32", "link4_m", "tau", "H1", "x" * 100, "tau1 "):
        assert arm_quantity(arm, bad) is None, bad
    assert len(names) == len(set(names))


def _elbow_h11(t2: float, t3: float) -> float:
    """elbow3's inertia about the vertical, by hand (as tests/test_lessons_files.py)."""
    total = 3.0 * 0.06**2 * (2 + math.cos(2 * math.pi / 16)) / 6
    for mass, length, side, angle, start in (
        (2.0, 0.5, 0.06, t2, 0.0),
        (1.2, 0.4, 0.05, t2 + t3, 0.5 * math.cos(t2)),
    ):
        own = mass * (2 * side**2) / 12 * math.sin(angle) ** 2
        own += mass * (length**2 + side**2) / 12 * math.cos(angle) ** 2
        reach = start + 0.5 * length * math.cos(angle)
        total += own + mass * (reach**2 + 0.09**2)
    return total


@settings(max_examples=40, deadline=None)
@given(
    q=st.tuples(*(st.floats(-3.0, 3.0) for _ in range(3))),
    qd=st.tuples(*(st.floats(-2.0, 2.0) for _ in range(3))),
)
def test_elbow_h11_is_the_inertia_about_the_vertical(
    q: tuple[float, float, float], qd: tuple[float, float, float]
) -> None:
    arm = preset_arm("elbow3")
    values = evaluate_arm_quantities(
        arm, q, qd, (0.0, 0.0, 0.0), ("H11", "h211", "G1", "c1_11", "tau1", "link1_r1")
    )
    assert values["H11"] == pytest.approx(_elbow_h11(q[1], q[2]), rel=1e-9)
    table = link_table(arm, q)
    assert values["H11"] == pytest.approx(sum(i + m * r * r for m, r, i in table), rel=1e-9)
    step = 1e-5
    slope = (_elbow_h11(q[1] + step, q[2]) - _elbow_h11(q[1] - step, q[2])) / (2 * step)
    assert values["h211"] == pytest.approx(-0.5 * slope, rel=1e-5, abs=1e-8)
    assert values["G1"] == pytest.approx(0.0, abs=1e-12)  # the yaw axis is vertical
    assert values["c1_11"] == pytest.approx(0.0, abs=1e-12)  # h111 = ½ ∂H11/∂q1 = 0
    assert values["link1_r1"] == pytest.approx(0.0, abs=1e-12)


def test_lesson_eleven_claims_hold_on_the_elbow_arm() -> None:
    """What lesson 11's text says of the elbow arm, checked at random poses."""
    arm = preset_arm("elbow3")
    rng = random.Random(11)
    for _ in range(20):
        q = (rng.uniform(-3, 3), rng.uniform(-1.5, 1.5), rng.uniform(-2.5, 2.5))
        moved = (q[0], q[1] + 0.4, q[2])  # the shoulder alone moves
        names = ("H22", "H23", "H33")
        a = evaluate_arm_quantities(arm, q, (0,) * 3, (0,) * 3, names)
        b = evaluate_arm_quantities(arm, moved, (0,) * 3, (0,) * 3, names)
        for name in names:  # H22, H23, H33 depend on the elbow angle alone
            assert a[name] == pytest.approx(b[name], rel=1e-9), name
    flat = evaluate_arm_quantities(arm, (0.3, 0.0, 0.0), (0,) * 3, (0,) * 3, ("H12", "H13"))
    assert flat["H12"] == pytest.approx(0.0, abs=1e-12)
    assert flat["H13"] == pytest.approx(0.0, abs=1e-12)
    raised = np.radians((0.0, -30.0, 60.0))
    v = evaluate_arm_quantities(arm, tuple(raised), (0,) * 3, (0,) * 3, ("H12", "c1_22", "h211"))
    assert abs(v["H12"]) > 0.01 and abs(v["c1_22"]) > 0.01  # base-yaw coupling
    assert v["h211"] < 0  # a raised arm is flung towards the horizontal


def test_planar_links_reads_only_a_planar_chain() -> None:
    assert planar_links(preset_arm("planar3")) is not None
    for name in ("elbow3", "scara", "arm6"):
        assert planar_links(preset_arm(name)) is None, name


def test_the_room_hides_what_would_give_the_answer_away(tmp_path: Path) -> None:
    lesson = load_lesson(write(tmp_path, "01_three.toml", ARM_LESSON))
    step = lesson.steps[1]
    assert hide_mode(step, answered=False) == "christoffel"
    assert hide_mode(step, answered=True) == ""
    assert hide_mode(lesson.steps[0], answered=False) == ""  # no exercise
    body = ARM_LESSON.replace('quantity = "c3_12"', 'quantity = "tau2"').replace(
        'expr = "c3_12/2"', 'expr = "tau2/2"'
    )
    lesson = load_lesson(write(tmp_path, "02_tau.toml", body))
    assert hide_mode(lesson.steps[1], answered=False) == "all"
    body = ARM_LESSON.replace('quantity = "c3_12"', 'quantity = "link3_m"').replace(
        'expr = "c3_12/2"', 'expr = "link3_m/2"'
    )
    lesson = load_lesson(write(tmp_path, "03_mass.toml", body))
    assert hide_mode(lesson.steps[1], answered=False) == ""
