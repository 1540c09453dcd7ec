"""What a student's browser gets in a lecture: a follow banner and the poll card.

Both sit at the top of the student's own control panel (``order`` below every other
widget), so they are visible whatever tab is open. The student session is
otherwise the ordinary one: the mirror changes it through ``Session.set_state``.

Kept small on purpose, because a lecture hall means a couple of hundred of these:
two HTML elements, one button and one button group per student, created once and
afterwards only changed when the follow state or the poll changes.

Test hooks: ``data-testid="lecture-status"`` (``data-following`` is 1 or 0) and
``data-testid="poll-card"`` (``data-poll``, ``data-answer``, ``data-revealed``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from app.lecture.mirror import Follower

if TYPE_CHECKING:
    from app.lecture.lecture import Lecture
    from app.lecture.polls import PollView

__all__ = ["FOLLOW_LABEL", "STUDENT_CSS", "UNFOLLOW_LABEL", "StudentPanel"]

FOLLOW_LABEL = "Follow the presenter"
UNFOLLOW_LABEL = "Explore on my own"
_ORDER = -1000.0  # before every widget of the ordinary panel

STUDENT_CSS = """<style>
.rdl-lec{font-size:0.88rem;line-height:1.35;padding:6px 10px;margin:0 0 2px 0;border-radius:4px}
.rdl-lec[data-following="1"]{background:#e7f0fa;border-left:4px solid #0072B2;color:#0a2f4f}
.rdl-lec[data-following="0"]{background:#fff4e0;border-left:4px solid #E69F00;color:#4a3000}
.rdl-lec b{font-weight:700}
</style>"""


def _status_html(following: bool, exploring_class: bool) -> str:
    if following:
        body = "<b>Following the presenter.</b> Your screen shows what the presenter shows."
    elif exploring_class:
        body = "<b>Explore freely.</b> The presenter has let the class explore on its own."
    else:
        body = (
            "<b>Exploring on your own.</b> The presenter's changes do not reach you "
            "until you follow again."
        )
    flag = "1" if following else "0"
    return f'<div class="rdl-lec" data-testid="lecture-status" data-following="{flag}">{body}</div>'


class StudentPanel:
    """The lecture widgets of one student and its ``Follower`` in the mirror."""

    def __init__(self, lecture: Lecture, session: Any) -> None:
        self.lecture = lecture
        self.session = session
        self.follower = Follower(
            session, apply_lesson=lecture.apply_lesson, on_change=self._on_follow_change
        )
        gui = session.gui
        with session.lock, session.batch():
            gui.add_html(STUDENT_CSS, order=_ORDER)
            self.status = gui.add_html(_status_html(True, False), order=_ORDER + 0.1)
            self.button = gui.add_button(UNFOLLOW_LABEL, order=_ORDER + 0.2)
            self.poll: PollView = lecture.polls.student_view(session, order=_ORDER + 0.3)
        self.button.on_click(self._on_button)
        self.own_uuids = frozenset({self.button._impl.uuid, *self.poll.input_uuids})
        """Widgets of the lecture itself: pressing them is not "touching" the arm."""

    # ------------------------------------------------------------------ events

    def _on_button(self, _event: Any) -> None:
        self.lecture.set_following(self, not self.follower.following)

    def _on_follow_change(self, following: bool) -> None:
        # Called under the session lock whenever the follow flag flips.
        self.refresh()

    def refresh(self) -> None:
        """Redraw the banner from the follow flag and the class mode."""
        following = self.follower.following
        with self.session.batch():
            self.status.content = _status_html(following, self.lecture.mode == "explore")
            self.button.label = UNFOLLOW_LABEL if following else FOLLOW_LABEL

    def input(self, uuid: str) -> None:
        """The student's browser changed widget ``uuid``: detach unless it is ours."""
        if uuid not in self.own_uuids and self.follower.following:
            self.lecture.detach_on_touch(self)

    # ------------------------------------------------------------------ view

    def update(self, state: Any, derived: Any, previous: Any) -> None:
        """Session view hook: a change made while following, but not by the mirror.

        (A feature restoring a saved position, for example.) The presenter stays in
        charge: the follower is given the presenter's state again.
        """
        follower = self.follower
        if follower.following and not follower.mirroring and previous is not None:
            self.lecture.resync(follower)

    def close(self) -> None:
        """The browser left."""
        self.lecture.leave(self)
