"""An honest student's latency while others churn connections or flood messages.

    python bench/churn_flood.py [--rounds 3] [--moves 100] [--churn 500]
                                [--flood-rate 10000] [--flood-seconds 10]
                                [--class-clients 60] [--class-seconds 25]
                                [--interval 0.05]

A fresh plain-mode server (``python -m app --host 127.0.0.1 --port 0``, default
limits). One honest raw websocket client moves its θ1 slider, waiting
``--interval`` seconds after each answer (20 moves a second at most, as a hand
dragging a slider; under the per-client limit of 25), and times each move: from
sending the value to receiving the redrawn state element (``data-testid="state"``)
that holds it. The churn loop lasts about 2 s, so at the old 0.25 s only five moves
fell in it and its "p95" was the worst of five. Per round:

1. quiet: the honest client alone (the baseline, measured in the same run);
2. churn: tests/hostile_clients.py --mode churn, ``--churn`` connects that each
   send a camera message and close at once (the issue's loop);
3. flood: one client sending strings where numbers belong at ``--flood-rate``
   messages a second for ``--flood-seconds``;
4. class: ``--class-clients`` clients (hostile_clients.py --mode updates) each
   sending well-formed slider moves at the allowed 25 a second for
   ``--class-seconds``, every one of which runs the app's callbacks on viser's
   shared pool (the per-client cap, app.viser_compat.lanes, is what keeps the
   honest client's moves from queueing behind theirs);

and the server's RSS after each round (after a few seconds' rest). It prints
p50/p95 per phase and p95 as a multiple of the quiet p95, then the churn moves of
every round pooled against the quiet moves of every round. Target (issue 12): p95
during churn under 2x quiet; RSS flat over the rounds. 127.0.0.1 only.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import html
import json
import math
import os
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import msgspec
import viser
import zstandard

REPO = Path(__file__).resolve().parent.parent
HOST = "127.0.0.1"
SUBPROTOCOL = f"viser-v{viser.__version__}"
READY = re.compile(r"ready: open http://127\.0\.0\.1:(\d+)")
CAMERA = {
    "type": "ViewerCameraMessage", "wxyz": (1.0, 0.0, 0.0, 0.0), "position": (0.0, 0.0, 5.0),
    "fov": 0.7, "near": 0.01, "far": 1000.0, "image_height": 800, "image_width": 1280,
    "look_at": (0.0, 0.0, 0.0), "up_direction": (0.0, 1.0, 0.0),
}  # fmt: skip


def rss_mib(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return math.nan


class Honest:
    """One raw client that moves θ1 and times each move to its redrawn state."""

    def __init__(self) -> None:
        self.ws: Any = None
        self.slider: str | None = None
        self.q1 = math.nan
        self.changed = asyncio.Event()

    async def connect(self, port: int) -> None:
        from websockets.asyncio.client import connect

        self.ws = await connect(
            f"ws://{HOST}:{port}/", subprotocols=[SUBPROTOCOL],  # type: ignore[list-item]
            max_size=None, open_timeout=120, ping_interval=None, compression=None,
        )  # fmt: skip
        self.reader = asyncio.create_task(self._read())
        await self.ws.send(msgspec.msgpack.encode(CAMERA))
        while self.slider is None or math.isnan(self.q1):
            await asyncio.sleep(0.05)

    async def _read(self) -> None:
        decompressor = zstandard.ZstdDecompressor()
        with contextlib.suppress(Exception):
            while True:
                raw = await self.ws.recv()
                size = int.from_bytes(raw[0:8], "little")
                compressed = int.from_bytes(raw[8:16], "little")
                inner = decompressor.decompress(raw[16 : 16 + compressed], max_output_size=size)
                for m in msgspec.msgpack.decode(inner).get("messages", ()):
                    kind = m.get("type", "")
                    props = m.get("props") or m.get("updates") or {}
                    label = props.get("label")
                    if kind == "GuiSliderMessage" and str(label).startswith("θ1"):
                        self.slider = m["uuid"]
                    content = props.get("content")
                    if isinstance(content, str) and 'data-testid="state"' in content:
                        found = re.search(r'data-q="([^"]*)"', content)
                        if found:
                            self.q1 = json.loads(html.unescape(found.group(1)))[0]
                            self.changed.set()

    async def move(self, degrees: float, timeout: float = 60.0) -> float:
        want = math.radians(degrees)
        update = {"type": "GuiUpdateMessage", "uuid": self.slider, "updates": {"value": degrees}}
        start = time.perf_counter()
        await self.ws.send(msgspec.msgpack.encode(update))
        while abs(self.q1 - want) > 1e-9:
            self.changed.clear()
            remaining = timeout - (time.perf_counter() - start)
            if remaining <= 0:
                return math.inf
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self.changed.wait(), remaining)
        return time.perf_counter() - start


INTERVAL_S = 0.05
"""Seconds between one move's answer and the next move (``--interval``)."""


async def drive(honest: Honest, moves: int, stop: asyncio.Event | None = None) -> list[float]:
    times: list[float] = []
    k = 0
    while k < moves or (stop is not None and not stop.is_set()):
        degrees = 10.0 + (k % 50) * 1.5 + (0.25 if k % 2 else 0.0)
        times.append(await honest.move(degrees))
        k += 1
        await asyncio.sleep(INTERVAL_S)
        if stop is not None and stop.is_set() and k >= 5:
            break
    return times


