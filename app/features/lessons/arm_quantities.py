"""Named quantities of a lesson step that opens another serial arm (``arm = "planar3"``).

A step whose preset names a shipped arm is shown in the robot room, and its exercise
asks about that arm. The names follow the lecture's eq. (13) for n joints; every value
comes from ``app.physics.term_split`` (and the link geometry) at the step's state, so
lesson files never hold expected numbers:

- ``tau{i}`` and the five groups ``inertial{i}`` ... ``gravity{i}`` (N·m, or N for a
  prismatic joint); ``H{i}{j}``, ``C{i}`` (all velocity products), ``G{i}``;
- ``h{i}{j}{k}``, the symmetric Christoffel coefficient h_ijk (kg·m²), and
  ``c{i}_{j}{k}`` (j <= k), the coefficient of q̇_j q̇_k in τ_i: h_ijj on the
  diagonal, 2 h_ijk off it;
- ``link{i}_m`` (kg), ``link{i}_r1`` (m), the distance of link i's centroid from
  joint 1's axis, and ``link{i}_I1`` (kg·m²), link i's inertia about the line through
  its centroid parallel to that axis. For a revolute joint 1 these give
  H_11 = Σ_i (I1_i + m_i r1_i²): the arm's moment of inertia about its first axis.

Indices are 1-based and one digit (n <= 6).
"""

from __future__ import annotations

import functools
import math
import re
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from app.features.lessons.model import Preset
from app.physics import SerialArm, SplitTerms, term_split
from app.physics.rnea import Kinematics, forward_kinematics

__all__ = [
    "ArmQuantity",
    "arm_quantity",
    "arm_quantity_names",
    "describe_quantity",
    "evaluate_arm_quantities",
    "link_table",
    "planar_links",
    "preset_arm",
    "preset_quantities",
]

_TERMS = ("inertial", "coupling", "centripetal", "coriolis", "gravity")
_TERM_LATEX = {
    "inertial": r"\text{inertial}",
    "coupling": r"\text{coupling}",
    "centripetal": r"\text{centripetal}",
    "coriolis": r"\text{Coriolis}",
    "gravity": r"\text{gravity}",
}
_PATTERN = re.compile(
    r"^(?:(?P<term>tau|inertial|coupling|centripetal|coriolis|gravity)(?P<ti>[1-6])"
    r"|H(?P<hi>[1-6])(?P<hj>[1-6])|C(?P<ci>[1-6])|G(?P<gi>[1-6])"
    r"|h(?P<xi>[1-6])(?P<xj>[1-6])(?P<xk>[1-6])"
    r"|c(?P<pi>[1-6])_(?P<pj>[1-6])(?P<pk>[1-6])"
    r"|link(?P<li>[1-6])_(?P<lf>m|r1|I1))$"
)


class _ArmAt:
    """The core's results for one arm at one state, computed on first use."""

    def __init__(
        self, arm: SerialArm, q: tuple[float, ...], qd: tuple[float, ...], qdd: tuple[float, ...]
    ) -> None:
        self.arm, self.q, self.qd, self.qdd = arm, q, qd, qdd

    @functools.cached_property
    def split(self) -> SplitTerms:
        return term_split(self.arm, np.array(self.q), np.array(self.qd), np.array(self.qdd))

    @functools.cached_property
    def kin(self) -> Kinematics:
        return forward_kinematics(self.arm, np.array(self.q)[None, :])


@dataclass(frozen=True)
class ArmQuantity:
    """One scalar of an arm step: how it is written (LaTeX), its unit and its reader.

    ``source`` says what the robot room would give away: ``terms`` (the ledger and
    the matrices), ``christoffel`` (the velocity products and h_ijk) or ``links``
    (nothing the panels show)."""

    name: str
    latex: str
    unit: str
    read: Callable[[_ArmAt], float]
    source: str


def _torque_unit(arm: SerialArm, i: int) -> str:
    return "N" if arm.joint_types[i - 1] == "prismatic" else "N·m"


