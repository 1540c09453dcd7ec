"""The 2-link house's default page: what every browser on the lecture's arm gets first.

``build_house(session)`` builds it into a new ``Session`` (``app.session``): the joint
sliders, the "Arm" and "Show" tabs with the parameter boxes and the term toggles,
the torque and matrix readouts docked left, the state element and the 3D arm, and
registers their views. Features add their tabs and views afterwards
(``app.features``). Kept out of ``Session`` so that the session knows no view and
the views need only the session's typed API (``app.protocols.SessionAPI``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from app.session import Session

__all__ = ["build_house"]


def build_house(session: Session) -> None:
    """Build the default page into ``session`` and draw it once."""
    # Imported here: the scene pulls in trimesh, which must stay off the start-up path.
    from app.session import READOUT_WIDTH
    from app.views.controls import ControlsView
    from app.views.panels import PANEL_CSS, MatrixPanelView, StateView, TorquePanelView
    from app.views.scene import ArmSceneView

    gui = session.gui
    state = session.state
    session.check_alive()
    gui.configure_theme(control_width="medium", show_share_button=False, show_logo=False)
    gui.set_panel_label("Robot Dynamics Lab")
    gui.main_panel.dock_right()
    gui.add_html(PANEL_CSS)

    controls = ControlsView(session)
    session.controls = controls
    with gui.add_folder("Joint state  q, q̇, q̈"):
        controls.build_joint_controls(state)
    tabs = gui.add_tab_group()
    session.set_tab_group("controls", tabs)
    with tabs.add_tab("Arm"):
        controls.build_param_controls(state)
    with tabs.add_tab("Show"):
        controls.build_term_toggles(state)
    state_view = StateView(gui)
    session.check_alive()

    readouts = gui.add_panel()
    session.set_tab_group("readouts", readouts)
    session.readouts = readouts
    with readouts.add_tab("Torques"):
        torques = TorquePanelView(gui)
    with readouts.add_tab("Matrices"):
        matrices = MatrixPanelView(gui)
    readouts.dock_left()
    readouts.set_width(READOUT_WIDTH)

    session.check_alive()
    session.scene_view = ArmSceneView(session.scene, state)
    session.check_alive()
    for view in (session.scene_view, controls, torques, matrices, state_view):
        session.add_view(view, draw=False)
    session.torque_panel, session.matrix_panel, session.state_view = torques, matrices, state_view
    session.redraw()
