"""Reading a lesson file's values: the error type, the reader that collects errors per
field, and the small parsers (text, numbers, pairs, ranges, lists), with their limits."""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

from app.features.lessons.render import RenderError

_T = TypeVar("_T")

DEFAULT_TOLERANCE_REL = 0.02
"""A numeric exercise's relative tolerance when the file writes neither tolerance."""
DEFAULT_TOLERANCE_ABS = 0.01
"""... and its absolute tolerance then (the two combine as in NumericExercise.tolerance)."""
MAX_FILE_BYTES = 1_000_000
"""Largest lesson file read (bytes); a bigger one is refused before it is read."""
MAX_MISTAKES = 20
"""Most ``mistakes`` entries one exercise may list."""

FILE_NAME = re.compile(r"^(\d{2})_([a-z0-9][a-z0-9_]*)\.toml$")
DEG = math.pi / 180.0


@dataclass(frozen=True)
class LessonError:
    """One problem in a lesson file: where it is and what is wrong."""

    file: str
    step: int | None
    field: str | None
    message: str

    def __str__(self) -> str:
        parts = [self.file]
        if self.step is not None:
            parts.append(f"step {self.step}")
        if self.field:
            parts.append(self.field)
        parts.append(self.message)
        return ": ".join(parts)


class LessonLoadError(ValueError):
    """Raised by ``load_lesson`` with every problem found in the file."""

    def __init__(self, errors: Sequence[LessonError]) -> None:
        self.errors = tuple(errors)
        super().__init__("\n".join(str(e) for e in self.errors))


class _Bad(Exception):
    """Internal: one field is wrong; caught where the error is recorded."""


def _type_name(value: Any) -> str:
    if isinstance(value, bool):
        return "true/false"
    if isinstance(value, int | float):
        return "a number"
    if isinstance(value, str):
        return "text"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


class _Reader:
    """Collects the errors of one file; each getter names the field it reads."""

    def __init__(self, file: str) -> None:
        self.file = file
        self.errors: list[LessonError] = []
        self.step: int | None = None

    def error(self, field: str | None, message: str) -> None:
        self.errors.append(LessonError(self.file, self.step, field, message))

    def attempt(self, field: str, fn: Callable[..., _T], *args: Any) -> _T | None:
        """Return ``fn(*args)``; record a _Bad / ValueError under ``field`` and return None."""
        try:
            return fn(*args)
        except _Bad as exc:
            self.error(field, str(exc))
        except (ValueError, RenderError) as exc:
            self.error(field, str(exc))
        return None

    def unknown_keys(self, prefix: str, table: Mapping[str, Any], known: Sequence[str]) -> None:
        for key in table:
            if key not in known:
                close = difflib.get_close_matches(key, known, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                known_list = ", ".join(known)
                self.error(f"{prefix}{key}", f"unknown field{hint}; known fields are: {known_list}")


def _text(value: Any, *, allow_empty: bool = False) -> str:
    if not isinstance(value, str):
        raise _Bad(f"expected text, got {_type_name(value)}")
    if not allow_empty and not value.strip():
        raise _Bad("must not be empty")
    return value


def _text_or_empty(value: Any) -> str:
    return _text(value, allow_empty=True)


def _number(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _Bad(f"expected a number, got {_type_name(value)} {_show(value)}")
    out = float(value)
    if not math.isfinite(out):
        raise _Bad(f"expected a finite number, got {out!r}")
    return out


def _pair(value: Any) -> tuple[float, float]:
    if not isinstance(value, list):
        raise _Bad(f"expected 2 numbers, got {_type_name(value)} {_show(value)}")
    if len(value) != 2:
        raise _Bad(f"expected 2 numbers, got {len(value)}")
    out = []
    for index, item in enumerate(value):
        try:
            out.append(_number(item))
        except _Bad as exc:
            raise _Bad(f"item {index + 1}: {exc}") from None
    return out[0], out[1]


def _range(value: Any) -> tuple[float, float]:
    lo, hi = _pair(value)
    if lo > hi:
        raise _Bad(f"the range [{lo:g}, {hi:g}] is empty (low > high)")
    return lo, hi


def _text_list(value: Any) -> tuple[str, ...]:
    if not isinstance(value, list):
        raise _Bad(f"expected a list of text, got {_type_name(value)}")
    out = []
    for index, item in enumerate(value):
        if not isinstance(item, str):
            raise _Bad(f"item {index + 1}: expected text, got {_type_name(item)}")
        out.append(item)
    return tuple(out)
