"""How a lesson step reaches a 2-link session: its preset applied to the state, the
exercise posed on the arm on screen, and what a step hides while it is open."""

from __future__ import annotations

import dataclasses
import functools
from typing import TYPE_CHECKING, Any

from app.features.lessons.exercises import (
    ExerciseInstance,
    instantiate,
)
from app.features.lessons.model import (
    ChoiceExercise,
    NumericExercise,
    Preset,
    Step,
)
from app.features.lessons.quantities import QUANTITIES
from app.views.inertia import BOX_OPTION
from app.views.panels import VALUES_HIDDEN_OPTION

# --------------------------------------------------------------------------- helpers

if TYPE_CHECKING:
    from app.features.lessons.tab import LessonTab


def _progress_text(n_steps: int, n_exercises: int, saved: Any, solved: int) -> str:
    """One lesson's progress, e.g. ``step 3 of 8 · 5/8 steps, 2/3 exercises``."""
    if saved is None:
        text = f"not started · 0/{n_steps} steps"
    else:
        text = f"step {saved.step + 1} of {n_steps} · {saved.furthest + 1}/{n_steps} steps"
    if n_exercises:
        text += f", {solved}/{n_exercises} exercises"
    return text


def _choice_index(step: Step, answer: str) -> int | None:
    """The option index a stored choice answer names, or None."""
    ex = step.exercise
    if not isinstance(ex, ChoiceExercise) or not answer.isdigit():
        return None
    index = int(answer)
    return index if index < len(ex.options) else None


def _hides_answer(step: Step) -> bool:
    """True when the torque or matrix panel would show the exercise's answer.

    (The free-body numbers appear only in the free-body view, which numeric exercises
    do not use: the loader refuses it.)"""
    ex = step.exercise
    if step.preset.arm is not None:  # the robot room hides its own numbers
        return False
    if isinstance(ex, NumericExercise):
        return QUANTITIES[ex.quantity].source == "terms"
    if isinstance(ex, ChoiceExercise):
        return any(QUANTITIES[o.quantity].source == "terms" for o in ex.options)
    return False


@functools.lru_cache(maxsize=256)
def posed_on(
    exercise: NumericExercise, preset: Preset, lesson_id: str, step_index: int
) -> ExerciseInstance:
    """A numeric exercise posed on exactly ``preset`` (no randomisation).

    Cached: every follower of a lecture is shown the same arm, so the expected value
    and the givens (MathML) are worked out once per arm, not once per student.
    """
    fixed = dataclasses.replace(exercise, randomize=None)
    return dataclasses.replace(
        instantiate(fixed, preset, lesson_id, step_index, ""), exercise=exercise
    )


def _same_arm(preset: Preset, state: Any) -> bool:
    return (preset.q, preset.qd, preset.qdd, preset.params) == (
        tuple(state.q),
        tuple(state.qd),
        tuple(state.qdd),
        state.params,
    )


class _ScreenPose:
    """A session view: while the arm on screen is the class's (a lecture's presenter
    and followers), the open numeric exercise is posed on the arm that is drawn."""

    def __init__(self, tab: LessonTab) -> None:
        self._tab = tab

    def update(self, state: Any, derived: Any, previous: Any) -> None:
        if previous is not None and _same_arm_states(previous, state):
            return
        self._tab.pose_on_screen(state)


def _same_arm_states(a: Any, b: Any) -> bool:
    return (a.q, a.qd, a.qdd, a.params) == (b.q, b.qd, b.qdd, b.params)


def apply_preset_to_state(state: Any, preset: Preset, *, hide_values: bool = False) -> Any:
    """``state`` with the preset's q, q̇, q̈, arm, view mode, terms and box (pure).

    ``hide_values`` asks the torque and matrix panels to hide their numbers
    (``VALUES_HIDDEN_OPTION``) while an exercise about them is unanswered.
    """
    from app.state import ViewOptions

    view = state.view
    extra = {k: v for k, v in view.extra if k not in (BOX_OPTION, VALUES_HIDDEN_OPTION)}
    if preset.box is not None:
        b = preset.box
        extra[BOX_OPTION] = (b.m, b.w, b.l, b.h)
    if hide_values:
        extra[VALUES_HIDDEN_OPTION] = True
    new_view = ViewOptions(
        visible_terms=frozenset(preset.terms),
        mode=preset.view,
        extra=tuple(sorted(extra.items())),
    )
    return state.replace(
        q=preset.q, qd=preset.qd, qdd=preset.qdd, params=preset.params, view=new_view
    )
