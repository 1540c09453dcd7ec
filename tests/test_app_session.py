"""Sessions on a real in-process server, driven by raw websocket clients.

A raw client sends what a browser never would (NaN, inf, -1e300, other clients'
handle ids, share-URL requests), so the server-side validation is tested directly.
"""

from __future__ import annotations

import html
import json
import math
import time
from collections.abc import Iterator
from typing import Any

import pytest
from browser_support import RawViserClient, values_from_html

from app.config import AppConfig
from app.physics import ArmParams, torque_terms
from app.server import LabApp, start
from app.session import Session
from app.state import ArmState

PROBE_UPDATES: list[tuple[int, Any]] = []


def install_probe(app: LabApp) -> None:
    """A test feature: one extra tab and one view per browser."""

    class Probe:
        def __init__(self, session: Session) -> None:
            self.session = session

        def update(self, state: ArmState, derived: Any, previous: ArmState | None) -> None:
            PROBE_UPDATES.append((self.session.client.client_id, state.q))

    def on_session(session: Session) -> None:
        with session.add_tab("Probe tab", where="readouts"):
            session.gui.add_markdown("probe content")
        session.add_view(Probe(session))

    app.on_session(on_session)


def install_broken(app: LabApp) -> None:
    raise RuntimeError("this feature is broken on purpose")


@pytest.fixture(scope="module")
def lab() -> Iterator[LabApp]:
    app = start(
        AppConfig(
            host="127.0.0.1",
            port=0,
            verbose=False,
            features=(
                "test_app_session:install_probe",
                "test_app_session:install_broken",
                "no_such_module_anywhere:install",
            ),
        )
    )
    assert app.wait_ready(120)
    try:
        yield app
    finally:
        app.stop()


def _connect(lab: LabApp) -> tuple[RawViserClient, Session]:
    before = set(lab.sessions)
    client = RawViserClient(lab.url)
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        new = set(lab.sessions) - before
        if new:
            session = lab.sessions[new.pop()]
            client.uuid_for_label("θ1")  # the GUI has arrived
            client.wait_for(lambda: bool(client.html_containing('data-testid="tau2-total"')))
            return client, session
        time.sleep(0.02)
    raise TimeoutError("no session was created")


def _settle(seconds: float = 0.3) -> None:
    time.sleep(seconds)  # callbacks run on viser's thread pool


def test_features_are_installed_and_broken_ones_reported(lab: LabApp) -> None:
    client, session = _connect(lab)
    try:
        assert len(lab.feature_errors) == 2
        assert "install_broken" in lab.feature_errors[0]
        assert "no_such_module_anywhere" in lab.feature_errors[1]
        client.wait_for(lambda: any(p.get("_tab_labels") and "Probe tab" in p["_tab_labels"]
                                    for p in client.gui.values()))  # fmt: skip
        client.wait_for(lambda: any(cid == session.client.client_id for cid, _ in PROBE_UPDATES))
        n = len(PROBE_UPDATES)
        session.update(q=(0.1, 0.2))
        assert PROBE_UPDATES[n:] == [(session.client.client_id, (0.1, 0.2))]
    finally:
        client.close()


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, -1e300, 1e6, 181.0])
def test_garbage_on_a_slider_is_refused_with_a_message(lab: LabApp, bad: float) -> None:
    client, session = _connect(lab)
    try:
        before = session.state
        client.set_value(client.uuid_for_label("θ1"), bad)
        client.wait_for(lambda: bool(client.html_containing('role="alert"')))
        (message,) = client.html_containing('role="alert"')
        assert "θ1 must be" in html.unescape(message)
        _settle()
        assert session.state == before
        # A valid value afterwards is applied and clears the message.
        client.set_value(client.uuid_for_label("θ1"), 60.0)
        client.wait_for(lambda: session.state.q[0] == pytest.approx(math.radians(60.0)))
        client.wait_for(lambda: not client.html_containing('role="alert"'))
    finally:
        client.close()


