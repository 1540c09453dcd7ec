"""Polls, "predict, then reveal": the presenter asks, students answer, the presenter reveals.

- A question comes from a lesson (its multiple-choice exercises, with the answer
  the physics core decided for that step) or is typed by the presenter.
- Each student has one answer per poll and may change it until the reveal.
- The presenter sees a live histogram; the students see it, with the correct
  option marked, once it is revealed.
- Everything is written to the ``PollStore`` as it happens, so a restarted server
  shows the same poll, the same answers and the same reveal.

Every text a person typed (question, options) is escaped with ``html.escape``
before it is put into HTML; lesson prompts are the lessons' own rendered HTML.

Test hooks: ``poll-card`` (student), ``poll-histogram`` with ``poll-count-<i>``
(``data-count``) and ``data-correct`` on the correct bar, ``poll-status``.
"""

from __future__ import annotations

import contextlib
import functools
import html
import logging
import re
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from app.features.lecture.identity import IdentityRefused
from app.features.lecture.store import Poll, PollOption, PollStore
from app.protocols import SessionAPI
from app.viser_compat import handle_uuid

if TYPE_CHECKING:
    from app.features.lessons.model import ChoiceExercise, Lesson

__all__ = [
    "LETTERS",
    "MAX_OPTIONS",
    "POLL_CSS",
    "LessonQuestion",
    "PollBoard",
    "PollView",
    "histogram_html",
    "lesson_questions",
    "lesson_source",
    "lesson_step",
    "poll_card_html",
    "typed_poll",
]

log = logging.getLogger(__name__)

LETTERS = "ABCDEFGH"
MAX_OPTIONS = len(LETTERS)
MAX_QUESTION_CHARS = 500
MAX_OPTION_CHARS = 200
_REFRESH_S = 0.25  # the presenter's histogram is redrawn at most 4 times a second

POLL_CSS = """<style>
.rdl-poll{font-size:0.88rem;line-height:1.4;padding:6px 10px;margin:2px 0;border-radius:4px;
 background:#f6f8fb;border-left:4px solid #56B4E9;color:#15151a}
.rdl-poll .rdl-q{font-weight:600;margin-bottom:4px}
.rdl-poll ol{list-style:none;padding-left:0;margin:2px 0}
.rdl-poll li{margin:2px 0}
.rdl-poll .rdl-l{display:inline-block;min-width:1.4em;font-weight:700}
.rdl-poll li[data-correct="1"]{color:#0b5d3f;font-weight:700}
.rdl-poll .rdl-mine{color:#0a2f4f;margin-top:4px}
.rdl-hist{width:100%;margin-top:4px}
.rdl-hrow{margin:0 0 6px 0}
.rdl-htext{font-size:0.85rem;line-height:1.3;overflow-wrap:anywhere}
.rdl-hline{display:flex;align-items:center;gap:6px;margin-top:1px}
.rdl-htrack{flex:1 1 auto;min-width:40px;background:#eeeef2;border-radius:2px}
.rdl-hist .rdl-bar{height:12px;background:#0072B2;border-radius:2px;min-width:1px}
.rdl-hist .rdl-n{flex:none;min-width:2.2em;text-align:right;font-variant-numeric:tabular-nums;
 font-size:0.85rem}
.rdl-hrow[data-correct="1"] .rdl-bar{background:#009E73}
.rdl-hrow[data-correct="1"] .rdl-htext,.rdl-hrow[data-correct="1"] .rdl-n{font-weight:700}
.rdl-muted{color:#555}
</style>"""


def _option_list(poll: Poll, correct: int | None) -> str:
    items = []
    for i, option in enumerate(poll.options):
        flag = "1" if correct == i else "0"
        mark = " ✓" if correct == i else ""
        items.append(
            f'<li data-correct="{flag}"><span class="rdl-l">{LETTERS[i]}</span> '
            f"{option.html}{mark}</li>"
        )
    return f'<ol data-testid="poll-options">{"".join(items)}</ol>'


