"""The mirror worker without viser: newest state wins, stalest follower first, detach."""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Iterator
from typing import Any

import pytest

from app.features.lecture.mirror import Follower, LectureSnapshot, LessonPosition, Mirror
from app.state import ArmState


class FakeSession:
    """What the mirror uses of a Session: lock, closed, client id, set_state, batch."""

    def __init__(self, client_id: int, *, delay: float = 0.0, fail: bool = False) -> None:
        self.lock = threading.RLock()
        self.closed = False
        self.client = type("Client", (), {"client_id": client_id})()
        self.state = ArmState.default()
        self.applied: list[ArmState] = []
        self.delay = delay
        self.fail = fail

    def set_state(self, state: ArmState) -> bool:
        if self.fail:
            raise RuntimeError("a broken view")
        time.sleep(self.delay)
        changed = state != self.state
        self.state = state
        self.applied.append(state)
        return changed

    @contextlib.contextmanager
    def batch(self) -> Iterator[None]:
        with self.lock:
            yield


def state_at(q1: float) -> ArmState:
    return ArmState.default().with_joint("q1", q1)


@pytest.fixture
def mirror() -> Iterator[Mirror]:
    m = Mirror(LectureSnapshot(ArmState.default(), None, 0))
    m.start()
    yield m
    m.stop()


def wait_until(condition: Any, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.005)


def test_a_new_follower_gets_the_current_state_at_once(mirror: Mirror) -> None:
    mirror.publish(state_at(0.7))
    session = FakeSession(1)
    mirror.add(Follower(session))
    wait_until(lambda: session.state == state_at(0.7))


def test_a_lagging_follower_skips_to_the_newest_state(mirror: Mirror) -> None:
    slow = FakeSession(1, delay=0.05)
    follower = Follower(slow)
    mirror.add(follower)
    wait_until(lambda: follower.applied_version == 0)
    for k in range(1, 41):
        mirror.publish(state_at(0.01 * k))
    wait_until(lambda: slow.state == state_at(0.40))
    assert len(slow.applied) < 10  # 40 changes, only a few redraws
    assert slow.applied[-1] == state_at(0.40)
    assert follower.applied_version == mirror.snapshot.version


def test_the_stalest_follower_is_served_first() -> None:
    mirror = Mirror(LectureSnapshot(ArmState.default(), None, 0))  # swept by hand below
    order: list[int] = []
    sessions = [FakeSession(i) for i in range(3)]
    followers = [Follower(s) for s in sessions]
    for f in followers:
        mirror.add(f)
    for k in range(1, 6):
        mirror.publish(state_at(0.1 * k))  # version 5
    followers[0].applied_version = 4  # nearly up to date
    followers[1].applied_version = 2
    followers[2].applied_version = -1  # never updated
    original = Follower.apply

    def spy(self: Follower, snapshot: LectureSnapshot) -> bool:
        order.append(self.client_id)
        return original(self, snapshot)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Follower, "apply", spy)
        assert mirror._sweep()
    assert order == [2, 1, 0]
    assert all(s.state == state_at(0.5) for s in sessions)


def test_detached_followers_are_left_alone_and_refollow_catches_up(mirror: Mirror) -> None:
    session = FakeSession(1)
    flips: list[bool] = []
    follower = Follower(session, on_change=flips.append)
    mirror.add(follower)
    wait_until(lambda: follower.applied_version == 0)
    assert follower.set_following(False)
    assert not follower.set_following(False)  # no change, no callback
    mirror.publish(state_at(0.3))
    mirror.publish(state_at(0.4))
    time.sleep(0.1)
    assert session.state == ArmState.default()
    assert follower.set_following(True)
    mirror.poke()
    wait_until(lambda: session.state == state_at(0.4))
    assert flips == [False, True]


def test_lesson_positions_are_applied_only_when_they_change(mirror: Mirror) -> None:
    calls: list[LessonPosition | None] = []
    session = FakeSession(1)
    follower = Follower(session, apply_lesson=lambda _s, pos: calls.append(pos))
    mirror.add(follower)
    wait_until(lambda: follower.applied_version == 0)
    step = LessonPosition("02_newton_euler", 3)
    mirror.publish(state_at(0.1), step)
    mirror.publish(state_at(0.2), step)
    # the 2-link state carries the step (ArmState.lesson): the snapshot's one value
    assert mirror.snapshot.state == state_at(0.2).replace(lesson=step)
    wait_until(lambda: session.state == state_at(0.2).replace(lesson=step))
    assert calls == [None, step]
    follower.forget_lesson()
    mirror.publish(state_at(0.3))  # the step is kept
    wait_until(lambda: session.state == state_at(0.3).replace(lesson=step))
    assert calls == [None, step, step]
    mirror.publish(state_at(0.3), None)  # the presenter left the lesson
    wait_until(lambda: session.state == state_at(0.3))
    assert calls == [None, step, step, None]


