"""The presenter's key: how a lecture tells the presenter's browser from the students'.

The key is printed once, on the lecturer's terminal, inside the presenter link

    http://HOST:PORT/presenter/<key>

Opening that link exchanges the key for a cookie (as Jupyter does with its
token): the server answers ``303 See Other`` to ``/presenter/`` with
``Set-Cookie: rdl_presenter_PORT=<token>; HttpOnly; SameSite=Strict; Path=/presenter``.
``/presenter/`` serves the plain app page: its address bar, viser's settings panel
(which shows the websocket address, ``ws://HOST:PORT/presenter``, in a text field)
and the DOM hold no secret, and JavaScript cannot read an HttpOnly cookie. The
page's websocket handshake carries the cookie (its path is ``/presenter``),
and the guard (app.features.lecture.guard) makes that connection a presenter. A student
page at ``/`` in the same browser does not get the cookie, so it stays a student.
A key in the websocket path (this app's first design,
``?websocket=ws://HOST:PORT/presenter/<key>``) no longer makes a presenter.

Keys and cookies live in memory only: a restarted server makes a new key, even
when it resumes a lecture's polls, so an old link or an old cookie is refused.
"Revoke other presenters" (``PresenterKeys.revoke_others``) makes a new key and
keeps only the cookie of the presenter who asked. Keys and tokens are compared
with ``hmac.compare_digest`` on SHA-256 digests, so the time taken does not depend
on how much of a guess was right (nor on its length). See docs/lecture.md.
"""

from __future__ import annotations

import dataclasses
import hashlib
import hmac
import http
import secrets
import threading
from collections.abc import Callable
from http.cookies import CookieError, SimpleCookie
from typing import Any
from urllib.parse import unquote

from app.config import url_host

__all__ = [
    "COOKIE_PREFIX",
    "KEY_BYTES",
    "PRESENTER_PREFIX",
    "PresenterKeys",
    "key_matches",
    "new_key",
    "presenter_url",
    "shown_host",
    "student_url",
]

KEY_BYTES = 32
"""Entropy of a presenter key: 256 bits, far beyond guessing over a network."""

PRESENTER_PREFIX = "/presenter/"
"""Path prefix of the presenter link, which carries the key."""

COOKIE_PATH = "/presenter"
"""The cookie's path: the page ``/presenter/`` opens its websocket at ``/presenter``."""

COOKIE_PREFIX = "rdl_presenter_"
"""The presenter cookie is ``rdl_presenter_<port>`` (cookies do not keep ports apart)."""


def new_key() -> str:
    """A fresh URL-safe random key (``secrets.token_urlsafe``)."""
    return secrets.token_urlsafe(KEY_BYTES)


def _digest(text: str) -> bytes:
    return hashlib.sha256(text.encode("utf-8", "surrogatepass")).digest()


def key_matches(ws_path: str | None, key: str) -> bool:
    """True when the path ``ws_path`` is ``/presenter/<key>``.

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
    """The link the presenter opens once: it trades the key for the presenter cookie."""
    return f"http://{_bracketed(host)}:{port}{PRESENTER_PREFIX}{key}"


def _bracketed(host: str) -> str:
    return f"[{host}]" if ":" in host and not host.startswith("[") else host


_NOT_VALID = (
    "This presenter link is not valid: the server was restarted (each start makes a "
    "new key) or the key was revoked. Use the presenter link the lecturer's terminal "
    "printed last.\n"
)


class PresenterKeys:
    """The current key and the cookie tokens it was exchanged for (memory only)."""

    def __init__(self, key: str, port: Callable[[], int]) -> None:
        self._key = key
        self._port = port
        self._lock = threading.Lock()
        self._tokens: dict[bytes, str] = {}  # digest -> token

    @property
    def key(self) -> str:
        """The key the presenter link carries now."""
        return self._key

    @property
    def cookie_name(self) -> str:
        return f"{COOKIE_PREFIX}{self._port()}"

    def exchange(self, path: str) -> str | None:
        """A new cookie token when ``path`` is ``/presenter/<the current key>``."""
        with self._lock:
            if not key_matches(path, self._key):
                return None
            token = secrets.token_urlsafe(KEY_BYTES)
            self._tokens[_digest(token)] = token
            return token

    def valid(self, token: str | None) -> bool:
        """True for a token this server handed out and has not revoked."""
        if not token:
            return False
        digest = _digest(token)
        with self._lock:
            known = list(self._tokens)
        return any(hmac.compare_digest(digest, d) for d in known)

    def credential(self, headers: Any) -> str | None:
        """The valid presenter token in a handshake's ``Cookie`` headers, or None."""
        try:
            values = headers.get_all("Cookie")
        except (AttributeError, KeyError):
            return None
        name = self.cookie_name
        for value in values[:8]:
            if len(value) > 8192:
                continue
            jar: SimpleCookie = SimpleCookie()
            try:
                jar.load(value)
            except CookieError:
                continue
            morsel = jar.get(name)
            if morsel is not None and self.valid(morsel.value):
                return morsel.value
        return None

    def revoke_others(self, keep: str | None) -> str:
        """A new key; every cookie token but ``keep`` stops working. Returns the key."""
        with self._lock:
            self._key = new_key()
            kept = {d: t for d, t in self._tokens.items() if keep is not None and t == keep}
            self._tokens = kept
            return self._key

    def http_handler(self, connection: Any, request: Any, viser_page: Any = None) -> Any:
        """``GET /presenter/<key>``: set the cookie and send the browser to ``/presenter/``;
        ``GET /presenter/``: the app page (viser's, as at ``/``)."""
        path = str(request.path).partition("?")[0]
        if path in ("/presenter", PRESENTER_PREFIX) and viser_page is not None:
            return viser_page(connection, dataclasses.replace(request, path="/"))
        token = self.exchange(path)
        if token is None:
            return connection.respond(http.HTTPStatus.FORBIDDEN, _NOT_VALID)
        response = connection.respond(
            http.HTTPStatus.SEE_OTHER, "You are the presenter now. Opening the app...\n"
        )
        response.headers["Location"] = PRESENTER_PREFIX
        response.headers["Set-Cookie"] = (
            f"{self.cookie_name}={token}; HttpOnly; SameSite=Strict; Path={COOKIE_PATH}"
        )
        response.headers["Cache-Control"] = "no-store"
        response.headers["Referrer-Policy"] = "no-referrer"
        return response
