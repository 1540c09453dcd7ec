"""Shared fixtures for the app and browser tests.

- ``app_server``: one real ``python -m app`` subprocess for the whole test session,
  bound to 127.0.0.1 on a free port (``.url``, ``.port``, ``.text()``).
- ``playwright_instance``, ``browser_context``: one headless Chromium for the session.
- ``app_page``: a fresh page (a new browser client, so a fresh state) on ``app_server``,
  returned once the panels are there; closed after the test.
- ``new_app_page``: a factory for more pages in one test (``new_app_page()``).
- ``artifacts_dir``: where tests save screenshots (``$RDL_ARTIFACTS`` or test-artifacts/).
- (autouse) ``RDL_PROGRESS_DB`` points at a tmp file, so no test writes lesson progress
  into the user's data directory.

Helpers (slider lookup, key presses paired with state changes, reading the test
hooks, a raw websocket client) are in tests/browser_support.py.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from browser_support import REPO_ROOT, AppProcess, launch_browser, open_app, start_app


@pytest.fixture(scope="session", autouse=True)
def _progress_store_in_tmp(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    """Every server a test starts keeps lesson progress under tmp, not in the user's data."""
    old = os.environ.get("RDL_PROGRESS_DB")
    os.environ["RDL_PROGRESS_DB"] = str(tmp_path_factory.mktemp("rdl") / "progress.sqlite3")
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("RDL_PROGRESS_DB", None)
        else:
            os.environ["RDL_PROGRESS_DB"] = old


@pytest.fixture(scope="module")
def server() -> Iterator[Any]:
    """A bare viser server on 127.0.0.1 (a free port), for tests of views and handles."""
    import viser

    s = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        yield s
    finally:
        s.stop()


@pytest.fixture(scope="session")
def app_server() -> Iterator[AppProcess]:
    with start_app() as app:
        yield app


@pytest.fixture(scope="session")
def playwright_instance() -> Iterator[Any]:
    from playwright.sync_api import sync_playwright

    pw = sync_playwright().start()
    try:
        yield pw
    finally:
        pw.stop()


@pytest.fixture(scope="session")
def browser_context(playwright_instance: Any) -> Iterator[Any]:
    context = launch_browser(playwright_instance)
    try:
        yield context
    finally:
        context.close()


@pytest.fixture
def new_app_page(browser_context: Any, app_server: AppProcess) -> Iterator[Callable[..., Any]]:
    pages: list[Any] = []

    def make(query: str = "") -> Any:
        page = open_app(browser_context, app_server.url, query=query)
        pages.append(page)
        return page

    try:
        yield make
    finally:
        for page in pages:
            page.close()


@pytest.fixture
def app_page(new_app_page: Callable[..., Any]) -> Any:
    return new_app_page()


@pytest.fixture(scope="session")
def artifacts_dir() -> Path:
    path = Path(os.environ.get("RDL_ARTIFACTS", REPO_ROOT / "test-artifacts"))
    path.mkdir(parents=True, exist_ok=True)
    return path