def histogram_html(poll: Poll, counts: Sequence[int], *, show_correct: bool) -> str:
    """A row per option: its letter and text across the whole width, and under it a
    bar with the count; the correct row is green once ``show_correct``."""
    total = sum(counts)
    peak = max([*counts, 1])
    rows = []
    for i, option in enumerate(poll.options):
        n = counts[i] if i < len(counts) else 0
        correct = show_correct and poll.correct_index == i
        width = 100.0 * n / peak
        mark = " ✓" if correct else ""
        rows.append(
            f'<div class="rdl-hrow" data-testid="poll-row-{i}" data-correct="{int(correct)}">'
            f'<div class="rdl-htext"><span class="rdl-l">{LETTERS[i]}</span> {option.html}{mark}'
            "</div>"
            f'<div class="rdl-hline"><div class="rdl-htrack">'
            f'<div class="rdl-bar" style="width:{width:.1f}%"></div></div>'
            f'<span class="rdl-n" data-testid="poll-count-{i}" data-count="{n}">{n}</span>'
            "</div></div>"
        )
    return (
        f'<div class="rdl-hist" data-testid="poll-histogram" data-total="{total}">'
        f"{''.join(rows)}</div>"
        f'<div class="rdl-muted">{total} answer{"" if total == 1 else "s"}</div>'
    )


def poll_card_html(poll: Poll | None, mine: int | None, counts: Sequence[int] | None) -> str:
    """The student's card: question, options, their answer; after the reveal, the result."""
    if poll is None or poll.status == "closed":
        return '<div data-testid="poll-card" data-poll="none"></div>'
    revealed = poll.revealed and poll.correct_index is not None
    correct = poll.correct_index if revealed else None
    if mine is None:
        yours = "Pick your answer below." if poll.accepting else "You did not answer this one."
    else:
        yours = f"Your answer: <b>{LETTERS[mine]}</b>."
        if poll.accepting:
            yours += " You can change it until the presenter reveals the answer."
        elif revealed:
            yours += " Right!" if mine == poll.correct_index else " Not this time."
    body = [
        '<div class="rdl-poll">',
        f'<div class="rdl-q">Poll: {poll.question_html}</div>',
        _option_list(poll, correct),
        f'<div class="rdl-mine">{yours}</div>',
    ]
    if revealed and counts is not None:
        body.append(histogram_html(poll, counts, show_correct=True))
    elif poll.revealed:
        body.append('<div class="rdl-muted">This question has no single right answer.</div>')
    body.append("</div>")
    mine_attr = "" if mine is None else LETTERS[mine]
    return (
        f'<div data-testid="poll-card" data-poll="{poll.poll_id}" data-answer="{mine_attr}" '
        f'data-revealed="{1 if poll.revealed else 0}">{"".join(body)}</div>'
    )


# --------------------------------------------------------------------------- sources


@dataclass(frozen=True)
class LessonQuestion:
    """A multiple-choice exercise of a lesson step, ready to be asked as a poll."""

    title: str
    lesson_id: str
    step: int
    exercise: ChoiceExercise

    @property
    def question_text(self) -> str:
        """The prompt as plain text (the CSV's question column)."""
        return _text_of(self.exercise.prompt_html)

    def options(self) -> tuple[PollOption, ...]:
        """The exercise's options (lesson HTML; the plain text is the HTML's text)."""
        return tuple(
            PollOption(_text_of(o.label_html), o.label_html) for o in self.exercise.options
        )


def _text_of(fragment: str) -> str:
    """Readable plain text of a lesson HTML fragment (for the CSV and the dropdown).

    Math is written out linearly: a dot or two over a symbol become combining
    accents (θ̇, θ̈), subscripts ``_``, superscripts ``^`` and fractions ``( )/( )``.
    """
    text = _MATH.sub(lambda m: html.escape(_math_text(m.group(0)), quote=False), fragment)
    text = re.sub(r"<[^>]+>", "", text)
    return " ".join(html.unescape(text).split())


_MATH = re.compile(r"<math\b.*?</math>", re.S)
_ACCENTS = {"\u02d9": "\u0307", ".": "\u0307", "\u00a8": "\u0308", "..": "\u0308"}


