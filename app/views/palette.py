"""The one palette of the app: every term colour, in every view, comes from here.

The five torque terms and the total use the Okabe-Ito set (colour-blind safe; every
pair stays apart under protan, deutan and tritan vision):

    inertial #0072B2 · coupling #CC79A7 · centripetal #E69F00 · Coriolis #D55E00
    gravity #009E73 · total #000000

The ledger's swatches and bars, the formula underlines, the preset buttons, the
interpretation arrows, the τ(t) plots and the lessons all read ``TERM_COLOURS`` (or
``term_rgb``). Nothing here imports viser, so ``app.state`` can re-export it.

Text on a term colour uses ``TERM_TEXT``: black on the light colours, white on the
dark ones, whichever has the higher contrast ratio (WCAG 2).
"""

from __future__ import annotations

__all__ = [
    "FBD_COLOURS",
    "GEOMETRY_COLOUR",
    "GHOST_COLOUR",
    "TERM_COLOURS",
    "TERM_TEXT",
    "TRACKING_COLOURS",
    "VELOCITY_COLOUR",
    "contrast_ratio",
    "hex_rgb",
    "term_rgb",
]

TERM_COLOURS: dict[str, str] = {
    "inertial": "#0072B2",
    "coupling": "#CC79A7",
    "centripetal": "#E69F00",
    "coriolis": "#D55E00",
    "gravity": "#009E73",
    "total": "#000000",
}
"""Okabe-Ito colours, one per term key (and black for the total)."""


def hex_rgb(colour: str) -> tuple[int, int, int]:
    """``"#D55E00"`` -> ``(213, 94, 0)``."""
    h = colour.lstrip("#")
    if len(h) != 6:
        raise ValueError(f"colour must look like #RRGGBB (got {colour!r})")
    return (int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16))


def term_rgb(term: str) -> tuple[int, int, int]:
    """The term's colour as an (r, g, b) tuple of 0-255 integers."""
    return hex_rgb(TERM_COLOURS[term])


def _luminance(rgb: tuple[int, int, int]) -> float:
    def channel(c: int) -> float:
        s = c / 255.0
        return s / 12.92 if s <= 0.04045 else ((s + 0.055) / 1.055) ** 2.4

    r, g, b = (channel(c) for c in rgb)
    return 0.2126 * r + 0.7152 * g + 0.0722 * b


def contrast_ratio(a: str, b: str) -> float:
    """WCAG 2 contrast ratio of two #RRGGBB colours (1 to 21)."""
    la, lb = sorted((_luminance(hex_rgb(a)), _luminance(hex_rgb(b))), reverse=True)
    return (la + 0.05) / (lb + 0.05)


def _text_on(colour: str) -> str:
    black, white = contrast_ratio("#000000", colour), contrast_ratio("#FFFFFF", colour)
    return "#000000" if black >= white else "#FFFFFF"


TERM_TEXT: dict[str, str] = {term: _text_on(colour) for term, colour in TERM_COLOURS.items()}
"""Text colour on each term colour (the higher-contrast one of black and white)."""

# Colours that are not terms. None of them is one of the term colours above.
FBD_COLOURS: dict[str, str] = {
    "f_in": "#3A8FD0",  # from the link before (or the base)
    "n_in": "#3A8FD0",
    "f_out": "#7B3294",  # from the link after
    "n_out": "#7B3294",
    "weight": TERM_COLOURS["gravity"],  # the weight is the gravity term's force
    "inertial_force": "#5A5A5A",  # D'Alembert terms: not real forces, drawn grey
    "inertial_torque": "#5A5A5A",
}
"""Free-body arrows: the gravity term's colour for the weight, blues/greys otherwise."""

GEOMETRY_COLOUR = "#8C8C8C"
"""Position vectors of the interpretation presets."""
VELOCITY_COLOUR = "#56B4E9"
"""Velocity vectors of the interpretation presets (Okabe-Ito sky blue, no term's)."""
GHOST_COLOUR = "#9669D7"
"""The ghost arm of the simulation's reference q_r(t) (violet: no term uses it)."""
TRACKING_COLOURS: tuple[str, str] = ("#332288", "#888888")
"""The tracking-error plot's e1 and e2 lines."""
