"""The 3D scene of a real session: the composed frames put every part where the physics does."""

from __future__ import annotations

import math
import time
from collections.abc import Iterator

import numpy as np
import pytest
from browser_support import RawViserClient

from app.config import AppConfig
from app.physics import ArmParams, link_wrenches
from app.server import LabApp, start
from app.session import Session
from app.state import ArmState
from app.views.scene import LINK1, LINK2


@pytest.fixture(scope="module")
def session() -> Iterator[Session]:
    app: LabApp = start(AppConfig(port=0, verbose=False, features=()))
    app.wait_ready()
    client = RawViserClient(app.url)
    try:
        deadline = time.monotonic() + 30
        while not app.sessions and time.monotonic() < deadline:
            time.sleep(0.02)
        yield next(iter(app.sessions.values()))
    finally:
        client.close()
        app.stop()


def _rotation(wxyz: np.ndarray) -> np.ndarray:
    w, x, y, z = (float(v) for v in wxyz)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _world(
    session: Session, path: str, local: tuple[float, float, float] = (0, 0, 0)
) -> np.ndarray:
    """World position of ``local`` in a node's frame, composing every ancestor's pose."""
    handles = session.scene_view.handles
    parts = path.strip("/").split("/")
    chain = ["/" + "/".join(parts[: k + 1]) for k in range(len(parts))]
    point = np.asarray(local, dtype=float)
    for name in reversed(chain):
        handle = handles.get(name)
        if handle is None:
            continue  # a grouping name such as /arm without a node of its own
        point = _rotation(handle.wxyz) @ point + np.asarray(handle.position, dtype=float)
    return point


@pytest.mark.parametrize(
    ("q", "params"),
    [
        ((0.3, 0.9), ArmParams.default()),
        ((-2.5, -1.2), ArmParams.default().replace(l1=1.3, lc1=0.2, l2=0.4, lc2=0.4)),
        ((math.pi, 0.0), ArmParams.default().replace(lc2=0.0)),
    ],
)
def test_frames_put_joint2_and_centroids_where_the_physics_does(
    session: Session, q: tuple[float, float], params: ArmParams
) -> None:
    session.set_state(ArmState(q=q, qd=(0.4, -0.2), qdd=(0.0, 1.0), params=params))
    link1, link2 = link_wrenches(params, q, (0.4, -0.2), (0.0, 1.0))
    np.testing.assert_allclose(
        _world(session, f"{LINK1}/joint2")[:2], link2.p_joint[:2], atol=1e-12
    )
    np.testing.assert_allclose(_world(session, LINK2)[:2], link2.p_joint[:2], atol=1e-12)
    np.testing.assert_allclose(_world(session, f"{LINK1}/com1")[:2], link1.p_com[:2], atol=1e-12)
    np.testing.assert_allclose(_world(session, f"{LINK2}/com2")[:2], link2.p_com[:2], atol=1e-12)
    # The tip: link 2's far end, l2 along link 2's own x axis.
    tip = _world(session, LINK2, (params.l2, 0.0, 0.0))
    np.testing.assert_allclose(tip[:2], link2.p_end[:2], atol=1e-12)


def test_changing_l1_redraws_link1_only(session: Session) -> None:
    session.set_state(ArmState.default())
    handles = session.scene_view.handles
    body1, body2 = handles[f"{LINK1}/body"], handles[f"{LINK2}/body"]
    session.update(params=ArmState.default().params.replace(l1=1.25))
    new1 = handles[f"{LINK1}/body"]
    assert new1 is not body1
    assert handles[f"{LINK2}/body"] is body2
    assert float(np.max(new1.vertices[:, 0])) == pytest.approx(1.25 + 0.03)  # rounded end
    assert float(np.max(body2.vertices[:, 0])) == pytest.approx(0.6 + 0.03)
    # Moving a joint re-creates nothing.
    session.update(q=(0.1, 0.2))
    assert handles[f"{LINK1}/body"] is new1


def test_gravity_arrow_follows_g(session: Session) -> None:
    session.set_state(ArmState.default())
    handles = session.scene_view.handles
    assert handles["/world/gravity"].visible
    session.update(params=ArmState.default().params.replace(g=0.0))
    assert not handles["/world/gravity"].visible
    assert handles["/world/gravity_label"].text == "g = 0 (no gravity)"


def test_angle_labels_show_the_angles_in_degrees(session: Session) -> None:
    session.set_state(ArmState.default().replace(q=(math.radians(-40.0), math.radians(125.0))))
    handles = session.scene_view.handles
    assert handles["/angles/theta1/label"].text == "θ1 = -40°"
    assert handles[f"{LINK1}/theta2/label"].text == "θ2 = 125°"
