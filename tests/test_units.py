"""One unit style on screen (app.units): every unit the physics core writes is shown as
kg·m², N·m, m/s², never with a caret or a bare space inside a product."""

from __future__ import annotations

import re

import pytest

from app.physics import ArmParams
from app.physics.interpretation import PRESETS, interpret, special_state
from app.units import on_screen
from app.views.controls import readable_error

_PLAIN = re.compile(r"\^|\bN m\b|\bkg m\b")


@pytest.mark.parametrize(
    ("plain", "shown"),
    [
        ("kg m^2", "kg·m²"),
        ("kg m²", "kg·m²"),
        ("N m", "N·m"),
        ("m/s^2", "m/s²"),
        ("rad/s^2", "rad/s²"),
        ("kg m^2/s", "kg·m²/s"),
        ("kg m^2/s^3", "kg·m²/s³"),
        ("N", "N"),
        ("m", "m"),
        ("rad", "rad"),
    ],
)
def test_each_plain_unit_has_one_screen_form(plain: str, shown: str) -> None:
    assert on_screen(plain) == shown
    assert on_screen(shown) == shown  # already shown: unchanged


def test_words_that_merely_contain_the_letters_are_left_alone() -> None:
    text = "IN motion, a PIN must be drawn"
    assert on_screen(text) == text


def test_every_unit_the_core_writes_is_shown_in_one_style() -> None:
    units = set(ArmParams.UNITS.values())
    params = ArmParams(m1=1.0, m2=1.0, l1=1.0, l2=1.0, lc1=0.5, lc2=0.5, I1=0.1, I2=0.1, g=9.81)
    for preset in PRESETS:
        it = interpret(preset, params, *special_state(preset, (0.3, 0.4), (0.5, 0.6), (0.7, 0.8)))
        units |= {v.unit for v in it.vectors} | {unit for _, _, unit in it.quantities}
    assert {"kg m^2", "N m", "m/s^2"} <= units  # the plain forms are really there
    for unit in units:
        assert not _PLAIN.search(on_screen(unit)), unit


def test_a_refusal_names_the_field_with_the_screen_forms() -> None:
    with pytest.raises(ValueError) as refused:
        ArmParams(m1=1.0, m2=1.0, l1=1.0, l2=1.0, lc1=0.5, lc2=0.5, I1=-0.1, I2=0.1, g=9.81)
    shown = readable_error(str(refused.value))
    assert shown.startswith("I1 must be ≥ 0 kg·m²"), shown
