"""The presenter's key never reaches the projected screen (real headless Chromium).

The presenter opens the link the terminal printed; the server trades the key for
an HttpOnly cookie and sends the browser to ``/presenter/``. The test then looks
everywhere a projector could show: the address bar, the page's text and HTML,
every field's value, viser's settings panel (the cog, which shows the websocket
address in a text field), the websocket URLs the page opened, ``document.cookie``
and the title. A student page in the same browser stays a student, and the key
appears exactly once in what the server printed.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest
from browser_support import dismiss_notifications, wait_ready
from test_lecture_support import lecture_process

TIMEOUT_MS = 90_000


@pytest.fixture(scope="module")
def lecture(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Any, str]]:
    db = tmp_path_factory.mktemp("lecture") / "polls.sqlite3"
    with lecture_process("--lecture-db", str(db), "--lecture-name", "secret test") as running:
        yield running


def _everything_shown(page: Any) -> dict[str, Any]:
    return page.evaluate(
        """() => ({
            url: location.href,
            title: document.title,
            html: document.documentElement.outerHTML,
            text: document.body.innerText,
            values: [...document.querySelectorAll('input, textarea, select')].map(e => e.value),
            cookie: document.cookie,
        })"""
    )


def test_the_key_is_on_no_screen_the_presenter_page_shows(
    browser_context: Any, lecture: tuple[Any, str]
) -> None:
    server, link = lecture
    key = link.rsplit("/", 1)[1]
    assert len(key) >= 43 and link.endswith(f"/presenter/{key}")
    page = browser_context.new_page()
    page.set_default_timeout(TIMEOUT_MS)
    sockets: list[str] = []
    page.on("websocket", lambda ws: sockets.append(ws.url))
    page.bring_to_front()
    try:
        page.goto(link)
        wait_ready(page, timeout=TIMEOUT_MS / 1000)
        page.get_by_test_id("lecture-presenter").wait_for(timeout=TIMEOUT_MS)
        dismiss_notifications(page)
        port = server.url.rstrip("/").rsplit(":", 1)[1]
        # viser adds the websocket address it chose to the page's URL: no key there.
        assert page.url.startswith(f"http://127.0.0.1:{port}/presenter/")

        # viser's settings panel: the cog (an "adjustments" icon) in the panel's title bar.
        page.locator("button:has(svg.tabler-icon-adjustments)").first.click()
        address = page.locator('input[value^="ws://"], input[value^="wss://"]').first
        address.wait_for(state="visible", timeout=TIMEOUT_MS)
        shown_address = address.input_value()
        assert shown_address.startswith(f"ws://127.0.0.1:{port}")
        page.wait_for_timeout(300)
        page.screenshot(path=str(_artifact("presenter-settings-panel.png")))

        shown = _everything_shown(page)
        # This server's cookie (the shared browser may hold other test servers' ones).
        cookies = [c for c in browser_context.cookies() if c["name"] == f"rdl_presenter_{port}"]
        assert len(cookies) == 1
        (cookie,) = cookies
        assert cookie["httpOnly"] is True and cookie["sameSite"] == "Strict"
        assert cookie["path"] == "/presenter"
        token = cookie["value"]
        for secret in (key, token):
            assert secret not in shown_address
            assert secret not in shown["url"] and secret not in shown["title"]
            assert secret not in shown["html"] and secret not in shown["text"]
            assert not any(secret in str(v) for v in shown["values"])
            assert secret not in shown["cookie"]  # HttpOnly: the page cannot read it
            assert not any(secret in url for url in sockets)
        assert sockets and all(url.endswith("/presenter") for url in sockets)

        # A student page in the same browser does not get the cookie: it is a student.
        student = browser_context.new_page()
        student.set_default_timeout(TIMEOUT_MS)
        student.bring_to_front()
        student.goto(server.url)
        wait_ready(student, timeout=TIMEOUT_MS / 1000)
        student.get_by_test_id("lecture-status").wait_for(timeout=TIMEOUT_MS)
        assert student.get_by_test_id("lecture-presenter").count() == 0
        student.close()

        # The key was printed once, on the terminal, and nowhere else in the output.
        assert server.text().count(key) == 1
    finally:
        page.close()


def test_an_old_or_wrong_link_gets_a_page_that_says_why(
    browser_context: Any, lecture: tuple[Any, str]
) -> None:
    _server, link = lecture
    page = browser_context.new_page()
    page.set_default_timeout(TIMEOUT_MS)
    try:
        response = page.goto(link[:-3] + "xyz")
        assert response is not None and response.status == 403
        text = page.locator("body").inner_text()
        assert "not valid" in text and "restarted" in text
        assert link.rsplit("/", 1)[1] not in text
    finally:
        page.close()


def _artifact(name: str) -> Any:
    import os
    from pathlib import Path

    directory = Path(os.environ.get("RDL_ARTIFACTS", "/tmp/rdl-artifacts"))
    directory.mkdir(parents=True, exist_ok=True)
    return directory / name
