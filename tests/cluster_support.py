"""Helpers for the multi-worker tests: a private redis-server and PostgreSQL server,
the workers' ports and pids, and connections counted per worker (all on 127.0.0.1)."""

from __future__ import annotations

import contextlib
import glob
import os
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
    workdir: str = ""

    @property
    def url(self) -> str:
        return f"redis://127.0.0.1:{self.port}/0"

    def restart(self) -> None:
        """Start the stopped server again on the same port (empty: no persistence)."""
        self.stop()
        self.proc = _start_redis(self.port, self.workdir)
        _wait_for_redis(self)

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


def _start_redis(port: int, workdir: str) -> subprocess.Popen[bytes]:
    binary = shutil.which("redis-server")
    assert binary, "redis-server is not installed (.ci/run installs it from Debian)"
    return subprocess.Popen(
        [binary, "--port", str(port), "--bind", "127.0.0.1", "--save", "",
         "--appendonly", "no", "--dir", workdir],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip


def _wait_for_redis(server: RedisServer) -> None:
    deadline = time.monotonic() + 10
    while True:
        try:
            if server.cli("ping") == "PONG":
                return
        except subprocess.CalledProcessError:
            pass
        if time.monotonic() > deadline:
            server.stop()
            raise RuntimeError("redis-server did not start")
        time.sleep(0.05)


@contextlib.contextmanager
def redis_server() -> Iterator[RedisServer]:
    """Start redis-server on a free loopback port; stop it afterwards."""
    port = free_port()
    workdir = tempfile.mkdtemp(prefix="rdl-redis-")
    server = RedisServer(_start_redis(port, workdir), port, workdir)
    _wait_for_redis(server)
    try:
        yield server
    finally:
        server.stop()


@dataclass
class PostgresServer:
    """A PostgreSQL server of the test's own: a fresh cluster in a temporary folder,
    trust authentication, loopback only, no fsync."""

    proc: subprocess.Popen[bytes]
    port: int
    datadir: str

    @property
    def url(self) -> str:
        return f"postgresql://postgres@127.0.0.1:{self.port}/postgres"

    def restart(self) -> None:
        """Start the stopped server again, on the same port and data."""
        self.stop()
        self.proc = _start_postgres(self.datadir, self.port)
        _wait_for_postgres(self)

    def stop(self) -> None:
        """A "fast" shutdown (the clients' sessions end), through pg_ctl: the process
        started may be runuser, which does not pass every signal on."""
        if self.proc.poll() is None:
            subprocess.run(
                [*_as_postgres_user(), _postgres_bin("pg_ctl"), "stop", "-D", self.datadir,
                 "-m", "fast", "-w", "-t", "20"],
                capture_output=True, timeout=30,
            )  # fmt: skip
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)


def _postgres_bin(name: str) -> str:
    found = shutil.which(name) or next(
        iter(sorted(glob.glob(f"/usr/lib/postgresql/*/bin/{name}"), reverse=True)), None
    )
    assert found, f"PostgreSQL's {name} is not installed (.ci/run installs postgresql from Debian)"
    return found


def _as_postgres_user() -> list[str]:
    """PostgreSQL refuses to run as root: as root, run it as the postgres user."""
    if os.geteuid() != 0:
        return []
    runuser = shutil.which("runuser")
    assert runuser, "runuser (util-linux) is needed to start PostgreSQL as root"
    return [runuser, "-u", "postgres", "--"]


def _start_postgres(datadir: str, port: int) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [*_as_postgres_user(), _postgres_bin("postgres"), "-D", datadir, "-p", str(port),
         "-c", "listen_addresses=127.0.0.1", "-c", f"unix_socket_directories={datadir}",
         "-c", "fsync=off", "-c", "max_connections=60"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip


def _wait_for_postgres(server: PostgresServer) -> None:
    import psycopg

    deadline = time.monotonic() + 30
    while True:
        try:
            psycopg.connect(server.url, connect_timeout=2).close()
            return
        except psycopg.OperationalError:
            if server.proc.poll() is not None or time.monotonic() > deadline:
                server.stop()
                raise RuntimeError("postgres did not start") from None
            time.sleep(0.1)


def drop_schema(url: str) -> None:
    """Empty the app's tables: drop its schema (the stores create it again)."""
    import psycopg

    from app.cluster.pgstore import SCHEMA

    with psycopg.connect(url, autocommit=True) as conn:
        conn.execute(f"DROP SCHEMA IF EXISTS {SCHEMA} CASCADE")


@contextlib.contextmanager
def postgres_server() -> Iterator[PostgresServer]:
    """initdb a fresh cluster and start postgres on a free loopback port; stop it afterwards."""
    prefix = _as_postgres_user()
    datadir = tempfile.mkdtemp(prefix="rdl-pg-")
    if prefix:
        import pwd

        user = pwd.getpwnam("postgres")
        os.chown(datadir, user.pw_uid, user.pw_gid)
    subprocess.run(
        [*prefix, _postgres_bin("initdb"), "-D", datadir, "-U", "postgres", "--auth=trust",
         "-E", "UTF8", "--no-sync"],
        check=True, capture_output=True, timeout=120,
    )  # fmt: skip
    port = free_port()
    server = PostgresServer(_start_postgres(datadir, port), port, datadir)
    _wait_for_postgres(server)
    try:
        yield server
    finally:
        server.stop()
        shutil.rmtree(datadir, ignore_errors=True)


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
