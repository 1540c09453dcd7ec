"""Who may talk to the server, and how fast: the gate in front of every request.

Every HTTP request and websocket handshake passes ``Access.gate`` first
(app.viser_compat.start_viser puts it in front of viser's own handler):

- **Host check** (as Jupyter does, against DNS rebinding): the ``Host`` header must
  name an address the server prints (127.0.0.1, localhost, ::1, the address it was
  started on and, on 0.0.0.0, this computer's network addresses) or a name given
  with ``--public-host`` (a reverse proxy's public name). Anything else: 403 with a
  text that says which addresses work.
- **Origin check** on websockets: a browser names the page that opens a websocket
  in ``Origin``; it must be one of the same addresses on this server's port (or a
  public host on any port). ``Origin: http://evil.example`` is refused, so a web
  page a student has open elsewhere cannot drive the server. A handshake without
  ``Origin`` (not a browser: test clients, scripts) passes, as in Jupyter.
- **New sessions per address**: at most ``session_rate`` websocket handshakes per
  second per remote address (with a burst); over it, 429 (viser's page retries on
  its own). Building a session costs the server tens of milliseconds of CPU, so a
  loop of connects must not be able to queue thousands of builds.
- **Messages per connection**: at most ``message_rate`` websocket frames per
  second per connection (with a burst); the rest are dropped before viser decodes
  them. A connection that keeps sending at more than ``CLOSE_FACTOR`` times the
  rate for three seconds in a row is closed (no browser does that; reading its
  frames alone costs the server CPU). Then ``frame_check`` (the message guard's)
  drops frames whose fields do not have their types, before viser casts them.
  Each kind of drop is logged when it starts and then at most once a second per
  connection, with a count.
- ``routes``: extra HTTP paths (the lecture's presenter key exchange).
"""

from __future__ import annotations

import http
import ipaddress
import logging
import math
import os
import socket
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any
from urllib.parse import urlsplit

__all__ = ["Access", "Rate", "TokenBucket", "host_name"]

log = logging.getLogger(__name__)

_LOOPBACK = ("127.0.0.1", "localhost", "::1")
_WILDCARD = ("0.0.0.0", "", "::")


@dataclass(frozen=True)
class Rate:
    """``per_second`` events a second on average, ``burst`` at once."""

    per_second: float
    burst: float


SESSION_RATE = Rate(per_second=5.0, burst=30.0)
"""New websocket sessions per remote address (a class behind one NAT gets in
within seconds: viser's page retries on its own).
``RDL_SESSION_RATE=PER_SECOND,BURST`` in the environment overrides it (load tests
that play a whole class from 127.0.0.1)."""

MESSAGE_RATE = Rate(per_second=60.0, burst=120.0)
"""Websocket frames per connection. A browser sends at most about 20 GUI updates
and a few dozen camera messages a second while a student drags."""

CLOSE_FACTOR = 3.0
CLOSE_STRIKES = 2
"""A connection whose frames arrive at more than ``CLOSE_FACTOR`` times
``MESSAGE_RATE`` for ``CLOSE_STRIKES`` + 1 seconds in a row is closed. One burst
(what a browser had queued while the server was busy) is only dropped."""

TYPE_RATES = {"GuiUpdateMessage": Rate(per_second=25.0, burst=50.0)}
"""Frames of one type per connection: a GUI update can start a redraw, and a
browser sends at most one every 50 ms."""


@dataclass
class TokenBucket:
    """The classic token bucket: ``take()`` is True while the rate allows one more."""

    rate: Rate
    tokens: float = math.nan
    stamp: float = field(default_factory=time.monotonic)

    def take(self, now: float | None = None) -> bool:
        now = time.monotonic() if now is None else now
        if math.isnan(self.tokens):
            self.tokens = self.rate.burst
        self.tokens = min(self.rate.burst, self.tokens + (now - self.stamp) * self.rate.per_second)
        self.stamp = now
        if self.tokens >= 1.0:
            self.tokens -= 1.0
            return True
        return False


def session_rate_from_env(default: Rate = SESSION_RATE) -> Rate:
    """``RDL_SESSION_RATE`` ("20,60") if set and valid, else ``default``."""
    text = os.environ.get("RDL_SESSION_RATE", "")
    try:
        per_second, burst = (float(x) for x in text.split(","))
    except ValueError:
        if text:
            log.warning("RDL_SESSION_RATE=%r is not PER_SECOND,BURST; using the default", text)
        return default
    if not (0 < per_second <= 1e6 and 1 <= burst <= 1e6):
        return default
    return Rate(per_second, burst)


@lru_cache(maxsize=256)
def host_name(value: str | None) -> tuple[str, int | None] | None:
    """``"[::1]:8080"`` -> ("::1", 8080); ``"Example.org"`` -> ("example.org", None).

    None for a value that is not a host[:port]. Remembered for the last few values:
    every handshake of a class names the same few hosts (the cache is bounded, so
    headers that vary only cost the parse)."""
    if not value or len(value) > 300:
        return None
    try:
        parts = urlsplit("//" + value.strip())
        name, port = parts.hostname, parts.port
    except ValueError:
        return None
    if not name or parts.path or parts.query or parts.username is not None:
        return None
    return name.lower().rstrip("."), port