def _math_text(source: str) -> str:
    import xml.etree.ElementTree as ET

    try:
        root = ET.fromstring(source)  # MathML here is XML (numeric character references)
    except ET.ParseError:
        return html.unescape(re.sub(r"<[^>]+>", "", source))

    def text(node: ET.Element) -> str:
        tag = node.tag.rsplit("}", 1)[-1]
        parts = [text(child) for child in node]
        if tag in ("mi", "mn", "mo", "mtext", "ms"):
            return (node.text or "").strip()
        if tag == "annotation":
            return ""
        if tag == "msub" and len(parts) == 2:
            return f"{parts[0]}_{_group(parts[1])}"
        if tag == "msup" and len(parts) == 2:
            return f"{parts[0]}^{_group(parts[1])}"
        if tag == "msubsup" and len(parts) == 3:
            return f"{parts[0]}_{_group(parts[1])}^{_group(parts[2])}"
        if tag == "mover" and len(parts) == 2:
            accent = _ACCENTS.get(parts[1])
            return parts[0] + accent if accent else f"{parts[0]}{parts[1]}"
        if tag == "mfrac" and len(parts) == 2:
            return f"{_group(parts[0])}/{_group(parts[1])}"
        if tag == "msqrt":
            return f"sqrt({''.join(parts)})"
        return "".join(parts)

    return text(root)


def _group(part: str) -> str:
    return part if len(part) <= 1 or part.isalnum() else f"({part})"


def lesson_questions(lessons: Sequence[Lesson]) -> list[LessonQuestion]:
    """Every step with a multiple-choice exercise, in lesson order."""
    from app.features.lessons.model import ChoiceExercise

    out = []
    for lesson in lessons:
        for k, step in enumerate(lesson.steps):
            if (
                isinstance(step.exercise, ChoiceExercise)
                and 2 <= len(step.exercise.options) <= MAX_OPTIONS
            ):
                title = f"{lesson.number}.{k + 1} {step.title}"
                out.append(LessonQuestion(title, lesson.lesson_id, k, step.exercise))
    return out


_LESSON_SOURCE = re.compile(r"lesson (\S+) step ([1-9][0-9]*)")


def lesson_source(lesson_id: str, step: int) -> str:
    """The ``source`` of a poll that asks lesson ``lesson_id``'s step ``step`` (0-based)."""
    return f"lesson {lesson_id} step {step + 1}"


def lesson_step(poll: Poll) -> tuple[str, int] | None:
    """The (lesson id, 0-based step) a poll asks, or None for a typed question."""
    found = _LESSON_SOURCE.fullmatch(poll.source)
    return None if found is None else (found.group(1), int(found.group(2)) - 1)


def typed_poll(
    question: str, options_text: str, correct: str | None
) -> tuple[str, str, tuple[PollOption, ...], int | None]:
    """Check a presenter-typed question; returns (text, html, options, correct index).

    ``options_text`` holds one option per line; ``correct`` is a letter or None.
    Raises ValueError naming the field for an empty question, fewer than 2 or more
    than 8 options, over-long text, or a correct letter that is not an option.
    """
    q = " ".join(str(question).split())
    if not q:
        raise ValueError("Question: type the question first")
    if len(q) > MAX_QUESTION_CHARS:
        raise ValueError(f"Question: at most {MAX_QUESTION_CHARS} characters (got {len(q)})")
    lines = [" ".join(line.split()) for line in str(options_text).splitlines()]
    lines = [line for line in lines if line]
    if not 2 <= len(lines) <= MAX_OPTIONS:
        raise ValueError(
            f"Options: write 2 to {MAX_OPTIONS} options, one per line (got {len(lines)})"
        )
    for i, line in enumerate(lines):
        if len(line) > MAX_OPTION_CHARS:
            raise ValueError(
                f"Options: option {LETTERS[i]} has {len(line)} characters "
                f"(at most {MAX_OPTION_CHARS})"
            )
    index: int | None = None
    if correct:
        letter = correct.strip().upper()
        if len(letter) != 1 or letter not in LETTERS[: len(lines)]:
            raise ValueError(
                f"Correct answer: {correct!r} is not one of the options "
                f"{', '.join(LETTERS[: len(lines)])}"
            )
        index = LETTERS.index(letter)
    options = tuple(PollOption(line, html.escape(line)) for line in lines)
    return q, html.escape(q), options, index


