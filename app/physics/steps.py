"""The Newton-Euler derivation steps for display, without importing sympy.

``derivation_steps()`` returns the same steps as
``app.physics.symbolic.newton_euler_steps()`` (label, caption, LaTeX), read from
the module that ``python -m app.physics.codegen`` writes. Use this in the app;
use ``app.physics.symbolic`` when the sympy expressions themselves are needed.
"""

from __future__ import annotations

from typing import NamedTuple

from app.physics._generated_steps import STEPS

__all__ = ["DerivationStep", "derivation_steps"]


class DerivationStep(NamedTuple):
    """One step: lecture label such as "(5b)" (or ""), a caption, and the equation in LaTeX."""

    label: str
    caption: str
    latex: str


_STEPS = tuple(DerivationStep(*row) for row in STEPS)


def derivation_steps() -> tuple[DerivationStep, ...]:
    """Every step of the derivation of eqs. (11)-(12), in order."""
    return _STEPS
