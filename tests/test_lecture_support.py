"""Helpers for the lecture tests (no tests here): raw clients, servers, page reading.

- ``LectureClient``: a raw websocket client (tests/browser_support.RawViserClient)
  that connects to any websocket path and answers local-storage requests from a
  dict, as a browser would. Given a presenter link's path (``/presenter/<key>``)
  it first opens the link over HTTP, as a browser does, and connects with the
  cookie it got (``presenter_cookie``); a link that gets no cookie is then tried
  as a websocket path, which makes a student.
- ``lecture_app``: an in-process lecture server on 127.0.0.1 (``app.features.lecture`` set).
- ``lecture_process``: the real ``python -m app --lecture`` subprocess, with its
  presenter URL read from what it prints.
- ``state_in``: the ``data-testid="state"`` element of a raw client, decoded.
"""

from __future__ import annotations

import contextlib
import html
import json
import os
import re
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from browser_support import AppProcess, RawViserClient, start_app

from app.config import AppConfig
from app.server import LabApp, start

PRESENTER_LINE = re.compile(r"Presenter opens \(keep this link private\): (\S+)")
STUDENT_LINE = re.compile(r"Students open: (\S+)")
WARM_UP_S = 240.0


def presenter_cookie(port: int, path: str) -> str | None:
    """Open the presenter link ``path`` over HTTP as a browser would: the ``name=token``
    pair of the cookie it sets, or None when the server refuses the link."""
    import http.client

    connection = http.client.HTTPConnection("127.0.0.1", port, timeout=20)
    try:
        connection.request("GET", path)
        response = connection.getresponse()
        response.read()
        cookie = response.getheader("Set-Cookie")
        if response.status != 303 or not cookie:
            return None
        return cookie.split(";", 1)[0]
    finally:
        connection.close()


class LectureClient(RawViserClient):
    """A raw viser client at ``ws://127.0.0.1:PORT<path>`` with a fake local storage."""

    def __init__(
        self,
        port: int,
        path: str = "/",
        *,
        storage: dict[str, str] | None = None,
        cookie: str | None = None,
        headers: dict[str, str] | None = None,
    ):
        self.storage: dict[str, str] = storage if storage is not None else {}
        extra = dict(headers or {})
        if cookie is None and path.startswith("/presenter/"):
            cookie = presenter_cookie(port, path)
            if cookie is not None:
                path = "/presenter"  # where the page the link leads to connects
        if cookie is not None:
            extra["Cookie"] = cookie
        self.cookie = cookie
        super().__init__(f"http://127.0.0.1:{port}{path}", headers=extra or None)

    def __enter__(self) -> LectureClient:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    def _track(self, message: dict[str, Any]) -> None:
        super()._track(message)
        kind = message.get("type")
        if kind == "LocalStorageGetItemRequestMessage":
            reply = {
                "type": "LocalStorageGetItemResponseMessage",
                "value": self.storage.get(message["key"]),
                "error": None,
                "request_uuid": message["request_uuid"],
            }
            # The reader thread must not block on a send of its own: a thread does it.
            import threading

            threading.Thread(target=self._reply, args=(reply,), daemon=True).start()
        elif kind == "LocalStorageSetItemMessage":
            self.storage[message["key"]] = message["value"]

    def _reply(self, message: dict[str, Any]) -> None:
        """Answer the server, unless this client was closed meanwhile (a closed tab
        answers nothing either)."""
        from websockets.exceptions import ConnectionClosed

        try:
            self.send(message)
        except ConnectionClosed:
            pass

    def html_with(self, test_id: str, timeout: float = 30.0) -> str:
        """The current content of the HTML element holding ``data-testid=test_id``."""
        needle = f'data-testid="{test_id}"'
        deadline = time.monotonic() + timeout
        while True:
            found = self.html_containing(needle)
            if found:
                return found[0]
            if time.monotonic() > deadline:
                raise TimeoutError(f"no element {needle}")
            time.sleep(0.02)

    def wait_html(self, test_id: str, predicate: Any, timeout: float = 30.0) -> str:
        """Wait until the element's HTML satisfies ``predicate``; return it."""
        deadline = time.monotonic() + timeout
        content = ""
        while time.monotonic() < deadline:
            with contextlib.suppress(TimeoutError):
                content = self.html_with(test_id, timeout=0.5)
                if predicate(content):
                    return content
            time.sleep(0.02)
        raise TimeoutError(f"{test_id} never matched; last: {content[:300]}")

    def labels(self) -> list[str]:
        """Labels of every GUI element this client was given."""
        with self._lock:
            return [str(p["label"]) for p in self.gui.values() if isinstance(p.get("label"), str)]

    def props(self, uuid: str) -> dict[str, Any]:
        """The latest props of one GUI element."""
        with self._lock:
            return dict(self.gui.get(uuid, {}))

    def uuid_of(self, label: str, timeout: float = 30.0) -> str:
        """The uuid of the GUI element labelled exactly ``label``."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self._lock:
                for uuid, props in self.gui.items():
                    if props.get("label") == label:
                        return uuid
            time.sleep(0.02)
        raise LookupError(f"no GUI element labelled {label!r}")

    def click(self, label_start: str) -> None:
        """Press a button: what a browser sends."""
        self.set_value(self.uuid_for_label(label_start), True)


def ask_poll(presenter: LectureClient, question: str, options: str, correct: str) -> str:
    """Type a poll on the presenter's page and ask it, as a browser does; its id once
    the presenter's status says it is open."""
    presenter.set_value(presenter.uuid_of("Question text"), question)
    presenter.set_value(presenter.uuid_of("Options"), options)
    presenter.set_value(presenter.uuid_of("Correct answer"), correct)
    presenter.click("Ask the class")
    status = presenter.wait_html("poll-status", lambda c: 'data-status="open"' in c)
    return attribute(status, "data-poll")