# --------------------------------------------------------------------------- board


class PollView:
    """One student's poll card: an HTML card and a button group A, B, C, ..."""

    def __init__(self, board: PollBoard, session: SessionAPI, order: float) -> None:
        self.board = board
        self.session = session
        self.student_id: str | None = None
        self.lock = threading.Lock()
        gui = session.gui
        poll = board.current
        gui.add_html(POLL_CSS, order=order)
        self.card = gui.add_html(poll_card_html(poll, None, None), order=order + 0.01)
        letters = self._letters(poll)
        self.buttons = gui.add_button_group(
            "Answer", letters, visible=poll is not None and poll.accepting, order=order + 0.02
        )
        self.buttons.on_click(self._on_click)
        self.input_uuids = (handle_uuid(self.buttons),)
        self._shown: tuple[object, ...] | None = None

    @staticmethod
    def _letters(poll: Poll | None) -> tuple[str, ...]:
        n = len(poll.options) if poll is not None else 2
        return tuple(LETTERS[:n])

    def _on_click(self, event: Any) -> None:
        letter = str(self.buttons.value)
        self.board.answer(self, letter)

    def show(self, poll: Poll | None, mine: int | None, counts: Sequence[int] | None) -> None:
        """Redraw the card (nothing is sent when nothing changed)."""
        key = (
            None if poll is None else (poll.poll_id, poll.status),
            mine,
            tuple(counts) if counts is not None else None,
        )
        if key == self._shown:
            return
        self._shown = key
        with self.session.batch():
            self.card.content = poll_card_html(poll, mine, counts)
            accepting = poll is not None and poll.accepting
            if accepting:
                letters = self._letters(poll)
                if tuple(self.buttons.options) != letters:
                    self.buttons.options = letters
            self.buttons.visible = accepting


