"""Server-side cost of one GUI update: recompute + every view + building the messages.

Starts the real app in-process on 127.0.0.1, connects one raw websocket client (a
real viser ClientHandle and Session), then applies a sequence of slider-like state
changes through ``Session.set_state`` -- the exact path a slider callback takes.
For each update it times:

- ``update``: recompute (torque_terms, link_wrenches) and every registered view
  writing its handles inside ``client.atomic()``, then ``client.flush()``;
- ``encode``: turning the queued messages into wire bytes the way viser's sender
  does (``as_serializable_dict``, msgpack, zstd), which runs on the event loop.

Baselines measured in the same run: a bare ``torque_terms`` call, and a minimal
one-value update (one HTML element set to one number, atomic + flush + encode).

With ``--arms``, the same for the robot room (app.features.robot) of planar3 (n = 3)
and arm6 (n = 6), next to the 2-link house (n = 2), in one run: each room's update
is RobotRoom.set_state (term_split, forward kinematics, the free-body vectors,
the meshes' poses, the ledger, matrices and balance panels) plus the encode.

The client is a raw websocket in a process of its own (``ExternalClient``) that reads
every window and drops it undecoded (``RawViserClient(decode=False)``): a browser reads
and decodes on its own machine, and a client in this process would add its reading to
the process's CPU and take the measured thread's GIL for it (a decoding client here
made the robot room's recompute read 0.9 ms where the same call alone took 0.24 ms).
The lessons load (sympy, seconds of CPU) on a thread of their own; the 2-link part
waits for them, so that neither part measures a server that is still starting.

Usage: python bench/app_update.py [--updates N] [--no-features] [--arms]
Target: the app's update + encode median under 2 ms (at n = 6 too).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

import msgspec  # noqa: E402
import zstandard  # noqa: E402

from app.config import AppConfig  # noqa: E402
from app.physics import torque_terms  # noqa: E402
from app.server import start  # noqa: E402
from app.state import ArmState  # noqa: E402

TARGET_MS = 2.0


class Capture:
    """Collect the messages queued for one client (bench instrumentation only)."""

    def __init__(self, session: Any) -> None:
        self.conn = session.client._websock_connection
        self.original = self.conn.queue_message
        self.messages: list[Any] = []
        self.zstd = zstandard.ZstdCompressor(level=1)

        def queue(message: Any) -> None:
            self.messages.append(message)
            self.original(message)

        self.conn.queue_message = queue  # type: ignore[method-assign]

    def encode(self) -> int:
        """Serialize and compress the collected messages; return the byte count."""
        buffers: list[memoryview] = []
        dicts = tuple(m.as_serializable_dict(buffers) for m in self.messages)
        inner = msgspec.msgpack.encode({"messages": dicts, "binaryBufferLengths": ()})
        self.messages.clear()
        return len(self.zstd.compress(inner)) + sum(b.nbytes for b in buffers)


class ExternalClient:
    """A raw websocket client in a process of its own that reads every window and
    drops it (``RawViserClient(decode=False)``), so that the CPU this process spends
    is the server's alone: a browser reads on its own machine."""

    def __init__(self, url: str) -> None:
        import subprocess

        code = (
            "import sys; sys.path.insert(0, sys.argv[1]); "
            "from browser_support import RawViserClient; "
            "c = RawViserClient(sys.argv[2], decode=False); sys.stdin.read(); c.close()"
        )
        self.proc = subprocess.Popen(
            [sys.executable, "-c", code, str(ROOT / "tests"), url],
            stdin=subprocess.PIPE,
            text=True,
        )

    def close(self) -> None:
        """Let the client close its socket and exit."""
        assert self.proc.stdin is not None
        self.proc.stdin.close()
        try:
            self.proc.wait(timeout=10)
        except Exception:
            self.proc.kill()


def median_ms(samples: list[float]) -> float:
    return 1e3 * statistics.median(samples)


def _sent(room: Any, timeout_s: float = 1.0) -> None:
    """Sleep (no CPU) until viser's event loop has sent what the room queued."""
    from app.viser_compat.window import has_unsent

    deadline = time.perf_counter() + timeout_s
    while has_unsent(room.client) and time.perf_counter() < deadline:
        time.sleep(0.0002)


