"""The request gate and the guards of every server (plain mode here), over raw HTTP
and raw websockets on 127.0.0.1.

- Host check: ``GET /`` for a foreign host name gets 403 with a text naming the
  addresses that work; ``--public-host`` names are served.
- Origin check: a websocket opened by a page of ``http://evil.example`` (or of
  another port) is refused; the server's own page and non-browser clients pass.
- New sessions per address and messages per connection are rate-limited, and a
  flood from one client leaves another client's slider working.
- Strings where numbers belong, camera messages with strings, and share-URL
  requests are dropped before viser converts them; each kind is logged at most
  once a second per client, with a count.
- Churn: a build whose browser left is dropped, and nothing is kept per client
  once it has gone.
- Fail closed: with a viser internal missing, the server does not start.
"""

from __future__ import annotations

import http.client
import logging
import math
import time
from collections.abc import Iterator
from typing import Any

import msgspec
import pytest
import viser
from browser_support import RawViserClient, camera_message
from test_lecture_support import wait_until
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from app import viser_compat
from app.access import Access, Rate, TokenBucket, host_name
from app.config import AppConfig
from app.server import LabApp, start

DEG = math.pi / 180.0


@pytest.fixture(scope="module")
def lab() -> Iterator[LabApp]:
    app = start(
        AppConfig(
            host="127.0.0.1", port=0, verbose=False, features=(), public_hosts=("lab.example.org",)
        )
    )
    assert app.wait_ready(240)
    yield app
    app.stop()


def get(port: int, path: str = "/", host: str | None = None) -> tuple[int, str]:
    connection = http.client.HTTPConnection("127.0.0.1", port, timeout=20)
    try:
        headers = {"Host": host} if host is not None else {}
        connection.request("GET", path, headers=headers)
        response = connection.getresponse()
        return response.status, response.read().decode("utf-8", "replace")
    finally:
        connection.close()


def raw_ws(port: int, **headers: str) -> Any:
    return connect(
        f"ws://127.0.0.1:{port}/",
        subprotocols=[f"viser-v{viser.__version__}"],  # type: ignore[list-item]
        additional_headers=headers or None,
        open_timeout=20,
    )


def session_of(lab: LabApp, before: set[int]) -> Any:
    """The session of a client that was not in ``before`` (ids, so that sessions of
    clients closed just before, still being taken down, do not count)."""
    wait_until(lambda: bool(set(lab.sessions) - before), 60, "a session")
    return lab.sessions[max(set(lab.sessions) - before)]


# ----------------------------------------------------------------------------- pure parts


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("127.0.0.1:8080", ("127.0.0.1", 8080)),
        ("[::1]:8080", ("::1", 8080)),
        ("Lab.Example.org", ("lab.example.org", None)),
        ("lab.example.org.", ("lab.example.org", None)),
        ("", None),
        ("a/b", None),
        ("user@host", None),
        ("host:99999", None),
        ("x" * 400, None),
    ],
)
def test_host_headers_are_parsed_strictly(text: str, expected: Any) -> None:
    assert host_name(text) == expected


def test_origins_are_checked_against_the_printed_addresses_and_the_port() -> None:
    access = Access("0.0.0.0", lambda: 8080, public_hosts=("lab.example.org",), lan=["10.0.0.5"])
    good = (None, "http://127.0.0.1:8080", "http://localhost:8080", "http://10.0.0.5:8080",
            "http://[::1]:8080", "https://lab.example.org",
            "https://lab.example.org:8443")  # fmt: skip
    for origin in good:
        assert access.origin_allowed(origin), origin
    for origin in ("http://evil.example", "http://evil.example:8080", "http://127.0.0.1:3000",
                   "null", "file://", "http://10.0.0.6:8080", "javascript:alert(1)"):  # fmt: skip
        assert not access.origin_allowed(origin), origin
    assert access.host_allowed("10.0.0.5:8080") and not access.host_allowed("evil.example")
    only_here = Access("127.0.0.1", lambda: 8080, lan=["10.0.0.5"])
    assert not only_here.host_allowed("10.0.0.5:8080")  # not served there, not printed


def test_a_token_bucket_allows_its_burst_then_its_rate() -> None:
    bucket = TokenBucket(Rate(per_second=10.0, burst=3.0), stamp=0.0)
    assert [bucket.take(0.0) for _ in range(4)] == [True, True, True, False]
    assert bucket.take(0.1) and not bucket.take(0.1)  # one token per 0.1 s
    assert [bucket.take(100.0) for _ in range(4)] == [True, True, True, False]  # capped


# ----------------------------------------------------------------------------- Host and Origin


