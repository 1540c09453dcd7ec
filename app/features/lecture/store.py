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
- ``signins(lecture_id, student, name, signed_at)``: the name or student number a
  student typed (``--sign-in``), one per student id and lecture (schema 2).

``student`` is the id the student's browser keeps (see docs/lecture.md: one
answer per *browser id*, not per person).

Opening a file checks it first (``PollStore`` raises ``PollStoreError`` with the
file, what is wrong and how to fix it): a directory, a read-only file, a file
that is not SQLite, a damaged one (``PRAGMA quick_check``), one written by a
newer version, or another program's SQLite file are all refused before anything
is written to them. ``LectureFileLock`` keeps a second server off a file that a
running server uses.

The SQL is the part both SQLite and PostgreSQL understand (``?`` placeholders
aside), so ``app.cluster.pgstore`` runs these same methods on a PostgreSQL database.

The connection is shared between threads under a lock; the journal is WAL with
``synchronous=NORMAL``, which keeps every committed answer through a crash or a
restart of the server (only a power cut could lose the last ones). Nothing here
imports viser.
"""

from __future__ import annotations

import csv
import errno
import io
import json
import os
import sqlite3
import stat
import threading
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import IO, Any, Literal, TextIO

__all__ = [
    "CSV_COLUMNS",
    "LectureFileLock",
    "LectureSummary",
    "Poll",
    "PollOption",
    "PollStore",
    "PollStoreError",
    "check_poll_file",
    "csv_safe",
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
    "signed_in_as",
    "answer",
    "answer_text",
    "correct_answer",
    "is_correct",
    "answered_at",
    "changes",
)
"""Columns of the CSV export, one row per answer."""

SCHEMA_SQL = """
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
CREATE INDEX IF NOT EXISTS answers_by_student ON answers (student);
CREATE TABLE IF NOT EXISTS signins (
    lecture_id INTEGER NOT NULL REFERENCES lectures(id),
    student TEXT NOT NULL,
    name TEXT NOT NULL,
    signed_at TEXT NOT NULL,
    PRIMARY KEY (lecture_id, student)
);
"""
"""The tables of the poll file (and, in PostgreSQL's types, of ``--db``)."""
_SCHEMA_VERSION = 2
_TABLES: dict[str, frozenset[str]] = {
    "lectures": frozenset({"id", "name", "started_at"}),
    "polls": frozenset(
        {
            "id",
            "lecture_id",
            "source",
            "question_text",
            "question_html",
            "options_json",
            "correct_index",
            "status",
            "opened_at",
            "revealed_at",
            "closed_at",
        }
    ),
    "answers": frozenset({"poll_id", "student", "option_index", "answered_at", "changes"}),
    "signins": frozenset({"lecture_id", "student", "name", "signed_at"}),
}
"""The tables this app writes and the columns each must have (schema 2)."""

_FIX = "give another file with --lecture-db PATH, or move this one out of the way"


class PollStoreError(Exception):
    """A poll file that cannot be used; the message names the file, the cause and a fix."""


@dataclass(frozen=True)
class LectureSummary:
    """How much a lecture in the file holds."""

    name: str
    polls: int
    answers: int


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
        self._lock = threading.Lock()
        self.file_lock: LectureFileLock | None = None
        """Released by ``close``: the lock of the server that uses this store."""
        memory = str(path) == ":memory:"
        if not memory:
            check_poll_file(self.path)
        try:
            self._db = sqlite3.connect(str(path), check_same_thread=False, timeout=10.0)
        except sqlite3.Error as exc:
            raise PollStoreError(f"{path}: cannot be opened ({exc}); {_FIX}") from exc
        try:
            self._open(str(path))
        except PollStoreError:
            self._db.close()
            raise
        except sqlite3.Error as exc:
            self._db.close()
            raise PollStoreError(_explain(str(path), exc)) from exc

    def _open(self, path: str) -> None:
        db = self._db
        version = int(db.execute("PRAGMA user_version").fetchone()[0])
        if version > _SCHEMA_VERSION:
            raise PollStoreError(
                f"{path}: written by a newer version of Robot Dynamics Lab (schema "
                f"{version}, this one knows {_SCHEMA_VERSION}); update the app, or {_FIX}"
            )
        tables = {
            str(r[0])
            for r in db.execute(
                "SELECT name FROM sqlite_master WHERE type = 'table' AND name NOT LIKE 'sqlite_%'"
            )
        }
        foreign = sorted(tables - set(_TABLES))
        if foreign or (tables and "lectures" not in tables):
            shown = ", ".join(foreign[:5]) or ", ".join(sorted(tables)[:5])
            raise PollStoreError(
                f"{path}: this SQLite file belongs to another program (it has the tables "
                f"{shown}); {_FIX}"
            )
        for table in tables:
            columns = {str(r[1]) for r in db.execute(f'PRAGMA table_info("{table}")')}
            if not _TABLES[table] <= columns:
                raise PollStoreError(
                    f"{path}: the table {table} is not a lecture table (columns "
                    f"{', '.join(sorted(columns))[:200]}); {_FIX}"
                )
        problems = [str(r[0]) for r in db.execute("PRAGMA quick_check(3)")]
        if problems != ["ok"]:
            raise PollStoreError(
                f"{path}: the file is damaged ({'; '.join(problems).replace(chr(10), ' ')[:300]}); "
                f"keep a copy for the records, and {_FIX}"
            )
        db.execute("PRAGMA journal_mode=WAL")
        db.execute("PRAGMA synchronous=NORMAL")
        db.execute("PRAGMA foreign_keys=ON")
        with db:
            db.executescript(SCHEMA_SQL)
            db.execute(f"PRAGMA user_version = {_SCHEMA_VERSION}")

    def close(self) -> None:
        """Close the file (and let go of the lecture lock held with it, if any)."""
        with self._lock:
            self._db.close()
        lock, self.file_lock = self.file_lock, None
        if lock is not None:
            lock.release()

    # ------------------------------------------------------------------ lectures

    def lecture(self, name: str) -> int:
        """The id of the lecture called ``name``, created on first use."""
        name = name.strip()
        if not name:
            raise ValueError("a lecture needs a name")
        with self._lock, self._db:
            # two servers of one PostgreSQL database may ask at once: insert if new, then read
            self._db.execute(
                "INSERT INTO lectures (name, started_at) VALUES (?, ?) "
                "ON CONFLICT (name) DO NOTHING",
                (name, _now()),
            )
            row = self._db.execute("SELECT id FROM lectures WHERE name = ?", (name,)).fetchone()
            return int(row[0])

    def summary(self, name: str) -> LectureSummary | None:
        """How many polls and answers the lecture called ``name`` holds (None: no such lecture)."""
        with self._lock:
            row = self._db.execute(
                "SELECT l.id, (SELECT COUNT(*) FROM polls p WHERE p.lecture_id = l.id), "
                "(SELECT COUNT(*) FROM answers a JOIN polls p ON p.id = a.poll_id "
                "WHERE p.lecture_id = l.id) FROM lectures l WHERE l.name = ?",
                (name.strip(),),
            ).fetchone()
        return None if row is None else LectureSummary(name.strip(), int(row[1]), int(row[2]))

    def has_student(self, lecture_id: int, student: str) -> bool:
        """Whether this student id answered a poll of the lecture (or signed in to it)."""
        with self._lock:
            row = self._db.execute(
                "SELECT 1 FROM answers a JOIN polls p ON p.id = a.poll_id "
                "WHERE p.lecture_id = ? AND a.student = ? UNION ALL "
                "SELECT 1 FROM signins WHERE lecture_id = ? AND student = ? LIMIT 1",
                (lecture_id, student, lecture_id, student),
            ).fetchone()
        return row is not None

    # ------------------------------------------------------------------ sign-in

    def sign_in(self, lecture_id: int, student: str, name: str) -> None:
        """Remember the name (or student number) a student gave; a later one replaces it.

        ``name`` must already be checked (``app.features.lecture.identity.check_sign_in``).
        """
        if not student or not name:
            raise ValueError("a sign-in needs a student id and a name")
        with self._lock, self._db:
            self._db.execute(
                "INSERT INTO signins (lecture_id, student, name, signed_at) VALUES (?, ?, ?, ?) "
                "ON CONFLICT (lecture_id, student) DO UPDATE SET name = excluded.name, "
                "signed_at = excluded.signed_at",
                (lecture_id, student, name, _now()),
            )

    def signed_in_as(self, lecture_id: int, student: str) -> str | None:
        """The name a student signed in with, or None."""
        with self._lock:
            row = self._db.execute(
                "SELECT name FROM signins WHERE lecture_id = ? AND student = ?",
                (lecture_id, student),
            ).fetchone()
        return None if row is None else str(row[0])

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
        payload = options_json(options, correct_index)
        now = _now()
        with self._lock, self._db:
            self._db.execute(
                "UPDATE polls SET status = 'closed', closed_at = ? "
                "WHERE lecture_id = ? AND status != 'closed'",
                (now, lecture_id),
            )
            row = self._db.execute(
                "INSERT INTO polls (lecture_id, source, question_text, question_html, "
                "options_json, correct_index, status, opened_at) "
                "VALUES (?, ?, ?, ?, ?, ?, 'open', ?) RETURNING id",
                (lecture_id, source, question_text, question_html, payload, correct_index, now),
            ).fetchone()
            poll_id = int(row[0])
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
                "changes = answers.changes + "
                "CASE WHEN answers.option_index = excluded.option_index THEN 0 ELSE 1 END",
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
                "p.correct_index, a.student, a.option_index, a.answered_at, a.changes, "
                "COALESCE(s.name, '') FROM answers a JOIN polls p ON p.id = a.poll_id "
                "JOIN lectures l ON l.id = p.lecture_id "
                "LEFT JOIN signins s ON s.lecture_id = l.id AND s.student = a.student "
                "ORDER BY p.id, a.answered_at, a.student"
            ).fetchall()
        return write_answer_rows(out, rows, wanted)

    def export_csv_text(self, lectures: Iterable[str] | None = None) -> str:
        """``export_csv`` into a string."""
        buffer = io.StringIO()
        self.export_csv(buffer, lectures)
        return buffer.getvalue()