def process_cpu_per_update(room: Any, states: list[Any]) -> float:
    """Median CPU time of the whole server process per update, in ms: the update on
    this thread plus the event loop encoding and sending its window (every thread of
    the process; the client only drops what it reads). Each update waits, asleep, for
    the previous window to go out, as a slider's next message would."""
    samples = []
    for s in states:
        _sent(room)
        c0 = time.process_time()
        room.set_state(s)
        _sent(room)
        samples.append(time.process_time() - c0)
    return median_ms(samples)


def room_updates(name: str, updates: int) -> tuple[float, float, float, int, float]:
    """(update, encode, CPU) medians in ms, the median bytes and the process CPU per
    update (all threads, ms), for robot ``name``."""
    from app.features.robot.model import joint_specs

    app = start(AppConfig(port=0, verbose=False, arm=name, features=()))
    app.wait_ready()
    client = ExternalClient(app.url)  # see the module's docstring
    try:
        deadline = time.monotonic() + 60
        while not app.rooms and time.monotonic() < deadline:
            time.sleep(0.02)
        room = next(iter(app.rooms.values()))
        time.sleep(1.0)  # let the first camera report and framing pass
        capture = Capture(room)
        capture.messages.clear()
        specs = {s.key: s for s in joint_specs(room.arm)}
        last = specs[f"q{room.arm.n}"]
        state = room.state
        states = []
        for k in range(updates):
            value = last.minimum + (k % 90) / 90.0 * (last.maximum - last.minimum)
            s = state.with_joint(last, value * last.to_si)
            if k % 3 == 1:
                s = s.with_joint(specs["qd1"], 0.1 * (k % 50))
            states.append(s)
        update_s, encode_s, cpu_s, sizes = [], [], [], []
        for warm in (True, False):
            for s in states[:20] if warm else states:
                c0, t0 = time.thread_time(), time.perf_counter()
                room.set_state(s)
                t1 = time.perf_counter()
                sizes.append(capture.encode())
                t2, c2 = time.perf_counter(), time.thread_time()
                if not warm:
                    update_s.append(t1 - t0)
                    encode_s.append(t2 - t1)
                    cpu_s.append(c2 - c0)
        capture.conn.queue_message = capture.original  # type: ignore[method-assign]
        server_cpu = process_cpu_per_update(room, list(reversed(states)))
    finally:
        client.close()
        app.stop()
    return (
        median_ms(update_s),
        median_ms(encode_s),
        median_ms(cpu_s),
        int(statistics.median(sizes)),
        server_cpu,
    )


def arms(updates: int) -> int:
    """The 2-link house next to the rooms of planar3 and arm6, in one run."""
    rows: list[tuple[str, float, float, float, int, float]] = []
    for name in ("planar3", "arm6"):
        rows.append((name, *room_updates(name, updates)))
    print(f"app_update --arms: {updates} updates each (robot room, no features)")
    print("  update, encode: wall time of RobotRoom.set_state, and of encoding a copy of its")
    print("  messages here; CPU: this thread's; server CPU: the whole process per update")
    print("  (the update and the event loop's own encode and send of its window)")
    print("  arm      n  update ms  encode ms  CPU ms  server CPU ms  bytes/update")
    for name, up, enc, cpu, size, server in rows:
        from app.robots import load_robot

        n = load_robot(name).n
        print(f"  {name:<8} {n}  {up:9.3f}  {enc:9.3f}  {cpu:6.3f}  {server:13.3f}  {size:12d}")
        verdict = "PASS" if up + enc < TARGET_MS else "FAIL"
        print(f"  target: {name} update + encode < {TARGET_MS} ms -> {up + enc:.3f} ms {verdict}")
        verdict = "PASS" if server < TARGET_MS else "FAIL"
        print(
            f"  target: {name} server CPU per update < {TARGET_MS} ms -> {server:.3f} ms {verdict}"
        )
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--updates", type=int, default=400)
    parser.add_argument("--no-features", action="store_true", help="the core views only")
    parser.add_argument("--arms", action="store_true", help="also the rooms at n = 3 and 6")
    args = parser.parse_args()
    if args.arms:
        status = main_two_link(args)
        arms(args.updates)
        return status
    return main_two_link(args)


