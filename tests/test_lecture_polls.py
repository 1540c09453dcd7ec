"""Polls without a server: typed questions, escaping, the lessons' questions, the QR code."""

from __future__ import annotations

import html
import re

import pytest

from app.features.lecture import polls
from app.features.lecture.polls import histogram_html, lesson_questions, poll_card_html, typed_poll
from app.features.lecture.qr import qr_matrix, qr_svg
from app.features.lecture.store import Poll
from app.features.lessons import load_all
from app.physics import torque_terms
from app.resources import data_dir

ATTACK = '<img src=x onerror="alert(1)">&amp;</div>'


def _poll(status: str = "open", correct: int | None = 1) -> Poll:
    text, question_html, options, _ = typed_poll(ATTACK, f"{ATTACK}\nplain option", None)
    return Poll(7, 1, "typed", text, question_html, options, correct, status)  # type: ignore[arg-type]


def test_typed_text_is_escaped_everywhere_it_is_shown() -> None:
    poll = _poll("revealed")
    pieces = [
        histogram_html(poll, [3, 1], show_correct=True),
        poll_card_html(poll, 0, [3, 1]),
        poll_card_html(_poll("open"), None, None),
    ]
    for piece in pieces:
        assert "<img" not in piece
        assert 'onerror="' not in piece
        assert html.escape(ATTACK) in piece  # shown as text, once escaped
    assert poll.options[0].text == ATTACK  # the CSV gets the text as typed


def test_typed_poll_checks_each_field_by_name() -> None:
    with pytest.raises(ValueError, match=r"^Question:"):
        typed_poll("   ", "a\nb", None)
    with pytest.raises(ValueError, match=r"^Options: write 2 to 8"):
        typed_poll("q?", "only one", None)
    with pytest.raises(ValueError, match=r"^Options: write 2 to 8"):
        typed_poll("q?", "\n".join("abcdefghi"), None)
    with pytest.raises(ValueError, match=r"^Correct answer: 'C'"):
        typed_poll("q?", "a\nb", "C")
    with pytest.raises(ValueError, match=r"^Options: option B has 201"):
        typed_poll("q?", "a\n" + "x" * 201, None)
    text, _, options, correct = typed_poll(
        "  Which   is  zero? ", "\n  inertial \n\nCoriolis\n", "b"
    )
    assert text == "Which is zero?"
    assert [o.text for o in options] == ["inertial", "Coriolis"]
    assert correct == 1


def test_histogram_counts_and_the_correct_bar() -> None:
    poll = _poll("revealed")
    shown = histogram_html(poll, [3, 5], show_correct=True)
    counts = dict(re.findall(r'data-testid="poll-count-(\d)" data-count="(\d+)"', shown))
    assert counts == {"0": "3", "1": "5"}
    assert 'data-total="8"' in shown
    rows = re.findall(r'data-testid="poll-row-\d" data-correct="(\d)"', shown)
    assert rows == ["0", "1"]
    hidden = histogram_html(poll, [3, 5], show_correct=False)
    assert re.findall(r'data-testid="poll-row-\d" data-correct="(\d)"', hidden) == ["0", "0"]


def test_the_card_says_what_the_student_picked_and_the_result() -> None:
    open_card = poll_card_html(_poll("open"), 1, None)
    assert 'data-answer="B"' in open_card and "change it" in open_card
    assert "poll-histogram" not in open_card  # no peeking before the reveal
    right = poll_card_html(_poll("revealed", correct=1), 1, [0, 1])
    wrong = poll_card_html(_poll("revealed", correct=1), 0, [1, 0])
    assert "Right!" in right and "Not this time." in wrong
    assert 'data-revealed="1"' in right
    closed = poll_card_html(_poll("closed"), 1, None)
    assert 'data-poll="none"' in closed


def test_lesson_questions_keep_the_answer_the_physics_gives() -> None:
    lessons, errors = load_all(data_dir("lessons"))
    assert not errors
    questions = {q.title: q for q in lesson_questions(lessons)}
    assert questions, "the shipped lessons have multiple-choice exercises"
    for question in questions.values():
        assert question.exercise.options and 0 <= question.exercise.correct_index < len(
            question.exercise.options
        )

    # Independently of the lessons' own checker: at rest, only gravity is non-zero at joint 1.
    (at_rest,) = [q for t, q in questions.items() if "at rest" in t]
    lesson = next(x for x in lessons if x.lesson_id == at_rest.lesson_id)
    preset = lesson.steps[at_rest.step].preset
    terms = torque_terms(preset.params, preset.q, preset.qd, preset.qdd)
    nonzero = [name for name in ("inertial", "coupling", "centripetal", "coriolis", "gravity")
               if abs(float(getattr(terms, name)[0])) > 1e-12]  # fmt: skip
    assert nonzero == ["gravity"]
    correct = at_rest.options()[at_rest.exercise.correct_index]
    assert "gravity" in correct.text


def test_the_qr_svg_draws_exactly_the_qr_modules() -> None:
    url = "http://192.168.10.20:8080/"
    matrix = qr_matrix(url)
    svg = qr_svg(url)
    n = len(matrix)
    assert f'data-modules="{n}"' in svg and html.escape(url) in svg
    quiet = 4
    dark: set[tuple[int, int]] = set()
    for x, y, w in re.findall(r"M(\d+) (\d+)h(\d+)v1h-\3z", svg):
        for dx in range(int(w)):
            dark.add((int(x) + dx - quiet, int(y) - quiet))
    expected = {(x, y) for y, row in enumerate(matrix) for x, on in enumerate(row) if on}
    assert dark == expected
    # The three finder patterns: 7x7 dark rings in three corners.
    for ox, oy in ((0, 0), (n - 7, 0), (0, n - 7)):
        ring = {(ox + i, oy) for i in range(7)} | {(ox, oy + i) for i in range(7)}
        assert ring <= expected


def test_lesson_math_reads_linearly_in_the_csv() -> None:
    lessons, _errors = load_all(data_dir("lessons"))
    texts = {o.text for q in lesson_questions(lessons) for o in q.options()}
    assert "the centripetal term at joint 1, −hθ̇_2^2" in texts
    assert "Coriolis, −2hθ̇_1θ̇_2" in texts
    fraction = (
        "<p>so <math><mfrac><mrow><mi>a</mi><mo>+</mo><mi>b</mi></mrow><mn>2</mn></mfrac>"
        "<msubsup><mi>x</mi><mi>i</mi><mn>2</mn></msubsup><mo>&lt;</mo></math> holds</p>"
    )
    assert polls._text_of(fraction) == "so (a+b)/2x_i^2< holds"
    # Markup that is not XML (an HTML entity) falls back to the bare text.
    assert polls._text_of(fraction.replace("&lt;", "&nbsp;")) == "so a+b2xi2 holds"