def _lan_addresses() -> list[str]:
    try:
        addresses = socket.gethostbyname_ex(socket.gethostname())[2]
    except OSError:
        return []
    return sorted({a for a in addresses if not a.startswith("127.")})


@lru_cache(maxsize=256)
def _normal(name: str) -> str:
    name = name.strip().lower().strip("[]").rstrip(".")
    try:
        return str(ipaddress.ip_address(name))
    except ValueError:
        return name


class Access:
    """The gate of one server; ``port`` is read when a request comes (the port may move)."""

    def __init__(
        self,
        host: str,
        port: Callable[[], int],
        *,
        public_hosts: Iterable[str] = (),
        lan: Iterable[str] | None = None,
        session_rate: Rate | None = None,
        message_rate: Rate = MESSAGE_RATE,
        front_port: int | None = None,
    ) -> None:
        self._port = port
        self.front_port = front_port
        """The port of the nginx in front of this worker (``--workers``; app.cluster):
        browsers name it in ``Origin``, and nginx names the browser in ``X-Real-IP``.
        Only a request from loopback (nginx) may name another address that way."""
        self.public_hosts = frozenset(_normal(h) for h in public_hosts if h.strip())
        names = set(_LOOPBACK)
        if host in _WILDCARD:
            names.update(_lan_addresses() if lan is None else lan)
        else:
            names.add(host)
        self.local_hosts = frozenset(_normal(h) for h in names)
        self.session_rate = session_rate if session_rate is not None else session_rate_from_env()
        self.message_rate = message_rate
        self.type_rates = dict(TYPE_RATES)
        self.frame_check: Callable[..., str | None] | None = None
        """``frame_check(frame)``: why a websocket frame must be dropped before viser
        decodes it, or None (app.lecture.guard.check_frame, set by app.server)."""
        self.routes: dict[str, Callable[[Any, Any, Any], Any]] = {}
        """Path prefix -> ``handler(connection, request, viser_handler)`` -> a Response."""
        self.refused: dict[str, int] = {}
        """Refusals by kind ("host", "origin", "sessions", "messages"), for tests and logs."""
        self._lock = threading.Lock()
        self._buckets: dict[str, TokenBucket] = {}
        self._last_log: dict[tuple[str, str], float] = {}

    # ------------------------------------------------------------------ checks

    def host_allowed(self, header: str | None) -> bool:
        """True when a ``Host`` header names this server."""
        parsed = host_name(header)
        if parsed is None:
            return False
        name = _normal(parsed[0])
        return name in self.local_hosts or name in self.public_hosts

    def origin_allowed(self, origin: str | None) -> bool:
        """True when a websocket's ``Origin`` is a page of this server (or no browser page)."""
        if origin is None:
            return True
        try:
            parts = urlsplit(origin.strip())
            name, port = parts.hostname, parts.port
        except ValueError:
            return False
        if parts.scheme not in ("http", "https") or not name:
            return False
        name = _normal(name)
        if name in self.public_hosts:
            return True
        if name not in self.local_hosts:
            return False
        default = 443 if parts.scheme == "https" else 80
        shown = port if port is not None else default
        return shown == self._port() or (self.front_port is not None and shown == self.front_port)

    def new_session_allowed(self, address: str) -> bool:
        """Take one new-session token of ``address``."""
        now = time.monotonic()
        with self._lock:
            bucket = self._buckets.get(address)
            if bucket is None:
                if len(self._buckets) > 4096:  # forget addresses idle for a minute
                    self._buckets = {a: b for a, b in self._buckets.items() if now - b.stamp < 60.0}
                bucket = self._buckets[address] = TokenBucket(self.session_rate, stamp=now)
            return bucket.take(now)

    def addresses(self) -> list[str]:
        """The URLs this server answers at (for messages)."""
        port = self._port()
        shown = []
        for name in sorted(self.local_hosts | self.public_hosts):
            host = f"[{name}]" if ":" in name else name
            shown.append(f"http://{host}:{port}/" if name in self.local_hosts else f"{host}")
        return shown

    # ------------------------------------------------------------------ the gate

    def gate(self, connection: Any, request: Any, inner: Callable[[Any, Any], Any] | None) -> Any:
        """websockets' ``process_request``: answer, refuse, or let viser go on."""
        headers = request.headers
        address = _address(connection)
        if self.front_port is not None and address in ("127.0.0.1", "::1"):
            address = _real_ip(headers.get("X-Real-IP")) or address
        host = headers.get("Host")
        if not self.host_allowed(host):
            self._note("host", address, f"refused a request for host {str(host)[:80]!r}")
            return connection.respond(
                http.HTTPStatus.FORBIDDEN,
                "403 Forbidden: this server does not answer to the host name "
                f"{str(host)[:80]!r}.\nOpen it at one of: {', '.join(self.addresses())}\n"
                "Behind a reverse proxy, start the server with --public-host NAME "
                "(the name students type).\n",
            )
        upgrade = str(headers.get("Upgrade", "")).lower() == "websocket"
        if upgrade:
            origin = headers.get("Origin")
            if not self.origin_allowed(origin):
                self._note(
                    "origin", address, f"refused a websocket from origin {str(origin)[:80]!r}"
                )
                return connection.respond(
                    http.HTTPStatus.FORBIDDEN,
                    f"403 Forbidden: websockets from pages of {str(origin)[:80]!r} are refused.\n",
                )
            if not self.new_session_allowed(address):
                self._note("sessions", address, "too many new connections a second; refused some")
                return connection.respond(
                    http.HTTPStatus.TOO_MANY_REQUESTS,
                    "429 Too Many Requests: too many new connections from this address; "
                    "wait a second.\n",
                )
            from app.viser_compat import limit_recv

            limit_recv(connection, self._message_limiter(address))
        else:
            path = str(request.path).partition("?")[0]
            for prefix, handler in self.routes.items():
                if path.startswith(prefix):
                    return handler(connection, request, inner)
        return inner(connection, request) if inner is not None else None

    def _message_limiter(self, address: str) -> Callable[[Any], bool | None]:
        """The admission test of one connection's frames: the rate, then ``frame_check``."""
        bucket = TokenBucket(self.message_rate)
        per_type = {name: TokenBucket(rate) for name, rate in self.type_rates.items()}

        def admit_type(name: str) -> str | None:
            typed = per_type.get(name)
            if typed is None or typed.take():
                return None
            return f"{name}s over {typed.rate.per_second:.0f} a second"

        reports: dict[str, tuple[float, int]] = {}  # kind -> (last logged, count since)

        def refuse(kind: str, text: str, now: float, report: str | None = None) -> bool:
            # ``report``: which line this drop counts towards (each reason its own;
            # the reasons come from a fixed set of message classes and fields).
            with self._lock:
                self.refused[kind] = self.refused.get(kind, 0) + 1
            key = report if report is not None else kind
            last, count = reports.get(key, (-math.inf, 0))
            count += 1
            if now - last < 1.0:
                reports[key] = (last, count)
                return False
            reports[key] = (now, 0)
            if math.isinf(last):
                log.warning("a connection from %s: %s", address, text)
            else:
                log.warning(
                    "a connection from %s: %s (%d times since the last report)",
                    address,
                    text,
                    count,
                )
            return False

        window = [time.monotonic(), 0, 0]  # this second's start, drops in it, strikes
        closed = False
        over = (CLOSE_FACTOR - 1.0) * self.message_rate.per_second

        def admit(frame: Any) -> bool | None:
            nonlocal closed
            if closed:
                return False  # what was already on the way when it was closed
            now = time.monotonic()
            if not bucket.take(now):
                if now - window[0] >= 1.0:
                    # A second full of drops is a strike; a second without ends the run.
                    strike = window[1] > over and now - window[0] < 2.0
                    window[0], window[1] = now, 0
                    window[2] = window[2] + 1 if strike else 0
                window[1] += 1
                if window[2] >= CLOSE_STRIKES and window[1] > over:
                    with self._lock:
                        self.refused["closed"] = self.refused.get("closed", 0) + 1
                    log.warning(
                        "a connection from %s sent over %.0f messages a second: closed",
                        address,
                        CLOSE_FACTOR * self.message_rate.per_second,
                    )
                    closed = True
                    return None
                return refuse(
                    "messages",
                    f"more than {self.message_rate.per_second:.0f} messages a second; "
                    "dropping the excess",
                    now,
                )
            check = self.frame_check
            reason = check(frame, admit_type) if check is not None else None
            if reason is not None:
                return refuse("frames", f"dropped {reason}", now, reason)
            return True

        return admit

    def _note(self, kind: str, address: str, text: str) -> None:
        now = time.monotonic()
        with self._lock:
            self.refused[kind] = self.refused.get(kind, 0) + 1
            count = self.refused[kind]
            key = (kind, address)
            if now - self._last_log.get(key, -math.inf) < 1.0:
                return
            self._last_log[key] = now
            if len(self._last_log) > 4096:
                self._last_log = {k: t for k, t in self._last_log.items() if now - t < 60.0}
        log.warning("%s: %s (%d so far)", address, text, count)


def _real_ip(value: str | None) -> str | None:
    """The browser's address nginx passed on, if it is one."""
    if not value or len(value) > 64:
        return None
    try:
        return str(ipaddress.ip_address(value.strip()))
    except ValueError:
        return None


def _address(connection: Any) -> str:
    remote = getattr(connection, "remote_address", None)
    if isinstance(remote, tuple) and remote:
        return str(remote[0])
    return "?"
