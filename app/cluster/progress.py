"""Lesson progress in Redis, shared by every worker on every machine.

``RedisProgressStore`` has the methods and meaning of ``app.features.lessons.progress.
ProgressStore`` (the SQLite file of one machine), so the lessons tab uses either.
With ``--redis`` a student who opens the app on another worker, or on a worker of
another machine behind the same address, finds their lesson, step and answers.

Every change is one Lua script, so two workers writing for the same student never
interleave (the furthest step only grows, attempts only add up, "solved" and
"revealed" stay set). A write that Redis does not take raises, and the tab tells
the student that progress could not be saved; a read during an outage answers
"nothing saved" (logged once per outage), so the lesson still opens.

Keys (under ``rdl:progress:``), per student ``S``: ``S:pos`` (hash lesson ->
"step furthest"), ``S:last`` (hash: lesson, active), ``S:ans:LESSON`` (hash step ->
JSON record). No expiry: keep the progress with Redis's own persistence
(``appendonly yes``) for a course that runs for weeks.
"""

from __future__ import annotations

import json
import time
from typing import Any

from app.cluster.store import _outage, _text
from app.features.lessons.progress import (
    MAX_ANSWER_CHARS,
    AnswerRecord,
    LessonProgress,
    counted_attempt,
    is_valid_student_id,
)

__all__ = ["PREFIX", "RedisProgressStore"]


PREFIX = "rdl:progress:"
_MAX_LESSON_CHARS = 200

_SET_POSITION = """
local old = redis.call('HGET', KEYS[1], ARGV[1])
local step = tonumber(ARGV[2])
local furthest = step
if old then
  local f = tonumber(string.match(old, ' (%d+)$'))
  if f and f > furthest then furthest = f end
end
redis.call('HSET', KEYS[1], ARGV[1], step .. ' ' .. furthest)
redis.call('HSET', KEYS[2], 'lesson', ARGV[1], 'active', '1', 'updated', ARGV[3])
return furthest
"""

_ACTIVE = """
if redis.call('EXISTS', KEYS[1]) == 1 then
  redis.call('HSET', KEYS[1], 'active', ARGV[1], 'updated', ARGV[2])
end
return 1
"""

# ARGV: step, kind ("attempt", "hints", "reveal"), then the kind's values
_RECORD = """
local raw = redis.call('HGET', KEYS[1], ARGV[1])
local r
if raw then r = cjson.decode(raw) else
  r = {last_answer = '', last_status = '', attempts = 0, solved = 0, hints_shown = 0, revealed = 0}
end
if ARGV[2] == 'attempt' then
  r.last_answer = ARGV[3]
  r.last_status = ARGV[4]
  r.attempts = r.attempts + tonumber(ARGV[5])
  if ARGV[4] == 'correct' then r.solved = 1 end
elseif ARGV[2] == 'hints' then
  local shown = tonumber(ARGV[3])
  if shown > r.hints_shown then r.hints_shown = shown end
else
  r.revealed = 1
end
raw = cjson.encode(r)
redis.call('HSET', KEYS[1], ARGV[1], raw)
return raw
"""


def _record(raw: Any) -> AnswerRecord:
    data = json.loads(raw.decode() if isinstance(raw, bytes) else raw)
    return AnswerRecord(
        str(data.get("last_answer", "")),
        str(data.get("last_status", "")),
        int(data.get("attempts", 0)),
        bool(int(data.get("solved", 0))),
        int(data.get("hints_shown", 0)),
        bool(int(data.get("revealed", 0))),
    )


_EMPTY = AnswerRecord("", "", 0, False, 0, False)


def _read(fallback: Any) -> Any:
    """A read that finds "nothing saved" while Redis is away: the lesson still opens."""
    return _outage(fallback, "lesson progress", "progress store")


_write = _outage(RuntimeError, "lesson progress", "progress store")
"""A write that raises while Redis is away: the tab tells the student it was not saved."""


