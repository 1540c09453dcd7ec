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

The side panels' widths follow the window too (``panel_widths``): on a small screen
(1024 px wide) both panels are narrower, so the 3D view between them keeps room
for the arm. viser reports only the canvas, so the window's width is taken as the
canvas plus the panels as last set (``Projector.fit_window``, called by the view
framer whenever the canvas changes size).
"""

from __future__ import annotations

import weakref
from collections.abc import Callable
from typing import Any

from app.protocols import LabAPI, Page
from app.viser_compat import node_props, node_removed, scene_handles

__all__ = [
    "COMPACT_CSS",
    "LARGE_TEXT_LABEL",
    "MIN_LABEL_PX",
    "MIN_PANEL_TEXT_PX",
    "PANEL_WIDTHS",
    "PROJECTOR_CSS",
    "Projector",
    "install",
    "panel_widths",
    "projector_of",
]

CONTROL_WIDTH_PX = 440  # the control panel (viser's "medium" preset is 320 px)
ORDINARY_CONTROL_WIDTH_PX = 320

PANEL_WIDTHS: dict[bool, tuple[tuple[float, int, int], tuple[float, int, int]]] = {
    # projector mode -> ((share of the window, least, most) of the readouts, ... of the controls)
    False: ((0.32, 320, 440), (0.25, 270, ORDINARY_CONTROL_WIDTH_PX)),
    True: ((0.29, 320, 550), (0.23, 340, CONTROL_WIDTH_PX)),
}
"""How wide the readouts (left) and the control panel (right) are: a share of the
window's width, kept within bounds. At 1920 px that is 440 and 320 px (550 and 440
in projector mode, 320 and 340 at 1024 px, where the text is 18 px and not 21), at
1024 px 328 and 270 px: the 3D view keeps about 420 px there
(it had 256). ``COMPACT_CSS`` makes the panels' contents fit those widths."""

