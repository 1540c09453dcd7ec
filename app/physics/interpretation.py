"""The physical meaning of each torque term, as vectors (the lecture's interpretation slides).

Each preset picks out one term of tau = H qdd + C + G and explains it by forces on
the links, following eqs. (11)-(19):

- ``inertia_h11``: H11 qdd1 with joint 2 locked and the arm at rest; H11 is the
  moment of inertia of both links about joint 1 by the parallel-axis theorem.
- ``coupling_h12``: H12 qdd2; the reaction f'_{1,2}, N'_{1,2} of link 2 accelerating
  from rest gives the torque tau_int = -H12 qdd2 on link 1 about joint 1 (eq. 15).
- ``centripetal_j2``: h qd1^2 at joint 2; the centripetal force f_cent on C2 and its
  moment about joint 2 (eqs. 16-17a).
- ``centripetal_j1``: -h qd2^2 at joint 1 (eq. 17b).
- ``coriolis_j1``: -2 h qd1 qd2 at joint 1; the Coriolis force 2 m2 (omega x v_b)
  (eq. 18) and its moment about joint 1. The lecture's eq. (19) drops the factor
  l1; the moment built here is -2 m2 l1 lc2 qd1 qd2 sin(theta2).
- ``gravity``: G1 and G2 as the moments of the weights about the joint axes.

Sign convention: a ``TermCheck.built`` value is always in the sign of
``torque_terms``, i.e. the share of the motor torque tau_i (counter-clockwise
positive) that the term needs. Where the lecture's vector is a reaction (tau_int,
the weights' moment) the check says so and negates it.

The vectors of a preset isolate its term at any state; ``special_state`` gives the
lecture's special case (the other rates and accelerations zero), where they are
also the whole dynamic part of the free-body diagram. Pure numpy/math, no viser.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

from app.physics.params import ArmParams
from app.physics.states import parse_state
from app.physics.terms import TorqueTerms, torque_terms

__all__ = [
    "PRESETS",
    "PRESET_TITLES",
    "InterpVector",
    "Interpretation",
    "TermCheck",
    "interpret",
    "is_special_case",
    "special_state",
]

Vec = tuple[float, float, float]
State = tuple[tuple[float, float], tuple[float, float], tuple[float, float]]
VectorKind = Literal["force", "moment", "position", "velocity", "angular_velocity"]

PRESETS: tuple[str, ...] = (
    "inertia_h11",
    "coupling_h12",
    "centripetal_j2",
    "centripetal_j1",
    "coriolis_j1",
    "gravity",
)
"""The six interpretation presets, in the lecture's order."""

PRESET_TITLES: dict[str, str] = {
    "inertia_h11": "H11 θ̈1: inertia seen by joint 1",
    "coupling_h12": "H12 θ̈2: coupling from joint 2 (eq. 15)",
    "centripetal_j2": "h θ̇1² at joint 2: centripetal (eqs. 16-17a)",
    "centripetal_j1": "−h θ̇2² at joint 1: centripetal (eq. 17b)",
    "coriolis_j1": "−2h θ̇1θ̇2 at joint 1: Coriolis (eqs. 18-19)",
    "gravity": "G1, G2: moments of the weights",
}

UNITS: dict[str, str] = {
    "force": "N",
    "moment": "N m",
    "position": "m",
    "velocity": "m/s",
    "angular_velocity": "rad/s",
}

DEFAULT_RATE = 1.0
"""rad/s used for a rate the special case needs non-zero when the user's is zero."""
DEFAULT_ACCEL = 1.0
"""rad/s^2 used likewise for an acceleration."""


@dataclass(frozen=True)
class InterpVector:
    """One vector of an interpretation, world frame, SI units.

    ``key`` is a stable identifier (also the scene-node name), ``label`` the
    lecture's short name, ``description`` what it is, ``point`` where the vector
    acts (its tail; for a moment the axis it turns about passes through it, along
    z). ``term`` names the torque term the vector belongs to (for its colour), or
    None for geometry.
    """

    key: str
    label: str
    kind: VectorKind
    vector: Vec
    point: Vec
    term: str | None
    description: str = ""

    @property
    def unit(self) -> str:
        return UNITS[self.kind]

    @property
    def magnitude(self) -> float:
        return math.sqrt(self.vector[0] ** 2 + self.vector[1] ** 2 + self.vector[2] ** 2)


