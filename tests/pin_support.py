"""Pinocchio models of the shipped robots, for tests that compare against them."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from app.robots import ROBOTS, robot_path


def pin_model(name: str) -> tuple[object, object]:
    """(model, data) of shipped robot ``name``, with the app's gravity."""
    model = pin.buildModelFromUrdf(str(robot_path(name)))
    model.gravity.linear = np.array(ROBOTS[name].gravity)
    return model, model.createData()


def pin_config(model: object, q: np.ndarray) -> np.ndarray:
    """Pinocchio's configuration vector for joint values ``q``: a continuous joint is
    a unit complex number (cos, sin)."""
    out: list[float] = []
    for joint in list(model.joints)[1:]:  # type: ignore[attr-defined]
        value = q[joint.idx_v]
        out += [np.cos(value), np.sin(value)] if joint.nq == 2 else [value]
    return np.array(out)
