"""Broken lesson files give errors that name the file, the step and the field;
``check-lessons`` prints them and sets its exit status; good files still load."""

from __future__ import annotations

import textwrap
import time
from pathlib import Path

import pytest

from app.features.lessons import LessonLoadError, find_lesson, load_all, load_lesson
from app.features.lessons.check import main as check_main

GOOD = """
title = "A small lesson"
summary = "For the tests."

[[steps]]
title = "First"
text = "Some text with $\\\\theta_1$."
[steps.preset]
view = "arm"
q_deg = [30, 45]

[[steps]]
title = "Second"
text = "More text."
"""


def write(tmp_path: Path, name: str, body: str) -> Path:
    path = tmp_path / "lessons" / name
    path.parent.mkdir(exist_ok=True)
    path.write_text(textwrap.dedent(body), encoding="utf-8")
    return path


def errors_of(path: Path) -> list[str]:
    with pytest.raises(LessonLoadError) as info:
        load_lesson(path)
    return [str(e) for e in info.value.errors]


def test_a_good_file_loads(tmp_path: Path) -> None:
    lesson = load_lesson(write(tmp_path, "01_small.toml", GOOD))
    assert (lesson.number, lesson.name, lesson.lesson_id) == (1, "small", "01_small")
    assert [s.title for s in lesson.steps] == ["First", "Second"]
    assert "<math" in lesson.steps[0].html
    # A step without a preset keeps the previous step's.
    assert lesson.steps[1].preset == lesson.steps[0].preset


def test_bad_toml_names_the_file(tmp_path: Path) -> None:
    path = write(tmp_path, "02_bad.toml", 'title = "x"\n[[steps]\n')
    (message,) = errors_of(path)
    assert message.startswith("lessons/02_bad.toml: TOML syntax error:")


def test_missing_field_names_step_and_field(tmp_path: Path) -> None:
    body = GOOD.replace('title = "Second"\n', "")
    assert errors_of(write(tmp_path, "03_missing.toml", body)) == [
        "lessons/03_missing.toml: step 2: title: missing"
    ]


def test_missing_lesson_title(tmp_path: Path) -> None:
    body = GOOD.replace('title = "A small lesson"\n', "")
    assert "lessons/04_notitle.toml: title: missing" in errors_of(
        write(tmp_path, "04_notitle.toml", body)
    )


def test_wrong_number_of_angles(tmp_path: Path) -> None:
    body = GOOD.replace("q_deg = [30, 45]", "q_deg = [30, 45, 60]")
    assert errors_of(write(tmp_path, "03_inertia.toml", body)) == [
        "lessons/03_inertia.toml: step 1: preset.q_deg: expected 2 numbers, got 3"
    ]


def test_wrong_type(tmp_path: Path) -> None:
    body = GOOD.replace("q_deg = [30, 45]", 'q_deg = [30, "forty"]')
    (message,) = errors_of(write(tmp_path, "05_type.toml", body))
    assert message == (
        "lessons/05_type.toml: step 1: preset.q_deg: item 2: expected a number, got text 'forty'"
    )


def test_nan_and_inf_are_refused(tmp_path: Path) -> None:
    body = GOOD.replace("q_deg = [30, 45]", "q_deg = [nan, 45]\nqd_rad_s = [0, inf]")
    assert errors_of(write(tmp_path, "06_nan.toml", body)) == [
        "lessons/06_nan.toml: step 1: preset.q_deg: item 1: expected a finite number, got nan",
        "lessons/06_nan.toml: step 1: preset.qd_rad_s: item 2: expected a finite number, got inf",
    ]


def test_unknown_view(tmp_path: Path) -> None:
    body = GOOD.replace('view = "arm"', 'view = "fdb"')
    (message,) = errors_of(write(tmp_path, "07_view.toml", body))
    assert message.startswith("lessons/07_view.toml: step 1: preset.view: unknown view 'fdb'")
    assert "did you mean 'fbd'" in message


def test_unknown_field_with_suggestion(tmp_path: Path) -> None:
    body = GOOD.replace('title = "First"', 'titel = "First"')
    messages = errors_of(write(tmp_path, "08_typo.toml", body))
    assert any(
        m.startswith("lessons/08_typo.toml: step 1: titel: unknown field (did you mean 'title'?)")
        for m in messages
    )


def test_bad_parameter_names_the_parameter(tmp_path: Path) -> None:
    body = GOOD.replace("q_deg = [30, 45]", "q_deg = [30, 45]\n[steps.preset.params]\nm2 = -1.0")
    (message,) = errors_of(write(tmp_path, "09_mass.toml", body))
    assert message.startswith("lessons/09_mass.toml: step 1: preset.params.m2: m2 must be > 0")


def test_centroid_beyond_link_end(tmp_path: Path) -> None:
    body = GOOD.replace("q_deg = [30, 45]", "q_deg = [30, 45]\n[steps.preset.params]\nlc2 = 0.9")
    (message,) = errors_of(write(tmp_path, "10_lc.toml", body))
    assert message.startswith("lessons/10_lc.toml: step 1: preset.params.lc2:")
    assert "lc2 <= l2" in message


