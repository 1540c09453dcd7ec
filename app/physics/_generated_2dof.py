"""Numeric kernels of the 2-DOF arm (interim: the CONVENTIONS closed form, eqs. 11-12).

This module is replaced by the output of ``python -m app.physics.codegen``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def terms_scalar(
    m1: float, m2: float, l1: float, l2: float, lc1: float, lc2: float,
    I1: float, I2: float, g: float,
    q1: float, q2: float, qd1: float, qd2: float, qdd1: float, qdd2: float,
) -> tuple[float, ...]:  # fmt: skip
    c1 = math.cos(q1)
    c2 = math.cos(q2)
    c12 = math.cos(q1 + q2)
    h = m2 * l1 * lc2 * math.sin(q2)
    H11 = m1 * lc1**2 + I1 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + I2
    H12 = m2 * (lc2**2 + l1 * lc2 * c2) + I2
    H22 = m2 * lc2**2 + I2
    G1 = m1 * lc1 * g * c1 + m2 * g * (lc2 * c12 + l1 * c1)
    G2 = m2 * g * lc2 * c12
    return (
        H11 * qdd1, H22 * qdd2, H12 * qdd2, H12 * qdd1,
        -h * qd2**2, h * qd1**2, -2 * h * qd1 * qd2, 0.0,
        G1, G2, H11, H12, H12, H22,
    )  # fmt: skip


def terms_array(
    m1: float, m2: float, l1: float, l2: float, lc1: float, lc2: float,
    I1: float, I2: float, g: float,
    q1: Any, q2: Any, qd1: Any, qd2: Any, qdd1: Any, qdd2: Any,
) -> tuple[Any, ...]:  # fmt: skip
    c1 = np.cos(q1)
    c2 = np.cos(q2)
    c12 = np.cos(q1 + q2)
    h = m2 * l1 * lc2 * np.sin(q2)
    H11 = m1 * lc1**2 + I1 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + I2
    H12 = m2 * (lc2**2 + l1 * lc2 * c2) + I2
    H22 = m2 * lc2**2 + I2
    G1 = m1 * lc1 * g * c1 + m2 * g * (lc2 * c12 + l1 * c1)
    G2 = m2 * g * lc2 * c12
    return (
        H11 * qdd1, H22 * qdd2, H12 * qdd2, H12 * qdd1,
        -h * qd2**2, h * qd1**2, -2 * h * qd1 * qd2, 0.0,
        G1, G2, H11, H12, H12, H22,
    )  # fmt: skip