@pytest.mark.parametrize(
    ("label", "value", "fragment"),
    [
        ("m1", "nan", "m1"),
        ("m1", "-1", "m1 must be > 0"),
        ("m2", "-1e300", "m2 must be > 0"),
        ("l1", "inf", "l1"),
        ("lc1", "5", "lc1"),
        ("I2", "-0.5", "I2"),
        ("g", "-1", "g"),
    ],
)
def test_garbage_in_a_parameter_box_is_refused_with_a_message(
    lab: LabApp, label: str, value: str, fragment: str
) -> None:
    """The boxes are text fields read on the server: what a browser sends is text."""
    client, session = _connect(lab)
    try:
        before = session.state
        client.set_value(client.uuid_for_label(label + " ("), value)
        client.wait_for(lambda: bool(client.html_containing('role="alert"')))
        (message,) = client.html_containing('role="alert"')
        assert fragment in html.unescape(message)
        _settle()
        assert session.state == before
    finally:
        client.close()


def test_a_number_sent_to_a_text_box_is_dropped_before_viser_casts_it(lab: LabApp) -> None:
    """Only a hostile client sends a float to a text field: the guard drops the frame."""
    client, session = _connect(lab)
    try:
        before = session.state
        for value in (math.nan, math.inf, -1e300, 2.0):
            client.set_value(client.uuid_for_label("m1 ("), value)
        _settle()
        assert session.state == before
    finally:
        client.close()


def test_panel_values_follow_the_state_and_the_physics(lab: LabApp) -> None:
    client, session = _connect(lab)
    try:
        client.set_value(client.uuid_for_label("θ2"), 100.0)
        client.set_value(client.uuid_for_label("θ\u03071"), -2.5)
        client.set_value(client.uuid_for_label("m2 ("), "4.0")
        client.wait_for(lambda: session.state.params.m2 == 4.0 and session.state.qd[0] == -2.5)
        client.wait_for(lambda: session.state.q[1] == pytest.approx(math.radians(100.0)))
        state = session.state
        core = torque_terms(ArmParams(**state.params.as_dict()), state.q, state.qd, state.qdd)

        def shown_matches() -> bool:
            values = values_from_html(client.html_containing('data-testid="tau'))
            return bool(values) and all(
                values[f"tau{i}-{t}"] == float(getattr(core, t)[i - 1])
                for i in (1, 2)
                for t in ("inertial", "coupling", "centripetal", "coriolis", "gravity", "total")
            )

        client.wait_for(shown_matches)
    finally:
        client.close()


def test_a_client_cannot_touch_another_clients_widgets(lab: LabApp) -> None:
    alice, alice_session = _connect(lab)
    bob, bob_session = _connect(lab)
    try:
        bob_before = bob_session.state
        bob_slider = bob.uuid_for_label("θ1")
        alice.set_value(bob_slider, 10.0)  # alice names bob's handle
        alice.send({"type": "GuiUpdateMessage", "uuid": bob_slider, "updates": {"update_cb": []}})
        _settle(0.5)
        assert bob_session.state == bob_before
        bob.set_value(bob_slider, 12.0)  # bob's own control still works
        bob.wait_for(lambda: bob_session.state.q[0] == pytest.approx(math.radians(12.0)))
        assert alice_session.state == ArmState.default()
    finally:
        alice.close()
        bob.close()


def test_share_url_requests_are_refused(lab: LabApp) -> None:
    client, session = _connect(lab)
    try:
        client.send({"type": "ShareUrlRequest"})
        client.send({"type": "ShareUrlDisconnect"})
        _settle(0.5)
        assert lab.server._share_tunnel is None
        # The connection is still served.
        client.set_value(client.uuid_for_label("θ2"), 20.0)
        client.wait_for(lambda: session.state.q[1] == pytest.approx(math.radians(20.0)))
    finally:
        client.close()


def test_reset_and_programmatic_changes_reach_the_widgets(lab: LabApp) -> None:
    client, session = _connect(lab)
    try:
        uuid_m1 = client.uuid_for_label("m1 (")
        client.set_value(uuid_m1, "-3.0")  # leaves an error under m1
        client.wait_for(lambda: bool(client.html_containing('role="alert"')))
        changed = session.state.replace(qd=(2.0, -1.0)).with_joint("q1", math.radians(-30))
        assert session.set_state(changed) is True
        assert session.set_state(changed) is False  # no change, no redraw
        uuid_q1 = client.uuid_for_label("θ1")
        client.wait_for(lambda: client.gui[uuid_q1].get("value") == pytest.approx(-30.0))
        session.reset()
        assert session.state == ArmState.default()
        client.wait_for(lambda: client.gui[uuid_q1].get("value") == pytest.approx(30.0))
        client.wait_for(lambda: client.gui[uuid_m1].get("value") == "2")  # the box's text
        client.wait_for(lambda: not client.html_containing('role="alert"'))
    finally:
        client.close()


