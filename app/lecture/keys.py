"""The presenter's key: how a lecture tells the presenter's browser from the students'.

The presenter's page is the ordinary app page with one addition: its websocket
address carries a random secret in the path,

    http://HOST:PORT/?websocket=ws://HOST:PORT/presenter/<key>

viser's page takes its websocket address from ``?websocket=`` and keeps it in the
address bar, so a reload stays a presenter. The server reads the path of each
websocket connection and compares the key with ``hmac.compare_digest`` on SHA-256
digests, so the time taken does not depend on how much of a guess was right (nor
on its length). A missing or wrong key makes a student, never an error page.
See docs/lecture.md for why this was chosen over a localhost-only presenter port.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
from urllib.parse import unquote

from app.config import url_host

__all__ = [
    "KEY_BYTES",
    "PRESENTER_PREFIX",
    "key_matches",
    "new_key",
    "presenter_url",
    "shown_host",
    "student_url",
]

KEY_BYTES = 32
"""Entropy of a presenter key: 256 bits, far beyond guessing over a network."""

PRESENTER_PREFIX = "/presenter/"
"""Websocket path prefix that carries the key."""


def new_key() -> str:
    """A fresh URL-safe random key (``secrets.token_urlsafe``)."""
    return secrets.token_urlsafe(KEY_BYTES)


def _digest(text: str) -> bytes:
    return hashlib.sha256(text.encode("utf-8", "surrogatepass")).digest()


def key_matches(ws_path: str | None, key: str) -> bool:
    """True when the websocket path ``ws_path`` is ``/presenter/<key>``.

    Constant time in the key: both sides are hashed to 32 bytes and compared with
    ``hmac.compare_digest``. Anything else (no path, another path, a wrong key, an
    empty key on the server) is False.
    """
    if not key or not isinstance(ws_path, str):
        return False
    path = ws_path.partition("?")[0]
    if not path.startswith(PRESENTER_PREFIX):
        return False
    candidate = unquote(path[len(PRESENTER_PREFIX) :]).rstrip("/")
    return hmac.compare_digest(_digest(candidate), _digest(key))


def shown_host(host: str) -> str:
    """The host to print in a URL: a wildcard bind address becomes this computer's
    loopback address, and an IPv6 address is put in brackets (``[::1]``)."""
    return url_host(host)


def student_url(host: str, port: int) -> str:
    """The page students open (an IPv6 ``host`` gets its brackets)."""
    return f"http://{_bracketed(host)}:{port}/"


def presenter_url(host: str, port: int, key: str) -> str:
    """The page the presenter opens: the app page with the key in its websocket path."""
    shown = _bracketed(host)
    return f"http://{shown}:{port}/?websocket=ws://{shown}:{port}{PRESENTER_PREFIX}{key}"


def _bracketed(host: str) -> str:
    return f"[{host}]" if ":" in host and not host.startswith("[") else host