AnswerRow = tuple[str, int, str, str, str, int | None, str, int, str, int, str]
"""One answer for the export: lecture name, poll id, source, question, options JSON,
correct index, student, option index, answered at, changes, signed-in name."""


def write_answer_rows(
    out: TextIO, rows: Iterable[Sequence[Any]], wanted: set[str] | None = None
) -> int:
    """Write the CSV export (``CSV_COLUMNS``) of ``rows`` (``AnswerRow``s, ordered);
    only lectures in ``wanted`` when given. Returns the number of answer rows."""
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    n = 0
    for row in rows:
        name, poll_id, source, question, options_json, correct, student, index = row[:8]
        at, ch, signed = row[8:]
        if wanted is not None and name not in wanted:
            continue
        options = json.loads(options_json)
        text = options[index]["text"] if 0 <= index < len(options) else ""
        writer.writerow(
            [
                csv_safe(name),
                poll_id,
                csv_safe(source),
                csv_safe(question),
                csv_safe(student),
                csv_safe(signed),
                _letter(index),
                csv_safe(text),
                "" if correct is None else _letter(correct),
                "" if correct is None else ("yes" if correct == index else "no"),
                at,
                ch,
            ]
        )
        n += 1
    return n


def options_json(options: Sequence[PollOption], correct_index: int | None) -> str:
    """A poll's options as stored (JSON), after checking the poll's shape: 2 to 8
    options, and the correct one among them. ValueError names what is wrong."""
    if not 2 <= len(options) <= 8:
        raise ValueError(f"a poll needs 2 to 8 options (got {len(options)})")
    if correct_index is not None and not 0 <= correct_index < len(options):
        raise ValueError(f"correct_index {correct_index} is not an option")
    return json.dumps([{"text": o.text, "html": o.html} for o in options])


