"""The lecture's polls and answers in Redis, shared by every worker.

``RedisPollStore`` has the same methods and meaning as ``app.features.lecture.store.
PollStore`` (the SQLite file of a one-process server), so the poll board, the
sign-in and the export use either. Every change that must not half-happen runs as
one Lua script inside Redis (an answer is checked against the poll's status and
stored in one step; opening a poll closes the previous one in the same step), so
two workers can never interleave. An answer is acknowledged to the student only
after Redis stored it: a worker killed a moment later loses nothing.

Keys (under ``rdl:store:``): ``lectures`` (hash name -> id), ``lecture:ID``
(hash: name, started_at), ``lecture:ID:polls`` (list of poll ids),
``lecture:ID:current`` (the poll not yet closed), ``lecture:ID:students`` (set of
students who answered), ``lecture:ID:signins`` (hash student -> name),
``poll:ID`` (hash of the poll's fields) and ``poll:ID:answers`` (hash student ->
JSON {option, at, changes}).
"""

from __future__ import annotations

import functools
import io
import json
import logging
from collections.abc import Iterable, Sequence
from datetime import datetime, timezone
from typing import Any, TextIO

from app.features.lecture.store import (
    LectureSummary,
    Poll,
    PollOption,
    PollStatus,
    PollStoreError,
    options_json,
    write_answer_rows,
)

__all__ = ["RedisPollStore"]

log = logging.getLogger(__name__)

K = "rdl:store:"

_LECTURE = """
local id = redis.call('HGET', KEYS[1], ARGV[1])
if id then return tonumber(id) end
id = redis.call('INCR', KEYS[2])
redis.call('HSET', KEYS[1], ARGV[1], id)
redis.call('HSET', ARGV[3] .. 'lecture:' .. id, 'name', ARGV[1], 'started_at', ARGV[2])
return id
"""

_CREATE = """
local prefix = ARGV[1]
local lecture = ARGV[2]
local now = ARGV[3]
local current = redis.call('GET', prefix .. 'lecture:' .. lecture .. ':current')
if current then
  redis.call('HSET', prefix .. 'poll:' .. current, 'status', 'closed', 'closed_at', now)
end
local id = redis.call('INCR', prefix .. 'poll:next')
redis.call('HSET', prefix .. 'poll:' .. id, 'lecture_id', lecture, 'source', ARGV[4],
  'question_text', ARGV[5], 'question_html', ARGV[6], 'options_json', ARGV[7],
  'n_options', ARGV[8], 'correct_index', ARGV[9], 'status', 'open', 'opened_at', now)
redis.call('RPUSH', prefix .. 'lecture:' .. lecture .. ':polls', id)
redis.call('SET', prefix .. 'lecture:' .. lecture .. ':current', id)
return id
"""

_STATUS = """
local prefix = ARGV[1]
local key = prefix .. 'poll:' .. ARGV[2]
local status = redis.call('HGET', key, 'status')
if not status or status == 'closed' then return 0 end
local column = 'closed_at'
if ARGV[3] == 'revealed' then column = 'revealed_at' end
redis.call('HSET', key, 'status', ARGV[3], column, ARGV[4])
if ARGV[3] == 'closed' then
  local lecture = redis.call('HGET', key, 'lecture_id')
  local current = prefix .. 'lecture:' .. lecture .. ':current'
  if redis.call('GET', current) == ARGV[2] then redis.call('DEL', current) end
end
return 1
"""

_ANSWER = """
local prefix = ARGV[1]
local key = prefix .. 'poll:' .. ARGV[2]
local status = redis.call('HGET', key, 'status')
if status ~= 'open' then return 0 end
local option = tonumber(ARGV[4])
if option < 0 or option >= tonumber(redis.call('HGET', key, 'n_options')) then return -1 end
local answers = key .. ':answers'
local old = redis.call('HGET', answers, ARGV[3])
local changes = 0
if old then
  local previous = cjson.decode(old)
  changes = previous['changes']
  if previous['option'] ~= option then changes = changes + 1 end
end
redis.call('HSET', answers, ARGV[3],
  cjson.encode({option = option, at = ARGV[5], changes = changes}))
local lecture = redis.call('HGET', key, 'lecture_id')
redis.call('SADD', prefix .. 'lecture:' .. lecture .. ':students', ARGV[3])
return 1
"""


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


