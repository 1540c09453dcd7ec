"""Lecture mode over two workers: the follower run and the fault run of bench/cluster_load.py.

Both start ``python -m app --workers 2 --redis URL --lecture`` on 127.0.0.1 (nginx in
front, a private redis-server) and read the presenter link from what it prints.

- ``followers_run``: the presenter is a raw websocket client that trades its link
  for the cookie (as a browser does) and lands on one worker; ``n`` raw followers
  connect through nginx and are spread over both. The presenter moves θ1 at
  ``rate`` Hz; a follower has seen change k when its θ1 slider shows k or a later
  value (bench/lecture_load.py's measure, the mirror skips what a lagging follower
  missed). Reports p50/p95 over every (follower, change) pair and the spread.
- ``fault_run``: a poll is open and answered by ``n`` students on both workers;
  the worker holding students but not the presenter is killed with SIGKILL; its
  students reconnect to the same address with their local-storage id. Reports the
  time until each is back with its arm and its acknowledged answer, whether the
  histogram kept every acknowledged answer, and whether the presenter still drives
  everyone.

Only 127.0.0.1 is contacted; every wait is bounded.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tests"))
sys.path.insert(0, str(REPO / "bench"))

import lecture_load  # noqa: E402
from browser_support import free_port  # noqa: E402
from cluster_support import established_to, listening_port, worker_pids  # noqa: E402

PRESENTER = re.compile(r"Presenter opens \(keep this link private\): http://127\.0\.0\.1:\d+(\S+)")
DEG = math.pi / 180.0
TICKS = os.sysconf("SC_CLK_TCK")


@dataclass
class Cluster:
    """A running ``--workers 2 --lecture`` supervisor, as lecture_load's drive needs it."""

    proc: subprocess.Popen[str]
    port: int
    presenter_path: str
    output: list[str]

    def pids(self) -> dict[int, int]:
        return worker_pids()

    def cpu_s(self) -> float:
        """CPU seconds of every worker (utime + stime)."""
        total = 0.0
        for pid in self.pids().values():
            with contextlib.suppress(OSError):
                stat = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
                total += (int(stat[11]) + int(stat[12])) / TICKS
        return total

    def rss_mib(self) -> float:
        total = 0.0
        for pid in self.pids().values():
            with contextlib.suppress(OSError):
                for line in Path(f"/proc/{pid}/status").read_text().splitlines():
                    if line.startswith("VmRSS:"):
                        total += int(line.split()[1]) / 1024.0
        return total


