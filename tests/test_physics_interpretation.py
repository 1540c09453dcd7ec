"""The interpretation presets: vectors built from the lecture's slides give each torque term.

Three independent references: ``torque_terms`` (the closed form, eqs. 11-12), the
Newton-Euler free-body diagrams from ``link_wrenches`` (eqs. 1-10), and the lecture's
own printed results (eqs. 15, 16, 17a, 17b and the corrected 19), typed out here.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.physics import ArmParams, link_wrenches, torque_terms
from app.physics.interpretation import (
    PRESETS,
    Interpretation,
    interpret,
    is_special_case,
    special_state,
)

finite = {"allow_nan": False, "allow_infinity": False}


@st.composite
def arm_params(draw: st.DrawFn) -> ArmParams:
    l1 = draw(st.one_of(st.floats(0.1, 0.95, **finite), st.floats(1.05, 2.5, **finite)))
    l2 = draw(st.floats(0.1, 2.5, **finite))
    return ArmParams(
        m1=draw(st.floats(0.05, 20.0, **finite)),
        m2=draw(st.floats(0.05, 20.0, **finite)),
        l1=l1,
        l2=l2,
        lc1=l1 * draw(st.floats(0.0, 1.0, **finite)),
        lc2=l2 * draw(st.floats(0.0, 1.0, **finite)),
        I1=draw(st.floats(0.0, 2.0, **finite)),
        I2=draw(st.floats(0.0, 2.0, **finite)),
        g=draw(st.floats(0.0, 25.0, **finite)),
    )


angle = st.floats(-2 * math.pi, 2 * math.pi, **finite)
rate = st.floats(-8.0, 8.0, **finite)
pair_angle = st.tuples(angle, angle)
pair_rate = st.tuples(rate, rate)


def close(a: float, b: float, scale: float) -> bool:
    """Equal to about 1e-9 relative to the size of the quantities involved."""
    return abs(a - b) <= 1e-9 * max(1.0, abs(scale))


def size_of(it: Interpretation) -> float:
    """A scale for the tolerance: the biggest force times the biggest lever, or moment."""
    forces = [v.magnitude for v in it.vectors if v.kind == "force"] or [0.0]
    levers = [v.magnitude for v in it.vectors if v.kind == "position"] or [1.0]
    moments = [v.magnitude for v in it.vectors if v.kind == "moment"] or [0.0]
    return max(max(forces) * max(1.0, max(levers)), max(moments), 1.0)


# ----------------------------------------------------------------- the headline property


@pytest.mark.parametrize("preset", PRESETS)
@settings(max_examples=60, deadline=None)
@given(p=arm_params(), q=pair_angle, qd=pair_rate, qdd=pair_rate)
def test_built_torque_equals_term_at_special_case(preset, p, q, qd, qdd):
    state = special_state(preset, q, qd, qdd)
    assert is_special_case(preset, state[1], state[2])
    it = interpret(preset, p, *state)
    assert it.special_case
    terms = torque_terms(p, *state)
    scale = size_of(it)
    for check in it.checks:
        expected = float(getattr(terms, check.term)[check.joint - 1])
        assert close(check.built, expected, scale), (preset, check, expected)
        assert check.expected == expected


@pytest.mark.parametrize("preset", PRESETS)
@settings(max_examples=40, deadline=None)
@given(p=arm_params(), q=pair_angle, qd=pair_rate, qdd=pair_rate)
def test_vectors_isolate_the_term_at_any_state(preset, p, q, qd, qdd):
    """Away from the special case the vectors still build exactly their own term."""
    it = interpret(preset, p, q, qd, qdd)
    terms = torque_terms(p, q, qd, qdd)
    for check in it.checks:
        expected = float(getattr(terms, check.term)[check.joint - 1])
        assert close(check.built, expected, size_of(it))


# ----------------------------------------------------------------- closed forms, typed out


def closed_form(p: ArmParams, q, qd, qdd) -> dict[str, tuple[float, float]]:
    """The CONVENTIONS closed form of eqs. (11)-(12), written out independently."""
    c1, c2, c12 = math.cos(q[0]), math.cos(q[1]), math.cos(q[0] + q[1])
    h = p.m2 * p.l1 * p.lc2 * math.sin(q[1])
    h11 = p.m1 * p.lc1**2 + p.I1 + p.m2 * (p.l1**2 + p.lc2**2 + 2 * p.l1 * p.lc2 * c2) + p.I2
    h12 = p.m2 * (p.lc2**2 + p.l1 * p.lc2 * c2) + p.I2
    h22 = p.m2 * p.lc2**2 + p.I2
    return {
        "inertial": (h11 * qdd[0], h22 * qdd[1]),
        "coupling": (h12 * qdd[1], h12 * qdd[0]),
        "centripetal": (-h * qd[1] ** 2, h * qd[0] ** 2),
        "coriolis": (-2 * h * qd[0] * qd[1], 0.0),
        "gravity": (
            p.m1 * p.lc1 * p.g * c1 + p.m2 * p.g * (p.lc2 * c12 + p.l1 * c1),
            p.m2 * p.g * p.lc2 * c12,
        ),
    }


@pytest.mark.parametrize("preset", PRESETS)
@settings(max_examples=40, deadline=None)
@given(p=arm_params(), q=pair_angle, qd=pair_rate, qdd=pair_rate)
def test_built_torque_equals_typed_closed_form(preset, p, q, qd, qdd):
    state = special_state(preset, q, qd, qdd)
    it = interpret(preset, p, *state)
    ref = closed_form(p, *state)
    for check in it.checks:
        assert close(check.built, ref[check.term][check.joint - 1], size_of(it)), check


# ----------------------------------------------------------------- slide by slide


@settings(max_examples=60, deadline=None)
@given(p=arm_params(), q=pair_angle, a1=rate.filter(lambda a: a != 0.0))
def test_h11_parallel_axis_parts(p, q, a1):
    it = interpret("inertia_h11", p, q, (0.0, 0.0), (a1, 0.0))
    values = {label: value for label, value, _unit in it.quantities}
    big_l = values["L = |r_0,c2|"]
    # Law of cosines: L^2 = l1^2 + lc2^2 + 2 l1 lc2 cos(theta2)
    assert close(big_l**2, p.l1**2 + p.lc2**2 + 2 * p.l1 * p.lc2 * math.cos(q[1]), p.l1**2)
    assert close(values["m₁l_c1² + I₁ (link 1 about joint 1)"], p.m1 * p.lc1**2 + p.I1, 1.0)
    link2 = p.m2 * (p.l1**2 + p.lc2**2 + 2 * p.l1 * p.lc2 * math.cos(q[1])) + p.I2
    assert close(values["m₂L² + I₂ (link 2 about joint 1)"], link2, link2)
    # The drawn forces m_i v_dot_ci are the centroid accelerations of the Newton-Euler
    # recursion in this state (joint 2 locked, at rest), times the masses.
    w1, w2 = link_wrenches(p, q, (0.0, 0.0), (a1, 0.0))
    np.testing.assert_allclose(it.vector("m1_a_c1").vector, p.m1 * w1.v_dot_com, atol=1e-9)
    np.testing.assert_allclose(it.vector("m2_a_c2").vector, p.m2 * w2.v_dot_com, atol=1e-9)
    np.testing.assert_allclose(it.vector("m2_a_c2").point, w2.p_com, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(p=arm_params(), q=pair_angle, a2=rate.filter(lambda a: a != 0.0))
def test_coupling_reaction_matches_newton_euler(p, q, a2):
    """f'_{1,2}, N'_{1,2} are link_wrenches' joint-2 reaction with gravity off (eq. 15)."""
    it = interpret("coupling_h12", p, q, (0.0, 0.0), (0.0, a2))
    _w1, w2 = link_wrenches(p.replace(g=0.0), q, (0.0, 0.0), (0.0, a2))
    np.testing.assert_allclose(it.vector("f_p_12").vector, w2.f_in, atol=1e-9)
    np.testing.assert_allclose(it.vector("n_p_12").vector, w2.n_in, atol=1e-9)
    np.testing.assert_allclose(it.vector("f_p_12").vector, p.m2 * w2.v_dot_com, atol=1e-9)
    # eq. (15) as printed: tau_int = -{I2 + m2 (lc2^2 + l1 lc2 cos theta2)} qdd2
    tau_int = it.vector("tau_int").vector[2]
    printed = -(p.I2 + p.m2 * (p.lc2**2 + p.l1 * p.lc2 * math.cos(q[1]))) * a2
    assert close(tau_int, printed, size_of(it))


