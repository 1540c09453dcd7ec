"""Polls, answers and lesson progress in PostgreSQL (``--db postgresql://...``).

The SQLite stores (``app.features.lecture.store.PollStore``, ``app.features.lessons.progress.
ProgressStore``) are written in the SQL both engines understand, so the classes
here are those stores on a PostgreSQL connection: the same methods, the same
meaning, the same CSV export. Several workers, on one machine or several, share
one database; what must not half-happen is one transaction (a new poll closes the
previous one in the same transaction; an answer is checked against its poll and
stored in one), and an answer is acknowledged only after PostgreSQL committed it.

The tables live in their own schema, ``rdl`` (``SCHEMA``), so the database may hold
other things. Polls: ``lectures``, ``polls``, ``answers``, ``signins`` (as in the
SQLite file); progress: ``position``, ``last_lesson``, ``answer``.

When the database goes away, the stores behave as the Redis ones do
(``app.cluster.store._outage``): the worker says so once and keeps serving; a read
answers "nothing", a vote is not acknowledged, a lesson write raises and the tab
says it was not saved. Each call after that tries to reconnect, at most once a
second, and the worker says when the database is back.

psycopg 3 is the driver (``pip install "psycopg[binary]"``, the ``cluster`` extra):
the maintained PostgreSQL adapter for Python, with server-side parameter binding.
Nothing here imports viser.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any, Protocol

from app.cluster.store import _outage
from app.features.lecture.store import SCHEMA_SQL as POLL_SCHEMA
from app.features.lecture.store import PollStore, PollStoreError
from app.features.lessons.progress import SCHEMA_SQL as PROGRESS_SCHEMA
from app.features.lessons.progress import AnswerRecord, ProgressStore

__all__ = ["SCHEMA", "PostgresPollStore", "PostgresProgressStore", "check_db_url"]

log = logging.getLogger(__name__)

SCHEMA = "rdl"
"""The PostgreSQL schema of this app's tables."""

MAX_URL_CHARS = 500
RECONNECT_EVERY_S = 1.0
CONNECT_TIMEOUT_S = 5


def _on_postgres(sqlite_schema: str) -> str:
    """The SQLite schema in PostgreSQL's types: an INTEGER PRIMARY KEY numbers itself
    there as SERIAL does here, and SQLite's REAL is an 8-byte float (DOUBLE PRECISION)."""
    return sqlite_schema.replace("INTEGER PRIMARY KEY", "SERIAL PRIMARY KEY").replace(
        " REAL ", " DOUBLE PRECISION "
    )


_POLL_TABLES = _on_postgres(POLL_SCHEMA)
_PROGRESS_TABLES = _on_postgres(PROGRESS_SCHEMA)


def check_db_url(text: str) -> str:
    """``text`` if it is a PostgreSQL URL this app takes, else ValueError naming ``--db``."""
    if not isinstance(text, str) or len(text) > MAX_URL_CHARS:
        raise ValueError(f"--db must be a URL of at most {MAX_URL_CHARS} characters")
    if not text.startswith(("postgresql://", "postgres://")):
        raise ValueError(
            f"--db must be a PostgreSQL URL such as postgresql://user@127.0.0.1/db "
            f"(got {text[:60]!r})"
        )
    return text


def shown_url(url: str) -> str:
    """The URL without its password, for logs and notices."""
    head, sep, tail = url.partition("://")
    if "@" not in tail:
        return url
    who, _, where = tail.rpartition("@")
    user = who.split(":", 1)[0]
    return f"{head}{sep}{user}@{where}"


class _Cursor(Protocol):
    def fetchone(self) -> Any: ...

    def fetchall(self) -> list[Any]: ...


class PgConnection:
    """One psycopg connection used as the SQLite stores use their ``sqlite3`` one:
    ``execute(sql, params)`` with ``?`` placeholders, and ``with connection:`` for one
    transaction. Outside a transaction each statement commits on its own. A broken
    connection is replaced on the next call (at most once a second)."""

    def __init__(self, url: str, tables: str) -> None:
        import psycopg

        self.url = check_db_url(url)
        self._psycopg = psycopg
        self._tables = tables
        self._conn: Any = None
        self._tx: list[Any] = []
        self._tried_at = -float("inf")
        self._mutex = threading.RLock()
        self.errors: tuple[type[BaseException], ...] = (psycopg.OperationalError, OSError)
        self._connect()

    def _connect(self) -> Any:
        self._tried_at = time.monotonic()
        conn = self._psycopg.connect(
            self.url,
            autocommit=True,
            connect_timeout=CONNECT_TIMEOUT_S,
            application_name="robot-dynamics-lab",
        )
        try:
            with conn.transaction():
                conn.execute(f"CREATE SCHEMA IF NOT EXISTS {SCHEMA}")
                conn.execute(f"SET search_path TO {SCHEMA}")
                # two workers starting at once: one creates the tables, the other waits
                conn.execute("SELECT pg_advisory_xact_lock(7270531)")
                for statement in filter(str.strip, self._tables.split(";")):
                    conn.execute(statement)
            conn.execute(f"SET search_path TO {SCHEMA}")
        except BaseException:
            conn.close()
            raise
        self._conn = conn
        return conn

    def _live(self) -> Any:
        conn = self._conn
        if conn is not None and not conn.closed and not conn.broken:
            return conn
        if time.monotonic() - self._tried_at < RECONNECT_EVERY_S:
            raise self._psycopg.OperationalError("PostgreSQL is not reachable")
        return self._connect()

    def execute(self, sql: str, params: Sequence[object] = ()) -> _Cursor:
        """Run one statement; ``?`` placeholders (the stores' SQL has no other ``?``)."""
        with self._mutex:
            conn = self._conn if self._tx else self._live()
            cursor: _Cursor = conn.execute(sql.replace("?", "%s"), tuple(params))
            return cursor

    def __enter__(self) -> PgConnection:
        self._mutex.acquire()
        try:
            tx = self._live().transaction()
            tx.__enter__()
        except BaseException:
            self._mutex.release()
            raise
        self._tx.append(tx)
        return self

    def __exit__(self, *exc: Any) -> None:
        tx = self._tx.pop()
        try:
            tx.__exit__(*exc)
        finally:
            self._mutex.release()

    def close(self) -> None:
        with self._mutex:
            if self._conn is not None:
                self._conn.close()


