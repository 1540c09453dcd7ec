"""Bad input is rejected with a message that names the field and the value given."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from app.physics import ArmParams, chain_terms, link_wrenches, simulate, torque_terms

DEFAULT = {"m1": 2.0, "m2": 1.5, "l1": 0.8, "l2": 0.6, "lc1": 0.4, "lc2": 0.3, "I1": 0.107,
           "I2": 0.045, "g": 9.81}  # fmt: skip


def test_default_arm_and_helpers() -> None:
    p = ArmParams.default()
    assert p.as_dict() == DEFAULT
    assert list(p.as_dict()) == list(ArmParams.FIELDS)
    assert ArmParams.FIELDS == ("m1", "m2", "l1", "l2", "lc1", "lc2", "I1", "I2", "g")
    assert p.l1 != 1.0  # the eq. (19) erratum would hide with l1 = 1 m
    q = p.replace(m1=3.0)
    assert q.m1 == 3.0 and q.m2 == p.m2 and p.m1 == 2.0
    with pytest.raises(AttributeError):
        p.m1 = 5.0  # type: ignore[misc]
    assert ArmParams(**{**DEFAULT, "g": 0.0}).g == 0.0  # space is allowed
    assert isinstance(ArmParams(**{**DEFAULT, "m1": 2}).m1, float)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("m1", -1.0, "m1 must be > 0 kg (got -1.0)"),
        ("m2", 0.0, "m2 must be > 0 kg (got 0.0)"),
        ("l1", -0.5, "l1 must be > 0 m (got -0.5)"),
        ("l2", 0.0, "l2 must be > 0 m (got 0.0)"),
        ("lc1", 0.9, "lc1 must satisfy 0 <= lc1 <= l1 = 0.8 m (got 0.9)"),
        ("lc2", 0.9, "lc2 must satisfy 0 <= lc2 <= l2 = 0.6 m (got 0.9)"),
        ("lc2", -0.1, "lc2 must satisfy 0 <= lc2 <= l2 = 0.6 m (got -0.1)"),
        ("I1", -0.01, "I1 must be >= 0 kg m^2 (got -0.01)"),
        ("I2", -1.0, "I2 must be >= 0 kg m^2 (got -1.0)"),
        ("g", -9.81, "g must be >= 0 m/s^2 (got -9.81)"),
        ("g", math.nan, "g must be a finite number (got nan)"),
        ("m1", math.inf, "m1 must be a finite number (got inf)"),
        ("I2", "heavy", "I2 must be a finite number (got 'heavy')"),
        ("l1", None, "l1 must be a finite number (got None)"),
        ("m2", True, "m2 must be a finite number (got True)"),
    ],
)
def test_every_parameter_error_names_its_field(field: str, value: object, message: str) -> None:
    with pytest.raises(ValueError) as err:
        ArmParams(**{**DEFAULT, field: value})
    assert str(err.value) == message
    with pytest.raises(ValueError) as err2:
        ArmParams.default().replace(**{field: value})
    assert str(err2.value).startswith(field)


def test_replace_rejects_unknown_fields() -> None:
    with pytest.raises(ValueError, match=r"^mass is not a parameter"):
        ArmParams.default().replace(mass=1.0)


@pytest.mark.parametrize(
    ("arg", "value", "message"),
    [
        ("qd", np.zeros(3), r"qd must have shape \(2,\) or \(N, 2\) \(got \(3,\)\)"),
        ("q", np.zeros((4, 3)), r"q must have shape \(2,\) or \(N, 2\) \(got \(4, 3\)\)"),
        ("qdd", [0.0, math.nan], "qdd contains a non-finite value"),
        ("qdd", np.array([[0.0, math.inf]]), "qdd contains a non-finite value"),
        ("q", "ab", "q must be an array of real numbers"),
        ("qd", [[1.0, 2.0], [3.0]], "qd must be an array of numbers"),
        ("q", [1 + 2j, 0.0], "q must be an array of real numbers"),
        ("qd", None, "qd must be an array of real numbers"),
        ("q", np.zeros((2, 2, 2)), r"q must have shape \(2,\) or \(N, 2\)"),
    ],
)
def test_state_errors_name_the_argument(arg: str, value: object, message: str) -> None:
    args = {"q": [0.1, 0.2], "qd": [0.0, 0.0], "qdd": [0.0, 0.0], arg: value}
    with pytest.raises(ValueError, match=f"^{message}"):
        torque_terms(ArmParams.default(), **args)


def test_batches_of_different_lengths_are_rejected() -> None:
    with pytest.raises(ValueError, match="same number of rows"):
        torque_terms(ArmParams.default(), np.zeros((3, 2)), np.zeros((4, 2)), [0.0, 0.0])


def test_params_must_be_arm_params() -> None:
    with pytest.raises(TypeError, match="params must be an ArmParams"):
        torque_terms(DEFAULT, [0, 0], [0, 0], [0, 0])  # type: ignore[arg-type]


def test_link_wrenches_takes_one_state() -> None:
    with pytest.raises(ValueError, match=r"^q must have shape \(2,\)"):
        link_wrenches(ArmParams.default(), np.zeros((3, 2)), [0, 0], [0, 0])
    with pytest.raises(ValueError, match=r"^qd contains a non-finite value"):
        link_wrenches(ArmParams.default(), [0, 0], [math.nan, 0], [0, 0])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"m": [1.0, -2.0]}, r"m2 must be > 0 kg \(got -2.0\)"),
        ({"lc": [0.2, 0.9]}, r"lc2 must satisfy 0 <= lc2 <= l2 = 0.5 m \(got 0.9\)"),
        ({"I": [0.1, math.nan]}, r"I2 must be a finite number \(got nan\)"),
        ({"g": -1.0}, r"g must be >= 0 m/s\^2 \(got -1.0\)"),
        ({"l": [1.0]}, "l must have 2 entries like m"),
        ({"m": [1.0] * 5, "l": [1.0] * 5, "lc": [0.5] * 5, "I": [0.1] * 5}, "m must have 1 to 4"),
        ({"q": [0.0, 0.0, 0.0]}, r"q must have shape \(2,\) or \(N, 2\)"),
        ({"m": "12"}, "m must be a sequence of numbers"),
    ],
)
def test_chain_errors_name_the_field(kwargs: dict, message: str) -> None:
    args = {"m": [1.0, 1.0], "l": [1.0, 0.5], "lc": [0.5, 0.2], "I": [0.1, 0.1], "g": 9.81,
            "q": [0.0, 0.0], "qd": [0.0, 0.0], "qdd": [0.0, 0.0], **kwargs}  # fmt: skip
    with pytest.raises(ValueError, match=f"^{message}"):
        chain_terms(**args)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"dt": 0.0}, r"dt must be > 0 s"),
        ({"dt": math.nan}, "dt must be a finite number"),
        ({"t_end": -1.0}, "t_end must be >= 0 s"),
        ({"t_end": 1e9, "dt": 1e-3}, "t_end / dt must be at most"),
        ({"q0": [0.0]}, r"q0 must have shape \(2,\)"),
        ({"qd0": np.zeros((2, 2))}, r"qd0 must have shape \(2,\)"),
        ({"torque": 3.0}, "torque must be a callable"),
        ({"torque": lambda t, q, qd: (math.nan, 0.0)}, "the motion or the torque became non"),
        ({"torque": lambda t, q, qd: "xy"}, "torque"),
    ],
)
def test_simulate_errors_name_the_field(kwargs: dict, message: str) -> None:
    args = {"q0": [0.1, 0.2], "qd0": [0.0, 0.0], "t_end": 0.01, "dt": 1e-3, **kwargs}
    with pytest.raises(ValueError, match=f"^{message}"):
        simulate(ArmParams.default(), **args)


def test_importing_the_core_pulls_in_no_viser_sympy_or_trimesh() -> None:
    code = (
        "import sys, app.physics, app.physics.control\n"
        "bad = [m for m in ('viser', 'sympy', 'trimesh') if m in sys.modules]\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