COMPACT_CSS = """<style data-rdl="compact">
@media (max-width: 1180px) {
 .rdl{padding-left:8px !important;padding-right:8px !important}
 .rdl-formula math{font-size:1.0em}
 .mantine-Tabs-tab,[role=tablist] [role=tab]{padding-left:0.55em !important;
  padding-right:0.55em !important}
}
</style>"""
"""Style for a small window (a 13-inch laptop at 1024 px): a little less padding, the
formulas one size smaller and the tabs closer, so the narrower panels keep them
on their lines."""
PANEL_GAP_PX = 8  # what viser adds around the two docked panels, together
_REFIT_PX = 8  # window estimates closer than this to the last one change nothing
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
@media (max-width:1180px){{html{{font-size:{MIN_PANEL_TEXT_PX}px !important}}}}
body,.mantine-Text-root,.mantine-InputWrapper-label,label{{color:#000 !important}}
.mantine-Paper-root{{background:#fff !important}}
.rdl,.rdl-sim,.rdl-lec,.rdl-poll,.rdl-lesson,.rdl-ex{{font-size:20px !important;
 color:#000 !important}}
.mantine-Paper-root *{_TEXT}{{font-size:max({MIN_PANEL_TEXT_PX}px,1em) !important}}
.mantine-Tabs-list,[role=tablist]{{flex-wrap:nowrap !important;overflow-x:auto;
 overflow-y:hidden}}
.mantine-Tabs-tab,[role=tablist] [role=tab]{{flex:none;padding-left:0.5em !important;
 padding-right:0.5em !important}}
.mantine-Slider-track::before{{background:#555 !important}}
.mantine-Slider-bar{{background:#000 !important}}
.mantine-Slider-thumb{{border-width:3px !important;border-color:#000 !important}}
.mantine-Button-root{{font-weight:700 !important;height:auto !important;min-height:2em}}
.mantine-Button-label{{white-space:normal}}
table td,table th{{color:#000 !important}}
.rdl-hist .rdl-bar{{height:20px !important}}
.rdl-sub,.rdl-head span{{color:#000 !important}}
.rdl-formula math{{font-size:1.0em !important}}
.rdl-track{{background:#d0d0d8 !important}}
</style>"""


def panel_widths(window_width: float | None, on: bool) -> tuple[int, int]:
    """(readouts, control panel) widths in px for a window ``window_width`` px wide
    (None: not known yet, the widths for a 1920 px window)."""
    width = 1920.0 if window_width is None else float(window_width)
    out = []
    for share, least, most in PANEL_WIDTHS[on]:
        out.append(round(min(most, max(least, share * width))))
    return out[0], out[1]


class Projector:
    """Switches one client's GUI and scene between the ordinary and the projector look.

    ``boxes`` are the checkboxes that switch it; each follows the mode.
    """

    def __init__(self, session: Page) -> None:
        self._session = session
        self.on = False
        self._css: Any = None
        self._saved: dict[int, tuple[Any, dict[str, Any]]] = {}
        self.boxes: list[Any] = []
        self.after: list[Callable[[bool], None]] = []
        self.window_width: float | None = None
        # What the session built the panels with (app/session.py, viser's "medium").
        self.widths: tuple[int, int] = (_readout_width(), ORDINARY_CONTROL_WIDTH_PX)

    def fit_window(self, canvas_width: int) -> bool:
        """The browser's canvas is ``canvas_width`` px wide: size the panels for the
        window that makes (the canvas plus the panels as set); True if they changed."""
        with self._session.lock:
            window = float(canvas_width) + sum(self.widths) + PANEL_GAP_PX
            last = self.window_width
            if last is not None and abs(window - last) < _REFIT_PX:
                return False
            self.window_width = window
            return self._apply_widths()

    def _apply_widths(self) -> bool:
        """Set both panels' widths for the window and the mode; True if they changed."""
        widths = panel_widths(self.window_width, self.on)
        if widths == self.widths:
            return False
        session = self._session
        with session.batch():
            readouts = getattr(session, "readouts", None)
            if readouts is not None:
                readouts.set_width(widths[0])
            session.gui.main_panel.set_width(widths[1])
        self.widths = widths
        return True

    def set(self, on: bool) -> None:
        """Switch projector mode on or off."""
        session = self._session
        with session.lock, session.batch():
            if on == self.on:
                return
            self.on = on
            gui = session.gui
            if on:
                self._css = gui.add_html(PROJECTOR_CSS, order=-2000.0)
                self.refresh()
            else:
                if self._css is not None:
                    self._css.remove()
                    self._css = None
                self._restore()
            self._apply_widths()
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
        handles = scene_handles(self._session.scene)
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
            if node_removed(handle):
                continue
            for prop, value in saved.items():
                setattr(handle, prop, value)
        self._saved.clear()


def _prop(handle: Any, name: str) -> Any:
    props = node_props(handle)
    if props is None or not hasattr(props, name):
        return None
    return getattr(props, name)


def _readout_width() -> int:
    from app.session import READOUT_WIDTH

    return int(READOUT_WIDTH)


_PROJECTORS: weakref.WeakKeyDictionary[Any, Projector] = weakref.WeakKeyDictionary()

LARGE_TEXT_LABEL = "Large text (projector mode)"


def projector_of(session: Page) -> Projector:
    """The one Projector of ``session`` (created on first use)."""
    projector = _PROJECTORS.get(session)
    if projector is None:
        projector = Projector(session)
        _PROJECTORS[session] = projector
        session.on_close(lambda: _PROJECTORS.pop(session, None))
    return projector


def attach(session: Page) -> Any:
    """Give one browser the "Large text (projector mode)" checkbox, at the end of its
    control panel; returns the checkbox."""
    projector = projector_of(session)
    with session.lock, session.batch():
        session.gui.add_html(COMPACT_CSS, order=-2001.0)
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


def install(app: LabAPI) -> None:
    """Feature entry point (``app.features.lecture.projector:install``): every browser, students
    included, can switch projector mode for itself."""
    app.on_session(attach)
