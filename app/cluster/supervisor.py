"""``robot-dynamics-lab --workers N --redis URL``: N worker processes behind nginx.

The supervisor (this process) starts the workers on free loopback ports, each an
ordinary app server with ``--worker-id`` and ``--redis``, waits until each says it
is ready, then starts nginx on the address the lecturer asked for (the generated
config is in a temporary folder; app.cluster.nginx). It prints the addresses,
then watches: a worker that dies is started again and nginx is told its new port
(meanwhile nginx sends new connections to the others). Ctrl-C or SIGTERM stops
nginx first, then the workers.

The workers share what must be shared through Redis (app.cluster.bus): each
browser's state (app.cluster.sync) and, in lecture mode, the presenter's state,
the polls and the answers (app.cluster.lecture). The presenter key is made here
and handed to the workers in their environment, never on a command line.
"""

from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from pathlib import Path

from app.cluster.bus import Bus, BusUnavailable
from app.cluster.lecture import KEY_ENV
from app.cluster.nginx import NginxError, NginxProcess, find_nginx
from app.config import AppConfig

__all__ = ["READY_PREFIX", "Worker", "serve_cluster", "worker_command"]

READY_PREFIX = "RDL-WORKER-READY port="
START_TIMEOUT_S = 300.0


def worker_command(config: AppConfig, index: int) -> list[str]:
    """The command line of worker ``index`` (loopback, any free port)."""
    cmd = [sys.executable, "-m", "app", "--host", "127.0.0.1", "--port", "0"]
    cmd += ["--worker-id", str(index), "--redis", str(config.redis_url)]
    if config.db_url:
        cmd += ["--db", config.db_url]
    cmd += ["--public-address", _public(config)]
    for name in _front_names(config):
        cmd += ["--public-host", name]
    if config.lesson:
        cmd += ["--lesson", config.lesson]
    if config.robot_path:
        cmd += ["--robot", str(Path(config.robot_path).resolve())]
    elif config.arm != "lecture2":
        cmd += ["--arm", config.arm]
    if config.lecture:
        cmd.append("--lecture")
        if config.lecture_name:
            cmd += ["--lecture-name", config.lecture_name]
        if config.lecture_sign_in:
            cmd.append("--sign-in")
        # every worker keeps the lecturer's limit (app.features.lecture.identity)
        cmd += ["--new-ids-per-minute", str(config.lecture_new_ids_per_minute)]
    return cmd


def _front_names(config: AppConfig) -> list[str]:
    """Host names browsers use to reach nginx, which the workers must accept in Host
    and Origin (they listen on loopback only)."""
    from app.features.lecture.setup import lan_addresses

    names = list(config.public_hosts)
    if config.host in ("0.0.0.0", "", "::"):
        names += lan_addresses()
    elif config.host not in ("127.0.0.1", "localhost", "::1"):
        names.append(config.host)
    return list(dict.fromkeys(names))


def _public(config: AppConfig) -> str:
    host = config.host
    shown = f"[{host}]" if ":" in host else host
    return f"{shown}:{config.port}"


