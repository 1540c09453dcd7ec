"""What the websocket guard lets through: value-only GUI updates with sane values."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import msgspec
import pytest

from app.features.lecture.guard import (
    MAX_ITEMS,
    MAX_TEXT_LENGTH,
    check_camera,
    check_frame,
    check_kind,
    check_update,
    check_value,
)


@dataclass
class Update:
    uuid: Any
    updates: Any


@pytest.mark.parametrize(
    "value",
    [0, 1, -3, 2.5, -1e300, True, False, None, "", "θ1", "x" * MAX_TEXT_LENGTH, (1.0, 2.0),
     [0, 255, 10], ["a", "b"], ()],
)  # fmt: skip
def test_ordinary_gui_values_pass(value: Any) -> None:
    assert check_value(value) is None
    assert check_update(Update("abc", {"value": value})) is None


@pytest.mark.parametrize(
    ("value", "needle"),
    [
        (math.nan, "not finite"),
        (math.inf, "not finite"),
        (-math.inf, "not finite"),
        ([1.0, math.nan], "not finite"),
        ((0.0, math.inf), "not finite"),
        (2**60, "out of range"),
        ("x" * (MAX_TEXT_LENGTH + 1), "too long"),
        ([0] * (MAX_ITEMS + 1), "too long"),
        ([[1.0]], "nested"),
        ({"a": 1}, "dict"),
        (b"bytes", "bytes"),
    ],
)
def test_bad_values_are_named(value: Any, needle: str) -> None:
    reason = check_value(value)
    assert reason is not None and needle in reason
    assert check_update(Update("abc", {"value": value})) == reason


@pytest.mark.parametrize(
    "updates",
    [
        {"update_cb": []},
        {"value": 1.0, "update_cb": []},
        {"value": 1.0, "disabled": False},
        {"visible": True},
        {"_impl": None},
        {"sync_cb": None},
        {},
    ],
)
def test_anything_but_value_is_refused(updates: dict[str, Any]) -> None:
    reason = check_update(Update("abc", updates))
    assert reason is not None and "only 'value'" in reason


@pytest.mark.parametrize(
    ("uuid", "updates"), [(None, {"value": 1}), (7, {"value": 1}), ("a" * 201, {"value": 1}),
                          ("abc", [("value", 1)]), ("abc", None)]
)  # fmt: skip
def test_malformed_messages_are_refused(uuid: Any, updates: Any) -> None:
    assert check_update(Update(uuid, updates)) is not None


@pytest.mark.parametrize(
    ("current", "value", "needle"),
    [
        (0.5, "0.7", "a str where a number belongs"),
        (0.5, "1e5", "a str where a number belongs"),
        (0.5, True, "a bool where a number belongs"),
        (0.5, [1.0], "a list where a number belongs"),
        (True, 1, "for a checkbox"),
        ("Follow me", 3.0, "where text belongs"),
        ((1.0, 2.0), [1.0], "1 items where 2 belong"),
        ((1.0, 2.0), [1.0, "2"], "in a list: a str where a number belongs"),
        ((0, 255, 10), "red", "where a list belongs"),
    ],
)
def test_a_value_of_the_wrong_kind_for_its_handle_is_named(
    current: Any, value: Any, needle: str
) -> None:
    reason = check_kind(current, value)
    assert reason is not None and needle in reason


@pytest.mark.parametrize(
    ("current", "value"),
    [(0.5, 1), (0.5, -3.25), (3, 2.0), (True, False), ("a", "b"), ((1.0, 2.0), [3, 4.5]),
     ((0, 255, 10), [1, 2, 3]), (None, "x")],
)  # fmt: skip
def test_values_of_the_right_kind_pass(current: Any, value: Any) -> None:
    assert check_kind(current, value) is None


def _camera(**changes: Any) -> dict[str, Any]:
    message: dict[str, Any] = {
        "type": "ViewerCameraMessage", "wxyz": [1.0, 0.0, 0.0, 0.0], "position": [0.0, 0.0, 5.0],
        "fov": 0.7, "near": 0.01, "far": 1000.0, "image_height": 800, "image_width": 1280,
        "look_at": [0.0, 0.0, 0.0], "up_direction": [0.0, 1.0, 0.0],
    }  # fmt: skip
    message.update(changes)
    return message


def test_a_frame_is_refused_before_viser_would_cast_or_raise() -> None:
    def frame(message: Any) -> bytes:
        return msgspec.msgpack.encode(message)

    assert check_frame(frame(_camera())) is None
    gui = {"type": "GuiUpdateMessage", "uuid": "abc", "updates": {"value": 1.0}}
    assert check_frame(frame(gui)) is None
    refused = {
        "position has the wrong type": _camera(position=["a", "b", "c"]),
        "fov has the wrong type": _camera(fov="1e5"),  # viser would make 100000.0 of it
        "image_width has the wrong type": _camera(image_width=1280.5),
        "wxyz has the wrong type": _camera(wxyz=[1.0, 0.0, 0.0]),
        "unknown fields": _camera(update_cb=[]),
        "fields missing": {"type": "ViewerCameraMessage"},
        "unknown message type": {"type": "NoSuchMessage"},
        "uuid has the wrong type": {**gui, "uuid": 7},
    }
    for needle, message in refused.items():
        reason = check_frame(frame(message))
        assert reason is not None and needle in reason, (needle, reason)
    assert check_frame(b"\xc1") == "a frame that is not msgpack"
    assert check_frame(frame([1, 2])) == "a frame that is not a message"
    assert check_frame("text") == "a text frame"


def test_camera_messages_must_hold_finite_numbers() -> None:
    @dataclass
    class Camera:
        wxyz: Any = (1.0, 0.0, 0.0, 0.0)
        position: Any = (0.0, 0.0, 5.0)
        look_at: Any = (0.0, 0.0, 0.0)
        up_direction: Any = (0.0, 1.0, 0.0)
        fov: Any = 0.7
        near: Any = 0.01
        far: Any = 1000.0
        image_height: Any = 800
        image_width: Any = 1280

    assert check_camera(Camera()) is None
    assert "not 3 finite" in str(check_camera(Camera(position=(0.0, math.nan, 1.0))))
    assert "fov" in str(check_camera(Camera(fov=math.inf)))
    assert "far" in str(check_camera(Camera(far=1e300)))
    assert "not 4 numbers" in str(check_camera(Camera(wxyz=(1.0,))))
