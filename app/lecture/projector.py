"""Projector mode for the presenter's own browser: large type, thick lines, high contrast.

Only the presenter's client is restyled (the projected screen); students keep the
ordinary look. The GUI gets a style sheet (a bigger root font size, the torque and
matrix panels zoomed by 1.25, black text, stronger sliders) and wider panels; in
the 3D scene every label is drawn bigger and every line and arrow thicker. The
originals are remembered and put back when the mode is switched off. Nodes that
views create later are styled on the next ``refresh``.
"""

from __future__ import annotations

from typing import Any

__all__ = ["PROJECTOR_CSS", "Projector"]

CONTROL_WIDTH_PX = 440  # the control panel (viser's "medium" preset is 320 px)
ORDINARY_CONTROL_WIDTH_PX = 320
READOUT_ZOOM = 1.25  # the torque and matrix panels, and their width with them
LABEL_SCALE = 1.7
LINE_SCALE = 2.4
ARROW_SHAFT_SCALE = 2.2
ARROW_HEAD_SCALE = 1.6

PROJECTOR_CSS = """<style data-rdl="projector">
html{font-size:21px !important}
body,.mantine-Text-root,.mantine-InputWrapper-label,label{color:#000 !important}
.mantine-Paper-root{background:#fff !important}
.rdl-lec,.rdl-poll,.rdl-lesson,.rdl-ex{font-size:1.05rem !important;color:#000 !important}
.mantine-Slider-track::before{background:#555 !important}
.mantine-Slider-bar{background:#000 !important}
.mantine-Slider-thumb{border-width:3px !important;border-color:#000 !important}
.mantine-Button-root{font-weight:700 !important}
table td,table th{color:#000 !important}
.rdl-hist .rdl-bar{height:20px !important}
.rdl{zoom:1.25}
.rdl-sub,.rdl-head span{color:#000 !important}
.rdl-track{background:#d0d0d8 !important}
</style>"""


class Projector:
    """Switches one client's GUI and scene between the ordinary and the projector look."""

    def __init__(self, session: Any) -> None:
        self._session = session
        self.on = False
        self._css: Any = None
        self._saved: dict[int, tuple[Any, dict[str, Any]]] = {}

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
            # Lay the free-body labels out again for their new size.
            session.redraw()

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
                ("font_screen_scale", LABEL_SCALE),
                ("thickness", LINE_SCALE),
                ("shaft_radius", ARROW_SHAFT_SCALE),
                ("head_radius", ARROW_HEAD_SCALE),
            ):
                value = _prop(handle, prop)
                if isinstance(value, (int, float)):
                    saved[prop] = value
                    setattr(handle, prop, float(value) * factor)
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
