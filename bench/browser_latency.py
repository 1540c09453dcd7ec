"""Slider key press to updated DOM, in headless Chromium: the app against a minimal viser app.

Both servers run as subprocesses on 127.0.0.1 and are measured in the same run,
in the same browser, at full canvas size and at 5% of its pixels (``?fixedDpr=0.05``,
which approximates a real GPU: software WebGL makes full-size frames far slower).

Each key press is paired with the change it caused: a keydown listener stamps the
press (``performance.now()``), a MutationObserver stamps the moment the page shows
the value that press must produce, and the next press waits for that stamp. So a
backlog of merged updates cannot hide: every sample is one press, one change.

- minimal app: one per-browser slider and one HTML element showing its value;
- the app: the θ1 slider; the change is the state element's ``data-q`` showing the
  new θ1 (the torque panel, matrices and scene are updated in the same atomic
  message).

With ``--arm NAME`` the app opens that arm (the robot room: ``--arm arm6`` for the
6-DOF figure of docs; the θ1 slider and ``data-q`` as above).

Usage: python bench/browser_latency.py [--presses N] [--rounds R] [--arm NAME]
Targets: app / minimal <= 1.5 at 5% pixels and <= 1.75 at full size: the ratio of
the pooled medians (every press of every round) decides. The median of the
per-round ratios is printed beside it: on a busy machine one noisy round moves the
pooled ratio less than it moves a single round, and the two should agree.
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from browser_support import (  # noqa: E402
    dismiss_notifications,
    free_port,
    label_target_id,
    launch_browser,
    start_app,
    stop_process,
    wait_http,
)

TARGETS = {"full": 1.75, "dpr0.05": 1.5}

MINIMAL_APP = """
import sys, time, viser
server = viser.ViserServer(host="127.0.0.1", port=int(sys.argv[1]), verbose=False)

@server.on_client_connect
def _(client):
    slider = client.gui.add_slider("x", min=0.0, max=100.0, step=1.0, initial_value=50.0)
    value = client.gui.add_html('<span data-testid="value" data-value="50.0">50.0</span>')

    @slider.on_update
    def _(_event):
        v = slider.value
        value.content = f'<span data-testid="value" data-value="{v!r}">{v}</span>'

print("ready", flush=True)
while True:
    time.sleep(1.0)
"""

# Installed in the page: stamps key presses and the moment the expected value shows.
PROBE_JS = """
(mode) => {
  const probe = {t0: null, hit: null, expect: null, mode: mode};
  window.__probe = probe;
  document.addEventListener('keydown', () => { probe.t0 = performance.now(); }, true);
  const current = () => {
    if (probe.mode === 'app') {
      const el = document.querySelector('[data-testid="state"]');
      return el ? JSON.parse(el.dataset.q)[0] : null;
    }
    const el = document.querySelector('[data-testid="value"]');
    return el ? parseFloat(el.dataset.value) : null;
  };
  probe.current = current;
  new MutationObserver(() => {
    if (probe.expect === null || probe.hit !== null) return;
    const v = current();
    if (v !== null && Math.abs(v - probe.expect) <= 1e-9 * (1 + Math.abs(probe.expect))) {
      probe.hit = performance.now();
    }
  }).observe(document.body, {subtree: true, childList: true, attributes: true,
                             characterData: true});
}
"""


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


def measure(context: Any, url: str, mode: str, query: str, presses: int) -> list[float]:
    """Latencies (ms) of ``presses`` paired key presses on one fresh page."""
    page = context.new_page()
    try:
        page.goto(url + ("?" + query if query else ""))
        if mode == "app":
            page.get_by_test_id("state").wait_for(state="attached", timeout=60_000)
            label, step, scale = "θ1", 1.0, 3.141592653589793 / 180.0
        else:
            page.get_by_test_id("value").wait_for(state="attached", timeout=60_000)
            label, step, scale = "x", 1.0, 1.0
        page.wait_for_timeout(2000)  # let meshes arrive and the first frames render
        dismiss_notifications(page)
        page.evaluate(PROBE_JS, mode)
        thumb = page.locator(f'[id="{label_target_id(page, label)}"] [role="slider"]')
        thumb.focus()
        samples: list[float] = []
        value = float(page.evaluate("window.__probe.current()"))
        for k in range(presses + 4):  # 4 warm-up presses
            key = "ArrowRight" if (k // 10) % 2 == 0 else "ArrowLeft"
            value += (step if key == "ArrowRight" else -step) * scale
            page.evaluate("(v) => { window.__probe.expect = v; window.__probe.hit = null; }", value)
            thumb.press(key)
            page.wait_for_function("window.__probe.hit !== null", timeout=30_000)
            t0, hit = page.evaluate("[window.__probe.t0, window.__probe.hit]")
            if k >= 4:
                samples.append(float(hit) - float(t0))
        return samples
    finally:
        page.close()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--presses", type=int, default=20, help="per page and round")
    parser.add_argument("--rounds", type=int, default=6)
    parser.add_argument("--arm", default="lecture2", help="the arm the app opens")
    args = parser.parse_args()

    from playwright.sync_api import sync_playwright

    results: dict[tuple[str, str], list[float]] = {}
    round_ratios: dict[str, list[float]] = {"full": [], "dpr0.05": []}
    with (
        start_app(*(() if args.arm == "lecture2" else ("--arm", args.arm))) as app,
        minimal_server() as minimal_url,
        sync_playwright() as pw,
    ):
        context = launch_browser(pw)
        try:
            for r in range(args.rounds):
                # ABBA order within a round, so a drift in machine load hits both alike.
                order = [("minimal", minimal_url), ("app", app.url)]
                if r % 2:
                    order.reverse()
                for size, query in (("full", ""), ("dpr0.05", "fixedDpr=0.05")):
                    medians = {}
                    for mode, url in order:
                        samples = measure(context, url, mode, query, args.presses)
                        results.setdefault((mode, size), []).extend(samples)
                        medians[mode] = statistics.median(samples)
                    round_ratios[size].append(medians["app"] / medians["minimal"])
        finally:
            context.close()

    print(
        f"browser_latency: key press -> updated DOM, {args.rounds} rounds x {args.presses}, "
        f"arm {args.arm}"
    )
    ok = True
    for size in ("full", "dpr0.05"):
        base = statistics.median(results[("minimal", size)])
        mine = statistics.median(results[("app", size)])
        p90_base = statistics.quantiles(results[("minimal", size)], n=10)[-1]
        p90_mine = statistics.quantiles(results[("app", size)], n=10)[-1]
        ratio = mine / base
        per_round = ", ".join(f"{x:.2f}" for x in round_ratios[size])
        per_round += f" (median {statistics.median(round_ratios[size]):.2f})"
        target = TARGETS[size]
        verdict = "PASS" if ratio <= target else "FAIL"
        ok = ok and ratio <= target
        print(
            f"  {size:<8} minimal median {base:6.1f} ms (p90 {p90_base:6.1f}) | "
            f"app median {mine:6.1f} ms (p90 {p90_mine:6.1f}) | "
            f"ratio {ratio:.2f} (target <= {target}) {verdict}"
        )
        print(f"           ratio per round: {per_round}")
    print("overall:", "PASS" if ok else "FAIL")
    time.sleep(0.1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
