"""Free-body diagrams of both links, and the vectors of the interpretation presets, in 3D.

The free-body view (mode ``"fbd"``) draws, on each link i, the forces of eq. (1)
as straight arrows and the moments of eq. (3) as arcs about z:

    f_in = f_{i-1,i} at joint i      f_out = -f_{i,i+1} at joint i+1
    weight = m_i g at C_i            inertial_force = -m_i v_dot_ci at C_i
    n_in = N_{i-1,i} at joint i      n_out = -N_{i,i+1} at joint i+1
    inertial_torque = -I_i omega_dot_i at C_i

with the values of ``app.physics.link_wrenches``. Each arrow is the scene node
``/fbd/link{i}/{name}``; its label is the child ``.../label``. Arrows live in the
frame ``/fbd/link{i}`` that sits at joint i and turns with the link, so a redraw
only moves two frames and replaces the points of each arrow. In the exploded view
the frame of link 2 is pulled away from joint 2 along the link, so the forces that
the two links exert on each other at joint 2 show on both sides of the gap.

The interpretation view (mode ``"interpretation:<preset>"``) draws the vectors of
``app.physics.interpretation.interpret`` under ``/interp/<preset>/<key>``.

Every scene node is created once; an update sets points, poses, text and
visibility only, and nothing at all while neither mode is shown.

The feature's rooms: ``model`` (modes, names, scales, state helpers; no viser),
``panel_html`` (the tables; no viser), ``nodes`` (the scene nodes), ``view``
(``FbdView``, the drawing), ``panel`` (``FbdPanel``, the readouts tab). What other
code uses is exported here.
"""

from __future__ import annotations

from typing import Any

from app.features.fbd.model import (
    EXPLODED_OPTION,
    FBD_MODE,
    FBD_NAMES,
    FORCE_NAMES,
    INTERP_MODE_PREFIX,
    MOMENT_NAMES,
    PRESET_BUTTONS,
    PRESET_TERMS,
    VIEW_CHOICES,
    FrameScales,
    fbd_label,
    frame_scales,
    interp_mode,
    preset_of_mode,
    preset_state,
    with_exploded,
    with_mode,
)
from app.features.fbd.panel import FbdFeature, FbdPanel
from app.features.fbd.panel_html import fbd_panel_html, interp_panel_html
from app.features.fbd.view import FbdView
from app.protocols import LabAPI, SessionAPI
from app.views.palette import FBD_COLOURS

__all__ = [
    "EXPLODED_OPTION",
    "FBD_COLOURS",
    "FBD_MODE",
    "FBD_NAMES",
    "FEATURE_KEY",
    "FORCE_NAMES",
    "INTERP_MODE_PREFIX",
    "MOMENT_NAMES",
    "PRESET_BUTTONS",
    "PRESET_TERMS",
    "VIEW_CHOICES",
    "FbdFeature",
    "FbdPanel",
    "FbdView",
    "FrameScales",
    "attach",
    "fbd_label",
    "fbd_panel_html",
    "feature_of",
    "frame_scales",
    "install",
    "interp_mode",
    "interp_panel_html",
    "preset_of_mode",
    "preset_state",
    "with_exploded",
    "with_mode",
]

FEATURE_KEY = "fbd"
"""Where a session keeps this feature (``session.features``)."""


def attach(session: SessionAPI) -> FbdFeature:
    """Add the free-body feature to one browser's session (a "Free body" readouts tab)."""
    p = session.state.params
    with session.lock:
        drawing = FbdView(session.scene, reach=p.l1 + p.l2, camera=session.client.camera)
        with session.add_tab("Free body", where="readouts"):
            panel = FbdPanel(session, drawing)
        # The drawing first: the panel shows the HTML the drawing has just made.
        session.add_view(drawing)
        session.add_view(panel)
    feature = FbdFeature(drawing, panel)
    session.features[FEATURE_KEY] = feature
    return feature


def feature_of(session: Any) -> FbdFeature | None:
    """The free-body feature attached to ``session``, if any."""
    found = getattr(session, "features", {}).get(FEATURE_KEY)
    return found if isinstance(found, FbdFeature) else None


def install(app: LabAPI) -> None:
    """Feature entry point (``app.features.fbd:install``): attach to every new session."""
    app.on_session(attach)
