"""Where each student is in each lesson, and what they answered: a small SQLite store.

A student is an opaque id kept in the browser's local storage, so a reload (a new
viser client) finds the same rows again. Every write is committed at once; a
failed write raises, so the tab can tell the student instead of losing work.

The default file is ``$RDL_PROGRESS_DB`` if set, else
``$XDG_DATA_HOME/robot-dynamics-lab/progress.sqlite3`` (``~/.local/share`` when
XDG_DATA_HOME is unset). Tests pass a path under ``tmp_path``.
"""

from __future__ import annotations

import contextlib
import os
import re
import sqlite3
import threading
import time
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "MAX_ANSWER_CHARS",
    "AnswerRecord",
    "LessonProgress",
    "ProgressStore",
    "counted_attempt",
    "default_store_path",
    "is_valid_student_id",
    "new_student_id",
]

_STUDENT_ID = re.compile(r"^[A-Za-z0-9_-]{8,64}$")
SCHEMA_SQL = """
CREATE TABLE IF NOT EXISTS position (
    student TEXT NOT NULL,
    lesson TEXT NOT NULL,
    step INTEGER NOT NULL,
    furthest INTEGER NOT NULL,
    updated REAL NOT NULL,
    PRIMARY KEY (student, lesson)
);
CREATE TABLE IF NOT EXISTS last_lesson (
    student TEXT PRIMARY KEY,
    lesson TEXT NOT NULL,
    updated REAL NOT NULL,
    active INTEGER NOT NULL DEFAULT 1
);
CREATE TABLE IF NOT EXISTS answer (
    student TEXT NOT NULL,
    lesson TEXT NOT NULL,
    step INTEGER NOT NULL,
    last_answer TEXT NOT NULL DEFAULT '',
    last_status TEXT NOT NULL DEFAULT '',
    attempts INTEGER NOT NULL DEFAULT 0,
    solved INTEGER NOT NULL DEFAULT 0,
    hints_shown INTEGER NOT NULL DEFAULT 0,
    revealed INTEGER NOT NULL DEFAULT 0,
    updated REAL NOT NULL,
    PRIMARY KEY (student, lesson, step)
);
"""
"""The tables of the progress file (and, in PostgreSQL's types, of ``--db``)."""


def default_store_path() -> Path:
    """``$RDL_PROGRESS_DB``, else the user's data directory (see the module docstring)."""
    explicit = os.environ.get("RDL_PROGRESS_DB")
    if explicit:
        return Path(explicit).expanduser()
    base = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(base) / "robot-dynamics-lab" / "progress.sqlite3"


def is_valid_student_id(value: object) -> bool:
    """Whether ``value`` looks like an id this app handed out (the browser is not trusted)."""
    return isinstance(value, str) and bool(_STUDENT_ID.match(value))


def new_student_id() -> str:
    """A fresh random student id."""
    return uuid.uuid4().hex


@dataclass(frozen=True)
class AnswerRecord:
    """A student's history on one exercise."""

    last_answer: str
    last_status: str
    attempts: int
    solved: bool
    hints_shown: int
    revealed: bool


@dataclass(frozen=True)
class LessonProgress:
    """Where a student is in one lesson: the open step and the furthest step reached."""

    step: int
    furthest: int


_EMPTY = AnswerRecord("", "", 0, False, 0, False)
MAX_ANSWER_CHARS = 1000
"""An answer is stored cut to this many characters."""


def counted_attempt(status: str) -> int:
    """1 if an answer with verdict ``status`` counts as an attempt ("invalid" does not).
    Raises ValueError for a status other than "correct", "wrong" or "invalid"."""
    if status not in ("correct", "wrong", "invalid"):
        raise ValueError(f"unknown status {status!r}")
    return 0 if status == "invalid" else 1