def test_publishing_the_same_thing_twice_is_one_version(mirror: Mirror) -> None:
    first = mirror.publish(state_at(0.5))
    assert mirror.publish(state_at(0.5)) is first
    assert mirror.publish(lesson=None) is first
    assert mirror.publish(lesson=LessonPosition("x", 0)).version == first.version + 1


def test_one_broken_session_does_not_stop_the_others(mirror: Mirror) -> None:
    broken, fine = FakeSession(1, fail=True), FakeSession(2)
    mirror.add(Follower(broken))
    mirror.add(Follower(fine))
    mirror.publish(state_at(0.9))
    wait_until(lambda: fine.state == state_at(0.9))
    mirror.publish(state_at(1.1))
    wait_until(lambda: fine.state == state_at(1.1))


def test_closed_and_removed_followers_are_skipped(mirror: Mirror) -> None:
    gone, removed = FakeSession(1), FakeSession(2)
    f_removed = Follower(removed)
    mirror.add(Follower(gone))
    mirror.add(f_removed)
    wait_until(lambda: len(gone.applied) == 1 and len(removed.applied) == 1)
    gone.closed = True
    mirror.remove(f_removed)
    mirror.publish(state_at(0.25))
    time.sleep(0.1)
    assert len(gone.applied) == 1 and len(removed.applied) == 1
    assert mirror.followers() == [next(f for f in mirror.followers())]


class QueueingSession(FakeSession):
    """A session whose messages take a few looks to leave the server."""

    def __init__(self, client_id: int, looks_until_sent: int) -> None:
        super().__init__(client_id)
        self.looks_until_sent = looks_until_sent
        self.looks = 0
        self.drawn_while_queued = 0

    def set_state(self, state: ArmState) -> bool:
        if self.looks < self.looks_until_sent:
            self.drawn_while_queued += 1
        self.looks = 0  # a new redraw queues new messages
        return super().set_state(state)

    def has_unsent(self) -> bool:
        self.looks += 1
        return self.looks <= self.looks_until_sent


def test_the_mirror_waits_for_each_followers_window_before_the_next(mirror: Mirror) -> None:
    sessions = [QueueingSession(k, looks_until_sent=3) for k in range(4)]
    for session in sessions:
        mirror.add(Follower(session))
    for k in range(1, 6):
        mirror.publish(state_at(0.1 * k))
    final = state_at(0.5)
    wait_until(lambda: all(s.applied and s.applied[-1] == final for s in sessions))
    # the mirror keeps looking until the last window has left (the fourth look)
    wait_until(lambda: all(s.looks > 3 for s in sessions))
    for session in sessions:
        # every redraw after the first found the previous one sent
        assert session.drawn_while_queued <= 1


def test_the_mirror_draws_the_next_follower_while_one_window_is_on_the_way(
    mirror: Mirror,
) -> None:
    """Pipelined by one: drawing follower k+1 waits for k-1's window, not for k's."""
    sessions = [QueueingSession(k, looks_until_sent=3) for k in range(6)]
    in_flight: list[int] = []

    def unsent_others(me: QueueingSession) -> int:
        return sum(1 for s in sessions if s is not me and s.applied and s.looks < 3)

    for session in sessions:
        draw = session.set_state

        def watched(state: ArmState, me: QueueingSession = session, draw: Any = draw) -> bool:
            in_flight.append(unsent_others(me))
            return bool(draw(state))

        session.set_state = watched  # type: ignore[method-assign]
        mirror.add(Follower(session))
    for k in range(1, 4):
        mirror.publish(state_at(0.1 * k))
    final = state_at(0.1 * 3)
    wait_until(lambda: all(s.applied and s.applied[-1] == final for s in sessions))
    assert max(in_flight) <= 1  # never more than the previous follower's window
    assert 1 in in_flight  # and the mirror did draw while one was on the way


def test_wait_sent_gives_up_on_a_socket_that_never_drains() -> None:
    class Stuck(FakeSession):
        looks = 0

        def has_unsent(self) -> bool:
            self.looks += 1
            return True

    session = Stuck(7)
    Follower(session).wait_sent(0.01)
    assert session.looks >= 2  # it looked, slept, looked again, then returned


def test_a_follower_draws_the_presenters_state_with_its_own_options(mirror: Mirror) -> None:
    """``personalise`` keeps what is the student's (here a view option) while the arm
    is the presenter's."""
    session = FakeSession(41)
    follower = Follower(session)

    def own(s: Any, state: ArmState) -> ArmState:
        assert s is session
        return state.replace(view=state.view.with_option("values.hidden", False))

    follower.personalise = own
    presenter = state_at(0.7).replace(
        view=ArmState.default().view.with_option("values.hidden", True)
    )
    mirror.add(follower)
    mirror.publish(presenter)
    wait_until(lambda: bool(session.applied) and session.applied[-1].q == presenter.q)
    drawn = session.applied[-1]
    assert drawn.q == presenter.q and drawn.params == presenter.params
    assert drawn.view.option("values.hidden", None) is False