@dataclass(frozen=True)
class TermCheck:
    """A torque built from an interpretation's vectors, beside the term it must equal.

    ``built`` (N m) is in the sign of ``torque_terms``: the motor's share of tau_joint.
    ``expected`` is ``getattr(torque_terms(...), term)[joint - 1]`` at the same state.
    ``construction`` says in words and symbols how ``built`` comes from the vectors.
    """

    joint: int
    term: str
    symbol: str
    construction: str
    built: float
    expected: float

    @property
    def difference(self) -> float:
        return self.built - self.expected


@dataclass(frozen=True)
class Interpretation:
    """Everything one preset shows: vectors, derived scalars and the term checks.

    ``quantities`` are named scalars of the construction as (label, value, unit),
    e.g. the two parallel-axis parts of H11. ``special_case`` tells whether the
    state is the lecture's special case for this preset.
    """

    preset: str
    title: str
    q: tuple[float, float]
    qd: tuple[float, float]
    qdd: tuple[float, float]
    special_case: bool
    vectors: tuple[InterpVector, ...]
    quantities: tuple[tuple[str, float, str], ...]
    checks: tuple[TermCheck, ...]

    def vector(self, key: str) -> InterpVector:
        """The vector called ``key`` (KeyError if this preset has none)."""
        for v in self.vectors:
            if v.key == key:
                return v
        raise KeyError(f"{self.preset} has no vector {key!r}")


# ---------------------------------------------------------------- small vector helpers


def _cross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _add(a: Vec, b: Vec) -> Vec:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _scale(s: float, a: Vec) -> Vec:
    return (s * a[0], s * a[1], s * a[2])


def _norm(a: Vec) -> float:
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


_Z: Vec = (0.0, 0.0, 1.0)
_O: Vec = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class _Geometry:
    """Positions of the arm at q (the lecture's r vectors, eqs. 16-19)."""

    r_0_1: Vec  # joint 1 -> joint 2
    r_0_c1: Vec  # joint 1 -> C1
    r_1_c2: Vec  # joint 2 -> C2
    r_0_c2: Vec  # joint 1 -> C2
    u_12: Vec  # unit vector along link 2, (c12, s12, 0)
    n_12: Vec  # unit normal to link 2, (-s12, c12, 0)


def _geometry(p: ArmParams, q: tuple[float, float]) -> _Geometry:
    c1, s1 = math.cos(q[0]), math.sin(q[0])
    c12, s12 = math.cos(q[0] + q[1]), math.sin(q[0] + q[1])
    r_0_1 = (p.l1 * c1, p.l1 * s1, 0.0)
    r_1_c2 = (p.lc2 * c12, p.lc2 * s12, 0.0)
    return _Geometry(
        r_0_1=r_0_1,
        r_0_c1=(p.lc1 * c1, p.lc1 * s1, 0.0),
        r_1_c2=r_1_c2,
        r_0_c2=_add(r_0_1, r_1_c2),
        u_12=(c12, s12, 0.0),
        n_12=(-s12, c12, 0.0),
    )


def _pos(key: str, label: str, vector: Vec, point: Vec = _O, description: str = "") -> InterpVector:
    return InterpVector(key, label, "position", vector, point, None, description)


# ---------------------------------------------------------------- special cases


def _nonzero(value: float, default: float) -> float:
    return value if value != 0.0 else default


def special_state(preset: str, q: Any, qd: Any, qdd: Any) -> State:
    """The lecture's special case for ``preset``, starting from the current state.

    q is kept. The rates and accelerations the case sets to zero become zero; the
    ones it needs non-zero keep the current value, or 1 rad/s (rad/s^2) if that is 0.
    """
    _check_preset(preset)
    q_, qd_, qdd_ = _parse(q, qd, qdd)
    q2 = (q_[0], q_[1])
    if preset == "inertia_h11":
        return q2, (0.0, 0.0), (_nonzero(qdd_[0], DEFAULT_ACCEL), 0.0)
    if preset == "coupling_h12":
        return q2, (0.0, 0.0), (0.0, _nonzero(qdd_[1], DEFAULT_ACCEL))
    if preset == "centripetal_j2":
        return q2, (_nonzero(qd_[0], DEFAULT_RATE), 0.0), (0.0, 0.0)
    if preset == "centripetal_j1":
        return q2, (0.0, _nonzero(qd_[1], DEFAULT_RATE)), (0.0, 0.0)
    if preset == "coriolis_j1":
        return q2, (_nonzero(qd_[0], DEFAULT_RATE), _nonzero(qd_[1], DEFAULT_RATE)), (0.0, 0.0)
    return q2, (0.0, 0.0), (0.0, 0.0)  # gravity


