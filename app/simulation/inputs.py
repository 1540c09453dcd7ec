"""The simulation's number boxes and choices, and the checks of what a browser sends."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from app.inputs import NumberInput
from app.simulation.table import _DEG, DT_CHOICES_MS

# --------------------------------------------------------------------------- inputs


@dataclass(frozen=True)
class SimInput(NumberInput):
    """One numeric input of the Simulate tab: its range in display units and the unit.

    ``to_si`` multiplies a display value into SI (degrees to radians for angles). The
    label, the conversion and the check of a sent value are ``app.inputs.NumberInput``'s.
    """

    key: str
    name: str
    unit: str
    minimum: float
    maximum: float
    step: float
    to_si: float = 1.0
    hint: str = ""

    @property
    def field_name(self) -> str:
        return self.name


SIM_INPUTS: tuple[SimInput, ...] = (
    SimInput("tau1", "τ1", "N·m", -50.0, 50.0, 0.5, hint="torque of motor 1 on link 1"),
    SimInput("tau2", "τ2", "N·m", -50.0, 50.0, 0.5, hint="torque of motor 2 on link 2"),
    SimInput("target1", "target θ1", "deg", -180.0, 180.0, 1.0, _DEG, "θ1 the PD law drives to"),
    SimInput("target2", "target θ2", "deg", -180.0, 180.0, 1.0, _DEG, "θ2 the PD law drives to"),
    SimInput("pd_kp", "Kp", "N·m/rad", 0.0, 500.0, 1.0, hint="stiffness of the PD law"),
    SimInput("pd_kd", "Kd", "N·m·s/rad", 0.0, 100.0, 0.5, hint="damping of the PD law"),
    SimInput("ct_kp", "Kp", "1/s²", 0.0, 1000.0, 1.0, hint="error feedback on q_r − q"),
    SimInput("ct_kd", "Kd", "1/s", 0.0, 100.0, 0.5, hint="error feedback on q̇_r − q̇"),
    SimInput("amp1", "amplitude θ1", "deg", 0.0, 180.0, 1.0, _DEG),
    SimInput("amp2", "amplitude θ2", "deg", 0.0, 180.0, 1.0, _DEG),
    SimInput("freq1", "frequency θ1", "Hz", 0.0, 3.0, 0.05),
    SimInput("freq2", "frequency θ2", "Hz", 0.0, 3.0, 0.05),
    SimInput("offset1", "offset θ1", "deg", -180.0, 180.0, 1.0, _DEG),
    SimInput("offset2", "offset θ2", "deg", -180.0, 180.0, 1.0, _DEG),
    SimInput("start1", "start θ1", "deg", -180.0, 180.0, 1.0, _DEG),
    SimInput("start2", "start θ2", "deg", -180.0, 180.0, 1.0, _DEG),
    SimInput("end1", "end θ1", "deg", -180.0, 180.0, 1.0, _DEG),
    SimInput("end2", "end θ2", "deg", -180.0, 180.0, 1.0, _DEG),
    SimInput("duration", "move duration", "s", 0.1, 10.0, 0.05),
    SimInput("t_start", "move starts at", "s", 0.0, 10.0, 0.05),
    SimInput("speed", "speed", "× real time", 0.1, 2.0, 0.1),
)
"""Every numeric input, in GUI order."""

_INPUTS = {spec.key: spec for spec in SIM_INPUTS}

# key -> (SimSettings field, index in a pair or None)
_FIELD_OF: dict[str, tuple[str, int | None]] = {
    "tau1": ("tau", 0),
    "tau2": ("tau", 1),
    "target1": ("q_target", 0),
    "target2": ("q_target", 1),
    "pd_kp": ("pd_kp", None),
    "pd_kd": ("pd_kd", None),
    "ct_kp": ("ct_kp", None),
    "ct_kd": ("ct_kd", None),
    "amp1": ("amplitude", 0),
    "amp2": ("amplitude", 1),
    "freq1": ("frequency", 0),
    "freq2": ("frequency", 1),
    "offset1": ("offset", 0),
    "offset2": ("offset", 1),
    "start1": ("q_start", 0),
    "start2": ("q_start", 1),
    "end1": ("q_end", 0),
    "end2": ("q_end", 1),
    "duration": ("duration", None),
    "t_start": ("t_start", None),
    "speed": ("speed", None),
}


def sim_input(key: str) -> SimInput:
    """The SimInput for ``key`` ("tau1", "pd_kp", ...)."""
    return _INPUTS[key]


def validate_input(key: str, value: Any) -> float:
    """Check a display value from the browser; return it in SI.

    Raises ValueError whose message begins with the input's name (e.g. ``τ1``) for a
    non-number, NaN, inf or a value outside the input's range.
    """
    return _INPUTS[key].check(value)


def validate_choice(name: str, value: Any, choices: Sequence[str]) -> str:
    """``value`` if it is one of ``choices``, else ValueError naming ``name``."""
    if not isinstance(value, str) or value not in choices:
        shown = ", ".join(repr(c) for c in choices)
        raise ValueError(f"{name} must be one of {shown} (got {value!r})")
    return value


def validate_flag(name: str, value: Any) -> bool:
    """``value`` if it is a bool, else ValueError naming ``name``."""
    if not isinstance(value, bool):
        raise ValueError(f"{name} must be on or off (got {value!r})")
    return value


def validate_dt_ms(value: Any) -> float:
    """The integration step from its dropdown text (ms); returned in s."""
    return float(validate_choice("dt", value, DT_CHOICES_MS)) * 1e-3