def _text(value: Any) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def _outage(fallback: Any, what: str = "polls", store: str = "poll store") -> Any:
    """Turn a Redis failure inside a store method into ``fallback`` (logged once per
    outage): a worker whose Redis went away keeps serving; a vote it cannot store is
    not acknowledged (the student's card does not show it), which is the truth.
    ``fallback`` is a value, a callable that makes one, or an exception class to raise
    (naming ``store``); ``what`` names the data in the log. The store has ``_errors``
    (the exceptions that mean its database is away), ``available``, and may name its
    database in ``engine`` (default "Redis")."""

    def wrap(method: Any) -> Any:
        @functools.wraps(method)
        def guarded(self: Any, *args: Any, **kwargs: Any) -> Any:
            engine = getattr(self, "engine", "Redis")
            try:
                out = method(self, *args, **kwargs)
            except self._errors as exc:
                if self.available:
                    log.warning("%s went away (%s); %s wait until it is back", engine, exc, what)
                self.available = False
                if isinstance(fallback, type) and issubclass(fallback, Exception):
                    raise fallback(f"the {store} ({engine}) is not reachable: {exc}") from None
                return fallback() if callable(fallback) else fallback
            if not self.available:
                log.warning("%s is back; %s are stored again", engine, what)
            self.available = True
            return out

        return guarded

    return wrap


