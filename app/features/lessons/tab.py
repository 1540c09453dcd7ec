"""The lessons in the browser: a lesson panel beside the torques and a Lessons tab.

Feature entry point ``app.features.lessons.tab:install`` (app/features/__init__.py). It
loads every lesson once when the server starts (broken files are reported and skipped), opens
the progress store, and gives each browser:

- a **Lessons** tab in the controls (right): the lesson list, one button per lesson
  (a click opens it where the student left it) with its progress under it ("step 3
  of 8 · 5/8 steps, 2/3 exercises"), the chooser with "Open this lesson", "Back to
  the lesson", and any lesson file that failed to load;
- a **lesson panel** docked above the torque panel (left) while a lesson is open:
  title, step k of n, the step's text, its exercise (answer box, Check, Hint, Show
  solution, feedback; a right answer also shows the worked solution, a picked
  option stays marked), Previous/Next, on the last step once it is done "Lesson N
  complete" with a "Next lesson" button, and "Leave the lesson" (explore freely).

In a lecture (``app.lesson_arm``, app/features/lecture/lecture.py) a presenter and every
following student are asked about the class's arm: a randomised step draws one arm
for the class, and while following, a numeric exercise is re-posed on the arm that
is drawn (the presenter's), so the card, the screen and the check agree.

Opening a step applies its preset through ``session.apply``, the same path as the
sliders: q, q̇, q̈, the arm, the view mode and the visible terms. While a numeric or
choice exercise about the torques is unanswered, the torque and matrix panels hide
their numbers (view option ``values.hidden``) so they do not give the answer away;
the numbers come back once the exercise is solved or its solution shown.

A browser is identified by a random id kept in its local storage (``rdl-student``),
so a reload finds its position, answers, hints and revealed solutions again in the
SQLite store. Symbolic answers are checked on a worker thread: sympy never runs in
a GUI callback.

Test hooks (``data-testid``): lesson-panel, lesson-title, lesson-step, lesson-progress,
lesson-text, exercise, exercise-prompt, exercise-givens, exercise-options,
exercise-symbols, exercise-feedback (``data-status``), exercise-hints,
exercise-solution, lesson-list, lesson-row (``data-lesson``), lesson-complete
(``data-lesson``, ``data-next``), lesson-errors, lesson-notice; a picked choice is
the ``exercise-options`` item with ``data-chosen="1"``.
"""

from __future__ import annotations

import html
import logging
import sys
import threading
from collections.abc import Callable
from concurrent.futures import Future
from typing import Any

