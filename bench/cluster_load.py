"""Explore-mode load against 1 worker and against 2 workers behind nginx, in one run.

    python bench/cluster_load.py [--students 25 35 50 70 100 140 200] [--seconds 10]
                                 [--rate 10] [--time-limit 1500] [--followers 400]
                                 [--fault-students 20] [--skip-explore]

Each student is a raw websocket client speaking viser's wire format (msgpack
windows compressed with zstd) that answers local-storage requests as a browser
would, and moves its own θ1 slider at ``--rate`` Hz with a new value each time.
A change counts as seen when the student's own ``data-testid="state"`` element
carries the new angle; latency is that time minus the send time. Changes not
seen within 2 s count as lost.

Both layouts (one plain server; ``--workers 2`` behind nginx with a private
redis-server) are up at once, and at each N they are measured one after the other in
alternating order. It reports p50/p95, the loss and the share of CPU time the
hypervisor took (steal) at each N, then the largest N at which p95 stays under
150 ms with every lost change counted as late, and the ratio of the two (target: at
least 1.7x with 2 workers on a 2-core machine). The load generator runs on the
same machine and takes CPU of its own, which the figures include.

Then, in the same run (bench/cluster_lecture.py), lecture mode over two workers:
``--followers`` raw followers spread over both while the presenter, on one of them,
moves θ1 at 20 Hz (target: follower p95 under 150 ms at 400), and the fault run: a
poll open and answered by ``--fault-students`` students, the worker holding students
but not the presenter killed with SIGKILL, and its students reconnecting (target:
back within 5 s with their answers, none lost, the presenter still driving).
``--followers 0`` or ``--fault-students 0`` skips a part; ``--skip-explore`` the first.

Everything runs on 127.0.0.1 and every wait is bounded.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import math
import os
import random
import re
import subprocess
import sys
import tempfile
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

import msgspec
import viser
import zstandard

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tests"))

from browser_support import camera_message, free_port  # noqa: E402
from cluster_support import redis_server  # noqa: E402

SUBPROTOCOL = f"viser-v{viser.__version__}"
DEG = math.pi / 180.0
TARGET_MS = 150.0
LOST_AFTER_S = 2.0
READY = re.compile(r"ready: open (http://\S+)")
Q1 = re.compile(r'data-q="\[([-0-9.e]+),')


@dataclass
class Student:
    ws: object
    slider: str | None = None
    sent: dict[float, float] = field(default_factory=dict)  # θ1 sent (rad) -> send time
    latencies: list[float] = field(default_factory=list)
    lost: int = 0
    storage: dict[str, str] = field(default_factory=dict)


STATE_MARK = b'data-testid="state"'
Q1_BYTES = re.compile(rb'data-q="\[([-0-9.e]+),')


async def _reader(student: Student) -> None:
    """Answer local-storage requests, find the θ1 slider, time the state elements.

    Once the slider is known, a window is only decoded when it carries a local-storage
    message: the state element's θ1 is read from the decompressed bytes (msgpack keeps
    strings as they are), which keeps the load generator's own CPU low, since it shares
    the machine with the servers it measures.
    """
    decompress = zstandard.ZstdDecompressor()
    ws = student.ws
    async for raw in ws:  # type: ignore[attr-defined]
        if not isinstance(raw, bytes):
            continue
        size = int.from_bytes(raw[0:8], "little")
        inner = decompress.decompress(raw[16:], max_output_size=size)
        now = time.perf_counter()
        if student.slider is not None and b"LocalStorage" not in inner:
            if student.sent and STATE_MARK in inner:
                for match in Q1_BYTES.finditer(inner):
                    _seen(student, float(match.group(1)), now)
            continue
        window = msgspec.msgpack.decode(inner)
        for m in window.get("messages", ()):
            kind = m.get("type", "")
            if kind == "LocalStorageGetItemRequestMessage":
                reply = {
                    "type": "LocalStorageGetItemResponseMessage",
                    "value": student.storage.get(m["key"]),
                    "error": None,
                    "request_uuid": m["request_uuid"],
                }
                await ws.send(msgspec.msgpack.encode(reply))  # type: ignore[attr-defined]
            elif kind == "LocalStorageSetItemMessage":
                student.storage[m["key"]] = m["value"]
            elif student.slider is None and kind == "GuiSliderMessage":
                label = m.get("props", {}).get("label", "")
                if isinstance(label, str) and label.startswith("θ1 ("):
                    student.slider = m["uuid"]
            content = m.get("updates", {}).get("content") if kind == "GuiUpdateMessage" else None
            if content is None and kind == "GuiHtmlMessage":
                content = m.get("props", {}).get("content")
            if isinstance(content, str) and 'data-testid="state"' in content and student.sent:
                match = Q1.search(content)
                if match is not None:
                    _seen(student, float(match.group(1)), now)


def _seen(student: Student, q1: float, now: float) -> None:
    """The student's page shows θ1 = ``q1`` (rad) at ``now``: time the change(s) sent."""
    for sent_q1 in [k for k in student.sent if abs(k - q1) < 1e-9]:
        student.latencies.append(now - student.sent.pop(sent_q1))