def _coefficient(at: _ArmAt, i: int, j: int, k: int) -> float:
    h = at.split.christoffel
    value = float(h[i - 1, j - 1, k - 1])
    return value if j == k else 2.0 * value


def _axis_geometry(at: _ArmAt, i: int) -> tuple[float, float]:
    """(distance of C_i from joint 1's axis, I_i about the parallel line through C_i)."""
    kin = at.kin
    b = kin.b[:, 0, 0]
    p = kin.p[:, 0, 0]
    c = kin.c[:, i - 1, 0]
    d = c - p
    r = d - float(d @ b) * b
    inertia = kin.inertia[:, :, i - 1, 0]
    return float(np.linalg.norm(r)), float(b @ inertia @ b)


def arm_quantity(arm: SerialArm, name: str) -> ArmQuantity | None:
    """The quantity called ``name`` on ``arm``, or None when there is none (a typo, or a
    joint index above ``arm.n``)."""
    if not isinstance(name, str) or len(name) > 16:
        return None
    m = _PATTERN.match(name)
    if m is None:
        return None
    n = arm.n
    indices = [int(v) for v in m.groups() if v is not None and v.isdigit()]
    if any(x > n for x in indices):
        return None
    g = m.groupdict()
    if g["term"]:
        i, term = int(g["ti"]), g["term"]
        unit = _torque_unit(arm, i)
        if term == "tau":
            return ArmQuantity(
                name, rf"\tau_{{{i}}}", unit, lambda at: float(at.split.total[i - 1]), "terms"
            )
        return ArmQuantity(
            name,
            rf"{_TERM_LATEX[term]}_{{{i}}}",
            unit,
            lambda at: float(getattr(at.split, term)[i - 1]),
            "terms" if term not in ("centripetal", "coriolis") else "christoffel",
        )
    if g["hi"]:
        i, j = int(g["hi"]), int(g["hj"])
        return ArmQuantity(
            name, f"H_{{{i}{j}}}", "kg·m²", lambda at: float(at.split.H[i - 1, j - 1]), "terms"
        )
    if g["ci"]:
        i = int(g["ci"])
        return ArmQuantity(
            name,
            f"C_{{{i}}}",
            _torque_unit(arm, i),
            lambda at: float(at.split.C[i - 1]),
            "christoffel",
        )
    if g["gi"]:
        i = int(g["gi"])
        return ArmQuantity(
            name, f"G_{{{i}}}", _torque_unit(arm, i), lambda at: float(at.split.G[i - 1]), "terms"
        )
    if g["xi"]:
        i, j, k = int(g["xi"]), int(g["xj"]), int(g["xk"])
        return ArmQuantity(
            name,
            f"h_{{{i}{j}{k}}}",
            "kg·m²",
            lambda at: float(at.split.christoffel[i - 1, j - 1, k - 1]),
            "christoffel",
        )
    if g["pi"]:
        i, j, k = int(g["pi"]), int(g["pj"]), int(g["pk"])
        if j > k:
            return None
        latex = f"h_{{{i}{j}{j}}}" if j == k else f"2h_{{{i}{j}{k}}}"
        return ArmQuantity(
            name, latex, "kg·m²", lambda at: _coefficient(at, i, j, k), "christoffel"
        )
    i, what = int(g["li"]), g["lf"]
    if what == "m":
        return ArmQuantity(
            name, f"m_{{{i}}}", "kg", lambda at: float(at.arm.links[i - 1].mass), "links"
        )
    if what == "r1":
        return ArmQuantity(name, f"r_{{{i}}}", "m", lambda at: _axis_geometry(at, i)[0], "links")
    return ArmQuantity(
        name, rf"I_{{{i},b_1}}", "kg·m²", lambda at: _axis_geometry(at, i)[1], "links"
    )


