"""The command line: help, flags, the busy-port message, Ctrl-C, check-lessons."""

from __future__ import annotations

import socket
import subprocess
import sys
from pathlib import Path

import pytest
from browser_support import REPO_ROOT, start_app, stop_process, wait_http

from app.cli import build_parser, main
from app.config import AppConfig
from app.server import LabApp, _announce, start


def _run(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "app", *args],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_help_lists_every_flag_and_the_subcommand() -> None:
    done = _run("--help")
    assert done.returncode == 0
    for word in ("--host", "--port", "--lesson", "check-lessons", "127.0.0.1", "8080", "0.0.0.0"):
        assert word in done.stdout, word


def test_defaults_are_local_and_port_8080() -> None:
    args = build_parser().parse_args([])
    assert (args.host, args.port, args.lesson) == ("127.0.0.1", 8080, None)
    args = build_parser().parse_args(["--host", "0.0.0.0", "--port", "9000", "--lesson", "03_x"])
    assert (args.host, args.port, args.lesson) == ("0.0.0.0", 9000, "03_x")


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--port", "http"], "--port must be a whole number"),
        (["--port", "70000"], "--port must be between 0 and 65535"),
        (["--host", "my laptop"], "--host must be an IP address"),
        (["--lesson", "  "], "--lesson needs a lesson name"),
        (["--arm", "planar9"], "argument --arm: must be one of lecture2, planar3"),
        (["--robot", "arm.txt"], "argument --robot: needs a .urdf file"),
        (["--robot", "no/such/arm.urdf"], "argument --robot: no such file"),
        (
            ["--arm", "planar3", "--robot", "assets/robots/scara/scara.urdf"],
            "not allowed with argument",
        ),
        (
            ["--arm", "elbow3", "--lecture", "--workers", "2", "--redis", "redis://127.0.0.1:1"],
            "--arm and --robot cannot be used with --lecture and --workers",
        ),
    ],
)
def test_bad_flags_are_refused_with_a_message(args: list[str], fragment: str) -> None:
    done = _run(*args)
    assert done.returncode == 2
    assert fragment in done.stderr


def test_a_robot_file_that_is_not_a_chain_is_refused_naming_the_problem(tmp_path: Path) -> None:
    bad = tmp_path / "bad.urdf"
    bad.write_text(
        '<robot name="bad"><link name="base"/><link name="a">'
        '<inertial><mass value="-1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>'
        '</inertial></link><joint name="j" type="revolute"><parent link="base"/>'
        '<child link="a"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" '
        'velocity="1"/></joint></robot>'
    )
    done = _run("--robot", str(bad), "--port", "0")
    assert done.returncode == 1
    assert f"--robot {bad}" in done.stderr and "mass" in done.stderr


def test_start_up_path_does_not_import_trimesh_or_sympy() -> None:
    code = (
        "import sys, app.cli, app.server; "
        "print(sorted(m for m in ('trimesh', 'sympy', 'app.session') if m in sys.modules))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO_ROOT, capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


def test_busy_port_is_reported_with_the_port_used() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as blocker:
        blocker.bind(("127.0.0.1", 0))
        blocker.listen()
        busy = blocker.getsockname()[1]
        proc = subprocess.Popen(
            [sys.executable, "-u", "-m", "app", "--host", "127.0.0.1", "--port", str(busy)],
            cwd=REPO_ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        try:
            assert proc.stdout is not None
            lines = [proc.stdout.readline() for _ in range(2)]
            assert lines[0].startswith(f"Port {busy} is busy, so the app uses port ")
            used = int(lines[0].split("uses port ")[1].split()[0])
            assert used != busy
            assert f"ready: open http://127.0.0.1:{used}" in lines[1]
            wait_http(f"http://127.0.0.1:{used}")
        finally:
            code = stop_process(proc)
        rest = proc.stdout.read() if proc.stdout else ""
        assert code == 0
        assert "Stopped" in rest


def test_ctrl_c_stops_the_server_cleanly() -> None:
    with start_app() as app:
        wait_http(app.url)
        assert "Press Ctrl-C to stop." in app.text()
        code = stop_process(app.proc)
        app.proc.wait(5)
    assert code == 0
    assert "Stopped" in app.text()
    assert "Traceback" not in app.text()


def test_class_mode_prints_how_students_connect(capsys: pytest.CaptureFixture[str]) -> None:
    # Tests never listen beyond 127.0.0.1: the server here is local, and only the
    # config says 0.0.0.0, which is what the announcement reads.
    local = start(AppConfig(port=0, verbose=False, features=()))
    try:
        app = LabApp(AppConfig(host="0.0.0.0", port=local.port), local.server)
        _announce(app)
        out = capsys.readouterr().out
        assert f"ready: open http://127.0.0.1:{local.port}" in out
        assert "Students" in out and f":{local.port}" in out
        assert "busy" not in out
    finally:
        local.stop()


def test_check_lessons_forwards_the_directory_and_exit_status(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    status = main(["check-lessons", str(tmp_path)])  # an empty directory has no lessons
    assert status == 1
    assert str(tmp_path) in capsys.readouterr().err


def test_check_lessons_without_the_checker_says_so(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(
        sys.modules, "app.features.lessons.check", None
    )  # as if it were not installed
    assert main(["check-lessons"]) == 2
    assert "check-lessons is not available" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("host", "shown"),
    [
        ("127.0.0.1", "127.0.0.1"),
        ("0.0.0.0", "127.0.0.1"),
        ("::", "[::1]"),
        ("::1", "[::1]"),
        ("2001:db8::7", "[2001:db8::7]"),
        ("localhost", "localhost"),
    ],
)
def test_printed_urls_bracket_ipv6_addresses(host: str, shown: str) -> None:
    from app.config import url_host
    from app.features.lecture.keys import presenter_url, shown_host, student_url

    assert url_host(host) == shown == shown_host(host)
    assert student_url(shown, 8080) == f"http://{shown}:8080/"
    assert student_url(host.strip("[]"), 8080).count("[") == (1 if ":" in host else 0)
    url = presenter_url(shown, 8080, "KEY")
    assert url == f"http://{shown}:8080/presenter/KEY"  # traded once for the presenter cookie


def test_host_problem_binds_locally_and_explains() -> None:
    from app.cli import host_problem

    assert host_problem("127.0.0.1") is None
    problem = host_problem("192.0.2.1")  # TEST-NET-1: only bound, never sent to
    assert problem is not None and "this computer has no such address" in problem


def test_the_server_hands_the_gil_over_at_half_a_millisecond() -> None:
    """Plain mode too (not only a lecture): see GIL_SWITCH_S and docs/lecture.md."""
    import sys

    before = sys.getswitchinterval()
    sys.setswitchinterval(0.005)  # CPython's default
    local = start(AppConfig(port=0, verbose=False, features=()))
    try:
        assert abs(sys.getswitchinterval() - 0.0005) < 1e-9
    finally:
        local.stop()
        sys.setswitchinterval(before)
