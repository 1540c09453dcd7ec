"""Playback of a simulated or planned motion for one browser: pure logic, no viser, no threads.

Forward dynamics (what a simulator integrates) gives the motion from the torques,
qdd = H^-1 (tau - C - G); inverse dynamics (eqs. 11-13) gives the torques from a
chosen motion. The player covers both:

- simulation modes ``zero``, ``constant``, ``gravity``, ``pd`` and ``computed`` run
  ``app.physics.simulate`` (fixed-step RK4) under a torque law from
  ``app.physics.control``;
- the ``trajectory`` mode evaluates a reference q(t) and its torques (inverse dynamics,
  vectorised ``torque_terms``).

The motion is computed ahead in chunks of ``CHUNK_S`` seconds and kept as one table
of samples every dt (columns in ``COLUMNS``): q, qd, qdd, tau, the five terms of tau,
the energies, the motors' work and, when there is a reference, the reference angles
and the tracking error. A chunk is requested with ``request()`` (cheap, under the
caller's lock), computed with ``ChunkRequest.compute()`` (pure, may run outside any
lock) and added with ``accept()``. ``advance(seconds)`` moves the playhead.

Energy bookkeeping: E = T + V (``app.physics.energy``), W = the work of the motors,
the integral of tau . qd over time (a fourth-order rule on the samples).
Energy balance says E - E0 = W, so the shown drift

    drift = (E - E0 - W) / max(|E0|, T_max)

(T_max: the largest kinetic energy so far) measures the integrator's error only. In
the free swing W = 0 and it is the relative change of the total energy.

Degrees exist only at the GUI edge: ``SimInput.to_si`` converts display values.

The package's rooms: ``table`` (modes, columns), ``inputs`` (the boxes and their
checks), ``settings`` (a run's settings, its torque law and reference), ``plan`` (the
chunks computed ahead) and ``player`` (the playhead). Nothing here imports viser.
"""

from __future__ import annotations

from app.simulation.inputs import (
    SIM_INPUTS,
    SimInput,
    sim_input,
    validate_choice,
    validate_dt_ms,
    validate_flag,
    validate_input,
)
from app.simulation.plan import ChunkRequest, Plan, phase_series
from app.simulation.player import Sample, SimPlayer
from app.simulation.settings import SimSettings, cumulative_work, reference_of, torque_law
from app.simulation.table import (
    CHUNK_S,
    COLUMNS,
    CSV_COLUMNS,
    DT_CHOICES_MS,
    ENERGY_SERIES,
    LOOKAHEAD_S,
    MAX_TIME_S,
    MODE_FORMULAS,
    MODE_TITLES,
    MODES,
    PAGE_S,
    PLOT_POINTS,
    QD_LIMIT,
    RECORD_S,
    REFERENCE_KINDS,
    REFERENCE_MODES,
    REFERENCE_TITLES,
    wrap_angle,
)

__all__ = [
    "CHUNK_S",
    "COLUMNS",
    "CSV_COLUMNS",
    "DT_CHOICES_MS",
    "ENERGY_SERIES",
    "LOOKAHEAD_S",
    "MAX_TIME_S",
    "MODES",
    "MODE_FORMULAS",
    "MODE_TITLES",
    "PAGE_S",
    "PLOT_POINTS",
    "QD_LIMIT",
    "RECORD_S",
    "REFERENCE_KINDS",
    "REFERENCE_MODES",
    "REFERENCE_TITLES",
    "SIM_INPUTS",
    "ChunkRequest",
    "Plan",
    "Sample",
    "SimInput",
    "SimPlayer",
    "SimSettings",
    "cumulative_work",
    "phase_series",
    "reference_of",
    "sim_input",
    "torque_law",
    "validate_choice",
    "validate_dt_ms",
    "validate_flag",
    "validate_input",
    "wrap_angle",
]
