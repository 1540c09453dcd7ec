"""Several workers behind one address: nginx, Redis, state kept across workers, faults.

Everything runs on 127.0.0.1: a redis-server of the test's own, the supervisor,
its workers and its nginx (.ci/run installs redis-server and nginx from Debian).
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import tempfile
import time
import uuid

import pytest
from browser_support import REPO_ROOT, start_app, stop_process
from cluster_support import established_to, listening_port, redis_server, worker_pids
from hypothesis import given, settings
from hypothesis import strategies as st
from test_lecture_support import LectureClient, state_in, wait_until

from app.cluster.bus import Bus, BusUnavailable
from app.cluster.codec import decode_state, encode_state
from app.cluster.nginx import NginxProcess, nginx_config
from app.physics import ArmParams
from app.state import ArmState

DEG = math.pi / 180.0


# ----------------------------------------------------------------------------- units


def test_nginx_config_balances_least_connections_and_upgrades_websockets() -> None:
    prefix = tempfile.mkdtemp()
    text = nginx_config("127.0.0.1", 18000, [18001, 18002, 18003], prefix)
    assert "least_conn;" in text
    for port in (18001, 18002, 18003):
        assert f"server 127.0.0.1:{port} max_fails=1" in text
    assert "proxy_set_header Upgrade $http_upgrade;" in text
    assert "proxy_set_header Connection $connection_upgrade;" in text
    assert "proxy_set_header Host $http_host;" in text  # the workers check the public Host
    assert "listen 127.0.0.1:18000;" in text
    assert "listen [::1]:18000;" in nginx_config("::1", 18000, [18001], prefix)
    with pytest.raises(ValueError, match="at least one worker"):
        nginx_config("127.0.0.1", 18000, [], prefix)
    NginxProcess("127.0.0.1", 18000, [18001, 18002], prefix).test()  # nginx -t accepts it


def test_state_codec_round_trip_and_refusals() -> None:
    state = ArmState.default().replace(
        q=(0.3, -1.2), params=ArmParams.default().replace(m2=4.5, g=0.0)
    )
    state = state.replace(view=state.view.with_term("gravity", False).with_option("fbd.x", True))
    assert decode_state(encode_state(state)) == state
    good = encode_state(state)
    for bad in (
        b"",
        b"[]",
        b"{",
        good.replace(b'"q":[0.3', b'"q":[1e400'),  # not finite
        good.replace(b'"q":[0.3', b'"q":[300'),  # outside the slider's range
        good.replace(b'"m2":4.5', b'"m2":-1'),  # refused by ArmParams
        good.replace(b'"terms":[', b'"terms":["magic",'),
        b"[" * 100_000,  # deep nesting
        b" " * 20_000 + good,  # larger than the cap
    ):
        assert decode_state(bad) is None, bad[:60]


@settings(max_examples=60, deadline=None)
@given(
    q=st.tuples(*[st.floats(-math.pi, math.pi)] * 2),
    qd=st.tuples(*[st.floats(-10, 10)] * 2),
    qdd=st.tuples(*[st.floats(-20, 20)] * 2),
)
def test_state_codec_keeps_every_valid_pose(q, qd, qdd) -> None:  # type: ignore[no-untyped-def]
    state = ArmState.default().replace(q=q, qd=qd, qdd=qdd)
    assert decode_state(encode_state(state)) == state


def test_bus_without_redis_says_so_and_never_raises(caplog: pytest.LogCaptureFixture) -> None:
    from browser_support import free_port

    bus = Bus(f"redis://127.0.0.1:{free_port()}/0")  # nothing listens there
    with pytest.raises(BusUnavailable, match="does not answer"):
        bus.check()
    with caplog.at_level("WARNING"):
        assert bus.get("state:x") is None
        assert bus.set("state:x", b"1", 10) is False
        assert bus.publish("lecture", b"1") is False
    assert not bus.available
    assert sum("Redis went away" in r.getMessage() for r in caplog.records) == 1  # said once
    bus.close()


def test_workers_need_redis_and_a_sane_count() -> None:
    def run(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [sys.executable, "-m", "app", *args],
            capture_output=True,
            text=True,
            timeout=60,
            cwd=REPO_ROOT,
        )

    out = run("--workers", "2")
    assert out.returncode == 2 and "--workers needs --redis" in out.stderr
    out = run("--workers", "0", "--redis", "redis://127.0.0.1:1/0")
    assert out.returncode == 2 and "between 1 and" in out.stderr
    out = run("--workers", "2", "--redis", "http://127.0.0.1/")
    assert out.returncode == 2 and "--redis must be a URL" in out.stderr
    from browser_support import free_port

    out = run("--workers", "2", "--redis", f"redis://127.0.0.1:{free_port()}/0")
    assert out.returncode == 1 and "does not answer" in out.stderr


def test_workers_start_with_the_lecturers_options(capsys: pytest.CaptureFixture[str]) -> None:
    """What the lecturer set on the command line holds on every worker."""
    from app.cli import main as cli_main
    from app.cluster.supervisor import worker_command
    from app.config import AppConfig

    redis = "redis://127.0.0.1:6379/0"
    base = AppConfig(port=8080, workers=2, redis_url=redis)
    lecture = AppConfig(
        port=8080,
        workers=2,
        redis_url=redis,
        lecture=True,
        lecture_name="week 3",
        lecture_sign_in=True,
        lecture_new_ids_per_minute=0,
    )
    cmd = worker_command(lecture, 1)
    assert cmd[cmd.index("--worker-id") + 1] == "1"
    assert cmd[cmd.index("--lecture-name") + 1] == "week 3"
    assert "--sign-in" in cmd
    assert cmd[cmd.index("--new-ids-per-minute") + 1] == "0"
    plain = worker_command(base, 0)
    assert "--lecture" not in plain and "--sign-in" not in plain and "--arm" not in plain
    arm = worker_command(AppConfig(port=8080, workers=2, redis_url=redis, arm="planar3"), 0)
    assert arm[arm.index("--arm") + 1] == "planar3"
    urdf = str(REPO_ROOT / "assets" / "robots" / "x.urdf")
    robot = worker_command(
        AppConfig(port=8080, workers=2, redis_url=redis, arm="x", robot_path=urdf), 0
    )
    assert robot[robot.index("--robot") + 1] == urdf and "--arm" not in robot
    # What a cluster cannot do is refused with a message, before anything starts.
    for extra, words in (
        (["--new-lecture"], "--new-lecture cannot be used with --workers"),
        (["--lecture-db", "/tmp/x.sqlite3"], "--lecture-db cannot be used with --workers"),
    ):
        with pytest.raises(SystemExit) as stop:
            cli_main(["--workers", "2", "--redis", redis, "--lecture", *extra])
        assert stop.value.code == 2
        assert words in capsys.readouterr().err


# ----------------------------------------------------------------------------- cluster


def _worker_of(client_port_counts: dict[int, int], ports: dict[int, int]) -> int:
    """Which worker (id) gained a connection since ``client_port_counts`` was taken."""
    gained = [i for i, p in ports.items() if established_to(p) > client_port_counts[i]]
    assert len(gained) == 1, (gained, client_port_counts)
    return gained[0]


def _counts(ports: dict[int, int]) -> dict[int, int]:
    return {i: established_to(p) for i, p in ports.items()}


def _sid() -> dict[str, str]:
    return {"rdl-student": uuid.uuid4().hex}


def test_two_workers_share_the_address_and_a_killed_workers_students_carry_on() -> None:
    with (
        redis_server() as redis,
        start_app("--workers", "2", "--redis", redis.url, timeout=240) as app,
    ):
        wait_until(lambda: len(worker_pids()) == 2, 60, "two workers")
        pids = worker_pids()
        ports = {i: listening_port(pid) for i, pid in pids.items()}
        assert all(ports.values()), ports

        # New connections are spread over both workers (least connections).
        clients, placed = [], []
        for _ in range(4):
            before = _counts(ports)  # type: ignore[arg-type]
            client = LectureClient(app.port, storage=_sid())
            state_in(client, timeout=120)
            wait_until(lambda b=before: sum(_counts(ports).values()) > sum(b.values()), 10)  # type: ignore[arg-type]
            placed.append(_worker_of(before, ports))  # type: ignore[arg-type]
            clients.append(client)
        assert set(placed) == {0, 1}, placed

        # Student A moves θ1; the state reaches Redis under A's local-storage id.
        a, victim = clients[0], placed[0]
        sid = a.storage["rdl-student"]
        a.set_value(a.uuid_for_label("θ1"), 70.0)
        wait_until(lambda: abs(state_in(a)["q"][0] - 70 * DEG) < 1e-9, 20, "θ1 = 70°")
        wait_until(lambda: '"q":[1.2217' in redis.cli("GET", f"rdl:state:{sid}"), 10, "saved")

        # kill -9 A's worker in the middle of the class.
        os.kill(pids[victim], signal.SIGKILL)
        a.close()
        started = time.monotonic()
        back = LectureClient(app.port, storage=dict(a.storage))
        wait_until(
            lambda: abs(state_in(back, timeout=30)["q"][0] - 70 * DEG) < 1e-9,
            30,
            "A's state on another worker",
        )
        assert time.monotonic() - started < 5.0  # reconnected and restored within 5 s

        # Students on the other worker never noticed.
        survivor = next(c for c, w in zip(clients, placed, strict=True) if w != victim)
        survivor.set_value(survivor.uuid_for_label("θ2"), -30.0)
        wait_until(lambda: abs(state_in(survivor)["q"][1] + 30 * DEG) < 1e-9, 20, "θ2 moved")

        # The supervisor starts the dead worker again.
        wait_until(
            lambda: worker_pids().get(victim) not in (None, pids[victim]), 120, "worker restarted"
        )
        assert "starting it again" in app.text()
        for client in (*clients, back):
            client.close()
        assert stop_process(app.proc) == 0
    wait_until(lambda: not worker_pids(), 20, "no worker left")


def test_workers_carry_on_when_redis_goes_away() -> None:
    with (
        redis_server() as redis,
        start_app("--workers", "2", "--redis", redis.url, timeout=240) as app,
    ):
        wait_until(lambda: len(worker_pids()) == 2, 60, "two workers")
        redis.stop()
        client = LectureClient(app.port, storage=_sid())
        state_in(client, timeout=120)
        client.set_value(client.uuid_for_label("θ1"), 20.0)
        wait_until(lambda: abs(state_in(client)["q"][0] - 20 * DEG) < 1e-9, 20, "θ1 moved")
        wait_until(lambda: "Redis went away" in app.text(), 20, "the workers say so")
        assert len(worker_pids()) == 2  # nobody crashed
        assert "Traceback" not in app.text()
        client.close()
