"""One family of numeric inputs (app.inputs.NumberInput): the 2-link house's joint
sliders and parameter boxes, the robot room's joint sliders and the Simulate tab's
boxes check a browser's value the same way, with one wording naming the field."""

from __future__ import annotations

import math
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from app.features.robot.model import joint_specs
from app.inputs import NumberInput
from app.robots import load_robot
from app.simulation import SIM_INPUTS
from app.state import JOINT_INPUTS, PARAM_INPUTS, validate_joint

EVERY = (
    *JOINT_INPUTS,
    *PARAM_INPUTS,
    *SIM_INPUTS,
    *joint_specs(load_robot("arm6")),
    *joint_specs(load_robot("scara")),
)


def test_every_numeric_input_is_one_kind() -> None:
    assert all(isinstance(spec, NumberInput) for spec in EVERY)
    for spec in EVERY:
        assert spec.label == f"{spec.field_name} ({spec.unit})"
        assert spec.minimum < spec.maximum and spec.step > 0 and spec.to_si > 0


@pytest.mark.parametrize("spec", EVERY, ids=lambda s: f"{type(s).__name__}:{s.field_name}")
@pytest.mark.parametrize(
    ("value", "says"),
    [
        ("abc", "must be a number (got 'abc')"),
        (True, "must be a number (got True)"),
        (None, "must be a number (got None)"),
        (math.nan, "must be a finite number (got nan)"),
        (-math.inf, "must be a finite number (got -inf)"),
        (1e300, "must be between"),
    ],
)
def test_a_bad_value_is_refused_naming_the_field(spec: Any, value: Any, says: str) -> None:
    with pytest.raises(ValueError) as info:
        spec.check(value)
    message = str(info.value)
    assert message.startswith(spec.field_name + " ") and says in message, message


@given(data=st.data())
def test_a_value_in_range_comes_back_in_si(data: st.DataObject) -> None:
    spec = data.draw(st.sampled_from(EVERY))
    low = max(spec.minimum, 1e-9) if getattr(spec, "strictly_positive", False) else spec.minimum
    value = data.draw(st.floats(low, spec.maximum, allow_nan=False))
    assert spec.check(value) == pytest.approx(value * spec.to_si, rel=1e-12, abs=1e-300)
    assert spec.display(spec.check(value)) == pytest.approx(value, rel=1e-12, abs=1e-300)


def test_the_houses_validator_is_the_inputs_check() -> None:
    for spec in JOINT_INPUTS:
        for value in (spec.minimum, 0.5 * (spec.minimum + spec.maximum), spec.maximum):
            assert validate_joint(spec.key, value) == spec.check(value)
        with pytest.raises(ValueError, match=f"^{spec.field_name} must be between"):
            validate_joint(spec.key, spec.maximum + 1.0)
