"""What the websocket guard lets through: value-only GUI updates with sane values."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import pytest

from app.lecture.guard import MAX_ITEMS, MAX_TEXT_LENGTH, check_update, check_value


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
