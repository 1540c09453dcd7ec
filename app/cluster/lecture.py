"""Lecture mode across workers: one presenter, followers on every worker.

- **The presenter's state** goes out on Redis pub/sub: each snapshot a presenter
  publishes on its own worker (``Mirror.on_publish``) is sent to the others, which
  publish it into their own mirror (``source=None``, so it is not sent on again)
  and so reach their own followers. The newest snapshot is also kept in Redis, so
  a worker that starts (or restarts) late shows it at once.
- **The class mode and the shared 3D view** travel the same way (``Lecture.relay``).
- **Polls and answers** live in Redis (app.cluster.store); a poll asked, revealed
  or closed on one worker makes the others re-read it (``PollBoard.reload``), and
  answers make them redraw their presenters' histograms (throttled).
- **The class's size** (students, followers, presenter windows): each worker posts
  its own counts every ``CENSUS_EVERY_S`` (``rdl:lecture:NAME:census``, one field per
  worker with its time), and the presenter's banner and "N presenters connected"
  add up every worker heard from within ``CENSUS_STALE_S``; a worker that died drops
  out of the sum.
- **The presenter key and cookies** are shared (``SharedPresenterKeys``): the
  presenter link works on any worker, the cookie it sets is valid on all of them,
  and "revoke other presenters" on one worker ends every other presenter's rights
  on all of them.

Every message carries the sender's worker token and is ignored by the sender.
What comes off Redis is decoded with bounds and validated like any other input.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import logging
import os
import secrets
import threading
import uuid
from typing import Any

from app.cluster.bus import PREFIX, Bus
from app.cluster.codec import decode_state, encode_state
from app.cluster.store import RedisPollStore
from app.features.lecture.keys import KEY_BYTES, PresenterKeys, key_matches, new_key
from app.features.lecture.mirror import LectureSnapshot, LessonPosition
from app.state import ArmState

__all__ = [
    "KEY_ENV",
    "ClusterRelay",
    "NoLock",
    "SharedPresenterKeys",
    "prepare_shared_lecture",
]

log = logging.getLogger(__name__)

KEY_ENV = "RDL_PRESENTER_KEY"
MAX_MESSAGE_BYTES = 32_768
ANSWERS_EVERY_S = 0.25
CENSUS_EVERY_S = 1.0
"""How often a worker posts its counts (students, following, presenters)."""
CENSUS_STALE_S = 3.5
"""A worker not heard from for this long is left out of the class's counts."""


def _digest(token: str) -> str:
    return hashlib.sha256(token.encode()).hexdigest()


class NoLock:
    """Stands in for the poll file's lock: Redis needs none (each change is atomic)."""

    def describe(self, where: str) -> None:
        """Nothing to write."""

    def release(self) -> None:
        """Nothing to release."""


def prepare_shared_lecture(config: Any, bus: Bus) -> Any:
    """The lecture a worker serves: its polls in Redis, its name chosen by the supervisor."""
    from app.features.lecture.setup import PreparedLecture
    from app.features.lecture.store import default_lecture_name

    store, where = shared_poll_store(config, bus.client, bus.url)
    name = (config.lecture_name or default_lecture_name()).strip()
    summary = store.summary(name)
    resumed = summary if summary is not None and summary.polls > 0 else None
    return PreparedLecture(where, store, NoLock(), name, resumed, None)  # type: ignore[arg-type]


def shared_poll_store(config: Any, client: Any, redis_url: str) -> tuple[Any, str]:
    """The poll store every worker shares, and its name for the notice: the PostgreSQL
    database of ``--db`` if given, else Redis."""
    url = getattr(config, "db_url", None)
    if url:
        from app.cluster.pgstore import PostgresPollStore, shown_url

        return PostgresPollStore(str(url)), f"PostgreSQL {shown_url(str(url))}"
    return RedisPollStore(client), f"Redis {redis_url}"