def test_state_outside_the_sliders(tmp_path: Path) -> None:
    body = GOOD.replace("q_deg = [30, 45]", "q_deg = [30, 45]\nqd_rad_s = [50, 0]")
    (message,) = errors_of(write(tmp_path, "11_fast.toml", body))
    assert message.startswith("lessons/11_fast.toml: step 1: preset.qd_rad_s: ")


def test_broken_math_names_the_field(tmp_path: Path) -> None:
    body = GOOD.replace("More text.", "Broken $\\\\frac{a$ math.")
    (message,) = errors_of(write(tmp_path, "12_math.toml", body))
    assert message.startswith("lessons/12_math.toml: step 2: text: math $\\frac{a$")


def test_script_in_math_text_is_refused(tmp_path: Path) -> None:
    body = GOOD.replace("More text.", "$\\\\text{<script>alert(1)</script>}$")
    (message,) = errors_of(write(tmp_path, "13_xss.toml", body))
    assert "step 2: text:" in message and "<script>" in message and "not allowed" in message


def test_bad_file_name(tmp_path: Path) -> None:
    (message,) = errors_of(write(tmp_path, "inertia.toml", GOOD))
    assert message.startswith("lessons/inertia.toml: file name must look like")


EXERCISE = """
[[steps]]
title = "Check"
text = "Try it."
[steps.preset]
view = "arm"
q_deg = [30, 45]
terms = []
[steps.exercise]
"""


def test_unknown_exercise_kind(tmp_path: Path) -> None:
    body = GOOD + EXERCISE + 'kind = "essay"\nprompt = "?"\nsolution = "!"\n'
    (message,) = errors_of(write(tmp_path, "14_kind.toml", body))
    assert message.startswith("lessons/14_kind.toml: step 3: exercise.kind: unknown kind 'essay'")


def test_unknown_quantity(tmp_path: Path) -> None:
    body = GOOD + EXERCISE + 'kind = "numeric"\nquantity = "tau3"\nprompt = "?"\nsolution = "!"\n'
    (message,) = errors_of(write(tmp_path, "15_q.toml", body))
    assert message.startswith("lessons/15_q.toml: step 3: exercise.quantity: unknown quantity")


def test_numeric_exercise_must_not_show_its_answer(tmp_path: Path) -> None:
    body = (GOOD + EXERCISE).replace("terms = []", 'terms = ["gravity"]')
    body += 'kind = "numeric"\nquantity = "tau2"\nprompt = "?"\nsolution = "!"\n'
    (message,) = errors_of(write(tmp_path, "16_show.toml", body))
    assert message.startswith("lessons/16_show.toml: step 3: preset.terms: the step asks for tau2")


def test_choice_with_two_right_answers_is_refused(tmp_path: Path) -> None:
    # At rest, both velocity terms of joint 1 are zero: the core finds two answers.
    body = (
        GOOD
        + EXERCISE
        + textwrap.dedent(
            """
        kind = "choice"
        ask = "zero"
        prompt = "Which vanishes?"
        solution = "..."
        [[steps.exercise.options]]
        label = "centripetal"
        quantity = "centripetal1"
        [[steps.exercise.options]]
        label = "Coriolis"
        quantity = "coriolis1"
        [[steps.exercise.options]]
        label = "gravity"
        quantity = "gravity1"
        """
        )
    )
    (message,) = errors_of(write(tmp_path, "17_choice.toml", body))
    assert message.startswith(
        "lessons/17_choice.toml: step 3: exercise.options: 2 options are zero, not exactly 1"
    )


def test_unknown_symbolic_target(tmp_path: Path) -> None:
    body = GOOD + EXERCISE + 'kind = "symbolic"\ntarget = "H13"\nprompt = "?"\nsolution = "!"\n'
    (message,) = errors_of(write(tmp_path, "18_target.toml", body))
    assert message.startswith("lessons/18_target.toml: step 3: exercise.target: unknown target")


def test_interpretation_view_needs_its_special_case(tmp_path: Path) -> None:
    body = GOOD.replace('view = "arm"', 'view = "interpretation:coriolis_j1"')
    (message,) = errors_of(write(tmp_path, "19_interp.toml", body))
    assert message.startswith("lessons/19_interp.toml: step 1: preset.view:")


def test_randomised_range_that_breaks_the_arm(tmp_path: Path) -> None:
    body = (
        GOOD
        + EXERCISE
        + textwrap.dedent(
            """
        kind = "numeric"
        quantity = "tau2"
        prompt = "?"
        solution = "!"
        [steps.exercise.randomize]
        lc2 = [0.2, 0.9]
        """
        )
    )
    (message,) = errors_of(write(tmp_path, "20_rand.toml", body))
    assert message.startswith("lessons/20_rand.toml: step 3: exercise.randomize")
    assert "lc2" in message


def test_load_all_reports_broken_files_and_keeps_the_good_ones(tmp_path: Path) -> None:
    write(tmp_path, "01_good.toml", GOOD)
    write(tmp_path, "02_bad.toml", 'title = "x"\n[[steps]\n')
    write(tmp_path, "03_also_good.toml", GOOD)
    lessons, errors = load_all(tmp_path / "lessons")
    assert [x.lesson_id for x in lessons] == ["01_good", "03_also_good"]
    assert len(errors) == 1 and str(errors[0]).startswith("lessons/02_bad.toml: TOML syntax")


