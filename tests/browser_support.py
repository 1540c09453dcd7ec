"""Helpers for tests that drive the real app: a server subprocess, headless Chromium,
viser widgets found by their label, the test hooks read back, and a raw websocket
client that speaks viser's wire format (for sending what a browser never would).

Fixtures built on these live in tests/conftest.py; other test modules may import
this module directly (``from tests.browser_support import ...`` or, with tests/ on
sys.path as pytest sets it up, ``import browser_support``).
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import re
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

REPO_ROOT = Path(__file__).resolve().parent.parent
CHROMIUM_PATH = os.environ.get("RDL_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
VIEWPORT = {"width": 1280, "height": 800}
READY_PATTERN = re.compile(r"ready: open (http://\S+)")
TERM_KEYS = ("inertial", "coupling", "centripetal", "coriolis", "gravity", "total")
PARAM_KEYS = ("m1", "m2", "l1", "l2", "lc1", "lc2", "I1", "I2", "g")


# ----------------------------------------------------------------------------- server


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_http(url: str, timeout: float = 30.0) -> None:
    """Block until ``url`` answers HTTP 200 (raises TimeoutError otherwise)."""
    deadline = time.monotonic() + timeout
    last: Exception | None = None
    while time.monotonic() < deadline:
        try:
            with urllib.request.urlopen(url, timeout=2.0) as response:
                if response.status == 200:
                    return
        except OSError as exc:
            last = exc
        time.sleep(0.02)
    raise TimeoutError(f"{url} did not answer within {timeout} s ({last})")


@dataclass
class AppProcess:
    """A running ``python -m app`` subprocess bound to 127.0.0.1."""

    proc: subprocess.Popen[str]
    url: str
    port: int
    output: list[str] = field(default_factory=list)

    def text(self) -> str:
        """Everything the server printed so far (stdout and stderr)."""
        return "".join(self.output)


@contextlib.contextmanager
def start_app(*args: str, timeout: float = 60.0, cwd: Path | None = None) -> Iterator[AppProcess]:
    """Start the real server (``python -m app --host 127.0.0.1 --port <free> *args``).

    Yields once it prints its ready line and answers HTTP; stops it (SIGINT, the
    same as Ctrl-C) afterwards.
    """
    port = free_port()
    cmd = [sys.executable, "-u", "-m", "app", "--host", "127.0.0.1", "--port", str(port), *args]
    env = dict(
        os.environ, PYTHONPATH=str(REPO_ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")
    )
    proc = subprocess.Popen(
        cmd,
        cwd=str(cwd or REPO_ROOT),
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    app = AppProcess(proc=proc, url="", port=port)
    ready = threading.Event()

    def pump() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            app.output.append(line)
            match = READY_PATTERN.search(line)
            if match and not ready.is_set():
                app.url = match.group(1)
                app.port = int(app.url.rsplit(":", 1)[1])
                ready.set()
        ready.set()

    threading.Thread(target=pump, daemon=True).start()
    try:
        if not ready.wait(timeout) or not app.url:
            raise RuntimeError(f"server did not start: {app.text()}")
        wait_http(app.url, timeout)
        yield app
    finally:
        stop_process(proc)


@contextlib.contextmanager
def start_app_with_progress(db: Path, *args: str) -> Iterator[AppProcess]:
    """``start_app(*args)`` with the lessons' progress kept in ``db`` (RDL_PROGRESS_DB),
    not in the user's data directory; the variable is put back afterwards."""
    old = os.environ.get("RDL_PROGRESS_DB")
    os.environ["RDL_PROGRESS_DB"] = str(db)
    try:
        with start_app(*args) as app:
            yield app
    finally:
        if old is None:
            os.environ.pop("RDL_PROGRESS_DB", None)
        else:
            os.environ["RDL_PROGRESS_DB"] = old


