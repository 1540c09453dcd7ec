"""Inverse kinematics of the planar 2-link arm: the joint angles that put the tip at a point.

Forward kinematics (eq. 9a of the lecture's frames, joint 1 at the origin):

    p_tip = l1 (cos q1, sin q1) + l2 (cos(q1 + q2), sin(q1 + q2))

Inverting it, with r = |p| and the law of cosines,

    cos q2 = (r² − l1² − l2²) / (2 l1 l2),   q2 = ± acos(cos q2)
    q1 = atan2(y, x) − atan2(l2 sin q2, l1 + l2 cos q2)

The sign of q2 is the elbow branch. ``solve_tip`` keeps the branch the arm is on
(the sign of sin q2 now); only at the singularity, where the arm is stretched or
folded (sin q2 = 0) and both branches meet, does it pick the solution nearest to the
current angles: that is how a drag through the singularity changes the branch. A
target out of reach stretches the arm toward it (q2 = 0); a target closer to joint 1
than |l1 − l2| folds it (q2 = ±π) toward it. Angles come back wrapped into [−π, π).

Pure: no viser, no state; lengths in m, angles in rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["SINGULAR_SIN", "IkResult", "forward_tip", "solve_tip"]

SINGULAR_SIN = 1e-9
"""|sin q2| below this counts as the singularity (stretched or folded)."""


def _wrap(angle: float) -> float:
    # float % can round a tiny negative remainder up to the modulus itself, which
    # would give +pi: fold that one case back to -pi
    wrapped = (angle + math.pi) % (2.0 * math.pi) - math.pi
    return wrapped if wrapped < math.pi else -math.pi


def forward_tip(l1: float, l2: float, q1: float, q2: float) -> tuple[float, float]:
    """The tip (x, y) in m for joint angles q1, q2 (rad)."""
    return (
        l1 * math.cos(q1) + l2 * math.cos(q1 + q2),
        l1 * math.sin(q1) + l2 * math.sin(q1 + q2),
    )


@dataclass(frozen=True)
class IkResult:
    """The joint angles (rad, wrapped) and whether the tip reaches the target exactly.

    ``reached`` is False when the target was out of reach (the arm is stretched or
    folded toward it instead)."""

    q: tuple[float, float]
    reached: bool


def _check_length(name: str, value: float) -> float:
    x = float(value)
    if not math.isfinite(x) or x <= 0.0:
        raise ValueError(f"{name} must be a finite length > 0 m (got {value!r})")
    return x


def solve_tip(
    l1: float, l2: float, target: tuple[float, float], q_now: tuple[float, float]
) -> IkResult:
    """Joint angles that put the tip at ``target`` (x, y in m), on the arm's branch.

    ``q_now`` (rad) is where the arm is: its sign of sin q2 is kept, and near the
    singularity the solution nearest to it is chosen. Raises ValueError for a length
    that is not > 0 or a target or angle that is not finite.
    """
    l1, l2 = _check_length("l1", l1), _check_length("l2", l2)
    x, y = (float(v) for v in target)
    q1_now, q2_now = (float(v) for v in q_now)
    if not all(math.isfinite(v) for v in (x, y, q1_now, q2_now)):
        raise ValueError(f"target and angles must be finite (got {target!r}, {q_now!r})")
    r = math.hypot(x, y)
    heading = math.atan2(y, x) if r > 0.0 else q1_now
    cos_q2 = (r * r - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    reached = -1.0 <= cos_q2 <= 1.0
    if r == 0.0 and l1 != l2:
        reached = False
    cos_q2 = min(1.0, max(-1.0, cos_q2))
    magnitude = math.acos(cos_q2)

    def with_q2(q2: float) -> tuple[float, float]:
        q1 = heading - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
        return (_wrap(q1), _wrap(q2))

    s_now = math.sin(q2_now)
    if abs(s_now) > SINGULAR_SIN:
        return IkResult(with_q2(math.copysign(magnitude, s_now)), reached)

    def distance(q: tuple[float, float]) -> float:
        return abs(_wrap(q[0] - q1_now)) + abs(_wrap(q[1] - q2_now))

    # at the singularity the branches meet: take the one nearest to where the arm is
    candidates = [with_q2(magnitude), with_q2(-magnitude)]
    return IkResult(min(candidates, key=distance), reached)
