"""What the presenter's browser gets: the lecture controls, in its own GUI only.

Everything here is built with the presenter session's ``client.gui``, so no other
browser has these widgets and no message from another browser can reach them.

- a banner at the top: how many students are connected and how many follow;
- a **Lecture** tab: "Follow me" / "Release the class" for the class, sending the
  camera view, projector mode, the poll controls with a live histogram and a CSV
  download, and the student URL with its QR code;
- the presenter's ordinary sliders, tabs and lesson panel *are* the lecture's
  state: every change the presenter makes is published to the followers (the
  presenter session is registered as a view that publishes what it draws).

- when more than one presenter window is connected, a notice "2 presenters
  connected" and a "Revoke other presenters" button (a new key is printed on the
  terminal; the other windows become students).

Test hooks: ``lecture-presenter`` (``data-students``, ``data-following``,
``data-mode``), ``presenters`` (``data-count``), ``poll-status``, ``poll-error``,
``student-url``, ``student-qr``.
"""

from __future__ import annotations

import html
import logging
from typing import TYPE_CHECKING, Any

from app.features.lecture.polls import LETTERS, POLL_CSS, histogram_html, lesson_source, typed_poll
from app.features.lecture.projector import projector_of
from app.features.lecture.qr import qr_svg
from app.features.lecture.student import STUDENT_CSS
from app.protocols import SessionAPI

if TYPE_CHECKING:
    from app.features.lecture.lecture import Lecture
    from app.features.lecture.polls import LessonQuestion

__all__ = ["MODE_OPTIONS", "TYPED", "PresenterPanel"]

log = logging.getLogger(__name__)

MODE_OPTIONS = ("Follow me", "Release the class")
"""The class-mode buttons: every student follows you, or every student is let go to
explore alone (not to be confused with the lesson panel's "Leave the lesson")."""
TYPED = "Type a question"
_ORDER = -1000.0
_ERROR_STYLE = (
    "color:#b3261e;background:#fdecea;border-left:3px solid #b3261e;font-size:0.85rem;"
    "padding:3px 6px;margin:2px 0;border-radius:2px"
)


def _banner_html(students: int, following: int, mode: str) -> str:
    if mode == "follow":
        what = f"{following} of {students} following you"
    else:
        what = f"{students} exploring freely ({following} chose to follow you)"
    return (
        f'<div class="rdl-lec" data-following="1" data-testid="lecture-presenter" '
        f'data-students="{students}" data-following-count="{following}" data-mode="{mode}">'
        f"<b>You are presenting.</b> {students} student{'' if students == 1 else 's'} "
        f"connected: {what}.</div>"
    )


REVOKE_LABEL = "Revoke other presenters"


def _presenters_html(count: int) -> str:
    return (
        f'<div class="rdl-lec" data-following="0" data-testid="presenters" data-count="{count}">'
        f"<b>{count} presenters connected.</b> If one of them is not you, revoke the "
        "others: a new presenter link is printed on your terminal.</div>"
    )


def _mode_label(mode: str) -> str:
    """The class-mode buttons' label: it names the mode that is on."""
    return "Students: follow me" if mode == "follow" else "Students: explore"


