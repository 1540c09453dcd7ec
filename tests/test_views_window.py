"""app.viser_compat.window: one pre-encoded window per follower update.

The bytes are compared with what viser's own producer sends for the same messages,
and real raw websocket clients check that the window arrives, in order, on both of
its paths (written directly, or queued behind earlier messages).
"""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import Iterator
from typing import Any

import msgspec
import numpy as np
import pytest
import zstandard
from browser_support import RawViserClient
from viser import _messages
from viser.infra._async_message_buffer import AsyncMessageBuffer
from viser.infra._infra import _message_producer

from app.config import AppConfig
from app.server import LabApp, start
from app.session import Session
from app.viser_compat import window


@pytest.fixture(scope="module")
def lab() -> Iterator[LabApp]:
    app = start(AppConfig(host="127.0.0.1", port=0, verbose=False, features=()))
    try:
        app.wait_ready()
        yield app
    finally:
        app.stop()


@pytest.fixture
def connected(lab: LabApp) -> Iterator[tuple[RawViserClient, Session]]:
    before = set(lab.sessions)
    client = RawViserClient(lab.url)
    try:
        deadline = time.monotonic() + 30
        while not set(lab.sessions) - before:
            assert time.monotonic() < deadline, "no session was created"
            time.sleep(0.02)
        session = lab.sessions[(set(lab.sessions) - before).pop()]
        client.wait_for(lambda: bool(client.html_containing('data-testid="tau2-total"')), 30)
        assert session.wait_sent(10.0)
        yield client, session
    finally:
        client.close()


