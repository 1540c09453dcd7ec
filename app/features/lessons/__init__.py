"""Lessons as data: loading and validating lesson files, exercises and answer checking.

Public names: ``load_all`` / ``load_lesson`` (files to validated ``Lesson`` values),
``LessonError``, ``find_lesson`` (by ``--lesson NAME``), ``instantiate`` and
``check_answer`` (one student's exercise), ``ProgressStore`` (SQLite progress) and
``parse_expression`` (the safe, bounded formula reader). Sympy confirms symbolic
answers only in the child processes of ``app.features.lessons.sandbox``, with CPU and memory
limits. ``app.features.lessons.check.main`` is the ``check-lessons`` command (it also tries
every numeric exercise's slips over 1000 student draws); ``app.features.lessons.tab`` is the
GUI tab.
"""

from app.features.lessons.exercises import ExerciseInstance, Feedback, check_answer, instantiate
from app.features.lessons.expr import ExpressionError, parse_expression
from app.features.lessons.loader import (
    LessonError,
    LessonLoadError,
    find_lesson,
    load_all,
    load_lesson,
)
from app.features.lessons.model import Lesson, Preset, Step
from app.features.lessons.progress import ProgressStore, default_store_path

__all__ = [
    "ExerciseInstance",
    "ExpressionError",
    "Feedback",
    "Lesson",
    "LessonError",
    "LessonLoadError",
    "Preset",
    "ProgressStore",
    "Step",
    "check_answer",
    "default_store_path",
    "find_lesson",
    "instantiate",
    "load_all",
    "load_lesson",
    "parse_expression",
]
