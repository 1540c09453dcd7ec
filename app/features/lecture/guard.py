"""Websocket guards for a server that a whole room connects to.

viser trusts what a browser sends. Every incoming message is dispatched both to
the server-level handlers (the shared ``server.gui``) and to the sending client's
own handlers (its ``client.gui``), and the GUI handler sets *every* key of a
``GuiUpdateMessage`` on the handle, casting the value to the type the handle holds
(``float("1e5")`` turns a string into a slider value, ``float("abc")`` raises). The
guard installed here, on every server (plain mode too, from app.server.start):

- wraps every ``GuiUpdateMessage`` handler (server level, and each connection's
  own, before that connection's first message is read) with ``check_update``:
  only ``{"value": ...}`` updates pass, and a value must be a finite number, a
  bool, a short string, ``None``, or a short flat list of those;
- checks the value against the handle it is aimed at *before* viser casts it
  (``check_kind``): a number for a number (never a string), a bool for a bool, a
  string for a string, a list of the same length for a vector;
- checks every camera message (``check_camera``): finite numbers of the right
  count, before viser builds arrays from it;
- drops every update of a *shared* (``server.gui``) handle that does not come
  from a presenter, so no student can reach anything another browser shows;
- drops file uploads aimed at anything but an upload button of the sender's GUI;
- refuses share-URL requests (viser's handler would open a public tunnel);
- lets each client have at most one GUI update whose callbacks are still
  running on viser's shared thread pool; further ones wait, only the newest per
  control kept (app.viser_compat.lanes), so no number of clients sending at the
  allowed rate can queue an honest student's move behind thousands of theirs.

A message naming another client's handle uuid needs no code here: it is looked up
in the sender's own GUI and ignored by viser (tests/test_lecture_security.py
checks that it stays so). Dropped messages are counted; each kind of refusal is
logged at most once a second per client, with the count since the last line.
Roles come from the lecture (``set_roles``): who presents is decided when the
websocket opens, from its handshake (the presenter cookie, app.lecture.keys).
Everything below viser's public API goes through app.viser_compat.
"""

from __future__ import annotations

import inspect
import logging
import math
import threading
import time
import types
from collections.abc import Callable
from typing import Any, Literal, Union, get_args, get_origin

import msgspec
import viser

from app import viser_compat
from app.viser_compat.lanes import CallbackLanes, count_pool_work, run_counting

__all__ = [
    "MAX_TEXT_LENGTH",
    "MessageGuard",
    "check_camera",
    "check_frame",
    "check_kind",
    "check_update",
    "check_value",
]

log = logging.getLogger(__name__)

MAX_TEXT_LENGTH = 100_000
"""Longest string a GUI value may carry (a text box), in characters: the longest
answer the lessons' checker answers in words (app.features.lessons.check_answer)."""

MAX_ITEMS = 64
"""Longest list a GUI value may carry (vector and colour inputs have 2-4)."""

_GUARDED = "_rdl_guarded"


def check_value(value: Any, *, finite: bool = True) -> str | None:
    """Why ``value`` may not become a GUI value, or None when it may.

    ``finite=False`` lets NaN and infinities through (the app's own validation
    then names the field in a message)."""
    if value is None or isinstance(value, bool):
        return None
    if isinstance(value, int):
        return None if abs(value) <= 2**53 else f"integer {value} is out of range"
    if isinstance(value, float):
        if not finite or math.isfinite(value):
            return None
        return f"value {value!r} is not finite"
    if isinstance(value, str):
        n = len(value)
        return None if n <= MAX_TEXT_LENGTH else f"text of {n} characters is too long"
    if isinstance(value, (list, tuple)):
        if len(value) > MAX_ITEMS:
            return f"list of {len(value)} items is too long"
        for item in value:
            if isinstance(item, (list, tuple, dict)):
                return "nested lists are not GUI values"
            reason = check_value(item, finite=finite)
            if reason is not None:
                return reason
        return None
    return f"a {type(value).__name__} is not a GUI value"


