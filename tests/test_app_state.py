"""The browser state and its recompute, without a server."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.physics import ArmParams, torque_terms
from app.state import (
    JOINT_INPUTS,
    PARAM_INPUTS,
    TERMS,
    ArmState,
    ViewOptions,
    joint_input,
    recompute,
    validate_joint,
    validate_param,
)

BAD_NUMBERS = [math.nan, math.inf, -math.inf, -1e300, 1e300, "3", None, True, [1.0]]


def test_slider_labels_begin_with_the_symbols_and_name_their_units() -> None:
    labels = [spec.label for spec in JOINT_INPUTS]
    assert labels == [
        "θ1 (deg)",
        "θ2 (deg)",
        "θ\u03071 (rad/s)",
        "θ\u03072 (rad/s)",
        "θ\u03081 (rad/s²)",
        "θ\u03082 (rad/s²)",
    ]


def test_parameter_boxes_cover_every_field_with_units() -> None:
    assert [p.name for p in PARAM_INPUTS] == list(ArmParams.FIELDS)
    for spec in PARAM_INPUTS:
        assert spec.label.startswith(spec.name + " (") and spec.label.endswith(")")


@pytest.mark.parametrize("key", [spec.key for spec in JOINT_INPUTS])
@pytest.mark.parametrize("bad", BAD_NUMBERS)
def test_every_slider_refuses_garbage_and_names_itself(key: str, bad: object) -> None:
    with pytest.raises(ValueError) as info:
        validate_joint(key, bad)
    assert str(info.value).startswith(joint_input(key).symbol + " ")


@pytest.mark.parametrize("key", [spec.key for spec in JOINT_INPUTS])
def test_every_slider_refuses_values_just_outside_its_range(key: str) -> None:
    spec = joint_input(key)
    for outside in (spec.minimum - spec.step, spec.maximum + spec.step):
        with pytest.raises(ValueError, match="must be between"):
            validate_joint(key, outside)
    assert validate_joint(key, spec.maximum) == pytest.approx(spec.maximum * spec.to_si)


def test_degrees_become_radians_at_the_edge() -> None:
    assert validate_joint("q1", 90.0) == pytest.approx(math.pi / 2, rel=1e-15)
    assert validate_joint("q2", -180.0) == pytest.approx(-math.pi, rel=1e-15)
    assert validate_joint("qd1", 2.5) == 2.5
    assert validate_joint("qdd2", -7) == -7.0


@pytest.mark.parametrize("name", ArmParams.FIELDS)
@pytest.mark.parametrize("bad", BAD_NUMBERS)
def test_every_parameter_refuses_garbage_and_names_itself(name: str, bad: object) -> None:
    params = ArmParams.default()
    with pytest.raises(ValueError) as info:
        validate_param(params, name, bad)
    assert str(info.value).startswith(name + " ")


@pytest.mark.parametrize(
    ("name", "value", "fragment"),
    [
        ("m1", -1.0, "m1 must be > 0"),
        ("m2", 0.0, "m2 must be > 0"),
        ("l1", 0.0, "l1 must be > 0"),
        ("l2", -0.5, "l2 must be > 0"),
        ("lc1", -0.1, "lc1"),
        ("lc2", 0.61, "lc2"),  # l2 = 0.6 m by default
        ("I1", -0.001, "I1"),
        ("I2", 11.0, "I2 must be between"),
        ("g", -9.81, "g"),
        ("m1", 51.0, "m1 must be between"),
    ],
)
def test_physical_and_range_limits(name: str, value: float, fragment: str) -> None:
    with pytest.raises(ValueError, match=fragment):
        validate_param(ArmParams.default(), name, value)


def test_shortening_a_link_below_its_centroid_is_refused_naming_the_centroid() -> None:
    with pytest.raises(ValueError) as info:
        validate_param(ArmParams.default(), "l1", 0.3)  # lc1 = 0.4 m
    assert "lc1" in str(info.value)


def test_valid_parameter_changes_only_that_field() -> None:
    params = ArmParams.default()
    changed = validate_param(params, "g", 0.0)
    assert changed.g == 0.0
    assert {k: v for k, v in changed.as_dict().items() if k != "g"} == {
        k: v for k, v in params.as_dict().items() if k != "g"
    }


def test_state_is_immutable_and_checked() -> None:
    state = ArmState.default()
    with pytest.raises(AttributeError):
        state.q = (0.0, 0.0)  # type: ignore[misc]
    for bad in [(math.nan, 0.0), (0.0,), "ab", (0.0, math.inf)]:
        with pytest.raises(ValueError):
            state.replace(qd=bad)
    with pytest.raises(TypeError):
        state.replace(params={"m1": 1.0})


def test_with_joint_sets_one_entry() -> None:
    state = ArmState.default()
    moved = state.with_joint("qd2", -3.0)
    assert moved.qd == (state.qd[0], -3.0)
    assert moved.q == state.q and moved.qdd == state.qdd
    assert moved.joint("qd2") == -3.0


def test_default_state_moves_every_term() -> None:
    derived = recompute(ArmState.default())
    for term in TERMS:
        assert derived.term(1, term) != 0.0, term
    assert ArmState.default().params.l1 != 1.0  # l1 = 1 m would hide the eq. (19) slip


def test_view_options() -> None:
    view = ViewOptions()
    assert all(view.shows(t) for t in TERMS) and view.shows("total")
    hidden = view.with_term("coriolis", False)
    assert not hidden.shows("coriolis") and hidden.shows("total")
    assert hidden.with_term("coriolis", True) == view
    assert view.option("fbd.exploded", "unset") == "unset"
    with_opt = view.with_option("fbd.exploded", True)
    assert with_opt.option("fbd.exploded") is True
    assert with_opt.with_option("a", 1).extra == (("a", 1), ("fbd.exploded", True))
    with pytest.raises(ValueError, match="unknown term"):
        ViewOptions(visible_terms=frozenset({"friction"}))


angles = st.floats(-math.pi, math.pi)
rates = st.floats(-10.0, 10.0)


@settings(max_examples=60, deadline=None)
@given(q1=angles, q2=angles, qd1=rates, qd2=rates, qdd1=rates, qdd2=rates)
def test_recompute_matches_the_core_and_an_independent_derivation(
    q1: float, q2: float, qd1: float, qd2: float, qdd1: float, qdd2: float
) -> None:
    p = ArmParams(m1=1.7, m2=0.9, l1=0.7, l2=0.5, lc1=0.3, lc2=0.2, I1=0.05, I2=0.02, g=9.81)
    state = ArmState(q=(q1, q2), qd=(qd1, qd2), qdd=(qdd1, qdd2), params=p)
    derived = recompute(state)
    core = torque_terms(p, (q1, q2), (qd1, qd2), (qdd1, qdd2))
    for i in (1, 2):
        for term in (*TERMS, "total"):
            assert derived.term(i, term) == float(getattr(core, term)[i - 1])
    # h from the conventions sheet (eqs. 11-12), typed here independently.
    h = p.m2 * p.l1 * p.lc2 * math.sin(q2)
    assert derived.h == pytest.approx(h, rel=1e-12, abs=1e-15)
    # Positions the scene draws: joint 2 and the centroids (planar forward kinematics).
    j2 = (p.l1 * math.cos(q1), p.l1 * math.sin(q1))
    c1 = (p.lc1 * math.cos(q1), p.lc1 * math.sin(q1))
    c2 = (j2[0] + p.lc2 * math.cos(q1 + q2), j2[1] + p.lc2 * math.sin(q1 + q2))
    link1, link2 = derived.links
    assert tuple(link2.p_joint[:2]) == pytest.approx(j2, abs=1e-12)
    assert tuple(link1.p_com[:2]) == pytest.approx(c1, abs=1e-12)
    assert tuple(link2.p_com[:2]) == pytest.approx(c2, abs=1e-12)
    assert derived.phi == (q1, q1 + q2)


# ----------------------------------------------------------------------------- box text


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("2", 2.0),
        ("-0.5", -0.5),
        (".25", 0.25),
        ("5.", 5.0),
        ("1e9", 1e9),
        ("1E9", 1e9),
        ("2.5e-3", 0.0025),
        ("1.5e-1", 0.15),
        ("+3e+2", 300.0),
        ("1,5", 1.5),
        ("  0.6 ", 0.6),
    ],
)
def test_box_text_becomes_exactly_the_number_written(text: str, value: float) -> None:
    from app.state import parse_param_text

    assert parse_param_text("m1", text) == value  # exact: the same float Python reads


@pytest.mark.parametrize(
    "text",
    [
        "abc",
        "",
        "   ",
        "1e",
        "e5",
        "1e9999",
        "1e999",
        "1e-999",
        "--1",
        "1.2.3",
        "1,5,6",
        "2 kg",
        "1_000",
        "0x10",
        "nan",
        "inf",
        "1/2",
        "x" * 41,
        "1" * 41,
    ],
)
def test_box_text_that_is_not_a_plain_number_is_refused_with_the_name(text: str) -> None:
    from app.state import parse_param_text

    with pytest.raises(ValueError) as info:
        parse_param_text("lc2", text)
    assert str(info.value).startswith("lc2 ")


def test_a_refused_box_text_never_reaches_the_parameters() -> None:
    from app.state import parse_param_text

    params = ArmParams.default()
    with pytest.raises(ValueError, match="m1 must be between"):
        validate_param(params, "m1", parse_param_text("m1", "1e9"))  # parsed exactly, refused
    assert validate_param(params, "m1", parse_param_text("m1", "2.5e0")).m1 == 2.5


@given(st.floats(min_value=-1e300, max_value=1e300, allow_nan=False))
def test_a_box_shows_text_that_reads_back_as_the_same_number(value: float) -> None:
    from app.state import format_param, parse_param_text

    assert parse_param_text("g", format_param(value)) == value


def test_the_lesson_position_in_the_state_is_checked() -> None:
    from app.state import LessonPosition

    here = LessonPosition("03_inertia_tensor", 2)
    state = ArmState.default().replace(lesson=here)
    assert state.lesson == here and state != ArmState.default()
    assert state.replace(lesson=None) == ArmState.default()
    assert LessonPosition("01_" + "a" * 252, 0).lesson_id  # the longest file stem
    for lesson_id, step, field in [
        ("", 0, "lesson_id"),
        ("x" * 256, 0, "lesson_id"),
        ("a", -1, "step"),
        ("a", True, "step"),
        ("a", 1.5, "step"),
    ]:
        with pytest.raises(ValueError, match=field):
            LessonPosition(lesson_id, step)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="lesson must be a LessonPosition"):
        ArmState.default().replace(lesson=("03_inertia_tensor", 2))