async def connect(port: int) -> Student:
    from websockets.asyncio.client import connect as ws_connect
    from websockets.exceptions import InvalidStatus

    for attempt in range(20):  # a 429 is retried, as viser's page does
        try:
            ws = await ws_connect(
                f"ws://127.0.0.1:{port}/",
                subprotocols=[SUBPROTOCOL],
                max_size=None,
                open_timeout=60,
            )
            break
        except InvalidStatus:
            if attempt == 19:
                raise
            await asyncio.sleep(0.5)
    student = Student(ws, storage={"rdl-student": uuid.uuid4().hex})
    await ws.send(msgspec.msgpack.encode(camera_message()))
    asyncio.get_running_loop().create_task(_reader(student))
    return student


async def drive(students: list[Student], seconds: float, rate: float) -> None:
    """Every student moves its own θ1 at ``rate`` Hz (staggered), new values each time."""
    period = 1.0 / rate
    start = time.perf_counter()

    async def one(student: Student, offset: float) -> None:
        await asyncio.sleep(offset)
        k = 0
        while time.perf_counter() - start < seconds:
            k += 1
            value = round(random.uniform(-170, 170), 3) + 1e-6 * (k % 1000)
            needle = value * DEG
            now = time.perf_counter()
            for key, t in list(student.sent.items()):
                if now - t > LOST_AFTER_S:
                    del student.sent[key]
                    student.lost += 1
            student.sent[needle] = now
            message = {
                "type": "GuiUpdateMessage",
                "uuid": student.slider,
                "updates": {"value": value},
            }
            await student.ws.send(msgspec.msgpack.encode(message))  # type: ignore[attr-defined]
            await asyncio.sleep(period)

    await asyncio.gather(*(one(s, random.uniform(0, period)) for s in students))
    await asyncio.sleep(LOST_AFTER_S)
    for s in students:
        s.lost += len(s.sent)
        s.sent.clear()


def pct(values: list[float], p: float) -> float:
    if not values:
        return math.inf
    values = sorted(values)
    return values[min(len(values) - 1, int(p / 100 * len(values)))]


async def run_level(port: int, n: int, seconds: float, rate: float) -> dict[str, float]:
    students = await asyncio.gather(*(connect(port) for _ in range(n)))
    deadline = time.monotonic() + 240
    while any(s.slider is None for s in students) and time.monotonic() < deadline:
        await asyncio.sleep(0.2)
    ready = [s for s in students if s.slider is not None]
    await asyncio.sleep(2.0)  # the pages finish building
    before, mine = cpu_ticks(), time.process_time()
    wall = time.perf_counter()
    await drive(ready, seconds, rate)
    steal = share_stolen(before, cpu_ticks())
    generator = (time.process_time() - mine) / (time.perf_counter() - wall)
    lat = [x * 1e3 for s in ready for x in s.latencies]
    lost = sum(s.lost for s in ready)
    total = len(lat) + lost
    for s in students:
        with contextlib.suppress(Exception):
            await s.ws.close()  # type: ignore[attr-defined]
    await asyncio.sleep(3.0)
    return {
        "n": n,
        "ready": len(ready),
        "p50": pct(lat, 50),
        "p95": pct(lat, 95),
        "p95_all": pct(lat + [math.inf] * lost, 95),
        "lost": lost / total if total else 1.0,
        "steal": steal,
        "generator": generator,
    }


def cpu_ticks() -> list[int]:
    """The machine's CPU time counters (/proc/stat, first line)."""
    with open("/proc/stat") as stat:
        return [int(x) for x in stat.readline().split()[1:]]


def share_stolen(before: list[int], after: list[int]) -> float:
    """The share of the machine's CPU time the hypervisor gave to others (steal) in
    between: on a shared virtual machine this moves every figure above."""
    delta = [b - a for a, b in zip(before, after, strict=True)]
    total = sum(delta)
    return delta[7] / total if total > 0 and len(delta) > 7 else 0.0