class PresenterPanel:
    """The presenter's widgets; also a session view that publishes the presenter's state."""

    def __init__(self, lecture: Lecture, session: SessionAPI) -> None:
        self.lecture = lecture
        self.session = session
        self.projector = projector_of(session)  # shared with the Large text box
        self._questions: list[LessonQuestion] = lecture.lesson_questions()
        gui = session.gui
        with session.lock, session.batch():
            gui.add_html(STUDENT_CSS + POLL_CSS, order=_ORDER)
            self.banner = gui.add_html(_banner_html(0, 0, lecture.mode), order=_ORDER + 0.1)
            self.presenters_notice = gui.add_html(
                _presenters_html(1), order=_ORDER + 0.2, visible=False
            )
            self.revoke_button = gui.add_button(
                REVOKE_LABEL,
                order=_ORDER + 0.3,
                visible=False,
                hint="Make a new presenter key (printed on the terminal); the other "
                "presenter windows become students",
            )
            self.revoke_button.on_click(self._on_revoke)
            with session.add_tab("Lecture"):
                self._build_class_controls(gui)
                self._build_poll_controls(gui)
                self._build_join_info(gui)
        self.refresh_poll()

    # ------------------------------------------------------------------ building

    def _build_class_controls(self, gui: Any) -> None:
        gui.add_html(
            '<div class="rdl-lec" data-following="1">Your sliders, tabs and lesson steps '
            "are what the following students see.</div>"
        )
        self.mode_buttons = gui.add_button_group(_mode_label(self.lecture.mode), MODE_OPTIONS)
        self.mode_buttons.on_click(self._on_mode)
        self.camera_button = gui.add_button(
            "Send my camera view", hint="Give every following student your current 3D view"
        )
        self.camera_button.on_click(self._on_camera)
        self.projector_box = gui.add_checkbox(
            "Projector mode", False, hint="Large type, thick lines and high contrast, here only"
        )
        self.projector_box.on_update(self._on_projector)
        self.projector.boxes.append(self.projector_box)

    def _build_poll_controls(self, gui: Any) -> None:
        with gui.add_folder("Poll: predict, then reveal"):
            # What is going on first (the histogram is what gets projected), then
            # the buttons for the open poll, then the next question.
            self.poll_html = gui.add_html("")
            self.reveal_button = gui.add_button("Reveal the answer", disabled=True)
            self.close_button = gui.add_button("Close the poll", disabled=True)
            with gui.add_folder("Next question"):
                options = [TYPED, *(q.title for q in self._questions)]
                self.source = gui.add_dropdown("Question", options, initial_value=options[0])
                self.question = gui.add_text("Question text", "", hint="Used for a typed question")
                self.options_text = gui.add_text(
                    "Options", "", multiline=True, hint="One option per line (2 to 8)"
                )
                self.correct = gui.add_dropdown(
                    "Correct answer", ("none", *LETTERS), initial_value="none"
                )
                self.poll_error = gui.add_html("", visible=False)
                self.ask_button = gui.add_button("Ask the class")
            self.download_button = gui.add_button("Download answers (CSV)")
        self.source.on_update(self._on_source)
        self.ask_button.on_click(self._on_ask)
        self.reveal_button.on_click(lambda _e: self.lecture.polls.reveal())
        self.close_button.on_click(lambda _e: self.lecture.polls.close())
        self.download_button.on_click(self._on_download)

    def _build_join_info(self, gui: Any) -> None:
        url = self.lecture.student_url
        with gui.add_folder("Students join here"):
            note = ""
            if self.lecture.local_only:
                note = (
                    '<div class="rdl-muted">This server listens on this computer only; '
                    "start it with <code>--host 0.0.0.0</code> to let a class in.</div>"
                )
            gui.add_html(
                '<div style="padding:4px 10px;font-size:0.9rem">'
                f'<div style="background:#fff;display:inline-block">{qr_svg(url)}</div>'
                f'<div data-testid="student-url" style="font-size:1.05rem;font-weight:700">'
                f"{html.escape(url)}</div>{note}"
                f'<div class="rdl-muted">Lecture “{html.escape(self.lecture.name)}”</div></div>'
            )

    # ------------------------------------------------------------------ callbacks

    def _on_mode(self, _event: Any) -> None:
        value = str(self.mode_buttons.value)
        self.lecture.set_mode("follow" if value == MODE_OPTIONS[0] else "explore")

    def _on_revoke(self, _event: Any) -> None:
        self.lecture.revoke_other_presenters(self)

    def _on_camera(self, _event: Any) -> None:
        self.lecture.share_camera(self.session.client.camera)

    def _on_projector(self, _event: Any) -> None:
        self.projector.set(bool(self.projector_box.value))

    def _on_source(self, _event: Any) -> None:
        typed = str(self.source.value) == TYPED
        with self.session.batch():
            for widget in (self.question, self.options_text, self.correct):
                widget.disabled = not typed

    def _show_error(self, message: str | None) -> None:
        with self.session.batch():
            if message:
                self.poll_error.content = (
                    f'<div role="alert" data-testid="poll-error" style="{_ERROR_STYLE}">'
                    f"⚠ {html.escape(message)}</div>"
                )
                self.poll_error.visible = True
            else:
                self.poll_error.visible = False
                self.poll_error.content = ""

    def _on_ask(self, _event: Any) -> None:
        choice = str(self.source.value)
        try:
            if choice == TYPED:
                correct = str(self.correct.value)
                text, question_html, options, index = typed_poll(
                    str(self.question.value),
                    str(self.options_text.value),
                    None if correct == "none" else correct,
                )
                source = "typed"
            else:
                found = next((q for q in self._questions if q.title == choice), None)
                if found is None:
                    raise ValueError(f"Question: {choice!r} is not a lesson question")
                ex = found.exercise
                text, question_html = found.question_text, ex.prompt_html
                options, index = found.options(), ex.correct_index
                source = lesson_source(found.lesson_id, found.step)
                self.lecture.show_lesson_step(self.session, found.lesson_id, found.step)
        except ValueError as exc:
            self._show_error(str(exc))
            return
        self._show_error(None)
        self.lecture.polls.ask(
            source=source,
            question_text=text,
            question_html=question_html,
            options=options,
            correct_index=index,
        )

    def _on_download(self, _event: Any) -> None:
        data = self.lecture.export_csv().encode("utf-8")
        safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in self.lecture.name)
        self.session.client.send_file_download(f"polls-{safe}.csv", data)

    # ------------------------------------------------------------------ redrawing

    def refresh_banner(self, students: int, following: int) -> None:
        """Show the class size and how many follow, and the class mode by its buttons."""
        mode = self.lecture.mode
        self.banner.content = _banner_html(students, following, mode)
        label = _mode_label(mode)
        if self.mode_buttons.label != label:
            self.mode_buttons.label = label

    def refresh_presenters(self, count: int) -> None:
        """Show how many presenter windows are connected, and the revoke button if > 1."""
        with self.session.batch():
            several = count > 1
            if several:
                self.presenters_notice.content = _presenters_html(count)
            self.presenters_notice.visible = several
            self.revoke_button.visible = several

    def refresh_poll(self) -> None:
        """Redraw the poll status and the live histogram."""
        board = self.lecture.polls
        poll = board.current
        with self.session.batch():
            if poll is None:
                self.poll_html.content = (
                    '<div data-testid="poll-status" data-status="none" class="rdl-muted" '
                    'style="padding:2px 10px">No poll is open.</div>'
                )
                self.reveal_button.disabled = True
                self.close_button.disabled = True
                return
            counts = board.counts()
            if poll.correct_index is None:
                correct = "no correct answer"
            elif poll.accepting:  # the room may see this screen: not before the reveal
                correct = "the correct answer shows when you reveal it"
            else:
                correct = f"correct answer: {LETTERS[poll.correct_index]}"
            state = "open: answers come in" if poll.accepting else "revealed"
            self.poll_html.content = (
                f'<div class="rdl-poll" data-testid="poll-status" data-status="{poll.status}" '
                f'data-poll="{poll.poll_id}">'
                f'<div class="rdl-q">{poll.question_html}</div>'
                f'<div class="rdl-muted">Poll {poll.poll_id}, {state}; {correct}</div>'
                f"{histogram_html(poll, counts, show_correct=poll.revealed)}</div>"
            )
            self.reveal_button.disabled = not poll.accepting or poll.correct_index is None
            self.close_button.disabled = False

    # ------------------------------------------------------------------ view

    def update(self, state: Any, derived: Any, previous: Any) -> None:
        """Session view hook: what the presenter now shows becomes the lecture's state."""
        self.lecture.publish(self.session, state)
        self.projector.refresh()

    def close(self) -> None:
        """The presenter's browser left."""
        self.lecture.leave(self)
