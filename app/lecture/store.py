"""The lecture's polls and answers in an embedded SQLite file.

One file holds any number of lectures. A lecture is found by its name (by default
the date), so a server restarted with the same file and name carries on where it
stopped: the open poll, every answer, what was revealed. Tables:

- ``lectures(id, name, started_at)``
- ``polls(id, lecture_id, source, question_text, question_html, options_json,
  correct_index, status, opened_at, revealed_at, closed_at)``; ``status`` is
  ``open``, ``revealed`` or ``closed``; ``options_json`` a list of
  ``{"text": plain text, "html": safe HTML}``
- ``answers(poll_id, student, option_index, answered_at, changes)``: one row per
  student and poll, replaced while the poll is open.

The connection is shared between threads under a lock; the journal is WAL with
``synchronous=NORMAL``, which keeps every committed answer through a crash or a
restart of the server (only a power cut could lose the last ones). Nothing here
imports viser.
"""

from __future__ import annotations

import csv
import io
import json
import os
import sqlite3
import threading
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Literal, TextIO

__all__ = [
    "CSV_COLUMNS",
    "Poll",
    "PollOption",
    "PollStore",
    "PollStoreError",
    "default_db_path",
    "default_lecture_name",
]

PollStatus = Literal["open", "revealed", "closed"]
CSV_COLUMNS: tuple[str, ...] = (
    "lecture",
    "poll",
    "source",
    "question",
    "student",
    "answer",
    "answer_text",
    "correct_answer",
    "is_correct",
    "answered_at",
    "changes",
)
"""Columns of the CSV export, one row per answer."""

_SCHEMA = """
CREATE TABLE IF NOT EXISTS lectures (
    id INTEGER PRIMARY KEY,
    name TEXT NOT NULL UNIQUE,
    started_at TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS polls (
    id INTEGER PRIMARY KEY,
    lecture_id INTEGER NOT NULL REFERENCES lectures(id),
    source TEXT NOT NULL,
    question_text TEXT NOT NULL,
    question_html TEXT NOT NULL,
    options_json TEXT NOT NULL,
    correct_index INTEGER,
    status TEXT NOT NULL CHECK (status IN ('open', 'revealed', 'closed')),
    opened_at TEXT NOT NULL,
    revealed_at TEXT,
    closed_at TEXT
);
CREATE TABLE IF NOT EXISTS answers (
    poll_id INTEGER NOT NULL REFERENCES polls(id),
    student TEXT NOT NULL,
    option_index INTEGER NOT NULL,
    answered_at TEXT NOT NULL,
    changes INTEGER NOT NULL DEFAULT 0,
    PRIMARY KEY (poll_id, student)
);
"""
_SCHEMA_VERSION = 1


class PollStoreError(Exception):
    """A poll file that cannot be used (not SQLite, a newer schema, ...)."""


def default_db_path() -> Path:
    """``$RDL_LECTURE_DB``, else ``lectures.sqlite3`` in the user's data directory."""
    explicit = os.environ.get("RDL_LECTURE_DB")
    if explicit:
        return Path(explicit).expanduser()
    base = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(base) / "robot-dynamics-lab" / "lectures.sqlite3"


def default_lecture_name() -> str:
    """Today's date (local time), e.g. ``2025-03-04``: one lecture a day by default."""
    return datetime.now().strftime("%Y-%m-%d")


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


@dataclass(frozen=True)
class PollOption:
    """One option: plain text (CSV, dropdowns) and safe HTML (cards, histogram)."""

    text: str
    html: str


@dataclass(frozen=True)
class Poll:
    """One question posed to the class."""

    poll_id: int
    lecture_id: int
    source: str
    question_text: str
    question_html: str
    options: tuple[PollOption, ...]
    correct_index: int | None
    status: PollStatus

    @property
    def revealed(self) -> bool:
        """True once the presenter showed the correct answer."""
        return self.status == "revealed"

    @property
    def accepting(self) -> bool:
        """True while answers may be given or changed."""
        return self.status == "open"