from app.features.lessons.catalogue import Catalogue, _shared, build_catalogue
from app.features.lessons.exercises import (
    ExerciseInstance,
    Feedback,
    check_answer,
    instantiate,
)
from app.features.lessons.model import (
    ChoiceExercise,
    Lesson,
    LessonPlace,
    NumericExercise,
    Step,
    SymbolicExercise,
)
from app.features.lessons.panel_html import (
    CSS,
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
from app.features.lessons.panel_html import attr as _attr
from app.features.lessons.quantities import QUANTITIES
from app.features.lessons.step_state import (
    _choice_index,
    _hides_answer,
    _progress_text,
    _same_arm,
    _ScreenPose,
    apply_preset_to_state,
    posed_on,
)
from app.features.lessons.student_id import LOCAL_STORAGE_TIMEOUTS_S, STORAGE_KEY, browser_id
from app.features.lessons.widgets import LEAVE_LABEL, LessonWidgets
from app.protocols import LabAPI, SessionAPI
from app.state import LessonPosition
from app.views.inertia import InertiaBoxView
from app.views.panels import VALUES_HIDDEN_OPTION
from app.viser_compat import handle_uuid

__all__ = ["LEAVE_LABEL", "STORAGE_KEY", "Catalogue", "LessonTab", "attach", "install", "tab_of"]

log = logging.getLogger(__name__)

_LOCAL_STORAGE_TIMEOUTS_S = LOCAL_STORAGE_TIMEOUTS_S
"""How long the tab waits for the browser's stored student id
(``app.features.lessons.student_id``)."""
_LETTERS = LETTERS
_NAV = NAV
_CSS = CSS


def install(app: LabAPI) -> None:
    """Feature entry point: load the lessons once, then attach the tab to every browser.

    Loading runs the symbolic derivation (seconds), so it happens on its own thread
    (``app.lessons_loader``) and does not hold up the server: browsers that are
    already connected get their lesson tab as soon as it is done.
    """

    def load() -> None:
        catalogue = build_catalogue(lesson=getattr(app.config, "lesson", None), store=_shared(app))
        for error in catalogue.errors:
            print(f"lesson error: {error}", file=sys.stderr, flush=True)
        for notice in catalogue.notices:
            print(f"warning: {notice}", file=sys.stderr, flush=True)
        app.lessons = catalogue
        app.on_session(lambda session: attach(session, catalogue))
        on_room = getattr(app, "on_room", None)
        if callable(on_room):  # a step on another arm opens in the robot room
            from app.features.lessons.room_panel import attach_room

            on_room(lambda room, place: attach_room(room, place, catalogue, app))

    loader = threading.Thread(target=load, name="rdl-lessons", daemon=True)
    app.lessons_loader = loader
    loader.start()


FEATURE_KEY = "lessons"
"""Where a session keeps its lesson tab (``session.features``)."""


def attach(session: SessionAPI, catalogue: Catalogue) -> LessonTab:
    """Add the lessons to one browser's session."""
    tab = LessonTab(session, catalogue)
    session.features[FEATURE_KEY] = tab
    return tab


def tab_of(session: Any) -> LessonTab | None:
    """The lesson tab of a session, if the feature is installed."""
    found = getattr(session, "features", {}).get(FEATURE_KEY)
    return found if isinstance(found, LessonTab) else None


# --------------------------------------------------------------------------- the tab


class LessonTab(LessonWidgets):
    """The lesson widgets of one browser and where that student is."""

    def __init__(self, session: SessionAPI, catalogue: Catalogue) -> None:
        self.session = session
        self.catalogue = catalogue
        self.lessons = catalogue.lessons
        self.store = catalogue.store
        # The session's own lock: the mirror opens a step with the session's lock held
        # while the tab's own threads (finding the student, a check's answer) take the
        # tab's and then the session's. Two locks taken in both orders deadlocked a
        # browser that joined just as the mirror opened the presenter's step.
        self.lock: threading.RLock = session.lock
        self.student_id: str | None = None
        self.lesson: Lesson | None = None
        self.step_index = 0
        self.active = False
        self.instance: ExerciseInstance | None = None
        self.hints_shown = 0
        self.revealed = False
        self.solved = False
        self.chosen: int | None = None
        """The option the student last picked in the open choice exercise."""
        self._token = 0  # bumps on every step change; stale async results are dropped
        self._held: tuple[str, int, str] | None = None  # as last drawn: see refresh_hold
        self._storage_ok = True
        gui = session.gui
        with session.lock:
            self.inertia_view = InertiaBoxView(session.scene, camera=session.client.camera)
            session.add_view(self.inertia_view)
            self._build_list_tab(gui)
            self._build_panel(gui)
            session.add_view(_ScreenPose(self), draw=False)
        threading.Thread(target=self._identify, name="rdl-lesson-id", daemon=True).start()

    # ------------------------------------------------------------------ building

    def _build_list_tab(self, gui: Any) -> None:
        with self.session.add_tab("Lessons"):
            gui.add_html(_CSS)
            self.list_html = gui.add_html(self._list_html())
            # The list itself: one button per lesson (it opens the lesson where the
            # student left it) with that lesson's progress under it.
            self.lesson_buttons: list[Any] = []
            self.lesson_rows: list[Any] = []
            for lesson in self.lessons:
                button = gui.add_button(self._option(lesson), hint="Open this lesson")
                button.on_click(lambda _e, x=lesson: self._on_pick(x))
                self.lesson_buttons.append(button)
                self.lesson_rows.append(gui.add_html(self._row_html(lesson, None, {})))
            options = [self._option(x) for x in self.lessons] or ["(no lessons)"]
            self.chooser = gui.add_dropdown("Lesson", options, initial_value=options[0])
            self.open_button = gui.add_button("Open this lesson", disabled=not self.lessons)
            self.back_button = gui.add_button("Back to the lesson", visible=False)
            self.errors_html = gui.add_html(self._errors_html())
        self.open_button.on_click(self._on_open)
        self.back_button.on_click(self._on_back)

    def _build_panel(self, gui: Any) -> None:
        self.build_lesson_widgets(
            gui,
            visible=False,
            leave_hint="Close the lesson panel and explore; the lesson can be resumed",
        )
        readouts = getattr(self.session, "readouts", None)
        if readouts is not None:
            self.panel.dock_above(readouts)
        else:
            self.panel.dock_left()
        self.check_button.on_click(self._on_check)
        self.choice_buttons.on_click(self._on_choice)
        self.hint_button.on_click(self._on_hint)
        self.reveal_button.on_click(self._on_reveal)
        self.nav.on_click(self._on_nav)
        self.nav_top.on_click(self._on_nav)
        self.leave_button.on_click(self._on_explore)
        self.next_lesson_button.on_click(self._on_next_lesson)

    @staticmethod
    def _option(lesson: Lesson) -> str:
        return f"{lesson.number}. {lesson.title}"

    # ------------------------------------------------------------------ identity

    def _identify(self) -> None:
        """Find this browser's student id (local storage), then restore where it was."""
        place = self._place_from_switch()
        if place is not None:  # back from a step on another arm: the id came along
            sid, self._storage_ok = place.student_id, place.storage_ok
        else:
            found = browser_id(self.session, _LOCAL_STORAGE_TIMEOUTS_S)
            if found is None:  # the browser left while it was asked
                return
            sid = found.student_id
            self._storage_ok = found.stored
        with self.lock:
            self.student_id = sid
        self._restore(place)
        # A lecture mirrors the presenter's lesson step into this tab; it could not
        # do so before the tab knew its student (no exercise without one).
        self._tell_app("lesson_tab_ready")

    def _place_from_switch(self) -> LessonPlace | None:
        """The lesson step a switch from the robot room asked this house to open."""
        take = getattr(getattr(self.session, "app", None), "take_lesson_place", None)
        client = getattr(self.session, "client", None)
        if not callable(take) or client is None:
            return None
        place = take(client.client_id)
        return place if isinstance(place, LessonPlace) else None

    def _restore(self, place: LessonPlace | None = None) -> None:
        sid = self.student_id
        assert sid is not None
        if place is not None:
            lesson = next((x for x in self.lessons if x.lesson_id == place.lesson_id), None)
            if lesson is not None:
                with self.lock, self.session.batch():
                    self._refresh_list()
                    self.open_lesson(lesson, place.step_index)
                return
        start = self.catalogue.start_lesson
        last = self.store.last_lesson(sid)
        lesson = start
        if lesson is None and last is not None:
            lesson = next((x for x in self.lessons if x.lesson_id == last), None)
        with self.lock, self.session.batch():
            self._refresh_list()
            if lesson is None:
                return
            self._select_in_chooser(lesson)
            saved = self.store.position(sid, lesson.lesson_id)
            step = min(saved.step, len(lesson.steps) - 1) if saved else 0
            # A reload, or the Arm chooser, left a step on another arm: offer the way
            # back rather than switching the page again on its own.
            away = lesson.steps[step].preset.arm is not None and not self._in_lecture()
            if (start is not None or self.store.lesson_active(sid)) and not away:
                self.open_lesson(lesson, step)
            else:  # the student was exploring: offer the way back
                self.lesson, self.step_index = lesson, step
                self.back_button.visible = True

    # ------------------------------------------------------------------ navigation

    def open_lesson(self, lesson: Lesson, step_index: int = 0) -> None:
        """Show ``lesson`` at ``step_index`` and apply that step's preset."""
        with self.lock:
            self.lesson = lesson
            self.active = True
            self._select_in_chooser(lesson)
            self.panel.visible = True
            self.back_button.visible = False
            self.go_to(step_index)

    def go_to(self, step_index: int) -> None:
        """Move to a step of the open lesson (clamped), save it and set the scene up."""
        with self.lock:
            lesson = self.lesson
            if lesson is None:
                return
            index = max(0, min(int(step_index), len(lesson.steps) - 1))
            step = lesson.steps[index]
            sid = self.student_id
            if step.preset.arm is not None and not self._in_lecture() and sid is not None:
                self._open_on_other_arm(lesson, index, step.preset.arm, sid)
                return
            self.step_index = index
            self._token += 1
            self.instance = None
            elsewhere = step.preset.arm is not None  # in a lecture: text only, see below
            if step.exercise is not None and sid is not None and not elsewhere:
                # In a lecture the class shares one arm (the presenter's), as it shares
                # a poll; exploring, each student has their own.
                seed = self._class_seed() or sid
                self.instance = instantiate(
                    step.exercise, step.preset, lesson.lesson_id, index, seed
                )
            record = self.store.answer(sid, lesson.lesson_id, index) if sid else None
            self.hints_shown = record.hints_shown if record else 0
            self.revealed = bool(record.revealed) if record else False
            self.solved = bool(record.solved) if record else False
            self.chosen = _choice_index(step, record.last_answer if record else "")
            if sid is not None:
                # also marks the lesson as the student's current one (not exploring)
                self._save(lambda: self.store.set_position(sid, lesson.lesson_id, index))
            preset = self.instance.preset if self.instance is not None else step.preset
            hide = self._must_hide(step)
            here = LessonPosition(lesson.lesson_id, index)
            with self.session.batch():
                # the step goes into the state with its preset: one change, one redraw
                if elsewhere:
                    self.session.apply(lambda s: s.replace(lesson=here))
                else:
                    self.session.apply(
                        lambda s: apply_preset_to_state(s, preset, hide_values=hide).replace(
                            lesson=here
                        )
                    )
                self._render_step(step, record.last_answer if record else "")
                self._refresh_list()
            if (
                record is not None
                and record.last_answer
                and self.instance is not None
                and not self._is_held()
            ):
                self._check_async(record.last_answer, self._token, save=False)

    def _in_lecture(self) -> bool:
        config = getattr(self.session, "config", None)
        return bool(getattr(config, "lecture", False))

    def _open_on_other_arm(self, lesson: Lesson, index: int, arm: str, sid: str) -> None:
        """A step on another arm: save the place and let the robot room show it."""
        place = LessonPlace(lesson.lesson_id, index, sid, self._storage_ok)
        self._save(lambda: self.store.set_position(sid, lesson.lesson_id, index))
        switch = getattr(getattr(self.session, "app", None), "switch_arm", None)
        accepted = callable(switch) and switch(self.session.client, arm, lesson=place)
        if not accepted:  # another switch is under way or came a moment ago
            with self.session.batch():
                self.feedback_html.content = self._feedback_block(
                    "invalid",
                    f"Opening the {html.escape(arm)} arm for this step: press "
                    "Next or Previous again in a moment.",
                )

    # ------------------------------------------------------------------ whose arm

    def _class_seed(self) -> str | None:
        """The class's seed while this browser shows the class's arm (a lecture's
        presenter, or a student who follows), else None (``app.lesson_arm``)."""
        provider = getattr(getattr(self.session, "app", None), "lesson_arm", None)
        if not callable(provider):
            return None
        try:
            seed = provider(self.session)
        except Exception:
            log.exception("lesson_arm failed")
            return None
        return None if seed is None else str(seed)

    def pose_on_screen(self, state: Any) -> None:
        """While the arm shown is the class's, pose the open numeric exercise on it.

        Runs inside the session's redraw (its lock held), so it does not take the
        tab's lock; the last redraw wins, and a redraw always follows a step change.
        """
        instance = self.instance
        if instance is None or not self.active:
            return
        ex = instance.exercise
        if not isinstance(ex, NumericExercise) or QUANTITIES[ex.quantity].source == "box":
            return
        if _same_arm(instance.preset, state) or self._class_seed() is None:
            return
        preset = instance.preset.replace(
            q=tuple(state.q), qd=tuple(state.qd), qdd=tuple(state.qdd), params=state.params
        )
        posed = posed_on(ex, preset, instance.lesson_id, instance.step_index)
        self.instance = posed
        step = self._step()
        if step is not None and step.exercise is ex and self.lesson is not None:
            if (self.lesson.lesson_id, self.step_index) == (posed.lesson_id, posed.step_index):
                self.exercise_html.content = self._exercise_block(step)

    def pose_own_arm(self) -> None:
        """The student stopped following: a randomised exercise that is open is posed on
        the student's own arm again, and that arm is set up on screen (sliders, Arm
        tab, 3D view), as when the step is opened while exploring."""
        with self.lock:
            step = self._step()
            if not self.active or step is None:
                return
            ex = step.exercise
            if isinstance(ex, NumericExercise) and ex.randomize is not None:
                self.go_to(self.step_index)

    def personal_state(self, state: Any) -> Any:
        """``state`` (a presenter's) with this student's own lesson view options: the
        torque numbers are hidden exactly while *this* student's exercise is open."""
        step = self._step() if self.active else None
        hide = step is not None and self._must_hide(step)
        if bool(state.view.option(VALUES_HIDDEN_OPTION, False)) == hide:
            return state
        return state.replace(view=state.view.with_option(VALUES_HIDDEN_OPTION, hide))

    @property
    def answer_uuids(self) -> frozenset[str]:
        """The widgets that answer the open exercise (box, Check, choices, Hint, Show
        solution): using them is not leaving the presenter."""
        handles = (
            self.answer_text,
            self.check_button,
            self.choice_buttons,
            self.hint_button,
            self.reveal_button,
        )
        return frozenset(handle_uuid(h) for h in handles)

    def count_poll_answer(self, lesson_id: str, step_index: int, index: int) -> None:
        """A revealed class poll asked this lesson step: the student's poll answer is
        their answer to the step (unless they had solved it already)."""
        with self.lock:
            sid = self.student_id
            lesson = next((x for x in self.lessons if x.lesson_id == lesson_id), None)
            if sid is None or lesson is None or not 0 <= step_index < len(lesson.steps):
                return
            step = lesson.steps[step_index]
            ex = step.exercise
            if not isinstance(ex, ChoiceExercise) or not 0 <= index < len(ex.options):
                return
            record = self.store.answer(sid, lesson_id, step_index)
            if record is not None and record.solved:
                return
            instance = instantiate(ex, step.preset, lesson_id, step_index, sid)
            feedback = check_answer(instance, index)
            self._save(
                lambda: self.store.record_attempt(
                    sid, lesson_id, step_index, str(index), feedback.status
                )
            )
            if self.lesson is lesson and self.step_index == step_index:
                self.chosen = index

    def refresh_hold(self) -> None:
        """Redraw the open step if whether its exercise is held has changed.

        While a lecture poll asks a step's exercise (``app.exercise_hold``, see
        app.server.LabApp), that step's answer box, choices, hints and solution are
        hidden here, clicks on them are refused, and the hold's note stands in their
        place, so no feedback gives the answer away before the reveal.
        """
        with self.lock:
            held = self._hold()
            if held == self._held:
                return
            touched = {self._held[:2] if self._held else None, held[:2] if held else None}
            self._held = held
            if self.lesson is None or (self.lesson.lesson_id, self.step_index) not in touched:
                return
            step = self._step()
            assert step is not None
            sid = self.student_id
            record = self.store.answer(sid, self.lesson.lesson_id, self.step_index) if sid else None
            last = record.last_answer if record else ""
            with self.session.batch():
                self._render_step(step, last)
            if not self._holds_here(held) and last and self.instance is not None:
                self._check_async(last, self._token, save=False)

    def _hold(self) -> tuple[str, int, str] | None:
        provider = getattr(getattr(self.session, "app", None), "exercise_hold", None)
        if not callable(provider):
            return None
        try:
            held = provider(self.session)
        except Exception:
            log.exception("exercise_hold failed")
            return None
        return None if held is None else (str(held[0]), int(held[1]), str(held[2]))

    def _holds_here(self, hold: tuple[str, int, str] | None) -> bool:
        """True when ``hold`` names the step that is open."""
        return (
            hold is not None
            and self.lesson is not None
            and hold[:2] == (self.lesson.lesson_id, self.step_index)
        )

    def _is_held(self) -> bool:
        return self._holds_here(self._hold())

    def explore(self) -> None:
        """Leave the lesson panel (the state stays as it is); the lesson can be resumed."""
        with self.lock:
            self.active = False
            self._token += 1
            sid = self.student_id
            if sid is not None:
                self._save(lambda: self.store.set_lesson_active(sid, False))
            with self.session.batch():
                self.panel.visible = False
                self.back_button.visible = self.lesson is not None
                # the numbers back and the state out of the lesson: one change
                self.session.apply(
                    lambda s: (
                        s.replace(view=s.view.with_option(VALUES_HIDDEN_OPTION, False), lesson=None)
                        if s.view.option(VALUES_HIDDEN_OPTION, False)
                        else s.replace(lesson=None)
                    )
                )

    def _tell_app(self, hook: str) -> None:
        """Call the app's hook ``hook(session)`` if a feature (the lecture) set one."""
        fn = getattr(getattr(self.session, "app", None), hook, None)
        if callable(fn):
            try:
                fn(self.session)
            except Exception:
                log.exception("%s failed", hook)

    def _select_in_chooser(self, lesson: Lesson) -> None:
        option = self._option(lesson)
        if self.chooser.value != option:
            self.chooser.value = option

    # ------------------------------------------------------------------ callbacks

    def _guarded(self, fn: Callable[[], None]) -> None:
        if self.session.closed or self.student_id is None:
            return
        try:
            fn()
        except Exception:
            log.exception("lesson action failed")
            self.feedback_html.content = (
                '<div class="rdl-fb" data-testid="exercise-feedback" data-status="invalid">'
                "Something went wrong on the server; your progress is safe. Try again.</div>"
            )

    def _on_open(self, _event: Any) -> None:
        chosen = str(self.chooser.value)
        lesson = next((x for x in self.lessons if self._option(x) == chosen), None)
        if lesson is None:
            return

        def run() -> None:
            saved = (
                self.store.position(self.student_id or "", lesson.lesson_id)
                if self.student_id
                else None
            )
            self.open_lesson(lesson, saved.step if saved else 0)

        self._guarded(run)

    def _on_pick(self, lesson: Lesson) -> None:
        """A lesson in the list was clicked: open it where the student left it."""

        def run() -> None:
            sid = self.student_id
            saved = self.store.position(sid, lesson.lesson_id) if sid else None
            self.open_lesson(lesson, saved.step if saved else 0)

        self._guarded(run)

    def _on_next_lesson(self, _event: Any) -> None:
        def run() -> None:
            nxt = self._next_lesson()
            if nxt is not None:
                sid = self.student_id
                saved = self.store.position(sid, nxt.lesson_id) if sid else None
                self.open_lesson(nxt, saved.step if saved else 0)

        self._guarded(run)

    def _on_back(self, _event: Any) -> None:
        def run() -> None:
            if self.lesson is not None:
                self.open_lesson(self.lesson, self.step_index)

        self._guarded(run)

    def _on_nav(self, event: Any) -> None:
        value = str(event.target.value)
        if value not in _NAV:
            return  # only the two buttons the page shows
        delta = -1 if value == _NAV[0] else 1
        self._guarded(lambda: self.go_to(self.step_index + delta))

    def _on_explore(self, _event: Any) -> None:
        self._guarded(self.explore)

    def _on_check(self, _event: Any) -> None:
        if self._is_held():
            return  # a class poll asks this now
        text = str(self.answer_text.value)[:1000]
        self._guarded(lambda: self._check_async(text, self._token, save=True))

    def _on_choice(self, event: Any) -> None:
        if self._is_held():
            return  # a class poll asks this now
        ex = self.instance.exercise if self.instance is not None else None
        index = choice_index(ex, event.target.value)
        if index is None:
            return

        def run() -> None:
            with self.lock:
                step = self._step()
                if step is None or step.exercise is not ex:
                    return
                self.chosen = index  # highlighted at once, and while the check runs
                with self.session.batch():
                    self.exercise_html.content = self._exercise_block(step)
                self._check_async(str(index), self._token, save=True)

        self._guarded(run)

    def _on_hint(self, _event: Any) -> None:
        if self._is_held():
            return  # a class poll asks this now

        def run() -> None:
            with self.lock:
                step = self._step()
                if step is None or step.exercise is None or self.lesson is None:
                    return
                total = len(step.exercise.hints_html)
                self.hints_shown = min(total, self.hints_shown + 1)
                sid = self.student_id
                assert sid is not None
                lesson_id, index, shown = self.lesson.lesson_id, self.step_index, self.hints_shown
                self._save(lambda: self.store.record_hints(sid, lesson_id, index, shown))
                with self.session.batch():
                    self._render_hints(step)

        self._guarded(run)

    def _on_reveal(self, _event: Any) -> None:
        if self._is_held():
            return  # a class poll asks this now

        def run() -> None:
            with self.lock:
                step = self._step()
                if step is None or self.instance is None or self.lesson is None:
                    return
                self.revealed = True
                sid = self.student_id
                assert sid is not None
                lesson_id, index = self.lesson.lesson_id, self.step_index
                self._save(lambda: self.store.record_reveal(sid, lesson_id, index))
                with self.session.batch():
                    self._render_solution()
                    self._show_values()
                    self.exercise_html.content = self._exercise_block(step)
                    self._refresh_header(step)
                    self._render_complete(step)
                    self._refresh_list()

        self._guarded(run)

    # ------------------------------------------------------------------ checking

    def _check_async(self, answer: str, token: int, *, save: bool) -> None:
        """Check now (numeric, choice) or on the worker thread (symbolic: sympy)."""
        instance = self.instance
        if instance is None:
            return
        if isinstance(instance.exercise, SymbolicExercise):
            self.feedback_html.content = self._feedback_block("checking", "Checking your formula…")
            future: Future[Feedback] = self.catalogue.executor.submit(
                check_answer, instance, answer
            )
            future.add_done_callback(lambda f: self._finish(f, instance, answer, token, save))
            return
        feedback = check_answer(instance, answer)
        self._finish_feedback(feedback, instance, answer, token, save)

    def _finish(
        self,
        future: Future[Feedback],
        instance: ExerciseInstance,
        answer: str,
        token: int,
        save: bool,
    ) -> None:
        try:
            feedback = future.result()
        except Exception:
            log.exception("checking a symbolic answer failed")
            feedback = Feedback(
                "invalid", "That formula could not be checked. Try writing it differently."
            )
        if self.session.closed:
            return
        self._finish_feedback(feedback, instance, answer, token, save)

    def _finish_feedback(
        self, feedback: Feedback, instance: ExerciseInstance, answer: str, token: int, save: bool
    ) -> None:
        with self.lock:
            if token != self._token or self.lesson is None or self._is_held():
                return  # the student has moved on, or a class poll asks this now
            sid = self.student_id
            assert sid is not None
            lesson_id, index = instance.lesson_id, instance.step_index
            if save:
                self._save(
                    lambda: self.store.record_attempt(
                        sid, lesson_id, index, answer, feedback.status
                    )
                )
            if feedback.correct:
                self.solved = True
            step = self._step()
            with self.session.batch():
                self.feedback_html.content = self._feedback_block(feedback.status, feedback.html)
                if step is not None:
                    if self.solved:
                        self._show_values()
                        self.exercise_html.content = self._exercise_block(step)
                        self._render_solution()  # a right answer shows the worked solution
                    self._refresh_header(step)
                    self._render_complete(step)
                self._refresh_list()

    def _save(self, write: Callable[[], object]) -> None:
        try:
            write()
        except Exception as exc:
            log.exception("progress store write failed")
            notice = f"Progress could not be saved: {exc}"
            notices = self.catalogue.notices
            if notice not in notices and len(notices) < 20:  # every browser shows them
                notices.append(notice)
            self.notice_html_update()

    def notice_html_update(self) -> None:
        self.errors_html.content = self._errors_html()

    # ------------------------------------------------------------------ rendering

    def _step(self) -> Step | None:
        if self.lesson is None:
            return None
        return self.lesson.steps[self.step_index]

    def _must_hide(self, step: Step) -> bool:
        return _hides_answer(step) and not (self.solved or self.revealed)

    def _show_values(self) -> None:
        """Let the torque and matrix panels show their numbers again."""
        self.session.apply(
            lambda s: (
                s.replace(view=s.view.with_option(VALUES_HIDDEN_OPTION, False))
                if s.view.option(VALUES_HIDDEN_OPTION, False)
                else s
            )
        )

    def _render_step(self, step: Step, last_answer: str) -> None:
        self._refresh_header(step)
        self.text_html.content = (
            f'<div class="rdl-lesson" data-testid="lesson-text">{step.html}</div>'
        )
        if step.preset.arm is not None:  # only in a lecture: the mirror shows 2 links
            self._render_elsewhere(step, step.preset.arm)
            return
        ex = step.exercise
        instance = self.instance
        hold = self._held = self._hold()
        held = ex is not None and self._holds_here(hold)
        kind = "" if ex is None or held else ex.kind
        self.exercise_html.content = self._exercise_block(step) if ex is not None else ""
        self.answer_text.visible = kind in ("numeric", "symbolic")
        self.check_button.visible = kind in ("numeric", "symbolic")
        self.answer_text.value = last_answer if kind in ("numeric", "symbolic") else ""
        if isinstance(ex, ChoiceExercise):
            self.choice_buttons.options = tuple(_LETTERS[: len(ex.options)])
        self.choice_buttons.visible = kind == "choice"
        self.feedback_html.content = (
            f'<div class="rdl-fb" data-testid="exercise-held">{hold[2]}</div>'
            if held and hold is not None
            else ""
        )
        self.hint_button.visible = bool(kind and ex is not None and ex.hints_html)
        self.reveal_button.visible = bool(kind) and instance is not None
        if held:
            self.hints_html.content = ""
            self.solution_html.content = ""
            self._render_complete(step)
            return
        self._render_hints(step)
        self._render_solution()
        self._render_complete(step)

    def _render_elsewhere(self, step: Step, arm: str) -> None:
        """A step on another arm, in a lecture: its text, and where its arm is."""
        self.exercise_html.content = (
            '<div class="rdl-ex" data-testid="exercise-elsewhere">'
            f"This step opens the <strong>{html.escape(arm)}</strong> arm, which a lecture "
            "does not mirror: outside the lecture, open this lesson again to work on it "
            "live, with its exercise.</div>"
        )
        for handle in (
            self.answer_text,
            self.check_button,
            self.choice_buttons,
            self.hint_button,
            self.reveal_button,
        ):
            handle.visible = False
        self.feedback_html.content = ""
        self.hints_html.content = ""
        self.solution_html.content = ""
        self._render_complete(step)

    def _render_hints(self, step: Step) -> None:
        block, label, disabled = hints_html(step, self.hints_shown)
        if step.exercise is not None and step.exercise.hints_html:
            self.hint_button.label = label
            self.hint_button.disabled = disabled
        self.hints_html.content = block

    def _render_solution(self) -> None:
        """The worked solution: once shown on request, or once answered right."""
        if self.instance is None or self._is_held():
            self.solution_html.content = ""
            return
        self.solution_html.content = solution_block(
            self.instance, revealed=self.revealed, solved=self.solved
        )

    def _next_lesson(self) -> Lesson | None:
        lesson = self.lesson
        if lesson is None or lesson not in self.lessons:
            return None
        index = self.lessons.index(lesson)
        return self.lessons[index + 1] if index + 1 < len(self.lessons) else None

    def _render_complete(self, step: Step) -> None:
        """On the last step, once it is done, say the lesson is complete; offer the next."""
        lesson = self.lesson
        last = lesson is not None and self.step_index == len(lesson.steps) - 1
        done = step.exercise is None or self.solved or self.revealed or bool(step.preset.arm)
        if lesson is None or not last or not done:
            if self.complete_html.content:
                self.complete_html.content = ""
            self.next_lesson_button.visible = False
            return
        sid = self.student_id
        records = self.store.answers(sid, lesson.lesson_id) if sid else {}
        nxt = self._next_lesson()
        self.complete_html.content = complete_html(lesson, records, nxt)
        if nxt is not None:
            self.next_lesson_button.label = f"Next lesson: {nxt.number}. {nxt.title}"
        self.next_lesson_button.visible = nxt is not None

    def _exercise_block(self, step: Step) -> str:
        ex = step.exercise
        assert ex is not None
        unit = QUANTITIES[ex.quantity].unit if isinstance(ex, NumericExercise) else ""
        return exercise_html(
            step,
            self.instance,
            None if self._is_held() else self.chosen,  # a poll asks it: no marks
            unit=unit,
            hidden_note=_hides_answer(step) and not (self.solved or self.revealed),
        )

    @staticmethod
    def _feedback_block(status: str, body: str) -> str:
        return feedback_html(status, body)

    def _refresh_header(self, step: Step) -> None:
        lesson = self.lesson
        assert lesson is not None
        sid = self.student_id
        records = self.store.answers(sid, lesson.lesson_id) if sid else {}
        saved = self.store.position(sid, lesson.lesson_id) if sid else None
        furthest = saved.furthest if saved else self.step_index
        self.head_html.content = header_html(lesson, self.step_index, records, furthest)

    def _list_html(self) -> str:
        return (
            '<div class="rdl-list" data-testid="lesson-list"><p>Work through the lecture step '
            "by step. Each step sets the arm up for you; the sliders stay yours to explore. "
            "Click a lesson to open it where you left it.</p></div>"
        )

    def _errors_html(self) -> str:
        parts = []
        if self.catalogue.errors:
            items = "".join(
                f"<li><code>{html.escape(str(e))}</code></li>" for e in self.catalogue.errors
            )
            parts.append(
                '<div class="rdl-errors" data-testid="lesson-errors">'
                f"<p>These lesson files could not be loaded:</p><ul>{items}</ul></div>"
            )
        notices = list(self.catalogue.notices)
        if not self._storage_ok:
            notices.append("This browser blocks local storage, so a reload starts afresh.")
        if notices:
            items = "".join(f"<li>{html.escape(n)}</li>" for n in notices)
            parts.append(
                f'<div class="rdl-notice" data-testid="lesson-notice"><ul>{items}</ul></div>'
            )
        return "".join(parts)

    def _row_html(self, lesson: Lesson, saved: Any, records: dict[int, Any]) -> str:
        n_ex = sum(1 for s in lesson.steps if s.exercise is not None)
        solved = sum(1 for r in records.values() if r.solved)
        text = _progress_text(len(lesson.steps), n_ex, saved, solved)
        return (
            f'<div class="rdl-row" data-testid="lesson-row" data-lesson="{_attr(lesson.lesson_id)}"'
            f">{html.escape(text)}</div>"
        )

    def _refresh_list(self) -> None:
        sid = self.student_id
        positions = self.store.all_positions(sid) if sid else {}
        for lesson, row in zip(self.lessons, getattr(self, "lesson_rows", ()), strict=False):
            saved = positions.get(lesson.lesson_id)
            records = self.store.answers(sid, lesson.lesson_id) if sid and saved else {}
            content = self._row_html(lesson, saved, records)
            if row.content != content:
                row.content = content
        errors = self._errors_html()
        if self.errors_html.content != errors:
            self.errors_html.content = errors
