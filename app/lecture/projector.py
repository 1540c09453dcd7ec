"""Projector mode: large type, thick lines, high contrast, for one browser.

The presenter's "Projector mode" (the projected screen) and every browser's "Large
text (projector mode)" checkbox (a student on a small screen, installed by
``install``) switch the same thing, for that browser only; others keep the ordinary
look. The GUI gets a style sheet (a bigger root font size, every panel text at
least 18 px, the tab rows on one line, black text, stronger sliders) and wider
panels; in the 3D scene every label is drawn at least 16 px high (viser draws a
label 12 px × font_screen_scale) and every line and arrow thicker. The originals are
remembered and put back when the mode is switched off. Nodes that views create
later are styled on the next ``refresh``.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable
from typing import Any

__all__ = [
    "LARGE_TEXT_LABEL",
    "MIN_LABEL_PX",
    "MIN_PANEL_TEXT_PX",
    "PROJECTOR_CSS",
    "Projector",
    "install",
    "projector_of",
]

CONTROL_WIDTH_PX = 440  # the control panel (viser's "medium" preset is 320 px)
ORDINARY_CONTROL_WIDTH_PX = 320
READOUT_ZOOM = 1.25  # the readout panel is this much wider
LABEL_SCALE = 1.7
LINE_SCALE = 2.4
ARROW_SHAFT_SCALE = 2.2
ARROW_HEAD_SCALE = 1.6

LABEL_PX_PER_SCALE = 12.0  # viser 1.1.1: a screen-space label's em is 12 px × font_screen_scale
MIN_LABEL_PX = 16.0
MIN_PANEL_TEXT_PX = 18

_TEXT = ":not(sub,sup,math,math *,svg,svg *)"
PROJECTOR_CSS = f"""<style data-rdl="projector">
html{{font-size:21px !important}}
body,.mantine-Text-root,.mantine-InputWrapper-label,label{{color:#000 !important}}
.mantine-Paper-root{{background:#fff !important}}
.rdl,.rdl-sim,.rdl-lec,.rdl-poll,.rdl-lesson,.rdl-ex{{font-size:20px !important;
 color:#000 !important}}
.mantine-Paper-root *{_TEXT}{{font-size:max({MIN_PANEL_TEXT_PX}px,1em) !important}}
.mantine-Tabs-list{{flex-wrap:nowrap !important;overflow-x:auto;overflow-y:hidden}}
.mantine-Tabs-tab{{flex:none;padding-left:0.5em !important;padding-right:0.5em !important}}
.mantine-Slider-track::before{{background:#555 !important}}
.mantine-Slider-bar{{background:#000 !important}}
.mantine-Slider-thumb{{border-width:3px !important;border-color:#000 !important}}
.mantine-Button-root{{font-weight:700 !important;height:auto !important;min-height:2em}}
.mantine-Button-label{{white-space:normal}}
table td,table th{{color:#000 !important}}
.rdl-hist .rdl-bar{{height:20px !important}}
.rdl-sub,.rdl-head span{{color:#000 !important}}
.rdl-track{{background:#d0d0d8 !important}}
</style>"""


class Projector:
    """Switches one client's GUI and scene between the ordinary and the projector look.

    ``boxes`` are the checkboxes that switch it; each follows the mode.
    """

    def __init__(self, session: Any) -> None:
        self._session = session
        self.on = False
        self._css: Any = None
        self._saved: dict[int, tuple[Any, dict[str, Any]]] = {}
        self.boxes: list[Any] = []
        self.after: list[Callable[[bool], None]] = []

    def set(self, on: bool) -> None:
        """Switch projector mode on or off."""
        session = self._session
        with session.lock, session.batch():
            if on == self.on:
                return
            self.on = on
            gui = session.gui
            readouts = getattr(session, "readouts", None)
            if on:
                self._css = gui.add_html(PROJECTOR_CSS, order=-2000.0)
                gui.main_panel.set_width(CONTROL_WIDTH_PX)
                if readouts is not None:
                    readouts.set_width(round(_readout_width() * READOUT_ZOOM))
                self.refresh()
            else:
                if self._css is not None:
                    self._css.remove()
                    self._css = None
                gui.main_panel.set_width(ORDINARY_CONTROL_WIDTH_PX)
                if readouts is not None:
                    readouts.set_width(_readout_width())
                self._restore()
            for box in self.boxes:
                if bool(box.value) != on:
                    box.value = on
            # Lay the free-body labels out again for their new size.
            session.redraw()
        for hook in list(self.after):
            hook(on)

    def refresh(self) -> None:
        """Style scene nodes created since the mode was switched on (cheap when none)."""
        if not self.on:
            return
        handles = getattr(self._session.scene, "_handle_from_node_name", {})
        for handle in list(handles.values()):
            if id(handle) in self._saved:
                continue
            saved: dict[str, Any] = {}
            for prop, factor in (
                ("font_screen_scale", LABEL_SCALE),  # and at least MIN_LABEL_PX, below
                ("thickness", LINE_SCALE),
                ("shaft_radius", ARROW_SHAFT_SCALE),
                ("head_radius", ARROW_HEAD_SCALE),
            ):
                value = _prop(handle, prop)
                if isinstance(value, (int, float)):
                    saved[prop] = value
                    new = float(value) * factor
                    if prop == "font_screen_scale":
                        new = max(new, MIN_LABEL_PX / LABEL_PX_PER_SCALE)
                    setattr(handle, prop, new)
            self._saved[id(handle)] = (handle, saved)

    def _restore(self) -> None:
        for handle, saved in self._saved.values():
            if getattr(getattr(handle, "_impl", None), "removed", False):
                continue
            for prop, value in saved.items():
                setattr(handle, prop, value)
        self._saved.clear()


def _prop(handle: Any, name: str) -> Any:
    props = getattr(getattr(handle, "_impl", None), "props", None)
    if props is None or not hasattr(props, name):
        return None
    return getattr(props, name)


def _readout_width() -> int:
    from app.session import READOUT_WIDTH

    return int(READOUT_WIDTH)


_PROJECTORS: weakref.WeakKeyDictionary[Any, Projector] = weakref.WeakKeyDictionary()

LARGE_TEXT_LABEL = "Large text (projector mode)"


def projector_of(session: Any) -> Projector:
    """The one Projector of ``session`` (created on first use)."""
    projector = _PROJECTORS.get(session)
    if projector is None:
        projector = Projector(session)
        _PROJECTORS[session] = projector
        session.on_close(lambda: _PROJECTORS.pop(session, None))
    return projector


def attach(session: Any) -> Any:
    """Give one browser the "Large text (projector mode)" checkbox, at the end of its
    control panel; returns the checkbox."""
    projector = projector_of(session)
    with session.lock, session.batch():
        box = session.gui.add_checkbox(
            LARGE_TEXT_LABEL,
            projector.on,
            hint="Large type and thick lines in this browser only (a projector, a small screen)",
        )
    projector.boxes.append(box)

    def on_update(_event: Any) -> None:
        if not session.closed:
            projector.set(bool(box.value))

    box.on_update(on_update)
    return box


def install(app: Any) -> None:
    """Feature entry point (``app.lecture.projector:install``): every browser, students
    included, can switch projector mode for itself."""
    app.on_session(attach)
