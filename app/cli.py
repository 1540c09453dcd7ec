"""Command line: ``robot-dynamics-lab [--host H] [--port P] [--lesson NAME]``.

Also ``robot-dynamics-lab check-lessons [DIR]``, which validates lesson files. Heavy
modules are imported only after the arguments are parsed, so ``--help`` is instant.
"""

from __future__ import annotations

import argparse
import errno
import ipaddress
import socket
import sys
from collections.abc import Sequence

from app import __version__
from app.config import DEFAULT_HOST, DEFAULT_NEW_IDS_PER_MINUTE, DEFAULT_PORT, AppConfig

__all__ = ["MAX_WORKERS", "build_parser", "host_problem", "main"]

MAX_WORKERS = 64

_EPILOG = """\
commands:
  check-lessons [DIR]   validate every lesson file (default: the lessons that ship
                        with the app); prints each error with file, step and field,
                        exits 1 if there is any error
  export-polls [--db PATH|URL] [--lecture NAME] [-o FILE]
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


def _workers(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--workers must be a whole number (got {text!r})"
        ) from None
    if not 1 <= value <= MAX_WORKERS:
        raise argparse.ArgumentTypeError(
            f"--workers must be between 1 and {MAX_WORKERS} (got {value})"
        )
    return value


def _redis_url(text: str) -> str:
    if not text.startswith(("redis://", "rediss://", "unix://")) or len(text) > 500:
        raise argparse.ArgumentTypeError(
            f"--redis must be a URL such as redis://127.0.0.1:6379/0 (got {text!r})"
        )
    return text


def _db_url(text: str) -> str:
    from app.cluster.pgstore import check_db_url

    try:
        return check_db_url(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _per_minute(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--new-ids-per-minute must be a whole number (got {text!r})"
        ) from None
    if not 0 <= value <= 100_000:
        raise argparse.ArgumentTypeError(
            f"--new-ids-per-minute must be between 0 and 100000 (got {value})"
        )
    return value


def _public_host(text: str) -> str:
    from app.access import host_name

    parsed = host_name(text)
    if parsed is None or parsed[1] is not None:
        raise argparse.ArgumentTypeError(
            f"--public-host must be a host name such as lab.example.org, without a port "
            f"or a path (got {text!r})"
        )
    return parsed[0]


def _lesson(text: str) -> str:
    name = text.strip()
    if not name:
        raise argparse.ArgumentTypeError("--lesson needs a lesson name")
    return name


def _arm(text: str) -> str:
    from app.robots import ROBOTS

    name = text.strip()
    if name not in ROBOTS:
        raise argparse.ArgumentTypeError(
            f"must be one of {', '.join(ROBOTS)} (got {text!r}); "
            "use --robot PATH.urdf for a file of your own"
        )
    return name


def _robot_file(text: str) -> str:
    from pathlib import Path

    path = Path(text)
    if path.suffix.lower() != ".urdf":
        raise argparse.ArgumentTypeError(f"needs a .urdf file (got {text!r})")
    if not path.is_file():
        raise argparse.ArgumentTypeError(f"no such file: {text}")
    return str(path)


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
        "--public-host",
        type=_public_host,
        action="append",
        default=[],
        metavar="NAME",
        help="a name the server also answers to, e.g. a reverse proxy's public name "
        "(repeatable; requests for other host names are refused)",
    )
    parser.add_argument(
        "--lesson", type=_lesson, default=None, metavar="NAME", help="open this lesson first"
    )
    arms = parser.add_mutually_exclusive_group()
    arms.add_argument(
        "--arm",
        type=_arm,
        default="lecture2",
        metavar="NAME",
        help="open this arm: lecture2 (the lecture's 2-link arm, the default), planar3, "
        "elbow3, scara, arm6; ur5 and panda with the [robots] extra",
    )
    arms.add_argument(
        "--robot",
        type=_robot_file,
        default=None,
        metavar="PATH.urdf",
        help="open the serial arm of this URDF file (checked first: "
        "robot-dynamics-lab check-robot PATH explains any problem)",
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
        help="which lecture in that file; an existing one is resumed, and the notice "
        "says so with its polls and answers (default: today's date, and a new numbered "
        "lecture if that one already has polls)",
    )
    lecture.add_argument(
        "--new-lecture",
        action="store_true",
        help="start a new lecture even if the name is taken (it gets a number: 'NAME (2)')",
    )
    lecture.add_argument(
        "--sign-in",
        action="store_true",
        help="students may give a name or student number; the poll export carries it",
    )
    lecture.add_argument(
        "--new-ids-per-minute",
        type=_per_minute,
        default=DEFAULT_NEW_IDS_PER_MINUTE,
        metavar="N",
        help="new browsers one network address may bring into the polls per minute "
        f"(default {DEFAULT_NEW_IDS_PER_MINUTE}, a quarter of it at once; 0: no limit)",
    )
    cluster = parser.add_argument_group("several workers (docs/scale.md)")
    cluster.add_argument(
        "--workers",
        type=_workers,
        default=1,
        metavar="N",
        help="run N worker processes behind one address (nginx balances them; needs --redis)",
    )
    cluster.add_argument(
        "--redis",
        type=_redis_url,
        default=None,
        metavar="URL",
        help="Redis the workers share, e.g. redis://127.0.0.1:6379/0",
    )
    cluster.add_argument(
        "--db",
        type=_db_url,
        default=None,
        metavar="URL",
        help="PostgreSQL for polls, answers and lesson progress, shared by every worker, "
        "e.g. postgresql://rdl@127.0.0.1/rdl (psycopg 3; default: SQLite, or Redis with --redis)",
    )
    cluster.add_argument("--worker-id", type=int, default=None, help=argparse.SUPPRESS)
    cluster.add_argument("--public-address", default=None, help=argparse.SUPPRESS)
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    return parser


def _check_lessons(argv: list[str]) -> int:
    try:
        from app.features.lessons.check import main as check_main
    except ModuleNotFoundError as exc:
        if exc.name is not None and exc.name.startswith("app.features.lessons"):
            print(
                "error: check-lessons is not available: the lesson checker "
                f"(app.features.lessons.check) is not installed ({exc})",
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
        from app.features.lecture.export import main as export_main

        return int(export_main(args_list[1:]))
    parser = build_parser()
    args = parser.parse_args(args_list)
    lecture_only = {
        "--lecture-db": args.lecture_db,
        "--lecture-name": args.lecture_name,
        "--new-lecture": args.new_lecture,
        "--sign-in": args.sign_in,
        "--new-ids-per-minute": args.new_ids_per_minute != DEFAULT_NEW_IDS_PER_MINUTE,
    }
    given = [flag for flag, value in lecture_only.items() if value]
    if given and not args.lecture:
        if set(given) <= {"--lecture-db", "--lecture-name"}:
            parser.error("--lecture-db and --lecture-name need --lecture")
        parser.error(f"{', '.join(given)}: these options need --lecture")
    if args.lecture_name is not None and not args.lecture_name.strip():
        parser.error("--lecture-name needs a name")
    if args.db is not None and args.lecture_db is not None:
        parser.error("--db and --lecture-db name two places for the polls: give one")
    if args.workers > 1 and not args.redis:
        parser.error("--workers needs --redis (the workers share state through Redis)")
    if args.workers > 1 and args.new_lecture:
        parser.error(
            "--new-lecture cannot be used with --workers: give the new lecture a name of "
            "its own with --lecture-name"
        )
    if args.workers > 1 and args.lecture_db is not None:
        parser.error(
            "--lecture-db cannot be used with --workers: the workers keep the polls in "
            "Redis, or in PostgreSQL with --db"
        )
    if args.lecture and args.workers > 1 and (args.arm != "lecture2" or args.robot is not None):
        parser.error(
            "--arm and --robot cannot be used with --lecture and --workers: the workers "
            "share the lecture's 2-link arm only; run one process for another arm"
        )
    arm = args.arm
    if args.robot is not None or arm != "lecture2":
        problem = _arm_problem(arm, args.robot)
        if problem is not None:
            print(f"error: {problem}", file=sys.stderr)
            return 1
        if args.robot is not None:
            from pathlib import Path

            arm = Path(args.robot).stem
    problem = host_problem(args.host)
    if problem is not None:
        print(f"error: {problem}", file=sys.stderr)
        return 1
    config = AppConfig(
        host=args.host,
        port=args.port,
        lesson=args.lesson,
        lecture=args.lecture,
        lecture_db=args.lecture_db,
        lecture_name=args.lecture_name,
        lecture_new=args.new_lecture,
        lecture_sign_in=args.sign_in,
        lecture_new_ids_per_minute=args.new_ids_per_minute,
        workers=args.workers,
        redis_url=args.redis,
        db_url=args.db,
        worker_id=args.worker_id,
        verbose=args.worker_id is None,  # a worker's supervisor prints the addresses
        public_address=args.public_address,
        public_hosts=tuple(args.public_host),
        arm=arm,
        robot_path=args.robot,
    )
    if config.workers > 1:
        from app.cluster.supervisor import serve_cluster

        return serve_cluster(config)
    if config.lecture and config.redis_url is None:
        # Open and lock the poll file (or reach --db) before anything listens: a lecture
        # that cannot start must not leave an ordinary, unguarded app in front of the class.
        from app.features.lecture.setup import LectureStartError, prepare_lecture

        try:
            prepare_lecture(config, hand_over=True)
        except LectureStartError as exc:
            print(f"error: lecture mode cannot start: {exc}", file=sys.stderr)
            return 1
    from app.server import serve

    return serve(config)


def _arm_problem(name: str, path: str | None) -> str | None:
    """Why the arm asked for cannot be opened (None when it loads)."""
    from app.robots import MissingExtra, load_robot

    try:
        if path is not None:
            from app.physics import SerialArm

            SerialArm.from_urdf(path)
        else:
            load_robot(name)
    except MissingExtra as exc:
        return f"--arm {name}: {exc}"
    except (ValueError, OSError) as exc:
        what = f"--robot {path}" if path is not None else f"--arm {name}"
        return f"{what}: {exc}"
    return None


def host_problem(host: str) -> str | None:
    """Why the server could not listen on ``host``, or None when it can.

    Binds a throw-away socket to port 0 of the address (nothing is sent anywhere),
    so an address this computer does not have is reported at once instead of the
    server trying port after port.
    """
    try:
        infos = socket.getaddrinfo(host, 0, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except socket.gaierror as exc:
        return f"--host {host}: cannot be resolved ({exc})"
    errors: list[OSError] = []
    for family, kind, proto, _name, address in infos:
        try:
            with socket.socket(family, kind, proto) as probe:
                probe.bind(address)
            return None
        except OSError as exc:
            errors.append(exc)
    first = errors[0] if errors else OSError("no address")
    if first.errno == errno.EADDRNOTAVAIL:
        return (
            f"--host {host}: this computer has no such address (did its network "
            "address change?). Use 127.0.0.1 for this computer only, 0.0.0.0 for every "
            "network it is on, or one of its current addresses (ip addr / ipconfig)."
        )
    if first.errno == errno.EAFNOSUPPORT:
        return f"--host {host}: this computer has IPv6 switched off; use 127.0.0.1 or 0.0.0.0"
    return f"--host {host}: cannot listen there ({first.strerror or first})"
