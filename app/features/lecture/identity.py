"""Who answers a poll: browser ids, how fast an address may bring new ones, sign-in names.

"One answer per student" is one answer per *browser id*: the id a browser keeps in
its local storage (``rdl-student``). A browser can make up a fresh id whenever it
likes (a private window, cleared storage, or a script), so ids are not people.
What the server can do is slow down fresh ids: ``NewIdGate`` lets each network
address bring in only a few ids the lecture has not seen before, then a steady
trickle (a token bucket), so a script on one laptop cannot cast thirty votes in a
few seconds. An id the lecture already knows (it answered, or signed in, before) is
never held back.

Addresses: the websocket's peer address. IPv6 addresses count per /64 network (one
machine may hold many addresses of its /64). A connection from a loopback address
that carries ``X-Forwarded-For`` came through a reverse proxy on this computer, and
counts as the last address in that header (the one the proxy saw).

``check_sign_in`` validates the name or student number a student may give with
``--sign-in``. Nothing here imports viser.
"""

from __future__ import annotations

import ipaddress
import re
import threading
import time
import unicodedata
from collections.abc import Callable
from typing import Any

from app.config import DEFAULT_NEW_IDS_PER_MINUTE
from app.viser_compat import live_connection

__all__ = [
    "DEFAULT_NEW_IDS_PER_MINUTE",
    "SIGN_IN_MAX_LENGTH",
    "IdentityRefused",
    "NewIdGate",
    "check_sign_in",
    "client_address",
]

SIGN_IN_MAX_LENGTH = 60
"""Longest name or student number a student may sign in with, in characters."""

_MAX_ADDRESSES = 10_000  # addresses remembered at once; the oldest are forgotten
_SIGN_IN_CHARS = re.compile(r"^[^\W_][\w .'’-]*$")


class IdentityRefused(Exception):
    """A browser's id was not admitted (too many new ids from its address just now).

    The message is for the student.
    """


def _address_key(address: str) -> str:
    try:
        ip = ipaddress.ip_address(address.split("%")[0])
    except ValueError:
        return address[:100]
    if isinstance(ip, ipaddress.IPv6Address):
        if ip.ipv4_mapped is not None:
            return str(ip.ipv4_mapped)
        return str(ipaddress.IPv6Network(f"{ip}/64", strict=False))
    return str(ip)


def client_address(server: Any, client_id: int) -> str:
    """The network address a client counts as (see the module docstring); "" if unknown."""
    connection = live_connection(server, client_id)
    peer = getattr(connection, "remote_address", None)
    address = str(peer[0]) if isinstance(peer, tuple) and peer else ""
    if not address:
        return ""
    try:
        loopback = ipaddress.ip_address(address.split("%")[0]).is_loopback
    except ValueError:
        loopback = False
    if loopback:
        request = getattr(connection, "request", None)
        headers = getattr(request, "headers", None)
        forwarded = headers.get("X-Forwarded-For") if headers is not None else None
        if isinstance(forwarded, str) and forwarded.strip():
            last = forwarded.split(",")[-1].strip()
            if last:
                address = last
    return _address_key(address)


class NewIdGate:
    """Per-address token bucket for ids the lecture has not seen before.

    ``per_minute`` new ids per address and minute, after a burst of
    ``max(1, per_minute // 4)``; 0 turns the limit off. ``known(sid)`` tells whether
    an id is already part of the lecture (those pass freely).
    """

    def __init__(
        self,
        per_minute: int,
        known: Callable[[str], bool],
        *,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if per_minute < 0:
            raise ValueError(f"per_minute must be >= 0 (got {per_minute})")
        self.per_minute = per_minute
        self.burst = max(1, per_minute // 4)
        self._known = known
        self._clock = clock
        self._lock = threading.Lock()
        self._admitted: set[str] = set()
        self._buckets: dict[str, tuple[float, float]] = {}  # address -> (tokens, time)
        self.refused = 0

    def admit(self, sid: str, address: str) -> None:
        """Let ``sid`` in, or raise ``IdentityRefused`` (its address brought too many)."""
        with self._lock:
            if sid in self._admitted:
                return
        if self.per_minute == 0 or self._known(sid):
            with self._lock:
                self._admitted.add(sid)
            return
        rate = self.per_minute / 60.0
        now = self._clock()
        with self._lock:
            if sid in self._admitted:
                return
            tokens, since = self._buckets.pop(address, (float(self.burst), now))
            tokens = min(float(self.burst), tokens + (now - since) * rate)
            if tokens < 1.0:
                self._buckets[address] = (tokens, now)
                self.refused += 1
                wait = max(1, round((1.0 - tokens) / rate))
                raise IdentityRefused(
                    "Too many new browsers from your network address just now, so this "
                    f"one cannot vote yet. Try again in {wait} s (and use one browser per "
                    "student)."
                )
            self._buckets[address] = (tokens - 1.0, now)
            while len(self._buckets) > _MAX_ADDRESSES:
                del self._buckets[next(iter(self._buckets))]
            self._admitted.add(sid)


def check_sign_in(text: object) -> tuple[str | None, str | None]:
    """``(name, None)`` for an acceptable name or student number, else ``(None, why)``.

    The text is NFC-normalised and its runs of spaces collapsed. Allowed: 1 to
    ``SIGN_IN_MAX_LENGTH`` characters of letters, digits, spaces, ``.``, ``'``,
    ``’`` and ``-``, starting with a letter or a digit (so no cell of the CSV export
    can start a formula, and no markup gets through).
    """
    if not isinstance(text, str):
        return None, "Type your name or student number."
    if len(text) > 10 * SIGN_IN_MAX_LENGTH:
        return None, f"Use at most {SIGN_IN_MAX_LENGTH} characters."
    name = " ".join(unicodedata.normalize("NFC", text).split())
    if not name:
        return None, "Type your name or student number."
    if len(name) > SIGN_IN_MAX_LENGTH:
        return None, f"Use at most {SIGN_IN_MAX_LENGTH} characters (got {len(name)})."
    if not _SIGN_IN_CHARS.match(name):
        return None, (
            "Use letters, digits, spaces, dots, apostrophes and hyphens only, starting "
            "with a letter or a digit."
        )
    return name, None
