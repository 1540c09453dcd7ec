"""Lecture mode under load: 1 presenter and N raw websocket students on 127.0.0.1.

    python bench/lecture_load.py [--students 50 200] [--seconds 30] [--rate 20]
                                 [--rounds 5] [--time-limit 1500]

What it does, for each N (a fresh server per N, started as ``python -m app
--lecture --host 127.0.0.1 --port 0`` with a throw-away poll file):

1. The presenter is a raw websocket client too: it opens the presenter link over
   HTTP and connects with the cookie it gets, as a browser does, and moves its θ1
   slider by sending ``GuiUpdateMessage {value}`` at ``--rate`` Hz for
   ``--seconds`` s (unique values, so every change can be recognised).
2. Each student is a raw websocket client speaking viser's wire format
   (subprotocol ``viser-v<version>``, msgpack windows compressed with zstd, see
   viser/infra), which answers local-storage requests as a browser would, and
   timestamps every window it receives. A student has seen change k when its own
   θ1 slider reports value k *or a later one* (the mirror skips states a lagging
   follower missed); latency = that time minus the time the presenter sent k.
3. The server's CPU (utime + stime from /proc/<pid>/stat) and RSS (/proc/<pid>/
   status) are read during the drive, and its RSS after the students have left,
   over ``--rounds`` rounds of connect / drive 5 s / disconnect, as a leak check.

The baseline, measured in the same run on the same server, is one student alone:
the report gives each N's p95 as a multiple of it. Everything is bounded in time
(``--time-limit`` for the whole run, and every wait has its own timeout); the
server is only ever contacted on 127.0.0.1.
Targets (issue 6): at N = 200, p95 < 150 ms and RSS growth over the rounds < 20 MiB.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import os
import re
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import msgspec
import viser
import zstandard

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tests"))

from browser_support import camera_message  # noqa: E402

HOST = "127.0.0.1"
SUBPROTOCOL = f"viser-v{viser.__version__}"
PAGE = os.sysconf("SC_PAGE_SIZE")
TICKS = os.sysconf("SC_CLK_TCK")
THETA1 = "θ1 ("
STATUS_MARK = 'data-testid="lecture-status"'
ARGS_RATE = [20.0]
_PRESENTER = re.compile(r"Presenter opens[^:]*: http://([\d.]+):(\d+)(/presenter/\S+)")

_CAMERA = camera_message()


# ----------------------------------------------------------------------------- server


@dataclass
class Server:
    proc: subprocess.Popen[str]
    port: int
    presenter_path: str
    output: list[str]

    def cpu_s(self) -> float:
        fields = Path(f"/proc/{self.proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / TICKS

    def rss_mib(self) -> float:
        for line in Path(f"/proc/{self.proc.pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
        return float("nan")


def start_server(db: Path, timeout: float) -> Server:
    cmd = [
        sys.executable, "-u", "-m", "app", "--lecture", "--host", HOST, "--port", "0",
        "--lecture-db", str(db), "--lecture-name", "bench",
    ]  # fmt: skip
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env["RDL_LECTURE_STATS"] = "2"  # the server prints its mirror counters every 2 s
    env["RDL_SESSION_RATE"] = "1000,1000"  # the whole class connects from 127.0.0.1
    proc = subprocess.Popen(
        cmd, cwd=str(REPO), env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    output: list[str] = []
    found: dict[str, str] = {}
    done = threading.Event()

    def pump() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            output.append(line)
            m = _PRESENTER.search(line)
            if m:
                found.update(host=m.group(1), port=m.group(2), path=m.group(3))
                done.set()
        done.set()

    threading.Thread(target=pump, daemon=True).start()
    if not done.wait(timeout) or "path" not in found:
        proc.kill()
        raise RuntimeError("server did not start:\n" + "".join(output))
    if found["host"] != HOST:
        proc.kill()
        raise RuntimeError(f"refusing to load a server on {found['host']}: 127.0.0.1 only")
    return Server(proc, int(found["port"]), found["path"], output)


def stop_server(server: Server) -> None:
    if server.proc.poll() is None:
        server.proc.send_signal(2)
        try:
            server.proc.wait(20)
        except subprocess.TimeoutExpired:
            server.proc.kill()
            server.proc.wait(5)


# ----------------------------------------------------------------------------- clients


@dataclass
class Client:
    """One raw websocket client; keeps θ1's uuid and the θ1 values it received."""

    name: str
    ws: Any = None
    theta1: str | None = None
    ready: asyncio.Event = field(default_factory=asyncio.Event)
    values: list[tuple[float, float]] = field(default_factory=list)  # (t_recv, value)
    recording: bool = False
    task: asyncio.Task[None] | None = None
    errors: int = 0


_DECOMPRESSOR = zstandard.ZstdDecompressor()


