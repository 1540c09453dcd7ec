"""Websocket guards for a server that a whole room connects to.

viser trusts what a browser sends. Every incoming message is dispatched both to
the server-level handlers (the shared ``server.gui``) and to the sending client's
own handlers (its ``client.gui``), and the GUI handler sets *every* key of a
``GuiUpdateMessage`` on the handle, so a hand-made message can replace internal
fields such as ``update_cb`` (the callback list). The guard installed here:

- wraps every ``GuiUpdateMessage`` handler (server level, and each connection's
  own, before that connection's first message is read) with ``check_update``:
  only ``{"value": ...}`` updates pass, and a value must be a finite number, a
  bool, a short string, ``None``, or a short flat list of those;
- drops every update of a *shared* (``server.gui``) handle that does not come
  from a presenter, so no student can reach anything another browser shows;
- drops file uploads aimed at anything but an upload button of the sender's GUI;
- refuses share-URL requests (viser's handler would open a public tunnel).

A message naming another client's handle uuid needs no code here: it is looked up
in the sender's own GUI and ignored by viser (tests/test_lecture_security.py
checks that it stays so). Dropped messages are counted and logged at most once a
second per client. Roles are decided when the websocket opens, from its path
(``keys.key_matches``).
"""

from __future__ import annotations

import inspect
import logging
import math
import threading
import time
from collections.abc import Callable
from typing import Any

from viser import _messages
from viser.infra import WebsockClientConnection

from app.lecture.keys import key_matches

__all__ = ["MAX_TEXT_LENGTH", "MessageGuard", "check_update", "check_value"]

log = logging.getLogger(__name__)

MAX_TEXT_LENGTH = 10_000
"""Longest string a GUI value may carry (a text box), in characters."""

MAX_ITEMS = 64
"""Longest list a GUI value may carry (vector and colour inputs have 2-4)."""

_GUARDED = "_rdl_guarded"


def check_value(value: Any) -> str | None:
    """Why ``value`` may not become a GUI value, or None when it may."""
    if value is None or isinstance(value, bool):
        return None
    if isinstance(value, int):
        return None if abs(value) <= 2**53 else f"integer {value} is out of range"
    if isinstance(value, float):
        return None if math.isfinite(value) else f"value {value!r} is not finite"
    if isinstance(value, str):
        n = len(value)
        return None if n <= MAX_TEXT_LENGTH else f"text of {n} characters is too long"
    if isinstance(value, (list, tuple)):
        if len(value) > MAX_ITEMS:
            return f"list of {len(value)} items is too long"
        for item in value:
            if isinstance(item, (list, tuple, dict)):
                return "nested lists are not GUI values"
            reason = check_value(item)
            if reason is not None:
                return reason
        return None
    return f"a {type(value).__name__} is not a GUI value"


def check_update(message: Any) -> str | None:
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
    return check_value(updates["value"])


def _owns(callback: Any, uuid: object) -> bool:
    """True when ``callback`` is a GUI handler whose GUI has an input with ``uuid``."""
    handles = getattr(getattr(callback, "__self__", None), "_gui_input_handle_from_uuid", None)
    return isinstance(handles, dict) and uuid in handles