class PollBoard:
    """The lecture's polls: the current one, the answers, and every browser showing them."""

    def __init__(
        self,
        store: PollStore,
        lecture_id: int,
        *,
        identify: Callable[[Any], str],
        schedule: Callable[[Callable[[], None]], None] | None = None,
        on_change: Callable[[Poll | None, bool], None] | None = None,
    ) -> None:
        self.store = store
        # on_change(poll, relay): after a poll is asked, revealed or closed; relay is
        # False when the change came from another worker (PollBoard.reload).
        self._on_change = on_change
        self.lecture_id = lecture_id
        self._identify = identify
        self._schedule = schedule or (lambda fn: fn())
        self._lock = threading.RLock()
        self.current: Poll | None = store.current_poll(lecture_id)
        self._views: dict[int, PollView] = {}
        self._presenters: dict[int, Callable[[], None]] = {}
        self._timer: threading.Timer | None = None
        self.on_answer: Callable[[], None] | None = None
        """Called after each answer stored here (other workers redraw their presenters'
        histograms; app.cluster.lecture)."""

    # ------------------------------------------------------------------ registering

    def student_view(self, session: SessionAPI, *, order: float) -> PollView:
        """Create the poll card of a student session and keep it up to date."""
        view = PollView(self, session, order)
        with self._lock:
            self._views[session.client.client_id] = view
        poll = self.current
        if poll is not None:
            self._schedule(functools.partial(self._refresh_student, view, poll))
        return view

    def forget(self, session: SessionAPI) -> None:
        """A browser left."""
        with self._lock:
            self._views.pop(session.client.client_id, None)
            self._presenters.pop(session.client.client_id, None)

    def watch(self, session: SessionAPI, redraw: Callable[[], None]) -> None:
        """Call ``redraw()`` (throttled) whenever the poll or its answers change."""
        with self._lock:
            self._presenters[session.client.client_id] = redraw

    # ------------------------------------------------------------------ presenter actions

    def ask(
        self,
        *,
        source: str,
        question_text: str,
        question_html: str,
        options: Sequence[PollOption],
        correct_index: int | None,
    ) -> Poll:
        """Open a new poll (closing the previous one) and show it to every student."""
        poll = self.store.create_poll(
            self.lecture_id,
            source=source,
            question_text=question_text,
            question_html=question_html,
            options=options,
            correct_index=correct_index,
        )
        with self._lock:
            self.current = poll
        self._broadcast()
        return poll

    def reveal(self) -> Poll | None:
        """Show the correct answer (and the histogram) to everybody; answers are frozen."""
        return self._set_status("revealed")

    def close(self) -> Poll | None:
        """Take the poll off every screen (its answers stay in the store)."""
        poll = self._set_status("closed")
        with self._lock:
            self.current = None
        self._broadcast()
        return poll

    def _set_status(self, status: str) -> Poll | None:
        with self._lock:
            poll = self.current
        if poll is None:
            return None
        updated = self.store.set_status(poll.poll_id, status)  # type: ignore[arg-type]
        with self._lock:
            self.current = updated if updated is not None and status != "closed" else None
        self._broadcast()
        return updated

    def counts(self) -> list[int]:
        """Answers per option of the current poll."""
        poll = self.current
        return [] if poll is None else self.store.counts(poll.poll_id, len(poll.options))

    # ------------------------------------------------------------------ answers

    def answer(self, view: PollView, letter: str) -> bool:
        """A student picked ``letter``; stored if the poll still accepts answers."""
        poll = self.current
        if poll is None or not poll.accepting:
            return False
        if len(letter) != 1 or letter not in LETTERS[: len(poll.options)]:
            log.warning("ignored an answer %r that is not an option", letter[:20])
            return False
        index = LETTERS.index(letter)
        with view.lock:
            if view.student_id is None:
                try:
                    view.student_id = self._identify(view.session)
                except IdentityRefused as exc:  # too many new ids from its address
                    _tell(view.session, str(exc))
                    return False
            if not self.store.answer(poll.poll_id, view.student_id, index):
                return False
            if poll is self.current:
                view.show(poll, index, None)
        self._presenters_changed()
        if self.on_answer is not None:
            self.on_answer()
        return True

    def reload(self) -> None:
        """Another worker asked, revealed or closed a poll: read the store, redraw here."""
        poll = self.store.current_poll(self.lecture_id)
        with self._lock:
            self.current = poll
        self._broadcast(relay=False)

    def answers_changed(self) -> None:
        """Another worker stored an answer: redraw the presenters' histograms (throttled)."""
        self._presenters_changed()

    # ------------------------------------------------------------------ redrawing

    def _refresh_student(self, view: PollView, poll: Poll | None) -> None:
        # Runs on a worker: finding the student's id may wait for the browser.
        if view.session.closed:
            return
        with view.lock:
            mine = None
            if poll is not None:
                if view.student_id is None:
                    with contextlib.suppress(IdentityRefused):  # asked again on a vote
                        view.student_id = self._identify(view.session)
                if view.student_id is not None:
                    mine = self.store.answer_of(poll.poll_id, view.student_id)
            counts = self.counts() if poll is not None and poll.revealed else None
            if poll is self.current:
                view.show(poll, mine, counts)

    def _broadcast(self, *, relay: bool = True) -> None:
        poll = self.current
        with self._lock:
            views = list(self._views.values())
        for view in views:
            self._schedule(functools.partial(self._refresh_student, view, poll))
        self._presenters_changed(now=True)
        if self._on_change is not None:
            self._on_change(poll, relay)

    def _presenters_changed(self, *, now: bool = False) -> None:
        if now:
            self._redraw_presenters()
            return
        with self._lock:
            if self._timer is not None:
                return
            self._timer = threading.Timer(_REFRESH_S, self._redraw_presenters)
            self._timer.daemon = True
            self._timer.start()

    def _redraw_presenters(self) -> None:
        with self._lock:
            self._timer = None
            redraws = list(self._presenters.values())
        for redraw in redraws:
            try:
                redraw()
            except Exception:
                log.exception("redrawing a presenter's poll panel failed")


def _tell(session: SessionAPI, text: str) -> None:
    """Show a short notice in one student's browser (a vote that was not counted)."""
    try:
        session.client.add_notification(
            "Your vote was not counted", text, auto_close_seconds=8.0, color="yellow"
        )
        session.client.flush()
    except Exception:
        log.warning("could not tell client %s: %s", session.client.client_id, text)