@settings(max_examples=60, deadline=None)
@given(p=arm_params(), q=pair_angle, w1=rate.filter(lambda w: w != 0.0))
def test_centripetal_joint2_slides(p, q, w1):
    it = interpret("centripetal_j2", p, q, (w1, 0.0), (0.0, 0.0))
    f = it.vector("f_cent")
    big_l = math.sqrt(p.l1**2 + p.lc2**2 + 2 * p.l1 * p.lc2 * math.cos(q[1]))
    assert close(f.magnitude, p.m2 * w1**2 * big_l, f.magnitude)  # eq. (16)
    _w1, w2 = link_wrenches(p, q, (w1, 0.0), (0.0, 0.0))
    np.testing.assert_allclose(f.vector, p.m2 * w2.v_dot_com, atol=1e-9)
    printed = p.m2 * p.l1 * p.lc2 * w1**2 * math.sin(q[1])  # eq. (17a)
    assert close(it.vector("tau_cent").vector[2], printed, size_of(it))


@settings(max_examples=60, deadline=None)
@given(p=arm_params(), q=pair_angle, w2=rate.filter(lambda w: w != 0.0))
def test_centripetal_joint1_slides(p, q, w2):
    it = interpret("centripetal_j1", p, q, (0.0, w2), (0.0, 0.0))
    f = it.vector("f_p_cent")
    assert close(f.magnitude, p.m2 * p.lc2 * w2**2, f.magnitude)
    _w1, wr2 = link_wrenches(p, q, (0.0, w2), (0.0, 0.0))
    np.testing.assert_allclose(f.vector, p.m2 * wr2.v_dot_com, atol=1e-9)
    printed = -p.m2 * p.l1 * p.lc2 * w2**2 * math.sin(q[1])  # eq. (17b)
    assert close(it.vector("tau_p_cent").vector[2], printed, size_of(it))


