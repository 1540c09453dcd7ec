"""The ``mistakes`` field and the tolerances of a numeric exercise: a listed slip gets its
own feedback, a slip that is the right answer is refused by the loader, and the
tolerance that a file writes is the one that is used."""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import pytest

from app.features.lessons import LessonLoadError, check_answer, instantiate, load_lesson
from app.physics import ArmParams

NUMERIC = """
title = "Slips"

[[steps]]
title = "tau1"
text = "Predict it."
[steps.preset]
view = "arm"
q_deg = [30, 45]
qd_rad_s = [1.0, 1.0]
terms = []
[steps.exercise]
kind = "numeric"
quantity = "tau1"
TOLERANCE
prompt = "What is tau1?"
solution = "Eq. (11a)."
mistakes = [
  { expr = "tau1 - coriolis1/2", feedback = "The Coriolis term carries a factor $2$." },
  { expr = "tau1 - 2*C1", feedback = "Check the signs of the velocity terms." },
]
"""

SYMBOLIC = """
title = "Slips"

[[steps]]
title = "H12"
text = "Type it."
[steps.exercise]
kind = "symbolic"
target = "H12"
prompt = "Type H12."
solution = "Eq. (12c)."
mistakes = [
  { expr = "m2*(lc2^2 + 2*l1*lc2*cos(theta2)) + I2", feedback = "That factor 2 is H11's." },
]
"""