class Worker:
    """One worker process and the port it listens on."""

    def __init__(self, config: AppConfig, index: int, env: dict[str, str]) -> None:
        self.config = config
        self.index = index
        self.env = env
        self.port: int | None = None
        self.process: subprocess.Popen[str] | None = None
        self.restarts = 0
        self._ready = threading.Event()

    def start(self) -> None:
        """Spawn the process; its stdout is read on a thread for the ready line."""
        self._ready.clear()
        self.port = None
        self.process = subprocess.Popen(
            worker_command(self.config, self.index),
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=None,  # a worker's warnings go to the lecturer's terminal
            text=True,
            env=self.env,
            preexec_fn=_die_with_parent,
        )
        threading.Thread(target=self._pump, name=f"rdl-worker-{self.index}", daemon=True).start()

    def _pump(self) -> None:
        process = self.process
        assert process is not None and process.stdout is not None
        for line in process.stdout:
            match = re.match(re.escape(READY_PREFIX) + r"(\d+)", line.strip())
            if match:
                self.port = int(match.group(1))
                self._ready.set()

    def wait_ready(self, timeout_s: float = START_TIMEOUT_S) -> bool:
        """True once the worker printed its port (False if it died or timed out)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self._ready.wait(0.1):
                return True
            if self.process is None or self.process.poll() is not None:
                return False
        return False

    def alive(self) -> bool:
        """True while the process runs."""
        return self.process is not None and self.process.poll() is None

    def stop(self, timeout_s: float = 10.0) -> None:
        """SIGTERM, then kill."""
        process = self.process
        if process is None or process.poll() is not None:
            return
        process.terminate()
        try:
            process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(timeout=timeout_s)


def _die_with_parent() -> None:
    """In the child, before exec: get SIGTERM if the supervisor dies (Linux)."""
    with contextlib.suppress(Exception):
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


def _fail(message: str) -> int:
    print(f"error: {message}", file=sys.stderr, flush=True)
    return 1


def serve_cluster(config: AppConfig, *, ready_file: str | None = None) -> int:
    """Run the workers and nginx until Ctrl-C or SIGTERM; return the exit code."""
    try:
        find_nginx()
        bus = Bus(str(config.redis_url))
        bus.check()
        bus.close()
    except (NginxError, BusUnavailable) as exc:
        return _fail(str(exc))
    env = dict(os.environ)
    key = None
    notice = None
    if config.lecture:
        try:
            config, key, notice = _prepare_lecture(config)
        except Exception as exc:  # the lecture cannot start: nothing is served
            return _fail(f"lecture mode cannot start: {exc}")
        env[KEY_ENV] = key
    workers = [Worker(config, i, env) for i in range(config.workers)]
    prefix = Path(tempfile.mkdtemp(prefix="rdl-nginx-"))
    nginx: NginxProcess | None = None
    stop = threading.Event()

    def on_signal(_signum: int, _frame: object) -> None:
        stop.set()

    with contextlib.suppress(ValueError):
        signal.signal(signal.SIGTERM, on_signal)
    try:
        for worker in workers:
            worker.start()
        for worker in workers:
            if not worker.wait_ready():
                return _fail(f"worker {worker.index} did not start (see its messages above)")
        nginx = NginxProcess(config.host, config.port, _ports(workers), prefix)
        try:
            nginx.start()
        except (NginxError, OSError) as exc:
            return _fail(f"could not start nginx on {_public(config)}: {exc}")
        _announce(config, workers, key, notice)
        if ready_file:
            Path(ready_file).write_text(" ".join(str(p) for p in _ports(workers)))
        while not stop.wait(0.25):
            _watch(workers, nginx, config)
    except KeyboardInterrupt:
        pass
    finally:
        print("\nStopping...", flush=True)
        if nginx is not None:
            nginx.stop()
        for worker in workers:
            worker.stop()
    return 0


def _ports(workers: Sequence[Worker]) -> list[int]:
    return [w.port for w in workers if w.port is not None]


def _watch(workers: Sequence[Worker], nginx: NginxProcess, config: AppConfig) -> None:
    """Start again any worker that died, and point nginx at its new port."""
    for worker in workers:
        if worker.alive():
            continue
        code = worker.process.returncode if worker.process is not None else None
        print(f"Worker {worker.index} stopped (exit code {code}); starting it again.", flush=True)
        worker.restarts += 1
        worker.start()
        if worker.wait_ready():
            nginx.config_path.write_text(_config_text(config, _ports(workers), nginx.prefix))
            nginx.reload()


def _config_text(config: AppConfig, ports: list[int], prefix: Path) -> str:
    from app.cluster.nginx import nginx_config

    return nginx_config(config.host, config.port, ports, prefix)


def _prepare_lecture(config: AppConfig) -> tuple[AppConfig, str, str]:
    """Choose the lecture once for every worker, and make this run's presenter key.

    The key replaces any key an earlier run left in Redis, and the cookies it was
    exchanged for stop counting: an old presenter link does not work after a restart.
    """
    import dataclasses

    import redis

    from app.cluster.bus import PREFIX
    from app.cluster.lecture import NoLock, shared_poll_store
    from app.features.lecture.keys import new_key
    from app.features.lecture.setup import choose_lecture

    client = redis.Redis.from_url(str(config.redis_url), socket_timeout=2.0)
    try:
        store, where = shared_poll_store(config, client, str(config.redis_url))
        prepared = choose_lecture(config, where, store, NoLock())
        if config.db_url:
            store.close()
        key = new_key()
        pipe = client.pipeline(transaction=True)
        pipe.set(f"{PREFIX}lecture:{prepared.name}:key", key)
        pipe.delete(f"{PREFIX}lecture:{prepared.name}:tokens")
        pipe.execute()
    finally:
        client.close()
    return dataclasses.replace(config, lecture_name=prepared.name), key, prepared.notice()


def _announce(
    config: AppConfig, workers: Sequence[Worker], key: str | None, notice: str | None
) -> None:
    from app.features.lecture.keys import presenter_url, shown_host, student_url

    host = shown_host(config.host)
    print(
        f"Robot Dynamics Lab is ready: open {student_url(host, config.port).rstrip('/')} "
        f"({len(workers)} workers behind nginx)",
        flush=True,
    )
    if key is not None:
        print(notice, flush=True)
        print(f"  Students open: {student_url(host, config.port)}", flush=True)
        print(
            f"  Presenter opens (keep this link private): {presenter_url(host, config.port, key)}",
            flush=True,
        )
    print("Press Ctrl-C to stop.", flush=True)
