"""Lecture mode fails closed: a bad poll file, a second server, an address this computer
does not have. Each case runs the real command in a subprocess and checks the exit
code, the message (the file and the fix, no traceback) and that nothing listens.

No test sends traffic beyond 127.0.0.1: 192.0.2.1 (TEST-NET-1) is only bound, which
fails locally.
"""

from __future__ import annotations

import os
import signal
import socket
import sqlite3
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from browser_support import REPO_ROOT, RawViserClient, free_port, wait_http
from test_lecture_support import lecture_process

from app.config import AppConfig
from app.features.lecture.store import PollOption, PollStore
from app.features.lessons.progress import ProgressStore
from app.server import serve, start


def _run(*args: str, timeout: float = 60.0) -> tuple[subprocess.CompletedProcess[str], float]:
    started = time.monotonic()
    done = subprocess.run(
        [sys.executable, "-m", "app", *args],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=dict(os.environ, PYTHONPATH=str(REPO_ROOT)),
    )
    return done, time.monotonic() - started


def _listening(port: int) -> bool:
    with socket.socket() as probe:
        probe.settimeout(1.0)
        return probe.connect_ex(("127.0.0.1", port)) == 0


def _good_file(path: Path, polls: int = 40) -> bytes:
    """A real poll file with enough pages that damage lands inside a table."""
    store = PollStore(path)
    lecture = store.lecture("Monday")
    options = (PollOption("gravity", "gravity"), PollOption("inertia", "inertia"))
    for i in range(polls):
        poll = store.create_poll(
            lecture,
            source="typed",
            question_text=f"question {i} " + "x" * 400,
            question_html="q",
            options=options,
            correct_index=0,
        )
        for j in range(15):
            store.answer(poll.poll_id, f"student-{j:04d}", j % 2)
    store.close()
    db = sqlite3.connect(path)
    db.execute("PRAGMA journal_mode=DELETE")  # one self-contained file, no -wal beside it
    db.close()
    return path.read_bytes()


def _read_only(tmp: Path) -> Path:
    path = tmp / "read-only.sqlite3"
    _good_file(path)
    path.chmod(0o444)
    return path


def _random_bytes(tmp: Path) -> Path:
    path = tmp / "random.sqlite3"
    path.write_bytes(os.urandom(16384))
    return path


