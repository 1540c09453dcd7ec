"""Motor torque laws for any serial arm: what drives the motion of ``driven_step``.

Each law gives τ(t, q, q̇) for the n joints (N·m, or N for a prismatic joint):

- ``zero``: τ = 0, the free motion.
- ``gravity``: τ = G(q), the motors carry the weights (eq. 13 at rest); an arm at
  rest stays at rest, a moving one coasts.
- ``pd``: τ = K (ω² (q* − q) − 2ζω q̇), plus G(q) when ``pd_gravity``: to a target
  pose q*. K = diag(H(q*)), each joint's own inertia at the target, so that every
  joint, light wrist or heavy shoulder, settles at about the same pace (ω, ζ); fixed
  gains would be far too stiff for a wrist and far too soft for a shoulder. Without G
  the arm settles below the target, where the spring holds the weight.
- ``computed``: τ = H(q) v + C(q, q̇) + G(q) with v = q̈_r + Kd (q̇_r − q̇) + Kp (q_r − q),
  tracking q_r(t) = q_c + A sin(2π f t). The torque is built from the five groups of
  eq. 13 at q̈ = v (``term_split``); a group named in ``drop`` is left out of the
  controller's model, and the tracking error shows what that group does.

``max_step_s`` is the longest integration step that keeps a law's feedback stable
under classical Runge–Kutta: a light distal link with a stiff gain would otherwise
make the integrator, not the arm, blow up.

No viser; every vector is in SI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from app.physics.free_motion import TorqueLaw, dynamics_at
from app.physics.serial import SerialArm
from app.physics.split import term_split

__all__ = ["SERIAL_MODES", "SerialControl"]

STEP_MARGIN = 0.5
"""dt · (rate of the fastest feedback mode) kept below this (RK4 is stable to 2.78)."""

SERIAL_MODES: tuple[str, ...] = ("zero", "gravity", "pd", "computed")
_GROUPS = ("inertial", "coupling", "centripetal", "coriolis", "gravity")


@dataclass(frozen=True)
class SerialControl:
    """A torque law for an n-joint arm; immutable and checked on creation.

    - ``mode``: one of ``SERIAL_MODES``.
    - ``target``: q* of the PD law (rad or m per joint).
    - ``centre``: q_c of the computed-torque reference; ``amplitude_rad`` and
      ``amplitude_m`` its swing for revolute and prismatic joints, ``frequency_hz``.
    - ``pd_omega`` (rad/s), ``pd_zeta`` and ``pd_gravity`` of the PD law; ``ct_kp``
      (1/s²) and ``ct_kd`` (1/s) of the computed torque; ``drop``: groups left out of
      its model.
    """

    mode: str = "zero"
    target: tuple[float, ...] = ()
    centre: tuple[float, ...] = ()
    pd_omega: float = 5.0
    pd_zeta: float = 1.0
    pd_gravity: bool = True
    ct_kp: float = 100.0
    ct_kd: float = 20.0
    drop: frozenset[str] = field(default_factory=frozenset)
    amplitude_rad: float = math.radians(20.0)
    amplitude_m: float = 0.05
    frequency_hz: float = 0.5

    def __post_init__(self) -> None:
        if self.mode not in SERIAL_MODES:
            raise ValueError(f"mode must be one of {SERIAL_MODES} (got {self.mode!r})")
        object.__setattr__(self, "drop", frozenset(self.drop))
        unknown = sorted(self.drop - set(_GROUPS))
        if unknown:
            raise ValueError(f"drop: unknown term {unknown[0]!r} (known: {_GROUPS})")
        for name in ("target", "centre"):
            values = tuple(float(v) for v in getattr(self, name))
            if not all(math.isfinite(v) for v in values):
                raise ValueError(f"{name} must be finite (got {values!r})")
            object.__setattr__(self, name, values)
        for name in ("pd_omega", "pd_zeta", "ct_kp", "ct_kd", "amplitude_rad", "amplitude_m"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be a finite number >= 0 (got {value!r})")
        if not (math.isfinite(self.frequency_hz) and self.frequency_hz >= 0.0):
            raise ValueError(
                f"frequency_hz must be a finite number >= 0 (got {self.frequency_hz!r})"
            )

    def _vector(self, arm: SerialArm, name: str) -> np.ndarray:
        values = getattr(self, name)
        if len(values) != arm.n:
            raise ValueError(f"{name} needs {arm.n} entries, one per joint (got {len(values)})")
        return np.array(values)

    def reference(self, arm: SerialArm, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q_r(t), q̇_r(t), q̈_r(t) of the computed-torque law: q_c + A sin(2π f t)."""
        centre = self._vector(arm, "centre")
        amplitude = np.array(
            [self.amplitude_rad if link.revolute else self.amplitude_m for link in arm.links]
        )
        w = 2.0 * math.pi * self.frequency_hz
        s, c = math.sin(w * t), math.cos(w * t)
        return centre + amplitude * s, amplitude * w * c, -amplitude * w * w * s

    def pd_gains(self, arm: SerialArm) -> tuple[np.ndarray, np.ndarray]:
        """(Kp, Kd) of the PD law, diagonal (n,): ω² K and 2ζω K with K = diag H(q*)."""
        inertia = np.diag(dynamics_at(arm, self._vector(arm, "target"), np.zeros(arm.n)).H)
        w = self.pd_omega
        return w * w * inertia, 2.0 * self.pd_zeta * w * inertia

    def law(self, arm: SerialArm) -> TorqueLaw | None:
        """τ(t, q, q̇) for ``arm`` (None for τ = 0). Raises ValueError naming a vector
        of the wrong length."""
        if self.mode == "zero":
            return None
        if self.mode == "gravity":
            return lambda _t, q, qd: np.array(dynamics_at(arm, q, qd).G)
        if self.mode == "pd":
            target = self._vector(arm, "target")
            kp, kd = self.pd_gains(arm)
            with_g = self.pd_gravity

            def pd(_t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
                tau = kp * (target - q) - kd * qd
                return tau + dynamics_at(arm, q, qd).G if with_g else tau

            return pd
        self._vector(arm, "centre")  # checked once, here
        kept = frozenset(_GROUPS) - self.drop
        ct_kp, ct_kd = self.ct_kp, self.ct_kd
        # C as one vector unless exactly one of its two groups is left out
        split_c = len(kept & {"centripetal", "coriolis"}) == 1

        def computed(t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
            qr, qdr, qddr = self.reference(arm, t)
            v = qddr + ct_kd * (qdr - qd) + ct_kp * (qr - q)
            d = dynamics_at(arm, q, qd)
            inertial = np.diag(d.H) * v
            tau = np.zeros(arm.n)
            if "inertial" in kept:
                tau += inertial
            if "coupling" in kept:
                tau += d.H @ v - inertial
            if "gravity" in kept:
                tau += d.G
            if split_c:
                split = term_split(arm, q, qd, v)
                tau += split.centripetal if "centripetal" in kept else split.coriolis
            elif "centripetal" in kept:  # and so Coriolis too
                tau += d.CG - d.G
            return tau

        return computed

    def max_step_s(self, arm: SerialArm, q: np.ndarray) -> float:
        """The longest stable step (s) at pose ``q``: ``STEP_MARGIN`` over the fastest
        feedback rate, from H⁻¹ times the gains (inf when nothing feeds back)."""
        if self.mode in ("zero", "gravity"):
            return math.inf
        H = dynamics_at(arm, np.asarray(q, dtype=float), np.zeros(arm.n)).H
        if self.mode == "pd":
            # q̈ = H⁻¹ K (ω² e − 2ζω q̇): K's modes under H
            kp, kd = self.pd_gains(arm)
            spread = float(np.max(np.abs(np.linalg.eigvals(np.linalg.solve(H, np.diag(kd))))))
            stiff = float(np.max(np.abs(np.linalg.eigvals(np.linalg.solve(H, np.diag(kp))))))
            rate = spread + math.sqrt(stiff)
        else:
            # the controller's model of H: what the kept inertial and coupling groups give
            diagonal = np.diag(np.diag(H))
            model = np.zeros_like(H)
            if "inertial" not in self.drop:
                model += diagonal
            if "coupling" not in self.drop:
                model += H - diagonal
            gain = np.linalg.solve(H, model)  # q̈ = H⁻¹ Ĥ v + ...
            spread = max(1.0, float(np.max(np.abs(np.linalg.eigvals(gain)))))
            rate = spread * (self.ct_kd + math.sqrt(self.ct_kp))
        return STEP_MARGIN / rate if rate > 0.0 else math.inf
