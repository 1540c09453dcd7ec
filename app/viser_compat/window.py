"""One client's changes sent as one pre-encoded window (the lecture's follower updates).

viser delivers what a session queues through the client's message buffer: each message
is pushed (redundancy keys, indices, a wake-up of the event loop), and the loop's
producer later pops it, serializes it field by field against its type hints,
compresses the window and writes it to the socket. For one follower update that
machinery costs as much as the drawing itself, and the lecture pays it once per
follower per presenter move (docs/lecture.md, "Scale"). When the mirror redraws a
follower it already knows the whole window, so:

- ``captured(client)`` collects the messages the views queue for that client;
- ``send_window(client, messages)`` encodes them, in viser 1.1.1's wire format, on the
  calling thread, and asks the event loop only to write the bytes.

The order of messages is kept. The window is written directly only when nothing
queued earlier for the client still waits in viser's buffer; that check and the
scheduling of the write happen under the buffer's lock, and the event loop runs
callbacks in the order they were scheduled, so anything queued later is written after
the window. Otherwise, and when the client's socket is backed up, the messages join
viser's buffer behind the earlier ones (viser then coalesces repeated updates for a
slow client). Messages fed to viser's recorders (``.viser`` files) are not recorded;
the app records nothing.

This reads internals of viser and websockets, which is why pyproject.toml pins both;
tests/test_views_window.py checks the bytes against viser's own producer. With
another viser version (``app.viser_compat.TESTED``) nothing is captured: every
message takes viser's own path, which is slower for a lecture but the same on screen.
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time
from collections.abc import Iterator, Sequence
from typing import Any, cast

import msgspec
import numpy as np
import zstandard
from viser.infra._messages import wire_field_names
from websockets.protocol import State

from app.viser_compat import TESTED

__all__ = ["BACKLOG_LIMIT_BYTES", "captured", "encode_window", "has_unsent", "send_window"]

log = logging.getLogger(__name__)

ZSTD_LEVEL = 3
"""zstd level of a pre-encoded window: about 35% fewer bytes than viser's level 1 on a
playback frame of HTML panels, for some 20 µs more per window."""
BACKLOG_LIMIT_BYTES = 256 * 1024
"""A client whose socket holds more unsent bytes than this takes viser's own path."""

_PADDING = tuple(b"\x00" * n for n in range(8))
_FIELDS: dict[type, tuple[str, ...]] = {}
_local = threading.local()


class _NotPlain(Exception):
    """A value the quick serializer leaves to viser's (numpy scalars, lists, ...)."""


def _plain(value: Any, buffers: list[memoryview]) -> Any:
    kind = type(value)
    if kind is str or kind is float or kind is int or kind is bool or value is None:
        return value
    if kind is tuple:
        return tuple(_plain(v, buffers) for v in value)
    if kind is dict:
        return {k: _plain(v, buffers) for k, v in value.items()}
    if kind is np.ndarray:
        data = value.data if value.flags.c_contiguous else value.copy().data
        buffers.append(data)
        return {"__binary_index": len(buffers) - 1, "dtype": value.dtype.str}
    raise _NotPlain


def _as_dict(message: Any, buffers: list[memoryview]) -> dict[str, Any]:
    """The dict viser's ``Message.as_serializable_dict(buffers)`` makes, for plain values
    without its per-field type-hint walk; anything else goes through viser's."""
    kind = type(message)
    names = _FIELDS.get(kind)
    if names is None:
        names = _FIELDS[kind] = wire_field_names(cast(Any, kind))
    mark = len(buffers)
    try:
        out = {name: _plain(getattr(message, name), buffers) for name in names}
    except _NotPlain:
        del buffers[mark:]
        return dict(message.as_serializable_dict(buffers))
    out["type"] = kind.__name__
    return out


