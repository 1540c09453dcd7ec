"""The grab handles on the server: a ring turns only its joint, the tip follows inverse
kinematics, bad poses from the browser are refused, and the handles follow the state."""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from browser_support import RawViserClient

from app.config import AppConfig
from app.server import LabApp, start
from app.views.grab import GrabView
from app.views.panels import PLAYING_OPTION


@pytest.fixture(scope="module")
def lab() -> Iterator[LabApp]:
    app = start(AppConfig(port=0, verbose=False, features=("app.views.grab:install",)))
    assert app.wait_ready(120)
    assert app.feature_errors == []
    try:
        yield app
    finally:
        app.stop()


@pytest.fixture
def grab(lab: LabApp) -> Iterator[tuple[Any, GrabView]]:
    before = set(lab.sessions)
    client = RawViserClient(f"http://127.0.0.1:{lab.port}")
    deadline = time.monotonic() + 30.0
    view = None
    while view is None:
        assert time.monotonic() < deadline, "no session"
        new = set(lab.sessions) - before
        if new:
            session = lab.sessions[min(new)]
            view = next((v for v in session.views if isinstance(v, GrabView)), None)
        time.sleep(0.02)
    try:
        yield session, view
    finally:
        client.close()


def _drag(view: GrabView, name: str, *, position: Any = None, wxyz: Any = None) -> None:
    """What viser does with a TransformControlsUpdateMessage: store the pose, run on_update."""
    handle = view.handles[name]
    if position is not None:
        handle._impl.position = np.array(position, dtype=float)
    if wxyz is not None:
        handle._impl.wxyz = np.array(wxyz, dtype=float)
    view._callback(name)(None)


def _rot(angle: float) -> tuple[float, float, float, float]:
    return (math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2))


def test_a_ring_turns_only_its_joint(grab: tuple[Any, GrabView]) -> None:
    session, view = grab
    q2 = session.state.q[1]
    qd = session.state.qd
    _drag(view, "/grab/joint1", wxyz=_rot(1.1))
    assert session.state.q == pytest.approx((1.1, q2)) and session.state.qd == qd
    # the ring at joint 2 turns with link 1: its angle is q1 + q2
    _drag(view, "/grab/joint2", wxyz=_rot(1.1 - 0.7))
    assert session.state.q == pytest.approx((1.1, -0.7))
    l1 = session.state.params.l1  # the joint-2 ring moved with link 1
    assert tuple(view.joint2.position[:2]) == pytest.approx(
        (l1 * math.cos(1.1), l1 * math.sin(1.1))
    )


def test_the_tip_follows_inverse_kinematics_and_garbage_is_refused(
    grab: tuple[Any, GrabView],
) -> None:
    session, view = grab
    p = session.state.params
    _drag(view, "/grab/tip", position=(0.5, 0.7, 0.08))
    q1, q2 = session.state.q
    x = p.l1 * math.cos(q1) + p.l2 * math.cos(q1 + q2)
    y = p.l1 * math.sin(q1) + p.l2 * math.sin(q1 + q2)
    assert (x, y) == (pytest.approx(0.5), pytest.approx(0.7))
    before = session.state
    _drag(view, "/grab/tip", position=(math.nan, 0.7, 0.08))
    assert session.state == before  # refused: nothing changed
    assert tuple(view.tip.position[:2]) == pytest.approx((x, y))  # and the handle went back
    _drag(view, "/grab/joint1", wxyz=(math.inf, 0.0, 0.0, 0.0))
    assert session.state == before


def test_the_handles_follow_the_sliders_and_hide_during_play(grab: tuple[Any, GrabView]) -> None:
    session, view = grab
    session.update(q=(0.4, 0.9))
    p = session.state.params
    tip = (p.l1 * math.cos(0.4) + p.l2 * math.cos(1.3), p.l1 * math.sin(0.4) + p.l2 * math.sin(1.3))
    assert tuple(view.tip.position[:2]) == pytest.approx(tip)
    assert tuple(view.joint1.wxyz) == pytest.approx(_rot(0.4))
    session.update(view=session.state.view.with_option(PLAYING_OPTION, True))
    assert not any(h.visible for h in view.handles.values())
    session.update(view=session.state.view.with_option(PLAYING_OPTION, False))
    assert all(h.visible for h in view.handles.values())