@settings(max_examples=60, deadline=None)
@given(
    p=arm_params(),
    q=pair_angle,
    w1=rate.filter(lambda w: w != 0.0),
    w2=rate.filter(lambda w: w != 0.0),
)
def test_coriolis_force_is_the_cross_term_of_the_acceleration(p, q, w1, w2):
    """m2 v_dot_c2 at (w1, w2) minus its values at (w1, 0) and (0, w2) is f_Cor (eq. 18)."""
    it = interpret("coriolis_j1", p, q, (w1, w2), (0.0, 0.0))
    a_both = link_wrenches(p, q, (w1, w2), (0.0, 0.0))[1].v_dot_com
    a_1 = link_wrenches(p, q, (w1, 0.0), (0.0, 0.0))[1].v_dot_com
    a_2 = link_wrenches(p, q, (0.0, w2), (0.0, 0.0))[1].v_dot_com
    np.testing.assert_allclose(
        it.vector("f_cor").vector, p.m2 * (a_both - a_1 - a_2), atol=1e-9 * max(1, p.m2 * 64)
    )
    corrected = -2 * p.m2 * p.l1 * p.lc2 * w1 * w2 * math.sin(q[1])
    assert close(it.vector("tau_cor").vector[2], corrected, size_of(it))


def test_coriolis_torque_keeps_l1_that_eq19_drops():
    """With l1 = 0.8 m the lecture's printed eq. (19) is off by the factor l1; ours is not."""
    p = ArmParams.default()
    assert p.l1 != 1.0
    q, qd = (0.4, 1.1), (1.5, -2.0)
    it = interpret("coriolis_j1", p, q, qd, (0.0, 0.0))
    built = it.checks[0].built
    as_printed = -2 * p.m2 * p.lc2 * qd[0] * qd[1] * math.sin(q[1])
    assert built == pytest.approx(p.l1 * as_printed, rel=1e-12)
    assert abs(built - as_printed) > 0.1 * abs(as_printed)
    assert built == pytest.approx(float(torque_terms(p, q, qd, (0.0, 0.0)).coriolis[0]), rel=1e-12)
    # The remark: f_Cor acts along link 2, so it has no moment about joint 2.
    assert it.checks[1].joint == 2 and abs(it.checks[1].built) < 1e-12


