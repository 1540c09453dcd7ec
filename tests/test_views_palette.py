"""One palette: every term has the exact Okabe-Ito colour of CONVENTIONS.md wherever
the server draws it (the ledger, the formulas, the preset buttons, the interpretation
arrows and arcs, the weight arrows, the τ(t) plots). The expected colours are written
out here from CONVENTIONS.md, not taken from the code under test.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
import viser

from app import state as app_state
from app.features.fbd import PRESET_BUTTONS, PRESET_TERMS, FbdView, preset_state, with_mode
from app.features.simulate.plots import _torque_series
from app.physics.interpretation import PRESETS
from app.state import ArmState, recompute
from app.views import palette
from app.views.panels import render_formula, render_torques
from app.viser_compat.colour import shown_by_line

CONVENTIONS = {
    "inertial": "#0072B2",
    "coupling": "#CC79A7",
    "centripetal": "#E69F00",
    "coriolis": "#D55E00",
    "gravity": "#009E73",
    "total": "#000000",
}


def _rgb(hex_colour: str) -> tuple[int, int, int]:
    h = hex_colour.lstrip("#")
    return (int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16))


def test_the_palette_is_the_okabe_ito_set_and_the_state_uses_it() -> None:
    assert palette.TERM_COLOURS == CONVENTIONS
    assert app_state.TERM_COLOURS is palette.TERM_COLOURS
    for term, colour in CONVENTIONS.items():
        assert palette.term_rgb(term) == _rgb(colour)
    # No colour of another kind of thing is a term's colour.
    others = [*palette.FBD_COLOURS.values(), palette.GEOMETRY_COLOUR, palette.VELOCITY_COLOUR]
    others += [palette.GHOST_COLOUR, *palette.TRACKING_COLOURS]
    assert palette.FBD_COLOURS["weight"] == CONVENTIONS["gravity"]
    for colour in others:
        if colour != CONVENTIONS["gravity"]:
            assert colour.upper() not in {c.upper() for c in CONVENTIONS.values()}, colour


def test_text_on_a_term_colour_has_the_better_contrast() -> None:
    for term, colour in CONVENTIONS.items():
        text = palette.TERM_TEXT[term]
        other = "#FFFFFF" if text == "#000000" else "#000000"
        assert palette.contrast_ratio(text, colour) >= palette.contrast_ratio(other, colour)
        assert palette.contrast_ratio(text, colour) >= 4.5  # WCAG AA for the button text
    assert palette.contrast_ratio("#000000", "#FFFFFF") == pytest.approx(21.0)


def test_preset_buttons_wear_the_exact_colour_of_their_term() -> None:
    assert set(PRESET_BUTTONS) == set(PRESETS)
    for preset, (_text, colour) in PRESET_BUTTONS.items():
        assert colour == CONVENTIONS[PRESET_TERMS[preset]]
    assert PRESET_TERMS["coriolis_j1"] == "coriolis"


def test_ledger_and_formulas_use_the_term_colours() -> None:
    state = ArmState.default()
    html = render_torques(state, recompute(state))
    for term in ("inertial", "coupling", "centripetal", "coriolis", "gravity"):
        # rows, swatches, bars and the sum line's chips all read --c
        assert html.count(f"--c:{CONVENTIONS[term]}") >= 3, term
    assert "--c:#000000" in html  # the totals
    formula = render_formula(1, frozenset())
    found = re.findall(r"--c:(#[0-9A-F]{6})", formula)
    assert found == [
        CONVENTIONS[t] for t in ("inertial", "coupling", "centripetal", "coriolis", "gravity")
    ]


def test_plots_use_the_term_colours() -> None:
    series = _torque_series(1, frozenset())
    strokes = {s["label"]: s["stroke"] for s in series if "stroke" in s}
    assert strokes["inertial"] == CONVENTIONS["inertial"]
    assert strokes["coupling"] == CONVENTIONS["coupling"]
    assert strokes["centripetal"] == CONVENTIONS["centripetal"]
    assert strokes["Coriolis"] == CONVENTIONS["coriolis"]
    assert strokes["gravity"] == CONVENTIONS["gravity"]
    assert strokes["τ1"] == CONVENTIONS["total"]


@pytest.fixture(scope="module")
def drawing(server: viser.ViserServer) -> FbdView:
    return FbdView(server.scene, reach=1.4)


def _colour_of(node: object) -> tuple[int, int, int]:
    """The one colour the canvas shows for ``node`` (before an arrow's lighting).

    Line and arrow nodes' colours are sent compensated for the canvas's tone mapping
    (app.viser_compat.colour, held to the rendered pixels by
    tests/test_browser_colours.py); for those this is what that mapping makes of
    them, snapped to the palette colour it lies within 10 of (34 for amber, whose
    zero blue the canvas cannot show next to its red)."""
    colours = np.asarray(node.colors).reshape(-1, 3)  # type: ignore[attr-defined]
    unique = {tuple(int(c) for c in row) for row in colours}
    assert len(unique) == 1, unique
    sent: tuple[int, int, int] = next(iter(unique))  # type: ignore[assignment]
    if not isinstance(node, viser.LineSegmentsHandle | viser.ArrowsHandle):
        return sent
    shown = shown_by_line(np.array(sent)).astype(int)
    for hex_colour in CONVENTIONS.values():
        if np.abs(shown - np.array(_rgb(hex_colour))).max() <= (
            34 if hex_colour == "#E69F00" else 10
        ):
            return _rgb(hex_colour)
    return (int(shown[0]), int(shown[1]), int(shown[2]))


@pytest.mark.parametrize("preset", PRESETS)
def test_interpretation_vectors_of_a_term_are_drawn_in_its_colour(
    drawing: FbdView, preset: str
) -> None:
    state = preset_state(ArmState.default(), preset)
    drawing.update(state, recompute(state), None)
    it = drawing.interpretation
    assert it is not None
    for v in it.vectors:
        if v.term is None:
            continue
        node = drawing.node(f"/interp/{preset}/{v.key}")
        assert _colour_of(node) == _rgb(CONVENTIONS[v.term]), (preset, v.key)
    if preset == "coriolis_j1":  # the Coriolis force: vermillion, not amber
        assert _colour_of(drawing.node("/interp/coriolis_j1/f_cor")) == (0xD5, 0x5E, 0x00)


def test_weight_arrows_are_drawn_in_the_gravity_colour(drawing: FbdView) -> None:
    state = with_mode(ArmState.default(), "fbd")
    drawing.update(state, recompute(state), None)
    for i in (1, 2):
        assert _colour_of(drawing.node(f"/fbd/link{i}/weight")) == _rgb(CONVENTIONS["gravity"])