class SharedPresenterKeys(PresenterKeys):
    """Presenter key and cookie tokens kept in Redis, so every worker knows them.

    The key in Redis wins over the one a worker was started with (after a
    revocation, a restarted worker must not bring the old key back). Tokens this
    worker has seen are cached; a Redis outage keeps those working.
    """

    def __init__(self, key: str, public_port: int, bus: Bus, name: str) -> None:
        super().__init__(key, lambda: public_port)
        self._bus = bus
        self._keys = f"{PREFIX}lecture:{name}:"
        self._local_key = key
        self._known: set[str] = set()
        self._cache_lock = threading.Lock()
        try:
            bus.client.set(self._keys + "key", key, nx=True)
        except Exception as exc:  # Redis away: this worker's key until it is back
            log.warning("could not share the presenter key: %s", exc)

    @property
    def key(self) -> str:
        """The current presenter key (Redis's, or this worker's own without Redis)."""
        try:
            found = self._bus.client.get(self._keys + "key")
        except Exception:
            found = None
        if found:
            self._local_key = found.decode()
        return self._local_key

    def exchange(self, path: str) -> str | None:
        """A new cookie token when ``path`` carries the current key (shared with all)."""
        if not key_matches(path, self.key):
            return None
        token = secrets.token_urlsafe(KEY_BYTES)
        digest = _digest(token)
        with self._cache_lock:
            self._known.add(digest)
        try:
            self._bus.client.sadd(self._keys + "tokens", digest)
        except Exception as exc:
            log.warning("could not share a presenter cookie: %s", exc)
        return token

    def valid(self, token: str | None) -> bool:
        """True for a token any worker handed out and nobody revoked."""
        if not token:
            return False
        digest = _digest(token)
        with self._cache_lock:
            if any(hmac.compare_digest(digest, d) for d in self._known):
                return True
        try:
            shared = bool(self._bus.client.sismember(self._keys + "tokens", digest))
        except Exception:
            return False
        if shared:
            with self._cache_lock:
                self._known.add(digest)
        return shared

    def revoke_others(self, keep: str | None) -> str:
        """A new key for everybody; every token but ``keep`` stops working everywhere."""
        key = new_key()
        kept = _digest(keep) if keep else None
        client = self._bus.client
        try:
            pipe = client.pipeline(transaction=True)
            pipe.set(self._keys + "key", key)
            pipe.delete(self._keys + "tokens")
            if kept is not None:
                pipe.sadd(self._keys + "tokens", kept)
            pipe.execute()
        except Exception as exc:
            log.warning("could not share the revocation: %s", exc)
        self._local_key = key
        self.forget_except(kept)
        return key

    def forget_except(self, kept: str | None) -> None:
        """Drop the cached tokens (another worker revoked them), keeping ``kept``."""
        with self._cache_lock:
            self._known = {kept} if kept is not None and kept in self._known else set()