def _letter(index: int) -> str:
    return chr(ord("A") + index) if 0 <= index < 26 else str(index)


_FORMULA_START = frozenset("=+-@\t\r\n\uff1d\uff0b\uff0d\uff20")
"""Characters that make a spreadsheet read a cell as a formula (and their full-width
forms, which some spreadsheets fold to ASCII)."""


def csv_safe(text: object) -> str:
    """Text for a CSV cell that a spreadsheet will not run as a formula.

    A cell whose first character (or first after leading spaces) is ``=``, ``+``,
    ``-``, ``@``, a tab, CR or LF gets a leading apostrophe, which spreadsheets show
    as text (OWASP's advice for CSV injection). Quotes and separators are the csv
    module's job.
    """
    s = str(text)
    first = s.lstrip(" ")[:1]
    return "'" + s if first and first in _FORMULA_START else s


def check_poll_file(path: Path) -> None:
    """Raise ``PollStoreError`` for a path that cannot hold a poll file (before SQLite
    touches it); a missing file is fine, and its folder is created."""
    try:
        info = path.stat()
    except NotADirectoryError:
        raise PollStoreError(
            f"{path}: its folder cannot be created (a file is where a folder of the path "
            f"should be); {_FIX}"
        ) from None
    except FileNotFoundError:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise PollStoreError(
                f"{path}: its folder cannot be created ({exc.strerror or exc}); {_FIX}"
            ) from exc
        return
    except OSError as exc:
        raise PollStoreError(f"{path}: cannot be read ({exc.strerror or exc}); {_FIX}") from exc
    if stat.S_ISDIR(info.st_mode):
        raise PollStoreError(
            f"{path}: is a folder, not a poll file; give a file name with --lecture-db "
            f"PATH (for example {path / 'lectures.sqlite3'})"
        )
    if not stat.S_ISREG(info.st_mode):
        raise PollStoreError(f"{path}: is not an ordinary file; {_FIX}")
    if not info.st_mode & (stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH) or not os.access(
        path, os.W_OK
    ):
        raise PollStoreError(
            f"{path}: the file is read-only, so no answer could be saved; make it writable "
            f"(chmod u+w {path}), or {_FIX}"
        )
    with open(path, "rb") as fh:
        head = fh.read(16)
    if head and head != b"SQLite format 3\x00":
        raise PollStoreError(f"{path}: is not an SQLite file (it holds something else); {_FIX}")


