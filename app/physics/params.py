"""Parameters of the 2-DOF planar arm, validated where they come in.

Units are SI: kg, m, kg m^2 and m/s^2. The meaning of each field follows the
model in docs/model.md: link i has mass ``m_i``, length ``l_i``, its centroid at
distance ``lc_i`` from joint i along the link, and centroidal inertia ``I_i``
about the joint axis z. Gravity is the vector (0, -g, 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from numbers import Real
from typing import Any, ClassVar

__all__ = ["ArmParams", "check_finite_number"]


def _show(value: Any) -> str:
    """Render a user-supplied value for an error message."""
    if isinstance(value, Real) and not isinstance(value, bool):
        return repr(float(value))
    return repr(value)


def check_finite_number(name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise ValueError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, Real):
        # numpy scalars register as numbers.Real; strings, None and the like do not
        raise ValueError(f"{name} must be a finite number (got {_show(value)})")
    out = float(value)
    if not math.isfinite(out):
        raise ValueError(f"{name} must be a finite number (got {_show(value)})")
    return out


def check_positive(name: str, value: Any, unit: str) -> float:
    out = check_finite_number(name, value)
    if not out > 0.0:
        raise ValueError(f"{name} must be > 0 {unit} (got {_show(value)})")
    return out


def check_non_negative(name: str, value: Any, unit: str) -> float:
    out = check_finite_number(name, value)
    if out < 0.0:
        raise ValueError(f"{name} must be >= 0 {unit} (got {_show(value)})")
    return out


def check_centroid(name: str, value: Any, length_name: str, length: float) -> float:
    out = check_finite_number(name, value)
    if out < 0.0 or out > length:
        raise ValueError(
            f"{name} must satisfy 0 <= {name} <= {length_name} = {length!r} m (got {_show(value)})"
        )
    return out


@dataclass(frozen=True)
class ArmParams:
    """Physical parameters of the 2-DOF arm (SI units), checked on creation.

    Raises ValueError, naming the field and the value given, when a value is not a
    finite number, m_i <= 0, l_i <= 0, I_i < 0, lc_i outside [0, l_i] or g < 0.
    g = 0 (no gravity) is allowed.
    """

    m1: float
    m2: float
    l1: float
    l2: float
    lc1: float
    lc2: float
    I1: float
    I2: float
    g: float

    FIELDS: ClassVar[tuple[str, ...]] = ("m1", "m2", "l1", "l2", "lc1", "lc2", "I1", "I2", "g")
    UNITS: ClassVar[dict[str, str]] = {
        "m1": "kg",
        "m2": "kg",
        "l1": "m",
        "l2": "m",
        "lc1": "m",
        "lc2": "m",
        "I1": "kg m^2",
        "I2": "kg m^2",
        "g": "m/s^2",
    }

    def __post_init__(self) -> None:
        # Check in field order so the first bad field is the one reported.
        checked: dict[str, float] = {}
        checked["m1"] = check_positive("m1", self.m1, "kg")
        checked["m2"] = check_positive("m2", self.m2, "kg")
        checked["l1"] = check_positive("l1", self.l1, "m")
        checked["l2"] = check_positive("l2", self.l2, "m")
        checked["lc1"] = check_centroid("lc1", self.lc1, "l1", checked["l1"])
        checked["lc2"] = check_centroid("lc2", self.lc2, "l2", checked["l2"])
        checked["I1"] = check_non_negative("I1", self.I1, "kg m^2")
        checked["I2"] = check_non_negative("I2", self.I2, "kg m^2")
        checked["g"] = check_non_negative("g", self.g, "m/s^2")
        for name, value in checked.items():
            object.__setattr__(self, name, value)

    @classmethod
    def default(cls) -> ArmParams:
        """The app's default arm. l1 is 0.8 m on purpose: with l1 = 1 m the eq. (19) slip hides."""
        return cls(m1=2.0, m2=1.5, l1=0.8, l2=0.6, lc1=0.4, lc2=0.3, I1=0.107, I2=0.045, g=9.81)

    def replace(self, **changes: Any) -> ArmParams:
        """A new validated ArmParams with some fields changed (ValueError names a bad field)."""
        unknown = [k for k in changes if k not in self.FIELDS]
        if unknown:
            raise ValueError(
                f"{unknown[0]} is not a parameter of the arm (known: {', '.join(self.FIELDS)})"
            )
        values = self.as_dict()
        values.update(changes)
        return ArmParams(**values)

    def as_dict(self) -> dict[str, float]:
        """The parameters as a dict in field order."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def as_tuple(self) -> tuple[float, ...]:
        """The parameters as a tuple in field order (m1, m2, l1, l2, lc1, lc2, I1, I2, g)."""
        return (self.m1, self.m2, self.l1, self.l2, self.lc1, self.lc2, self.I1, self.I2, self.g)
