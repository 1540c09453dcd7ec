"""Everything this app does below viser's public API, in one place.

viser 1.1.1 has no public hooks for what a classroom server needs: a look at each
HTTP request and websocket handshake (Host and Origin checks, the presenter's key
exchange, a per-connection message rate limit), the handler lists of incoming
messages (the message guard), the handshake request of a live client (its cookie),
closing one client's connection, and knowing when a GUI update's callbacks on
viser's shared thread pool have finished (app.viser_compat.lanes, the per-client
cap on them). Views read a few things viser keeps but does not show: a scene
node's current props (``node_props``, ``node_removed``), a scene's node handles by
name (``scene_handles``) and a tab group's panel order (``tab_group_order``); each
of those falls back to "unknown" rather than fail. This package reaches those
internals, and nothing else in the app does (tests/test_viser_compat_boundary.py
reads every other module): ``wire`` (quick writes) and ``window`` (pre-encoded
windows) hold the outgoing-message internals, ``keys`` keeps the camera's
arrow keys away from focused controls in the page, and ``colour`` gives line nodes
the colours that the pinned client shows as the palette's (it tone-maps them).

Version policy: the code was written and tested against viser ``VISER_VERSION``
(pyproject.toml pins it). With another version, ``missing()`` lists the internals
that are not where they were; if any is missing the server refuses to start with a
message naming it (``ViserCompatError``), because a guard that silently did
nothing would put an unguarded server in front of a class. If none is missing the
server starts and logs a warning that the version was not the one tested.
The fallback for a lecturer is to install the pinned version:
``pip install viser==1.1.1``.
"""

from __future__ import annotations

import asyncio
import contextlib
import io
import logging
import threading
from collections.abc import Awaitable, Callable
from typing import Any

import viser

__all__ = [
    "TESTED",
    "VISER_VERSION",
    "Gate",
    "ViserCompatError",
    "client_connection",
    "close_client",
    "current_value",
    "handle_uuid",
    "handlers",
    "handshake_headers",
    "handshake_path",
    "input_handles",
    "limit_recv",
    "live_connection",
    "message_class",
    "message_fields",
    "message_type",
    "missing",
    "node_props",
    "node_removed",
    "on_websocket_close",
    "on_websocket_open",
    "refuse_share_url",
    "scene_handles",
    "start_viser",
    "tab_group_order",
    "websock_server",
]

log = logging.getLogger(__name__)

VISER_VERSION = "1.1.1"
"""The viser version these hooks were written and tested against."""
TESTED = viser.__version__ == VISER_VERSION
"""True with that version. Otherwise the guards still start if every internal they
need is found (``missing()``), and the quick writes and pre-encoded windows
(``wire``, ``window``) fall back to viser's public path."""

Gate = Callable[[Any, Any, Callable[[Any, Any], Any] | None], Any]
"""``gate(connection, request, viser_handler)``: websockets' ``process_request``
with viser's own handler (static files) as the third argument. Return a
``websockets.http11.Response`` to answer, or ``viser_handler(connection, request)``
(None lets a websocket handshake go on)."""

_START_LOCK = threading.Lock()


class ViserCompatError(RuntimeError):
    """A viser internal the server's guards need is missing: the server must not start."""


def _fix() -> str:
    return (
        f"this app's guards were written for viser {VISER_VERSION} "
        f"(installed: {viser.__version__}); install it with: pip install viser=={VISER_VERSION}"
    )


def missing() -> list[str]:
    """The internals this module needs that the installed viser/websockets lack."""
    found: list[str] = []
    try:
        import websockets.asyncio.server as ws_server
        from websockets.http11 import Response  # noqa: F401
    except ImportError as exc:
        return [f"websockets.asyncio.server ({exc})"]
    from viser import _messages, infra

    if not isinstance(getattr(ws_server, "serve", None), type):
        found.append("websockets.asyncio.server.serve (a class)")
    for cls, names in (
        (
            infra.WebsockServer,
            ("_handle_incoming_message", "on_client_connect", "register_handler"),
        ),
        (infra.WebsockClientConnection, ("_handle_incoming_message", "register_handler")),
    ):
        for name in names:
            if not hasattr(cls, name):
                found.append(f"{cls.__name__}.{name}")
    for name in (
        "GuiUpdateMessage",
        "FileTransferStartUpload",
        "ShareUrlRequest",
        "ShareUrlDisconnect",
        "ViewerCameraMessage",
    ):
        if not hasattr(_messages, name):
            found.append(f"viser._messages.{name}")
    return found


def _require(condition: bool, what: str) -> None:
    if not condition:
        raise ViserCompatError(f"viser internal {what} is missing: {_fix()}")


