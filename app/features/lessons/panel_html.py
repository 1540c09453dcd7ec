"""The lesson panel's HTML: pure functions shared by the 2-link house's lessons tab
(app.features.lessons.tab) and the robot room's lesson panel (app.features.lessons.room_panel).

Nothing here imports viser or touches a store: each function takes what it shows.
Test hooks (``data-testid``): lesson-panel, lesson-title, lesson-step, lesson-progress,
exercise, exercise-prompt, exercise-options, exercise-symbols, exercise-feedback
(``data-status``), exercise-hints, exercise-solution, lesson-complete.
"""

from __future__ import annotations

import html
from collections.abc import Mapping
from typing import Any

from app.features.lessons.exercises import ExerciseInstance, solution_html
from app.features.lessons.expr import FUNCTIONS
from app.features.lessons.model import (
    ChoiceExercise,
    Lesson,
    NumericExercise,
    Step,
    SymbolicExercise,
)

__all__ = [
    "CSS",
    "LETTERS",
    "NAV",
    "attr",
    "choice_index",
    "complete_html",
    "exercise_html",
    "feedback_html",
    "header_html",
    "hints_html",
    "solution_block",
    "step_done",
]

LETTERS = "ABCDEFGH"
"""The labels of a choice exercise's options, in order."""
NAV = ("◀ Previous", "Next ▶")
"""The two step buttons."""

CSS = """
<style>
.rdl-lesson{font-size:0.9rem;line-height:1.45;padding:2px 10px 6px 10px;color:#1d1d22}
.rdl-lesson h4,.rdl-lesson h5,.rdl-lesson h6{font-size:0.95rem}
.rdl-lesson math[display=block]{font-size:1.02em}
.rdl-lesson code{background:#f1f1f4;padding:0 3px;border-radius:3px}
.rdl-lesson-head{padding:6px 10px 2px 10px}
.rdl-lesson-head .rdl-l-title{font-weight:700;font-size:0.95rem}
.rdl-lesson-head .rdl-l-step{color:#333;font-size:0.88rem;margin-top:2px}
.rdl-dots{display:flex;gap:3px;flex-wrap:wrap;margin:5px 0 2px 0}
.rdl-dot{width:14px;height:6px;border-radius:3px;background:#d6d6de}
.rdl-dot.rdl-seen{background:#9aa4b8}
.rdl-dot.rdl-done{background:#009E73}
.rdl-dot.rdl-here{outline:2px solid #0072B2;outline-offset:1px}
.rdl-ex{border-left:3px solid #0072B2;background:#f6f8fb;margin:4px 10px;padding:4px 8px;
 font-size:0.9rem;line-height:1.4}
.rdl-ex td{padding:1px 8px 1px 0}
.rdl-fb{margin:2px 10px 4px 10px;padding:4px 8px;border-radius:4px;font-size:0.9rem}
.rdl-fb[data-status=correct]{background:#e3f4ec;color:#0b5d3f}
.rdl-fb[data-status=wrong]{background:#fbeee2;color:#7a3300}
.rdl-fb[data-status=invalid]{background:#f3f0f7;color:#4b2d6b}
.rdl-fb[data-status=checking]{background:#f1f1f4;color:#444}
.rdl-hints,.rdl-sol{margin:2px 10px;padding:4px 8px;font-size:0.9rem;border-radius:4px}
.rdl-hints{background:#fff8e6}
.rdl-sol{background:#eef4fb}
.rdl-list{font-size:0.85rem;padding:0 4px}
.rdl-list p{margin:0.4em 0}
.rdl-list ol,.rdl-opts{list-style:none;padding-left:0.2em;margin:0.3em 0}
.rdl-list li{margin:1px 0}
.rdl-muted{color:#666}
.rdl-note{font-size:0.85em;color:#444;margin-top:0.3em}
.rdl-notice{font-size:0.8rem;color:#4b2d6b}
.rdl-errors{font-size:0.8rem;color:#7a3300}
.rdl-opts li{padding:1px 4px;border-radius:3px}
.rdl-opts li.rdl-chosen{background:#e7f0fa;outline:2px solid #0072B2}
.rdl-done-box{margin:4px 10px;padding:6px 8px;border-radius:4px;background:#e3f4ec;
 color:#0b5d3f;font-size:0.9rem}
.rdl-row{font-size:0.78rem;color:#555;padding:0 12px 4px 12px;margin-top:-4px}
</style>
"""


def choice_index(exercise: Any, letter: Any) -> int | None:
    """The option a pressed letter names in a choice exercise, or None for anything else
    (the browser can send anything)."""
    if not isinstance(exercise, ChoiceExercise):
        return None
    letters = LETTERS[: len(exercise.options)]
    value = str(letter)
    return letters.index(value) if len(value) == 1 and value in letters else None


def attr(value: object) -> str:
    """``value`` escaped for an HTML attribute."""
    return html.escape(str(value), quote=True)


def step_done(record: Any) -> bool:
    """A step's exercise counts as done once solved or its solution shown."""
    return bool(record.solved or record.revealed)


def feedback_html(status: str, body: str) -> str:
    """The verdict box under the answer (``body`` is already escaped HTML)."""
    return (
        f'<div class="rdl-fb" data-testid="exercise-feedback" data-status="{attr(status)}">'
        f"{body}</div>"
    )