class RedisPollStore:
    """Polls and answers of the lectures in one Redis database (see the module docstring)."""

    def __init__(self, client: Any) -> None:
        import redis

        self._r = client
        self._errors: tuple[type[BaseException], ...] = (redis.RedisError, OSError)
        self.available = True
        try:
            self._lecture = client.register_script(_LECTURE)
            self._create = client.register_script(_CREATE)
            self._status = client.register_script(_STATUS)
            self._answer = client.register_script(_ANSWER)
            client.ping()
        except Exception as exc:  # redis.RedisError, OSError
            raise PollStoreError(
                f"Redis does not answer ({exc}); start it or leave out --redis"
            ) from None

    def close(self) -> None:
        """Nothing to close: the connections belong to the worker's bus."""

    # ------------------------------------------------------------------ lectures

    @_outage(PollStoreError)
    def lecture(self, name: str) -> int:
        """The id of the lecture called ``name``, created on first use."""
        name = name.strip()
        if not name:
            raise ValueError("a lecture needs a name")
        return int(self._lecture(keys=[K + "lectures", K + "lecture:next"], args=[name, _now(), K]))

    def _lecture_id(self, name: str) -> int | None:
        found = self._r.hget(K + "lectures", name.strip())
        return None if found is None else int(found)

    @_outage(None)
    def summary(self, name: str) -> LectureSummary | None:
        """How many polls and answers the lecture called ``name`` holds."""
        lecture_id = self._lecture_id(name)
        if lecture_id is None:
            return None
        ids = self._r.lrange(f"{K}lecture:{lecture_id}:polls", 0, -1)
        answers = sum(int(self._r.hlen(f"{K}poll:{_text(i)}:answers")) for i in ids)
        return LectureSummary(name.strip(), len(ids), answers)

    @_outage(False)
    def has_student(self, lecture_id: int, student: str) -> bool:
        """Whether this student id answered a poll of the lecture (or signed in to it)."""
        return bool(self._r.sismember(f"{K}lecture:{lecture_id}:students", student)) or bool(
            self._r.hexists(f"{K}lecture:{lecture_id}:signins", student)
        )

    @_outage(PollStoreError)
    def sign_in(self, lecture_id: int, student: str, name: str) -> None:
        """Remember the name a student gave (already checked); a later one replaces it."""
        if not student or not name:
            raise ValueError("a sign-in needs a student id and a name")
        self._r.hset(f"{K}lecture:{lecture_id}:signins", student, name)

    @_outage(None)
    def signed_in_as(self, lecture_id: int, student: str) -> str | None:
        """The name a student signed in with, or None."""
        found = self._r.hget(f"{K}lecture:{lecture_id}:signins", student)
        return None if found is None else _text(found)

    @_outage(list)
    def lecture_names(self) -> list[str]:
        """Every lecture, oldest first."""
        pairs = self._r.hgetall(K + "lectures")
        return [_text(n) for n, _ in sorted(pairs.items(), key=lambda kv: int(kv[1]))]

    # ------------------------------------------------------------------ polls

    @_outage(PollStoreError)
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
        poll_id = int(
            self._create(
                args=[
                    K,
                    lecture_id,
                    _now(),
                    source,
                    question_text,
                    question_html,
                    payload,
                    len(options),
                    "" if correct_index is None else correct_index,
                ]
            )
        )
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

    @_outage(None)
    def poll(self, poll_id: int) -> Poll | None:
        """The poll with this id, or None."""
        raw = self._r.hgetall(f"{K}poll:{poll_id}")
        if not raw:
            return None
        row = {_text(k): _text(v) for k, v in raw.items()}
        options = tuple(
            PollOption(str(o["text"]), str(o["html"])) for o in json.loads(row["options_json"])
        )
        correct = int(row["correct_index"]) if row.get("correct_index") else None
        status = row["status"]
        assert status in ("open", "revealed", "closed")
        return Poll(
            int(poll_id),
            int(row["lecture_id"]),
            row["source"],
            row["question_text"],
            row["question_html"],
            options,
            correct,
            status,  # type: ignore[arg-type]
        )

    @_outage(None)
    def current_poll(self, lecture_id: int) -> Poll | None:
        """The lecture's poll that is open or revealed (not yet closed), if any."""
        current = self._r.get(f"{K}lecture:{lecture_id}:current")
        poll = None if current is None else self.poll(int(current))
        return poll if poll is not None and poll.status != "closed" else None

    @_outage(list)
    def polls(self, lecture_id: int) -> list[Poll]:
        """Every poll of the lecture, oldest first."""
        ids = self._r.lrange(f"{K}lecture:{lecture_id}:polls", 0, -1)
        found = (self.poll(int(i)) for i in ids)
        return [p for p in found if p is not None]

    @_outage(None)
    def set_status(self, poll_id: int, status: PollStatus) -> Poll | None:
        """Reveal or close a poll; returns it as it is now (None if unknown)."""
        if status not in ("revealed", "closed"):
            raise ValueError(f"a poll can only be revealed or closed (got {status!r})")
        self._status(args=[K, poll_id, status, _now()])
        return self.poll(poll_id)

    # ------------------------------------------------------------------ answers

    @_outage(False)
    def answer(self, poll_id: int, student: str, option_index: int) -> bool:
        """Record (or change) a student's answer; False if the poll no longer accepts it."""
        if not student:
            raise ValueError("an answer needs a student id")
        done = int(self._answer(args=[K, poll_id, student, int(option_index), _now()]))
        if done < 0:
            raise ValueError(f"option {option_index} is not an option of poll {poll_id}")
        return done == 1

    @_outage(None)
    def answer_of(self, poll_id: int, student: str) -> int | None:
        """The option a student picked, or None."""
        found = self._r.hget(f"{K}poll:{poll_id}:answers", student)
        return None if found is None else int(json.loads(found)["option"])

    def counts(self, poll_id: int, n_options: int) -> list[int]:
        """How many students picked each option (zeros while Redis is away)."""
        out = [0] * n_options
        try:
            values = self._r.hvals(f"{K}poll:{poll_id}:answers")
        except self._errors:
            return out
        for value in values:
            index = int(json.loads(value)["option"])
            if 0 <= index < n_options:
                out[index] += 1
        return out

    # ------------------------------------------------------------------ export

    @_outage(PollStoreError)
    def export_csv(self, out: TextIO, lectures: Iterable[str] | None = None) -> int:
        """Write every answer (of the named lectures, or all) as CSV; returns the row count."""
        wanted = None if lectures is None else {name.strip() for name in lectures}
        rows = []
        for name in self.lecture_names():
            if wanted is not None and name not in wanted:
                continue
            lecture_id = self._lecture_id(name)
            signins = {
                _text(k): _text(v)
                for k, v in self._r.hgetall(f"{K}lecture:{lecture_id}:signins").items()
            }
            for poll in self.polls(int(lecture_id or 0)):
                stored_options = options_json(poll.options, poll.correct_index)
                answers = self._r.hgetall(f"{K}poll:{poll.poll_id}:answers")
                entries = []
                for student_raw, value in answers.items():
                    student, record = _text(student_raw), json.loads(value)
                    entries.append((str(record["at"]), student, record))
                for at, student, record in sorted(entries):
                    rows.append(
                        (
                            name,
                            poll.poll_id,
                            poll.source,
                            poll.question_text,
                            stored_options,
                            poll.correct_index,
                            student,
                            int(record["option"]),
                            at,
                            int(record["changes"]),
                            signins.get(student, ""),
                        )
                    )
        return write_answer_rows(out, rows, wanted)

    def export_csv_text(self, lectures: Iterable[str] | None = None) -> str:
        """``export_csv`` into a string."""
        buffer = io.StringIO()
        self.export_csv(buffer, lectures)
        return buffer.getvalue()