def test_pending_invalid_entry_is_applied_once_it_becomes_valid(lab: LabApp) -> None:
    client, session = _connect(lab)
    try:
        client.set_value(client.uuid_for_label("lc2 ("), "0.8")  # l2 = 0.6 m: refused
        client.wait_for(lambda: bool(client.html_containing('role="alert"')))
        assert session.state.params.lc2 == ArmParams.default().lc2
        client.set_value(client.uuid_for_label("l2 ("), "1.0")  # now lc2 = 0.8 m fits
        client.wait_for(lambda: session.state.params.l2 == 1.0)
        client.wait_for(lambda: session.state.params.lc2 == 0.8)
        client.wait_for(lambda: not client.html_containing('role="alert"'))
    finally:
        client.close()


def test_disconnect_closes_the_session(lab: LabApp) -> None:
    client, session = _connect(lab)
    client_id = session.client.client_id
    client.close()
    deadline = time.monotonic() + 10
    while client_id in lab.sessions and time.monotonic() < deadline:
        time.sleep(0.02)
    assert client_id not in lab.sessions
    assert session.closed
    assert session.set_state(session.state.replace(qd=(0.0, 0.0))) is False


def test_has_unsent_tells_when_a_redraw_has_left_the_server(lab: LabApp) -> None:
    client, session = _connect(lab)
    try:
        deadline = time.monotonic() + 20
        while session.has_unsent() and time.monotonic() < deadline:
            time.sleep(0.01)
        assert not session.has_unsent()  # the first page went out
        with session.client.atomic():  # held back: queued, not sent
            session.update(q=(0.25, -0.5))
            assert session.has_unsent()
        deadline = time.monotonic() + 20
        while session.has_unsent() and time.monotonic() < deadline:
            time.sleep(0.01)
        assert not session.has_unsent()
        expected = html.escape(json.dumps([0.25, -0.5]), quote=True)
        client.wait_for(lambda: bool(client.html_containing(f'data-q="{expected}"')))
    finally:
        client.close()


def test_a_full_redraw_does_not_undo_a_move_whose_callback_has_not_run(lab: LabApp) -> None:
    """viser stores a student's move in the slider and then queues its callback; a full
    redraw in between (the end of the page's build, projector mode) used to write the
    old value back, and the callback then read that: the move was lost."""
    client, session = _connect(lab)
    try:
        slider = session.controls.sliders["q1"]
        with session.lock:  # as a redraw running on another thread would
            client.set_value(client.uuid_for_label("θ1"), -33.0)
            deadline = time.monotonic() + 30
            while float(slider.value) != -33.0:  # viser's handler needs no session lock
                assert time.monotonic() < deadline, "the move never reached the slider"
                time.sleep(0.01)
            session.redraw()
            assert float(slider.value) == -33.0
        client.wait_for(lambda: session.state.q[0] == pytest.approx(math.radians(-33.0)))
        uuid_q1 = client.uuid_for_label("θ1")
        # A value the server refused is written over by the next redraw.
        client.set_value(uuid_q1, 1e6)
        client.wait_for(lambda: bool(client.html_containing('role="alert"')))
        session.reset()
        client.wait_for(lambda: client.gui[uuid_q1].get("value") == pytest.approx(30.0))
        assert float(slider.value) == pytest.approx(30.0)
    finally:
        client.close()


def test_a_playback_frame_does_not_undo_a_move_whose_callback_has_not_run(lab: LabApp) -> None:
    """A playback frame writes the joint sliders. One that lands between viser storing
    a student's move and the move's callback used to put its own value in the slider,
    and the callback then applied that: the move was lost."""
    client, session = _connect(lab)
    try:
        slider = session.controls.sliders["q1"]
        with session.lock:  # as a frame on the playback thread would
            client.set_value(client.uuid_for_label("θ1"), 41.0)
            deadline = time.monotonic() + 30
            while float(slider.value) != 41.0:
                assert time.monotonic() < deadline, "the move never reached the slider"
                time.sleep(0.01)
            session.apply(lambda s: s.with_joint("q1", math.radians(-7.0)))  # the frame
            assert float(slider.value) == pytest.approx(-7.0)
        client.wait_for(lambda: session.state.q[0] == pytest.approx(math.radians(41.0)))
        client.wait_for(lambda: client.gui[client.uuid_for_label("θ1")].get("value") == 41.0)
    finally:
        client.close()
