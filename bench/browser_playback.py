"""Playback in headless Chromium: bytes per second and delivered arm frame rate, against a
minimal viser app that animates a 2-link arm at 30 Hz, measured in the same run.

    python bench/browser_playback.py [--seconds 6] [--rounds 4]

Both servers run as subprocesses on 127.0.0.1 and are measured in the same browser,
at full canvas size and at 5% of its pixels (``?fixedDpr=0.05``), in alternating
order (ABBA) because the machine is shared.

- minimal app: per browser, two boxes (the links) turned every 1/30 s and an HTML
  time readout, in one atomic message per frame;
- the app: the Simulate tab's Play (free swing, default settings).

Per page, over ``--seconds`` of play: the bytes of the websocket frames the page
receives (``ws.on("framereceived")``; viser's windows are zstd msgpack plus raw
buffers), the windows that carry an arm pose (a ``SetOrientationMessage``), and the
frames the page drew (``requestAnimationFrame`` callbacks). The delivered arm frame
rate is min(pose windows, drawn frames) per second.

Targets (issue 13): at most 60 kB/s per playing browser; delivered rate at least
0.8x the minimal app's at 5% pixels and 0.7x at full pixels.

``--followers`` also runs the app in lecture mode: the presenter's page plays and one
following student's page is measured the same way (bytes per second, pose windows
per second), with the presenter's own delivered rate in the same round; target at
most 60 kB/s per follower and a delivered rate within 0.8x of the presenter's.
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import msgspec
import zstandard

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from browser_support import (  # noqa: E402
    dismiss_notifications,
    free_port,
    launch_browser,
    start_app,
    stop_process,
    wait_http,
)

KB_TARGET = 60.0
RATE_TARGETS = {"full": 0.7, "dpr0.05": 0.8}

MINIMAL_APP = """
import math, sys, threading, time, viser
server = viser.ViserServer(host="127.0.0.1", port=int(sys.argv[1]), verbose=False)

@server.on_client_connect
def _(client):
    l1 = client.scene.add_box("/l1", dimensions=(0.5, 0.06, 0.04), position=(0, 0, 0))
    j2 = client.scene.add_frame("/l1/j2", show_axes=False, position=(0.5, 0, 0))
    l2 = client.scene.add_box("/l1/j2/l2", dimensions=(0.4, 0.05, 0.04))
    readout = client.gui.add_html('<span data-testid="t">t = 0.000 s</span>')

    def run():
        t0 = time.monotonic()
        while True:
            t = time.monotonic() - t0
            a, b = math.sin(2 * t), 0.8 * math.cos(3 * t)
            with client.atomic():
                l1.wxyz = (math.cos(a / 2), 0.0, 0.0, math.sin(a / 2))
                l2.wxyz = (math.cos(b / 2), 0.0, 0.0, math.sin(b / 2))
                readout.content = f'<span data-testid="t">t = {t:.3f} s</span>'
            client.flush()
            time.sleep(max(0.0, 1 / 30 - (time.monotonic() - t0 - t)))

    threading.Thread(target=run, daemon=True).start()

print("ready", flush=True)
while True:
    time.sleep(1.0)
