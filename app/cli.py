"""Command line: ``robot-dynamics-lab [--host H] [--port P] [--lesson NAME]``.

Also ``robot-dynamics-lab check-lessons [DIR]``, which validates lesson files. Heavy
modules are imported only after the arguments are parsed, so ``--help`` is instant.
"""

from __future__ import annotations

import argparse
import ipaddress
import sys
from collections.abc import Sequence

from app import __version__
from app.config import DEFAULT_HOST, DEFAULT_PORT, AppConfig

__all__ = ["build_parser", "main"]

_EPILOG = """\
commands:
  check-lessons [DIR]   validate every lesson file (default: the lessons that ship
                        with the app); prints each error with file, step and field,
                        exits 1 if there is any error
  export-polls [--db PATH] [--lecture NAME] [-o FILE]
                        write the answers of lecture polls as CSV

examples:
  robot-dynamics-lab                      open http://127.0.0.1:8080 on this computer
  robot-dynamics-lab --host 0.0.0.0       serve a class: students open
                                          http://<this computer's IP>:8080
  robot-dynamics-lab --lecture --host 0.0.0.0
                                          lecture mode: prints a student URL and a
                                          private presenter URL
  robot-dynamics-lab check-lessons lessons/
"""


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--port must be a whole number (got {text!r})") from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"--port must be between 0 and 65535 (got {value})")
    return value


def _host(text: str) -> str:
    if text == "localhost":
        return text
    try:
        ipaddress.ip_address(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--host must be an IP address such as 127.0.0.1 or 0.0.0.0 (got {text!r})"
        ) from None
    return text


def _lesson(text: str) -> str:
    name = text.strip()
    if not name:
        raise argparse.ArgumentTypeError("--lesson needs a lesson name")
    return name


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the server command."""
    parser = argparse.ArgumentParser(
        prog="robot-dynamics-lab",
        description=(
            "Robot Dynamics Lab: a 2-DOF planar arm in the browser, with the joint torques "
            "split into inertial, coupling, centripetal, Coriolis and gravity terms "
            "(Newton-Euler)."
        ),
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--host",
        type=_host,
        default=DEFAULT_HOST,
        help=f"interface to listen on (default {DEFAULT_HOST}; use 0.0.0.0 to serve a class)",
    )
    parser.add_argument(
        "--port",
        type=_port,
        default=DEFAULT_PORT,
        help=f"port to listen on (default {DEFAULT_PORT}; the next free one if it is busy)",
    )
    parser.add_argument(
        "--lesson", type=_lesson, default=None, metavar="NAME", help="open this lesson first"
    )
    lecture = parser.add_argument_group("lecture mode")
    lecture.add_argument(
        "--lecture",
        action="store_true",
        help="one server for a room: the presenter drives, students follow (docs/lecture.md)",
    )
    lecture.add_argument(
        "--lecture-db",
        metavar="PATH",
        default=None,
        help="SQLite file for the lecture's polls (default: in the user's data directory)",
    )
    lecture.add_argument(
        "--lecture-name",
        metavar="NAME",
        default=None,
        help="which lecture in that file; restarting with the same name resumes it "
        "(default: today's date)",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    return parser


def _check_lessons(argv: list[str]) -> int:
    try:
        from app.lessons.check import main as check_main
    except ModuleNotFoundError as exc:
        if exc.name is not None and exc.name.startswith("app.lessons"):
            print(
                "error: check-lessons is not available: the lesson checker "
                f"(app.lessons.check) is not installed ({exc})",
                file=sys.stderr,
            )
            return 2
        raise
    return int(check_main(argv))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``robot-dynamics-lab`` and ``python -m app``; returns the exit code."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    if args_list and args_list[0] == "check-lessons":
        return _check_lessons(args_list[1:])
    if args_list and args_list[0] == "check-robot":
        from app.robots.check import main as check_robot_main

        return int(check_robot_main(args_list[1:]))
    if args_list and args_list[0] == "export-polls":
        from app.lecture.export import main as export_main

        return int(export_main(args_list[1:]))
    parser = build_parser()
    args = parser.parse_args(args_list)
    if (args.lecture_db or args.lecture_name) and not args.lecture:
        parser.error("--lecture-db and --lecture-name need --lecture")
    if args.lecture_name is not None and not args.lecture_name.strip():
        parser.error("--lecture-name needs a name")
    config = AppConfig(
        host=args.host,
        port=args.port,
        lesson=args.lesson,
        lecture=args.lecture,
        lecture_db=args.lecture_db,
        lecture_name=args.lecture_name,
    )
    from app.server import serve

    return serve(config)