def _truncated(tmp: Path) -> Path:
    path = tmp / "truncated.sqlite3"
    data = _good_file(tmp / "whole.sqlite3")
    path.write_bytes(data[: len(data) // 2])
    return path


def _truncated_header(tmp: Path) -> Path:
    path = tmp / "header-only.sqlite3"
    data = _good_file(tmp / "whole.sqlite3")
    path.write_bytes(data[:60])
    return path


def _corrupt_pages(tmp: Path) -> Path:
    path = tmp / "corrupt.sqlite3"
    data = bytearray(_good_file(tmp / "whole.sqlite3"))
    page = 4096
    assert len(data) > 6 * page
    for offset in range(2 * page, 5 * page, 5):  # pages 3-5: b-tree pages of the tables
        data[offset] ^= 0x5A
    path.write_bytes(bytes(data))
    return path


def _newer_schema(tmp: Path) -> Path:
    path = tmp / "newer.sqlite3"
    _good_file(path)
    db = sqlite3.connect(path)
    db.execute("PRAGMA user_version = 99")
    db.commit()
    db.close()
    return path


def _directory(tmp: Path) -> Path:
    path = tmp / "polls.sqlite3"
    path.mkdir()
    return path


def _other_app(tmp: Path) -> Path:
    path = tmp / "progress.sqlite3"  # the lessons' own progress file
    ProgressStore(path).close()
    return path


def _foreign_sqlite(tmp: Path) -> Path:
    path = tmp / "contacts.sqlite3"
    with sqlite3.connect(path) as db:
        db.execute("CREATE TABLE people (name TEXT, phone TEXT)")
        db.execute("INSERT INTO people VALUES ('Ann', '555')")
    return path


def _folder_is_a_file(tmp: Path) -> Path:
    (tmp / "notes.txt").write_text("not a folder\n")
    return tmp / "notes.txt" / "polls.sqlite3"


BAD_FILES: dict[str, tuple[Callable[[Path], Path], str]] = {
    "read-only file": (_read_only, "chmod u+w"),
    "random bytes": (_random_bytes, "is not an SQLite file"),
    "truncated file": (_truncated, "damaged"),
    "truncated to its header": (_truncated_header, "damaged"),
    "corrupt pages": (_corrupt_pages, "damaged"),
    "newer schema": (_newer_schema, "newer version"),
    "a directory": (_directory, "is a folder"),
    "the lessons' progress file": (_other_app, "belongs to another program"),
    "another app's SQLite file": (_foreign_sqlite, "belongs to another program"),
    "a file where the folder should be": (_folder_is_a_file, "folder cannot be created"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_a_bad_poll_file_stops_the_server_with_a_message(tmp_path: Path, case: str) -> None:
    make, reason = BAD_FILES[case]
    bad = make(tmp_path)
    before = bad.read_bytes() if bad.is_file() else None
    port = free_port()
    done, took = _run(
        "--lecture", "--host", "127.0.0.1", "--port", str(port), "--lecture-db", str(bad)
    )
    output = done.stdout + done.stderr
    assert done.returncode == 1, output
    assert "Traceback" not in output
    assert done.stderr.startswith("error: lecture mode cannot start: "), output
    assert str(bad) in done.stderr and reason in done.stderr, done.stderr
    assert "--lecture-db PATH" in done.stderr  # the fix: another file
    assert "ready" not in done.stdout and "Students open" not in done.stdout
    assert not _listening(port) and not _listening(port + 1)
    assert took < 30, f"took {took:.1f} s"
    if before is not None:
        assert bad.read_bytes() == before, "the bad file was changed"


def test_a_good_file_next_to_the_bad_ones_still_starts(tmp_path: Path) -> None:
    # The checks refuse only what is wrong: a poll file written by this app opens.
    db = tmp_path / "polls.sqlite3"
    _good_file(db)
    with lecture_process("--lecture-db", str(db), "--lecture-name", "Monday") as (app, _url):
        assert "Resuming lecture “Monday” (40 polls, 600 answers)" in app.text()
        assert "Traceback" not in app.text()


def test_the_server_itself_stops_when_the_lecture_cannot_start(tmp_path: Path) -> None:
    # Started without the command line (no check before listening), a lecture whose
    # file is bad makes serve() return 1, and no browser is given the plain app.
    bad = _random_bytes(tmp_path)
    config = AppConfig(
        host="127.0.0.1",
        port=0,
        verbose=False,
        lecture=True,
        lecture_db=str(bad),
        features=("app.features.lecture:install",),
    )
    app = start(config)
    try:
        assert app.wait_ready(120)
        assert app.fatal_error is not None and str(bad) in app.fatal_error
        assert getattr(app, "lecture", None) is None
        client = RawViserClient(f"http://127.0.0.1:{app.port}")
        try:
            client.wait_for(lambda: "could not start" in _markdown(client), 60)
            time.sleep(1.0)  # anything else the server would send has arrived by now
            assert not client.html_containing('data-testid="state"')  # no arm, no app
            assert not client.html_containing("lecture-status")
        finally:
            client.close()
    finally:
        app.stop()
    previous = signal.getsignal(signal.SIGTERM)
    try:
        assert serve(config) == 1
    finally:
        signal.signal(signal.SIGTERM, previous)


def _markdown(client: RawViserClient) -> str:
    with client._lock:
        return " ".join(str(p.get("_markdown", "")) for p in client.gui.values())


def test_a_second_server_on_the_same_file_is_refused(tmp_path: Path) -> None:
    db = tmp_path / "polls.sqlite3"
    with lecture_process("--lecture-db", str(db)) as (first, _url):
        port = free_port()
        done, took = _run(
            "--lecture", "--host", "127.0.0.1", "--port", str(port), "--lecture-db", str(db)
        )
        assert done.returncode == 1, done.stdout + done.stderr
        assert "Traceback" not in done.stdout + done.stderr
        assert f"{db}: another lecture server is using this file" in done.stderr
        assert f"process {first.proc.pid}, serving http://127.0.0.1:{first.port}/" in done.stderr
        assert "--lecture-db PATH" in done.stderr
        assert not _listening(port) and took < 30
        wait_http(first.url)  # the first one is untouched
        # ... and export-polls still reads the file while it is in use
        export = _run("export-polls", "--db", str(db))[0]
        assert export.returncode == 0 and export.stdout.startswith("lecture,poll,")


def test_the_lock_goes_with_a_crashed_server(tmp_path: Path) -> None:
    db = tmp_path / "polls.sqlite3"
    with lecture_process("--lecture-db", str(db)) as (first, _url):
        os.kill(first.proc.pid, signal.SIGKILL)
        first.proc.wait(10)
    assert (tmp_path / "polls.sqlite3.lock").exists()  # left behind, but not locked
    with lecture_process("--lecture-db", str(db)) as (second, _url):
        assert "New lecture" in second.text() and "another lecture server" not in second.text()


def test_a_host_this_computer_does_not_have_fails_at_once() -> None:
    port = free_port()
    done, took = _run("--host", "192.0.2.1", "--port", str(port), timeout=30)
    assert done.returncode == 1
    assert took < 10, f"took {took:.1f} s"
    assert done.stderr.startswith("error: --host 192.0.2.1: this computer has no such address")
    assert "0.0.0.0" in done.stderr and "127.0.0.1" in done.stderr
    assert "Traceback" not in done.stdout + done.stderr
    assert "ready" not in done.stdout and not _listening(port)


def test_lecture_mode_with_a_foreign_host_fails_before_touching_the_poll_file(
    tmp_path: Path,
) -> None:
    db = tmp_path / "polls.sqlite3"
    done, took = _run("--lecture", "--host", "192.0.2.1", "--lecture-db", str(db), timeout=30)
    assert done.returncode == 1 and took < 10
    assert "this computer has no such address" in done.stderr
    assert not db.exists()


def test_ipv6_loopback_urls_have_brackets(tmp_path: Path) -> None:
    db = tmp_path / "polls.sqlite3"
    with lecture_process("--host", "::1", "--lecture-db", str(db)) as (app, presenter):
        port = app.port
        text = app.text()
        assert f"ready: open http://[::1]:{port}\n" in text
        assert f"Students open: http://[::1]:{port}/\n" in text
        assert presenter.startswith(f"http://[::1]:{port}/presenter/")
        assert "http://::1" not in text and "ws://::1" not in text
        assert "listens on this computer only" in text
        wait_http(f"http://[::1]:{port}")