def _explain(path: str, exc: sqlite3.Error) -> str:
    """A poll-file message for an error SQLite raised while opening ``path``."""
    text = str(exc)
    if "readonly" in text or "read-only" in text:
        return f"{path}: cannot be written ({text}); make it and its folder writable, or {_FIX}"
    if "malformed" in text or "not a database" in text or "corrupt" in text:
        return f"{path}: the file is damaged ({text}); keep a copy for the records, and {_FIX}"
    if "locked" in text or "busy" in text:
        return f"{path}: another program holds the file ({text}); close it, or {_FIX}"
    return f"{path}: not a usable poll file ({text}); {_FIX}"


class LectureFileLock:
    """An exclusive lock on ``<poll file>.lock`` for the life of one lecture server.

    The lock is the operating system's (``flock`` on POSIX, ``msvcrt.locking`` on
    Windows), so it goes away with the process even after a crash; the file's text
    says which process holds it and where it serves. ``export-polls`` only reads and
    takes no lock.
    """

    def __init__(self, db_path: str | os.PathLike[str]) -> None:
        self.path = Path(str(db_path) + ".lock")
        self._fh: IO[str] | None = None

    def acquire(self) -> None:
        """Take the lock, or raise ``PollStoreError`` naming the server that holds it."""
        try:
            fh = open(self.path, "a+", encoding="utf-8")
        except OSError as exc:
            raise PollStoreError(
                f"{self.path}: the lock file cannot be created ({exc.strerror or exc}); "
                f"make its folder writable, or {_FIX}"
            ) from exc
        try:
            _lock_file(fh)
        except OSError as exc:
            fh.seek(0)
            holder = fh.read(300).strip() or "another process"
            fh.close()
            if exc.errno not in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                raise PollStoreError(f"{self.path}: cannot be locked ({exc}); {_FIX}") from exc
            db = str(self.path)[: -len(".lock")]
            raise PollStoreError(
                f"{db}: another lecture server is using this file ({holder}); "
                "stop that server, or give this one its own file with --lecture-db PATH"
            ) from None
        self._fh = fh
        self.describe("starting")

    def describe(self, where: str) -> None:
        """Write who holds the lock (shown to a second server that is refused)."""
        fh = self._fh
        if fh is None:
            return
        try:
            fh.seek(0)
            fh.truncate()
            fh.write(f"process {os.getpid()}, {where}")
            fh.flush()
        except OSError:
            pass

    def release(self) -> None:
        """Let the file go (also done by the OS when the process ends)."""
        fh, self._fh = self._fh, None
        if fh is not None:
            fh.close()


def _lock_file(fh: IO[str]) -> None:
    try:
        import fcntl
    except ImportError:  # Windows
        import msvcrt

        fh.seek(0)
        msvcrt.locking(fh.fileno(), msvcrt.LK_NBLCK, 1)  # type: ignore[attr-defined]
        return
    fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
