"""A lesson step on another arm, in the robot room: the lesson panel beside its ledger.

A step whose preset names a shipped arm (``arm = "planar3"``, app.lessons.arm_steps)
is opened by the 2-link house's lessons tab through ``LabApp.switch_arm(client, arm,
lesson=LessonPlace(...))``. The room is built with the arm live and this panel docked
above its readouts: the step's text and exercise (answer box, Check, Hint, Show
solution), Previous/Next, "Next lesson" on the last step, "Leave the lesson".

- Opening a step sets the room's joints and visible terms to the step's preset (for a
  randomised exercise, to the student's own draw) through ``RobotRoom.set_state``,
  the sliders' path. While the exercise is unanswered the room hides the numbers that
  would give it away (``RobotState.hidden``): every torque-side number for a torque,
  H or G, or the velocity products, totals and h_ijk for a Christoffel coefficient.
- A step on another arm, or on the lecture arm, switches the browser again with the
  new place; the 2-link house's tab opens it (``LabApp.take_lesson_place``).
- Answers, hints and revealed solutions go to the same progress store as the 2-link
  house's, so the lesson list counts them. Numeric and choice answers only: nothing
  here runs sympy.

The test hooks are the lessons tab's (app.features.lessons.panel_html): lesson-panel,
lesson-step, lesson-text, exercise, exercise-givens, exercise-feedback ...
"""

from __future__ import annotations

import html
import logging
from collections.abc import Callable
from typing import Any

from app.features.lessons.arm_quantities import describe_quantity
from app.features.lessons.exercises import ExerciseInstance, check_answer, instantiate
from app.features.lessons.model import ChoiceExercise, Lesson, LessonPlace, NumericExercise, Step
from app.features.lessons.panel_html import (
    LETTERS,
    NAV,
    choice_index,
    complete_html,
    exercise_html,
    feedback_html,
    header_html,
    hints_html,
    solution_block,
)
from app.features.lessons.widgets import LEAVE_LABEL, LessonWidgets

__all__ = ["LEAVE_LABEL", "RoomLesson", "attach_room", "hide_mode"]

log = logging.getLogger(__name__)

MAX_ANSWER_CHARS = 1000


def hide_mode(step: Step, *, answered: bool) -> str:
    """What the room hides while ``step``'s exercise is open (``RobotState.hidden``)."""
    ex = step.exercise
    if ex is None or answered or step.preset.arm is None:
        return ""
    if isinstance(ex, NumericExercise):
        names: tuple[str, ...] = (ex.quantity,)
    elif isinstance(ex, ChoiceExercise):
        names = tuple(o.quantity for o in ex.options)
    else:
        return ""
    sources = {describe_quantity(step.preset.arm, name)[2] for name in names}
    if "terms" in sources:
        return "all"
    return "christoffel" if "christoffel" in sources else ""


