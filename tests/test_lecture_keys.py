"""The presenter key: random, carried in the websocket path, compared in constant time."""

from __future__ import annotations

import hmac
import re
from typing import Any

import pytest

from app.lecture import keys
from app.lecture.keys import (
    PRESENTER_PREFIX,
    key_matches,
    new_key,
    presenter_url,
    shown_host,
    student_url,
)


def test_keys_are_long_url_safe_and_fresh() -> None:
    drawn = {new_key() for _ in range(200)}
    assert len(drawn) == 200
    for key in drawn:
        assert re.fullmatch(r"[A-Za-z0-9_-]{43,}", key), key  # >= 256 bits of base64


def test_the_presenter_url_carries_the_key_in_its_websocket_path() -> None:
    key = new_key()
    url = presenter_url("127.0.0.1", 8123, key)
    assert url == f"http://127.0.0.1:8123/?websocket=ws://127.0.0.1:8123/presenter/{key}"
    assert student_url("10.0.0.7", 8123) == "http://10.0.0.7:8123/"
    assert key not in student_url("10.0.0.7", 8123)
    ws_path = url.split("ws://127.0.0.1:8123", 1)[1]
    assert key_matches(ws_path, key)
    assert shown_host("0.0.0.0") == "127.0.0.1" and shown_host("10.1.2.3") == "10.1.2.3"


@pytest.mark.parametrize(
    "make_path",
    [
        lambda k: PRESENTER_PREFIX + k,
        lambda k: PRESENTER_PREFIX + k + "/",
        lambda k: PRESENTER_PREFIX + k + "?x=1",
    ],
)
def test_the_right_key_matches(make_path: Any) -> None:
    key = new_key()
    assert key_matches(make_path(key), key)


@pytest.mark.parametrize(
    "make_path",
    [
        lambda k: "/",
        lambda k: "",
        lambda k: None,
        lambda k: PRESENTER_PREFIX,
        lambda k: PRESENTER_PREFIX + k[:-1],
        lambda k: PRESENTER_PREFIX + k + "x",
        lambda k: PRESENTER_PREFIX + k.swapcase(),
        lambda k: PRESENTER_PREFIX + ("A" if k[0] != "A" else "B") + k[1:],
        lambda k: "/student/" + k,
        lambda k: k,
    ],
)
def test_a_wrong_key_or_path_does_not_match(make_path: Any) -> None:
    key = new_key()
    assert not key_matches(make_path(key), key)


def test_an_empty_server_key_matches_nothing() -> None:
    assert not key_matches(PRESENTER_PREFIX, "")
    assert not key_matches(PRESENTER_PREFIX + "abc", "")


def test_every_comparison_goes_through_compare_digest_on_equal_length_digests(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    calls: list[tuple[bytes, bytes]] = []
    real = hmac.compare_digest

    def spy(a: bytes, b: bytes) -> bool:
        calls.append((a, b))
        return real(a, b)

    monkeypatch.setattr(keys.hmac, "compare_digest", spy)
    key = new_key()
    candidates = [key, key[:-1], key + "zz", "x", "y" * 500, key.swapcase()]
    results = [key_matches(PRESENTER_PREFIX + c, key) for c in candidates]
    assert results == [True, False, False, False, False, False]
    assert len(calls) == len(candidates)
    # Whatever the length of the guess, the bytes compared have the same length,
    # so the time taken tells nothing about how long or how right the guess was.
    assert {(len(a), len(b)) for a, b in calls} == {(32, 32)}
