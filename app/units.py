"""Units in one place: the plain forms the physics core writes and the screen's forms.

The core (app.physics) writes units as plain text in its results and messages:
``"kg m^2"``, ``"N m"``, ``"m/s^2"`` (and a few with Unicode powers, ``"kg m²"``).
Everything a student reads goes through ``on_screen``: kg·m², N·m, m/s², one style.
"""

from __future__ import annotations

import re

__all__ = ["ON_SCREEN", "on_screen"]

ON_SCREEN: tuple[tuple[str, str], ...] = (
    (r"\bkg m(?:\^2|²)", "kg·m²"),
    (r"\bN m\b", "N·m"),
    (r"\^2\b", "²"),
    (r"\^3\b", "³"),
)
"""(pattern, replacement) in the order applied: the products first, then the powers."""

_RULES = tuple((re.compile(pattern), shown) for pattern, shown in ON_SCREEN)


def on_screen(text: str) -> str:
    """``text`` with every unit in the screen's style, e.g. "I1 must be >= 0 kg·m²"."""
    for pattern, shown in _RULES:
        text = pattern.sub(shown, text)
    return text