def start_viser(host: str, port: int, gate: Gate) -> viser.ViserServer:
    """Start a viser server whose every HTTP request and websocket handshake passes ``gate``.

    viser passes its static-file handler to ``websockets.asyncio.server.serve`` as
    ``process_request``; while this server starts, ``serve`` is replaced (under a
    lock, and put back before returning) by a subclass that puts ``gate`` in front
    of it. Raises ViserCompatError (after stopping the server) if the gate was not
    installed, and OSError as viser does when the address cannot be bound.
    """
    gaps = missing()
    if gaps:
        raise ViserCompatError(f"viser internals missing: {', '.join(gaps)}; {_fix()}")
    if viser.__version__ != VISER_VERSION:
        log.warning(
            "viser %s is installed; the guards were tested with %s",
            viser.__version__,
            VISER_VERSION,
        )
    import websockets.asyncio.server as ws_server

    original = ws_server.serve
    installed: list[bool] = []

    class _GatedServe(original):  # type: ignore[misc, valid-type]
        def __init__(self, *args: Any, process_request: Any = None, **kwargs: Any) -> None:
            inner = process_request

            def gated(connection: Any, request: Any) -> Any:
                return gate(connection, request, inner)

            installed.append(True)
            super().__init__(*args, process_request=gated, **kwargs)

    with _START_LOCK:
        ws_server.serve = _GatedServe  # type: ignore[misc]
        try:
            with contextlib.redirect_stdout(io.StringIO()):  # viser prints its own banner
                server = viser.ViserServer(host=host, port=port, verbose=False)
        finally:
            ws_server.serve = original  # type: ignore[misc]
    if not installed or not hasattr(server, "_websock_server"):
        with contextlib.redirect_stdout(io.StringIO()):
            server.stop()
        raise ViserCompatError(f"could not put the request gate in front of viser: {_fix()}")
    return server


def websock_server(server: viser.ViserServer) -> Any:
    """viser's infra.WebsockServer behind ``server`` (its message dispatch)."""
    ws = getattr(server, "_websock_server", None)
    _require(ws is not None and hasattr(ws, "_incoming_handlers"), "ViserServer._websock_server")
    return ws


def handlers(interface: Any) -> dict[Any, list[Callable[..., Any]]]:
    """The mutable map of message class -> handler list of a server or a connection."""
    table = getattr(interface, "_incoming_handlers", None)
    if not isinstance(table, dict):
        raise ViserCompatError(
            f"viser internal {type(interface).__name__}._incoming_handlers is missing: {_fix()}"
        )
    return table


def input_handles(callback: Any) -> dict[str, Any] | None:
    """For a GUI handler (a bound method of viser's GuiApi), its uuid -> input handle map."""
    table = getattr(getattr(callback, "__self__", None), "_gui_input_handle_from_uuid", None)
    return table if isinstance(table, dict) else None


def handle_uuid(handle: Any) -> str:
    """The uuid viser gave a GUI handle (what its update messages name)."""
    return str(handle._impl.uuid)


def node_props(handle: Any) -> Any:
    """A scene node handle's props as viser keeps them (None when not laid out so)."""
    return getattr(getattr(handle, "_impl", None), "props", None)


def node_removed(handle: Any) -> bool:
    """True once a scene node handle's node has been removed."""
    return bool(getattr(getattr(handle, "_impl", None), "removed", False))


def scene_handles(scene: Any) -> dict[str, Any]:
    """A scene's live node handles by node name ({} when viser keeps none so)."""
    table = getattr(scene, "_handle_from_node_name", None)
    return table if isinstance(table, dict) else {}


def tab_group_order(group: Any) -> float | None:
    """The panel order viser gave a tab group (None when it keeps none)."""
    order = getattr(getattr(group, "_impl", None), "order", None)
    return float(order) if isinstance(order, (int, float)) else None


def client_connection(client: Any) -> Any:
    """The websocket connection object behind a client handle."""
    connection = getattr(client, "_websock_connection", None)
    _require(connection is not None, "ClientHandle._websock_connection")
    return connection


def live_connection(server: viser.ViserServer, client_id: int) -> Any:
    """A live client's websocket connection, or None if it left."""
    live = getattr(websock_server(server), "_live_connections", None)
    _require(isinstance(live, dict), "WebsockServer._live_connections")
    return live.get(client_id)  # type: ignore[union-attr]


def message_class(name: str) -> type:
    """One of viser's message classes, by name (``missing()`` checks they exist)."""
    from viser import _messages

    cls = getattr(_messages, name)
    assert isinstance(cls, type)
    return cls