@contextlib.contextmanager
def lecture_cluster(redis_url: str, timeout: float = 240.0) -> Iterator[Cluster]:
    """Start the two-worker lecture on a free loopback port; stop it afterwards."""
    port = free_port()
    db = Path(tempfile.mkdtemp(prefix="rdl-cluster-")) / "progress.sqlite3"
    cmd = [
        sys.executable, "-u", "-m", "app", "--host", "127.0.0.1", "--port", str(port),
        "--workers", "2", "--redis", redis_url, "--lecture", "--lecture-name", "bench",
        # the whole class comes from 127.0.0.1: lift the new-ids-per-address limit
        "--new-ids-per-minute", "0",
    ]  # fmt: skip
    env = dict(os.environ, RDL_PROGRESS_DB=str(db), RDL_SESSION_RATE="1000,1000")
    proc = subprocess.Popen(
        cmd, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    output: list[str] = []
    found: dict[str, str] = {}
    seen = threading.Event()

    def pump() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            output.append(line)
            match = PRESENTER.search(line)
            if match:
                found["path"] = match.group(1)
                seen.set()
        seen.set()

    threading.Thread(target=pump, daemon=True).start()
    try:
        if not seen.wait(timeout) or "path" not in found:
            raise RuntimeError("the cluster did not start:\n" + "".join(output[-30:]))
        deadline = time.monotonic() + timeout
        while len(worker_pids()) < 2 or not all(listening_port(p) for p in worker_pids().values()):
            if time.monotonic() > deadline:
                raise RuntimeError("the two workers did not come up")
            time.sleep(0.2)
        yield Cluster(proc, port, found["path"], output)
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(10)


def _worker_ports() -> dict[int, int]:
    return {i: port for i, pid in worker_pids().items() if (port := listening_port(pid))}


# ----------------------------------------------------------------------------- followers


async def followers_run(
    redis_url: str, n: int, seconds: float = 10.0, rate: float = 20.0
) -> dict[str, Any]:
    """``n`` followers over both workers while the presenter moves θ1 at ``rate`` Hz."""
    with lecture_cluster(redis_url) as cluster:
        ports = _worker_ports()
        base = {i: established_to(p) for i, p in ports.items()}
        presenter = await lecture_load.connect(
            "presenter", cluster.port, cluster.presenter_path, want_status=False
        )
        await asyncio.wait_for(presenter.ready.wait(), 120)
        home = [i for i, p in ports.items() if established_to(p) > base[i]]
        await lecture_load.wait_idle(cluster)  # type: ignore[arg-type]
        t0 = time.perf_counter()
        students = await lecture_load.connect_students(cluster, n, 900)  # type: ignore[arg-type]
        connect_s = time.perf_counter() - t0
        spread = {i: established_to(p) - base[i] for i, p in ports.items()}
        for i in home:
            spread[i] -= 1  # the presenter's own connection
        await lecture_load.wait_idle(cluster, limit_s=180.0, busy=0.3)  # type: ignore[arg-type]
        for s in students:
            s.recording = True
        drive = await lecture_load.drive(cluster, presenter, seconds, rate, -150.0)  # type: ignore[arg-type]
        lat, missed = lecture_load.latencies(drive.sent, students)
        received = sum(len(s.values) for s in students) / max(1, n) / drive.wall_s
        await lecture_load.close_all([*students, presenter])
    return {
        "n": n,
        "connect_s": connect_s,
        "spread": spread,
        "presenter_on": home,
        "p50_ms": 1e3 * lecture_load.pct(lat, 50),
        "p95_ms": 1e3 * lecture_load.pct(lat, 95),
        "missed": missed,
        "pairs": len(lat) + missed,
        "received_per_s": received,
        "cpu_cores": drive.cpu_s / drive.wall_s,
    }


# ----------------------------------------------------------------------------- fault


def fault_run(redis_url: str, n: int = 20) -> dict[str, Any]:
    """Kill -9 a worker with a poll open; time the reconnects and count the answers."""
    from test_lecture_support import LectureClient, ask_poll, state_in, wait_until

    out: dict[str, Any] = {"n": n}
    with lecture_cluster(redis_url) as cluster:
        pids = worker_pids()
        ports = {i: listening_port(pid) for i, pid in pids.items()}

        def placed(make: Any, test_id: str) -> tuple[Any, int]:
            before = {i: established_to(p) for i, p in ports.items() if p}
            client = make()
            client.html_with(test_id, timeout=120)
            gained = [i for i, p in ports.items() if p and established_to(p) > before[i]]
            return client, gained[0] if len(gained) == 1 else -1

        presenter, home = placed(
            lambda: LectureClient(cluster.port, cluster.presenter_path), "lecture-presenter"
        )
        students = [
            placed(
                lambda: LectureClient(cluster.port, "/", storage={"rdl-student": uuid.uuid4().hex}),
                "lecture-status",
            )
            for _ in range(n)
        ]
        out["spread"] = {w: sum(1 for _, x in students if x == w) for w in ports}
        presenter.set_value(presenter.uuid_for_label("θ1 ("), 70.0)
        for client, _ in students:
            wait_until(lambda c=client: abs(state_in(c)["q"][0] - 70 * DEG) < 1e-9, 60, "θ1")
        poll = ask_poll(presenter, "Which way does G1 point?", "Up\nDown\nNowhere", "A")
        letters = ["ABC"[k % 3] for k in range(n)]
        for client, _ in students:
            client.wait_html("poll-card", lambda c, p=poll: f'data-poll="{p}"' in c, timeout=60)
        for (client, _), letter in zip(students, letters, strict=True):
            client.set_value(client.uuid_of("Answer"), letter)
        for (client, _), letter in zip(students, letters, strict=True):
            client.wait_html("poll-card", lambda c, x=letter: f'data-answer="{x}"' in c, 60)
        expected = [letters.count(x) for x in "ABC"]

        def counts() -> list[int]:
            content = presenter.html_with("poll-status")
            found = dict(re.findall(r'data-testid="poll-count-(\d)" data-count="(\d+)"', content))
            return [int(found.get(str(i), 0)) for i in range(3)]

        wait_until(lambda: counts() == expected, 60, "the histogram of both workers")
        victims = [w for _, w in students if w not in (home, -1)]
        if not victims:
            raise RuntimeError("no student landed on the presenter's other worker")
        victim = victims[0]
        gone = [(k, c) for k, (c, w) in enumerate(students) if w == victim]
        os.kill(pids[victim], signal.SIGKILL)
        killed = time.monotonic()
        back: list[tuple[int, Any]] = []
        for k, client in gone:
            client.close()
            back.append((k, LectureClient(cluster.port, "/", storage=dict(client.storage))))
        times = []
        for k, client in back:
            client.wait_html(
                "poll-card", lambda c, x=letters[k]: f'data-answer="{x}"' in c, timeout=60
            )
            wait_until(lambda c=client: abs(state_in(c)["q"][0] - 70 * DEG) < 1e-9, 60, "arm")
            times.append(time.monotonic() - killed)
        out["moved"] = len(gone)
        out["back_max_s"] = max(times)
        out["back_median_s"] = sorted(times)[len(times) // 2]
        out["answers_kept"] = counts() == expected
        out["counts"] = (counts(), expected)
        presenter.set_value(presenter.uuid_for_label("θ1 ("), -20.0)
        t0 = time.monotonic()
        everyone = [c for c, w in students if w != victim] + [c for _, c in back]
        for client in everyone:
            wait_until(lambda c=client: abs(state_in(c)["q"][0] + 20 * DEG) < 1e-9, 60, "θ1")
        out["drive_after_s"] = time.monotonic() - t0
        for client in [presenter, *everyone]:
            client.close()
    return out
