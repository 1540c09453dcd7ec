"""Answer checking and feedback: numeric answers against the core within tolerance,
symbolic answers by equivalence (sympy), choices by the core's verdict; the
feedback is in plain words and escapes what the student typed."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from app.features.lessons import check_answer, instantiate, load_lesson
from app.features.lessons.exercises import parse_number, solution_html
from app.features.lessons.model import ChoiceExercise, NumericExercise, SymbolicExercise
from app.resources import data_dir

LESSONS_DIR = data_dir("lessons")


def _exercise(lesson_file: str, kind: type, **match: str):
    lesson = load_lesson(LESSONS_DIR / lesson_file)
    for index, step in enumerate(lesson.steps):
        ex = step.exercise
        if isinstance(ex, kind) and all(getattr(ex, k) == v for k, v in match.items()):
            return lesson, index, step
    raise AssertionError(f"no {kind.__name__} {match} in {lesson_file}")


@pytest.fixture(scope="module")
def tau2_instance():
    lesson, index, step = _exercise("06_example_two_link.toml", NumericExercise, quantity="tau2")
    return instantiate(step.exercise, step.preset, lesson.lesson_id, index, "student-1234")


@pytest.fixture(scope="module")
def h12_instance():
    lesson, index, step = _exercise("08_meaning_of_terms.toml", SymbolicExercise, target="H12")
    return instantiate(step.exercise, step.preset, lesson.lesson_id, index, "student-1234")


# --------------------------------------------------------------------------- numeric


def test_numeric_right_answer_within_tolerance(tau2_instance) -> None:
    expected = tau2_instance.expected
    assert check_answer(tau2_instance, repr(expected)).status == "correct"
    # Inside the tolerance the lesson writes (0.5 % or 0.01 N m for 06:14), not beyond.
    assert tau2_instance.exercise.tolerance(expected) == max(0.005 * abs(expected), 0.01)
    assert check_answer(tau2_instance, f"{expected * 1.0045:.6f}").status == "correct"
    assert check_answer(tau2_instance, f"{expected * 1.0055:.6f}").status == "wrong"
    assert check_answer(tau2_instance, f"{expected:.3f} N·m").status == "correct"
    assert check_answer(tau2_instance, f"{expected:.3f}".replace(".", ",")).status == "correct"


def test_numeric_wrong_answers_get_plain_feedback(tau2_instance) -> None:
    expected = tau2_instance.expected
    far = check_answer(tau2_instance, f"{expected * 1.5 + 1:.4f}")
    assert far.status == "wrong" and "too large" in far.html
    low = check_answer(tau2_instance, f"{expected * 0.5 - 1:.4f}")
    assert low.status == "wrong" and "too small" in low.html
    flipped = check_answer(tau2_instance, f"{-expected:.6f}")
    assert flipped.status == "wrong" and "sign" in flipped.html


def test_numeric_detects_degrees_for_radians(tau2_instance) -> None:
    wrong = check_answer(tau2_instance, f"{tau2_instance.expected * 180 / math.pi:.6f}")
    assert wrong.status == "wrong" and "degrees and radians" in wrong.html


@pytest.mark.parametrize("text", ["", "abc", "1..2", "nan", "inf", "1e999", "<b>5</b>", "1 2"])
def test_numeric_invalid_input(tau2_instance, text: str) -> None:
    feedback = check_answer(tau2_instance, text)
    assert feedback.status == "invalid"
    assert "<b>" not in feedback.html  # what the student typed is escaped


def test_parse_number_accepts_common_spellings() -> None:
    assert parse_number(" -3.25 ") == -3.25
    assert parse_number("−3.25") == -3.25
    assert parse_number("3,25") == 3.25
    assert parse_number("1.5e2 Nm") == 150.0
    assert parse_number(".5") == 0.5
    with pytest.raises(ValueError):
        parse_number("1,000.5")


def test_numeric_solution_shows_the_core_value_and_terms(tau2_instance) -> None:
    html = solution_html(tau2_instance)
    assert "<math" in html and "inertial" in html and "gravity" in html
    # The value is typeset in MathML, where a minus sign is its own <mo> element.
    assert f"<mn>{abs(tau2_instance.expected):.4g}</mn>" in html


# --------------------------------------------------------------------------- symbolic


@pytest.mark.parametrize(
    "answer",
    [
        "m2*(lc2^2 + l1*lc2*cos(theta2)) + I2",
        "I2 + m2 lc2^2 + m2 l1 lc2 cos(θ2)",
        "m_2 l_c2 (l_c2 + l_1 cos(theta2)) + I_2",
        "I2 + m2*lc2**2 + m2*l1*lc2*(cos(theta2/2)^2 - sin(theta2/2)^2)",  # needs sympy
    ],
)
def test_symbolic_equivalent_forms_are_accepted(h12_instance, answer: str) -> None:
    feedback = check_answer(h12_instance, answer)
    assert feedback.status == "correct", feedback.html


def test_symbolic_wrong_answers_explain_why(h12_instance) -> None:
    extra = check_answer(h12_instance, "m2*(lc2^2 + l1*lc2*cos(theta2)) + I2 + g")
    assert extra.status == "wrong" and "does not depend on" in extra.html
    missing = check_answer(h12_instance, "m2*lc2^2 + I2")
    assert missing.status == "wrong" and "depends on" in missing.html
    sign = check_answer(h12_instance, "-(m2*(lc2^2 + l1*lc2*cos(theta2)) + I2)")
    assert sign.status == "wrong" and "wrong sign" in sign.html
    factor = check_answer(h12_instance, "2*(m2*(lc2^2 + l1*lc2*cos(theta2)) + I2)")
    assert factor.status == "wrong" and "times" in factor.html
    other = check_answer(h12_instance, "m2*(lc2^2 + l1*lc2*sin(theta2)) + I2")
    assert other.status == "wrong" and "not equal" in other.html


def test_symbolic_refuses_code_injection(h12_instance) -> None:
    feedback = check_answer(h12_instance, "__import__('os').system('id')")
    assert feedback.status == "invalid"
    assert "__import__" in feedback.html and "&#x27;" in feedback.html  # escaped quotes
    assert "not a symbol or function you can use" in feedback.html


def test_symbolic_feedback_escapes_markup(h12_instance) -> None:
    feedback = check_answer(h12_instance, "<img src=x onerror=alert(1)>")
    assert feedback.status == "invalid" and "<img" not in feedback.html


def test_symbolic_division_by_zero_is_wrong_not_a_crash(h12_instance) -> None:
    feedback = check_answer(h12_instance, "I2 + m2*lc2^2 + m2*l1*lc2*cos(theta2) + 0*(1/(l1-l1))")
    assert feedback.status == "wrong"


def test_symbolic_solution_shows_the_core_formula(h12_instance) -> None:
    assert "<math" in solution_html(h12_instance)


# --------------------------------------------------------------------------- choice


def test_choice_right_and_wrong() -> None:
    lesson, index, step = _exercise("07_general_form.toml", ChoiceExercise, ask="zero")
    ex = step.exercise
    inst = instantiate(ex, step.preset, lesson.lesson_id, index, "student-1234")
    assert ex.options[ex.correct_index].quantity == "coriolis2"
    assert check_answer(inst, ex.correct_index).status == "correct"
    wrong = (ex.correct_index + 1) % len(ex.options)
    feedback = check_answer(inst, wrong)
    assert feedback.status == "wrong" and "not zero" in feedback.html
    assert check_answer(inst, 99).status == "invalid"
    assert check_answer(inst, "x").status == "invalid"
    assert "The answer is" in solution_html(inst)


def test_loaded_from_a_copy_gives_the_same_answers(tmp_path: Path) -> None:
    """Expected answers depend on the file's content only, not on where it is."""
    source = LESSONS_DIR / "08_meaning_of_terms.toml"
    copy = tmp_path / "08_meaning_of_terms.toml"
    copy.write_text(source.read_text(encoding="utf-8"), encoding="utf-8")
    a, b = load_lesson(source), load_lesson(copy)
    for sa, sb in zip(a.steps, b.steps, strict=True):
        if isinstance(sa.exercise, NumericExercise):
            assert sa.exercise.expected == sb.exercise.expected