def stop_process(proc: subprocess.Popen[str], timeout: float = 15.0) -> int:
    """Ctrl-C the process (SIGINT) and wait; kill it if it does not stop."""
    if proc.poll() is None:
        proc.send_signal(2)  # SIGINT
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)
    return int(proc.returncode)


# ----------------------------------------------------------------------------- browser


def launch_browser(playwright: Any, *, viewport: dict[str, int] | None = None) -> Any:
    """A persistent headless Chromium context (software WebGL works with these flags)."""
    return playwright.chromium.launch_persistent_context(
        tempfile.mkdtemp(prefix="rdl-chromium-"),
        executable_path=CHROMIUM_PATH,
        headless=True,
        args=CHROMIUM_ARGS,
        viewport=viewport or VIEWPORT,
    )


def dismiss_notifications(page: Any) -> None:
    """Close viser's notifications (e.g. "Software WebGL rendering detected")."""
    for button in page.locator(".mantine-Notification-root button").all():
        with contextlib.suppress(Exception):
            button.click(timeout=1000)


def open_app(context: Any, url: str, *, query: str = "", timeout: float = 60.0) -> Any:
    """A new page on the app, returned once the panels and sliders are there."""
    page = context.new_page()
    page.goto(url + (("?" + query) if query else ""))
    wait_ready(page, timeout=timeout)
    return page


def wait_ready(page: Any, timeout: float = 60.0) -> None:
    """Wait for the state element, every torque value and the θ1 slider."""
    ms = timeout * 1000
    page.get_by_test_id("state").wait_for(state="attached", timeout=ms)
    page.get_by_test_id("tau2-total").wait_for(state="attached", timeout=ms)
    page.locator("label", has_text="θ1 (").first.wait_for(timeout=ms)
    page.locator("canvas").first.wait_for(timeout=ms)
    dismiss_notifications(page)


def label_target_id(page: Any, label_start: str) -> str:
    """The ``for`` id of the first <label> whose text begins with ``label_start``."""
    target = page.evaluate(
        """(start) => {
            for (const el of document.querySelectorAll('label')) {
                // data-rdl-for: the slider's root, kept when the page points `for`
                // at the slider's number box (app/views/a11y.py)
                const target = el.dataset.rdlFor || el.htmlFor;
                if (el.textContent.trim().startsWith(start) && target) return target;
            }
            return null;
        }""",
        label_start,
    )
    if not target:
        raise LookupError(f"no label starting with {label_start!r}")
    return str(target)


def slider_root(page: Any, label_start: str) -> Any:
    """The ``div.mantine-Slider-root`` of the slider whose label begins ``label_start``."""
    return page.locator(f'[id="{label_target_id(page, label_start)}"]')


def slider_thumb(page: Any, label_start: str) -> Any:
    """The slider's thumb (role=slider, with aria-valuenow)."""
    return slider_root(page, label_start).locator('[role="slider"]')


def slider_entry(page: Any, label_start: str) -> Any:
    """The number box next to a slider (``input.mantine-NumberInput-input``)."""
    return (
        slider_root(page, label_start)
        .locator("xpath=..")
        .locator("input.mantine-NumberInput-input")
    )


def number_input(page: Any, label_start: str) -> Any:
    """A number or parameter box (a real <input>) by the beginning of its label.

    A viser number input carries the id its label's ``for`` names; a text input
    (the arm-parameter boxes, read on the server) does not, so the box is then the
    input in the label's row.
    """
    target = label_target_id(page, label_start)
    by_id = page.locator(f'[id="{target}"]')
    row = (
        page.locator(f'label[for="{target}"], label[data-rdl-for="{target}"]')
        .locator("xpath=ancestor::div[.//input][1]")
        .locator("input")
    )
    return by_id.or_(row).first


def read_state(page: Any) -> dict[str, Any]:
    """The ``data-testid="state"`` element: q, qd, qdd (lists, SI) and params (dict)."""
    el = page.get_by_test_id("state")
    return {
        "q": json.loads(el.get_attribute("data-q")),
        "qd": json.loads(el.get_attribute("data-qd")),
        "qdd": json.loads(el.get_attribute("data-qdd")),
        "params": json.loads(el.get_attribute("data-params")),
    }