class MessageGuard:
    """Installs the guards on one viser server and knows which clients present.

    ``key`` is the presenter key (see app.lecture.keys); None means nobody is a
    presenter. ``is_presenter(client_id)`` is decided when the websocket opens.
    ``on_input(client_id, uuid)`` is told of every update a client sends to one of
    its own controls that passed the checks, before viser applies it (it runs on
    the event loop, so it must not block). Updates naming a uuid the client does not
    have are left to viser, which ignores them.
    """

    def __init__(
        self,
        server: Any,
        key: str | None,
        *,
        on_input: Callable[[int, str], None] | None = None,
    ) -> None:
        self._server = server
        self._on_input = on_input
        self._ws = server._websock_server
        self._key = key
        self._lock = threading.Lock()
        self._presenters: set[int] = set()
        self._paths: dict[int, str] = {}
        self._last_report: dict[int, float] = {}
        self.dropped: dict[str, int] = {}
        """Dropped messages by reason class (for logs and tests)."""
        self.share_url_refusals = 0

    # ------------------------------------------------------------------ roles

    def is_presenter(self, client_id: int) -> bool:
        """True when ``client_id`` connected with the presenter key."""
        with self._lock:
            return client_id in self._presenters

    def ws_path(self, client_id: int) -> str | None:
        """The websocket path the client connected with (the key replaced by <key>)."""
        with self._lock:
            return self._paths.get(client_id)

    def _classify(self, client_id: int) -> None:
        connection = self._ws._live_connections.get(client_id)
        request = getattr(connection, "request", None)
        path = getattr(request, "path", None)
        presenter = self._key is not None and key_matches(path, self._key)
        shown = "/presenter/<key>" if presenter else str(path)[:80]
        with self._lock:
            self._paths[client_id] = shown
            if presenter:
                self._presenters.add(client_id)
        if not presenter and isinstance(path, str) and path.startswith("/presenter"):
            log.warning("client %s offered a wrong presenter key; it joins as a student", client_id)

    def forget(self, client_id: int) -> None:
        """Drop what is known about a client that left."""
        with self._lock:
            self._presenters.discard(client_id)
            self._paths.pop(client_id, None)
            self._last_report.pop(client_id, None)

    # ------------------------------------------------------------------ install

    def install(self) -> None:
        """Wrap the handlers of the server and of every present and future connection."""
        self._ws.on_client_connect(self._on_connect)
        self._ws.on_client_disconnect(self._on_disconnect)
        self._wrap_handlers(self._ws, shared=True)
        for client in list(self._server.get_clients().values()):
            self.adopt(client)
        self._refuse_share_url()

    def adopt(self, client: Any) -> None:
        """Guard a client that connected before ``install`` (harmless if already done)."""
        with self._lock:
            known = client.client_id in self._paths
        if not known:
            self._classify(client.client_id)
        self._wrap_handlers(client._websock_connection, shared=False)

    async def _on_connect(self, connection: WebsockClientConnection) -> None:
        # Runs on the event loop before the connection's first message is read,
        # after viser registered the client's own GUI handlers on ``connection``.
        self._classify(connection.client_id)
        self._wrap_handlers(connection, shared=False)

    async def _on_disconnect(self, connection: WebsockClientConnection) -> None:
        self.forget(connection.client_id)

    def _wrap_handlers(self, interface: Any, *, shared: bool) -> None:
        handlers = interface._incoming_handlers
        for message_cls, policy, notify in (
            (_messages.GuiUpdateMessage, self._gui_update_policy(shared), not shared),
            (_messages.FileTransferStartUpload, self._upload_policy, False),
        ):
            callbacks = handlers.get(message_cls)
            if not callbacks:
                continue
            callbacks[:] = [self._wrap(cb, policy, notify) for cb in callbacks]

    def _wrap(
        self, callback: Callable[..., Any], policy: Callable[..., str | None], notify: bool
    ) -> Any:
        if getattr(callback, _GUARDED, False):
            return callback

        async def guarded(client_id: int, message: Any) -> None:
            reason = policy(client_id, message, callback)
            if reason is not None:
                self._report(client_id, type(message).__name__, reason)
                return
            if notify and self._on_input is not None and _owns(callback, message.uuid):
                try:
                    self._on_input(client_id, message.uuid)
                except Exception:
                    log.exception("input listener failed")
            out = callback(client_id, message)
            if inspect.isawaitable(out):
                await out

        setattr(guarded, _GUARDED, True)
        return guarded

    def _gui_update_policy(self, shared: bool) -> Callable[..., str | None]:
        def policy(client_id: int, message: Any, callback: Any) -> str | None:
            reason = check_update(message)
            if reason is not None:
                return reason
            if shared and _owns(callback, message.uuid) and not self.is_presenter(client_id):
                return "students may not change shared controls"
            return None

        return policy

    def _upload_policy(self, _client_id: int, message: Any, callback: Any) -> str | None:
        from viser import GuiUploadButtonHandle

        gui_api = getattr(callback, "__self__", None)
        handles = getattr(gui_api, "_gui_input_handle_from_uuid", {})
        target = handles.get(getattr(message, "source_component_uuid", None))
        if isinstance(target, GuiUploadButtonHandle):
            return None
        return "uploads go only to upload buttons"

    def _report(self, client_id: int, kind: str, reason: str) -> None:
        key = reason.split("(")[0].strip()
        now = time.monotonic()
        with self._lock:
            self.dropped[key] = self.dropped.get(key, 0) + 1
            last = self._last_report.get(client_id, -math.inf)
            if now - last < 1.0:
                return
            self._last_report[client_id] = now
        log.warning("dropped a %s from client %s: %s", kind, client_id, reason)

    # ------------------------------------------------------------------ share URL

    def _refuse_share_url(self) -> None:
        ws = self._ws
        for message_cls in (_messages.ShareUrlRequest, _messages.ShareUrlDisconnect):
            ws._incoming_handlers.pop(message_cls, None)
            ws.register_handler(message_cls, self._refuse)

    def _refuse(self, client_id: int, message: Any) -> None:
        with self._lock:
            self.share_url_refusals += 1
        log.warning("refused a %s from client %s", type(message).__name__, client_id)
