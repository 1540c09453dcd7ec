"""Independent reference formulas for the physics tests (typed from the conventions).

Nothing here imports app.physics: these are the expected values the tests compare to.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import strategies as st

FIELDS = ("m1", "m2", "l1", "l2", "lc1", "lc2", "I1", "I2", "g")


def closed_form(p: dict, q, qd, qdd) -> dict:
    """Eqs. (11)-(12) with the corrected Coriolis term, per joint, as floats."""
    m1, m2, l1, lc1, lc2, I1, I2, g = (
        p[k] for k in ("m1", "m2", "l1", "lc1", "lc2", "I1", "I2", "g")
    )
    t1, t2 = q
    d1, d2 = qd
    a1, a2 = qdd
    H11 = m1 * lc1**2 + I1 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * math.cos(t2)) + I2
    H22 = m2 * lc2**2 + I2
    H12 = m2 * (lc2**2 + l1 * lc2 * math.cos(t2)) + I2
    h = m2 * l1 * lc2 * math.sin(t2)
    G1 = m1 * lc1 * g * math.cos(t1) + m2 * g * (lc2 * math.cos(t1 + t2) + l1 * math.cos(t1))
    G2 = m2 * g * lc2 * math.cos(t1 + t2)
    return {
        "inertial": (H11 * a1, H22 * a2),
        "coupling": (H12 * a2, H12 * a1),
        "centripetal": (-h * d2**2, h * d1**2),
        "coriolis": (-2 * h * d1 * d2, 0.0),
        "gravity": (G1, G2),
        "total": (
            H11 * a1 + H12 * a2 - h * d2**2 - 2 * h * d1 * d2 + G1,
            H12 * a1 + H22 * a2 + h * d1**2 + G2,
        ),
        "H": ((H11, H12), (H12, H22)),
        "h": h,
    }


def energy_reference(p: dict, q, qd) -> tuple[float, float]:
    """T and V from the centroid velocities computed directly from the geometry."""
    t1, t2 = q
    d1, d2 = qd
    l1, lc1, lc2 = p["l1"], p["lc1"], p["lc2"]
    v1 = np.array([-lc1 * math.sin(t1) * d1, lc1 * math.cos(t1) * d1])
    v2 = np.array(
        [
            -l1 * math.sin(t1) * d1 - lc2 * math.sin(t1 + t2) * (d1 + d2),
            l1 * math.cos(t1) * d1 + lc2 * math.cos(t1 + t2) * (d1 + d2),
        ]
    )
    T = 0.5 * p["m1"] * v1 @ v1 + 0.5 * p["m2"] * v2 @ v2
    T += 0.5 * p["I1"] * d1**2 + 0.5 * p["I2"] * (d1 + d2) ** 2
    y1 = lc1 * math.sin(t1)
    y2 = l1 * math.sin(t1) + lc2 * math.sin(t1 + t2)
    V = p["g"] * (p["m1"] * y1 + p["m2"] * y2)
    return float(T), float(V)


@st.composite
def valid_params(draw, min_inertia: float = 1e-3) -> dict:
    """Physically valid arms: lc_i <= l_i, masses and lengths of classroom size."""
    m1 = draw(st.floats(0.1, 10.0))
    m2 = draw(st.floats(0.1, 10.0))
    l1 = draw(st.floats(0.1, 2.0))
    l2 = draw(st.floats(0.1, 2.0))
    lc1 = l1 * draw(st.floats(0.0, 1.0))
    lc2 = l2 * draw(st.floats(0.0, 1.0))
    I1 = draw(st.floats(min_inertia, 1.0))
    I2 = draw(st.floats(min_inertia, 1.0))
    g = draw(st.sampled_from([0.0, 9.81, 1.62])) if draw(st.booleans()) else draw(st.floats(0, 20))
    return {
        "m1": m1,
        "m2": m2,
        "l1": l1,
        "l2": l2,
        "lc1": lc1,
        "lc2": lc2,
        "I1": I1,
        "I2": I2,
        "g": g,
    }


angles = st.floats(-2 * math.pi, 2 * math.pi)
rates = st.floats(-10.0, 10.0)
accels = st.floats(-50.0, 50.0)
pairs = st.tuples


def test_reference_values_by_hand_at_simple_poses() -> None:
    """The reference itself, checked against numbers worked out by hand."""
    p = {"m1": 2.0, "m2": 1.5, "l1": 0.8, "l2": 0.6, "lc1": 0.4, "lc2": 0.3, "I1": 0.107,
         "I2": 0.045, "g": 9.81}  # fmt: skip
    # arm straight out along x, at rest: both weights act with their full lever arms
    ref = closed_form(p, (0.0, 0.0), (0.0, 0.0), (0.0, 0.0))
    assert math.isclose(ref["gravity"][0], 2.0 * 0.4 * 9.81 + 1.5 * 9.81 * (0.8 + 0.3))
    assert math.isclose(ref["gravity"][1], 1.5 * 9.81 * 0.3)
    # arm straight up: no gravity torque
    ref = closed_form(p, (math.pi / 2, 0.0), (0.0, 0.0), (0.0, 0.0))
    assert abs(ref["total"][0]) < 1e-12 and abs(ref["total"][1]) < 1e-12
    # elbow at 90 degrees spinning joint 1 only: centripetal torque at joint 2 is h qd1^2
    ref = closed_form(p, (0.0, math.pi / 2), (2.0, 0.0), (0.0, 0.0))
    assert math.isclose(ref["centripetal"][1], 1.5 * 0.8 * 0.3 * 4.0)
    # energy of the arm level and at rest is zero; raised straight up it is m g y
    assert energy_reference(p, (0.0, 0.0), (0.0, 0.0)) == (0.0, 0.0)
    T, V = energy_reference(p, (math.pi / 2, 0.0), (0.0, 0.0))
    assert T == 0.0 and math.isclose(V, 9.81 * (2.0 * 0.4 + 1.5 * 1.1))