def arm_quantity_names(arm: SerialArm) -> tuple[str, ...]:
    """Every name ``arm_quantity`` accepts for ``arm``, in a stable order."""
    n = arm.n
    r = range(1, n + 1)
    names = [f"tau{i}" for i in r]
    names += [f"{t}{i}" for t in _TERMS for i in r]
    names += [f"H{i}{j}" for i in r for j in r] + [f"C{i}" for i in r] + [f"G{i}" for i in r]
    names += [f"h{i}{j}{k}" for i in r for j in r for k in r]
    names += [f"c{i}_{j}{k}" for i in r for j in r for k in r if j <= k]
    names += [f"link{i}_{f}" for i in r for f in ("m", "r1", "I1")]
    return tuple(names)


def evaluate_arm_quantities(
    arm: SerialArm,
    q: tuple[float, ...],
    qd: tuple[float, ...],
    qdd: tuple[float, ...],
    names: tuple[str, ...],
) -> dict[str, float]:
    """Values of the named quantities of ``arm`` at (q, q̇, q̈) in SI units and radians.

    Raises KeyError for a name ``arm`` does not have."""
    at = _ArmAt(arm, tuple(q), tuple(qd), tuple(qdd))
    out: dict[str, float] = {}
    for name in names:
        quantity = arm_quantity(arm, name)
        if quantity is None:
            raise KeyError(name)
        value = quantity.read(at)
        out[name] = value if math.isfinite(value) else math.nan
    return out


def link_table(arm: SerialArm, q: tuple[float, ...]) -> tuple[tuple[float, float, float], ...]:
    """Per link: (m_i, r1_i, I1_i) at pose ``q``: what H_11 is made of (see above)."""
    at = _ArmAt(arm, tuple(q), (0.0,) * arm.n, (0.0,) * arm.n)
    return tuple((float(link.mass), *_axis_geometry(at, i)) for i, link in enumerate(arm.links, 1))


# --------------------------------------------------------------------------- presets


def preset_arm(name: str) -> SerialArm:
    """The shipped robot a step's ``arm`` names (loaded once; ValueError if unknown)."""
    from app.robots import load_robot

    return load_robot(name)


def describe_quantity(arm_name: str | None, name: str) -> tuple[str, str, str]:
    """(LaTeX, unit, source) of quantity ``name``: on the lecture arm when ``arm_name``
    is None, else on that shipped arm. KeyError for a name it does not have."""
    if arm_name is None:
        from app.features.lessons.quantities import QUANTITIES

        q = QUANTITIES[name]
        return q.latex, q.unit, q.source
    found = arm_quantity(preset_arm(arm_name), name)
    if found is None:
        raise KeyError(name)
    return found.latex, found.unit, found.source


def preset_quantities(preset: Preset, names: tuple[str, ...]) -> dict[str, float]:
    """Values of the named quantities at a step's preset, on whichever arm it shows."""
    if preset.arm is None:
        from app.features.lessons.quantities import evaluate_quantities

        return evaluate_quantities(preset, names)
    return evaluate_arm_quantities(preset_arm(preset.arm), preset.q, preset.qd, preset.qdd, names)


def planar_links(arm: SerialArm) -> tuple[tuple[float, float, float, float], ...] | None:
    """(m_i, l_i, lc_i, I_i) per link when ``arm`` is planar in the lecture's sense (every
    axis along z, every joint origin and centroid on the link's x axis), else None."""
    out = []
    for k, link in enumerate(arm.links):
        # origins are homogeneous transforms: the next joint must sit on this link's
        # x axis, unrotated (the last link ends at the arm's tip)
        nxt = arm.links[k + 1].origin[:3, 3] if k + 1 < arm.n else np.asarray(arm.tip)
        turned = k + 1 < arm.n and not np.allclose(arm.links[k + 1].origin[:3, :3], np.eye(3))
        if turned or not (
            link.revolute
            and np.allclose(link.axis, (0.0, 0.0, 1.0))
            and np.allclose(nxt[1:], 0.0)
            and np.allclose(link.com[1:], 0.0)
        ):
            return None
        out.append((float(link.mass), float(nxt[0]), float(link.com[0]), float(link.inertia[2, 2])))
    return tuple(out)
