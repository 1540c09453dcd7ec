"""The lecture's command-line options and the export command, as a user types them."""

from __future__ import annotations

import subprocess
import sys

import pytest
from browser_support import REPO_ROOT

from app.cli import build_parser, main


def test_lecture_options_are_parsed_and_documented() -> None:
    args = build_parser().parse_args(
        ["--lecture", "--host", "0.0.0.0", "--lecture-db", "x.sqlite3", "--lecture-name", "L3"]
    )
    assert (args.lecture, args.host, args.lecture_db, args.lecture_name) == (
        True, "0.0.0.0", "x.sqlite3", "L3",
    )  # fmt: skip
    text = build_parser().format_help()
    for flag in (
        "--lecture",
        "--lecture-db",
        "--lecture-name",
        "--new-lecture",
        "--sign-in",
        "--new-ids-per-minute",
        "export-polls",
    ):
        assert flag in text
    defaults = build_parser().parse_args([])
    assert defaults.lecture is False and defaults.new_lecture is False
    assert defaults.sign_in is False and defaults.new_ids_per_minute == 20
    args = build_parser().parse_args(
        ["--lecture", "--new-lecture", "--sign-in", "--new-ids-per-minute", "0"]
    )
    assert (args.new_lecture, args.sign_in, args.new_ids_per_minute) == (True, True, 0)


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--lecture-db", "x.sqlite3"], "need --lecture"),
        (["--lecture-name", "L3"], "need --lecture"),
        (["--lecture", "--lecture-name", "  "], "needs a name"),
        (["--new-lecture"], "--new-lecture: these options need --lecture"),
        (["--sign-in", "--new-ids-per-minute", "5"], "--sign-in, --new-ids-per-minute: these"),
        (["--lecture", "--new-ids-per-minute", "lots"], "must be a whole number"),
        (["--lecture", "--new-ids-per-minute", "-1"], "must be between 0 and 100000"),
    ],
)
def test_lecture_option_mistakes_are_explained(
    argv: list[str], needle: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert needle in capsys.readouterr().err


def test_export_polls_runs_from_the_command_line(tmp_path: object) -> None:
    missing = subprocess.run(
        [sys.executable, "-m", "app", "export-polls", "--db", "/nonexistent/polls.sqlite3"],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert missing.returncode == 1 and "no poll file" in missing.stderr
    usage = subprocess.run(
        [sys.executable, "-m", "app", "export-polls", "--help"],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert usage.returncode == 0 and "--lecture NAME" in usage.stdout
