"""Presenter rights: the key traded for a cookie, a second presenter shown and revoked,
old links refused after a restart, and 60 hostile clients against one honest student.

Raw HTTP and raw websocket clients against an in-process lecture server on
127.0.0.1 (only the lecture feature, so it starts quickly).
"""

from __future__ import annotations

import http.client
import json
import math
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from test_lecture_support import (
    LectureClient,
    attribute,
    lecture_app,
    presenter_cookie,
    presenter_path,
    state_in,
    wait_until,
)

from app.access import Rate
from app.features.lecture.presenter import REVOKE_LABEL
from app.server import LabApp

DEG = math.pi / 180.0
FEATURES = ("app.features.lecture:install",)


@pytest.fixture(scope="module")
def db(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("lecture") / "polls.sqlite3"


@pytest.fixture(scope="module")
def app(db: Path) -> Iterator[LabApp]:
    with lecture_app(db, features=FEATURES) as running:
        yield running


def get(port: int, path: str) -> http.client.HTTPResponse:
    connection = http.client.HTTPConnection("127.0.0.1", port, timeout=20)
    connection.request("GET", path)
    response = connection.getresponse()
    response.read()
    connection.close()
    return response


def is_presenter(client: LectureClient, timeout: float = 60.0) -> bool:
    """Wait for the client's banner: True for the presenter's, False for a student's."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if client.html_containing('data-testid="lecture-presenter"'):
            return True
        if client.html_containing('data-testid="lecture-status"'):
            return False
        time.sleep(0.02)
    raise TimeoutError("no banner")


# ----------------------------------------------------------------------------- the exchange


def test_the_link_is_traded_once_for_an_httponly_strict_cookie(app: LabApp) -> None:
    path = presenter_path(app.lecture.presenter_url)
    response = get(app.port, path)
    assert response.status == 303 and response.getheader("Location") == "/presenter/"
    cookie = response.getheader("Set-Cookie") or ""
    name, _, rest = cookie.partition("=")
    token = rest.split(";", 1)[0]
    assert name == f"rdl_presenter_{app.port}"
    assert "HttpOnly" in cookie and "SameSite=Strict" in cookie and "Path=/presenter" in cookie
    page = get(app.port, "/presenter/")  # the page the link leads to: the app's own
    assert page.status == 200 and page.getheader("Set-Cookie") is None
    assert app.lecture.key not in cookie  # the cookie is not the key
    assert response.getheader("Cache-Control") == "no-store"
    # A wrong key gets a page that says why, and no cookie.
    wrong = get(app.port, path[:-2] + "xx")
    assert wrong.status == 403 and wrong.getheader("Set-Cookie") is None
    with LectureClient(app.port, cookie=f"{name}={token}") as client:
        assert is_presenter(client)


def test_the_key_in_the_websocket_path_no_longer_makes_a_presenter(app: LabApp) -> None:
    # The first design put the key in the page's websocket address (viser's
    # settings panel shows it): a connection that offers it that way is a student.
    path = presenter_path(app.lecture.presenter_url)
    with LectureClient(app.port, "/", headers={"X-Ignored": "1"}) as plain:
        assert not is_presenter(plain)
    from browser_support import RawViserClient

    raw = RawViserClient(f"http://127.0.0.1:{app.port}{path}")
    try:
        raw.wait_for(lambda: bool(raw.html_containing('data-testid="lecture-status"')), 60)
        assert not raw.html_containing('data-testid="lecture-presenter"')
    finally:
        raw.close()


# ----------------------------------------------------------------------------- two presenters


def test_a_second_presenter_is_shown_and_can_be_revoked(app: LabApp) -> None:
    said: list[str] = []
    app.lecture._announce = said.append
    first = LectureClient(app.port, presenter_path(app.lecture.presenter_url))
    second = LectureClient(app.port, presenter_path(app.lecture.presenter_url))
    try:
        assert is_presenter(first) and is_presenter(second)
        for client in (first, second):
            notice = client.wait_html("presenters", lambda c: 'data-count="2"' in c)
            assert "2 presenters connected" in notice
            button = client.uuid_of(REVOKE_LABEL)
            wait_until(lambda c=client, b=button: c.props(b).get("visible") is True, 20, "shown")
        old_link = app.lecture.presenter_url
        old_key = app.lecture.key

        first.click(REVOKE_LABEL)
        wait_until(lambda: len(said) == 1, 20, "the new link printed")
        assert app.lecture.key != old_key and app.lecture.key in said[0]
        assert old_key not in said[0] and app.lecture.presenter_url in said[0]
        # The other presenter is dropped: its socket closes, its cookie is dead.
        wait_until(lambda: len(app.lecture.presenters) == 1, 20, "one presenter left")
        assert get(app.port, presenter_path(old_link)).status == 403
        assert second.cookie is not None and first.cookie is not None
        with LectureClient(app.port, cookie=second.cookie) as again:
            assert not is_presenter(again)
        # The one who revoked keeps presenting, also after a reload.
        with LectureClient(app.port, cookie=first.cookie) as reloaded:
            assert is_presenter(reloaded)
        button = first.uuid_of(REVOKE_LABEL)
        wait_until(lambda: first.props(button).get("visible") is False, 20, "button hidden")
        with LectureClient(app.port, presenter_path(app.lecture.presenter_url)) as fresh:
            assert is_presenter(fresh)
    finally:
        first.close()
        second.close()
        app.lecture._announce = None


# ----------------------------------------------------------------------------- restarts


def test_an_old_link_or_cookie_does_not_work_after_a_restart(tmp_path: Path) -> None:
    db = tmp_path / "polls.sqlite3"
    with lecture_app(db, features=FEATURES, name="restart") as before:
        link = presenter_path(before.lecture.presenter_url)
        cookie = presenter_cookie(before.port, link)
        assert cookie is not None
    token = cookie.split("=", 1)[1]
    # The same lecture file and name: the lecture's polls resume, the key does not.
    with lecture_app(db, features=FEATURES, name="restart") as after:
        assert get(after.port, link).status == 403
        with LectureClient(after.port, cookie=f"rdl_presenter_{after.port}={token}") as client:
            assert not is_presenter(client)
        with LectureClient(after.port, presenter_path(after.lecture.presenter_url)) as client:
            assert is_presenter(client)


# ----------------------------------------------------------------------------- hostile class


def hostile_process(port: int, *args: str) -> subprocess.Popen[str]:
    """tests/hostile_clients.py in a process of its own (its own GIL, as a real attack)."""
    script = Path(__file__).with_name("hostile_clients.py")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    return subprocess.Popen(
        [sys.executable, str(script), str(port), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
    )


def test_sixty_hostile_clients_do_not_reach_an_honest_student(app: LabApp) -> None:
    assert app.access is not None
    rate = app.access.session_rate
    # This test is about messages; the connection limit has its own test.
    app.access.session_rate = Rate(1000.0, 1000.0)
    presenter = LectureClient(app.port, presenter_path(app.lecture.presenter_url))
    honest = LectureClient(app.port, "/")
    attack: subprocess.Popen[str] | None = None
    updates: subprocess.Popen[str] | None = None
    try:
        assert is_presenter(presenter) and not is_presenter(honest)
        connected = len(app.server.get_clients())
        students = len(app.lecture.students)
        # 60 scripts for longer than the checks take: 30 send junk at about the rate a
        # browser sends updates (bursts of 100 camera messages included), 30 send
        # well-formed slider moves at the allowed rate, each of which runs a callback.
        args = ("--clients", "30", "--seconds", "600", "--rate", "25")
        attack = hostile_process(app.port, *args)
        updates = hostile_process(app.port, *args, "--mode", "updates")
        # All 60 connected and sending (their sessions are built two at a time,
        # which on a loaded machine goes on while the presenter moves: harsher).
        wait_until(
            lambda: (
                len(app.server.get_clients()) >= connected + 60
                or attack.poll() is not None
                or updates.poll() is not None
            ),
            300,
            "the attackers in",
        )
        assert attack.poll() is None, attack.communicate()[0]
        assert updates.poll() is None, updates.communicate()[0]
        shown: list[tuple[float, ...]] = []
        published: set[tuple[float, ...]] = {tuple(state_in(honest)["q"])}
        slider = presenter.uuid_for_label("θ1 (")
        for k, degrees in enumerate((10.0, -25.0, 40.0, 5.5, -60.0, 72.25)):
            presenter.set_value(slider, degrees)

            def arrived(d: float = degrees) -> bool:
                q = state_in(honest)["q"]
                shown.append(tuple(q))
                return abs(q[0] - d * DEG) < 1e-12

            # Generous: the test machine may be loaded many times over (no timing
            # assert here; bench/churn_flood.py measures the latency).
            wait_until(arrived, 60, f"change {k} reached the honest student")
            published.add(tuple(state_in(honest)["q"]))
        assert attack.poll() is None, "the attack ended before the checks did"
        content = honest.html_with("state")
        for key in ("q", "qd", "qdd", "params"):
            values = json.loads(attribute(content, f"data-{key}"))
            values = list(values.values()) if isinstance(values, dict) else values
            assert all(math.isfinite(x) for x in values), (key, values)
        # Every state the honest page showed was one the presenter published: θ1 one
        # of the presenter's moves (or where it started), θ2 never touched.
        allowed_q1 = {q[0] for q in published}
        allowed_q2 = {q[1] for q in published}
        assert len(allowed_q2) == 1
        for q in shown:
            assert all(math.isfinite(x) for x in q)
            assert q[0] in allowed_q1 and q[1] in allowed_q2, q
        # The honest student's own controls still answer promptly: each client has at
        # most one update's callbacks on viser's shared pool (app.viser_compat.lanes),
        # so its move waits behind at most one per attacker, not all of theirs. (The
        # move right after the button also checks that the button's toggle is done
        # before the move is applied: the move must not be undone by a re-follow.)
        assert attack.poll() is None and updates.poll() is None, "the attack ended early"
        # By now every attacker has a session of its own, so each of their slider
        # moves runs the app's callbacks (60 builds, two at a time, can take minutes
        # on a loaded machine).
        wait_until(
            lambda: len(app.lecture.students) >= students + 60 or updates.poll() is not None,
            400,
            "the attackers' sessions built",
        )
        honest.click("Explore on my own")
        honest.set_value(honest.uuid_for_label("θ2 ("), -12.5)
        started = time.monotonic()
        wait_until(lambda: abs(state_in(honest)["q"][1] - (-12.5 * DEG)) < 1e-12, 15, "own move")
        print(f"own move shown after {time.monotonic() - started:.2f} s under attack")
        assert all(math.isfinite(x) for x in state_in(honest)["q"])
        honest.wait_html("lecture-status", lambda c: 'data-following="0"' in c, 15)
        print(f"updates coalesced in the attackers' lanes: {app.lecture.guard.lanes.coalesced}")
        assert len(app.lecture.presenters) == 1
        assert app.server._share_tunnel is None  # type: ignore[attr-defined]
        assert app.lecture.guard.dropped  # the attack did reach the guard
    finally:
        for process in (attack, updates):
            if process is not None:
                process.kill()
                process.communicate(timeout=30)
        presenter.close()
        honest.close()
        app.access.session_rate = rate