def current_value(handle: Any) -> Any:
    """The value a GUI input handle holds now (what viser casts an update to)."""
    impl = getattr(handle, "_impl", None)
    return getattr(impl, "value", None) if impl is not None else getattr(handle, "value", None)


def on_websocket_open(
    server: viser.ViserServer, callback: Callable[[Any], Awaitable[None]]
) -> None:
    """Run ``await callback(connection)`` for each new websocket, on the event loop,
    after viser registered the connection's own handlers and before its first
    message is read."""
    ws = websock_server(server)
    _require(
        isinstance(getattr(ws, "_client_connect_cb", None), list),
        "WebsockServer._client_connect_cb",
    )
    ws.on_client_connect(callback)


def on_websocket_close(
    server: viser.ViserServer, callback: Callable[[Any], Awaitable[None]]
) -> None:
    """Run ``await callback(connection)`` when a websocket has closed."""
    websock_server(server).on_client_disconnect(callback)


def handshake_headers(server: viser.ViserServer, client_id: int) -> Any:
    """The HTTP headers of a live client's websocket handshake, or None if it left."""
    live = getattr(websock_server(server), "_live_connections", None)
    _require(isinstance(live, dict), "WebsockServer._live_connections")
    connection = live.get(client_id)  # type: ignore[union-attr]
    request = getattr(connection, "request", None)
    return getattr(request, "headers", None)


def handshake_path(server: viser.ViserServer, client_id: int) -> str | None:
    """The path a live client's websocket was opened with."""
    live = getattr(websock_server(server), "_live_connections", {})
    request = getattr(live.get(client_id), "request", None)
    path = getattr(request, "path", None)
    return path if isinstance(path, str) else None


def close_client(server: viser.ViserServer, client_id: int, reason: str = "") -> bool:
    """Close one client's websocket (its browser reconnects as a new client)."""
    ws = websock_server(server)
    loop = getattr(ws, "_background_event_loop", None)
    connection = getattr(ws, "_live_connections", {}).get(client_id)
    if loop is None or connection is None:
        return False
    asyncio.run_coroutine_threadsafe(connection.close(1008, reason[:100]), loop)
    return True


def limit_recv(connection: Any, admit: Callable[[Any], bool | None]) -> None:
    """Make viser's reader skip every frame of ``connection`` that ``admit`` refuses.

    viser's consumer loop calls ``connection.recv()`` and decodes what it returns;
    the wrapper asks ``admit(frame)`` first (before any decoding), so a refused
    frame costs no msgpack decode, no task and no handler call. ``admit`` returning
    None closes the connection (policy violation, 1008); viser then sees it closed.
    """
    recv = getattr(connection, "recv", None)
    _require(callable(recv), "websockets ServerConnection.recv")

    async def admitted_recv(*args: Any, **kwargs: Any) -> Any:
        while True:
            frame = await recv(*args, **kwargs)  # type: ignore[misc]
            verdict = admit(frame)
            if verdict:
                return frame
            if verdict is None:
                await connection.close(1008, "too many messages")

    connection.recv = admitted_recv


def message_type(name: str) -> type | None:
    """The viser message class a frame's ``"type"`` names, or None."""
    from viser.infra._messages import Message

    table = Message._subclass_from_type_string()
    found = table.get(name) if isinstance(name, str) else None
    return found if isinstance(found, type) else None


_FIELDS: dict[type, tuple[dict[str, Any], frozenset[str], frozenset[str]]] = {}


def message_fields(cls: type) -> tuple[dict[str, Any], frozenset[str], frozenset[str]]:
    """(type hints, required field names, all wire field names) of a message class,
    as viser's decoder uses them (``_from_serializable_dict``)."""
    cached = _FIELDS.get(cls)
    if cached is not None:
        return cached
    import dataclasses

    from viser.infra._messages import get_type_hints_cached, wire_field_names

    hints = dict(get_type_hints_cached(cls))
    names = frozenset(wire_field_names(cls))
    required = frozenset(
        f.name
        for f in dataclasses.fields(cls)
        if f.init and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    )
    _FIELDS[cls] = (hints, required, names)
    return _FIELDS[cls]


def refuse_share_url(server: viser.ViserServer, refuse: Callable[[int, Any], None]) -> None:
    """Replace viser's share-URL handlers (which would open a public tunnel) by ``refuse``."""
    from viser import _messages

    ws = websock_server(server)
    table = handlers(ws)
    for message_cls in (_messages.ShareUrlRequest, _messages.ShareUrlDisconnect):
        table.pop(message_cls, None)
        ws.register_handler(message_cls, refuse)