class RedisProgressStore:
    """Lesson positions and answers of every student in one Redis database."""

    def __init__(self, client: Any) -> None:
        import redis

        self._r = client
        self._errors: tuple[type[BaseException], ...] = (redis.RedisError, OSError)
        self.available = True
        self.path = "Redis"  # where the progress is, as the tab's notices name it
        self._set_position = client.register_script(_SET_POSITION)
        self._active = client.register_script(_ACTIVE)
        self._record_script = client.register_script(_RECORD)

    def close(self) -> None:
        """Nothing to close: the connection belongs to the worker's bus."""

    # ------------------------------------------------------------------ helpers

    @staticmethod
    def _check(student: str, lesson: str | None = None) -> None:
        if not is_valid_student_id(student):
            raise ValueError(f"not a valid student id: {student!r}")
        if lesson is not None and not (0 < len(lesson) <= _MAX_LESSON_CHARS):
            raise ValueError(f"lesson id must be 1-{_MAX_LESSON_CHARS} characters")

    # ------------------------------------------------------------------ position

    @_read(None)
    def position(self, student: str, lesson: str) -> LessonProgress | None:
        """The saved position in ``lesson``, or None if the student never opened it."""
        self._check(student, lesson)
        raw = self._r.hget(PREFIX + student + ":pos", lesson)
        if raw is None:
            return None
        step, furthest = _text(raw).split()
        return LessonProgress(int(step), int(furthest))

    @_read(dict)
    def all_positions(self, student: str) -> dict[str, LessonProgress]:
        """Every lesson the student opened, keyed by lesson id."""
        self._check(student)
        rows = self._r.hgetall(PREFIX + student + ":pos")
        out = {}
        for lesson, raw in rows.items():
            step, furthest = _text(raw).split()
            out[_text(lesson)] = LessonProgress(int(step), int(furthest))
        return out

    @_write
    def set_position(self, student: str, lesson: str, step: int) -> LessonProgress:
        """Save the open step (and remember the lesson as the student's last)."""
        self._check(student, lesson)
        if step < 0:
            raise ValueError(f"step must be >= 0 (got {step})")
        keys = [PREFIX + student + ":pos", PREFIX + student + ":last"]
        furthest = self._set_position(keys=keys, args=[lesson, int(step), repr(time.time())])
        return LessonProgress(int(step), int(furthest))

    @_read(None)
    def last_lesson(self, student: str) -> str | None:
        """The lesson the student had open most recently."""
        self._check(student)
        raw = self._r.hget(PREFIX + student + ":last", "lesson")
        return None if raw is None else _text(raw)

    @_read(False)
    def lesson_active(self, student: str) -> bool:
        """Whether the student was in a lesson (not exploring freely) when last seen."""
        self._check(student)
        raw = self._r.hget(PREFIX + student + ":last", "active")
        return raw is not None and _text(raw) == "1"

    @_write
    def set_lesson_active(self, student: str, active: bool) -> None:
        """Remember whether the student is in the last lesson or exploring freely."""
        self._check(student)
        key = PREFIX + student + ":last"
        flag = "1" if active else "0"
        self._active(keys=[key], args=[flag, repr(time.time())])

    # ------------------------------------------------------------------ answers

    def _answers_key(self, student: str, lesson: str) -> str:
        return f"{PREFIX}{student}:ans:{lesson}"

    @_read(_EMPTY)
    def answer(self, student: str, lesson: str, step: int) -> AnswerRecord:
        """The student's record on one exercise (empty if never tried)."""
        self._check(student, lesson)
        key = self._answers_key(student, lesson)
        raw = self._r.hget(key, str(int(step)))
        return _EMPTY if raw is None else _record(raw)

    @_read(dict)
    def answers(self, student: str, lesson: str) -> dict[int, AnswerRecord]:
        """Every exercise record of one lesson, keyed by step index."""
        self._check(student, lesson)
        key = self._answers_key(student, lesson)
        rows = self._r.hgetall(key)
        return {int(_text(step)): _record(raw) for step, raw in rows.items()}

    @_write
    def _run(self, student: str, lesson: str, step: int, *args: object) -> AnswerRecord:
        self._check(student, lesson)
        key = self._answers_key(student, lesson)
        raw = self._record_script(keys=[key], args=[str(int(step)), *args])
        return _record(raw)

    def record_attempt(
        self, student: str, lesson: str, step: int, answer: str, status: str
    ) -> AnswerRecord:
        """Store an answer and its verdict ("correct", "wrong" or "invalid")."""
        counted = counted_attempt(status)
        return self._run(
            student, lesson, step, "attempt", answer[:MAX_ANSWER_CHARS], status, counted
        )

    def record_hints(self, student: str, lesson: str, step: int, shown: int) -> AnswerRecord:
        """Remember how many hints the student has opened (never decreases)."""
        return self._run(student, lesson, step, "hints", max(0, int(shown)))

    def record_reveal(self, student: str, lesson: str, step: int) -> AnswerRecord:
        """Remember that the solution was shown."""
        return self._run(student, lesson, step, "reveal")