def decode(payload: bytes) -> tuple[dict[str, Any], list[bytes]]:
    """A window's msgpack part (without its timestamp) and its binary buffers."""
    size = int.from_bytes(payload[0:8], "little")
    compressed = int.from_bytes(payload[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(
        payload[16 : 16 + compressed], max_output_size=size
    )
    body = msgspec.msgpack.decode(inner)
    offset = 16 + compressed
    buffers = []
    for length in body["binaryBufferLengths"]:
        assert offset % 8 == 0 or payload[offset : offset + (-offset % 8)].strip(b"\0") == b""
        offset += -offset % 8
        buffers.append(payload[offset : offset + length])
        offset += length
    assert offset == len(payload)
    assert isinstance(body.pop("timestampSec"), float)
    return body, buffers


def viser_window(messages: list[Any]) -> bytes:
    """What viser's producer writes to the socket for ``messages`` (one window)."""

    async def run() -> bytes:
        buffer = AsyncMessageBuffer(asyncio.get_running_loop(), persistent_messages=False)
        for message in messages:
            buffer.push(message)
        sent: list[bytes] = []

        class Socket:
            async def send(self, data: bytes) -> None:
                sent.append(data)
                buffer.set_done()

        await asyncio.wait_for(_message_producer(Socket(), buffer, 0), 10)  # type: ignore[arg-type]
        assert len(sent) == 1
        return sent[0]

    # On a thread of its own: the browser tests' Playwright leaves an event loop
    # running on the main thread, and asyncio.run() refuses to nest.
    out: list[bytes] = []
    worker = threading.Thread(target=lambda: out.append(asyncio.run(run())))
    worker.start()
    worker.join(20)
    assert out, "viser's producer sent nothing"
    return out[0]


def test_a_window_is_the_bytes_viser_would_send(connected: tuple[RawViserClient, Session]) -> None:
    _, session = connected
    state = session.state
    with window.captured(session.client) as messages:
        assert messages is not None
        # A redraw: poses, label text, slider values, HTML (the angle arcs turn as fixed
        # pieces now, so a redraw carries no line points of its own).
        session.set_state(state.replace(q=(0.4, -1.1), qd=(0.7, 0.2)))
        # Values the quick serializer hands to viser's: numpy scalars, a dataclass (a
        # new element's props), a strided numpy array, nested tuples.
        session.gui.add_html("<b>new</b>")
        messages.append(_messages.GuiUpdateMessage("some-uuid", {"value": np.float64(0.5)}))
        strided = np.arange(36, dtype=np.float32).reshape(6, 2, 3)[::2]
        messages.append(_messages.SceneNodeUpdateMessage("/x", {"points": strided}))
        points = np.linspace(0.0, 1.0, 12, dtype=np.float32).reshape(2, 2, 3)
        messages.append(_messages.SceneNodeUpdateMessage("/w", {"points": points}))
        messages.append(_messages.SetPositionMessage("/y", (1, 2.5, np.float32(3.0))))
    kinds = {type(m).__name__ for m in messages}
    assert {"SetOrientationMessage", "SceneNodeUpdateMessage", "GuiUpdateMessage"} <= kinds
    assert "GuiHtmlMessage" in kinds
    ours, our_buffers = decode(window.encode_window(messages))
    theirs, their_buffers = decode(viser_window(messages))
    assert ours == theirs
    assert our_buffers == their_buffers
    assert len(our_buffers) >= 2  # the line points and the strided array
    window.send_window(session.client, messages[:-4]).wait(5)  # keep the browser in step


def _counter(session: Session) -> int:
    return int(session.client._websock_connection.get_message_buffer().message_counter)


def test_a_window_goes_straight_to_the_socket_and_arrives(
    connected: tuple[RawViserClient, Session],
) -> None:
    client, session = connected
    before = _counter(session)
    with session.one_window():
        session.update(q=(0.3, 0.9))
        assert not session.has_unsent()  # collected, not queued
    assert session.wait_sent(5.0)
    assert _counter(session) == before  # nothing went through viser's buffer
    client.wait_for(lambda: bool(client.html_containing('data-q="[0.3, 0.9]"')))


def test_a_window_waits_behind_earlier_messages(connected: tuple[RawViserClient, Session]) -> None:
    client, session = connected
    marker = session.gui.add_html("before")
    assert session.wait_sent(5.0)
    with session.client.atomic():  # held back: queued, not sent
        marker.content = "queued first"
        before = _counter(session)
        with session.one_window():
            session.update(q=(-0.2, 0.6))
        assert _counter(session) > before  # queued behind the marker
        assert session.has_unsent()
    assert session.wait_sent(5.0)
    client.wait_for(lambda: bool(client.html_containing('data-q="[-0.2, 0.6]"')))
    order = [
        i
        for i, m in enumerate(client.messages)
        if m.get("updates", {}).get("content") == "queued first"
        or 'data-q="[-0.2, 0.6]"' in str(m.get("updates", {}).get("content", ""))
    ]
    first = client.messages[order[0]]["updates"]["content"]
    assert first == "queued first" and len(order) == 2


def test_a_backed_up_socket_takes_viser_path(
    connected: tuple[RawViserClient, Session], monkeypatch: pytest.MonkeyPatch
) -> None:
    client, session = connected
    monkeypatch.setattr(window, "BACKLOG_LIMIT_BYTES", -1)  # every socket counts as slow
    before = _counter(session)
    with session.one_window():
        session.update(q=(0.15, -0.35))
    assert _counter(session) > before
    assert session.wait_sent(5.0)
    client.wait_for(lambda: bool(client.html_containing('data-q="[0.15, -0.35]"')))


def test_nested_windows_send_once(connected: tuple[RawViserClient, Session]) -> None:
    client, session = connected
    with session.one_window():
        session.update(q=(0.5, 0.5))
        with session.one_window():
            session.update(q=(0.55, 0.5))
        assert not session.has_unsent()
    assert session.wait_sent(5.0)
    client.wait_for(lambda: bool(client.html_containing('data-q="[0.55, 0.5]"')))


def test_what_was_drawn_before_an_error_still_goes_out(
    connected: tuple[RawViserClient, Session],
) -> None:
    client, session = connected
    with pytest.raises(RuntimeError, match="on purpose"), session.one_window():
        session.update(q=(0.45, -0.25))
        raise RuntimeError("on purpose")
    assert session.wait_sent(5.0)
    client.wait_for(lambda: bool(client.html_containing('data-q="[0.45, -0.25]"')))
    with session.one_window():  # and the next window is an ordinary one
        session.update(q=(0.5, -0.25))
    client.wait_for(lambda: bool(client.html_containing('data-q="[0.5, -0.25]"')))


def test_a_gone_client_or_a_stand_in_loses_nothing_else(lab: LabApp) -> None:
    client = RawViserClient(lab.url)
    deadline = time.monotonic() + 30
    while not lab.sessions:
        assert time.monotonic() < deadline
        time.sleep(0.02)
    session = max(lab.sessions.values(), key=lambda s: s.client.client_id)
    handle = session.client
    client.close()
    while not session.closed:
        assert time.monotonic() < deadline
        time.sleep(0.02)
    done = window.send_window(handle, [_messages.GuiUpdateMessage("x", {"value": 1.0})])
    assert done.wait(5)  # nothing to write to, and no error

    class StandIn:
        pass

    with window.captured(StandIn()) as messages:
        assert messages is None


def test_the_write_happens_on_the_event_loop_in_order(
    connected: tuple[RawViserClient, Session],
) -> None:
    """Windows sent one after another from two threads arrive whole and in order."""
    client, session = connected
    values = [round(0.01 * k, 2) for k in range(1, 41)]

    def send(values: list[float]) -> None:
        for q1 in values:
            with session.one_window():
                session.update(q=(q1, 0.0))

    threads = [threading.Thread(target=send, args=(values[i::2],)) for i in range(2)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert session.wait_sent(5.0)
    last = session.state.q
    client.wait_for(
        lambda: bool(client.html_containing(f'data-q="[{last[0]}, {last[1]}]"')), timeout=10
    )
    seen = [
        m["updates"]["content"]
        for m in client.messages
        if 'data-testid="state"' in str(m.get("updates", {}).get("content", ""))
    ]
    # The browser ends on the server's state: no window overtook a later one.
    assert f'data-q="[{last[0]}, {last[1]}]"' in seen[-1]