def read_value(page: Any, test_id: str) -> float:
    """``float(data-value)`` of the element with ``data-testid=test_id``."""
    return float(page.get_by_test_id(test_id).get_attribute("data-value"))


def read_torques(page: Any) -> dict[str, float]:
    """Every tau{i}-{term} value on the page, keyed by test id."""
    raw = page.evaluate(
        """() => Object.fromEntries(
            [...document.querySelectorAll('[data-testid^="tau"]')]
              .map(el => [el.dataset.testid, el.dataset.value]))"""
    )
    return {k: float(v) for k, v in raw.items()}


def wait_for_state(
    page: Any, predicate: Callable[[dict[str, Any]], bool], timeout: float = 10.0
) -> dict[str, Any]:
    """Poll the state element until ``predicate(state)``; return that state."""
    deadline = time.monotonic() + timeout
    state = read_state(page)
    while not predicate(state):
        if time.monotonic() > deadline:
            raise TimeoutError(f"state never matched; last: {state}")
        page.wait_for_timeout(20)  # Playwright delivers page events only inside its calls
        state = read_state(page)
    return state


def press_slider(
    page: Any, label_start: str, key: str, times: int = 1, timeout: float = 10.0
) -> dict[str, Any]:
    """Press ``key`` (ArrowRight, ArrowLeft, ...) on a slider ``times`` times.

    Each press is paired with the change it causes: the next press waits until
    the state element differs from what it was before this one. Returns the state.
    """
    thumb = slider_thumb(page, label_start)
    thumb.focus()
    state = read_state(page)
    for _ in range(times):
        before = json.dumps(state, sort_keys=True)
        thumb.press(key)
        state = wait_for_state(
            page, lambda s, b=before: json.dumps(s, sort_keys=True) != b, timeout
        )
    return state


def isclose(a: float, b: float, rel: float = 1e-9, abs_tol: float = 1e-12) -> bool:
    """``math.isclose`` with an absolute floor for terms that are exactly zero."""
    return math.isclose(a, b, rel_tol=rel, abs_tol=abs_tol)


def png_pixel_std(png: bytes) -> float:
    """Standard deviation of the grey levels of a PNG image (0 for a blank one)."""
    import numpy as np
    from PIL import Image

    image = np.asarray(Image.open(io.BytesIO(png)).convert("L"), dtype=np.float64)
    return float(image.std())


# ----------------------------------------------------------------------------- raw websocket


def camera_message(**changes: Any) -> dict[str, Any]:
    """viser's ViewerCameraMessage as a browser sends it (a 1280 x 800 view from +z),
    with ``changes`` applied (e.g. ``position=(1.0, 0.5, 4.0)``)."""
    message: dict[str, Any] = {
        "type": "ViewerCameraMessage",
        "wxyz": (1.0, 0.0, 0.0, 0.0),
        "position": (0.0, 0.0, 5.0),
        "fov": 0.7,
        "near": 0.01,
        "far": 1000.0,
        "image_height": 800,
        "image_width": 1280,
        "look_at": (0.0, 0.0, 0.0),
        "up_direction": (0.0, 1.0, 0.0),
    }
    message.update(changes)
    return message


