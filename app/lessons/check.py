"""``robot-dynamics-lab check-lessons [DIR]``: validate every lesson file and report problems.

Each problem is printed on its own line as ``<file>: step <n>: <field>: <message>``.
The exit status is 0 when every file is valid and 1 otherwise.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from app.lessons.loader import lesson_files, load_all
from app.resources import data_dir

__all__ = ["main"]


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
    lessons, errors = load_all(directory)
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