async def _reader(client: Client, want_status: bool) -> None:
    ws = client.ws
    try:
        async for raw in ws:
            t = time.perf_counter()
            if not isinstance(raw, bytes):
                continue
            size = int.from_bytes(raw[0:8], "little")
            compressed = int.from_bytes(raw[8:16], "little")
            inner = _DECOMPRESSOR.decompress(raw[16 : 16 + compressed], max_output_size=size)
            window = msgspec.msgpack.decode(inner)
            for m in window.get("messages", ()):
                kind = m.get("type")
                if kind == "GuiUpdateMessage":
                    if client.recording and m.get("uuid") == client.theta1:
                        value = m.get("updates", {}).get("value")
                        if isinstance(value, (int, float)):
                            client.values.append((t, float(value)))
                elif kind == "LocalStorageGetItemRequestMessage":
                    reply = {
                        "type": "LocalStorageGetItemResponseMessage",
                        "value": None,
                        "error": None,
                        "request_uuid": m["request_uuid"],
                    }
                    await ws.send(msgspec.msgpack.encode(reply))
                elif client.theta1 is None and kind == "GuiSliderMessage":
                    label = m.get("props", {}).get("label", "")
                    if isinstance(label, str) and label.startswith(THETA1):
                        client.theta1 = m["uuid"]
                        if not want_status:
                            client.ready.set()
                elif want_status and kind == "GuiHtmlMessage":
                    if STATUS_MARK in str(m.get("props", {}).get("content", "")):
                        client.ready.set()
    except Exception:
        client.errors += 1


async def connect(name: str, port: int, path: str, *, want_status: bool) -> Client:
    from websockets.asyncio.client import connect as ws_connect

    client = Client(name)
    headers = {}
    if path.startswith("/presenter/"):  # the link is traded for the presenter cookie
        headers["Cookie"] = await asyncio.to_thread(_presenter_cookie, port, path)
        path = "/"
    client.ws = await ws_connect(
        f"ws://{HOST}:{port}{path}",
        additional_headers=headers,
        subprotocols=[SUBPROTOCOL],  # type: ignore[list-item]
        max_size=None,
        open_timeout=60,
        ping_interval=None,
        compression=None,
    )
    client.task = asyncio.create_task(_reader(client, want_status))
    await client.ws.send(msgspec.msgpack.encode(_CAMERA))
    return client


def _presenter_cookie(port: int, path: str) -> str:
    import http.client

    connection = http.client.HTTPConnection(HOST, port, timeout=30)
    try:
        connection.request("GET", path)
        response = connection.getresponse()
        response.read()
        cookie = response.getheader("Set-Cookie")
        if response.status != 303 or not cookie:
            raise RuntimeError(f"the presenter link was refused ({response.status})")
        return cookie.split(";", 1)[0]
    finally:
        connection.close()


async def close_all(clients: list[Client]) -> None:
    async def close(c: Client) -> None:
        with contextlib.suppress(Exception):
            await asyncio.wait_for(c.ws.close(), 10)
        if c.task is not None:
            c.task.cancel()
            with contextlib.suppress(BaseException):
                await c.task

    await asyncio.gather(*(close(c) for c in clients))


async def connect_students(server: Server, n: int, timeout: float) -> list[Client]:
    clients: list[Client] = []
    batch = 20
    for start in range(0, n, batch):
        group = await asyncio.gather(
            *(
                connect(f"s{k}", server.port, "/", want_status=True)
                for k in range(start, min(n, start + batch))
            )
        )
        clients.extend(group)
    await asyncio.wait_for(asyncio.gather(*(c.ready.wait() for c in clients)), timeout)
    return clients


# ----------------------------------------------------------------------------- driving


@dataclass
class Drive:
    sent: list[tuple[float, float]]  # (t_send, value)
    cpu_s: float
    wall_s: float
    rss_peak_mib: float