class PollStore:
    """Polls and answers of the lectures in one SQLite file (created when missing)."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        if str(path) != ":memory:":
            self.path.parent.mkdir(parents=True, exist_ok=True)
        self._lock = threading.Lock()
        try:
            self._db = sqlite3.connect(str(path), check_same_thread=False, timeout=10.0)
            version = self._db.execute("PRAGMA user_version").fetchone()[0]
            if version > _SCHEMA_VERSION:
                raise PollStoreError(
                    f"{path}: written by a newer version (schema {version} > {_SCHEMA_VERSION})"
                )
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=NORMAL")
            self._db.execute("PRAGMA foreign_keys=ON")
            with self._db:
                self._db.executescript(_SCHEMA)
                self._db.execute(f"PRAGMA user_version = {_SCHEMA_VERSION}")
        except sqlite3.DatabaseError as exc:
            raise PollStoreError(f"{path}: not a usable poll database ({exc})") from exc

    def close(self) -> None:
        """Close the file."""
        with self._lock:
            self._db.close()

    # ------------------------------------------------------------------ lectures

    def lecture(self, name: str) -> int:
        """The id of the lecture called ``name``, created on first use."""
        name = name.strip()
        if not name:
            raise ValueError("a lecture needs a name")
        with self._lock, self._db:
            row = self._db.execute("SELECT id FROM lectures WHERE name = ?", (name,)).fetchone()
            if row is not None:
                return int(row[0])
            cur = self._db.execute(
                "INSERT INTO lectures (name, started_at) VALUES (?, ?)", (name, _now())
            )
            return int(cur.lastrowid or 0)

    def lecture_names(self) -> list[str]:
        """Every lecture in the file, oldest first."""
        with self._lock:
            rows = self._db.execute("SELECT name FROM lectures ORDER BY id").fetchall()
        return [str(r[0]) for r in rows]

    # ------------------------------------------------------------------ polls

    def create_poll(
        self,
        lecture_id: int,
        *,
        source: str,
        question_text: str,
        question_html: str,
        options: Sequence[PollOption],
        correct_index: int | None,
    ) -> Poll:
        """Open a new poll; any poll of the lecture still open or revealed is closed."""
        if not 2 <= len(options) <= 8:
            raise ValueError(f"a poll needs 2 to 8 options (got {len(options)})")
        if correct_index is not None and not 0 <= correct_index < len(options):
            raise ValueError(f"correct_index {correct_index} is not an option")
        payload = json.dumps([{"text": o.text, "html": o.html} for o in options])
        now = _now()
        with self._lock, self._db:
            self._db.execute(
                "UPDATE polls SET status = 'closed', closed_at = ? "
                "WHERE lecture_id = ? AND status != 'closed'",
                (now, lecture_id),
            )
            cur = self._db.execute(
                "INSERT INTO polls (lecture_id, source, question_text, question_html, "
                "options_json, correct_index, status, opened_at) "
                "VALUES (?, ?, ?, ?, ?, ?, 'open', ?)",
                (lecture_id, source, question_text, question_html, payload, correct_index, now),
            )
            poll_id = int(cur.lastrowid or 0)
        return Poll(
            poll_id,
            lecture_id,
            source,
            question_text,
            question_html,
            tuple(options),
            correct_index,
            "open",
        )

    def _poll_from_row(self, row: Sequence[object]) -> Poll:
        options = tuple(PollOption(str(o["text"]), str(o["html"])) for o in json.loads(str(row[5])))
        correct = None if row[6] is None else int(str(row[6]))
        status = str(row[7])
        assert status in ("open", "revealed", "closed")
        return Poll(
            int(str(row[0])),
            int(str(row[1])),
            str(row[2]),
            str(row[3]),
            str(row[4]),
            options,
            correct,
            status,  # type: ignore[arg-type]
        )

    _POLL_COLUMNS = (
        "id, lecture_id, source, question_text, question_html, options_json, correct_index, status"
    )

    def poll(self, poll_id: int) -> Poll | None:
        """The poll with this id, or None."""
        with self._lock:
            row = self._db.execute(
                f"SELECT {self._POLL_COLUMNS} FROM polls WHERE id = ?", (poll_id,)
            ).fetchone()
        return None if row is None else self._poll_from_row(row)

    def current_poll(self, lecture_id: int) -> Poll | None:
        """The lecture's poll that is open or revealed (not yet closed), if any."""
        with self._lock:
            row = self._db.execute(
                f"SELECT {self._POLL_COLUMNS} FROM polls "
                "WHERE lecture_id = ? AND status != 'closed' ORDER BY id DESC LIMIT 1",
                (lecture_id,),
            ).fetchone()
        return None if row is None else self._poll_from_row(row)

    def polls(self, lecture_id: int) -> list[Poll]:
        """Every poll of the lecture, oldest first."""
        with self._lock:
            rows = self._db.execute(
                f"SELECT {self._POLL_COLUMNS} FROM polls WHERE lecture_id = ? ORDER BY id",
                (lecture_id,),
            ).fetchall()
        return [self._poll_from_row(r) for r in rows]

    def set_status(self, poll_id: int, status: PollStatus) -> Poll | None:
        """Reveal or close a poll; returns it as it is now (None if unknown)."""
        if status not in ("revealed", "closed"):
            raise ValueError(f"a poll can only be revealed or closed (got {status!r})")
        column = "revealed_at" if status == "revealed" else "closed_at"
        with self._lock, self._db:
            self._db.execute(
                f"UPDATE polls SET status = ?, {column} = ? WHERE id = ? AND status != 'closed'",
                (status, _now(), poll_id),
            )
        return self.poll(poll_id)

    # ------------------------------------------------------------------ answers

    def answer(self, poll_id: int, student: str, option_index: int) -> bool:
        """Record (or change) a student's answer; False if the poll no longer accepts it."""
        if not student:
            raise ValueError("an answer needs a student id")
        with self._lock, self._db:
            row = self._db.execute(
                "SELECT status, options_json FROM polls WHERE id = ?", (poll_id,)
            ).fetchone()
            if row is None or row[0] != "open":
                return False
            if not 0 <= option_index < len(json.loads(row[1])):
                raise ValueError(f"option {option_index} is not an option of poll {poll_id}")
            self._db.execute(
                "INSERT INTO answers (poll_id, student, option_index, answered_at) "
                "VALUES (?, ?, ?, ?) ON CONFLICT (poll_id, student) DO UPDATE SET "
                "option_index = excluded.option_index, answered_at = excluded.answered_at, "
                "changes = answers.changes + (answers.option_index != excluded.option_index)",
                (poll_id, student, option_index, _now()),
            )
        return True

    def answer_of(self, poll_id: int, student: str) -> int | None:
        """The option a student picked, or None."""
        with self._lock:
            row = self._db.execute(
                "SELECT option_index FROM answers WHERE poll_id = ? AND student = ?",
                (poll_id, student),
            ).fetchone()
        return None if row is None else int(row[0])

    def counts(self, poll_id: int, n_options: int) -> list[int]:
        """How many students picked each option."""
        out = [0] * n_options
        with self._lock:
            rows = self._db.execute(
                "SELECT option_index, COUNT(*) FROM answers WHERE poll_id = ? "
                "GROUP BY option_index",
                (poll_id,),
            ).fetchall()
        for index, count in rows:
            if 0 <= int(index) < n_options:
                out[int(index)] = int(count)
        return out

    # ------------------------------------------------------------------ export

    def export_csv(self, out: TextIO, lectures: Iterable[str] | None = None) -> int:
        """Write every answer (of the named lectures, or all) as CSV; returns the row count.

        One row per answer, with the columns in ``CSV_COLUMNS``; options are letters
        A, B, ... as on screen, with their text beside them.
        """
        wanted = None if lectures is None else {name.strip() for name in lectures}
        with self._lock:
            rows = self._db.execute(
                "SELECT l.name, p.id, p.source, p.question_text, p.options_json, "
                "p.correct_index, a.student, a.option_index, a.answered_at, a.changes "
                "FROM answers a JOIN polls p ON p.id = a.poll_id "
                "JOIN lectures l ON l.id = p.lecture_id ORDER BY p.id, a.answered_at, a.student"
            ).fetchall()
        writer = csv.writer(out, lineterminator="\n")
        writer.writerow(CSV_COLUMNS)
        n = 0
        for name, poll_id, source, question, options_json, correct, student, index, at, ch in rows:
            if wanted is not None and name not in wanted:
                continue
            options = json.loads(options_json)
            text = options[index]["text"] if 0 <= index < len(options) else ""
            writer.writerow(
                [
                    _csv_safe(name),
                    poll_id,
                    _csv_safe(source),
                    _csv_safe(question),
                    student,
                    _letter(index),
                    _csv_safe(text),
                    "" if correct is None else _letter(correct),
                    "" if correct is None else ("yes" if correct == index else "no"),
                    at,
                    ch,
                ]
            )
            n += 1
        return n

    def export_csv_text(self, lectures: Iterable[str] | None = None) -> str:
        """``export_csv`` into a string."""
        buffer = io.StringIO()
        self.export_csv(buffer, lectures)
        return buffer.getvalue()


def _letter(index: int) -> str:
    return chr(ord("A") + index) if 0 <= index < 26 else str(index)


def _csv_safe(text: object) -> str:
    """Text for a CSV cell that a spreadsheet will not run as a formula."""
    s = str(text)
    return "'" + s if s[:1] in ("=", "+", "-", "@", "\t", "\r") else s