class ProgressStore:
    """Thread-safe access to the SQLite file (GUI callbacks run on a thread pool)."""

    def __init__(self, path: Path | str) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._lock = threading.Lock()
        self._db = sqlite3.connect(str(self.path), check_same_thread=False, isolation_level=None)
        with self._lock:
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA busy_timeout=5000")
            self._db.executescript(SCHEMA_SQL)

    def close(self) -> None:
        with self._lock:
            self._db.close()

    @contextlib.contextmanager
    def _transaction(self) -> Iterator[None]:
        """One write transaction that takes the file's write lock first (another
        process may share the file)."""
        self._db.execute("BEGIN IMMEDIATE")
        try:
            yield
        except BaseException:
            self._db.execute("ROLLBACK")
            raise
        self._db.execute("COMMIT")

    @staticmethod
    def _check(student: str) -> None:
        if not is_valid_student_id(student):
            raise ValueError(f"not a valid student id: {student!r}")

    # ------------------------------------------------------------------ position

    def position(self, student: str, lesson: str) -> LessonProgress | None:
        """The saved position in ``lesson``, or None if the student never opened it."""
        self._check(student)
        with self._lock:
            row = self._db.execute(
                "SELECT step, furthest FROM position WHERE student=? AND lesson=?",
                (student, lesson),
            ).fetchone()
        return None if row is None else LessonProgress(int(row[0]), int(row[1]))

    def all_positions(self, student: str) -> dict[str, LessonProgress]:
        """Every lesson the student opened, keyed by lesson id."""
        self._check(student)
        with self._lock:
            rows = self._db.execute(
                "SELECT lesson, step, furthest FROM position WHERE student=?", (student,)
            ).fetchall()
        return {str(r[0]): LessonProgress(int(r[1]), int(r[2])) for r in rows}

    def set_position(self, student: str, lesson: str, step: int) -> LessonProgress:
        """Save the open step (and remember the lesson as the student's last)."""
        self._check(student)
        if step < 0:
            raise ValueError(f"step must be >= 0 (got {step})")
        now = time.time()
        with self._lock, self._transaction():
            self._db.execute(
                "INSERT INTO position (student, lesson, step, furthest, updated) "
                "VALUES (?, ?, ?, ?, ?) ON CONFLICT(student, lesson) DO UPDATE SET "
                "step=excluded.step, furthest=CASE WHEN position.furthest > excluded.step "
                "THEN position.furthest ELSE excluded.step END, "
                "updated=excluded.updated",
                (student, lesson, step, step, now),
            )
            self._db.execute(
                "INSERT INTO last_lesson (student, lesson, updated, active) "
                "VALUES (?, ?, ?, 1) ON CONFLICT(student) DO UPDATE SET "
                "lesson=excluded.lesson, updated=excluded.updated, active=1",
                (student, lesson, now),
            )
            row = self._db.execute(
                "SELECT step, furthest FROM position WHERE student=? AND lesson=?",
                (student, lesson),
            ).fetchone()
        return LessonProgress(int(row[0]), int(row[1]))

    def last_lesson(self, student: str) -> str | None:
        """The lesson the student had open most recently."""
        self._check(student)
        with self._lock:
            row = self._db.execute(
                "SELECT lesson FROM last_lesson WHERE student=?", (student,)
            ).fetchone()
        return None if row is None else str(row[0])

    def lesson_active(self, student: str) -> bool:
        """Whether the student was in a lesson (not exploring freely) when last seen."""
        self._check(student)
        with self._lock:
            row = self._db.execute(
                "SELECT active FROM last_lesson WHERE student=?", (student,)
            ).fetchone()
        return bool(row[0]) if row is not None else False

    def set_lesson_active(self, student: str, active: bool) -> None:
        """Remember whether the student is in the last lesson or exploring freely."""
        self._check(student)
        with self._lock:
            self._db.execute(
                "UPDATE last_lesson SET active=?, updated=? WHERE student=?",
                (1 if active else 0, time.time(), student),
            )

    # ------------------------------------------------------------------ answers

    def answer(self, student: str, lesson: str, step: int) -> AnswerRecord:
        """The student's record on one exercise (empty if never tried)."""
        self._check(student)
        with self._lock:
            row = self._db.execute(
                "SELECT last_answer, last_status, attempts, solved, hints_shown, revealed "
                "FROM answer WHERE student=? AND lesson=? AND step=?",
                (student, lesson, step),
            ).fetchone()
        if row is None:
            return _EMPTY
        return AnswerRecord(
            str(row[0]), str(row[1]), int(row[2]), bool(row[3]), int(row[4]), bool(row[5])
        )

    def answers(self, student: str, lesson: str) -> dict[int, AnswerRecord]:
        """Every exercise record of one lesson, keyed by step index."""
        self._check(student)
        with self._lock:
            rows = self._db.execute(
                "SELECT step, last_answer, last_status, attempts, solved, hints_shown, revealed "
                "FROM answer WHERE student=? AND lesson=?",
                (student, lesson),
            ).fetchall()
        return {
            int(r[0]): AnswerRecord(
                str(r[1]), str(r[2]), int(r[3]), bool(r[4]), int(r[5]), bool(r[6])
            )
            for r in rows
        }

    def _upsert(
        self, student: str, lesson: str, step: int, sets: str, args: tuple[object, ...]
    ) -> AnswerRecord:
        self._check(student)
        now = time.time()
        with self._lock:
            self._db.execute(
                "INSERT INTO answer (student, lesson, step, updated) VALUES (?, ?, ?, ?) "
                "ON CONFLICT(student, lesson, step) DO NOTHING",
                (student, lesson, step, now),
            )
            self._db.execute(
                f"UPDATE answer SET {sets}, updated=? WHERE student=? AND lesson=? AND step=?",
                (*args, now, student, lesson, step),
            )
        return self.answer(student, lesson, step)

    def record_attempt(
        self, student: str, lesson: str, step: int, answer: str, status: str
    ) -> AnswerRecord:
        """Store an answer and its verdict ("correct", "wrong" or "invalid")."""
        counted = counted_attempt(status)
        return self._upsert(
            student,
            lesson,
            step,
            "last_answer=?, last_status=?, attempts=attempts+?, solved=CASE WHEN solved=1 "
            "THEN 1 ELSE ? END",
            (answer[:MAX_ANSWER_CHARS], status, counted, 1 if status == "correct" else 0),
        )

    def record_hints(self, student: str, lesson: str, step: int, shown: int) -> AnswerRecord:
        """Remember how many hints the student has opened (never decreases)."""
        return self._upsert(
            student,
            lesson,
            step,
            "hints_shown=CASE WHEN hints_shown > ? THEN hints_shown ELSE ? END",
            (max(0, int(shown)),) * 2,
        )

    def record_reveal(self, student: str, lesson: str, step: int) -> AnswerRecord:
        """Remember that the solution was shown."""
        return self._upsert(student, lesson, step, "revealed=1", ())