async def drive(
    server: Server, presenter: Client, seconds: float, rate: float, base: float
) -> Drive:
    assert presenter.theta1 is not None
    n = int(seconds * rate)
    period = 1.0 / rate
    sent: list[tuple[float, float]] = []
    rss_peak = server.rss_mib()
    cpu0, t0 = server.cpu_s(), time.perf_counter()
    next_t = t0
    last_rss = t0
    for k in range(n):
        value = round(base + 0.5 * (k % 600) * (1 if (k // 600) % 2 == 0 else -1), 6)
        now = time.perf_counter()
        message = {
            "type": "GuiUpdateMessage",
            "uuid": presenter.theta1,
            "updates": {"value": value},
        }
        await presenter.ws.send(msgspec.msgpack.encode(message))
        sent.append((now, value))
        if now - last_rss > 0.5:
            rss_peak = max(rss_peak, server.rss_mib())
            last_rss = now
        next_t += period
        await asyncio.sleep(max(0.0, next_t - time.perf_counter()))
    await asyncio.sleep(1.5)  # let the last change arrive
    wall = time.perf_counter() - t0
    return Drive(sent, server.cpu_s() - cpu0, wall, max(rss_peak, server.rss_mib()))


def latencies(sent: list[tuple[float, float]], students: list[Client]) -> tuple[list[float], int]:
    """Per student and change k: the first time it saw change k or a later one, minus
    the time k was sent. Returns the latencies (s) and how many were never seen."""
    import bisect

    index = {value: k for k, (_, value) in enumerate(sent)}
    out: list[float] = []
    missed = 0
    for student in students:
        seen = sorted((t, index[round(v, 6)]) for t, v in student.values if round(v, 6) in index)
        # the receive times at which the newest change seen so far grows
        times: list[float] = []
        tops: list[int] = []
        for t, k in seen:
            if not tops or k > tops[-1]:
                times.append(t)
                tops.append(k)
        for k, (t_sent, _) in enumerate(sent):
            j = bisect.bisect_left(tops, k)
            if j < len(tops):
                out.append(times[j] - t_sent)
            else:
                missed += 1
    return out, missed


def pct(values: list[float], p: float) -> float:
    if not values:
        return float("nan")
    ordered = sorted(values)
    k = min(len(ordered) - 1, max(0, round(p / 100.0 * (len(ordered) - 1))))
    return ordered[k]


# ----------------------------------------------------------------------------- the run


async def wait_idle(server: Server, limit_s: float = 240.0, busy: float = 0.15) -> float:
    """Wait until the server uses less than ``busy`` of a core over one second (its
    lessons and features finish loading after it answers); returns the seconds waited."""
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < limit_s:
        c0 = server.cpu_s()
        await asyncio.sleep(1.0)
        if server.cpu_s() - c0 < busy:
            break
    return time.perf_counter() - t0


_STATS = re.compile(r"lecture mirror: (\d+) follower updates, ([\d.]+) ms wall and ([\d.]+) ms CPU")


def _mirror_totals(output: list[str]) -> tuple[int, float, float]:
    """(updates, wall s, CPU s) summed over all follower updates so far, from the last
    counter line the server printed (``RDL_LECTURE_STATS``)."""
    for line in reversed(output):
        match = _STATS.search(line)
        if match:
            n = int(match.group(1))
            return n, n * float(match.group(2)) / 1e3, n * float(match.group(3)) / 1e3
    return 0, 0.0, 0.0


async def settle_rss(server: Server, seconds: float = 6.0) -> float:
    await asyncio.sleep(seconds)
    return server.rss_mib()


async def run_n(n: int, args: argparse.Namespace, deadline: float) -> dict[str, Any]:
    db = Path(tempfile.mkdtemp(prefix="rdl-bench-")) / "bench.sqlite3"
    server = start_server(db, timeout=min(240.0, deadline - time.monotonic()))
    result: dict[str, Any] = {"n": n}
    try:
        presenter = await connect(
            "presenter", server.port, server.presenter_path, want_status=False
        )
        await asyncio.wait_for(presenter.ready.wait(), 120)
        result["warm_up_s"] = await wait_idle(server)
        result["rss_start"] = await settle_rss(server, 2.0)

        # Baseline in the same run: one student alone.
        solo = await connect_students(server, 1, 120)
        solo[0].recording = True
        base = await drive(server, presenter, min(10.0, args.seconds), args.rate, -150.0)
        lat, _ = latencies(base.sent, solo)
        result["base_p50"], result["base_p95"] = pct(lat, 50), pct(lat, 95)
        await close_all(solo)

        rss_after: list[float] = []
        for rnd in range(args.rounds):
            if time.monotonic() > deadline:
                result["stopped"] = f"time limit reached before round {rnd + 1}"
                break
            t_connect = time.perf_counter()
            students = await connect_students(server, n, 600)
            connect_s = time.perf_counter() - t_connect
            rss_connected = server.rss_mib()
            # The students' pages are built on the server's worker threads after they
            # connect; drive once that is done, as a presenter starts once the room is in.
            settle_s = await wait_idle(server, limit_s=120.0, busy=0.3)
            for s in students:
                s.recording = True
            seconds = args.seconds if rnd == 0 else 5.0
            before = _mirror_totals(server.output)
            d = await drive(server, presenter, seconds, args.rate, -150.0 + 0.1 * (rnd + 1))
            await asyncio.sleep(2.5)  # the server prints its counters every 2 s
            if rnd == 0:
                result["settle_s"] = settle_s
                after_drive = _mirror_totals(server.output)
                updates = after_drive[0] - before[0]
                if updates > 0:
                    wall_ms = 1e3 * (after_drive[1] - before[1]) / updates
                    cpu_ms = 1e3 * (after_drive[2] - before[2]) / updates
                    per_update = 1e3 * d.cpu_s / updates
                    result["mirror"] = (
                        f"during the drive the mirror made {updates} follower updates "
                        f"({updates / d.wall_s:.0f}/s), {wall_ms:.2f} ms wall and {cpu_ms:.2f} ms "
                        f"CPU each in the mirror thread; server CPU per follower update "
                        f"{per_update:.2f} ms (all threads)"
                    )
                else:
                    result["mirror"] = "lecture mirror: no follower updates during the drive"
                received = sum(len(s.values) for s in students) / n / d.wall_s
                result["updates_per_student_s"] = received
                lat, missed = latencies(d.sent, students)
                result.update(
                    p50=pct(lat, 50),
                    p95=pct(lat, 95),
                    max=max(lat) if lat else float("nan"),
                    samples=len(lat),
                    missed=missed,
                    cpu=d.cpu_s / d.wall_s,
                    rss_connected=rss_connected,
                    rss_peak=d.rss_peak_mib,
                    connect_s=connect_s,
                    errors=sum(s.errors for s in students),
                )
            await close_all(students)
            rss_after.append(await settle_rss(server))
            print(
                f"  N={n} round {rnd + 1}: connected in {connect_s:.1f} s, "
                f"settled in {settle_s:.1f} s, RSS connected {rss_connected:.0f} MiB, "
                f"after leaving {rss_after[-1]:.0f} MiB",
                flush=True,
            )
        result["rss_after"] = rss_after
        await close_all([presenter])
    finally:
        stop_server(server)
    return result


def report(results: list[dict[str, Any]]) -> None:
    print()
    print("Lecture load on 127.0.0.1 (presenter: raw websocket client moving θ1)")
    print(
        f"{'N':>5} {'p50 ms':>8} {'p95 ms':>8} {'max ms':>8} {'p95/base':>9} {'CPU':>6} "
        f"{'RSS conn':>9} {'RSS peak':>9} {'RSS growth':>11} {'missed':>7}"
    )
    for r in results:
        after = r.get("rss_after", [])
        growth = after[-1] - after[0] if len(after) >= 2 else float("nan")
        ratio = r["p95"] / r["base_p95"] if r.get("base_p95") else float("nan")
        print(
            f"{r['n']:>5} {1e3 * r['p50']:>8.1f} {1e3 * r['p95']:>8.1f} {1e3 * r['max']:>8.1f} "
            f"{ratio:>8.1f}x {100 * r['cpu']:>5.0f}% {r['rss_connected']:>8.0f}M "
            f"{r['rss_peak']:>8.0f}M {growth:>+10.1f}M {r['missed']:>7}"
        )
        print(
            f"      baseline (1 student): p50 {1e3 * r['base_p50']:.1f} ms, "
            f"p95 {1e3 * r['base_p95']:.1f} ms; RSS before students {r['rss_start']:.0f} MiB; "
            f"after each round: {', '.join(f'{x:.0f}' for x in after)} MiB"
        )
        print(
            f"      each student received {r['updates_per_student_s']:.1f} θ1 updates/s "
            f"(the presenter sent {ARGS_RATE[0]:.0f}/s); {r['mirror']}"
        )
        if "stopped" in r:
            print(f"      {r['stopped']}")
    big = [r for r in results if r["n"] >= 200]
    for r in big:
        after = r.get("rss_after", [])
        growth = after[-1] - after[0] if len(after) >= 2 else float("nan")
        ok_lat = r["p95"] < 0.150
        ok_mem = growth < 20.0
        print(
            f"targets at N={r['n']}: p95 {1e3 * r['p95']:.0f} ms "
            f"{'<' if ok_lat else '>='} 150 ms ({'met' if ok_lat else 'missed'}); "
            f"RSS growth {growth:+.1f} MiB {'<' if ok_mem else '>='} 20 MiB "
            f"({'met' if ok_mem else 'missed'})"
        )


async def main_async(args: argparse.Namespace) -> int:
    deadline = time.monotonic() + args.time_limit
    ARGS_RATE[0] = args.rate
    results = []
    for n in args.students:
        if time.monotonic() > deadline:
            print(f"time limit reached; N={n} not run")
            break
        print(f"N={n}: starting a server", flush=True)
        results.append(await run_n(n, args, deadline))
    report(results)
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--students", type=int, nargs="+", default=[50, 200])
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--rate", type=float, default=20.0)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--time-limit", type=float, default=1500.0)
    args = parser.parse_args()
    if any(n < 1 or n > 500 for n in args.students):
        parser.error("--students: between 1 and 500")
    if not 0 < args.rate <= 60 or not 0 < args.seconds <= 120:
        parser.error("--rate must be in (0, 60] Hz and --seconds in (0, 120]")
    return asyncio.run(main_async(args))


if __name__ == "__main__":
    raise SystemExit(main())
