"""``SimPlayer``: the playhead over the computed samples, the plots' pages and the record."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from app.physics import TERM_NAMES, ArmParams
from app.simulation.plan import ChunkRequest, Plan, phase_series
from app.simulation.settings import SimSettings, _pair, reference_of
from app.simulation.table import (
    _C,
    CHUNK_S,
    COLUMNS,
    CSV_COLUMNS,
    ENERGY_SERIES,
    LOOKAHEAD_S,
    MAX_TIME_S,
    PAGE_S,
    PLOT_POINTS,
    QD_LIMIT,
    RECORD_S,
    Pair,
    wrap_angle,
)

# --------------------------------------------------------------------------- samples


@dataclass(frozen=True)
class Sample:
    """One instant of the motion, what the views show (SI units).

    ``energy0`` is E at t = 0; ``drift`` = (E - E0 - W) / ``drift_scale`` with
    ``drift_scale`` = max(|E0|, T_max). ``q_ref``/``error`` (q_r - q) are None without
    a reference; ``error_max`` is the largest |q_r - q| so far (rad).
    """

    index: int
    t: float
    q: Pair
    qd: Pair
    qdd: Pair
    tau: Pair
    terms: dict[str, Pair]
    kinetic: float
    potential: float
    work: float
    energy0: float
    drift_scale: float
    q_ref: Pair | None
    error: Pair | None
    error_max: float | None

    @property
    def total_energy(self) -> float:
        """E = T + V (J)."""
        return self.kinetic + self.potential

    @property
    def balance(self) -> float:
        """E - E0 - W (J): zero up to the integration error."""
        return self.total_energy - self.energy0 - self.work

    @property
    def drift(self) -> float:
        """The balance relative to max(|E0|, T_max); 0 when both are 0."""
        return self.balance / self.drift_scale if self.drift_scale > 0.0 else 0.0

    @property
    def q_shown(self) -> Pair:
        """q with each angle wrapped into [-pi, pi) (what the sliders can show)."""
        return (wrap_angle(self.q[0]), wrap_angle(self.q[1]))


def _pair_at(row: np.ndarray, a: str, b: str) -> Pair:
    return (float(row[_C[a]]), float(row[_C[b]]))


# --------------------------------------------------------------------------- player


@dataclass
class _PlotCache:
    key: tuple[int, int, int] = (-1, -1, -1)
    rows: np.ndarray = field(default_factory=lambda: np.empty((0, len(COLUMNS))))


class SimPlayer:
    """One browser's motion: the sample table, the playhead and the bookkeeping.

    Not thread-safe by itself: the caller serialises calls (the session lock). Only
    ``ChunkRequest.compute`` may run concurrently.

    - ``origin``: (q0, qd0) the simulation modes start from; the reference modes start
      on the reference at t = 0.
    - ``restart()``: back to t = 0 with the current settings.
    - ``change(settings)``: new settings; at t = 0 (or when entering the trajectory
      mode, whose motion would jump) the run starts again at t = 0, otherwise the
      motion continues from the current instant under the new law ("continued").
    """

    def __init__(
        self, params: ArmParams, settings: SimSettings, q0: Sequence[float], qd0: Sequence[float]
    ) -> None:
        if not isinstance(params, ArmParams):
            raise TypeError(f"params must be an ArmParams (got {type(params).__name__})")
        if not isinstance(settings, SimSettings):
            raise TypeError(f"settings must be SimSettings (got {type(settings).__name__})")
        self.params = params
        self.origin: tuple[Pair, Pair] = (_pair("q0", q0), _pair("qd0", qd0))
        self.settings = settings
        self.plan = Plan.of(params, settings)
        self.generation = 0
        self._rows = np.empty((0, len(COLUMNS)))
        self._base = 0  # global index of self._rows[0]
        self._index = 0
        self._clock = 0.0
        self._energy0 = 0.0
        self._plot = _PlotCache()
        self.halted: str | None = None
        """Why playback stopped by itself (too fast, or MAX_TIME_S), else None."""
        self.restart()

    # ------------------------------------------------------------------ reading

    @property
    def dt(self) -> float:
        """The integration step (s)."""
        return self.settings.dt

    @property
    def index(self) -> int:
        """The playhead: the sample shown now (t = index dt)."""
        return self._index

    @property
    def time(self) -> float:
        """The time of the sample shown now (s)."""
        return self._index * self.dt

    @property
    def end_index(self) -> int:
        """The last sample computed so far."""
        return self._base + len(self._rows) - 1

    @property
    def max_index(self) -> int:
        """The sample at MAX_TIME_S."""
        return round(MAX_TIME_S / self.dt)

    def start_state(self) -> tuple[Pair, Pair]:
        """(q, qd) at t = 0: the origin, or the reference's start in the reference modes."""
        if self.plan.reference is not None:
            q, qd, _qdd = self.plan.reference.at_scalar(0.0)
            return (float(q[0]), float(q[1])), (float(qd[0]), float(qd[1]))
        return self.origin

    def sample(self, index: int | None = None) -> Sample:
        """The sample at ``index`` (default: the playhead); it must be computed already."""
        i = self._index if index is None else int(index)
        if not self._base <= i <= self.end_index:
            raise IndexError(f"sample {i} is not computed (have {self._base}..{self.end_index})")
        return self._sample_of(i, self._rows[i - self._base])

    def recorded(self, t: float) -> Sample:
        """The recorded sample nearest to ``t`` (s) between t = 0 and the playhead (the
        scrub slider); ``t`` outside that range is clamped."""
        rows = self.history()
        times = rows[:, _C["t"]]
        k = int(np.clip(np.searchsorted(times, float(t)), 0, len(times) - 1))
        if k > 0 and abs(times[k - 1] - t) <= abs(times[k] - t):
            k -= 1
        return self._sample_of(round(float(times[k]) / self.dt), rows[k])

    def _sample_of(self, i: int, row: np.ndarray) -> Sample:
        has_ref = self.plan.reference is not None
        q_ref = _pair_at(row, "qr1", "qr2") if has_ref else None
        q = _pair_at(row, "q1", "q2")
        return Sample(
            index=i,
            t=float(row[_C["t"]]),
            q=q,
            qd=_pair_at(row, "qd1", "qd2"),
            qdd=_pair_at(row, "qdd1", "qdd2"),
            tau=_pair_at(row, "tau1", "tau2"),
            terms={name: _pair_at(row, f"{name}1", f"{name}2") for name in TERM_NAMES},
            kinetic=float(row[_C["T"]]),
            potential=float(row[_C["V"]]),
            work=float(row[_C["W"]]),
            energy0=self._energy0,
            drift_scale=max(abs(self._energy0), float(row[_C["Tmax"]])),
            q_ref=q_ref,
            error=(q_ref[0] - q[0], q_ref[1] - q[1]) if q_ref is not None else None,
            error_max=float(row[_C["emax"]]) if has_ref else None,
        )

    def column(self, name: str) -> np.ndarray:
        """A read-only view of one column of the computed samples (from ``base``)."""
        view = self._rows[:, _C[name]]
        view.flags.writeable = False
        return view

    @property
    def base(self) -> int:
        """Global index of the oldest sample kept."""
        return self._base

    # ------------------------------------------------------------------ moving

    def restart(self) -> None:
        """Back to t = 0 with the current settings: compute the first chunk, playhead at 0."""
        self.generation += 1
        q, qd = self.start_state()
        rows = self.plan.rows(0, q, qd, self._chunk_steps())
        self._rows = rows
        self._base = 0
        self._index = 0
        self._clock = 0.0
        self._energy0 = float(rows[0, _C["T"]] + rows[0, _C["V"]])
        self._plot = _PlotCache()
        self.halted = None
        self._record: list[np.ndarray] = [rows[:1].copy()]
        self._recorded = 0  # the last index recorded

    def change(self, settings: SimSettings) -> str:
        """Take new settings; returns "restarted" (t = 0) or "continued" (from now)."""
        if not isinstance(settings, SimSettings):
            raise TypeError(f"settings must be SimSettings (got {type(settings).__name__})")
        old = self.settings
        self.settings = settings
        self.plan = Plan.of(self.params, settings)
        jump = settings.mode == "trajectory" and (
            old.mode != "trajectory" or reference_of(old) != reference_of(settings)
        )
        if self._index == 0 or settings.dt != old.dt or jump:
            self.restart()
            return "restarted"
        self._branch()
        return "continued"

    def _branch(self) -> None:
        """Forget the samples after the playhead and compute on from it with the new plan."""
        self.generation += 1
        self.halted = None
        keep = self._index - self._base + 1
        self._rows = self._rows[:keep]
        self._plot = _PlotCache()
        request = self.request(force=True)
        assert request is not None
        self.accept(request, request.compute())

    def _chunk_steps(self) -> int:
        return max(3, round(CHUNK_S / self.dt))

    def advance(self, seconds: float) -> int:
        """Move the playhead forward by ``seconds`` of simulated time (fractions carry over).

        Computes missing samples on the spot; stops at MAX_TIME_S. Returns the number of
        samples moved.
        """
        seconds = float(seconds)
        if not math.isfinite(seconds) or seconds < 0.0:
            raise ValueError(f"seconds must be a finite number >= 0 (got {seconds!r})")
        self._clock += seconds
        target = min(self.max_index, math.floor(self._clock / self.dt + 1e-9))
        return self._move_to(target)

    def step(self, steps: int = 1) -> int:
        """Move the playhead forward by ``steps`` samples (each dt); returns the count moved."""
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 0:
            raise ValueError(f"steps must be a whole number >= 0 (got {steps!r})")
        moved = self._move_to(min(self.max_index, self._index + steps))
        self._clock = self._index * self.dt
        return moved

    def _move_to(self, target: int) -> int:
        before = self._index
        if self.halted is not None:
            return 0
        while self.end_index < target:
            request = self.request(force=True)
            assert request is not None
            self.accept(request, request.compute())
        target = max(self._index, target)
        # stop at the first sample that turns faster than QD_LIMIT
        lo, hi = self._index - self._base, target - self._base
        rates = np.abs(self._rows[lo : hi + 1, _C["qd1"] : _C["qd2"] + 1]).max(axis=1)
        fast = np.flatnonzero(rates > QD_LIMIT)
        if len(fast):
            target = self._base + lo + int(fast[0])
            self.halted = (
                f"stopped at t = {target * self.dt:.3f} s: a joint turns faster than "
                f"{QD_LIMIT:g} rad/s"
            )
        elif target >= self.max_index:
            self.halted = f"stopped at t = {MAX_TIME_S:g} s, the end of a run"
        self._index = target
        self._keep_record(target)
        self._trim()
        return self._index - before

    # ------------------------------------------------------------------ chunks

    def wanted_end(self) -> int:
        """The sample the player wants computed: the end of this page, and LOOKAHEAD_S ahead."""
        page_end = round(self.page()[1] / self.dt)
        ahead = self._index + round(LOOKAHEAD_S / self.dt)
        return min(self.max_index + 1, max(page_end, ahead))

    def request(self, *, force: bool = False) -> ChunkRequest | None:
        """The next chunk to compute, or None when enough is computed (unless ``force``)."""
        if not force and self.end_index >= self.wanted_end():
            return None
        row = self._rows[-1]
        return ChunkRequest(
            generation=self.generation,
            plan=self.plan,
            i0=self.end_index,
            q=_pair_at(row, "q1", "q2"),
            qd=_pair_at(row, "qd1", "qd2"),
            steps=self._chunk_steps(),
            work=float(row[_C["W"]]),
            t_max=float(row[_C["Tmax"]]),
            e_max=float(row[_C["emax"]]) if self.plan.reference is not None else 0.0,
        )

    def accept(self, request: ChunkRequest, rows: np.ndarray) -> bool:
        """Append a computed chunk; False (and nothing changes) if it is out of date."""
        if request.generation != self.generation or request.i0 != self.end_index:
            return False
        # The chunk's first row is the current last row, recomputed under the chunk's plan.
        self._rows = np.concatenate([self._rows[:-1], rows])
        return True

    # ------------------------------------------------------------------ the record

    @property
    def record_stride(self) -> int:
        """Samples between two recorded ones (RECORD_S / dt, at least 1)."""
        return max(1, round(RECORD_S / self.dt))

    def _keep_record(self, target: int) -> None:
        """Record the samples on the grid of ``record_stride`` that the playhead passed."""
        stride = self.record_stride
        first = (self._recorded // stride + 1) * stride
        if first <= target:
            picks = np.arange(first, target + 1, stride)
            self._record.append(self._rows[picks - self._base].copy())
            self._recorded = int(picks[-1])

    def history(self) -> np.ndarray:
        """The recorded samples from t = 0 to the playhead (rows of COLUMNS, SI), one
        every ``record_stride`` samples and the playhead's last; read-only."""
        parts = list(self._record)
        if self._index > self._recorded:  # the playhead between two recorded samples
            parts.append(self._rows[self._index - self._base][None, :])
        rows = np.concatenate(parts)
        rows.flags.writeable = False
        return rows

    def csv(self) -> str:
        """The record as CSV text: q, qd, qdd and the five terms of tau per joint over t,
        with units in the header (``CSV_COLUMNS``), one row per recorded sample."""
        rows = self.history()
        lines = [",".join(header for _name, header in CSV_COLUMNS)]
        columns = [_C[name] for name, _header in CSV_COLUMNS]
        for row in rows[:, columns]:
            lines.append(",".join(repr(float(v)) for v in row))
        return "\n".join(lines) + "\n"

    def _trim(self) -> None:
        """Drop samples before the current page (the plots show only this page)."""
        first = round(self.page()[0] / self.dt)
        drop = first - self._base
        if drop > 0:
            self._rows = self._rows[drop:]
            self._base = first

    # ------------------------------------------------------------------ plots

    def page(self) -> tuple[float, float]:
        """The time range (s) of the plot page that holds the playhead."""
        k = math.floor(self.time / PAGE_S + 1e-9)
        return (k * PAGE_S, (k + 1) * PAGE_S)

    def _page_rows(self) -> np.ndarray:
        """The samples of this page that are computed, thinned to about PLOT_POINTS."""
        start, end = self.page()
        i_start = round(start / self.dt)
        i_end = min(self.end_index, round(end / self.dt))
        key = (i_start, i_end, self.generation)
        if self._plot.key != key:
            stride = max(1, math.ceil(round(PAGE_S / self.dt) / PLOT_POINTS))
            first = i_start - self._base
            last = i_end - self._base
            picks = np.arange(first, last + 1, stride)
            if picks[-1] != last:
                picks = np.append(picks, last)
            self._plot = _PlotCache(key, self._rows[picks])
        return self._plot.rows

    def plot_torques(self, joint: int, *, marker: bool = True) -> tuple[np.ndarray, ...]:
        """(t, five terms in TERM_NAMES order, total, marker) of joint 1 or 2 for this page.

        The playhead's sample appears twice so that the marker series (NaN elsewhere)
        draws a vertical line there from the smallest to the largest value shown.
        With ``marker=False`` (while playing) the page is given as computed and the
        marker series is all NaN.
        """
        if joint not in (1, 2):
            raise ValueError(f"joint must be 1 or 2 (got {joint!r})")
        names = [f"{name}{joint}" for name in TERM_NAMES] + [f"tau{joint}"]
        return self._with_marker(names, scale=1.0, marker=marker)

    def plot_energy(self, *, marker: bool = True) -> tuple[np.ndarray, ...]:
        """(t, T, V, E = T + V, W, marker) in J for this page (see ``plot_torques``)."""
        return self._with_marker(list(ENERGY_SERIES), scale=1.0, marker=marker)

    def plot_error(self, *, marker: bool = True) -> tuple[np.ndarray, ...]:
        """(t, e1, e2, marker) with e = q_r - q in degrees, for this page."""
        if self.plan.reference is None:
            raise ValueError("there is no reference in this mode")
        return self._with_marker(["e1", "e2"], scale=180.0 / math.pi, marker=marker)

    def plot_phase(self, *, marker: bool = True) -> tuple[np.ndarray, ...]:
        """The phase plane of this page as computed (like ``plot_torques``): (θ in
        degrees, θ̇1, θ̇2, now) for a uPlot chart of dots (see ``phase_series``), with the
        playhead's two states as the "now" dots (``marker=False``, while playing: none).
        """
        rows = self._page_rows()
        now = self._rows[self._index - self._base] if marker else None
        return phase_series(rows, now)

    def plot_recorded_phase(self, sample: Sample) -> tuple[np.ndarray, ...]:
        """Like ``plot_phase`` for the page holding a recorded ``sample`` (the scrub
        slider): the record of that page, the "now" dots at the sample."""
        k = math.floor(sample.t / PAGE_S + 1e-9)
        rows = self.history()
        times = rows[:, _C["t"]]
        page = rows[(times >= k * PAGE_S - 1e-12) & (times <= (k + 1) * PAGE_S + 1e-12)]
        stride = max(1, math.ceil(len(page) / PLOT_POINTS))
        return phase_series(page[::stride], rows[np.argmin(np.abs(times - sample.t))])

    def plot_recorded(self, joint: int, sample: Sample) -> tuple[np.ndarray, ...]:
        """Like ``plot_torques`` for the page holding a recorded ``sample`` (the scrub
        slider): the record of that page, up to the playhead, with the line at it."""
        if joint not in (1, 2):
            raise ValueError(f"joint must be 1 or 2 (got {joint!r})")
        return self._recorded_series(
            [f"{name}{joint}" for name in TERM_NAMES] + [f"tau{joint}"], sample
        )

    def plot_recorded_energy(self, sample: Sample) -> tuple[np.ndarray, ...]:
        """Like ``plot_energy`` for the page holding a recorded ``sample``."""
        return self._recorded_series(list(ENERGY_SERIES), sample)

    def _recorded_series(self, names: list[str], sample: Sample) -> tuple[np.ndarray, ...]:
        k = math.floor(sample.t / PAGE_S + 1e-9)
        rows = self.history()
        times = rows[:, _C["t"]]
        page = rows[(times >= k * PAGE_S - 1e-12) & (times <= (k + 1) * PAGE_S + 1e-12)]
        stride = max(1, math.ceil(len(page) / PLOT_POINTS))
        picks = page[::stride]
        now = rows[np.argmin(np.abs(times - sample.t))][None, :]
        return self._marked(picks, now, sample.t, names, 1.0)

    def recorded_page(self, sample: Sample) -> tuple[float, float]:
        """The plot page that holds a recorded ``sample``."""
        k = math.floor(sample.t / PAGE_S + 1e-9)
        return (k * PAGE_S, (k + 1) * PAGE_S)

    def page_end_computed(self) -> int:
        """The last computed sample of this page (what a plot of the page can show)."""
        return min(self.end_index, round(self.page()[1] / self.dt))

    def _series(self, rows: np.ndarray, name: str) -> np.ndarray:
        if name == "E":
            return rows[:, _C["T"]] + rows[:, _C["V"]]
        if name in ("e1", "e2"):
            j = name[1]
            return rows[:, _C[f"qr{j}"]] - rows[:, _C[f"q{j}"]]
        return rows[:, _C[name]]

    def _with_marker(
        self, names: list[str], scale: float, *, marker: bool = True
    ) -> tuple[np.ndarray, ...]:
        rows = self._page_rows()
        if not marker:
            values = [scale * self._series(rows, name) for name in names]
            return (rows[:, _C["t"]], *values, np.full(len(rows), np.nan))
        now = self._rows[self._index - self._base][None, :]
        return self._marked(rows, now, self.time, names, scale)

    def _marked(
        self, rows: np.ndarray, now: np.ndarray, time: float, names: list[str], scale: float
    ) -> tuple[np.ndarray, ...]:
        """``rows`` with the row ``now`` put in twice at ``time``, and the marker series."""
        t = rows[:, _C["t"]]
        at = int(np.searchsorted(t, time, side="left"))
        merged = np.concatenate([rows[:at], now, now, rows[at:]])
        values = [scale * self._series(merged, name) for name in names]
        shown = np.concatenate(values)
        shown = shown[np.isfinite(shown)]
        lo, hi = (float(shown.min()), float(shown.max())) if len(shown) else (0.0, 0.0)
        if hi - lo < 1e-9:
            lo, hi = lo - 1.0, hi + 1.0
        line = np.full(len(merged), np.nan)
        line[at], line[at + 1] = lo, hi
        return (merged[:, _C["t"]], *values, line)
