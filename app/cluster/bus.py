"""Redis for a multi-worker server: per-browser state, pub/sub, and a shared store.

``Bus`` wraps one Redis client with short time-outs. Every call either works or
returns a "nothing" value (False, None) after logging, once, that Redis went
away; the worker carries on with what it has locally and says when Redis is
back. Nothing here raises for a Redis failure and nothing imports viser.

Keys and channels all start with ``PREFIX`` so one Redis can serve other programs.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any

__all__ = ["PREFIX", "Bus", "BusUnavailable", "redis_module"]

log = logging.getLogger(__name__)

PREFIX = "rdl:"
SOCKET_TIMEOUT_S = 0.5
RETRY_S = 1.0


class BusUnavailable(RuntimeError):
    """The redis package is missing, or Redis did not answer at start-up."""


def redis_module() -> Any:
    """The ``redis`` package, or BusUnavailable saying how to install it."""
    try:
        import redis
    except ImportError:
        raise BusUnavailable(
            "--redis needs the redis package: pip install 'robot-dynamics-lab[cluster]'"
        ) from None
    return redis


class Bus:
    """One worker's link to Redis (thread-safe: redis-py pools its connections)."""

    def __init__(self, url: str) -> None:
        redis = redis_module()
        self.url = url
        self._errors = redis.RedisError, OSError
        self._client = redis.Redis.from_url(
            url,
            socket_timeout=SOCKET_TIMEOUT_S,
            socket_connect_timeout=SOCKET_TIMEOUT_S,
            health_check_interval=5,
        )
        self.available = True
        self._lock = threading.Lock()
        self._stopped = threading.Event()
        self._threads: list[threading.Thread] = []

    # ------------------------------------------------------------------ health

    def check(self) -> None:
        """Ping once; BusUnavailable with the address and the reason if Redis is not there."""
        try:
            self._client.ping()
        except self._errors as exc:
            raise BusUnavailable(
                f"Redis at {self.url} does not answer ({exc}); start it (e.g. "
                "redis-server --bind 127.0.0.1) or leave out --redis and --workers"
            ) from None

    def _failed(self, what: str, exc: BaseException) -> None:
        with self._lock:
            was, self.available = self.available, False
        if was:
            log.warning("Redis went away (%s: %s); this worker carries on locally", what, exc)

    def _ok(self) -> None:
        if not self.available:
            with self._lock:
                was, self.available = self.available, True
            if not was:
                log.warning("Redis is back; this worker shares its state again")

    def _call(self, what: str, fn: Callable[[], Any], fallback: Any) -> Any:
        try:
            out = fn()
        except self._errors as exc:
            self._failed(what, exc)
            return fallback
        self._ok()
        return out

    # ------------------------------------------------------------------ keys

    @property
    def client(self) -> Any:
        """The redis-py client (for the shared store, which needs transactions)."""
        return self._client

    def get(self, key: str) -> bytes | None:
        """The value at ``PREFIX + key``, or None (missing, or Redis away)."""
        out = self._call("get", lambda: self._client.get(PREFIX + key), None)
        return out if isinstance(out, bytes) else None

    def set(self, key: str, value: bytes, ttl_s: float) -> bool:
        """Store ``value`` for ``ttl_s`` seconds; False if Redis is away."""
        ms = max(1, int(ttl_s * 1000))
        return bool(self._call("set", lambda: self._client.set(PREFIX + key, value, px=ms), False))

    def publish(self, channel: str, payload: bytes) -> bool:
        """Publish ``payload`` on ``PREFIX + channel``; False if Redis is away."""
        return (
            self._call("publish", lambda: self._client.publish(PREFIX + channel, payload), None)
            is not None
        )

    # ------------------------------------------------------------------ pub/sub

    def subscribe(self, channel: str, callback: Callable[[bytes], None]) -> None:
        """Call ``callback(payload)`` on a thread of its own for every message on
        ``PREFIX + channel``; reconnects by itself after Redis comes back."""
        thread = threading.Thread(
            target=self._listen,
            args=(PREFIX + channel, callback),
            name="rdl-redis-sub",
            daemon=True,
        )
        self._threads.append(thread)
        thread.start()

    def _listen(self, channel: str, callback: Callable[[bytes], None]) -> None:
        while not self._stopped.is_set():
            pubsub = self._client.pubsub(ignore_subscribe_messages=True)
            try:
                pubsub.subscribe(channel)
                self._ok()
                while not self._stopped.is_set():
                    message = pubsub.get_message(timeout=0.5)
                    if message is None or message.get("type") != "message":
                        continue
                    data = message.get("data")
                    if isinstance(data, bytes):
                        try:
                            callback(data)
                        except Exception:  # one bad message must not end the listener
                            log.exception("handling a message on %s failed", channel)
            except self._errors as exc:
                self._failed("subscribe", exc)
                self._stopped.wait(RETRY_S)
            finally:
                try:
                    pubsub.close()
                except self._errors:
                    pass

    def close(self) -> None:
        """Stop the listeners and close the connections."""
        self._stopped.set()
        for thread in self._threads:
            thread.join(timeout=2.0)
        try:
            self._client.close()
        except self._errors:
            pass


def wait_for(condition: Callable[[], bool], timeout_s: float, poll_s: float = 0.05) -> bool:
    """Poll ``condition`` until it holds or ``timeout_s`` passes."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(poll_s)
    return True