def is_special_case(preset: str, qd: Sequence[float], qdd: Sequence[float]) -> bool:
    """Whether (qd, qdd) is the lecture's special case for ``preset`` (exact zeros)."""
    _check_preset(preset)
    z1, z2 = qd[0] == 0.0, qd[1] == 0.0
    a1, a2 = qdd[0] == 0.0, qdd[1] == 0.0
    rules = {
        "inertia_h11": z1 and z2 and a2 and not a1,
        "coupling_h12": z1 and z2 and a1 and not a2,
        "centripetal_j2": z2 and a1 and a2 and not z1,
        "centripetal_j1": z1 and a1 and a2 and not z2,
        "coriolis_j1": a1 and a2 and not z1 and not z2,
        "gravity": z1 and z2 and a1 and a2,
    }
    return rules[preset]


# ---------------------------------------------------------------- the six builders

_Built = tuple[
    tuple[InterpVector, ...],
    tuple[tuple[str, float, str], ...],
    tuple[tuple[int, str, str, str, float], ...],
]


def _inertia_h11(p: ArmParams, q: tuple[float, float], qd: Any, qdd: Any) -> _Built:
    """H11 = (m1 lc1^2 + I1) + (m2 L^2 + I2), L = |r_0,c2| (parallel-axis theorem)."""
    g = _geometry(p, q)
    a1 = qdd[0]
    lc1 = _norm(g.r_0_c1)
    big_l = _norm(g.r_0_c2)
    j1 = p.m1 * lc1**2 + p.I1
    j2 = p.m2 * big_l**2 + p.I2
    h11 = j1 + j2
    # With joint 2 locked and the arm at rest, each centroid moves on a circle about
    # joint 1: m_i v_dot_ci = m_i qdd1 z x r_0,ci is the force that accelerates it.
    f1 = _scale(p.m1 * a1, _cross(_Z, g.r_0_c1))
    f2 = _scale(p.m2 * a1, _cross(_Z, g.r_0_c2))
    vectors = (
        _pos("r_0_c1", "r_0,c1", g.r_0_c1),
        _pos("r_0_c2", "r_0,c2", g.r_0_c2, _O, "joint 1 to C₂; its length is L"),
        InterpVector(
            "m1_a_c1", "m₁v̇_c1", "force", f1, g.r_0_c1, "inertial", "accelerates C₁ about joint 1"
        ),
        InterpVector(
            "m2_a_c2", "m₂v̇_c2", "force", f2, g.r_0_c2, "inertial", "accelerates C₂ about joint 1"
        ),
        InterpVector(
            "tau_h11",
            "H₁₁θ̈₁",
            "moment",
            (0.0, 0.0, h11 * a1),
            _O,
            "inertial",
            "torque of motor 1 with joint 2 locked",
        ),
    )
    quantities = (
        ("l_c1 = |r_0,c1|", lc1, "m"),
        ("m₁l_c1² + I₁ (link 1 about joint 1)", j1, "kg m²"),
        ("L = |r_0,c2|", big_l, "m"),
        ("m₂L² + I₂ (link 2 about joint 1)", j2, "kg m²"),
        ("H₁₁ = sum of both", h11, "kg m²"),
        ("θ̈₁", a1, "rad/s²"),
    )
    checks = (
        (
            1,
            "inertial",
            "H₁₁θ̈₁",
            "(m₁l_c1² + I₁ + m₂L² + I₂) θ̈₁, with l_c1 = |r_0,c1| and L = |r_0,c2|",
            h11 * a1,
        ),
    )
    return vectors, quantities, checks