def _connect_or_explain(url: str, tables: str, what: str) -> PgConnection:
    try:
        return PgConnection(url, tables)
    except ModuleNotFoundError:
        raise PollStoreError(
            f'--db needs psycopg: pip install "psycopg[binary]" (for the {what})'
        ) from None
    except Exception as exc:  # psycopg.Error, OSError
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise PollStoreError(
            f"--db {shown_url(url)}: PostgreSQL does not answer for the {what} ({reason[:200]}); "
            "start it, check the URL, or leave out --db"
        ) from None


def _attach(store: Any, url: str, tables: str, what: str) -> None:
    """Give a SQLite store class's instance a PostgreSQL connection instead of a file:
    ``path`` (the URL without its password, as notices name it), ``_lock``, ``_db``,
    and what ``_outage`` reads (``_errors``, ``available``, ``engine``)."""
    store.path = shown_url(url)
    store._lock = threading.Lock()
    store._db = _connect_or_explain(url, tables, what)
    store._errors = store._db.errors
    store.available = True
    store.engine = "PostgreSQL"


class PostgresPollStore(PollStore):
    """``PollStore`` on a PostgreSQL database shared by every worker (module docstring)."""

    _errors: tuple[type[BaseException], ...]

    def __init__(self, url: str) -> None:  # no file to check or lock
        self.file_lock = None
        _attach(self, url, _POLL_TABLES, "polls")

    def close(self) -> None:
        self._db.close()

    lecture = _outage(PollStoreError, store="poll store")(PollStore.lecture)
    summary = _outage(None)(PollStore.summary)
    has_student = _outage(False)(PollStore.has_student)
    sign_in = _outage(PollStoreError, store="poll store")(PollStore.sign_in)
    signed_in_as = _outage(None)(PollStore.signed_in_as)
    lecture_names = _outage(list)(PollStore.lecture_names)
    create_poll = _outage(PollStoreError, store="poll store")(PollStore.create_poll)
    poll = _outage(None)(PollStore.poll)
    current_poll = _outage(None)(PollStore.current_poll)
    polls = _outage(list)(PollStore.polls)
    set_status = _outage(None)(PollStore.set_status)
    answer = _outage(False)(PollStore.answer)
    answer_of = _outage(None)(PollStore.answer_of)
    export_csv = _outage(PollStoreError, store="poll store")(PollStore.export_csv)

    def counts(self, poll_id: int, n_options: int) -> list[int]:
        """How many students picked each option (zeros while the database is away)."""
        try:
            return PollStore.counts(self, poll_id, n_options)
        except self._errors:
            return [0] * n_options


_EMPTY = AnswerRecord("", "", 0, False, 0, False)


def _read(fallback: Any) -> Any:
    return _outage(fallback, "lesson progress", "progress store")


_write = _outage(RuntimeError, "lesson progress", "progress store")


class PostgresProgressStore(ProgressStore):
    """``ProgressStore`` on a PostgreSQL database shared by every worker."""

    def __init__(self, url: str) -> None:
        _attach(self, url, _PROGRESS_TABLES, "lesson progress")

    def close(self) -> None:
        self._db.close()

    @contextmanager
    def _transaction(self) -> Iterator[None]:
        with self._db:
            yield

    position = _read(None)(ProgressStore.position)
    all_positions = _read(dict)(ProgressStore.all_positions)
    set_position = _write(ProgressStore.set_position)
    last_lesson = _read(None)(ProgressStore.last_lesson)
    lesson_active = _read(False)(ProgressStore.lesson_active)
    set_lesson_active = _write(ProgressStore.set_lesson_active)
    answer = _read(_EMPTY)(ProgressStore.answer)
    answers = _read(dict)(ProgressStore.answers)
    _upsert = _write(ProgressStore._upsert)