class ClusterRelay:
    """Carries one worker's lecture events to the others, and theirs to it."""

    def __init__(self, lecture: Any, bus: Bus) -> None:
        self.lecture = lecture
        self.bus = bus
        self.token = uuid.uuid4().hex
        self.channel = f"lecture:{lecture.name}"
        self._snapshot_key = f"lecture:{lecture.name}:snapshot"
        self._mode_key = f"lecture:{lecture.name}:mode"
        self._answers_timer: threading.Timer | None = None
        self._lock = threading.Lock()
        self.received = 0
        self._census_key = f"{PREFIX}lecture:{lecture.name}:census"
        self._others: tuple[int, int, int] = (0, 0, 0)  # the other workers' sums
        self._census_stop = threading.Event()

    def install(self) -> None:
        """Hook into the lecture, load what the class already shows, then listen."""
        lecture = self.lecture
        lecture.relay = self
        lecture.mirror.on_publish = self.snapshot_published
        lecture.polls.on_answer = self.answer_stored
        saved = self.bus.get(self._snapshot_key)
        if saved is not None:
            self._apply_snapshot(saved)
        mode = self.bus.get(self._mode_key)
        if mode in (b"follow", b"explore"):
            lecture.mode = mode.decode()
        self.bus.subscribe(self.channel, self._on_message)
        threading.Thread(target=self._census_loop, name="rdl-census", daemon=True).start()

    def stop(self) -> None:
        """Stop posting this worker's counts, and take them out of the sum."""
        self._census_stop.set()
        try:
            self.bus.client.hdel(self._census_key, self.token)
        except Exception:  # Redis away: the entry goes stale by itself
            pass

    # ------------------------------------------------------------------ census

    def census(self) -> tuple[int, int, int]:
        """(students, following, presenter windows) over every live worker."""
        mine = self.lecture.local_counts()
        others = self._others
        return (mine[0] + others[0], mine[1] + others[1], mine[2] + others[2])

    def _census_loop(self) -> None:
        while not self._census_stop.wait(CENSUS_EVERY_S):
            try:
                changed = self._census_round()
            except Exception as exc:  # Redis away: this worker's own counts meanwhile
                log.debug("census: %s", exc)
                changed = self._others != (0, 0, 0)
                self._others = (0, 0, 0)
            if changed:
                self.lecture.census_changed()

    def _census_round(self) -> bool:
        """Post this worker's counts, read the others'; True if their sum changed."""
        client = self.bus.client
        seconds, micros = client.time()  # Redis's clock: the machines' clocks may differ
        now = float(seconds) + 1e-6 * float(micros)
        mine = self.lecture.local_counts()
        client.hset(self._census_key, self.token, json.dumps([*mine, now]))
        client.expire(self._census_key, 24 * 3600)
        total = [0, 0, 0]
        stale = []
        for field, raw in client.hgetall(self._census_key).items():
            token = field.decode() if isinstance(field, bytes) else str(field)
            if token == self.token:
                continue
            counts = _census_entry(raw)
            if counts is None or now - counts[3] > CENSUS_STALE_S:
                stale.append(field)
                continue
            total[0] += counts[0]
            total[1] += counts[1]
            total[2] += counts[2]
        if stale:
            client.hdel(self._census_key, *stale)
        others = (total[0], total[1], total[2])
        changed = others != self._others
        self._others = others
        return changed

    # ------------------------------------------------------------------ sending

    def _send(self, kind: str, **body: Any) -> None:
        payload = json.dumps({"from": self.token, "kind": kind, **body}).encode()
        self.bus.publish(self.channel, payload)

    def snapshot_published(self, snapshot: LectureSnapshot) -> None:
        """``Mirror.on_publish``: a presenter here moved; the other workers follow."""
        if not isinstance(snapshot.state, ArmState):  # the cli refuses --workers with --arm
            log.warning("a robot room's lecture state is not shared between workers")
            return
        lesson = snapshot.lesson
        body = {
            "state": json.loads(encode_state(snapshot.state)),
            "lesson": None if lesson is None else [lesson.lesson_id, lesson.step],
        }
        data = json.dumps(body).encode()
        self.bus.set(self._snapshot_key, data, 24 * 3600.0)
        self._send("snapshot", snapshot=body)

    def mode_changed(self, mode: str) -> None:
        """``Lecture.set_mode`` here: the whole class, on every worker."""
        self.bus.set(self._mode_key, mode.encode(), 24 * 3600.0)
        self._send("mode", mode=mode)

    def camera_shared(self, view: dict[str, Any]) -> None:
        """``Lecture.share_camera`` here."""
        self._send("camera", view=view)

    def polls_changed(self) -> None:
        """A poll was asked, revealed or closed here."""
        self._send("polls")

    def answer_stored(self) -> None:
        """An answer was stored here: tell the others, at most every ANSWERS_EVERY_S."""
        with self._lock:
            if self._answers_timer is not None:
                return
            self._answers_timer = threading.Timer(ANSWERS_EVERY_S, self._send_answers)
            self._answers_timer.daemon = True
            self._answers_timer.start()

    def _send_answers(self) -> None:
        with self._lock:
            self._answers_timer = None
        self._send("answers")

    def presenters_revoked(self, kept_token: str | None) -> None:
        """Revocation here: the other workers drop their presenters too."""
        self._send("revoked", kept=None if kept_token is None else _digest(kept_token))

    # ------------------------------------------------------------------ receiving

    def _on_message(self, payload: bytes) -> None:
        if len(payload) > MAX_MESSAGE_BYTES:
            return
        try:
            message = json.loads(payload)
        except (ValueError, RecursionError):
            return
        if not isinstance(message, dict) or message.get("from") == self.token:
            return
        self.received += 1
        kind = message.get("kind")
        lecture = self.lecture
        if kind == "snapshot" and isinstance(message.get("snapshot"), dict):
            self._apply_snapshot(json.dumps(message["snapshot"]).encode())
        elif kind == "mode" and message.get("mode") in ("follow", "explore"):
            lecture.set_mode(message["mode"], relay=False)
        elif kind == "camera":
            view = _camera_view(message.get("view"))
            if view is not None:
                lecture.share_view(view)
        elif kind == "polls":
            lecture.polls.reload()
        elif kind == "answers":
            lecture.polls.answers_changed()
        elif kind == "revoked":
            kept = message.get("kept")
            keys = lecture.keys
            if isinstance(keys, SharedPresenterKeys):
                keys.forget_except(kept if isinstance(kept, str) else None)
            lecture.drop_presenters_without_rights()

    def _apply_snapshot(self, data: bytes) -> None:
        try:
            body = json.loads(data)
        except (ValueError, RecursionError):
            return
        if not isinstance(body, dict):
            return
        state = decode_state(json.dumps(body.get("state")).encode())
        if state is None:
            return
        lesson_raw = body.get("lesson")
        lesson: LessonPosition | None = None
        if (
            isinstance(lesson_raw, list)
            and len(lesson_raw) == 2
            and isinstance(lesson_raw[0], str)
            and len(lesson_raw[0]) <= 200
            and isinstance(lesson_raw[1], int)
            and 0 <= lesson_raw[1] < 10_000
        ):
            lesson = LessonPosition(lesson_raw[0], lesson_raw[1])
        self.lecture.mirror.publish(state, lesson, source=None)