def _coupling_h12(p: ArmParams, q: tuple[float, float], qd: Any, qdd: Any) -> _Built:
    """f'_{1,2} = m2 v_dot_c2, N'_{1,2} = (I2 + m2 lc2^2) qdd2, tau_int (eq. 15)."""
    g = _geometry(p, q)
    a2 = qdd[1]
    # The part of v_dot_c2 due to qdd2 alone: lc2 (-s12, c12, 0) qdd2.
    f_p = _scale(p.m2 * p.lc2 * a2, g.n_12)
    n_p = (0.0, 0.0, (p.I2 + p.m2 * p.lc2**2) * a2)
    minus_f = _scale(-1.0, f_p)
    tau_int = -n_p[2] + _cross(g.r_0_1, minus_f)[2]
    vectors = (
        _pos("r_0_1", "r_0,1", g.r_0_1),
        InterpVector(
            "f_p_12",
            "f′₁,₂",
            "force",
            f_p,
            g.r_0_1,
            "coupling",
            "= m₂v̇_c2: link 1 on link 2, at joint 2",
        ),
        InterpVector(
            "minus_f_p_12",
            "−f′₁,₂",
            "force",
            minus_f,
            g.r_0_1,
            "coupling",
            "its reaction on link 1",
        ),
        InterpVector(
            "n_p_12",
            "N′₁,₂",
            "moment",
            n_p,
            g.r_0_1,
            "coupling",
            "= (I₂ + m₂l_c2²)θ̈₂: link 1 on link 2",
        ),
        InterpVector(
            "minus_n_p_12",
            "−N′₁,₂",
            "moment",
            _scale(-1.0, n_p),
            g.r_0_1,
            "coupling",
            "its reaction on link 1",
        ),
        InterpVector(
            "tau_int",
            "τ_int",
            "moment",
            (0.0, 0.0, tau_int),
            _O,
            "coupling",
            "= −H₁₂θ̈₂: the reactions' moment on link 1 about joint 1 (eq. 15)",
        ),
    )
    quantities = (
        ("|f′₁,₂| = m₂l_c2 |θ̈₂|", _norm(f_p), "N"),
        ("N′₁,₂ = (I₂ + m₂l_c2²) θ̈₂", n_p[2], "N m"),
        ("τ_int = −N′₁,₂ + (r_0,1 × (−f′₁,₂))_z", tau_int, "N m"),
        ("θ̈₂", a2, "rad/s²"),
    )
    checks = (
        (
            1,
            "coupling",
            "H₁₂θ̈₂",
            "−τ_int: the reaction on link 1 is τ_int = −H₁₂θ̈₂, so motor 1 supplies +H₁₂θ̈₂",
            -tau_int,
        ),
    )
    return vectors, quantities, checks


def _centripetal_j2(p: ArmParams, q: tuple[float, float], qd: Any, qdd: Any) -> _Built:
    """f_cent = -m2 qd1^2 r_0,c2 (eq. 16), tau_cent = r_1,c2 x f_cent (eq. 17a)."""
    g = _geometry(p, q)
    w1 = qd[0]
    f_cent = _scale(-p.m2 * w1 * w1, g.r_0_c2)
    tau_cent = _cross(g.r_1_c2, f_cent)[2]
    vectors = (
        _pos("r_0_c2", "r_0,c2", g.r_0_c2),
        _pos("r_1_c2", "r_1,c2", g.r_1_c2, g.r_0_1),
        InterpVector(
            "f_cent",
            "f_cent",
            "force",
            f_cent,
            g.r_0_c2,
            "centripetal",
            "= −m₂θ̇₁² r_0,c2: keeps C₂ on its circle about joint 1 (eq. 16)",
        ),
        InterpVector(
            "tau_cent",
            "τ_cent",
            "moment",
            (0.0, 0.0, tau_cent),
            g.r_0_1,
            "centripetal",
            "= r_1,c2 × f_cent, supplied at joint 2 (eq. 17a)",
        ),
    )
    quantities = (
        ("|f_cent| = m₂θ̇₁² |r_0,c2|", _norm(f_cent), "N"),
        ("τ_cent = (r_1,c2 × f_cent)_z", tau_cent, "N m"),
        ("θ̇₁", w1, "rad/s"),
    )
    checks = (
        (
            2,
            "centripetal",
            "hθ̇₁²",
            "τ_cent = (r_1,c2 × f_cent)_z: joint 2 supplies the moment of the centripetal force",
            tau_cent,
        ),
    )
    return vectors, quantities, checks