class RawViserClient:
    """A websocket client speaking viser's protocol, without a browser.

    It can send anything (NaN, inf, huge numbers, other handles' ids), which a real
    browser would not. Incoming windows are decoded into message dicts in
    ``messages``; ``gui`` maps a GUI element's uuid to its latest props.
    """

    def __init__(
        self,
        url: str,
        *,
        timeout: float = 20.0,
        headers: dict[str, str] | None = None,
        decode: bool = True,
    ) -> None:
        import viser
        from websockets.sync.client import connect

        ws_url = url.replace("http://", "ws://", 1)
        self.ws = connect(
            ws_url,
            subprotocols=[f"viser-v{viser.__version__}"],  # type: ignore[list-item]
            max_size=None,
            open_timeout=timeout,
            additional_headers=headers,
        )
        self.messages: list[dict[str, Any]] = []
        self.gui: dict[str, dict[str, Any]] = {}
        self.decode = decode
        """False: read and drop every window without decoding it (a benchmark's client,
        so that its own decoding does not share the server process's CPU)."""
        self._lock = threading.Lock()
        self._closed = False
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self.send_camera()

    # --------------------------------------------------------------- receiving

    def _read(self) -> None:
        import msgspec
        import zstandard

        decompressor = zstandard.ZstdDecompressor()
        while not self._closed:
            try:
                raw = self.ws.recv(timeout=0.5)
            except TimeoutError:
                continue
            except Exception:
                return
            if not isinstance(raw, bytes) or not self.decode:
                continue
            size = int.from_bytes(raw[0:8], "little")
            compressed = int.from_bytes(raw[8:16], "little")
            inner = decompressor.decompress(raw[16 : 16 + compressed], max_output_size=size)
            window = msgspec.msgpack.decode(inner)
            with self._lock:
                for message in window.get("messages", ()):
                    self.messages.append(message)
                    self._track(message)

    def _track(self, message: dict[str, Any]) -> None:
        kind = message.get("type", "")
        if kind == "ResetGuiMessage":  # an arm switch rebuilds the page
            self.gui.clear()
        elif kind == "GuiRemoveMessage":
            self.gui.pop(message.get("uuid", ""), None)
        elif kind.startswith("Gui") and "uuid" in message and "props" in message:
            self.gui[message["uuid"]] = dict(message["props"])
        elif kind == "GuiUpdateMessage" and message.get("uuid") in self.gui:
            self.gui[message["uuid"]].update(message.get("updates", {}))

    def uuid_for_label(self, label_start: str, timeout: float = 20.0) -> str:
        """The uuid of the GUI element whose label begins with ``label_start``."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self._lock:
                for uuid, props in self.gui.items():
                    label = props.get("label")
                    if isinstance(label, str) and label.startswith(label_start):
                        return uuid
            time.sleep(0.02)
        raise LookupError(f"no GUI element labelled {label_start!r}")

    def html_containing(self, needle: str) -> list[str]:
        """Current contents of the HTML elements that contain ``needle``."""
        with self._lock:
            return [
                str(p["content"])
                for p in self.gui.values()
                if isinstance(p.get("content"), str) and needle in p["content"]
            ]

    def wait_for(self, condition: Callable[[], bool], timeout: float = 10.0) -> None:
        """Poll ``condition()`` until it is true."""
        deadline = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > deadline:
                raise TimeoutError("condition not met")
            time.sleep(0.02)

    # --------------------------------------------------------------- sending

    def send(self, message: dict[str, Any]) -> None:
        """Send one message dict (it must carry its "type")."""
        import msgspec

        self.ws.send(msgspec.msgpack.encode(message))

    def send_camera(self) -> None:
        """The camera message a browser sends first; the server then creates the client."""
        self.send(camera_message())

    def set_value(self, uuid: str, value: Any) -> None:
        """What a browser sends when a widget changes: GuiUpdateMessage {value}."""
        self.send({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": value}})

    def close(self) -> None:
        """Close the socket."""
        self._closed = True
        with contextlib.suppress(Exception):
            self.ws.close()
        self._reader.join(timeout=2.0)


def values_from_html(contents: Sequence[str]) -> dict[str, float]:
    """Parse ``data-testid="tau..." data-value="..."`` pairs out of HTML strings."""
    out: dict[str, float] = {}
    for text in contents:
        for match in re.finditer(r'data-testid="(tau\d-\w+)" data-value="([^"]+)"', text):
            out[match.group(1)] = float(match.group(2))
    return out