def encode_window(messages: Sequence[Any]) -> bytes:
    """``messages`` as one websocket frame payload, laid out as viser 1.1.1 sends a window.

    Layout: decompressed and compressed length of the msgpack part (8 bytes each,
    little-endian), the zstd-compressed msgpack of ``{"messages", "timestampSec",
    "binaryBufferLengths"}``, then the numpy buffers, each at an 8-byte boundary.
    """
    compressor = getattr(_local, "compressor", None)
    if compressor is None:  # a ZstdCompressor must not be shared between threads
        compressor = _local.compressor = zstandard.ZstdCompressor(level=ZSTD_LEVEL)
    buffers: list[memoryview] = []
    dicts = tuple(_as_dict(m, buffers) for m in messages)
    inner = msgspec.msgpack.encode(
        {
            "messages": dicts,
            "timestampSec": time.perf_counter(),
            "binaryBufferLengths": tuple(b.nbytes for b in buffers),
        }
    )
    compressed = compressor.compress(inner)
    parts: list[bytes | memoryview] = [
        len(inner).to_bytes(8, "little"),
        len(compressed).to_bytes(8, "little"),
        compressed,
    ]
    offset = 16 + len(compressed)
    for buffer in buffers:
        pad = -offset % 8
        if pad:
            parts.append(_PADDING[pad])
            offset += pad
        parts.append(buffer)
        offset += buffer.nbytes
    return b"".join(parts)


@contextlib.contextmanager
def captured(client: Any) -> Iterator[list[Any] | None]:
    """Collect, instead of queueing, every message sent to ``client`` inside the block.

    Yields the list (None when ``client`` is not a live viser client, e.g. a test's
    stand-in; then nothing is collected). Messages queued by other threads meanwhile
    are collected too, so they still go out in order. Pass the list to
    ``send_window`` afterwards, or the messages are lost.
    """
    connection = getattr(client, "_websock_connection", None)
    if not TESTED or connection is None or not hasattr(connection, "get_message_buffer"):
        yield None
        return
    messages: list[Any] = []
    connection.queue_message = messages.append  # shadows the method on this instance
    try:
        yield messages
    finally:
        del connection.queue_message


def send_window(client: Any, messages: list[Any]) -> threading.Event:
    """Send ``messages`` (collected by ``captured``) to ``client``, in order.

    Returns an event that is set once the window has been written to the socket, or
    has been handed to viser's buffer (see the module docstring for which and why).
    """
    done = threading.Event()
    connection = client._websock_connection
    buffer = connection.get_message_buffer()
    if not messages or buffer.done:
        done.set()
        return done
    server = client._viser_server._websock_server
    client_id = connection.client_id
    socket = server._live_connections.get(client_id)
    payload = encode_window(messages) if socket is not None and not _backed_up(socket) else None
    if payload is not None:
        loop = server._background_event_loop
        with buffer.buffer_lock:
            if not buffer.message_from_id and buffer.atomic_counter == 0:
                try:
                    loop.call_soon_threadsafe(_write, socket, payload, done)
                    return done
                except RuntimeError:  # the event loop has closed: the server stopped
                    done.set()
                    return done
    for message in messages:  # earlier messages still wait: queue behind them
        buffer.push(message)
    buffer.flush()
    done.set()
    return done


def _backed_up(socket: Any) -> bool:
    try:
        return bool(socket.paused) or socket.transport.get_write_buffer_size() > (
            BACKLOG_LIMIT_BYTES
        )
    except AttributeError:
        return True  # not the connection type this module knows: take viser's path


def _write(socket: Any, payload: bytes, done: threading.Event) -> None:
    """On the event loop: write ``payload`` as one binary frame, now (not in a task,
    which would run after callbacks scheduled later and so could reorder them)."""
    try:
        if socket.protocol.state is not State.OPEN:
            return  # closing: the browser has gone
        if getattr(socket, "send_in_progress", None) is not None:
            # A fragmented message is being sent (viser never fragments); wait for it.
            socket.loop.create_task(socket.send(payload))
            return
        socket.protocol.send_binary(payload)
        socket.send_data()
    except Exception:  # a broken socket: websockets notices and closes the connection
        log.debug("writing a follower window failed", exc_info=True)
        with contextlib.suppress(Exception):
            socket.transport.abort()
    finally:
        done.set()


def has_unsent(client: Any) -> bool:
    """True while messages queued for ``client`` have not been sent yet (viser's
    per-client buffer drops each message once its window goes out)."""
    try:
        buffer = client._websock_connection.get_message_buffer()
        return bool(buffer.message_from_id)
    except AttributeError:  # a stand-in client (tests) or another viser version
        return False
