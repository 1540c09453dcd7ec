"""The lecture's link to the lessons feature (``app.features.lessons.tab``), if it is installed.

The lecture mirrors *where* the presenter is in the lessons (lesson id and step);
the lessons tab of each browser does the rest (text, exercise, preset). Only the
tab's public names are used: ``tab_of(session)``, and on a tab ``lesson``,
``step_index``, ``active``, ``lessons``, ``open_lesson(lesson, step)``,
``go_to(step)``, ``explore()``, ``refresh_hold()``, ``personal_state(state)``,
``pose_own_arm()``, ``answer_uuids`` and ``count_poll_answer(lesson, step, index)``.
Without the lessons feature every function here does nothing and the lecture
mirrors the arm alone.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from typing import Any

from app.features.lecture.mirror import LessonPosition
from app.protocols import LabAPI, SessionAPI
from app.state import ArmState

__all__ = [
    "after_poll",
    "answer_uuids",
    "apply_position",
    "catalogue_lessons",
    "personal_state",
    "pose_own_arm",
    "position_in",
    "position_of",
    "refresh_hold",
    "tab_for",
]

log = logging.getLogger(__name__)


def tab_for(session: SessionAPI) -> Any:
    """The session's lesson tab, or None."""
    try:
        from app.features.lessons.tab import tab_of
    except ImportError:
        return None
    try:
        return tab_of(session)
    except Exception:  # a tab that is still being built
        return None


def position_in(state: Any) -> LessonPosition | None:
    """The lesson step a state carries (``ArmState.lesson``); None for a robot room's
    state, whose page a lecture does not move through the lessons."""
    return state.lesson if isinstance(state, ArmState) else None


def position_of(session: SessionAPI) -> LessonPosition | None:
    """Where the session is in the lessons (its state says): None when no lesson is open."""
    return position_in(session.state)


def apply_position(session: SessionAPI, position: LessonPosition | None) -> None:
    """Open ``position`` in the session's lesson tab (None closes the lesson panel)."""
    tab = tab_for(session)
    if tab is None:
        return
    if position is None:
        if getattr(tab, "active", False):
            tab.explore()
        return
    if position_of(session) == position:
        return
    lesson = next(
        (x for x in getattr(tab, "lessons", ()) if x.lesson_id == position.lesson_id), None
    )
    if lesson is None:
        log.warning("lesson %s is not loaded here", position.lesson_id)
        return
    current = getattr(tab, "lesson", None)
    if getattr(tab, "active", False) and current is not None and current is lesson:
        tab.go_to(position.step)
    else:
        tab.open_lesson(lesson, position.step)


def refresh_hold(session: SessionAPI) -> None:
    """Let the session's lesson tab re-read ``app.exercise_hold`` (a poll changed)."""
    tab = tab_for(session)
    refresh = getattr(tab, "refresh_hold", None)
    if callable(refresh):
        refresh()


def after_poll(session: SessionAPI, poll: Any, answer_of: Callable[[int, str], int | None]) -> None:
    """A poll changed: once it is revealed, a lesson-step poll's answer counts as the
    student's answer to that step; then the tab re-reads the hold.

    ``answer_of(poll_id, student_id)`` is the student's stored poll answer (an
    option index) or None. A poll closed without a reveal counts nothing: the step
    is left as it was before the poll.
    """
    from app.features.lecture.polls import lesson_step

    tab = tab_for(session)
    if tab is None:
        return
    asked = lesson_step(poll) if poll is not None and poll.revealed else None
    sid = getattr(tab, "student_id", None)
    count = getattr(tab, "count_poll_answer", None)
    if asked is not None and sid and callable(count):
        index = answer_of(poll.poll_id, str(sid))
        if index is not None:
            count(asked[0], asked[1], int(index))
    refresh_hold(session)


def personal_state(session: SessionAPI, state: ArmState) -> ArmState:
    """The presenter's ``state`` as this student draws it (their own lesson view options).
    Without a lesson tab the page shows no lesson step, and its state says so."""
    tab = tab_for(session)
    own = getattr(tab, "personal_state", None)
    if callable(own):
        return own(state)
    return state.replace(lesson=None) if isinstance(state, ArmState) else state


def answer_uuids(session: SessionAPI) -> frozenset[str]:
    """The uuids of the session's exercise widgets (answering is not leaving the presenter)."""
    tab = tab_for(session)
    try:
        return frozenset(getattr(tab, "answer_uuids", frozenset()))
    except AttributeError:  # a tab still being built
        return frozenset()


def pose_own_arm(session: SessionAPI) -> None:
    """The student explores now: an open randomised exercise moves to their own arm."""
    tab = tab_for(session)
    pose = getattr(tab, "pose_own_arm", None)
    if callable(pose):
        pose()


def catalogue_lessons(app: LabAPI) -> Sequence[Any]:
    """The lessons the app loaded (the lessons feature's catalogue), else loaded here."""
    catalogue = getattr(app, "lessons", None)
    lessons = getattr(catalogue, "lessons", None)
    if lessons is not None:
        return tuple(lessons)
    try:
        from app.features.lessons import load_all
        from app.resources import data_dir

        lessons, _errors = load_all(data_dir("lessons"))
    except Exception as exc:
        log.warning("no lesson questions for polls: %s", exc)
        return ()
    return tuple(lessons)
