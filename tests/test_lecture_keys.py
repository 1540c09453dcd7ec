"""The presenter key: random, exchanged once for a cookie, compared in constant time."""

from __future__ import annotations

import hmac
import re
from typing import Any

import pytest

from app.features.lecture import keys
from app.features.lecture.keys import (
    PRESENTER_PREFIX,
    PresenterKeys,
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


def test_the_presenter_link_carries_the_key_in_its_path() -> None:
    key = new_key()
    url = presenter_url("127.0.0.1", 8123, key)
    assert url == f"http://127.0.0.1:8123/presenter/{key}"
    assert "websocket=" not in url  # the key is never in the page's websocket address
    assert student_url("10.0.0.7", 8123) == "http://10.0.0.7:8123/"
    assert key not in student_url("10.0.0.7", 8123)
    assert key_matches(url.split("8123", 1)[1], key)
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


class _Headers:
    """The part of websockets' Headers the key check reads."""

    def __init__(self, *cookies: str) -> None:
        self.cookies = list(cookies)

    def get_all(self, name: str) -> list[str]:
        return self.cookies if name == "Cookie" else []


def test_a_key_is_exchanged_for_tokens_and_a_wrong_key_for_nothing() -> None:
    keys_ = PresenterKeys(new_key(), lambda: 8123)
    assert keys_.cookie_name == "rdl_presenter_8123"
    assert keys_.exchange(PRESENTER_PREFIX + "wrong") is None
    assert keys_.exchange("/") is None
    first = keys_.exchange(PRESENTER_PREFIX + keys_.key)
    second = keys_.exchange(PRESENTER_PREFIX + keys_.key)
    assert first and second and first != second and keys_.key not in (first, second)
    assert keys_.valid(first) and keys_.valid(second)
    assert not keys_.valid(first[:-1]) and not keys_.valid("") and not keys_.valid(None)


def test_the_cookie_header_is_read_by_name_and_only_valid_tokens_count() -> None:
    keys_ = PresenterKeys(new_key(), lambda: 8123)
    token = keys_.exchange(PRESENTER_PREFIX + keys_.key)
    assert token is not None
    assert keys_.credential(_Headers(f"rdl_presenter_8123={token}")) == token
    assert keys_.credential(_Headers(f"a=1; rdl_presenter_8123={token}; b=2")) == token
    assert keys_.credential(_Headers(f"rdl_presenter_9999={token}")) is None  # another port
    assert keys_.credential(_Headers("rdl_presenter_8123=forged")) is None
    assert keys_.credential(_Headers(f"rdl_presenter_8123={keys_.key}")) is None  # not a token
    assert keys_.credential(_Headers()) is None
    assert keys_.credential(_Headers('rdl_presenter_8123="unterminated')) is None


def test_revoking_makes_a_new_key_and_keeps_only_the_asking_presenters_token() -> None:
    keys_ = PresenterKeys(new_key(), lambda: 8123)
    old_key = keys_.key
    mine = keys_.exchange(PRESENTER_PREFIX + old_key)
    theirs = keys_.exchange(PRESENTER_PREFIX + old_key)
    new = keys_.revoke_others(mine)
    assert new == keys_.key and new != old_key
    assert keys_.valid(mine) and not keys_.valid(theirs)
    assert keys_.exchange(PRESENTER_PREFIX + old_key) is None  # the old link is dead
    assert keys_.exchange(PRESENTER_PREFIX + new) is not None


def test_a_new_server_accepts_neither_the_old_link_nor_the_old_cookie() -> None:
    before = PresenterKeys(new_key(), lambda: 8123)
    link = PRESENTER_PREFIX + before.key
    token = before.exchange(link)
    after = PresenterKeys(new_key(), lambda: 8123)  # what a restart makes (setup.py)
    assert after.exchange(link) is None
    assert after.credential(_Headers(f"rdl_presenter_8123={token}")) is None