@settings(max_examples=60, deadline=None)
@given(p=arm_params(), q=pair_angle)
def test_gravity_moments_match_newton_euler_at_rest(p, q):
    """At rest the joint torques of the free-body diagrams are G1, G2 (eq. 6)."""
    it = interpret("gravity", p, q, (0.0, 0.0), (0.0, 0.0))
    w1, w2 = link_wrenches(p, q, (0.0, 0.0), (0.0, 0.0))
    scale = size_of(it)
    assert close(it.checks[0].built, float(w1.n_in[2]), scale)
    assert close(it.checks[1].built, float(w2.n_in[2]), scale)
    np.testing.assert_allclose(it.vector("weight1").vector, w1.weight, atol=1e-12)
    np.testing.assert_allclose(it.vector("weight2").point, w2.p_com, atol=1e-12)


# ----------------------------------------------------------------- special states


def test_special_states_follow_the_lecture():
    q, qd, qdd = (0.3, -0.6), (0.7, -1.2), (2.0, -0.5)
    assert special_state("inertia_h11", q, qd, qdd) == (q, (0.0, 0.0), (2.0, 0.0))
    assert special_state("coupling_h12", q, qd, qdd) == (q, (0.0, 0.0), (0.0, -0.5))
    assert special_state("centripetal_j2", q, qd, qdd) == (q, (0.7, 0.0), (0.0, 0.0))
    assert special_state("centripetal_j1", q, qd, qdd) == (q, (0.0, -1.2), (0.0, 0.0))
    assert special_state("coriolis_j1", q, qd, qdd) == (q, (0.7, -1.2), (0.0, 0.0))
    assert special_state("gravity", q, qd, qdd) == (q, (0.0, 0.0), (0.0, 0.0))
    # A rate or acceleration the case needs but the user has at zero becomes 1.
    zero = (0.0, 0.0)
    assert special_state("inertia_h11", q, zero, zero)[2] == (1.0, 0.0)
    assert special_state("coriolis_j1", q, zero, zero)[1] == (1.0, 1.0)
    assert not is_special_case("inertia_h11", (0.1, 0.0), (1.0, 0.0))
    assert not interpret("gravity", ArmParams.default(), q, qd, qdd).special_case


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (("nope", (0, 0), (0, 0), (0, 0)), "preset"),
        (("gravity", (0, float("nan")), (0, 0), (0, 0)), "q"),
        (("gravity", (0, 0), (0, 0, 0), (0, 0)), "qd"),
        (("gravity", (0, 0), (0, 0), "xx"), "qdd"),
    ],
)
def test_bad_input_names_the_field(args, field):
    with pytest.raises(ValueError, match=field):
        interpret(args[0], ArmParams.default(), *args[1:])


def test_result_is_immutable_and_labelled():
    it = interpret("coupling_h12", ArmParams.default(), (0.2, 0.9), (0.0, 0.0), (0.0, 1.0))
    with pytest.raises(AttributeError):
        it.preset = "gravity"  # type: ignore[misc]
    labels = [v.label for v in it.vectors]
    assert "f′₁,₂" in labels and "τ_int" in labels
    assert it.vector("tau_int").description.startswith("= −H₁₂θ̈₂")
    assert {v.unit for v in it.vectors} == {"m", "N", "N m"}