_CAMERA_KEYS = ("position", "look_at", "up_direction")


def _camera_view(raw: Any) -> dict[str, Any] | None:
    import math

    if not isinstance(raw, dict):
        return None
    try:
        view = {key: tuple(float(x) for x in raw[key]) for key in _CAMERA_KEYS}
        fov = float(raw["fov"])
    except (KeyError, TypeError, ValueError):
        return None
    if any(len(v) != 3 or not all(math.isfinite(x) for x in v) for v in view.values()):
        return None
    if not 0.01 < fov < 3.0:
        return None
    return {**view, "fov": fov}


def presenter_key_from_env() -> str | None:
    """The key the supervisor handed this worker, if any."""
    key = os.environ.get(KEY_ENV)
    return key if key else None


def _census_entry(raw: Any) -> tuple[int, int, int, float] | None:
    """[students, following, presenters, time] as another worker posted it, checked."""
    if not isinstance(raw, (bytes, str)) or len(raw) > 200:
        return None
    try:
        value = json.loads(raw)
    except (ValueError, RecursionError):
        return None
    if not (isinstance(value, list) and len(value) == 4):
        return None
    *counts, at = value
    if not all(type(c) is int and 0 <= c < 1_000_000 for c in counts):
        return None
    if not isinstance(at, (int, float)) or isinstance(at, bool):
        return None
    return (counts[0], counts[1], counts[2], float(at))
