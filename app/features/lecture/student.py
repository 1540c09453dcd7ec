"""What a student's browser gets in a lecture: a follow banner and the poll card.

Both sit at the top of the student's own control panel (``order`` below every other
widget), so they are visible whatever tab is open. The student session is
otherwise the ordinary one: the mirror changes it through ``Session.set_state``.

Kept small on purpose, because a lecture hall means a couple of hundred of these:
two HTML elements, one button and one button group per student, created once and
afterwards only changed when the follow state or the poll changes.

With ``--sign-in`` a student also gets a text field ("Name or student number"), a
"Sign in" button and a line saying under which name their answers are kept. The
name is checked on the server (``app.features.lecture.identity.check_sign_in``), escaped
wherever it is shown, and stored per browser id and lecture, so a reload shows it
again and the CSV export carries it.

Test hooks: ``data-testid="lecture-status"`` (``data-following`` is 1 or 0),
``data-testid="poll-card"`` (``data-poll``, ``data-answer``, ``data-revealed``) and
``data-testid="sign-in-status"`` (``data-signed-in`` 1/0, ``data-error`` 1/0).
"""

from __future__ import annotations

import html
import logging
from typing import TYPE_CHECKING, Any

from app.features.lecture.identity import IdentityRefused, check_sign_in
from app.features.lecture.mirror import Follower
from app.protocols import SessionAPI
from app.viser_compat import handle_uuid

if TYPE_CHECKING:
    from app.features.lecture.lecture import Lecture
    from app.features.lecture.polls import PollView

__all__ = [
    "FOLLOW_LABEL",
    "SIGN_IN_BUTTON",
    "SIGN_IN_LABEL",
    "STUDENT_CSS",
    "UNFOLLOW_LABEL",
    "StudentPanel",
]

log = logging.getLogger(__name__)

FOLLOW_LABEL = "Follow the presenter"
UNFOLLOW_LABEL = "Explore on my own"
SIGN_IN_LABEL = "Name or student number"
SIGN_IN_BUTTON = "Sign in"
_ORDER = -1000.0  # before every widget of the ordinary panel

STUDENT_CSS = """<style>
.rdl-lec{font-size:0.88rem;line-height:1.35;padding:6px 10px;margin:0 0 2px 0;border-radius:4px}
.rdl-lec[data-following="1"]{background:#e7f0fa;border-left:4px solid #0072B2;color:#0a2f4f}
.rdl-lec[data-following="0"]{background:#fff4e0;border-left:4px solid #E69F00;color:#4a3000}
.rdl-lec b{font-weight:700}
.rdl-sign{font-size:0.85rem;padding:2px 10px;color:#333}
.rdl-sign[data-error="1"]{color:#9b1c1c}
</style>"""


def _sign_in_html(name: str | None, error: str | None = None) -> str:
    """The sign-in line; ``name`` and ``error`` are escaped here."""
    if error is not None:
        body, flag, bad = html.escape(error), "1" if name else "0", "1"
        if name:
            body += f" (still signed in as <b>{html.escape(name)}</b>)"
    elif name:
        body, flag, bad = f"Your answers are kept as <b>{html.escape(name)}</b>.", "1", "0"
    else:
        body = "Not signed in: type your name or student number and press Sign in."
        flag, bad = "0", "0"
    return (
        f'<div class="rdl-sign" data-testid="sign-in-status" data-signed-in="{flag}" '
        f'data-error="{bad}">{body}</div>'
    )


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

    def __init__(self, lecture: Lecture, session: SessionAPI) -> None:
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
            self.sign_in_text: Any = None
            self.sign_in_name: str | None = None
            sign_in_uuids: tuple[str, ...] = ()
            if getattr(lecture.app.config, "lecture_sign_in", False):
                self.sign_in_text = gui.add_text(
                    SIGN_IN_LABEL, initial_value="", order=_ORDER + 0.21
                )
                self.sign_in_button = gui.add_button(SIGN_IN_BUTTON, order=_ORDER + 0.22)
                self.sign_in_status = gui.add_html(_sign_in_html(None), order=_ORDER + 0.23)
                self.sign_in_button.on_click(self._on_sign_in)
                sign_in_uuids = (handle_uuid(self.sign_in_text), handle_uuid(self.sign_in_button))
            self.poll: PollView = lecture.polls.student_view(session, order=_ORDER + 0.3)
        self.button.on_click(self._on_button)
        self.own_uuids = frozenset(
            {handle_uuid(self.button), *self.poll.input_uuids, *sign_in_uuids}
        )
        """Widgets of the lecture itself: pressing them is not "touching" the arm."""
        if self.sign_in_text is not None:
            lecture._submit(self._show_known_sign_in)

    # ------------------------------------------------------------------ events

    def _on_button(self, _event: Any) -> None:
        self.lecture.set_following(self, not self.follower.following)

    def _on_sign_in(self, _event: Any) -> None:
        """The student pressed "Sign in" (runs on viser's worker threads)."""
        text = self.sign_in_text.value
        name, why = check_sign_in(text)
        if name is None:
            self._show_sign_in(self.sign_in_name, why)
            return
        try:
            sid = self.lecture.identify(self.session)
        except IdentityRefused as exc:
            self._show_sign_in(self.sign_in_name, str(exc))
            return
        self.lecture.store.sign_in(self.lecture.polls.lecture_id, sid, name)
        self.sign_in_name = name
        self._show_sign_in(name, None)
        log.info("client %s signed in (%d characters)", self.session.client.client_id, len(name))

    def _show_known_sign_in(self) -> None:
        """On joining: the name this browser signed in with before (a reload)."""
        try:
            sid = self.lecture.identify(self.session)
        except IdentityRefused:
            return
        if self.session.closed:
            return
        name = self.lecture.store.signed_in_as(self.lecture.polls.lecture_id, sid)
        if name is not None and self.sign_in_name is None:
            self.sign_in_name = name
            self._show_sign_in(name, None)

    def _show_sign_in(self, name: str | None, error: str | None) -> None:
        if self.session.closed:
            return
        with self.session.batch():
            self.sign_in_status.content = _sign_in_html(name, error)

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