@contextlib.contextmanager
def server(workers: int, redis_url: str | None):
    port = free_port()
    cmd = [sys.executable, "-m", "app", "--host", "127.0.0.1", "--port", str(port)]
    if workers > 1:
        cmd += ["--workers", str(workers), "--redis", str(redis_url)]
    env = dict(
        os.environ,
        RDL_PROGRESS_DB=str(Path(tempfile.mkdtemp()) / "progress.sqlite3"),
        # A whole class from one address (127.0.0.1): lift the new-sessions limit.
        RDL_SESSION_RATE="1000,1000",
    )
    proc = subprocess.Popen(
        cmd, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    try:
        deadline = time.monotonic() + 240
        assert proc.stdout is not None
        for line in proc.stdout:
            if READY.search(line):
                break
            if time.monotonic() > deadline:
                raise RuntimeError("server did not start")
        yield port
    finally:
        proc.send_signal(2)
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            proc.kill()


async def layouts(args: argparse.Namespace, redis_url: str) -> dict[int, list[dict]]:
    """Both layouts up at once (the idle one costs next to nothing); at each N the two
    are measured one after the other, in alternating order, so that a noisy spell of
    the machine falls on both alike."""
    results: dict[int, list[dict]] = {1: [], 2: []}
    with server(1, None) as one, server(2, redis_url) as two:
        ports = {1: one, 2: two}
        await asyncio.sleep(3.0)
        for port in ports.values():
            await run_level(port, 2, 3.0, args.rate)  # the lessons and meshes load
        for k, n in enumerate(args.students):
            for workers in (1, 2) if k % 2 == 0 else (2, 1):
                if time.monotonic() > args.deadline:
                    return results
                rows = results[workers]
                if rows and rows[-1]["p95"] > 4 * TARGET_MS:
                    continue  # far past the target: larger N only take longer
                row = await run_level(ports[workers], n, args.seconds, args.rate)
                rows.append(row)
                print(
                    f"  workers={workers} N={n:4d}: ready {row['ready']:.0f}, "
                    f"p50 {row['p50']:7.1f} ms, p95 {row['p95']:7.1f} ms, "
                    f"lost {100 * row['lost']:5.1f}%, CPU stolen {100 * row['steal']:4.1f}%, "
                    f"load generator {row['generator']:.2f} cores",
                    flush=True,
                )
    return results


def largest_ok(rows: list[dict]) -> int:
    """The largest N whose p95 is under the target with every change lost (coalesced
    away or later than 2 s) counted as later than any: so also under 5% lost."""
    ok = [r["n"] for r in rows if r["p95_all"] < TARGET_MS]
    return int(max(ok)) if ok else 0


async def main_async(args: argparse.Namespace) -> int:
    args.deadline = time.monotonic() + args.time_limit
    with redis_server() as redis:
        if not args.skip_explore:
            await explore(args, redis.url)
        if args.followers > 0:
            await followers(args, redis.url)
        if args.fault_students > 0:
            fault(args, redis.url)
    return 0


async def explore(args: argparse.Namespace, redis_url: str) -> None:
    print(
        f"explore mode: each student moves its own θ1 at {args.rate:g} Hz for "
        f"{args.seconds:g} s; target p95 < {TARGET_MS:g} ms",
        flush=True,
    )
    rows = await layouts(args, redis_url)
    n1, n2 = largest_ok(rows[1]), largest_ok(rows[2])
    ratio = n2 / n1 if n1 else math.inf
    print(
        f"largest N with p95 < {TARGET_MS:g} ms (lost changes counted as late): "
        f"1 worker {n1}, 2 workers {n2}; "
        f"ratio {ratio:.2f}x (target >= 1.7x)",
        flush=True,
    )


async def followers(args: argparse.Namespace, redis_url: str) -> None:
    from cluster_lecture import followers_run

    print(
        f"lecture mode, 2 workers: {args.followers} followers, the presenter moving θ1 "
        "at 20 Hz for 10 s",
        flush=True,
    )
    r = await followers_run(redis_url, args.followers)
    print(
        f"  followers per worker {r['spread']} (presenter on worker {r['presenter_on']}), "
        f"connected in {r['connect_s']:.1f} s; each received {r['received_per_s']:.1f} "
        f"θ1 updates/s; workers' CPU {r['cpu_cores']:.2f} cores",
        flush=True,
    )
    verdict = "met" if r["p95_ms"] < TARGET_MS and r["missed"] == 0 else "missed"
    print(
        f"  follower p50 {r['p50_ms']:.1f} ms, p95 {r['p95_ms']:.1f} ms, "
        f"{r['missed']} of {r['pairs']} changes never seen; target p95 < {TARGET_MS:g} ms "
        f"at 400: {verdict}",
        flush=True,
    )


def fault(args: argparse.Namespace, redis_url: str) -> None:
    from cluster_lecture import fault_run

    print(f"fault run: a poll open, {args.fault_students} students, kill -9 one worker")
    r = fault_run(redis_url, args.fault_students)
    ok = r["back_max_s"] < 5.0 and r["answers_kept"]
    print(
        f"  students per worker {r['spread']}; {r['moved']} moved after the kill, back "
        f"with their arm and answer in median {r['back_median_s']:.2f} s, max "
        f"{r['back_max_s']:.2f} s; histogram {r['counts'][0]} (expected "
        f"{r['counts'][1]}); the presenter's next move reached all in "
        f"{r['drive_after_s']:.2f} s; target (back < 5 s, nothing lost): "
        f"{'met' if ok else 'missed'}",
        flush=True,
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--students", type=int, nargs="+", default=[25, 35, 50, 70, 100, 140, 200])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--rate", type=float, default=10.0)
    parser.add_argument("--time-limit", type=float, default=1500.0)
    parser.add_argument("--followers", type=int, default=400, help="0 skips the follower run")
    parser.add_argument("--fault-students", type=int, default=20, help="0 skips the fault run")
    parser.add_argument("--skip-explore", action="store_true")
    return asyncio.run(main_async(parser.parse_args()))


if __name__ == "__main__":
    sys.exit(main())