def check_update(message: Any, *, finite: bool = True) -> str | None:
    """Why a ``GuiUpdateMessage`` must be dropped, or None when it may pass.

    Browsers only ever send ``updates == {"value": ...}``; any other key would be
    written onto the handle's internal state (``update_cb``, ``disabled``, ...).
    """
    uuid = getattr(message, "uuid", None)
    updates = getattr(message, "updates", None)
    if not isinstance(uuid, str) or len(uuid) > 200:
        return "the uuid is not a short string"
    if not isinstance(updates, dict):
        return "updates is not a mapping"
    keys = set(updates)
    if keys != {"value"}:
        others = sorted(str(k) for k in keys - {"value"}) or ["(none)"]
        return f"only 'value' may be updated (got {', '.join(others)[:200]})"
    return check_value(updates["value"], finite=finite)


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def check_kind(current: Any, value: Any) -> str | None:
    """Why ``value`` may not replace a handle's ``current`` value, or None when it may.

    viser casts an update to ``type(current)``; this refuses what would only pass
    by that cast: a string for a number, a number for a string or a bool, a list
    of another length for a vector. (``check_value`` has checked ``value`` itself.)
    """
    if isinstance(current, bool):
        return None if isinstance(value, bool) else f"a {type(value).__name__} for a checkbox"
    if _is_number(current):
        return None if _is_number(value) else f"a {type(value).__name__} where a number belongs"
    if isinstance(current, str):
        return None if isinstance(value, str) else f"a {type(value).__name__} where text belongs"
    if isinstance(current, tuple):
        if not isinstance(value, (list, tuple)):
            return f"a {type(value).__name__} where a list belongs"
        if current and len(value) != len(current):
            return f"a list of {len(value)} items where {len(current)} belong"
        for old, new in zip(current, value, strict=False):
            reason = check_kind(old, new)
            if reason is not None:
                return f"in a list: {reason}"
        return None
    return None  # None or another kind: check_value's bounds are all there is


def _conforms(value: Any, annotation: Any, depth: int = 0) -> bool:
    """True when ``value`` already is what ``annotation`` asks for (no cast needed)."""
    if depth > 6:
        return False
    if annotation is float:
        return _is_number(value)
    if annotation is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if annotation is str:
        return isinstance(value, str)
    if annotation is bool:
        return isinstance(value, bool)
    origin = get_origin(annotation)
    args = get_args(annotation)
    if origin is Literal:
        return value in args
    if origin is Union or origin is types.UnionType:
        return any(
            value is None if a is type(None) else _conforms(value, a, depth + 1) for a in args
        )
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            return False
        if len(args) == 2 and args[1] is Ellipsis:
            return len(value) <= 100_000 and all(_conforms(v, args[0], depth + 1) for v in value)
        return len(value) == len(args) and all(
            _conforms(v, a, depth + 1) for v, a in zip(value, args, strict=True)
        )
    return True  # Any, dicts, nested structures: left to the handlers' checks


def check_frame(frame: Any, admit_type: Callable[[str], str | None] | None = None) -> str | None:
    """Why a raw websocket frame must be dropped before viser decodes it, or None.

    viser's decoder casts each field to its annotated type (``float("1e5")`` makes
    a number of a string) and a field it cannot cast (``float("a")``), an unknown
    field or a missing one raises, which closes the socket with a traceback. Here
    every field must already have its type, so nothing is cast and nothing raises.
    ``admit_type(name)``, if given, may refuse a message by its type (a rate).
    """
    if not isinstance(frame, bytes):
        return "a text frame"
    try:
        mapping = msgspec.msgpack.decode(frame)
    except (msgspec.DecodeError, ValueError, RecursionError):
        return "a frame that is not msgpack"
    if not isinstance(mapping, dict):
        return "a frame that is not a message"
    cls = viser_compat.message_type(mapping.get("type"))  # type: ignore[arg-type]
    if cls is None:
        return "an unknown message type"
    if admit_type is not None:
        reason = admit_type(cls.__name__)
        if reason is not None:
            return reason
    hints, required, names = viser_compat.message_fields(cls)
    keys = set(mapping) - {"type"}
    if not keys <= names:
        return f"a {cls.__name__} with unknown fields"
    if not required <= keys:
        return f"a {cls.__name__} with fields missing"
    for key in keys:
        if not _conforms(mapping[key], hints.get(key, Any)):
            return f"a {cls.__name__} whose {key} has the wrong type"
    return None


_CAMERA_VECTORS = {"wxyz": 4, "position": 3, "look_at": 3, "up_direction": 3}
_CAMERA_SCALARS = ("fov", "near", "far", "image_height", "image_width")


def check_camera(message: Any) -> str | None:
    """Why a ``ViewerCameraMessage`` must be dropped (strings, NaN, wrong lengths), or None."""
    for name, size in _CAMERA_VECTORS.items():
        vector = getattr(message, name, None)
        if not isinstance(vector, (list, tuple)) or len(vector) != size:
            return f"camera {name} is not {size} numbers"
        if not all(_is_number(x) and math.isfinite(x) for x in vector):
            return f"camera {name} is not {size} finite numbers"
    for name in _CAMERA_SCALARS:
        x: Any = getattr(message, name, None)
        if not _is_number(x) or not math.isfinite(x) or abs(x) > 1e9:
            return f"camera {name} is not a finite number"
    return None


def _owns(callback: Any, uuid: object) -> bool:
    """True when ``callback`` is a GUI handler whose GUI has an input with ``uuid``."""
    handles = viser_compat.input_handles(callback)
    return handles is not None and uuid in handles


