"""``FbdPanel``: the "Free body" readouts tab: the view selector, the exploded toggle,
the preset buttons and the tables."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from app.features.fbd.model import (
    EXPLODED_OPTION,
    FBD_MODE,
    PRESET_BUTTONS,
    PRESET_TERMS,
    VIEW_CHOICES,
    preset_of_mode,
    preset_state,
    with_exploded,
    with_mode,
)
from app.features.fbd.view import FbdView
from app.physics.interpretation import (
    PRESET_TITLES,
    PRESETS,
)
from app.protocols import SessionAPI
from app.state import ArmState, Derived
from app.views.palette import (
    TERM_TEXT,
    hex_rgb,
)
from app.viser_compat import handle_uuid

_HINT_HTML = (
    '<div style="font-size:0.8em;padding:0.2em 0.6em;color:#444">Choose "Free-body'
    ' diagrams" or a preset above to see the vectors and their values here.</div>'
)


def _preset_text_css(buttons: dict[str, Any]) -> str:
    rules = "".join(
        f'[id="{handle_uuid(button)}"]{{color:{TERM_TEXT[PRESET_TERMS[preset]]} !important}}'
        for preset, button in buttons.items()
    )
    return f'<style data-rdl="preset-text">{rules}</style>'


class FbdPanel:
    """The free-body tab: view selector, exploded toggle, preset buttons and the tables.

    Widgets write the state only through ``session.apply``; as a view it keeps them
    in line with the state (a listener never sets what it listens to).
    """

    def __init__(self, session: SessionAPI, drawing: FbdView) -> None:
        self._session = session
        self._drawing = drawing
        self._writing = False
        gui = session.gui
        labels = [label for label, _mode in VIEW_CHOICES]
        self._mode_of = dict(VIEW_CHOICES)
        self._label_of = {mode: label for label, mode in VIEW_CHOICES}
        self.selector = gui.add_dropdown(
            "3D view", labels, initial_value=labels[0], hint="What the 3D scene draws"
        )
        self.selector.on_update(self._on_select)
        self.exploded = gui.add_checkbox(
            "Exploded (links apart)",
            False,
            hint="Draw link 2 apart from link 1 so both sides of joint 2 show",
        )
        self.exploded.on_update(self._on_exploded)
        gui.add_html(
            '<div style="font-size:0.8em;padding:0.3em 0.6em 0 0.6em">'
            "What each term means: one click sets the lecture's special case.</div>"
        )
        self.buttons: dict[str, Any] = {}
        for preset in PRESETS:
            text, colour = PRESET_BUTTONS[preset]
            button = gui.add_button(text, color=hex_rgb(colour), hint=PRESET_TITLES[preset])
            button.on_click(self._preset_callback(preset))
            self.buttons[preset] = button
        # Text on each button in black or white, whichever reads better on its colour.
        gui.add_html(_preset_text_css(self.buttons))
        self.table = gui.add_html(_HINT_HTML)
        self._shown = _HINT_HTML

    def _on_select(self, _event: Any) -> None:
        session = self._session
        with session.lock:
            if self._writing or session.closed:
                return
            mode = self._mode_of.get(str(self.selector.value))
            if mode is None:  # not one of the options (only a raw client can send that)
                self._show_mode(session.state)
                return
            with session.batch():
                session.apply(lambda s: with_mode(s, mode))

    def _show_mode(self, state: ArmState) -> None:
        """Put the selector on the state's mode (left alone for modes it does not list)."""
        label = self._label_of.get(state.view.mode)
        if label is not None and self.selector.value != label:
            writing, self._writing = self._writing, True
            try:
                self.selector.value = label
            finally:
                self._writing = writing

    def _on_exploded(self, _event: Any) -> None:
        session = self._session
        with session.lock:
            if self._writing or session.closed:
                return
            value = bool(self.exploded.value)
            with session.batch():
                session.apply(lambda s: with_exploded(s, value))

    def _preset_callback(self, preset: str) -> Callable[[Any], None]:
        def callback(_event: Any) -> None:
            session = self._session
            with session.lock:
                if session.closed:
                    return
                with session.batch():
                    session.apply(lambda s: preset_state(s, preset))

        return callback

    def update(self, state: ArmState, derived: Derived, previous: ArmState | None) -> None:
        """Widgets follow the state; the table shows the drawing's latest panel."""
        self._writing = True
        try:
            self._show_mode(state)
            exploded = bool(state.view.option(EXPLODED_OPTION, False))
            if bool(self.exploded.value) != exploded:
                self.exploded.value = exploded
        finally:
            self._writing = False
        mode = state.view.mode
        if mode == FBD_MODE:
            content = self._drawing.fbd_html
        elif preset_of_mode(mode) is not None:
            content = self._drawing.interp_html
        else:
            content = _HINT_HTML
        if content != self._shown:
            self.table.content = content
            self._shown = content


@dataclass(frozen=True)
class FbdFeature:
    """What ``attach`` adds to a session: the 3D drawing and the tab's panel."""

    drawing: FbdView
    panel: FbdPanel