def test_duplicate_numbers_and_names(tmp_path: Path) -> None:
    write(tmp_path, "01_one.toml", GOOD)
    write(tmp_path, "01_two.toml", GOOD)
    write(tmp_path, "02_one.toml", GOOD)
    lessons, errors = load_all(tmp_path / "lessons")
    assert lessons == ()
    text = "\n".join(str(e) for e in errors)
    assert "lessons/01_one.toml: the lesson number 1 is also used by 01_two.toml" in text
    assert "lessons/02_one.toml: the lesson name one is also used by 01_one.toml" in text


def test_find_lesson_by_stem_name_or_number(tmp_path: Path) -> None:
    write(tmp_path, "01_good.toml", GOOD)
    write(tmp_path, "03_other.toml", GOOD)
    lessons, _ = load_all(tmp_path / "lessons")
    for name in ("03_other", "other", "3", "03", "OTHER", "03_other.toml"):
        found = find_lesson(lessons, name)
        assert found is not None and found.lesson_id == "03_other", name
    assert find_lesson(lessons, "nothing") is None


# --------------------------------------------------------------------------- check-lessons


def test_check_lessons_passes_on_the_shipped_lessons(capsys: pytest.CaptureFixture[str]) -> None:
    assert check_main([]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    assert "11 of 11 lesson file(s) valid" in out and out.rstrip().endswith(": ok")


def test_check_lessons_fails_and_prints_each_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    write(tmp_path, "01_good.toml", GOOD)
    write(tmp_path, "03_inertia.toml", GOOD.replace("q_deg = [30, 45]", "q_deg = [30, 45, 60]"))
    write(tmp_path, "04_view.toml", GOOD.replace('view = "arm"', 'view = "nowhere"'))
    assert check_main([str(tmp_path / "lessons")]) == 1
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert lines[0] == "lessons/03_inertia.toml: step 1: preset.q_deg: expected 2 numbers, got 3"
    assert lines[1].startswith("lessons/04_view.toml: step 1: preset.view: unknown view 'nowhere'")
    assert "1 of 3 lesson file(s) valid" in out and "2 problem(s)" in out


def test_check_lessons_on_a_missing_or_empty_directory(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert check_main([str(tmp_path / "nope")]) == 1
    assert "lesson directory not found" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert check_main([str(tmp_path / "empty")]) == 1
    assert "no lesson files" in capsys.readouterr().err


@pytest.mark.parametrize(
    "nested",
    [
        "v = " + "[" * 500 + "]" * 500,  # arrays 500 deep
        "v = " + "{ a = " * 500 + "1" + " }" * 500,  # inline tables 500 deep
        "[" + ".".join(["t"] * 500) + "]\nx = 1",  # a table header 500 deep
    ],
    ids=["arrays", "inline-tables", "table-header"],
)
def test_deeply_nested_toml_names_the_file_and_the_others_still_load(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], nested: str
) -> None:
    write(tmp_path, "01_one.toml", GOOD)
    write(tmp_path, "02_deep.toml", GOOD + "\n" + nested + "\n")
    write(tmp_path, "03_three.toml", GOOD)
    lessons, errors = load_all(tmp_path / "lessons")
    assert [lesson.lesson_id for lesson in lessons] == ["01_one", "03_three"]
    assert errors and all(str(e).startswith("lessons/02_deep.toml: ") for e in errors)
    assert check_main([str(tmp_path / "lessons")]) == 1
    out, err = capsys.readouterr()
    assert "Traceback" not in err and "RecursionError" not in err
    assert "lessons/02_deep.toml" in err
    assert "2 of 3 lesson file(s) valid" in out


def test_a_deep_table_nests_too_deeply_to_read(tmp_path: Path) -> None:
    (message,) = errors_of(write(tmp_path, "02_deep.toml", "v = " + "[" * 500 + "]" * 500))
    assert message == "lessons/02_deep.toml: arrays or tables are nested too deeply to read"


def test_a_huge_lesson_file_is_refused_without_being_read(tmp_path: Path) -> None:
    from app.features.lessons.loader import MAX_FILE_BYTES

    path = tmp_path / "lessons" / "05_huge.toml"
    path.parent.mkdir()
    with path.open("wb") as handle:
        handle.write(b'title = "x"\n')
        handle.truncate(55 * 1024 * 1024)  # 55 MB, most of it a sparse hole
    write(tmp_path, "01_good.toml", GOOD)
    started = time.monotonic()
    (message,) = errors_of(path)
    assert time.monotonic() - started < 5.0  # liveness only: it is not parsed
    assert message.startswith("lessons/05_huge.toml: the file is 57,671,680 bytes")
    assert f"at most {MAX_FILE_BYTES:,} bytes" in message
    lessons, errors = load_all(tmp_path / "lessons")
    assert [lesson.lesson_id for lesson in lessons] == ["01_good"]
    assert len(errors) == 1
