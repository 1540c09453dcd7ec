"""Quick writes to viser handles for the values the views change on every update.

viser's property setters are general: each write looks up type hints, casts, compares
with numpy and then queues its message, about 35-60 µs per write in viser 1.1.1
(bench/app_update.py shows the effect). One slider move changes a dozen values, and
in a lecture that is repeated for every following student, so the views write
through these functions instead. Each one stores the value on the handle exactly as
viser's setter does and queues the same message, and does nothing when the value is
unchanged; nothing else is skipped, except in ``set_value``, which does not run the
control's update callbacks (see there). Anything not covered here (colours; points of
a new shape) goes through viser's own setter.
These functions read viser's handle internals, which is why pyproject.toml pins viser
below 1.2. With another viser version (``app.viser_compat.TESTED``), or a handle that
is not laid out as expected, each function uses viser's public setter instead, and
the first such write logs once that the quick path is off.

tests/test_views_wire.py checks every function against viser's setter: the same
stored value and the same queued messages.
"""

from __future__ import annotations

import logging
import time
from typing import Any

import numpy as np
from viser import _messages

from app.viser_compat import TESTED

__all__ = [
    "QUICK",
    "set_content",
    "set_points",
    "set_pose",
    "set_prop",
    "set_value",
    "set_visible",
]

log = logging.getLogger(__name__)

QUICK = TESTED
"""True when the quick writes are on (the viser version they were written for)."""
_SAID: list[bool] = []


def _public(handle: Any) -> bool:
    """True when this write must take viser's public setter (said once)."""
    if QUICK and getattr(getattr(handle, "_impl", None), "props", None) is not None:
        return False
    if not _SAID:
        _SAID.append(True)
        log.warning("quick writes are off (viser %s): using viser's setters", _version())
    return True


def _version() -> str:
    import viser

    return str(viser.__version__)


def _alive(handle: Any, name: str) -> Any:
    impl = handle._impl
    if impl.removed:
        raise RuntimeError(f"Cannot assign to {name!r} on a removed {type(handle).__name__}.")
    return impl


def set_content(handle: Any, content: str) -> None:
    """``handle.content = content`` for a GUI HTML (or markdown) handle."""
    if _public(handle):
        if handle.content != content:
            handle.content = content
        return
    impl = _alive(handle, "content")
    if impl.props.content == content:
        return
    impl.props.content = content
    impl.gui_api._websock_interface.queue_message(
        _messages.GuiUpdateMessage(impl.uuid, {"content": content})
    )


def set_prop(handle: Any, name: str, value: str | float | bool) -> None:
    """``handle.<name> = value`` for a scene node's plain (str, number, bool) prop, e.g. text."""
    if _public(handle):
        if getattr(handle, name) != value:
            setattr(handle, name, value)
        return
    impl = _alive(handle, name)
    if getattr(impl.props, name) == value:
        return
    setattr(impl.props, name, value)
    impl.api._queue_scene_message(_messages.SceneNodeUpdateMessage(impl.name, {name: value}))


def set_pose(handle: Any, name: str, value: tuple[float, ...]) -> None:
    """``handle.wxyz = value`` (name "wxyz", 4 floats) or ``handle.position = value`` (3).

    viser skips a pose that is numerically unchanged (``np.allclose``); so does this.
    """
    if name not in ("wxyz", "position"):
        raise ValueError(f"set_pose sets wxyz or position (got {name!r})")
    if _public(handle):
        setattr(handle, name, tuple(map(float, value)))  # viser skips unchanged poses
        return
    impl = _alive(handle, name)
    current = impl.wxyz if name == "wxyz" else impl.position
    floats = tuple(map(float, value))
    if len(floats) != len(current):
        raise ValueError(f"{name} needs {len(current)} numbers (got {len(floats)})")
    for a, b in zip(floats, current.tolist(), strict=True):
        if abs(a - b) > 1e-8 + 1e-5 * abs(b):
            break
    else:
        return  # numerically unchanged
    current[:] = floats
    message: Any
    if name == "wxyz":
        message = _messages.SetOrientationMessage(impl.name, floats)  # type: ignore[arg-type]
    else:
        message = _messages.SetPositionMessage(impl.name, floats)  # type: ignore[arg-type]
    impl.api._queue_scene_message(message)


def set_points(handle: Any, points: np.ndarray) -> None:
    """``handle.points = points`` for line segments: float32 (N, 2, 3), sent when changed.

    The array is stored as a copy, as viser does; the message carries ``points``
    itself, so pass an array nobody writes to afterwards (the scene's line builders
    return read-only ones).
    """
    if _public(handle):
        if points.dtype != np.float32 or points.ndim != 3 or points.shape[1:] != (2, 3):
            raise ValueError(
                f"points must be float32 (N, 2, 3) (got {points.dtype} {points.shape})"
            )
        handle.points = points
        return
    impl = _alive(handle, "points")
    if points.dtype != np.float32 or points.ndim != 3 or points.shape[1:] != (2, 3):
        raise ValueError(f"points must be float32 (N, 2, 3) (got {points.dtype} {points.shape})")
    current = impl.props.points
    if current.shape == points.shape and np.array_equal(current, points):
        return
    impl.props.points = points.copy()
    impl.api._queue_scene_message(_messages.SceneNodeUpdateMessage(impl.name, {"points": points}))


def set_visible(handle: Any, visible: bool) -> None:
    """``handle.visible = visible`` for a scene node."""
    if _public(handle):
        if bool(handle.visible) != visible:
            handle.visible = visible
        return
    impl = _alive(handle, "visible")
    if impl.visible == visible:
        return
    impl.api._queue_scene_message(_messages.SetSceneNodeVisibilityMessage(impl.name, visible))
    impl.visible = visible


def set_value(handle: Any, value: float | bool | str) -> None:
    """``handle.value = value`` for a slider, number, checkbox, text box or dropdown,
    written by the server (a redraw, the mirror, a motion frame): the same stored
    value, timestamp and message as viser's setter, but without running the control's
    update callbacks.

    viser runs them for the server's own writes too (with no client), and every
    callback of the app ignores those (``app.views.controls.from_student``). One of
    them is a coroutine (``SentValues``), which viser schedules on its event loop:
    each server write then woke the loop once, about 0.1-0.3 ms a slider on a busy
    machine. Buttons are refused (their value is an event, not a state).
    """
    if _public(handle):
        handle.value = value
        return
    impl = _alive(handle, "value")
    if impl.is_button:
        raise ValueError("set_value does not press buttons")
    value = type(impl.value)(value)
    if impl.value == value:
        return
    impl.gui_api._websock_interface.queue_message(
        _messages.GuiUpdateMessage(impl.uuid, {"value": value})
    )
    impl.value = value
    impl.update_timestamp = time.time()