def main_two_link(args: argparse.Namespace) -> int:
    """The 2-link house: update, encode and the two baselines."""

    config = AppConfig(port=0, verbose=False, features=() if args.no_features else None)
    app = start(config)
    app.wait_ready()
    # the lessons load (sympy, seconds of CPU) on a thread of their own: measure the
    # steady state of a server whose lessons are there, not the minutes after start
    loader = getattr(app, "lessons_loader", None)
    if loader is not None:
        loader.join(timeout=120)
    client = ExternalClient(app.url)  # see the module's docstring
    try:
        deadline = time.monotonic() + 60
        while not app.sessions and time.monotonic() < deadline:
            time.sleep(0.02)
        session = next(iter(app.sessions.values()))
        capture = Capture(session)
        state = session.state

        # Slider-like changes: θ2 in 1° steps, with θ̇1 and θ̈1 moving now and then.
        states = []
        for k in range(args.updates):
            s = state.with_joint("q2", math.radians(45.0 + (k % 90)))
            if k % 3 == 1:
                s = s.with_joint("qd1", 0.1 * (k % 50))
            if k % 5 == 2:
                s = s.with_joint("qdd1", -0.1 * (k % 40))
            states.append(s)

        update_s, encode_s, cpu_s, sizes = [], [], [], []
        for warm in (True, False):
            for s in states[:20] if warm else states:
                c0, t0 = time.thread_time(), time.perf_counter()
                session.set_state(s)
                t1 = time.perf_counter()
                sizes.append(capture.encode())
                t2, c2 = time.perf_counter(), time.thread_time()
                if not warm:
                    update_s.append(t1 - t0)
                    encode_s.append(t2 - t1)
                    cpu_s.append(c2 - c0)

        # Per-view cost, for finding hot spots.
        per_view: dict[str, list[float]] = {}
        derived = session.derived
        for view in session.views:
            name = type(view).__name__
            samples = per_view.setdefault(name, [])
            for s in states[:100]:
                t0 = time.perf_counter()
                with session.lock, session.client.atomic():
                    view.update(s, derived, session.state)
                samples.append(time.perf_counter() - t0)
            capture.messages.clear()
        session.set_state(ArmState.default(), full=True)
        capture.messages.clear()

        # Baseline 1: one bare torque_terms call.
        p = state.params
        bare = []
        for s in states:
            t0 = time.perf_counter()
            torque_terms(p, s.q, s.qd, s.qdd)
            bare.append(time.perf_counter() - t0)

        # Baseline 2: a minimal one-value update on the same client.
        handle = session.gui.add_html("")
        capture.messages.clear()
        minimal, minimal_cpu = [], []
        for k, s in enumerate(states):
            c0, t0 = time.thread_time(), time.perf_counter()
            with session.client.atomic():
                handle.content = f'<span data-value="{s.q[1]!r}">{k}</span>'
            session.client.flush()
            capture.encode()
            minimal.append(time.perf_counter() - t0)
            minimal_cpu.append(time.thread_time() - c0)
    finally:
        client.close()
        app.stop()

    total = [a + b for a, b in zip(update_s, encode_s, strict=True)]
    features = "core views only" if args.no_features else "default features"
    p90 = 1e3 * statistics.quantiles(total, n=10)[-1]
    print(f"app_update: {len(total)} updates, {features}")
    print("  wall clock (includes waiting for the GIL and for other processes):")
    print(f"    update (recompute + views + flush): median {median_ms(update_s):.3f} ms")
    print(f"    encode (messages to wire bytes):    median {median_ms(encode_s):.3f} ms")
    print(
        f"    total:                              median {median_ms(total):.3f} ms, p90 {p90:.3f}"
    )
    print("  CPU time of the updating thread (the work itself):")
    print(f"    update + encode:                    median {median_ms(cpu_s):.3f} ms")
    print(f"  bytes per update (compressed):        median {statistics.median(sizes):.0f}")
    print("  per view, wall (median):")
    for name, samples in per_view.items():
        print(f"    {name:<22} {median_ms(samples):.3f} ms")
    one_wall, one_cpu = statistics.median(minimal), statistics.median(minimal_cpu)
    print(f"baseline torque_terms call:             median {median_ms(bare):.4f} ms")
    print(
        f"baseline one-value update: wall median {1e3 * one_wall:.3f} ms, "
        f"CPU {1e3 * one_cpu:.3f} ms"
    )
    print(f"ratio app / one-value update: wall {statistics.median(total) / one_wall:.1f}x, "
          f"CPU {statistics.median(cpu_s) / one_cpu:.1f}x")  # fmt: skip
    for label, value in (("CPU", median_ms(cpu_s)), ("wall", median_ms(total))):
        verdict = "PASS" if value < TARGET_MS else "FAIL"
        print(f"target: median {label} per update < {TARGET_MS} ms -> {value:.3f} ms {verdict}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