def write(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "lessons" / "01_slips.toml"
    path.parent.mkdir(exist_ok=True)
    path.write_text(textwrap.dedent(body), encoding="utf-8")
    return path


def errors_of(path: Path) -> list[str]:
    with pytest.raises(LessonLoadError) as info:
        load_lesson(path)
    return [str(e) for e in info.value.errors]


def tau1_reference(q: tuple[float, float], qd: tuple[float, float], p: ArmParams) -> dict:
    """Eq. (11a) written out by hand (qdd = 0): the velocity terms and gravity only."""
    t1, t2 = q
    d1, d2 = qd
    h = -p.m2 * p.l1 * p.lc2 * math.sin(t2)
    centripetal = h * d2**2
    coriolis = 2 * h * d1 * d2
    gravity = (p.m1 * p.lc1 + p.m2 * p.l1) * p.g * math.cos(t1) + p.m2 * p.lc2 * p.g * math.cos(
        t1 + t2
    )
    return {
        "tau1": centripetal + coriolis + gravity,
        "coriolis1": coriolis,
        "C1": centripetal + coriolis,
    }


def test_a_listed_numeric_slip_gets_its_own_feedback(tmp_path: Path) -> None:
    lesson = load_lesson(write(tmp_path, NUMERIC.replace("TOLERANCE", "tolerance_rel = 0.005")))
    step = lesson.steps[0]
    inst = instantiate(step.exercise, step.preset, lesson.lesson_id, 0, "student")
    ref = tau1_reference(inst.preset.q, inst.preset.qd, inst.preset.params)
    assert inst.expected == pytest.approx(ref["tau1"], rel=1e-12)
    assert check_answer(inst, f"{ref['tau1']:.6g}").correct
    half = check_answer(inst, f"{ref['tau1'] - ref['coriolis1'] / 2:.6g}")
    assert half.status == "wrong" and "factor" in half.html
    flipped = check_answer(inst, f"{ref['tau1'] - 2 * ref['C1']:.6g}")
    assert flipped.status == "wrong" and "signs of the velocity terms" in flipped.html
    other = check_answer(inst, f"{ref['tau1'] * 1.5:.6g}")
    assert other.status == "wrong" and "factor" not in other.html


def test_a_slip_within_the_tolerance_of_the_right_answer_is_refused(tmp_path: Path) -> None:
    # With the default 2 % the missing factor 2 is accepted at this state: the file is wrong.
    (message,) = errors_of(write(tmp_path, NUMERIC.replace("TOLERANCE", "")))
    assert message.startswith("lessons/01_slips.toml: step 1: exercise.mistakes[1].expr:")
    assert "within the tolerance" in message


def test_bad_mistakes_entries_name_the_field(tmp_path: Path) -> None:
    body = NUMERIC.replace("TOLERANCE", "tolerance_rel = 0.005")
    bad = body.replace('expr = "tau1 - 2*C1"', 'expr = "tau1 - 2*C9"')
    (message,) = errors_of(write(tmp_path, bad))
    assert "exercise.mistakes[2].expr" in message and "'C9'" in message
    missing = body.replace('expr = "tau1 - 2*C1", ', "")
    (message,) = errors_of(write(tmp_path, missing))
    assert "exercise.mistakes[2].expr: missing" in message
    not_list = body.replace("mistakes = [", 'mistakes = "x"\nunused = [')
    assert any(
        "exercise.mistakes: expected a list" in m for m in errors_of(write(tmp_path, not_list))
    )


def test_a_listed_symbolic_slip_gets_its_own_feedback(tmp_path: Path) -> None:
    lesson = load_lesson(write(tmp_path, SYMBOLIC))
    step = lesson.steps[0]
    inst = instantiate(step.exercise, step.preset, lesson.lesson_id, 0, "student")
    slip = check_answer(inst, "I2 + m2 lc2^2 + 2 m2 l1 lc2 cos(θ2)")
    assert slip.status == "wrong" and "H11" in slip.html


def test_a_symbolic_slip_equal_to_the_target_is_refused(tmp_path: Path) -> None:
    body = SYMBOLIC.replace("2*l1*lc2*cos(theta2)", "l1*lc2*cos(theta2)")
    (message,) = errors_of(write(tmp_path, body))
    assert "exercise.mistakes[1].expr" in message and "not a slip" in message


BOX = """
title = "Box"

[[steps]]
title = "Ixy"
text = "Example 1."
[steps.preset]
view = "inertia_box"
terms = []
[steps.preset.box]
m = 3.0
w = 0.5
l = 0.2
h = 0.3
[steps.exercise]
kind = "numeric"
quantity = "box_Ixy"
TOLERANCE
prompt = "Ixy?"
solution = "Eq. (2)."
"""


@pytest.mark.parametrize(
    ("tolerance", "accepted_12_percent_off"),
    [
        ("tolerance_rel = 0.01", False),  # written alone: 1 % of 0.075 kg m^2
        ("tolerance_abs = 0.01", True),  # written alone: 0.01 kg m^2 is 13 % of Ixy
        ("tolerance_rel = 0.01\ntolerance_abs = 0.01", True),  # both: the larger counts
        # neither: the defaults, 2 % or 0.01 kg m^2 whichever is larger, accept 12 % off
        # here, which is why a box exercise writes its own tolerance
        ("", True),
    ],
)
def test_the_written_tolerance_is_the_one_used(
    tmp_path: Path, tolerance: str, accepted_12_percent_off: bool
) -> None:
    lesson = load_lesson(write(tmp_path, BOX.replace("TOLERANCE", tolerance)))
    step = lesson.steps[0]
    inst = instantiate(step.exercise, step.preset, lesson.lesson_id, 0, "s")
    ixy = 3.0 * 0.5 * 0.2 / 4  # m w l / 4 about the corner, by hand
    assert inst.expected == pytest.approx(ixy, rel=1e-12)
    assert check_answer(inst, f"{ixy * 1.12:.6g}").correct == accepted_12_percent_off
    assert check_answer(inst, f"{ixy * 1.004:.6g}").correct


def test_check_lessons_names_a_slip_that_too_many_students_get_away_with(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from app.features.lessons.check import main as check_main

    # At the preset the slip is refused, but the drawn velocities are often small, and
    # then the missing half of the Coriolis term hides inside the 2 % tolerance.
    body = NUMERIC.replace("TOLERANCE", "tolerance_rel = 0.005") + textwrap.dedent(
        """
        [steps.exercise.randomize]
        qd_rad_s = [[0.0, 1.0], [0.0, 1.0]]
        """
    )
    write(tmp_path, body)
    assert check_main([str(tmp_path / "lessons")]) == 1
    err = capsys.readouterr().err
    assert (
        "lessons/01_slips.toml: step 1: exercise.mistakes[1]: 'tau1 - coriolis1/2' is accepted"
        in err
    )
    assert "of 1000 draws (at least 99% needed)" in err


def test_every_shipped_numeric_exercise_lists_its_slips() -> None:
    from app.features.lessons import load_all
    from app.features.lessons.model import NumericExercise
    from app.resources import data_dir

    lessons, errors = load_all(data_dir("lessons"))
    assert not errors
    numeric = [
        (lesson.lesson_id, index + 1, step.exercise)
        for lesson in lessons
        for index, step in enumerate(lesson.steps)
        if isinstance(step.exercise, NumericExercise)
    ]
    assert len(numeric) >= 12
    assert [(lid, n) for lid, n, ex in numeric if not ex.mistakes] == []