async def with_attack(honest: Honest, port: int, args: list[str]) -> tuple[list[float], str]:
    script = REPO / "tests" / "hostile_clients.py"
    proc = await asyncio.create_subprocess_exec(
        sys.executable, str(script), str(port), *args, stdout=subprocess.PIPE
    )
    stop = asyncio.Event()
    task = asyncio.create_task(drive(honest, 0, stop))
    out, _ = await proc.communicate()
    stop.set()
    times = await task
    return times, out.decode().strip()


def summary(name: str, times: list[float], quiet_p95: float | None) -> str:
    finite = sorted(t for t in times if math.isfinite(t))
    lost = len(times) - len(finite)
    if not finite:
        return f"{name:>6}: no move came back ({lost} lost)"
    p50 = statistics.median(finite) * 1000
    p95 = finite[min(len(finite) - 1, math.ceil(0.95 * len(finite)) - 1)] * 1000
    ratio = f"  p95 = {p95 / quiet_p95:.2f}x quiet" if quiet_p95 else ""
    return f"{name:>6}: n={len(times):3d} p50 {p50:7.1f} ms  p95 {p95:7.1f} ms{ratio}" + (
        f"  ({lost} never came back)" if lost else ""
    )


def p95_ms(times: list[float]) -> float:
    finite = sorted(t for t in times if math.isfinite(t))
    return finite[min(len(finite) - 1, math.ceil(0.95 * len(finite)) - 1)] * 1000


async def main_async(ns: argparse.Namespace) -> int:
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env.pop("RDL_SESSION_RATE", None)  # the default limits are what is measured
    server = subprocess.Popen(
        [sys.executable, "-u", "-m", "app", "--host", HOST, "--port", "0"],
        cwd=str(REPO), env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    try:
        assert server.stdout is not None
        port = None
        deadline = time.monotonic() + 240
        while port is None and time.monotonic() < deadline:
            line = await asyncio.to_thread(server.stdout.readline)
            found = READY.search(line)
            port = int(found.group(1)) if found else None
        if port is None:
            raise RuntimeError("the server did not start")
        # Drain the server's output (its warnings) so it never blocks on a full pipe.
        log_lines: list[str] = []
        asyncio.get_running_loop().run_in_executor(
            None,
            lambda: log_lines.extend(iter(server.stdout.readline, "")),  # type: ignore[union-attr]
        )
        honest = Honest()
        await honest.connect(port)
        await drive(honest, 10)  # warm up
        print(f"server pid {server.pid}, RSS {rss_mib(server.pid):.1f} MiB after warm-up")
        print(f"machine load average: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
        rss: list[float] = []
        all_quiet: list[float] = []
        all_churn: list[float] = []
        for rnd in range(ns.rounds):
            quiet = await drive(honest, ns.moves)
            all_quiet += quiet
            q95 = p95_ms(quiet)
            print(f"round {rnd + 1}")
            print(summary("quiet", quiet, None))
            churn, out = await with_attack(
                honest, port, ["--mode", "churn", "--churn", str(ns.churn)]
            )
            all_churn += churn
            print(summary("churn", churn, q95), f"[{out}]")
            flood, out = await with_attack(honest, port, [
                "--mode", "flood", "--clients", "1", "--rate", str(ns.flood_rate),
                "--seconds", str(ns.flood_seconds),
            ])  # fmt: skip
            print(summary("flood", flood, q95), f"[{out}]")
            crowd, out = await with_attack(honest, port, [
                "--mode", "updates", "--clients", str(ns.class_clients), "--rate", "25",
                "--seconds", str(ns.class_seconds),
            ])  # fmt: skip
            print(summary("class", crowd, q95), f"[{out}]")
            await asyncio.sleep(6.0)  # the server trims its heap 3 s after the last leave
            rss.append(rss_mib(server.pid))
            print(f"  RSS after the round: {rss[-1]:.1f} MiB")
        pooled = p95_ms(all_quiet)
        verdict = "PASS" if p95_ms(all_churn) < 2.0 * pooled else "FAIL"
        print(f"all rounds: quiet n={len(all_quiet)} p95 {pooled:.1f} ms; "
              + summary("churn", all_churn, pooled).strip()
              + f"  (target < 2x) {verdict}")  # fmt: skip
        growth = rss[-1] - rss[0]
        print(f"RSS over the rounds: {', '.join(f'{r:.1f}' for r in rss)} MiB "
              f"(last - first: {growth:+.1f} MiB)")  # fmt: skip
        size = sum(len(x) for x in log_lines)
        print(f"server log over the run: {len(log_lines)} lines, {size / 1024:.1f} KiB, "
              f"{sum('Traceback' in x for x in log_lines)} tracebacks")  # fmt: skip
        for k, line in enumerate(log_lines):
            if "Traceback" in line:  # show the first one, with the line before it
                print("first traceback:", "".join(log_lines[max(0, k - 1) : k + 30]), sep="\n")
                break
        return 0
    finally:
        server.terminate()
        with contextlib.suppress(subprocess.TimeoutExpired):
            server.wait(20)
        if server.poll() is None:
            server.kill()


def main() -> int:
    global INTERVAL_S
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--moves", type=int, default=100)
    parser.add_argument("--churn", type=int, default=500)
    parser.add_argument("--flood-rate", type=float, default=10_000.0)
    parser.add_argument("--flood-seconds", type=float, default=10.0)
    parser.add_argument("--class-clients", type=int, default=60)
    parser.add_argument("--class-seconds", type=float, default=25.0)
    parser.add_argument("--interval", type=float, default=INTERVAL_S)
    ns = parser.parse_args()
    INTERVAL_S = max(0.0, ns.interval)
    return asyncio.run(main_async(ns))


if __name__ == "__main__":
    sys.exit(main())
