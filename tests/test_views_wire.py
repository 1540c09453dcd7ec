"""app.viser_compat.wire against viser's own property setters.

Each case writes the same sequence of values to two handles of the same kind, one
through viser's setter and one through the wire function, and compares what each
handle stores and which messages were queued (apart from the node name or element
id, which differ between the two handles).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest
import viser

from app.viser_compat import wire


@pytest.fixture
def queued(server: viser.ViserServer) -> Iterator[list[Any]]:
    """Every message queued on the server while the test runs."""
    interface = server._websock_server
    original = interface.queue_message
    messages: list[Any] = []

    def capture(message: Any) -> None:
        messages.append(message)
        original(message)

    interface.queue_message = capture  # type: ignore[method-assign]
    try:
        yield messages
    finally:
        interface.queue_message = original  # type: ignore[method-assign]


def _payload(message: Any) -> tuple[str, dict[str, Any]]:
    """Message type and fields, without the field naming the target."""

    def plain(value: Any) -> Any:
        if isinstance(value, np.ndarray):
            return ("array", str(value.dtype), value.shape, value.tobytes())
        if isinstance(value, dict):
            return {k: plain(v) for k, v in value.items()}
        return value

    fields = {
        f.name: plain(getattr(message, f.name))
        for f in dataclasses.fields(message)
        if f.name not in ("name", "uuid")
    }
    return type(message).__name__, fields


def _compare(
    queued: list[Any],
    viser_handle: Any,
    wire_handle: Any,
    values: list[Any],
    viser_write: Callable[[Any, Any], None],
    wire_write: Callable[[Any, Any], None],
    read: Callable[[Any], Any],
) -> int:
    """Apply ``values`` both ways; assert equal stored values and messages; return the count."""
    sent = 0
    for value in values:
        queued.clear()
        viser_write(viser_handle, value)
        by_viser = [_payload(m) for m in queued]
        queued.clear()
        wire_write(wire_handle, value)
        by_wire = [_payload(m) for m in queued]
        assert by_wire == by_viser, f"value {value!r}"
        stored_viser, stored_wire = read(viser_handle), read(wire_handle)
        if isinstance(stored_viser, np.ndarray):
            np.testing.assert_array_equal(stored_wire, stored_viser)
        else:
            assert stored_wire == stored_viser
        sent += len(by_wire)
    return sent


def test_set_content_matches_viser(server: viser.ViserServer, queued: list[Any]) -> None:
    a, b = server.gui.add_html("start"), server.gui.add_html("start")
    values = ["<b>one</b>", "<b>one</b>", "two &amp; three", "", "start"]
    sent = _compare(
        queued,
        a,
        b,
        values,
        lambda h, v: setattr(h, "content", v),
        wire.set_content,
        lambda h: h.content,
    )
    assert sent == 4  # the repeated value sends nothing


def test_set_prop_matches_viser_for_label_text(
    server: viser.ViserServer, queued: list[Any]
) -> None:
    a = server.scene.add_label("/wire_test/a", "θ1 = 0°")
    b = server.scene.add_label("/wire_test/b", "θ1 = 0°")
    values = ["θ1 = 30°", "θ1 = 30°", "θ1 = −5°"]
    sent = _compare(
        queued,
        a,
        b,
        values,
        lambda h, v: setattr(h, "text", v),
        lambda h, v: wire.set_prop(h, "text", v),
        lambda h: h.text,
    )
    assert sent == 2


@pytest.mark.parametrize("name", ["wxyz", "position"])
def test_set_pose_matches_viser(server: viser.ViserServer, queued: list[Any], name: str) -> None:
    a = server.scene.add_frame(f"/wire_test/{name}_a", show_axes=False)
    b = server.scene.add_frame(f"/wire_test/{name}_b", show_axes=False)
    if name == "wxyz":
        angles = [0.3, 0.3, 0.3 + 1e-9, -1.2, 2.0]  # 1e-9 is within np.allclose: not sent
        values: list[Any] = [(math.cos(t / 2), 0.0, 0.0, math.sin(t / 2)) for t in angles]
    else:
        values = [(0.8, 0.0, 0.0), (0.8, 0.0, 0.0), (0.8 + 1e-10, 0.0, 0.0), (1.2, -0.1, 0.075)]
    sent = _compare(
        queued,
        a,
        b,
        values,
        lambda h, v: setattr(h, name, v),
        lambda h, v: wire.set_pose(h, name, v),
        lambda h: getattr(h, name),
    )
    assert sent == (3 if name == "wxyz" else 2)


def test_set_visible_matches_viser(server: viser.ViserServer, queued: list[Any]) -> None:
    a = server.scene.add_frame("/wire_test/visible_a", show_axes=False)
    b = server.scene.add_frame("/wire_test/visible_b", show_axes=False)
    sent = _compare(
        queued,
        a,
        b,
        [False, False, True, True],
        lambda h, v: setattr(h, "visible", v),
        wire.set_visible,
        lambda h: h.visible,
    )
    assert sent == 2


def test_bad_writes_are_refused_like_viser(server: viser.ViserServer) -> None:
    frame = server.scene.add_frame("/wire_test/bad", show_axes=False)
    with pytest.raises(ValueError, match="wxyz needs 4 numbers"):
        wire.set_pose(frame, "wxyz", (1.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="wxyz or position"):
        wire.set_pose(frame, "scale", (1.0, 1.0, 1.0))
    html = server.gui.add_html("x")
    html.remove()
    with pytest.raises(RuntimeError, match="removed"):
        wire.set_content(html, "y")
    with pytest.raises(RuntimeError, match="removed"):
        html.content = "y"  # viser refuses the same write


def test_set_points_matches_viser(server: viser.ViserServer, queued: list[Any]) -> None:
    start = np.zeros((3, 2, 3), dtype=np.float32)
    colours = np.full((3, 2, 3), 200, dtype=np.uint8)
    a = server.scene.add_line_segments("/wire_test/lines_a", start, colours)
    b = server.scene.add_line_segments("/wire_test/lines_b", start, colours)
    moved = np.arange(18, dtype=np.float32).reshape(3, 2, 3)
    moved.flags.writeable = False  # as the scene's cached line builders return them
    values = [moved, moved.copy(), moved + 1.0, start]
    sent = _compare(
        queued,
        a,
        b,
        values,
        lambda h, v: setattr(h, "points", v),
        wire.set_points,
        lambda h: h.points,
    )
    assert sent == 3
    b.points[0, 0, 0] = 0.5  # the stored copy is the handle's own, not the caller's array
    assert moved[0, 0, 0] == 0.0
    with pytest.raises(ValueError, match="float32"):
        wire.set_points(b, np.zeros((3, 2, 3)))


@pytest.mark.parametrize(
    ("make", "values"),
    [
        (
            lambda g: g.add_slider("s", min=-180.0, max=180.0, step=1.0, initial_value=30.0),
            [30.0, 45.0, 45.0, -179.5, 0.0],
        ),
        (lambda g: g.add_checkbox("c", True), [True, False, False, True]),
        (lambda g: g.add_text("t", "a"), ["a", "b <i>", "", "b <i>"]),
        (lambda g: g.add_dropdown("d", ("x", "y"), initial_value="x"), ["x", "y", "y", "x"]),
    ],
)
def test_set_value_matches_viser_and_runs_no_callback(
    server: viser.ViserServer, queued: list[Any], make: Any, values: list[Any]
) -> None:
    a, b = make(server.gui), make(server.gui)
    calls: list[str] = []
    a.on_update(lambda _e: calls.append("viser"))
    b.on_update(lambda _e: calls.append("wire"))
    sent = _compare(
        queued,
        a,
        b,
        values,
        lambda h, v: setattr(h, "value", v),
        wire.set_value,
        lambda h: (h.value, type(h.value)),
    )
    changes, previous = 0, values[0]
    for value in values[1:]:  # the first value is each handle's initial one
        changes += value != previous
        previous = value
    assert sent == changes  # one message per real change, none for a repeat
    assert calls.count("viser") == changes and "wire" not in calls
    with pytest.raises(ValueError, match="does not press buttons"):
        wire.set_value(server.gui.add_button("b"), True)


def test_with_another_viser_version_the_writes_take_viser_setters(
    server: viser.ViserServer,
    queued: list[Any],
    monkeypatch: pytest.MonkeyPatch,
    caplog: pytest.LogCaptureFixture,
) -> None:
    """The fallback (``QUICK`` off): the same stored values, said once in the log."""
    monkeypatch.setattr(wire, "QUICK", False)
    monkeypatch.setattr(wire, "_SAID", [])
    html_a, html_b = server.gui.add_html("start"), server.gui.add_html("start")
    label_a = server.scene.add_label("/wire_fallback/a", "x")
    label_b = server.scene.add_label("/wire_fallback/b", "x")
    with caplog.at_level("WARNING"):
        sent = _compare(
            queued,
            html_a,
            html_b,
            ["one", "one", "two"],
            lambda h, v: setattr(h, "content", v),
            wire.set_content,
            lambda h: h.content,
        )
        assert sent == 2
        _compare(
            queued,
            label_a,
            label_b,
            ["y", "z"],
            lambda h, v: setattr(h, "text", v),
            lambda h, v: wire.set_prop(h, "text", v),
            lambda h: h.text,
        )
        wire.set_visible(label_b, False)
        assert label_b.visible is False
        wire.set_pose(label_b, "position", (1.0, 2.0, 3.0))
        assert tuple(label_b.position) == (1.0, 2.0, 3.0)
    assert sum("quick writes are off" in r.getMessage() for r in caplog.records) == 1