def test_a_foreign_host_header_gets_403_with_a_clear_text(lab: LabApp) -> None:
    status, body = get(lab.port, host="evil.example")
    assert status == 403
    assert "does not answer to the host name 'evil.example'" in body
    assert f"http://127.0.0.1:{lab.port}/" in body and "--public-host" in body
    assert get(lab.port)[0] == 200  # Host: 127.0.0.1:PORT
    assert get(lab.port, host=f"localhost:{lab.port}")[0] == 200
    assert get(lab.port, host="lab.example.org")[0] == 200  # --public-host
    assert get(lab.port, host=f"evil.example:{lab.port}")[0] == 403
    assert lab.access is not None and lab.access.refused.get("host", 0) >= 2


def test_a_websocket_from_a_foreign_origin_is_refused(lab: LabApp) -> None:
    for origin in ("http://evil.example", f"http://127.0.0.1:{lab.port + 1}", "null"):
        with pytest.raises(InvalidStatus) as refused:
            raw_ws(lab.port, Origin=origin)
        assert refused.value.response.status_code == 403
    with pytest.raises(InvalidStatus):
        raw_ws(lab.port, Host="evil.example")
    for headers in ({"Origin": f"http://127.0.0.1:{lab.port}"}, {}):
        ws = raw_ws(lab.port, **headers)
        ws.close()


# ----------------------------------------------------------------------------- rates


def test_new_sessions_per_address_are_limited(lab: LabApp) -> None:
    assert lab.access is not None
    before = lab.access.session_rate
    lab.access.session_rate = Rate(per_second=2.0, burst=5.0)
    lab.access._buckets.clear()
    try:
        outcomes = []
        for _ in range(12):
            try:
                raw_ws(lab.port).close()
                outcomes.append("open")
            except InvalidStatus as exc:
                outcomes.append(str(exc.response.status_code))
        assert outcomes.count("open") <= 7 and outcomes.count("429") >= 5, outcomes
        assert outcomes[:5] == ["open"] * 5
    finally:
        lab.access.session_rate = before
        lab.access._buckets.clear()


def test_a_message_flood_is_cut_and_another_client_keeps_working(
    lab: LabApp, caplog: pytest.LogCaptureFixture
) -> None:
    assert lab.access is not None
    before = set(lab.sessions)
    honest = RawViserClient(f"http://127.0.0.1:{lab.port}")
    honest_session = session_of(lab, before)
    before = set(lab.sessions)
    flooder = RawViserClient(f"http://127.0.0.1:{lab.port}")
    session_of(lab, before)
    try:
        slider = flooder.uuid_for_label("θ1")
        flood = msgspec.msgpack.encode(
            {"type": "GuiUpdateMessage", "uuid": slider, "updates": {"value": "12.5"}}
        )
        dropped = lab.access.refused.get("messages", 0)
        caplog.clear()
        with caplog.at_level(logging.WARNING):
            started = time.monotonic()
            for _ in range(5000):
                flooder.ws.send(flood)
            sent_s = time.monotonic() - started
            honest.set_value(honest.uuid_for_label("θ1"), 33.0)
            wait_until(
                lambda: abs(honest_session.state.q[0] - 33.0 * DEG) < 1e-12, 30, "honest move"
            )
            time.sleep(1.2)
        assert lab.access.refused.get("messages", 0) - dropped >= 5000 - 700 - 300 * sent_s
        records = [r.getMessage() for r in caplog.records]
        assert len(records) < 40, records[:5]  # not one line per message
        assert any("dropping the excess" in r for r in records)
        assert any("where a number belongs" in r for r in records)
        assert sum("Traceback" in r for r in records) == 0
    finally:
        flooder.close()
        honest.close()


# ----------------------------------------------------------------------------- bad values