def _centripetal_j1(p: ArmParams, q: tuple[float, float], qd: Any, qdd: Any) -> _Built:
    """f'_cent = -m2 lc2 qd2^2 (c12, s12, 0), tau'_cent = r_0,c2 x f'_cent (eq. 17b)."""
    g = _geometry(p, q)
    w2 = qd[1]
    f_cent = _scale(-p.m2 * p.lc2 * w2 * w2, g.u_12)
    tau_cent = _cross(g.r_0_c2, f_cent)[2]
    vectors = (
        _pos("r_0_c2", "r_0,c2", g.r_0_c2),
        _pos("r_1_c2", "r_1,c2", g.r_1_c2, g.r_0_1),
        InterpVector(
            "f_p_cent",
            "f′_cent",
            "force",
            f_cent,
            g.r_0_c2,
            "centripetal",
            "= −m₂l_c2θ̇₂²(c₁₂, s₁₂): keeps C₂ on its circle about joint 2",
        ),
        InterpVector(
            "tau_p_cent",
            "τ′_cent",
            "moment",
            (0.0, 0.0, tau_cent),
            _O,
            "centripetal",
            "= r_0,c2 × f′_cent, supplied at joint 1 (eq. 17b)",
        ),
    )
    quantities = (
        ("|f′_cent| = m₂l_c2 θ̇₂²", _norm(f_cent), "N"),
        ("τ′_cent = (r_0,c2 × f′_cent)_z", tau_cent, "N m"),
        ("θ̇₂", w2, "rad/s"),
    )
    checks = (
        (
            1,
            "centripetal",
            "−hθ̇₂²",
            "τ′_cent = (r_0,c2 × f′_cent)_z: joint 1 supplies the moment of the centripetal force",
            tau_cent,
        ),
    )
    return vectors, quantities, checks


def _coriolis_j1(p: ArmParams, q: tuple[float, float], qd: Any, qdd: Any) -> _Built:
    """f_Cor = 2 m2 (omega x v_b) (eq. 18); tau_Cor = r_0,c2 x f_Cor (corrected eq. 19)."""
    g = _geometry(p, q)
    w1, w2 = qd[0], qd[1]
    omega: Vec = (0.0, 0.0, w1)  # frame b at joint 2 turns with link 1
    v_b = _scale(p.lc2 * w2, g.n_12)  # C2 relative to frame b
    f_cor = _scale(2.0 * p.m2, _cross(omega, v_b))
    tau_cor = _cross(g.r_0_c2, f_cor)[2]
    tau_cor_j2 = _cross(g.r_1_c2, f_cor)[2]  # zero: f_Cor is along link 2 (the remark)
    vectors = (
        _pos("r_0_c2", "r_0,c2", g.r_0_c2),
        InterpVector(
            "omega_b",
            "ω",
            "angular_velocity",
            omega,
            g.r_0_1,
            None,
            "= θ̇₁: how fast frame b at joint 2 turns",
        ),
        InterpVector(
            "v_b",
            "v_b",
            "velocity",
            v_b,
            g.r_0_c2,
            None,
            "= l_c2θ̇₂(−s₁₂, c₁₂): C₂ seen from frame b",
        ),
        InterpVector(
            "f_cor",
            "f_Cor",
            "force",
            f_cor,
            g.r_0_c2,
            "coriolis",
            "= 2m₂(ω × v_b), on link 2 (eq. 18)",
        ),
        InterpVector(
            "tau_cor",
            "τ_Cor",
            "moment",
            (0.0, 0.0, tau_cor),
            _O,
            "coriolis",
            "= r_0,c2 × f_Cor, supplied at joint 1 (eq. 19 with the factor l₁)",
        ),
    )
    quantities = (
        ("|v_b| = l_c2 |θ̇₂|", _norm(v_b), "m/s"),
        ("|f_Cor| = 2m₂l_c2 |θ̇₁θ̇₂|", _norm(f_cor), "N"),
        ("τ_Cor = (r_0,c2 × f_Cor)_z = −2m₂l₁l_c2 θ̇₁θ̇₂ sin θ₂", tau_cor, "N m"),
        ("moment of f_Cor about joint 2, (r_1,c2 × f_Cor)_z", tau_cor_j2, "N m"),
        ("θ̇₁", w1, "rad/s"),
        ("θ̇₂", w2, "rad/s"),
    )
    checks = (
        (
            1,
            "coriolis",
            "−2hθ̇₁θ̇₂",
            "τ_Cor = (r_0,c2 × f_Cor)_z; it has the factor l₁ that the printed eq. (19) lacks",
            tau_cor,
        ),
        (
            2,
            "coriolis",
            "0",
            "(r_1,c2 × f_Cor)_z: f_Cor points along link 2, through joint 2",
            tau_cor_j2,
        ),
    )
    return vectors, quantities, checks


