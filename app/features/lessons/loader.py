"""Lesson files: one TOML file per lesson, its steps in order, and the directory of them.

What a lesson file may hold is read by the modules beside this one: ``reading``
(errors and the small parsers), ``directives`` (equations from the core in the text),
``presets`` (``[steps.preset]``), ``exercise_files`` (``[steps.exercise]``) and
``arm_steps`` (a step on another arm). Their public names are exported here too.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from app.features.lessons.model import (
    Lesson,
    Preset,
    Step,
)
from app.features.lessons.render import render_markdown

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

from app.features.lessons.directives import (
    _resolver,
    arm_symbols,
    closed_form_latex,
    newton_euler_key,
)
from app.features.lessons.exercise_files import _read_exercise
from app.features.lessons.presets import _default_preset, _read_preset
from app.features.lessons.reading import (
    DEFAULT_TOLERANCE_ABS,
    DEFAULT_TOLERANCE_REL,
    FILE_NAME,
    MAX_FILE_BYTES,
    MAX_MISTAKES,
    LessonError,
    LessonLoadError,
    _Reader,
    _text,
    _text_or_empty,
    _type_name,
)

__all__ = [
    "DEFAULT_TOLERANCE_ABS",
    "DEFAULT_TOLERANCE_REL",
    "MAX_FILE_BYTES",
    "MAX_MISTAKES",
    "LessonError",
    "LessonLoadError",
    "arm_symbols",
    "closed_form_latex",
    "find_lesson",
    "lesson_files",
    "load_all",
    "load_lesson",
    "newton_euler_key",
    "tomllib",
]


_LESSON_KEYS = ("title", "summary", "steps")
_STEP_KEYS = ("title", "text", "preset", "exercise")


def _display_name(path: Path) -> str:
    return f"{path.parent.name}/{path.name}" if path.parent.name else path.name


def _parse_file(path: Path, r: _Reader) -> Lesson | None:
    match = FILE_NAME.match(path.name)
    if not match:
        r.error(None, "file name must look like 03_inertia.toml (two digits, _, lower-case name)")
        return None
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            r.error(
                None,
                f"the file is {size:,} bytes; a lesson file may be at most "
                f"{MAX_FILE_BYTES:,} bytes",
            )
            return None
        with path.open("rb") as handle:
            data = handle.read(MAX_FILE_BYTES + 1)
        if len(data) > MAX_FILE_BYTES:  # it grew while being read
            r.error(None, f"a lesson file may be at most {MAX_FILE_BYTES:,} bytes")
            return None
        raw = tomllib.loads(data.decode("utf-8"))
    except RecursionError:
        r.error(None, "arrays or tables are nested too deeply to read")
        return None
    except UnicodeDecodeError as exc:
        r.error(None, f"not UTF-8 text ({exc.reason} at byte {exc.start})")
        return None
    except tomllib.TOMLDecodeError as exc:
        r.error(None, f"TOML syntax error: {exc}")
        return None
    except OSError as exc:
        r.error(None, f"cannot read the file ({exc.strerror})")
        return None
    r.unknown_keys("", raw, _LESSON_KEYS)
    title = r.attempt("title", _text, raw["title"]) if "title" in raw else None
    if "title" not in raw:
        r.error("title", "missing")
    summary = ""
    if "summary" in raw:
        summary = r.attempt("summary", _text_or_empty, raw["summary"]) or ""
    steps_raw = raw.get("steps")
    if not isinstance(steps_raw, list) or not steps_raw:
        r.error("steps", "expected at least one [[steps]] table")
        return None
    steps: list[Step] = []
    preset = _default_preset()
    for index, step_raw in enumerate(steps_raw):
        r.step = index + 1
        step, preset = _parse_step(r, step_raw, preset)
        if step is not None:
            steps.append(step)
    r.step = None
    if r.errors or title is None:
        return None
    return Lesson(
        number=int(match.group(1)),
        name=match.group(2),
        title=title,
        summary=summary,
        steps=tuple(steps),
        path=str(path),
    )


def _parse_step(r: _Reader, raw: Any, previous: Preset) -> tuple[Step | None, Preset]:
    if not isinstance(raw, dict):
        r.error(None, f"expected a table, got {_type_name(raw)}")
        return None, previous
    n_errors = len(r.errors)
    r.unknown_keys("", raw, _STEP_KEYS)
    title = r.attempt("title", _text, raw["title"]) if "title" in raw else None
    if "title" not in raw:
        r.error("title", "missing")
    text = r.attempt("text", _text, raw["text"]) if "text" in raw else None
    if "text" not in raw:
        r.error("text", "missing")
    preset = previous
    if "preset" in raw:
        parsed = _read_preset(r, raw["preset"])
        if parsed is not None:
            preset = parsed
    html = None
    if text is not None:
        html = r.attempt("text", render_markdown, text, _resolver(preset))
    exercise = None
    if "exercise" in raw and len(r.errors) == n_errors:
        exercise = _read_exercise(r, raw["exercise"], preset)
    if len(r.errors) > n_errors or title is None or text is None or html is None:
        return None, preset
    return Step(title=title, text=text, html=html, preset=preset, exercise=exercise), preset


def lesson_files(directory: Path) -> list[Path]:
    """The ``*.toml`` files of a lesson directory, in name order."""
    return sorted(p for p in Path(directory).glob("*.toml") if p.is_file())


def load_lesson(path: Path | str) -> Lesson:
    """Load one lesson file; raises LessonLoadError listing every problem."""
    path = Path(path)
    r = _Reader(_display_name(path))
    try:
        lesson = _parse_file(path, r)
    except RecursionError:
        r.error(None, "values are nested too deeply to read")
        lesson = None
    if lesson is None or r.errors:
        raise LessonLoadError(r.errors or [LessonError(r.file, None, None, "could not be loaded")])
    return lesson


def load_all(directory: Path | str) -> tuple[tuple[Lesson, ...], tuple[LessonError, ...]]:
    """Load every lesson of a directory; broken files are reported and skipped.

    Returns the good lessons in file order and the errors of the bad ones. Two files
    with the same number are both reported. A missing directory is one error.
    """
    directory = Path(directory)
    if not directory.is_dir():
        return (), (LessonError(str(directory), None, None, "lesson directory not found"),)
    lessons: list[Lesson] = []
    errors: list[LessonError] = []
    for path in lesson_files(directory):
        try:
            lessons.append(load_lesson(path))
        except LessonLoadError as exc:
            errors.extend(exc.errors)
        except RecursionError:
            message = "values are nested too deeply to read"
            errors.append(LessonError(_display_name(path), None, None, message))
    good: list[Lesson] = []
    for lesson in lessons:
        clash = False
        for what in ("number", "name"):
            mine = getattr(lesson, what)
            others = [
                Path(o.path).name for o in lessons if o is not lesson and getattr(o, what) == mine
            ]
            if others:
                clash = True
                errors.append(
                    LessonError(
                        _display_name(Path(lesson.path)),
                        None,
                        None,
                        f"the lesson {what} {mine} is also used by {', '.join(others)}",
                    )
                )
        if not clash:
            good.append(lesson)
    return tuple(good), tuple(errors)


def find_lesson(lessons: Sequence[Lesson], name: str) -> Lesson | None:
    """The lesson called ``name``: its file stem (``03_inertia``), its name (``inertia``)
    or its number (``3`` or ``03``). None when nothing matches."""
    wanted = name.strip().lower().removesuffix(".toml")
    for lesson in lessons:
        if wanted in (lesson.lesson_id, lesson.name):
            return lesson
    if wanted.isdigit():
        for lesson in lessons:
            if lesson.number == int(wanted):
                return lesson
    return None
