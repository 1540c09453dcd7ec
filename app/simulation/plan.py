"""The motion computed ahead in chunks: ``Plan`` and ``ChunkRequest`` (pure, may run outside
any lock), the motors' work and the phase-plane series."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from app.physics import TERM_NAMES, ArmParams, energy, simulate, torque_terms
from app.physics.control import (
    Reference,
)
from app.simulation.settings import SimSettings, cumulative_work, reference_of, torque_law
from app.simulation.table import _C, COLUMNS, REFERENCE_MODES, Pair, TorqueFunction

# --------------------------------------------------------------------------- chunks


def phase_series(rows: np.ndarray, now: np.ndarray | None) -> tuple[np.ndarray, ...]:
    """Phase-plane data of sample ``rows`` (columns ``COLUMNS``) for one uPlot chart:
    (x, y1, y2, y_now), where x is a joint angle in degrees wrapped into [-180, 180)
    (as the sliders show it) and y1, y2, y_now the joint rates in rad/s.

    uPlot shares one x array between its series and wants it ascending, so every state
    is one point: joint 1's (θ1, θ̇1) in y1, joint 2's (θ2, θ̇2) in y2, the two states of
    ``now`` in y_now, NaN in the other series; then all points are sorted by x. The
    chart draws them as dots, which trace the motion's path in the plane.
    """
    q1 = _wrapped_degrees(rows[:, _C["q1"]])
    q2 = _wrapped_degrees(rows[:, _C["q2"]])
    n = len(rows)
    blank = np.full(n, np.nan)
    xs = [q1, q2]
    y1 = [rows[:, _C["qd1"]], blank]
    y2 = [blank, rows[:, _C["qd2"]]]
    y_now = [blank, blank]
    if now is not None:
        xs.append(_wrapped_degrees(np.array([now[_C["q1"]], now[_C["q2"]]])))
        y1.append(np.full(2, np.nan))
        y2.append(np.full(2, np.nan))
        y_now.append(np.array([now[_C["qd1"]], now[_C["qd2"]]]))
    x = np.concatenate(xs)
    order = np.argsort(x, kind="stable")
    return (
        x[order],
        np.concatenate(y1)[order],
        np.concatenate(y2)[order],
        np.concatenate(y_now)[order],
    )


def _wrapped_degrees(angles: np.ndarray) -> np.ndarray:
    """``wrap_angle`` of each angle (rad), in degrees."""
    return np.degrees((angles + math.pi) % (2.0 * math.pi) - math.pi)


def _shifted(law: TorqueFunction, t0: float) -> TorqueFunction:
    """``law`` seen from a chunk that starts at t0: simulate() counts time from 0."""

    def torque(t: float, q: Pair, qd: Pair) -> Sequence[float]:
        return law(t0 + t, q, qd)

    return torque


@dataclass(frozen=True)
class Plan:
    """Everything a chunk depends on: parameters, settings and the laws built from them."""

    params: ArmParams
    settings: SimSettings
    law: TorqueFunction | None
    reference: Reference | None

    @classmethod
    def of(cls, params: ArmParams, settings: SimSettings) -> Plan:
        reference = reference_of(settings) if settings.mode in REFERENCE_MODES else None
        return cls(params, settings, torque_law(params, settings), reference)

    def rows(
        self,
        i0: int,
        q: Pair,
        qd: Pair,
        steps: int,
        work: float = 0.0,
        t_max: float = 0.0,
        e_max: float = 0.0,
    ) -> np.ndarray:
        """Samples i0 ... i0 + steps (a table with COLUMNS) from (q, qd) at t = i0 dt.

        ``work``, ``t_max`` and ``e_max`` carry the running W, T_max and max |q_r - q|
        of the samples before. In the trajectory mode (q, qd) is ignored: the motion is
        the reference.
        """
        dt = self.settings.dt
        n = steps + 1
        times = (i0 + np.arange(n)) * dt
        out = np.empty((n, len(COLUMNS)))
        out[:, _C["t"]] = times
        if self.settings.mode == "trajectory":
            assert self.reference is not None
            q_a, qd_a, qdd_a = self.reference.at(times)
            terms = torque_terms(self.params, q_a, qd_a, qdd_a)
            tau = terms.total
            kinetic, potential = energy(self.params, q_a, qd_a)
        else:
            law = None if self.law is None else _shifted(self.law, i0 * dt)
            result = simulate(self.params, q, qd, steps * dt, dt, law)
            q_a, qd_a, qdd_a, tau, terms = (
                result.q,
                result.qd,
                result.qdd,
                result.tau,
                result.terms,
            )
            kinetic, potential = result.kinetic, result.potential
        out[:, 1:3] = q_a
        out[:, 3:5] = qd_a
        out[:, 5:7] = qdd_a
        out[:, 7:9] = tau
        for k, name in enumerate(TERM_NAMES):
            out[:, 9 + 2 * k : 11 + 2 * k] = getattr(terms, name)
        out[:, _C["T"]] = kinetic
        out[:, _C["V"]] = potential
        power = tau[:, 0] * qd_a[:, 0] + tau[:, 1] * qd_a[:, 1]
        out[:, _C["W"]] = cumulative_work(power, dt, work)
        out[:, _C["Tmax"]] = np.maximum(t_max, np.maximum.accumulate(kinetic))
        if self.reference is not None:
            q_ref = self.reference.at(times)[0]
            out[:, _C["qr1"] : _C["qr2"] + 1] = q_ref
            error = np.abs(q_ref - q_a).max(axis=1)
            out[:, _C["emax"]] = np.maximum(e_max, np.maximum.accumulate(error))
        else:
            out[:, _C["qr1"] : _C["qr2"] + 1] = np.nan
            out[:, _C["emax"]] = np.nan
        return out


@dataclass(frozen=True)
class ChunkRequest:
    """A chunk still to compute: the plan, where it starts, and how many steps."""

    generation: int
    plan: Plan
    i0: int
    q: Pair
    qd: Pair
    steps: int
    work: float
    t_max: float
    e_max: float

    def compute(self) -> np.ndarray:
        """The chunk's samples (pure: safe to run without holding any lock)."""
        return self.plan.rows(
            self.i0, self.q, self.qd, self.steps, self.work, self.t_max, self.e_max
        )