class RoomLesson(LessonWidgets):
    """The lesson panel of one robot room, and where its student is in the lesson."""

    def __init__(self, room: Any, catalogue: Any, place: LessonPlace, app: Any) -> None:
        self.room = room
        self.catalogue = catalogue
        self.store = catalogue.store
        self.app = app
        self.lock = room.lock
        self.student_id = place.student_id
        self.storage_ok = place.storage_ok
        self.lesson: Lesson = next(x for x in catalogue.lessons if x.lesson_id == place.lesson_id)
        self.step_index = 0
        self.instance: ExerciseInstance | None = None
        self.hints_shown = 0
        self.revealed = False
        self.solved = False
        self.chosen: int | None = None
        self.active = True
        with self.lock:
            self._build(room.gui)
        self.go_to(place.step_index)

    # ------------------------------------------------------------------ building

    def _build(self, gui: Any) -> None:
        self.build_lesson_widgets(
            gui, visible=True, leave_hint="Close the lesson panel and explore this arm"
        )
        self.panel.dock_above(self.room.readouts)
        self.nav.on_click(self._on_nav)
        self.nav_top.on_click(self._on_nav)
        self.check_button.on_click(lambda _e: self._guarded(self._check))
        self.choice_buttons.on_click(self._on_choice)
        self.hint_button.on_click(lambda _e: self._guarded(self._hint))
        self.reveal_button.on_click(lambda _e: self._guarded(self._reveal))
        self.leave_button.on_click(lambda _e: self._guarded(self.leave))
        self.next_lesson_button.on_click(lambda _e: self._guarded(self._next_lesson_clicked))

    # ------------------------------------------------------------------ navigation

    def go_to(self, step_index: int) -> None:
        """Open a step: here if it is on this room's arm, else in the other house."""
        with self.lock:
            if self.room.closed:
                return
            steps = self.lesson.steps
            index = max(0, min(int(step_index), len(steps) - 1))
            step = steps[index]
            if step.preset.arm != self.room.key:
                self._open_elsewhere(self.lesson, index, step.preset.arm or "lecture2")
                return
            sid, lesson_id = self.student_id, self.lesson.lesson_id
            self.step_index = index
            self.instance = (
                instantiate(step.exercise, step.preset, lesson_id, index, sid)
                if step.exercise is not None
                else None
            )
            record = self.store.answer(sid, lesson_id, index)
            self.hints_shown = record.hints_shown if record else 0
            self.revealed = bool(record.revealed) if record else False
            self.solved = bool(record.solved) if record else False
            self.chosen = None
            if record is not None and isinstance(step.exercise, ChoiceExercise):
                answer = record.last_answer
                if answer.isdigit() and int(answer) < len(step.exercise.options):
                    self.chosen = int(answer)
            self._save(lambda: self.store.set_position(sid, lesson_id, index))
            self.room.pause()
            preset = self.instance.preset if self.instance is not None else step.preset
            with self.room.batch():
                self.room.set_state(
                    self.room.state.replace(
                        q=preset.q,
                        qd=preset.qd,
                        qdd=preset.qdd,
                        visible_terms=frozenset(preset.terms),
                        hidden=self._hidden(step),
                    )
                )
                self._render(step, record.last_answer if record else "")
                if record is not None and record.last_answer and self.instance is not None:
                    feedback = check_answer(self.instance, record.last_answer)
                    self.feedback_html.content = feedback_html(feedback.status, feedback.html)

    def _open_elsewhere(self, lesson: Lesson, index: int, arm: str) -> None:
        sid = self.student_id
        self._save(lambda: self.store.set_position(sid, lesson.lesson_id, index))
        place = LessonPlace(lesson.lesson_id, index, sid, self.storage_ok)
        if not self.app.switch_arm(self.room.client, arm, lesson=place):
            self.feedback_html.content = feedback_html(
                "invalid",
                f"Opening the {html.escape(arm)} arm for this step: press Next or "
                "Previous again in a moment.",
            )

    def leave(self) -> None:
        """Close the panel and give the arm's numbers back; the lesson can be resumed
        from the Lessons tab of the lecture arm."""
        sid = self.student_id
        self._save(lambda: self.store.set_lesson_active(sid, False))
        with self.lock, self.room.batch():
            self.active = False
            self.panel.visible = False
            self.room.set_state(self.room.state.replace(hidden=""))

    def _next_lesson(self) -> Lesson | None:
        lessons = self.catalogue.lessons
        index = lessons.index(self.lesson) if self.lesson in lessons else -1
        return lessons[index + 1] if 0 <= index < len(lessons) - 1 else None

    def _next_lesson_clicked(self) -> None:
        nxt = self._next_lesson()
        if nxt is None:
            return
        saved = self.store.position(self.student_id, nxt.lesson_id)
        index = min(saved.step, len(nxt.steps) - 1) if saved else 0
        arm = nxt.steps[index].preset.arm
        if arm == self.room.key:  # the next lesson opens on this very arm
            self.lesson = nxt
            self.go_to(index)
        else:
            self._open_elsewhere(nxt, index, arm or "lecture2")

    # ------------------------------------------------------------------ callbacks

    def _guarded(self, fn: Callable[[], None]) -> None:
        if self.room.closed or not self.active:
            return
        try:
            fn()
        except Exception:
            log.exception("lesson action in the robot room failed")
            self.feedback_html.content = feedback_html(
                "invalid", "Something went wrong on the server; your progress is safe. Try again."
            )

    def _on_nav(self, event: Any) -> None:
        value = str(event.target.value)
        if value not in NAV:
            return  # only the two buttons the page shows
        delta = -1 if value == NAV[0] else 1
        self._guarded(lambda: self.go_to(self.step_index + delta))

    def _on_choice(self, event: Any) -> None:
        ex = self.instance.exercise if self.instance is not None else None
        index = choice_index(ex, event.target.value)
        if index is None:
            return

        def run() -> None:
            with self.lock:
                self.chosen = index
                self._verdict(str(index))

        self._guarded(run)

    def _check(self) -> None:
        text = str(self.answer_text.value)[:MAX_ANSWER_CHARS]
        with self.lock:
            self._verdict(text)

    def _verdict(self, answer: str) -> None:
        instance = self.instance
        step = self.lesson.steps[self.step_index]
        if instance is None:
            return
        feedback = check_answer(instance, answer)  # numeric or choice: no sympy
        sid, lesson_id, index = self.student_id, instance.lesson_id, instance.step_index
        self._save(
            lambda: self.store.record_attempt(sid, lesson_id, index, answer, feedback.status)
        )
        if feedback.correct:
            self.solved = True
        with self.room.batch():
            self.feedback_html.content = feedback_html(feedback.status, feedback.html)
            self._after_answer(step)

    def _hint(self) -> None:
        with self.lock:
            step = self.lesson.steps[self.step_index]
            if step.exercise is None:
                return
            self.hints_shown = min(len(step.exercise.hints_html), self.hints_shown + 1)
            sid, lesson_id, index = self.student_id, self.lesson.lesson_id, self.step_index
            shown = self.hints_shown
            self._save(lambda: self.store.record_hints(sid, lesson_id, index, shown))
            with self.room.batch():
                self._render_hints(step)

    def _reveal(self) -> None:
        with self.lock:
            step = self.lesson.steps[self.step_index]
            if self.instance is None:
                return
            self.revealed = True
            sid, lesson_id, index = self.student_id, self.lesson.lesson_id, self.step_index
            self._save(lambda: self.store.record_reveal(sid, lesson_id, index))
            with self.room.batch():
                self._after_answer(step)

    def _after_answer(self, step: Step) -> None:
        """Solved or revealed: the numbers come back, with the worked solution."""
        hidden = self._hidden(step)
        if self.room.state.hidden != hidden:
            self.room.set_state(self.room.state.replace(hidden=hidden))
        self.exercise_html.content = self._exercise_block(step)
        self._render_solution()
        self._render_header()
        self._render_complete(step)

    def _save(self, write: Callable[[], object]) -> None:
        try:
            write()
        except Exception:  # the store is away: the lesson goes on, unsaved
            log.exception("progress store write failed (robot room)")

    # ------------------------------------------------------------------ rendering

    def _hidden(self, step: Step) -> str:
        return hide_mode(step, answered=self.solved or self.revealed)

    def _render(self, step: Step, last_answer: str) -> None:
        self._render_header()
        self.text_html.content = (
            f'<div class="rdl-lesson" data-testid="lesson-text">{step.html}</div>'
        )
        ex = step.exercise
        kind = "" if ex is None else ex.kind
        self.exercise_html.content = self._exercise_block(step) if ex is not None else ""
        typed = kind == "numeric"
        self.answer_text.visible = typed
        self.check_button.visible = typed
        self.answer_text.value = last_answer if typed else ""
        if isinstance(ex, ChoiceExercise):
            self.choice_buttons.options = tuple(LETTERS[: len(ex.options)])
        self.choice_buttons.visible = kind == "choice"
        self.feedback_html.content = ""
        self.hint_button.visible = bool(ex is not None and ex.hints_html)
        self.reveal_button.visible = ex is not None
        self._render_hints(step)
        self._render_solution()
        self._render_complete(step)

    def _exercise_block(self, step: Step) -> str:
        ex = step.exercise
        assert ex is not None and step.preset.arm is not None
        unit = (
            describe_quantity(step.preset.arm, ex.quantity)[1]
            if isinstance(ex, NumericExercise)
            else ""
        )
        return exercise_html(
            step,
            self.instance,
            self.chosen,
            unit=unit,
            hidden_note=bool(self._hidden(step)),
        )

    def _render_header(self) -> None:
        sid, lesson = self.student_id, self.lesson
        records = self.store.answers(sid, lesson.lesson_id)
        saved = self.store.position(sid, lesson.lesson_id)
        furthest = saved.furthest if saved else self.step_index
        self.head_html.content = header_html(lesson, self.step_index, records, furthest)

    def _render_hints(self, step: Step) -> None:
        block, label, disabled = hints_html(step, self.hints_shown)
        if step.exercise is not None and step.exercise.hints_html:
            self.hint_button.label = label
            self.hint_button.disabled = disabled
        self.hints_html.content = block

    def _render_solution(self) -> None:
        if self.instance is None:
            self.solution_html.content = ""
            return
        self.solution_html.content = solution_block(
            self.instance, revealed=self.revealed, solved=self.solved
        )

    def _render_complete(self, step: Step) -> None:
        last = self.step_index == len(self.lesson.steps) - 1
        done = step.exercise is None or self.solved or self.revealed
        if not (last and done):
            self.complete_html.content = ""
            self.next_lesson_button.visible = False
            return
        records = self.store.answers(self.student_id, self.lesson.lesson_id)
        nxt = self._next_lesson()
        self.complete_html.content = complete_html(self.lesson, records, nxt)
        if nxt is not None:
            self.next_lesson_button.label = f"Next lesson: {nxt.number}. {nxt.title}"
        self.next_lesson_button.visible = nxt is not None


def attach_room(room: Any, place: Any, catalogue: Any, app: Any) -> RoomLesson | None:
    """A room hook (``LabApp.on_room``): open the lesson panel when the switch that built
    ``room`` carried a lesson place for a lesson that exists."""
    if not isinstance(place, LessonPlace):
        return None
    if not any(x.lesson_id == place.lesson_id for x in catalogue.lessons):
        return None
    panel = RoomLesson(room, catalogue, place, app)
    room.features["lesson"] = panel
    return panel
