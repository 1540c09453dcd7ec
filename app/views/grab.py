"""Grab the arm in the 3D view: drag the tip (inverse kinematics) or turn one joint.

Three of viser's transform controls per browser, created once and then only moved:

- ``/grab/tip`` at the tip, translation in the x-y plane only: its position is the
  target of ``app.physics.ik.solve_tip``, which keeps the elbow branch the arm is on
  (unless the drag passes through the singularity) and stretches the arm toward a
  target out of reach;
- ``/grab/joint1`` at joint 1 and ``/grab/joint2`` at joint 2, a ring about z only:
  turning one sets that joint's angle and nothing else (the ring at joint 2 turns
  with link 1, so its angle is q1 + q2).

Every change goes through the session (``session.update(q=...)``), so the sliders,
the panels and the scene follow as for a slider move. The controls follow the state
in turn (a slider, a preset, playback), except the one being dragged. While a
motion plays (``PLAYING_OPTION``) they are hidden: the frames carry no extra poses.
Values from the browser are checked: a non-finite position or orientation is refused
(logged) and the control is put back where the arm is.
"""

from __future__ import annotations

import logging
import math
from typing import Any

from app.physics.ik import forward_tip, solve_tip
from app.protocols import LabAPI, SessionAPI
from app.state import ArmState, Derived
from app.views.panels import PLAYING_OPTION

__all__ = ["GRAB_PATHS", "GrabView", "attach", "install"]

log = logging.getLogger(__name__)

GRAB_PATHS = ("/grab/tip", "/grab/joint1", "/grab/joint2")
_Z = 0.08  # in front of the links, so the handles are not hidden inside them


def _wxyz(angle: float) -> tuple[float, float, float, float]:
    return (math.cos(angle / 2.0), 0.0, 0.0, math.sin(angle / 2.0))


def _angle(wxyz: Any) -> float:
    """The rotation about z of a quaternion (w, x, y, z) that turns about z only."""
    w, _x, _y, z = (float(v) for v in wxyz)
    if not (math.isfinite(w) and math.isfinite(z)):
        raise ValueError(f"orientation must be finite (got {tuple(wxyz)!r})")
    return 2.0 * math.atan2(z, w)


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


class GrabView:
    """The grab handles of one session (see the module docstring)."""

    def __init__(self, session: SessionAPI) -> None:
        self._session = session
        scene = session.scene
        self.dragging: str | None = None
        self.tip = scene.add_transform_controls(
            "/grab/tip",
            scale=0.22,
            active_axes=(True, True, False),
            disable_rotations=True,
            depth_test=False,
        )
        self.joint1 = scene.add_transform_controls(
            "/grab/joint1",
            scale=0.3,
            active_axes=(True, True, False),
            disable_axes=True,
            disable_sliders=True,
            depth_test=False,
        )
        self.joint2 = scene.add_transform_controls(
            "/grab/joint2",
            scale=0.25,
            active_axes=(True, True, False),
            disable_axes=True,
            disable_sliders=True,
            depth_test=False,
        )
        self.handles = {"/grab/tip": self.tip, "/grab/joint1": self.joint1}
        self.handles["/grab/joint2"] = self.joint2
        for name, handle in self.handles.items():
            handle.on_update(self._callback(name))
            handle.on_drag_start(self._drag_callback(name, True))
            handle.on_drag_end(self._drag_callback(name, False))

    # ------------------------------------------------------------------ from the browser

    def _drag_callback(self, name: str, start: bool) -> Any:
        def callback(_event: Any) -> None:
            with self._session.lock:
                if start:
                    self.dragging = name
                elif self.dragging == name:
                    self.dragging = None
                    self._place(self._session.state, skip=None)  # settle on the arm

        return callback

    def _callback(self, name: str) -> Any:
        def callback(_event: Any) -> None:
            session = self._session
            with session.lock:
                if session.closed:
                    return
                try:
                    q = self.target_q(name)
                except ValueError as exc:
                    log.info("grab %s refused: %s", name, exc)
                    with session.batch():
                        self._place(session.state, skip=None)
                    return
                session.update(q=q)

        return callback

    def target_q(self, name: str) -> tuple[float, float]:
        """The joint angles the control ``name`` asks for, from its current pose."""
        state = self._session.state
        p = state.params
        q1, q2 = state.q
        handle = self.handles[name]
        if name == "/grab/tip":
            x, y, _z = (float(v) for v in handle.position)
            return solve_tip(p.l1, p.l2, (x, y), (q1, q2)).q
        if name == "/grab/joint1":
            return (_wrap(_angle(handle.wxyz)), q2)
        return (q1, _wrap(_angle(handle.wxyz) - q1))

    # ------------------------------------------------------------------ view protocol

    def update(self, state: ArmState, derived: Derived, previous: ArmState | None) -> None:
        """Move the handles to the arm (hide them while a motion plays)."""
        playing = bool(state.view.option(PLAYING_OPTION, False))
        for handle in self.handles.values():
            if handle.visible == playing:
                handle.visible = not playing
        if playing:
            return
        self._place(state, skip=self.dragging)

    def _place(self, state: ArmState, skip: str | None) -> None:
        p = state.params
        q1, q2 = state.q
        x, y = forward_tip(p.l1, p.l2, q1, q2)
        poses = {
            "/grab/tip": ((x, y, _Z), (1.0, 0.0, 0.0, 0.0)),
            "/grab/joint1": ((0.0, 0.0, _Z), _wxyz(q1)),
            "/grab/joint2": ((p.l1 * math.cos(q1), p.l1 * math.sin(q1), _Z), _wxyz(q1 + q2)),
        }
        for name, (position, wxyz) in poses.items():
            if name == skip:
                continue
            handle = self.handles[name]
            if not _close(handle.position, position):
                handle.position = position
            if not _close(handle.wxyz, wxyz):
                handle.wxyz = wxyz


def _close(a: Any, b: Any) -> bool:
    return all(abs(float(u) - float(v)) <= 1e-9 for u, v in zip(a, b, strict=True))


def attach(session: SessionAPI) -> GrabView:
    """Add the grab handles to one browser's scene."""
    with session.lock:
        view = GrabView(session)
        session.add_view(view)
    return view


def install(app: LabAPI) -> None:
    """Feature entry point (``app.views.grab:install``)."""
    app.on_session(attach)
