"""One answer never stalls the server: hostile answers get a Feedback quickly, sympy runs
only in child processes with CPU and memory limits, a check over its limit is answered
"too complex to check; simplify your expression" and its child is replaced, students
checking at once do not wait for each other, and the children do not outlive the pool.

Time bounds here are liveness checks (a generous 5 s); what the tests assert is the
verdict, who did the work and which processes exist."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from app.features.lessons import Feedback, check_answer, instantiate, load_lesson, sandbox
from app.features.lessons.exercises import MAX_ANSWER_LENGTH
from app.features.lessons.model import SymbolicExercise
from app.features.lessons.sandbox import TOO_COMPLEX, CheckerPool, Verdict
from app.resources import data_dir

H12 = "m2*(lc2^2 + l1*lc2*cos(θ2)) + I2"
_UNIT_POWERS = "(sin(θ1)^2+cos(θ1)^2)^12*(sin(θ2)^2+cos(θ2)^2)^12*(sin(θ1)^2+cos(θ1)^2)^2"
SLOW_H12 = f"({H12})*{_UNIT_POWERS}"
"""Equal to H12 and just within the reader's bounds (1521 terms multiplied out), but
about 1.8 s of processor time for sympy on this project's 2-core machines (the form
without the last factor took 1.0 s: a faster machine checked it under the limit)."""
LIVENESS_SECONDS = 5.0

HOSTILE = [
    "1e99999999",
    "1e9999999",
    "1e99999",
    "h*((sin(θ2)^2+cos(θ2)^2)^12)^12",
    "l1*((sin(θ2)^2+cos(θ2)^2)^12)^12",
    "9" * 99_999,
    "(" * 50_000 + "m2" + ")" * 49_999,
    "m2+" * 33_333,
    "-" * 99_999 + "m2",
    "sin(" * 25_000,
    "x" * MAX_ANSWER_LENGTH,
    "\x00" * 1000,
    "θ" * 100_000,
    "(m1+m2+l1+l2+lc1+lc2+I1+I2)^12",
    "((m2^12)^12)^12",
    "2^12^12^12",
    "1/0",
    "m2/(lc2-lc2)",
    "sqrt(-1)*m2",
    "(1e30)^12*m2",
    SLOW_H12,
]


def _instance(lesson_file: str, target: str):
    lesson = load_lesson(data_dir("lessons") / lesson_file)
    for index, step in enumerate(lesson.steps):
        ex = step.exercise
        if isinstance(ex, SymbolicExercise) and ex.target == target:
            return instantiate(ex, step.preset, lesson.lesson_id, index, "student-1")
    raise AssertionError(f"no symbolic {target} in {lesson_file}")


@pytest.fixture(scope="module")
def h12():
    return _instance("08_meaning_of_terms.toml", "H12")


@pytest.fixture(scope="module")
def pool() -> Iterator[CheckerPool]:
    """The process-wide pool, ready; stopped after this module so no child outlives it."""
    shared = sandbox.get_pool()
    assert shared.wait_ready()
    yield shared
    pids = shared.pids()
    sandbox.shutdown_pool()
    assert not [pid for pid in pids if _alive(pid)]


def _alive(pid: int) -> bool:
    status = Path(f"/proc/{pid}/status")
    try:
        text = status.read_text()
    except OSError:
        return False
    return "State:\tZ" not in text


def _timed(instance, answer: str) -> tuple[Feedback, float, float]:
    """The feedback, the wall time and the CPU time this process spent on the check."""
    wall, cpu = time.monotonic(), time.process_time()
    feedback = check_answer(instance, answer)
    return feedback, time.monotonic() - wall, time.process_time() - cpu


@pytest.mark.parametrize("answer", HOSTILE, ids=[f"hostile-{i}" for i in range(len(HOSTILE))])
def test_hostile_answers_get_feedback_and_never_raise(pool, h12, answer: str) -> None:
    feedback, wall, _cpu = _timed(h12, answer)
    assert isinstance(feedback, Feedback)
    assert feedback.status in ("wrong", "invalid")
    assert feedback.html
    assert wall < LIVENESS_SECONDS


def test_the_listed_stalls_are_refused_with_a_clear_message(pool, h12) -> None:
    for text in ("1e99999999", "1e9999999", "1e99999"):
        feedback = check_answer(h12, text)
        assert feedback.status == "invalid" and "too large or too small" in feedback.html
    feedback = check_answer(h12, "h*((sin(θ2)^2+cos(θ2)^2)^12)^12".replace("h*", "l1*"))
    assert feedback.status == "invalid" and "Powers inside powers" in feedback.html
    too_long = check_answer(h12, "m2" * (MAX_ANSWER_LENGTH // 2 + 1))
    assert too_long.status == "invalid" and "at most 100,000" in too_long.html


def test_an_answer_over_the_limit_is_too_complex_and_its_child_is_replaced(pool, h12) -> None:
    before = set(pool.pids())
    replaced = pool.replaced
    feedback, wall, cpu = _timed(h12, SLOW_H12)
    assert feedback.status == "invalid"
    assert TOO_COMPLEX.capitalize() in feedback.html
    assert wall < LIVENESS_SECONDS
    # The seconds of sympy work were not done here: this process only waited on a pipe.
    assert cpu < 0.5
    assert pool.replaced == replaced + 1
    assert pool.wait_ready()
    after = set(pool.pids())
    assert len(after) == pool.size and after != before
    # The fresh child checks the next answer.
    assert check_answer(h12, H12).correct


def test_equivalence_is_decided_mathematically(pool, h12) -> None:
    # 08:5 shows this form itself; and an answer times sin^2 + cos^2 is the same function.
    written = "m2*(lc2^2 + l1*lc2*(cos(θ1)*cos(θ1+θ2) + sin(θ1)*sin(θ1+θ2))) + I2"
    assert check_answer(h12, written).correct
    assert check_answer(h12, f"({H12})*(sin(θ1)^2 + cos(θ1)^2)").correct
    assert check_answer(h12, f"({H12})*(sin(θ1)^2 + cos(θ1)^2)^2").correct
    # Dependence is judged on values: an answer that really uses theta1 is told so.
    wrong = check_answer(h12, f"{H12} + m2*l1*lc2*sin(θ1)")
    assert wrong.status == "wrong" and "does not depend on" in wrong.html


def test_parallel_checks_do_not_wait_behind_a_slow_one(h12) -> None:
    slow_pool = CheckerPool(size=2, wall_seconds=30.0, cpu_seconds=30)
    try:
        assert slow_pool.wait_ready()
        expected = h12.exercise.expected_srepr
        symbols = h12.exercise.symbols
        order: list[str] = []
        slow = threading.Thread(
            target=lambda: order.append(
                "slow:" + slow_pool.equivalent(SLOW_H12, symbols, expected).value
            )
        )
        slow.start()
        while not slow_pool._idle or len(slow_pool._idle) == 2:
            time.sleep(0.01)  # until the slow check holds one child
        verdict = slow_pool.equivalent(H12, symbols, expected)
        order.append("fast:" + verdict.value)
        slow.join(timeout=60)
        assert order == ["fast:equal", "slow:equal"]
    finally:
        slow_pool.shutdown()


def test_a_child_over_its_cpu_limit_is_ended_by_the_kernel(h12) -> None:
    # A wall limit far away: the RLIMIT_CPU ends the child. RLIMIT_CPU counts whole
    # seconds, so a check gets cpu_seconds plus what is left of the child's current
    # second: 0 leaves it under 1 s, well short of SLOW_H12's work.
    cpu_pool = CheckerPool(size=2, wall_seconds=60.0, cpu_seconds=0)
    try:
        assert cpu_pool.wait_ready()
        first = cpu_pool.pids()
        verdict = cpu_pool.equivalent(SLOW_H12, h12.exercise.symbols, h12.exercise.expected_srepr)
        assert verdict is Verdict.TOO_COMPLEX
        assert cpu_pool.replaced == 1
        assert cpu_pool.wait_ready()
        assert cpu_pool.pids() != first
    finally:
        cpu_pool.shutdown()


def test_a_child_over_its_memory_limit_says_so_and_is_replaced(h12) -> None:
    small = CheckerPool(size=2, wall_seconds=30.0, cpu_seconds=30, memory_bytes=8 * 2**20)
    try:
        assert small.wait_ready()
        verdict = small.equivalent(SLOW_H12, h12.exercise.symbols, h12.exercise.expected_srepr)
        assert verdict is Verdict.TOO_COMPLEX
        assert small.replaced == 1
    finally:
        small.shutdown()


def test_the_pool_has_one_child_per_core_and_leaves_none_behind() -> None:
    own = CheckerPool()
    try:
        assert own.wait_ready()
        pids = own.pids()
        assert len(pids) == max(2, os.cpu_count() or 2)
    finally:
        own.shutdown()
    assert own.pids() == []
    assert not [pid for pid in pids if _alive(pid)]
    assert own.equivalent("m2", ("m2",), "Symbol('m2')") is Verdict.BUSY


def test_children_end_when_the_server_exits() -> None:
    code = (
        "from app.lessons import sandbox\n"
        "pool = sandbox.get_pool()\n"
        "assert pool.wait_ready()\n"
        "print(' '.join(map(str, pool.pids())), flush=True)\n"
    )
    root = str(Path(__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": root}
    done = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    pids = [int(p) for p in done.stdout.split()]
    assert len(pids) >= 2
    deadline = time.monotonic() + LIVENESS_SECONDS
    while [p for p in pids if _alive(p)] and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not [p for p in pids if _alive(p)]


def test_waiting_checks_are_served_cheapest_first(h12) -> None:
    """While every child is busy, a short formula gets the next free child before a
    costly one that has been waiting longer."""
    pool = CheckerPool(size=2, wall_seconds=60.0, cpu_seconds=60)
    medium = f"({H12})*(sin(θ1)^2+cos(θ1)^2)^12"
    symbols, expected = h12.exercise.symbols, h12.exercise.expected_srepr
    done: list[str] = []

    def run(name: str, answer: str, cost: int) -> None:
        verdict = pool.equivalent(
            answer, symbols, expected, deadline=time.monotonic() + 120, cost=cost
        )
        done.append(f"{name}:{verdict.value}")

    try:
        assert pool.wait_ready()
        busy = [
            threading.Thread(target=run, args=("slow", SLOW_H12, 5000)),
            threading.Thread(target=run, args=("medium", medium, 500)),
        ]
        for thread in busy:
            thread.start()
        while pool._idle:
            time.sleep(0.01)  # until both children are taken
        costly = threading.Thread(target=run, args=("costly", H12, 1000))
        costly.start()
        while len(pool._waiting) < 1:
            time.sleep(0.01)
        cheap = threading.Thread(target=run, args=("cheap", H12, 1))
        cheap.start()
        for thread in (*busy, costly, cheap):
            thread.join(timeout=120)
        assert done.index("cheap:equal") < done.index("costly:equal")
        assert sorted(done) == ["cheap:equal", "costly:equal", "medium:equal", "slow:equal"]
    finally:
        pool.shutdown()
