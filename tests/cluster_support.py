"""Helpers for the multi-worker tests: a private redis-server, the workers' ports
and pids, and connections counted per worker (all on 127.0.0.1)."""

from __future__ import annotations

import contextlib
import re
import shutil
import subprocess
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass

from browser_support import free_port


@dataclass
class RedisServer:
    """A redis-server of the test's own, with no persistence."""

    proc: subprocess.Popen[bytes]
    port: int

    @property
    def url(self) -> str:
        return f"redis://127.0.0.1:{self.port}/0"

    def cli(self, *args: str) -> str:
        out = subprocess.run(
            ["redis-cli", "-p", str(self.port), *args],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        )
        return out.stdout.strip()

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            self.proc.wait(10)


@contextlib.contextmanager
def redis_server() -> Iterator[RedisServer]:
    """Start redis-server on a free loopback port; stop it afterwards."""
    binary = shutil.which("redis-server")
    assert binary, "redis-server is not installed (.ci/run installs it from Debian)"
    port = free_port()
    workdir = tempfile.mkdtemp(prefix="rdl-redis-")
    proc = subprocess.Popen(
        [
            binary,
            "--port",
            str(port),
            "--bind",
            "127.0.0.1",
            "--save",
            "",
            "--appendonly",
            "no",
            "--dir",
            workdir,
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    server = RedisServer(proc, port)
    deadline = time.monotonic() + 10
    while True:
        try:
            if server.cli("ping") == "PONG":
                break
        except subprocess.CalledProcessError:
            pass
        if time.monotonic() > deadline:
            server.stop()
            raise RuntimeError("redis-server did not start")
        time.sleep(0.05)
    try:
        yield server
    finally:
        server.stop()


def worker_pids() -> dict[int, int]:
    """Worker id -> pid of every running worker process (from their command lines)."""
    out = subprocess.run(["pgrep", "-af", "m app .*worker-id"], capture_output=True, text=True)
    pids: dict[int, int] = {}
    for line in out.stdout.splitlines():
        match = re.match(r"(\d+) .*--worker-id (\d+)", line)
        if match and "-m app" in line:
            pids[int(match.group(2))] = int(match.group(1))
    return pids


def listening_port(pid: int) -> int | None:
    """The TCP port process ``pid`` listens on (127.0.0.1)."""
    out = subprocess.run(["ss", "-Htlnp"], capture_output=True, text=True).stdout
    for line in out.splitlines():
        if f"pid={pid}," in line:
            match = re.search(r"127\.0\.0\.1:(\d+)", line)
            if match:
                return int(match.group(1))
    return None


def established_to(port: int) -> int:
    """How many established TCP connections go to 127.0.0.1:``port``."""
    out = subprocess.run(
        ["ss", "-Htn", "state", "established", f"( dport = :{port} )"],
        capture_output=True,
        text=True,
    ).stdout
    return len([line for line in out.splitlines() if line.strip()])