def header_html(lesson: Lesson, step_index: int, records: Mapping[int, Any], furthest: int) -> str:
    """Title, "Step k of n" and one dot per step (seen, done, here)."""
    step = lesson.steps[step_index]
    dots = []
    for i, s in enumerate(lesson.steps):
        classes = ["rdl-dot"]
        if i <= furthest:
            classes.append("rdl-seen")
        if s.exercise is not None and i in records and step_done(records[i]):
            classes.append("rdl-done")
        if i == step_index:
            classes.append("rdl-here")
        dots.append(f'<span class="{" ".join(classes)}" title="{attr(s.title)}"></span>')
    n_ex = sum(1 for s in lesson.steps if s.exercise is not None)
    n_done = sum(
        1
        for i, s in enumerate(lesson.steps)
        if s.exercise is not None and i in records and records[i].solved
    )
    return (
        f'<div class="rdl-lesson-head" data-testid="lesson-panel" '
        f'data-lesson="{attr(lesson.lesson_id)}">'
        f'<div class="rdl-l-title" data-testid="lesson-title">Lesson {lesson.number}: '
        f"{html.escape(lesson.title)}</div>"
        f'<div class="rdl-l-step" data-testid="lesson-step" data-step="{step_index + 1}" '
        f'data-count="{len(lesson.steps)}">Step {step_index + 1} of {len(lesson.steps)}: '
        f"<strong>{html.escape(step.title)}</strong></div>"
        f'<div class="rdl-dots" data-testid="lesson-progress" data-solved="{n_done}" '
        f'data-exercises="{n_ex}" data-furthest="{furthest + 1}">{"".join(dots)}</div></div>'
    )


def hints_html(step: Step, shown: int) -> tuple[str, str, bool]:
    """(the hints shown so far, the Hint button's label, whether it is disabled)."""
    ex = step.exercise
    if ex is None or not ex.hints_html:
        return "", "Hint", True
    visible = ex.hints_html[:shown]
    total = len(ex.hints_html)
    label = f"Hint ({shown + 1} of {total})" if shown < total else "No more hints"
    body = "".join(
        f'<div class="rdl-hint"><strong>Hint {i + 1}.</strong> {h}</div>'
        for i, h in enumerate(visible)
    )
    block = (
        f'<div class="rdl-hints" data-testid="exercise-hints" data-shown="{len(visible)}">'
        f"{body}</div>"
        if visible
        else ""
    )
    return block, label, shown >= total


def solution_block(instance: ExerciseInstance, *, revealed: bool, solved: bool) -> str:
    """The worked solution: once shown on request, or once answered right."""
    if not (revealed or solved):
        return ""
    title = "Solution." if revealed and not solved else "Worked solution."
    return (
        f'<div class="rdl-sol" data-testid="exercise-solution"><strong>{title}</strong> '
        + solution_html(instance)
        + "</div>"
    )


def complete_html(lesson: Lesson, records: Mapping[int, Any], nxt: Lesson | None) -> str:
    """ "Lesson N complete", with the exercises solved and the next lesson offered."""
    n_ex = sum(1 for s in lesson.steps if s.exercise is not None)
    solved = sum(
        1
        for i, s in enumerate(lesson.steps)
        if s.exercise is not None and i in records and records[i].solved
    )
    exercises = f" You solved {solved} of its {n_ex} exercises." if n_ex else ""
    offer = (
        f" Next: Lesson {nxt.number}, {html.escape(nxt.title)}."
        if nxt is not None
        else " That was the last lesson: well done."
    )
    return (
        f'<div class="rdl-done-box" data-testid="lesson-complete" '
        f'data-lesson="{attr(lesson.lesson_id)}" '
        f'data-next="{attr(nxt.lesson_id if nxt is not None else "")}">'
        f"<strong>Lesson {lesson.number} complete.</strong> You have worked through all "
        f"{len(lesson.steps)} steps.{exercises}{offer}</div>"
    )


def exercise_html(
    step: Step,
    instance: ExerciseInstance | None,
    chosen: int | None,
    *,
    unit: str,
    hidden_note: bool,
) -> str:
    """The exercise card: prompt, givens, options or symbols, and what to type.

    ``unit`` is a numeric exercise's unit; ``hidden_note`` says that the panels hide
    their numbers until the exercise is answered."""
    ex = step.exercise
    assert ex is not None
    parts = [ex.prompt_html]
    if instance is not None and instance.givens_html:
        parts.append(instance.givens_html)
    if isinstance(ex, ChoiceExercise):
        items = "".join(
            f'<li data-letter="{LETTERS[i]}"'
            + (' class="rdl-chosen" data-chosen="1"' if i == chosen else "")
            + f"><strong>{LETTERS[i]}.</strong> {o.label_html}"
            + (" <em>(your answer)</em>" if i == chosen else "")
            + "</li>"
            for i, o in enumerate(ex.options)
        )
        parts.append(f'<ul class="rdl-opts" data-testid="exercise-options">{items}</ul>')
    if isinstance(ex, SymbolicExercise):
        names = " ".join(f"<code>{html.escape(s)}</code>" for s in ex.symbols)
        funcs = " ".join(f"<code>{f}</code>" for f in FUNCTIONS)
        parts.append(
            '<div class="rdl-note" data-testid="exercise-symbols">'
            f"Symbols: {names}<br>Functions: {funcs}, <code>pi</code>; "
            "write <code>^</code> for powers, e.g. <code>m2*lc2^2</code>.</div>"
        )
    if isinstance(ex, NumericExercise):
        parts.append(
            f'<div class="rdl-note">Type a number in {html.escape(unit)}; '
            "you may use a decimal point or comma.</div>"
        )
    if hidden_note:
        parts.append(
            '<div class="rdl-note">The numbers in the torque and matrix panels are '
            "hidden until you answer or show the solution.</div>"
        )
    return (
        f'<div class="rdl-ex" data-testid="exercise" data-kind="{attr(ex.kind)}">'
        f'<div data-testid="exercise-prompt">{parts[0]}</div>{"".join(parts[1:])}</div>'
    )
