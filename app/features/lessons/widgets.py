"""The lesson panel's widgets, built alike in the 2-link house (``LessonTab``) and in the
robot room (``RoomLesson``): one viser panel with a "Lesson" tab holding the header,
the step buttons, the text, the exercise (answer box, choice buttons, Check, Hint,
Show solution, feedback, hints, solution), "Next lesson" and "Leave the lesson"."""

from __future__ import annotations

from typing import Any

from app.features.lessons.panel_html import CSS, NAV
from app.features.lessons.render import MATRIX_CSS

__all__ = ["LEAVE_LABEL", "LessonWidgets"]

LEAVE_LABEL = "Leave the lesson"
"""The lesson panel's button that closes the panel (the lesson can be resumed)."""


class LessonWidgets:
    """Mixed into a lesson panel: ``build_lesson_widgets`` makes its handles."""

    panel: Any
    head_html: Any
    nav_top: Any
    text_html: Any
    exercise_html: Any
    answer_text: Any
    choice_buttons: Any
    check_button: Any
    feedback_html: Any
    hint_button: Any
    hints_html: Any
    reveal_button: Any
    solution_html: Any
    nav: Any
    complete_html: Any
    next_lesson_button: Any
    leave_button: Any

    def build_lesson_widgets(self, gui: Any, *, visible: bool, leave_hint: str) -> None:
        """Add the panel (shown or not) and every widget of it, in page order."""
        self.panel = gui.add_panel(visible=visible)
        with self.panel.add_tab("Lesson"):
            gui.add_html(CSS + MATRIX_CSS)
            self.head_html = gui.add_html("")
            self.nav_top = gui.add_button_group("Step", NAV)
            self.text_html = gui.add_html("")
            self.exercise_html = gui.add_html("")
            self.answer_text = gui.add_text("Your answer", "", visible=False)
            self.choice_buttons = gui.add_button_group("Pick one", ("A", "B"), visible=False)
            self.check_button = gui.add_button("Check", visible=False)
            self.feedback_html = gui.add_html("")
            self.hint_button = gui.add_button("Hint", visible=False)
            self.hints_html = gui.add_html("")
            self.reveal_button = gui.add_button("Show solution", visible=False)
            self.solution_html = gui.add_html("")
            self.nav = gui.add_button_group("Step", NAV)
            self.complete_html = gui.add_html("")
            self.next_lesson_button = gui.add_button("Next lesson", visible=False)
            self.leave_button = gui.add_button(LEAVE_LABEL, hint=leave_hint)