def test_strings_and_garbage_never_reach_viser_and_are_logged_with_a_count(
    lab: LabApp, caplog: pytest.LogCaptureFixture
) -> None:
    before = set(lab.sessions)
    client = RawViserClient(f"http://127.0.0.1:{lab.port}")
    session = session_of(lab, before)
    try:
        before = session.state
        slider = client.uuid_for_label("θ1")
        caplog.clear()
        with caplog.at_level(logging.WARNING):
            for _ in range(50):
                client.set_value(slider, "45")  # viser would have made 45.0 of it
            for bad in ([1, 2], True, None):
                client.set_value(slider, bad)
            camera = dict(camera_message())
            camera["position"] = ["a", "b", "c"]
            client.send(camera)
            client.send(camera_message(fov=math.nan))
            client.send({"type": "ShareUrlRequest"})
            time.sleep(1.5)
            client.set_value(slider, "45")
            wait_until(
                lambda: any("50 times" in r.getMessage() for r in caplog.records), 10, "a count"
            )
        assert session.state == before
        assert lab.server._share_tunnel is None  # type: ignore[attr-defined]
        messages = [r.getMessage() for r in caplog.records]
        strings = [m for m in messages if "a str where a number belongs" in m]
        assert len(strings) == 2, messages  # the first, then one a second later...
        assert "(50 times since the last report)" in strings[1]  # ...with the count
        assert any("ViewerCameraMessage whose position has the wrong type" in m for m in messages)
        assert any("camera fov is not a finite number" in m for m in messages)
        assert not any("Traceback" in m or "handler failed" in m for m in messages)
        assert any("share-URL" in m for m in messages)
        # The real values still work afterwards.
        client.set_value(slider, 45.0)
        wait_until(lambda: abs(session.state.q[0] - 45.0 * DEG) < 1e-12, 20, "a real value")
    finally:
        client.close()


# ----------------------------------------------------------------------------- churn


def _connect_and_close(port: int, count: int) -> None:
    """Issue 12's churn loop: connects that each send a camera message and close."""
    hello = msgspec.msgpack.encode(camera_message())
    for _ in range(count):
        ws = raw_ws(port)
        ws.send(hello)
        ws.close()


def test_builds_of_browsers_that_left_are_dropped_and_nothing_is_kept(lab: LabApp) -> None:
    assert lab.guard is not None
    dropped = lab.builds_dropped
    wait_until(lambda: not lab._building, 60, "earlier builds done")
    _connect_and_close(lab.port, 30)
    wait_until(lambda: not lab._building, 60, "builds done")
    wait_until(lambda: len(lab.server.get_clients()) == len(lab.sessions), 30, "all gone")
    assert lab.builds_dropped - dropped >= 20  # most never started a session
    assert lab.sessions == {} or all(s.client.client_id in lab.server.get_clients()
                                      for s in lab.sessions.values())  # fmt: skip
    assert not lab._gone
    wait_until(lambda: lab.guard.known_clients() == len(lab.server.get_clients()), 20, "freed")


def test_a_connection_that_closes_at_once_never_reaches_the_build_pool(
    lab: LabApp, monkeypatch: pytest.MonkeyPatch
) -> None:
    """BUILD_SETTLE_S: the churn loop of issue 12 costs handshakes, not session builds."""
    started: list[int] = []
    original = lab._build

    def counted(client: Any) -> None:
        started.append(client.client_id)
        original(client)

    monkeypatch.setattr(lab, "_build", counted)
    assert lab.access is not None
    monkeypatch.setattr(lab.access, "session_rate", Rate(per_second=100.0, burst=100.0))
    # fresh buckets (the earlier tests' connects used this address's tokens)
    monkeypatch.setattr(lab.access, "_buckets", {})
    wait_until(lambda: not lab._building, 60, "earlier builds done")
    dropped = lab.builds_dropped
    _connect_and_close(lab.port, 20)
    wait_until(lambda: not lab._building, 60, "builds done")
    assert lab.builds_dropped - dropped >= 15
    # on a loaded machine a close may be seen only after the settle time: then the
    # build starts and stops at its first check, as before
    assert len(started) <= 3, started
    # a connection that stays is built
    ws = raw_ws(lab.port)
    try:
        ws.send(msgspec.msgpack.encode(camera_message()))
        wait_until(lambda: len(started) > 0 and started[-1] in lab.sessions, 60, "a build")
    finally:
        ws.close()


# ----------------------------------------------------------------------------- fail closed


def test_the_server_does_not_start_when_a_viser_internal_is_missing(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(viser_compat, "missing", lambda: ["WebsockServer._incoming_handlers"])
    config = AppConfig(host="127.0.0.1", port=0, verbose=False, features=())
    with pytest.raises(viser_compat.ViserCompatError, match=r"_incoming_handlers.*viser==1\.1\.1"):
        start(config)
    from app.server import serve

    assert serve(config) == 1
    out = capsys.readouterr().out
    assert "not started, because it could not be guarded" in out and "pip install viser==" in out


def test_public_host_is_a_repeatable_host_name_option() -> None:
    from app.cli import build_parser

    args = build_parser().parse_args(["--public-host", "Lab.Example.org", "--public-host", "b.org"])
    assert args.public_host == ["lab.example.org", "b.org"]
    for bad in ("lab.example.org:443", "http://x/y", "a/b", ""):
        with pytest.raises(SystemExit):
            build_parser().parse_args(["--public-host", bad])