def attribute(content: str, name: str) -> str:
    """One attribute of the first tag in ``content`` that has it (unescaped)."""
    match = re.search(rf'{name}="([^"]*)"', content)
    if match is None:
        raise LookupError(f"no {name} in {content[:200]}")
    return html.unescape(match.group(1))


def state_in(client: RawViserClient, timeout: float = 30.0) -> dict[str, Any]:
    """The client's ``data-testid="state"`` element as q, qd, qdd (SI) and params."""
    deadline = time.monotonic() + timeout
    while True:
        found = client.html_containing('data-testid="state"')
        if found:
            content = found[0]
            return {
                key: json.loads(attribute(content, f"data-{key}"))
                for key in ("q", "qd", "qdd", "params")
            }
        if time.monotonic() > deadline:
            raise TimeoutError("no state element")
        time.sleep(0.02)


def wait_until(condition: Any, timeout: float = 30.0, message: str = "condition") -> None:
    """Poll ``condition()`` until true."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise TimeoutError(f"{message} not met within {timeout} s")
        time.sleep(0.02)


@contextlib.contextmanager
def lecture_app(
    db: Path,
    *,
    features: tuple[str, ...] | None = None,
    name: str = "test lecture",
    arm: str = "lecture2",
) -> Iterator[LabApp]:
    """An in-process lecture server on 127.0.0.1 (port chosen by the OS), on ``arm``."""
    config = AppConfig(
        host="127.0.0.1",
        port=0,
        verbose=False,
        lecture=True,
        lecture_db=str(db),
        lecture_name=name,
        features=features,
        arm=arm,
    )
    app = start(config)
    try:
        assert app.wait_ready(WARM_UP_S), "the app did not warm up"
        assert not app.feature_errors, app.feature_errors
        assert getattr(app, "lecture", None) is not None
        yield app
    finally:
        lecture = getattr(app, "lecture", None)
        if lecture is not None:
            lecture.stop()
        app.stop()


def presenter_path(url: str) -> str:
    """The path of a presenter link (``/presenter/<key>``)."""
    match = re.search(r"^http://[^/]+(/presenter/\S+)$", url)
    assert match, url
    return match.group(1)


@contextlib.contextmanager
def lecture_process(
    *args: str, progress_db: Path | None = None
) -> Iterator[tuple[AppProcess, str]]:
    """The real server in lecture mode; yields it and its presenter URL.

    ``progress_db`` keeps the lessons' progress store out of the user's data
    directory (``RDL_PROGRESS_DB``); by default a file next to the poll file.
    """
    db_arg = args[args.index("--lecture-db") + 1] if "--lecture-db" in args else None
    if progress_db is None and db_arg is not None:
        progress_db = Path(db_arg).with_name("progress.sqlite3")
    old = os.environ.get("RDL_PROGRESS_DB")
    if progress_db is not None:
        os.environ["RDL_PROGRESS_DB"] = str(progress_db)
    try:
        with _lecture_process(*args) as running:
            yield running
    finally:
        if old is None:
            os.environ.pop("RDL_PROGRESS_DB", None)
        else:
            os.environ["RDL_PROGRESS_DB"] = old


@contextlib.contextmanager
def _lecture_process(*args: str) -> Iterator[tuple[AppProcess, str]]:
    with start_app("--lecture", *args, timeout=WARM_UP_S) as app:
        deadline = time.monotonic() + WARM_UP_S
        while PRESENTER_LINE.search(app.text()) is None:
            if time.monotonic() > deadline or app.proc.poll() is not None:
                raise RuntimeError(f"no presenter URL printed:\n{app.text()}")
            time.sleep(0.05)
        match = PRESENTER_LINE.search(app.text())
        assert match is not None
        yield app, match.group(1)