"""

RAF_JS = """() => {
  window.__frames = 0;
  const tick = () => { window.__frames += 1; requestAnimationFrame(tick); };
  requestAnimationFrame(tick);
}"""


@contextlib.contextmanager
def minimal_server() -> Iterator[str]:
    port = free_port()
    proc = subprocess.Popen(
        [sys.executable, "-u", "-c", MINIMAL_APP, str(port)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        assert proc.stdout is not None
        proc.stdout.readline()
        url = f"http://127.0.0.1:{port}"
        wait_http(url)
        yield url
    finally:
        stop_process(proc)


class FrameLog:
    """Bytes and pose windows the page receives while ``on`` is set.

    Every window received while ``on`` is kept (decoded) for ``breakdown``; GUI
    elements are named by the label or first words of content they were created with.
    """

    def __init__(self) -> None:
        self.on = False
        self.bytes = 0
        self.windows = 0
        self.poses = 0
        self.kept: list[tuple[int, list[dict[str, Any]], list[int]]] = []
        self.gui_names: dict[str, str] = {}
        self._zstd = zstandard.ZstdDecompressor()

    def frame(self, payload: Any) -> None:
        if not isinstance(payload, bytes | bytearray):
            return
        size = int.from_bytes(payload[0:8], "little")
        compressed = int.from_bytes(payload[8:16], "little")
        try:
            inner = self._zstd.decompress(payload[16 : 16 + compressed], max_output_size=size)
            window = msgspec.msgpack.decode(inner)
        except (zstandard.ZstdError, msgspec.DecodeError):
            return
        messages = list(window.get("messages", ()))
        for m in messages:
            if m.get("type", "").startswith("Gui") and "uuid" in m and "props" in m:
                props = m["props"]
                text = props.get("label") or props.get("content") or props.get("title") or ""
                kind = m["type"].removeprefix("Gui").removesuffix("Message")
                if text:
                    self.gui_names[m["uuid"]] = f"{kind} {str(text)[:40]!r}"
            elif m.get("type") == "GuiUpdateMessage" and m.get("uuid") not in self.gui_names:
                content = m.get("updates", {}).get("content")
                if content:  # an element created empty: named by what it first shows
                    self.gui_names[m["uuid"]] = f"Html {str(content)[:40]!r}"
        if not self.on:
            return
        self.bytes += len(payload)
        self.windows += 1
        self.kept.append((len(payload), messages, list(window.get("binaryBufferLengths", ()))))
        if any(m.get("type") == "SetOrientationMessage" for m in messages):
            self.poses += 1

    def _key(self, message: dict[str, Any]) -> str:
        kind = str(message.get("type", "?")).removesuffix("Message")
        if "name" in message:
            return f"{kind} {message['name']}"
        if "uuid" in message:
            who = self.gui_names.get(message["uuid"], message["uuid"][:8])
            fields = ",".join(sorted(message.get("updates", {})))
            return f"{kind} {who} [{fields}]"
        return kind

    def breakdown(self) -> list[tuple[str, float, float, float]]:
        """Per message type and node, heaviest first: (key, uncompressed msgpack
        bytes per window, its share of the compressed window -- what the window
        shrinks by without it --, raw buffer bytes per window). The msgpack part is
        compressed on the wire (zstd level 1); the raw buffers (numpy arrays) are not."""
        zstd = zstandard.ZstdCompressor(level=1)
        packed: dict[str, int] = {}
        shrink: dict[str, int] = {}
        raw: dict[str, int] = {}
        for _size, messages, lengths in self.kept:
            keys = [self._key(m) for m in messages]
            whole = len(zstd.compress(msgspec.msgpack.encode(messages)))
            for key in set(keys):
                rest = [m for m, k in zip(messages, keys, strict=True) if k != key]
                without = len(zstd.compress(msgspec.msgpack.encode(rest)))
                shrink[key] = shrink.get(key, 0) + whole - without
            for m, key in zip(messages, keys, strict=True):
                packed[key] = packed.get(key, 0) + len(msgspec.msgpack.encode(m))
                raw[key] = raw.get(key, 0) + sum(
                    lengths[i] for i in _binary_indices(m) if i < len(lengths)
                )
        n = max(1, len(self.kept))
        rows = [(k, packed[k] / n, shrink[k] / n, raw.get(k, 0) / n) for k in packed]
        return sorted(rows, key=lambda r: -(r[2] + r[3]))


def _binary_indices(value: Any) -> Iterator[int]:
    """The ``__binary_index`` placeholders (viser's raw buffers) inside ``value``."""
    if isinstance(value, dict):
        if "__binary_index" in value:
            yield int(value["__binary_index"])
            return
        for v in value.values():
            yield from _binary_indices(v)
    elif isinstance(value, list | tuple):
        for v in value:
            yield from _binary_indices(v)


BREAKDOWNS: dict[str, list[tuple[str, float, float, float]]] = {}


def measure(context: Any, url: str, mode: str, query: str, seconds: float) -> dict[str, float]:
    log = FrameLog()
    page = context.new_page()
    page.on("websocket", lambda ws: ws.on("framereceived", log.frame))
    try:
        page.goto(url + ("?" + query if query else ""))
        if mode == "app":
            tab = page.get_by_role("tab", name="Simulate")
            tab.wait_for(timeout=180_000)
            tab.click(timeout=120_000)
            page.get_by_test_id("sim-time").wait_for(state="attached", timeout=60_000)
        else:
            page.get_by_test_id("t").wait_for(state="attached", timeout=60_000)
        page.wait_for_timeout(2000)
        dismiss_notifications(page)
        if mode == "app":
            page.get_by_role("button", name="Play").click(timeout=120_000)
            page.wait_for_timeout(1000)  # the first frames, the light panels
        page.evaluate(RAF_JS)
        start_frames = 0
        log.on = True
        page.wait_for_timeout(seconds * 1000)
        log.on = False
        drawn = float(page.evaluate("window.__frames")) - start_frames
        if mode == "app":
            page.get_by_role("button", name="Pause").click(timeout=120_000)
        BREAKDOWNS[f"{mode} {query or 'full'}"] = log.breakdown()
        return {
            "kB/s": log.bytes / 1000.0 / seconds,
            "windows/s": log.windows / seconds,
            "poses/s": log.poses / seconds,
            "drawn/s": drawn / seconds,
            "delivered/s": min(log.poses, drawn) / seconds,
        }
    finally:
        page.close()


def measure_followers(context: Any, seconds: float, rounds: int) -> list[dict[str, float]]:
    """Lecture mode: the presenter plays, one follower is measured (see the module doc)."""
    import tempfile

    from test_lecture_support import lecture_process

    out = []
    db = Path(tempfile.mkdtemp()) / "polls.sqlite3"
    with lecture_process("--lecture-db", str(db), "--lecture-name", "bench") as (server, url):
        for _ in range(rounds):
            logs = {"presenter": FrameLog(), "follower": FrameLog()}
            pages = {}
            for who, address in (("presenter", url), ("follower", server.url)):
                page = context.new_page()
                page.on("websocket", lambda ws, log=logs[who]: ws.on("framereceived", log.frame))
                page.goto(address)
                page.get_by_test_id("state").wait_for(state="attached", timeout=180_000)
                pages[who] = page
            try:
                presenter = pages["presenter"]
                tab = presenter.get_by_role("tab", name="Simulate")
                tab.wait_for(timeout=180_000)
                tab.click(timeout=120_000)
                presenter.wait_for_timeout(2000)
                for page in pages.values():
                    dismiss_notifications(page)
                presenter.get_by_role("button", name="Play").click(timeout=120_000)
                presenter.wait_for_timeout(1500)
                for page in pages.values():
                    page.evaluate(RAF_JS)
                for log in logs.values():
                    log.on = True
                presenter.wait_for_timeout(seconds * 1000)
                for log in logs.values():
                    log.on = False
                drawn = {w: float(p.evaluate("window.__frames")) for w, p in pages.items()}
                presenter.get_by_role("button", name="Pause").click(timeout=120_000)
                BREAKDOWNS["follower"] = logs["follower"].breakdown()
                row = {}
                for who, log in logs.items():
                    row[f"{who} kB/s"] = log.bytes / 1000.0 / seconds
                    row[f"{who} delivered/s"] = min(log.poses, drawn[who]) / seconds
                    row[f"{who} poses/s"] = log.poses / seconds
                out.append(row)
            finally:
                for page in pages.values():
                    page.close()
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=6.0)
    parser.add_argument("--rounds", type=int, default=4)
    parser.add_argument("--top", type=int, default=14, help="rows of the per-node breakdown")
    parser.add_argument("--followers", action="store_true", help="also measure a lecture follower")
    args = parser.parse_args()

    from playwright.sync_api import sync_playwright

    results: dict[tuple[str, str], list[dict[str, float]]] = {}
    with start_app() as app, minimal_server() as minimal_url, sync_playwright() as pw:
        context = launch_browser(pw)
        try:
            for r in range(args.rounds):
                order = [("minimal", minimal_url), ("app", app.url)]
                if r % 2:
                    order.reverse()
                for size, query in (("full", ""), ("dpr0.05", "fixedDpr=0.05")):
                    for mode, url in order:
                        got = measure(context, url, mode, query, args.seconds)
                        results.setdefault((mode, size), []).append(got)
            followers = (
                measure_followers(context, args.seconds, args.rounds) if args.followers else []
            )
        finally:
            context.close()

    def med(mode: str, size: str, key: str) -> float:
        return statistics.median(x[key] for x in results[(mode, size)])

    print(f"browser_playback: {args.rounds} rounds x {args.seconds:g} s of play per page")
    ok = True
    for size in ("full", "dpr0.05"):
        kb = med("app", size, "kB/s")
        ratio = med("app", size, "delivered/s") / med("minimal", size, "delivered/s")
        per_round = [
            a["delivered/s"] / b["delivered/s"]
            for a, b in zip(results[("app", size)], results[("minimal", size)], strict=True)
        ]
        good = kb <= KB_TARGET and ratio >= RATE_TARGETS[size]
        ok = ok and good
        print(
            f"  {size:<8} app {kb:6.1f} kB/s (minimal {med('minimal', size, 'kB/s'):5.1f}), "
            f"windows {med('app', size, 'windows/s'):4.1f}/s | delivered arm frames: "
            f"app {med('app', size, 'delivered/s'):4.1f}/s, minimal "
            f"{med('minimal', size, 'delivered/s'):4.1f}/s, ratio {ratio:.2f} "
            f"(target >= {RATE_TARGETS[size]}; kB/s target <= {KB_TARGET:g}) "
            f"{'PASS' if good else 'FAIL'}"
        )
        print("           ratio per round: " + ", ".join(f"{x:.2f}" for x in per_round))
        print(
            f"           drawn frames/s: app {med('app', size, 'drawn/s'):4.1f}, "
            f"minimal {med('minimal', size, 'drawn/s'):4.1f}"
        )
    if followers:

        def fmed(key: str) -> float:
            return statistics.median(x[key] for x in followers)

        kb = fmed("follower kB/s")
        ratio = fmed("follower delivered/s") / max(1e-9, fmed("presenter delivered/s"))
        good = kb <= KB_TARGET and ratio >= 0.8
        ok = ok and good
        print(
            f"  follower {kb:6.1f} kB/s (presenter {fmed('presenter kB/s'):5.1f}), pose windows "
            f"{fmed('follower poses/s'):4.1f}/s | delivered: follower "
            f"{fmed('follower delivered/s'):4.1f}/s, presenter "
            f"{fmed('presenter delivered/s'):4.1f}/s, ratio {ratio:.2f} (target >= 0.8; "
            f"kB/s target <= {KB_TARGET:g}) {'PASS' if good else 'FAIL'}"
        )
    for name, rows in BREAKDOWNS.items():
        if not (name.startswith("app") or name == "follower"):
            continue
        print(f"  what one window carries ({name}, last round), bytes per window:")
        print("      msgpack  zstd share   raw  message / node")
        for key, packed, share, raw in rows[: args.top]:
            print(f"    {packed:8.0f} {share:8.0f} {raw:7.0f}  {key}")
    print("overall:", "PASS" if ok else "FAIL")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
