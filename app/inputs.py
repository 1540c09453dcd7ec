"""One family of numeric inputs: every number a browser may send the server.

A joint slider of the 2-link house (``app.state.JointInput``) or of the robot room
(``app.features.robot.model.JointSpec``), an arm-parameter box
(``app.state.ParamInput``) and a box of the Simulate tab (``app.simulation.SimInput``)
each describe one number: what it is called on screen, its unit, its range and step
in display units, and the factor into SI. ``NumberInput`` is what they share: the label,
the conversion and the one check of what a browser sent, with one wording for every
refusal, always naming the field first::

    θ2 must be a number (got 'abc')
    τ1 must be a finite number (got nan)
    m1 must be > 0 kg (got 0.0)
    I2 must be between 0 and 10 kg·m² (got 11.0)

Nothing here imports viser; units are written as the screen shows them (app.units).
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["NumberInput", "finite_number", "shown_value"]


def shown_value(value: Any) -> str:
    """How a refused value is quoted: as a float where it is one, else its repr."""
    try:
        return repr(float(value))
    except (TypeError, ValueError, OverflowError):
        return repr(value)


def finite_number(name: str, value: Any) -> float:
    """``value`` as a float if it is a finite number (not a bool), else ValueError
    beginning with ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a number (got {value!r})")
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"{name} must be a finite number (got {shown_value(value)})")
    return x


class NumberInput:
    """What every numeric input has: mixed into a frozen dataclass that defines
    ``unit``, ``minimum``, ``maximum``, ``step``, ``to_si`` and the name it is
    refused under (``field_name``); ``strictly_positive`` may be set too."""

    unit: str
    minimum: float
    maximum: float
    step: float
    to_si: float
    strictly_positive: bool = False

    @property
    def field_name(self) -> str:
        """The name a message about this input begins with (θ1, m2, τ1 ...)."""
        raise NotImplementedError

    @property
    def label(self) -> str:
        """The widget's label: the name, then the unit, e.g. ``θ1 (deg)``."""
        return f"{self.field_name} ({self.unit})"

    def display(self, value_si: float) -> float:
        """An SI value in display units."""
        return value_si / self.to_si

    def check_display(self, value: Any) -> float:
        """``value`` (display units, as a browser sent it) if it is a finite number
        in range, else ValueError naming the field. Returns display units."""
        name = self.field_name
        x = finite_number(name, value)
        if self.strictly_positive and not x > 0.0:
            raise ValueError(f"{name} must be > 0 {self.unit} (got {shown_value(value)})")
        if not self.minimum <= x <= self.maximum:
            raise ValueError(
                f"{name} must be between {self.minimum:g} and {self.maximum:g} {self.unit} "
                f"(got {shown_value(value)})"
            )
        return x

    def check(self, value: Any) -> float:
        """``check_display`` and then into SI."""
        return self.check_display(value) * self.to_si