def _gravity(p: ArmParams, q: tuple[float, float], qd: Any, qdd: Any) -> _Built:
    """G1, G2: minus the moments of the weights m_i g about joints 1 and 2 (eq. 11-12)."""
    g = _geometry(p, q)
    w1: Vec = (0.0, -p.m1 * p.g, 0.0)
    w2: Vec = (0.0, -p.m2 * p.g, 0.0)
    m_j1 = _cross(g.r_0_c1, w1)[2] + _cross(g.r_0_c2, w2)[2]
    m_j2 = _cross(g.r_1_c2, w2)[2]
    vectors = (
        _pos("r_0_c1", "r_0,c1", g.r_0_c1),
        _pos("r_0_c2", "r_0,c2", g.r_0_c2),
        _pos("r_1_c2", "r_1,c2", g.r_1_c2, g.r_0_1),
        InterpVector("weight1", "m₁g", "force", w1, g.r_0_c1, "gravity"),
        InterpVector("weight2", "m₂g", "force", w2, g.r_0_c2, "gravity"),
        InterpVector(
            "moment_j1",
            "Σr×mg",
            "moment",
            (0.0, 0.0, m_j1),
            _O,
            "gravity",
            "= −G₁: the weights' moment about joint 1",
        ),
        InterpVector(
            "moment_j2",
            "r_1,c2×m₂g",
            "moment",
            (0.0, 0.0, m_j2),
            g.r_0_1,
            "gravity",
            "= −G₂: the weight's moment about joint 2",
        ),
    )
    quantities = (
        ("moment of the weights about joint 1", m_j1, "N m"),
        ("moment of the weights about joint 2", m_j2, "N m"),
        ("g", p.g, "m/s²"),
    )
    checks = (
        (
            1,
            "gravity",
            "G₁",
            "−(r_0,c1 × m₁g + r_0,c2 × m₂g)_z: motor 1 holds the weights' moment",
            -m_j1,
        ),
        (2, "gravity", "G₂", "−(r_1,c2 × m₂g)_z: motor 2 holds the weight's moment", -m_j2),
    )
    return vectors, quantities, checks


_BUILDERS: dict[str, Callable[[ArmParams, tuple[float, float], Any, Any], _Built]] = {
    "inertia_h11": _inertia_h11,
    "coupling_h12": _coupling_h12,
    "centripetal_j2": _centripetal_j2,
    "centripetal_j1": _centripetal_j1,
    "coriolis_j1": _coriolis_j1,
    "gravity": _gravity,
}


def _check_preset(preset: Any) -> None:
    if preset not in _BUILDERS:
        raise ValueError(f"preset must be one of {', '.join(PRESETS)} (got {preset!r})")


def _parse(q: Any, qd: Any, qdd: Any) -> tuple[list[float], list[float], list[float]]:
    out = []
    for name, value in (("q", q), ("qd", qd), ("qdd", qdd)):
        parsed = parse_state(name, value, 2)
        if type(parsed) is not list:
            raise ValueError(f"{name} must have shape (2,): one state only")
        out.append(parsed)
    return out[0], out[1], out[2]


def interpret(
    preset: str,
    params: ArmParams,
    q: Any,
    qd: Any,
    qdd: Any,
    terms: TorqueTerms | None = None,
) -> Interpretation:
    """The vectors of ``preset`` at this state and the term checks they support.

    ``terms`` may pass in ``torque_terms(params, q, qd, qdd)`` if it is already known
    (saves recomputing it); it must be for the same state. Raises ValueError naming
    the preset or the state argument for bad input.
    """
    _check_preset(preset)
    if not isinstance(params, ArmParams):
        raise TypeError(f"params must be an ArmParams (got {type(params).__name__})")
    q_, qd_, qdd_ = _parse(q, qd, qdd)
    if terms is None:
        terms = torque_terms(params, q_, qd_, qdd_)
    q2 = (q_[0], q_[1])
    vectors, quantities, raw_checks = _BUILDERS[preset](params, q2, qd_, qdd_)
    checks = tuple(
        TermCheck(
            joint, term, symbol, construction, float(built), float(getattr(terms, term)[joint - 1])
        )
        for joint, term, symbol, construction, built in raw_checks
    )
    return Interpretation(
        preset=preset,
        title=PRESET_TITLES[preset],
        q=q2,
        qd=(qd_[0], qd_[1]),
        qdd=(qdd_[0], qdd_[1]),
        special_case=is_special_case(preset, qd_, qdd_),
        vectors=vectors,
        quantities=quantities,
        checks=checks,
    )
