"""The mirror: the presenter's state copied into every following student's session.

The presenter publishes a ``LectureSnapshot`` (arm state and lesson position) each
time its own session changes. One worker thread brings the followers up to date:

- it always applies the *newest* snapshot, so a follower that fell behind skips
  the states it missed instead of replaying them (coalescing: the cost of a burst
  of presenter changes is bounded by the number of followers, not of changes);
- the followers that are furthest behind go first, so no student is always last;
- each follower is changed through its session's ordinary path
  (``Session.set_state``), so its scene, sliders and panels agree with each other
  and it can detach from exactly what it was shown; a state change goes out as one
  pre-encoded window (``Session.one_window``, app/viser_compat/window.py);
- the next follower is drawn while the previous one's window is written, and not
  before the one before that has gone out, so the event loop never falls behind.

Nothing here imports viser; ``Follower`` only needs a session-like object.
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time
from collections.abc import Callable
from contextlib import AbstractContextManager
from dataclasses import dataclass
from typing import Any, Protocol

from app.features.robot.model import RobotState
from app.state import ArmState, LessonPosition

__all__ = ["Follower", "LectureSnapshot", "LessonPosition", "Mirror", "MirroredState"]

MirroredState = ArmState | RobotState
"""What a lecture mirrors: the 2-link house's state, or a robot room's (``--lecture
--arm NAME``): both immutable, compared with ``==``, set through ``set_state``."""

log = logging.getLogger(__name__)

SEND_WAIT_S = 0.05
"""The longest the mirror waits for one follower's window to go out (a slow socket)."""
SEND_POLL_S = 0.0002


@dataclass(frozen=True)
class LectureSnapshot:
    """What followers mirror: the presenter's arm state and lesson position.

    ``version`` grows by one with every published change; ``source`` is the client
    id of the presenter window that published it (None for the initial state).
    """

    state: MirroredState
    lesson: LessonPosition | None
    version: int
    source: int | None = None


class MirrorPage(Protocol):
    """What the mirror needs of a page: the 2-link house's ``Session`` or a robot room."""

    lock: Any
    closed: bool
    client: Any

    def batch(self) -> AbstractContextManager[None]: ...

    def set_state(self, state: Any) -> object: ...


class Follower:
    """One mirrored session: whether it follows, and what it was last given.

    ``apply_lesson(session, position)`` moves the session's lesson tab to
    ``position`` (None: no lesson open). ``on_change(following)`` runs, under the session lock, when
    the follow flag flips (to redraw the student's banner). ``personalise(session,
    state)``, if set, gives the state this session is to draw for the presenter's
    ``state``: the arm and the view are the presenter's, but what belongs to the
    student (whether their own lesson exercise still hides the torque numbers) is
    the student's.
    """

    def __init__(
        self,
        session: MirrorPage,
        *,
        apply_lesson: Callable[[Any, LessonPosition | None], None] | None = None,
        on_change: Callable[[bool], None] | None = None,
    ) -> None:
        self.session = session
        self.following = True
        self.applied_version = -1
        self.mirroring = False
        """True while the mirror itself changes the session (not the student)."""
        self._apply_lesson = apply_lesson
        self._on_change = on_change
        self.personalise: Callable[[Any, Any], Any] | None = None
        self._lesson: LessonPosition | bool | None = False  # False: never applied

    @property
    def client_id(self) -> int:
        """The viser client id of the session."""
        return int(self.session.client.client_id)

    def wants(self, snapshot: LectureSnapshot | None) -> bool:
        """True when the follower follows and has not yet been given ``snapshot``."""
        return (
            snapshot is not None
            and self.following
            and self.applied_version < snapshot.version
            and not self.session.closed
        )

    def apply(self, snapshot: LectureSnapshot) -> bool:
        """Bring the session to ``snapshot`` (lesson step first, then the state).

        Returns False when the follower stopped following or closed meanwhile.
        """
        session = self.session
        with session.lock:
            if not self.following or session.closed:
                return False
            self.mirroring = True
            try:
                lesson = snapshot.lesson
                if lesson != self._lesson and self._apply_lesson is not None:
                    # A step change redraws the lesson panel too: one message for both.
                    with session.batch():
                        self._apply_lesson(session, lesson)
                        self._lesson = lesson
                        session.set_state(self._own(snapshot.state))
                else:
                    window = getattr(session, "one_window", None)
                    with window() if callable(window) else contextlib.nullcontext():
                        session.set_state(self._own(snapshot.state))  # one redraw, one window
            finally:
                self.mirroring = False
            self.applied_version = snapshot.version
            return True

    def _own(self, state: MirroredState) -> MirroredState:
        """The presenter's ``state`` as this session draws it (see ``personalise``)."""
        personalise = self.personalise
        return state if personalise is None else personalise(self.session, state)

    def wait_sent(self, timeout_s: float) -> None:
        """Wait (at most ``timeout_s``) until the session's queued messages have gone out."""
        wait = getattr(self.session, "wait_sent", None)
        if callable(wait):
            wait(timeout_s, SEND_POLL_S)
            return
        check = getattr(self.session, "has_unsent", None)
        if not callable(check):
            return
        deadline = time.perf_counter() + timeout_s
        while check() and time.perf_counter() < deadline:
            time.sleep(SEND_POLL_S)

    def set_following(self, following: bool) -> bool:
        """Follow or detach; returns True when that changed something."""
        with self.session.lock:
            if self.following == following:
                return False
            self.following = following
            if following:
                self.applied_version = -1  # take the presenter's state at once
                self._lesson = False
            if self._on_change is not None:
                self._on_change(following)
            return True

    def forget_lesson(self) -> None:
        """Apply the lesson position again with the next snapshot."""
        self._lesson = False