def _is_press(callback: Any, uuid: object) -> bool:
    """True when the input ``uuid`` is a button or a button group (a click is an event:
    none may replace another)."""
    handles = viser_compat.input_handles(callback)
    handle = handles.get(uuid) if handles is not None and isinstance(uuid, str) else None
    return isinstance(handle, viser.GuiButtonHandle | viser.GuiButtonGroupHandle)


Classify = Callable[[Any], "str | None"]
"""``classify(handshake_headers)``: the presenter credential the headers carry, or None."""


class MessageGuard:
    """Installs the guards on one viser server and knows which clients present.

    Without roles (plain mode, or before the lecture starts) nobody presents.
    ``set_roles(classify, on_input)`` (the lecture) decides each websocket's role
    from its handshake headers. ``on_input(client_id, uuid)`` is told of every
    update a client sends to one of its own controls that passed the checks,
    just before viser applies it (after that client's earlier updates finished;
    one replaced by a newer value of the same control is not applied and not
    told). It runs on the event loop, so it must not block.
    Updates naming a uuid the client does not have are left to viser, which
    ignores them.
    """

    def __init__(self, server: Any) -> None:
        self._server = server
        self._ws = viser_compat.websock_server(server)
        self._classify_headers: Classify | None = None
        self._on_input: Callable[[int, str], None] | None = None
        self._lock = threading.Lock()
        self._presenters: dict[int, str] = {}
        self._paths: dict[int, str] = {}
        self._reports: dict[tuple[int, str], tuple[float, int]] = {}
        self.dropped: dict[str, int] = {}
        """Dropped messages by reason class (for logs and tests)."""
        self.share_url_refusals = 0
        self.lanes = CallbackLanes()
        """Per client, at most ``lanes.cap`` GUI updates whose callbacks are still
        running; newer ones wait, the newest per control kept (app.viser_compat.lanes)."""
        self.installed = False
        self.finite_only = False
        """Drop NaN and infinities too (lecture mode: a dropped message does not touch a
        follower). Off in plain mode, where the app's validation shows a message."""

    # ------------------------------------------------------------------ roles

    def set_roles(
        self, classify: Classify | None, on_input: Callable[[int, str], None] | None = None
    ) -> None:
        """Who presents (from the handshake) and who hears of inputs; re-reads live clients."""
        self._classify_headers = classify
        self._on_input = on_input
        self.finite_only = True
        for client_id in list(self._server.get_clients()):
            self._classify(client_id)

    def is_presenter(self, client_id: int) -> bool:
        """True when ``client_id`` connected with a presenter credential (and keeps it)."""
        with self._lock:
            return client_id in self._presenters

    def presenter_credential(self, client_id: int) -> str | None:
        """The credential (cookie token) a presenter connected with."""
        with self._lock:
            return self._presenters.get(client_id)

    def demote(self, client_id: int) -> None:
        """Take presenter rights from a connected client."""
        with self._lock:
            self._presenters.pop(client_id, None)

    def ws_path(self, client_id: int) -> str | None:
        """The websocket path the client connected with."""
        with self._lock:
            return self._paths.get(client_id)

    def _classify(self, client_id: int) -> None:
        headers = viser_compat.handshake_headers(self._server, client_id)
        path = viser_compat.handshake_path(self._server, client_id)
        classify = self._classify_headers
        credential = classify(headers) if classify is not None and headers is not None else None
        with self._lock:
            self._paths[client_id] = str(path)[:80]
            if credential is not None:
                self._presenters[client_id] = credential
            else:
                self._presenters.pop(client_id, None)

    def forget(self, client_id: int) -> None:
        """Drop what is known about a client that left (nothing is kept per client)."""
        with self._lock:
            self._presenters.pop(client_id, None)
            self._paths.pop(client_id, None)
            for key in [k for k in self._reports if k[0] == client_id]:
                del self._reports[key]
        self.lanes.forget(client_id)

    def known_clients(self) -> int:
        """How many clients the guard holds state for (for leak tests)."""
        with self._lock:
            known = {*self._paths, *(k[0] for k in self._reports)}
        return len(known | self.lanes.clients())

    # ------------------------------------------------------------------ install

    def install(self) -> None:
        """Wrap the handlers of the server and of every present and future connection."""
        if self.installed:
            return
        viser_compat.on_websocket_open(self._server, self._on_connect)
        viser_compat.on_websocket_close(self._server, self._on_disconnect)
        self._wrap_handlers(self._ws, shared=True)
        for client in list(self._server.get_clients().values()):
            self.adopt(client)
        viser_compat.refuse_share_url(self._server, self._refuse)
        self.installed = True

    def adopt(self, client: Any) -> None:
        """Guard a client that connected before ``install`` (harmless if already done)."""
        with self._lock:
            known = client.client_id in self._paths
        if not known:
            self._classify(client.client_id)
        self._wrap_handlers(viser_compat.client_connection(client), shared=False)

    async def _on_connect(self, connection: Any) -> None:
        # Runs on the event loop before the connection's first message is read,
        # after viser registered the client's own GUI handlers on ``connection``.
        self._classify(connection.client_id)
        self._wrap_handlers(connection, shared=False)

    async def _on_disconnect(self, connection: Any) -> None:
        self.forget(connection.client_id)

    def _wrap_handlers(self, interface: Any, *, shared: bool) -> None:
        table = viser_compat.handlers(interface)
        for message_cls, policy, notify, lane in (
            (
                viser_compat.message_class("GuiUpdateMessage"),
                self._gui_update_policy(shared),
                not shared,
                True,
            ),
            (
                viser_compat.message_class("FileTransferStartUpload"),
                self._upload_policy,
                False,
                False,
            ),
            (viser_compat.message_class("ViewerCameraMessage"), _camera_policy, False, False),
        ):
            callbacks = table.get(message_cls)
            if not callbacks:
                continue
            callbacks[:] = [self._wrap(cb, policy, notify, lane) for cb in callbacks]

    def _wrap(
        self,
        callback: Callable[..., Any],
        policy: Callable[..., str | None],
        notify: bool,
        lane: bool = False,
    ) -> Any:
        if getattr(callback, _GUARDED, False):
            return callback
        lane = lane and count_pool_work(callback)

        async def guarded(client_id: int, message: Any) -> None:
            reason = policy(client_id, message, callback)
            if reason is not None:
                self._report(client_id, type(message).__name__, reason)
                return
            owned = _owns(callback, message.uuid) if lane or notify else False
            if lane and owned:
                # At most lanes.cap updates of this client on viser's shared pool;
                # the rest wait, newest value per control (app.viser_compat.lanes).
                # The listener hears of an update when it is applied, after this
                # client's earlier ones finished: a toggle button pressed just before
                # a slider has flipped its flag by then.
                async def job() -> list[Any]:
                    if notify:
                        self._notify(client_id, message.uuid)
                    return await run_counting(callback, client_id, message)

                press = _is_press(callback, message.uuid)
                await self.lanes.offer(client_id, message.uuid, job, press=press)
                return
            if notify and owned:
                self._notify(client_id, message.uuid)
            out = callback(client_id, message)
            if inspect.isawaitable(out):
                await out

        setattr(guarded, _GUARDED, True)
        return guarded

    def _notify(self, client_id: int, uuid: str) -> None:
        listener = self._on_input
        if listener is None:
            return
        try:
            listener(client_id, uuid)
        except Exception:
            log.exception("input listener failed")

    def _gui_update_policy(self, shared: bool) -> Callable[..., str | None]:
        def policy(client_id: int, message: Any, callback: Any) -> str | None:
            reason = check_update(message, finite=self.finite_only)
            if reason is not None:
                return reason
            handles = viser_compat.input_handles(callback)
            handle = handles.get(message.uuid) if handles is not None else None
            if handle is None:
                return None  # not this GUI's: viser ignores it
            if shared and not self.is_presenter(client_id):
                return "students may not change shared controls"
            return check_kind(viser_compat.current_value(handle), message.updates["value"])

        return policy

    def _upload_policy(self, _client_id: int, message: Any, callback: Any) -> str | None:
        from viser import GuiUploadButtonHandle

        handles = viser_compat.input_handles(callback) or {}
        target = handles.get(str(getattr(message, "source_component_uuid", "")))
        if isinstance(target, GuiUploadButtonHandle):
            return None
        return "uploads go only to upload buttons"

    def _report(self, client_id: int, kind: str, reason: str) -> None:
        """Count a drop; log each kind at most once a second per client, with a count."""
        key = reason.split("(")[0].strip()
        now = time.monotonic()
        with self._lock:
            self.dropped[key] = self.dropped.get(key, 0) + 1
            report_key = (client_id, f"{kind}: {key}")
            last, count = self._reports.get(report_key, (-math.inf, 0))
            count += 1
            if now - last < 1.0:
                self._reports[report_key] = (last, count)
                return
            self._reports[report_key] = (now, 0)
        times = "" if count == 1 else f" ({count} times since the last report)"
        log.warning("dropped a %s from client %s: %s%s", kind, client_id, reason, times)

    # ------------------------------------------------------------------ share URL

    def _refuse(self, client_id: int, message: Any) -> None:
        with self._lock:
            self.share_url_refusals += 1
        self._report(client_id, type(message).__name__, "share-URL requests are refused")


def _camera_policy(_client_id: int, message: Any, _callback: Any) -> str | None:
    return check_camera(message)
