"""``robot-dynamics-lab check-lessons [DIR]``: validate every lesson file and report problems.

Each problem is printed on its own line as ``<file>: step <n>: <field>: <message>``.
The exit status is 0 when every file is valid and 1 otherwise.

Beyond what the loader checks, every numeric exercise is tried as ``AUDIT_DRAWS``
students would see it (each with their own drawn numbers): the core's answer must be
accepted for every one of them, and each listed ``mistakes`` entry, as well as an
answer ``OFF_BY`` too large or too small, must be refused, with the slip's own
feedback, for at least ``AUDIT_SHARE`` of them.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from app.features.lessons.exercises import check_answer, instantiate
from app.features.lessons.loader import LessonError, lesson_files, load_all
from app.features.lessons.model import Lesson, NumericExercise
from app.resources import data_dir

__all__ = [
    "AUDIT_DRAWS",
    "AUDIT_SHARE",
    "OFF_BY",
    "SlipShare",
    "audit_lesson",
    "main",
    "slip_shares",
]

AUDIT_DRAWS = 1000
"""How many students' draws each numeric exercise is tried with."""
AUDIT_SHARE = 0.99
"""Smallest share of draws for which a slip must be refused and named."""
OFF_BY = 0.05
"""An answer this fraction off must be refused too."""


@dataclass(frozen=True)
class SlipShare:
    """For one slip: the share of draws that refuse it with its own feedback, and the
    share that accept it as right."""

    slip: str
    told_apart: float
    accepted: float


def _student_id(k: int) -> str:
    return f"check-lessons-{k}"


def slip_shares(
    lesson: Lesson, step_index: int, draws: int = AUDIT_DRAWS
) -> tuple[float, list[SlipShare]]:
    """For a numeric exercise: the share of draws whose right answer is accepted, and
    for each listed slip (and ``OFF_BY`` too large / too small) its ``SlipShare``."""
    step = lesson.steps[step_index]
    exercise = step.exercise
    if not isinstance(exercise, NumericExercise):
        raise ValueError(f"step {step_index + 1} has no numeric exercise")
    names = [m.expr for m in exercise.mistakes] + [
        f"{OFF_BY:.0%} too large",
        f"{OFF_BY:.0%} too small",
    ]
    told = [0] * len(names)
    accepted = [0] * len(names)
    right = 0
    for k in range(draws):
        inst = instantiate(exercise, step.preset, lesson.lesson_id, step_index, _student_id(k))
        expected = inst.expected
        assert expected is not None
        right += check_answer(inst, repr(expected)).correct
        values = [*inst.slips, expected * (1 + OFF_BY), expected * (1 - OFF_BY)]
        feedback = [m.feedback_html for m in exercise.mistakes] + ["", ""]
        for i, (value, own) in enumerate(zip(values, feedback, strict=True)):
            if value is None:
                continue
            verdict = check_answer(inst, repr(value))
            accepted[i] += verdict.correct
            told[i] += verdict.status == "wrong" and own in verdict.html
    return right / draws, [
        SlipShare(name, told[i] / draws, accepted[i] / draws) for i, name in enumerate(names)
    ]


def audit_lesson(lesson: Lesson, draws: int = AUDIT_DRAWS) -> list[LessonError]:
    """The problems ``slip_shares`` finds in each numeric exercise of a lesson."""
    errors: list[LessonError] = []
    file = f"{Path(lesson.path).parent.name}/{Path(lesson.path).name}"
    for index, step in enumerate(lesson.steps):
        if not isinstance(step.exercise, NumericExercise):
            continue
        right, shares = slip_shares(lesson, index, draws)
        if right < 1.0:
            errors.append(
                LessonError(
                    file,
                    index + 1,
                    "exercise",
                    f"the core's own answer is refused for {1 - right:.1%} of {draws} draws",
                )
            )
        for k, share in enumerate(shares):
            if share.told_apart >= AUDIT_SHARE:
                continue
            listed = k < len(step.exercise.mistakes)
            field = f"exercise.mistakes[{k + 1}]" if listed else "exercise.tolerance_rel"
            errors.append(
                LessonError(
                    file,
                    index + 1,
                    field,
                    f"{share.slip!r} is accepted for {share.accepted:.1%} and told apart for "
                    f"only {share.told_apart:.1%} of {draws} draws (at least "
                    f"{AUDIT_SHARE:.0%} needed): tighten the tolerance or choose ranges "
                    "where it shows",
                )
            )
    return errors


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="robot-dynamics-lab check-lessons",
        description="Validate lesson files: TOML syntax, fields, math and exercises.",
    )
    parser.add_argument(
        "directory",
        nargs="?",
        type=Path,
        help="directory of NN_name.toml lesson files (default: the lessons shipped with the app)",
    )
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Validate the lessons in ``argv[0]`` (or the shipped ones); return the exit status."""
    args = _parser().parse_args(list(argv) if argv is not None else None)
    directory: Path = args.directory if args.directory is not None else data_dir("lessons")
    lessons, load_errors = load_all(directory)
    errors = list(load_errors)
    for lesson in lessons:
        errors.extend(audit_lesson(lesson))
    for error in errors:
        print(error, file=sys.stderr)
    n_files = len(lesson_files(directory)) if directory.is_dir() else 0
    if not errors and n_files == 0:
        print(f"{directory}: no lesson files (*.toml) found", file=sys.stderr)
        return 1
    n_steps = sum(len(lesson.steps) for lesson in lessons)
    n_exercises = sum(1 for lesson in lessons for step in lesson.steps if step.exercise)
    status = "ok" if not errors else f"{len(errors)} problem(s)"
    print(
        f"{directory}: {len(lessons)} of {n_files} lesson file(s) valid, "
        f"{n_steps} steps, {n_exercises} exercises: {status}"
    )
    return 1 if errors else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
