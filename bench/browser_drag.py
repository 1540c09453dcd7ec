"""Dragging a slider with the real mouse: torque updates per second shown by the page,
against a minimal viser app (one slider, one HTML value) in the same run and browser.

    python bench/browser_drag.py [--seconds 4] [--rounds 4]

Both servers run as subprocesses on 127.0.0.1 (the minimal app is the one of
bench/browser_latency.py), at full canvas size and at ``?fixedDpr=0.05``, in
alternating order. On each page the mouse presses the slider's thumb and sweeps it
back and forth along the track for ``--seconds``; a MutationObserver counts the
distinct values the page shows: the app's ``tau2-total`` (the θ2 slider), the
minimal app's value. Target (issue 13): app / minimal >= 0.8 at both pixel settings.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "bench"))

from browser_latency import minimal_server  # noqa: E402
from browser_support import (  # noqa: E402
    dismiss_notifications,
    label_target_id,
    launch_browser,
    start_app,
)

TARGET = 0.8

COUNT_JS = """(testid) => {
  const probe = {changes: 0, last: null};
  window.__drag = probe;
  const read = () => {
    const el = document.querySelector(`[data-testid="${testid}"]`);
    return el ? el.dataset.value : null;
  };
  probe.last = read();
  new MutationObserver(() => {
    const v = read();
    if (v !== null && v !== probe.last) { probe.changes += 1; probe.last = v; }
  }).observe(document.body, {subtree: true, childList: true, attributes: true,
                             characterData: true});
}"""


def measure(context: Any, url: str, mode: str, query: str, seconds: float) -> float:
    """Value changes per second the page shows while the mouse drags the slider."""
    page = context.new_page()
    try:
        page.goto(url + ("?" + query if query else ""))
        testid, label = ("tau2-total", "θ2 (") if mode == "app" else ("value", "x")
        page.get_by_test_id(testid).wait_for(state="attached", timeout=180_000)
        page.wait_for_timeout(2000)
        dismiss_notifications(page)
        root = page.locator(f'[id="{label_target_id(page, label)}"]')
        track = root.bounding_box()
        thumb = root.locator('[role="slider"]').bounding_box()
        assert track is not None and thumb is not None
        page.evaluate(COUNT_JS, testid)
        y = thumb["y"] + thumb["height"] / 2
        left, right = track["x"] + 4, track["x"] + track["width"] - 4
        page.mouse.move(thumb["x"] + thumb["width"] / 2, y)
        page.mouse.down()
        began = time.monotonic()
        steps = int(seconds * 60)  # a mouse move every ~16 ms, like a real hand
        for k in range(steps):
            phase = (k % 120) / 120.0  # a sweep there and back every 2 s
            frac = 2 * phase if phase < 0.5 else 2 - 2 * phase
            page.mouse.move(left + (right - left) * frac, y)
            page.wait_for_timeout(16)
        page.mouse.up()
        page.wait_for_timeout(300)
        elapsed = time.monotonic() - began  # the moves take longer than planned when busy
        changes = float(page.evaluate("window.__drag.changes"))
        return changes / elapsed
    finally:
        page.close()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=4.0)
    parser.add_argument("--rounds", type=int, default=4)
    args = parser.parse_args()

    from playwright.sync_api import sync_playwright

    rates: dict[tuple[str, str], list[float]] = {}
    with start_app() as app, minimal_server() as minimal_url, sync_playwright() as pw:
        context = launch_browser(pw)
        try:
            for r in range(args.rounds):
                order = [("minimal", minimal_url), ("app", app.url)]
                if r % 2:
                    order.reverse()
                for size, query in (("full", ""), ("dpr0.05", "fixedDpr=0.05")):
                    for mode, url in order:
                        rate = measure(context, url, mode, query, args.seconds)
                        rates.setdefault((mode, size), []).append(rate)
        finally:
            context.close()

    print(f"browser_drag: mouse drag on a slider, {args.rounds} rounds x {args.seconds:g} s")
    ok = True
    for size in ("full", "dpr0.05"):
        app_rate = statistics.median(rates[("app", size)])
        base = statistics.median(rates[("minimal", size)])
        ratio = app_rate / base
        ok = ok and ratio >= TARGET
        per_round = ", ".join(
            f"{a / b:.2f}"
            for a, b in zip(rates[("app", size)], rates[("minimal", size)], strict=True)
        )
        print(
            f"  {size:<8} app {app_rate:5.1f} updates/s, minimal {base:5.1f}/s, ratio "
            f"{ratio:.2f} (target >= {TARGET}) {'PASS' if ratio >= TARGET else 'FAIL'}"
        )
        print(f"           ratio per round: {per_round}")
    print("overall:", "PASS" if ok else "FAIL")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
