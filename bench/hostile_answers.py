"""Hostile answers against slider drags: does a class typing nasty formulas slow anyone down?

    python bench/hostile_answers.py [--hostile 20] [--draggers 20] [--seconds 20]

One real server (``python -m app --host 127.0.0.1 --port <free> --lesson
08_meaning_of_terms``) and raw websocket clients speaking viser's wire format (as in
bench/lecture_load.py):

- ``--draggers`` clients press "Leave the lesson" and then drag θ1: each sends a new
  slider value, waits until the torque panel it receives shows that state (the
  server's recompute), and sends the next one. Latency = that round trip.
- ``--hostile`` clients go to step 5 of lesson 8 (the symbolic H12 exercise) and
  keep sending answers from ``HOSTILE`` with "Check", each as fast as the server
  answers (with a 2 s cap per answer). The list holds the issue's inputs (huge
  exponents, nested powers, 1000-character formulas) and formulas that are right
  but cost sympy seconds, which run into the child processes' limits.

Phase 1 (quiet) measures the draggers alone; phase 2 the same draggers while the
hostile clients send; both on the same server in the same run. The report gives
both p95s and their ratio (target: at most 1.5). Only 127.0.0.1 is contacted.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import os
import re
import subprocess
import sys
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

from browser_support import camera_message, free_port  # noqa: E402

HOST = "127.0.0.1"
SUBPROTOCOL = f"viser-v{viser.__version__}"
TICKS = os.sysconf("SC_CLK_TCK")
READY = re.compile(r"Robot Dynamics Lab is ready: open (http://\S+)")
H12 = "m2*(lc2^2 + l1*lc2*cos(θ2)) + I2"
HOSTILE = [
    "1e99999999",
    "1e9999999",
    "1e99999",
    "h*((sin(θ2)^2+cos(θ2)^2)^12)^12",
    f"({H12})*(sin(θ1)^2+cos(θ1)^2)^12*(sin(θ2)^2+cos(θ2)^2)^12",
    f"({H12})*((sin(θ1)^2+cos(θ1)^2)*(sin(θ2)^2+cos(θ2)^2))^12",
    "9" * 1000,
    "(" * 499 + "m2" + ")" * 499,
    "+".join(["m2*lc2"] * 140),
    "(m1+m2+l1+l2+lc1+lc2+I1+I2)^12",
    f"({H12})*(sin(θ1)^2+cos(θ1)^2)^12",
]


# ----------------------------------------------------------------------------- server


@dataclass
class Server:
    proc: subprocess.Popen[str]
    port: int
    output: list[str]

    def cpu_s(self) -> float:
        fields = Path(f"/proc/{self.proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / TICKS


def start_server(timeout: float) -> Server:
    port = free_port()
    cmd = [
        sys.executable, "-u", "-m", "app", "--host", HOST, "--port", str(port),
        "--lesson", "08_meaning_of_terms",
    ]  # fmt: skip
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env["RDL_PROGRESS_DB"] = str(Path(os.environ.get("TMPDIR", "/tmp")) / f"rdl-bench-{port}.db")
    proc = subprocess.Popen(
        cmd, cwd=str(REPO), env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    output: list[str] = []
    ready = threading.Event()

    def pump() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            output.append(line)
            if READY.search(line):
                ready.set()
        ready.set()

    threading.Thread(target=pump, daemon=True).start()
    if not ready.wait(timeout) or not any(READY.search(x) for x in output):
        proc.kill()
        raise RuntimeError("server did not start:\n" + "".join(output))
    return Server(proc, port, output)


def stop_server(server: Server) -> None:
    if server.proc.poll() is None:
        server.proc.send_signal(2)
        try:
            server.proc.wait(30)
        except subprocess.TimeoutExpired:
            server.proc.kill()
            server.proc.wait(5)


# ----------------------------------------------------------------------------- clients

_DECOMPRESSOR = zstandard.ZstdDecompressor()


@dataclass
class Client:
    """A raw websocket client: GUI props by uuid, and events for what it waits on."""

    name: str
    ws: Any = None
    gui: dict[str, dict[str, Any]] = field(default_factory=dict)
    changed: asyncio.Event = field(default_factory=asyncio.Event)
    torque_updates: int = 0
    feedback_updates: int = 0
    task: asyncio.Task[None] | None = None

    def uuid(self, label: str, *, last: bool = False) -> str | None:
        found = [u for u, p in self.gui.items() if str(p.get("label", "")).startswith(label)]
        if not found:
            return None
        return found[-1] if last else found[0]

    async def send(self, message: dict[str, Any]) -> None:
        await self.ws.send(msgspec.msgpack.encode(message))

    async def set_value(self, uuid: str, value: Any) -> None:
        await self.send({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": value}})


def _note(client: Client, message: dict[str, Any]) -> None:
    kind = message.get("type", "")
    content = ""
    if kind.startswith("Gui") and "uuid" in message and "props" in message:
        client.gui[message["uuid"]] = dict(message["props"])
        content = str(message["props"].get("content", ""))
    elif kind == "GuiUpdateMessage":
        updates = message.get("updates", {})
        client.gui.setdefault(message.get("uuid", ""), {}).update(updates)
        content = str(updates.get("content", ""))
    if 'data-testid="tau1-' in content:
        client.torque_updates += 1
    if 'data-testid="exercise-feedback"' in content:
        client.feedback_updates += 1
    client.changed.set()


async def _reader(client: Client) -> None:
    with contextlib.suppress(Exception):
        async for raw in client.ws:
            if not isinstance(raw, bytes):
                continue
            size = int.from_bytes(raw[0:8], "little")
            compressed = int.from_bytes(raw[8:16], "little")
            inner = _DECOMPRESSOR.decompress(raw[16 : 16 + compressed], max_output_size=size)
            for m in msgspec.msgpack.decode(inner).get("messages", ()):
                if m.get("type") == "LocalStorageGetItemRequestMessage":
                    await client.send(
                        {
                            "type": "LocalStorageGetItemResponseMessage",
                            "value": None,
                            "error": None,
                            "request_uuid": m["request_uuid"],
                        }
                    )
                    continue
                _note(client, m)


async def connect(name: str, port: int) -> Client:
    from websockets.asyncio.client import connect as ws_connect

    client = Client(name)
    client.ws = await ws_connect(
        f"ws://{HOST}:{port}/",
        subprotocols=[SUBPROTOCOL],  # type: ignore[list-item]
        max_size=None,
        open_timeout=60,
        ping_interval=None,
        compression=None,
    )
    client.task = asyncio.create_task(_reader(client))
    await client.send(camera_message())
    return client


async def wait_until(client: Client, condition: Any, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while not condition():
        left = deadline - time.monotonic()
        if left <= 0:
            return False
        client.changed.clear()
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(client.changed.wait(), min(left, 0.5))
    return True


async def close_all(clients: list[Client]) -> None:
    async def close(c: Client) -> None:
        with contextlib.suppress(Exception):
            await asyncio.wait_for(c.ws.close(), 10)
        if c.task is not None:
            c.task.cancel()
            with contextlib.suppress(BaseException):
                await c.task

    await asyncio.gather(*(close(c) for c in clients))


# ----------------------------------------------------------------------------- roles


async def make_dragger(k: int, port: int) -> Client:
    client = await connect(f"drag{k}", port)
    ok = await wait_until(client, lambda: client.uuid("Leave the lesson") is not None, 120)
    assert ok, "no Explore button"
    explore = client.uuid("Leave the lesson")
    assert explore is not None
    await client.set_value(explore, True)
    ok = await wait_until(client, lambda: client.uuid("θ1 (") is not None, 60)
    assert ok, "no θ1 slider"
    await asyncio.sleep(1.0)
    return client


async def drag(client: Client, seconds: float, out: list[float], k: int) -> None:
    """Send θ1 values one after another; each latency is send -> torque panel update."""
    slider = client.uuid("θ1 (")
    assert slider is not None
    stop = time.monotonic() + seconds
    value = -170.0 + 7 * k
    while time.monotonic() < stop:
        value = value + 1.0 if value < 170.0 else -170.0
        before = client.torque_updates
        t0 = time.perf_counter()
        await client.set_value(slider, value)
        if await wait_until(client, lambda b=before: client.torque_updates > b, 10.0):
            out.append(time.perf_counter() - t0)
        await asyncio.sleep(0.05)


def _step(client: Client) -> int:
    for props in client.gui.values():
        match = re.search(r'data-testid="lesson-step" data-step="(\d+)"', str(props.get("content")))
        if match:
            return int(match.group(1))
    return 0


async def make_hostile(k: int, port: int) -> Client:
    client = await connect(f"hostile{k}", port)
    ok = await wait_until(client, lambda: client.uuid("Step") is not None and _step(client), 120)
    assert ok, "no lesson navigation"
    nav = client.uuid("Step")
    assert nav is not None
    while _step(client) < 5:  # lesson 8, step 5: type H12
        now = _step(client)
        await client.set_value(nav, "Next ▶")
        ok = await wait_until(client, lambda now=now: _step(client) > now, 30)
        assert ok, "the step did not change"
    assert _step(client) == 5
    return client


async def hostile(client: Client, seconds: float, k: int, sent: list[int]) -> None:
    box, check = client.uuid("Your answer"), client.uuid("Check")
    assert box is not None and check is not None
    stop = time.monotonic() + seconds
    i = k
    while time.monotonic() < stop:
        before = client.feedback_updates
        # Each answer differs (a harmless "+ k*m1 - k*m1"), so nothing can be reused.
        answer = HOSTILE[i % len(HOSTILE)] + f" + {i}*m1 - {i}*m1"
        await client.set_value(box, answer)
        await client.set_value(check, True)
        sent[0] += 1
        await wait_until(client, lambda b=before: client.feedback_updates >= b + 2, 2.0)
        i += 1


def pct(values: list[float], p: float) -> float:
    if not values:
        return float("nan")
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, round(p / 100.0 * (len(ordered) - 1))))]


async def run(args: argparse.Namespace) -> int:
    server = start_server(timeout=240)
    try:
        draggers = [await make_dragger(k, server.port) for k in range(args.draggers)]
        attackers = [await make_hostile(k, server.port) for k in range(args.hostile)]
        await asyncio.sleep(3.0)  # let the pool of checker children finish loading

        quiet: list[float] = []
        cpu0 = server.cpu_s()
        await asyncio.gather(*(drag(c, args.seconds, quiet, k) for k, c in enumerate(draggers)))
        quiet_cpu = server.cpu_s() - cpu0

        loud: list[float] = []
        sent = [0]
        cpu0 = server.cpu_s()
        await asyncio.gather(
            *(drag(c, args.seconds, loud, k) for k, c in enumerate(draggers)),
            *(hostile(c, args.seconds, k, sent) for k, c in enumerate(attackers)),
        )
        loud_cpu = server.cpu_s() - cpu0
        errors = sum("Traceback" in line for line in server.output)
        await close_all(draggers + attackers)
    finally:
        stop_server(server)

    q95, l95 = pct(quiet, 95), pct(loud, 95)
    print(f"machine: {os.cpu_count()} cores; loaded by other work: figures are noisy")
    print(f"draggers: {args.draggers}, hostile clients: {args.hostile}, {args.seconds:g} s each")
    print(
        f"quiet   : {len(quiet):5d} drags, p50 {pct(quiet, 50) * 1e3:6.1f} ms, "
        f"p95 {q95 * 1e3:6.1f} ms, server CPU {quiet_cpu:.1f} s"
    )
    print(
        f"hostile : {len(loud):5d} drags, p50 {pct(loud, 50) * 1e3:6.1f} ms, "
        f"p95 {l95 * 1e3:6.1f} ms, server CPU {loud_cpu:.1f} s, "
        f"{sent[0]} hostile answers sent"
    )
    print(f"ratio p95 hostile / quiet: {l95 / q95:.2f} (target <= 1.5)")
    print(f"tracebacks in the server's output: {errors}")
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--hostile", type=int, default=20)
    parser.add_argument("--draggers", type=int, default=20)
    parser.add_argument("--seconds", type=float, default=20.0)
    return asyncio.run(run(parser.parse_args()))


if __name__ == "__main__":
    sys.exit(main())