class Mirror:
    """The worker that applies the newest snapshot to every follower that lags."""

    def __init__(self, snapshot: LectureSnapshot) -> None:
        self._cond = threading.Condition()
        self._snapshot = snapshot
        self._followers: dict[int, Follower] = {}
        self._stopped = False
        self._thread = threading.Thread(target=self._run, name="rdl-lecture-mirror", daemon=True)
        self.applied = 0
        """Follower updates made so far (for tests and the benchmark)."""
        self.on_publish: Callable[[LectureSnapshot], None] | None = None
        """Called with each new snapshot a presenter of this process published (a
        ``source`` that is not None), outside the lock: other workers mirror it too
        (app.cluster.lecture)."""
        self.apply_wall_s = 0.0
        self.apply_cpu_s = 0.0
        """Time spent in follower updates: wall clock and this thread's CPU."""

    def start(self) -> None:
        """Start the worker thread."""
        self._thread.start()

    def stop(self) -> None:
        """Stop the worker thread (it finishes the follower it is updating)."""
        with self._cond:
            self._stopped = True
            self._cond.notify_all()
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)

    @property
    def snapshot(self) -> LectureSnapshot:
        """The newest published snapshot."""
        with self._cond:
            return self._snapshot

    def publish(
        self,
        state: MirroredState | None = None,
        lesson: LessonPosition | bool | None = False,
        *,
        source: int | None = None,
    ) -> LectureSnapshot:
        """A new snapshot with ``state`` and/or ``lesson`` changed (``False`` = keep).

        Publishing what is already there changes nothing and returns the old snapshot.
        """
        with self._cond:
            old = self._snapshot
            new_state = old.state if state is None else state
            new_lesson = old.lesson if lesson is False else lesson
            if isinstance(new_state, ArmState) and new_state.lesson != new_lesson:
                # the 2-link house's state carries its lesson step: one value, not two
                new_state = new_state.replace(lesson=new_lesson)
            if new_state == old.state and new_lesson == old.lesson:
                return old
            assert new_lesson is None or isinstance(new_lesson, LessonPosition)
            self._snapshot = LectureSnapshot(new_state, new_lesson, old.version + 1, source)
            self._cond.notify_all()
            new = self._snapshot
        hook = self.on_publish
        if hook is not None and source is not None:
            hook(new)
        return new

    def add(self, follower: Follower) -> None:
        """Start mirroring into ``follower`` (it gets the current snapshot at once)."""
        with self._cond:
            self._followers[follower.client_id] = follower
            self._cond.notify_all()

    def remove(self, follower: Follower) -> None:
        """Stop mirroring into ``follower``."""
        with self._cond:
            if self._followers.get(follower.client_id) is follower:
                del self._followers[follower.client_id]

    def poke(self) -> None:
        """Wake the worker (a follower started following again)."""
        with self._cond:
            self._cond.notify_all()

    def stats(self) -> str:
        """One line: follower updates so far and their mean wall and CPU time."""
        n = self.applied
        if n == 0:
            return "lecture mirror: no follower updates yet"
        return (
            f"lecture mirror: {n} follower updates, {1e3 * self.apply_wall_s / n:.4f} ms wall "
            f"and {1e3 * self.apply_cpu_s / n:.4f} ms CPU each"
        )

    def followers(self) -> list[Follower]:
        """The followers known now (following or not)."""
        with self._cond:
            return list(self._followers.values())

    def _stale(self) -> list[Follower]:
        snapshot = self._snapshot
        return [f for f in self._followers.values() if f.wants(snapshot)]

    def _run(self) -> None:
        while self._sweep():
            pass

    def _sweep(self) -> bool:
        """Wait for followers that lag, bring each up to date; False once stopped.

        A method of its own so that no follower outlives a sweep in a local variable
        of the waiting thread (a student who left must be freed).
        """
        with self._cond:
            stale = self._stale()
            while not stale and not self._stopped:
                self._cond.wait()
                stale = self._stale()
            if self._stopped:
                return False
        stale.sort(key=lambda f: f.applied_version)
        sending: Follower | None = None  # drawn, its window possibly still on the way
        for follower in stale:
            with self._cond:
                if self._stopped:
                    return False
                snapshot = self._snapshot  # the newest, not the one we woke for
            if not follower.wants(snapshot):
                continue
            wall, cpu = time.perf_counter(), time.thread_time()
            try:
                if follower.apply(snapshot):
                    self.applied += 1
                    self.apply_wall_s += time.perf_counter() - wall
                    self.apply_cpu_s += time.thread_time() - cpu
            except Exception:  # one broken session must not stop the lecture
                log.exception("mirroring into client %s failed", follower.client_id)
                follower.applied_version = snapshot.version
            # Let viser's event loop send the previous follower's window before drawing
            # the next one (it writes this one meanwhile). Otherwise windows pile up, and
            # the loop works through a batch of hundreds of them before it reads the
            # presenter's next message (measured at N = 200: half a second of sweep
            # latency, plus 120 ms before a presenter change was even published).
            if sending is not None:
                sending.wait_sent(SEND_WAIT_S)
            sending = follower
        if sending is not None:
            sending.wait_sent(SEND_WAIT_S)
        return True
