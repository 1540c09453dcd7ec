"""Inverse kinematics of the 2-link arm against forward kinematics written out here."""

from __future__ import annotations

import math

import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from app.physics.ik import solve_tip

lengths = st.floats(0.1, 2.0)
angles = st.floats(-math.pi, math.pi, exclude_max=True)


def tip(l1: float, l2: float, q1: float, q2: float) -> tuple[float, float]:
    """p_tip = l1 (c1, s1) + l2 (c12, s12), independent of app.physics.ik."""
    return (
        l1 * math.cos(q1) + l2 * math.cos(q1 + q2),
        l1 * math.sin(q1) + l2 * math.sin(q1 + q2),
    )


def _wrapped(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _same_angle(a: float, b: float, tol: float = 1e-7) -> bool:
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi) < tol


@settings(max_examples=300, deadline=None)
@given(lengths, lengths, angles, angles)
@example(2.0, 1.0, 3.1415926535897927, 2.0)  # q1 then wrapped from just under -pi
def test_the_tip_of_a_pose_gives_that_pose_back(l1: float, l2: float, q1: float, q2: float) -> None:
    assume(abs(math.sin(q2)) > 1e-3)
    result = solve_tip(l1, l2, tip(l1, l2, q1, q2), (q1, q2))
    assert result.reached
    assert _same_angle(result.q[0], q1, 1e-6) and _same_angle(result.q[1], q2, 1e-6)
    assert all(-math.pi <= q < math.pi for q in result.q)


@settings(max_examples=300, deadline=None)
@given(lengths, lengths, angles, angles, angles, angles)
def test_a_reachable_target_is_reached_on_the_branch_the_arm_is_on(
    l1: float, l2: float, q1: float, q2: float, a1: float, a2: float
) -> None:
    assume(abs(math.sin(q2)) > 1e-3 and abs(math.sin(a2)) > 1e-3)
    target = tip(l1, l2, a1, a2)  # some point the arm can reach
    result = solve_tip(l1, l2, target, (q1, q2))
    assert result.reached
    x, y = tip(l1, l2, *result.q)
    scale = l1 + l2
    assert x == pytest.approx(target[0], abs=1e-9 * scale)
    assert y == pytest.approx(target[1], abs=1e-9 * scale)
    assert math.sin(result.q[1]) * math.sin(q2) > 0  # the same elbow branch


@settings(max_examples=200, deadline=None)
@given(lengths, lengths, angles, angles, st.floats(1.01, 10.0))
def test_out_of_reach_the_arm_stretches_toward_the_target(
    l1: float, l2: float, q2: float, heading: float, beyond: float
) -> None:
    r = (l1 + l2) * beyond
    target = (r * math.cos(heading), r * math.sin(heading))
    result = solve_tip(l1, l2, target, (0.3, q2))
    assert not result.reached
    assert _same_angle(result.q[1], 0.0)
    x, y = tip(l1, l2, *result.q)
    assert math.hypot(x, y) == pytest.approx(l1 + l2)
    assert _same_angle(math.atan2(y, x), heading, 1e-6)


@settings(max_examples=200, deadline=None)
@given(lengths, lengths, angles, st.floats(0.01, 0.99))
def test_too_close_the_arm_folds_toward_the_target(
    l1: float, l2: float, heading: float, fraction: float
) -> None:
    assume(abs(l1 - l2) > 0.05)
    r = abs(l1 - l2) * fraction
    target = (r * math.cos(heading), r * math.sin(heading))
    result = solve_tip(l1, l2, target, (0.2, 1.0))
    assert not result.reached
    x, y = tip(l1, l2, *result.q)
    assert math.hypot(x, y) == pytest.approx(abs(l1 - l2), abs=1e-9)
    assert _same_angle(math.atan2(y, x), heading, 1e-6)


def test_dragging_through_the_singularity_can_change_the_branch() -> None:
    l1, l2 = 0.6, 0.4
    elbow_up = (0.2, 0.9)
    stretched = solve_tip(l1, l2, (2.0, 0.0), elbow_up)  # out past the reach
    assert not stretched.reached and _same_angle(stretched.q[1], 0.0)
    # from the stretched arm both branches meet: coming back in on one side of the line
    # or the other gives the solution nearest to the stretched pose, one branch each
    above = solve_tip(l1, l2, (0.9, 0.05), stretched.q)
    below = solve_tip(l1, l2, (0.9, -0.05), stretched.q)
    assert math.sin(above.q[1]) > 0 > math.sin(below.q[1])
    for result, y_target in ((above, 0.05), (below, -0.05)):
        x, y = tip(l1, l2, *result.q)
        assert (x, y) == (pytest.approx(0.9), pytest.approx(y_target))
        other = (
            result.q[0]
            + 2 * math.atan2(l2 * math.sin(result.q[1]), l1 + l2 * math.cos(result.q[1])),
            -result.q[1],
        )
        assert tip(l1, l2, *other) == (pytest.approx(0.9), pytest.approx(y_target))
        assert abs(result.q[0]) + abs(result.q[1]) <= abs(_wrapped(other[0])) + abs(other[1])
    # away from the singularity the branch holds even across a big move
    c = solve_tip(l1, l2, (-0.3, 0.5), (0.2, -0.9))
    assert math.sin(c.q[1]) < 0


@pytest.mark.parametrize(
    ("args", "name"),
    [
        ((0.0, 0.4, (0.5, 0.0), (0.0, 0.5)), "l1"),
        ((0.6, -1.0, (0.5, 0.0), (0.0, 0.5)), "l2"),
        ((0.6, 0.4, (math.nan, 0.0), (0.0, 0.5)), "target"),
        ((0.6, 0.4, (0.5, 0.0), (math.inf, 0.5)), "target"),
    ],
)
def test_bad_input_is_refused_by_name(args: tuple, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        solve_tip(*args)
