"""``robot-dynamics-lab export-polls``: the answers of lecture polls as CSV.

    robot-dynamics-lab export-polls [--db PATH|postgresql://...] [--lecture NAME ...] [-o FILE]

Writes one row per answer (columns in ``app.features.lecture.store.CSV_COLUMNS``) to FILE,
or to standard output. Every text cell is made safe against spreadsheet formulas
(``app.features.lecture.store.csv_safe``). Exit codes: 0 written, 1 the file or lecture is missing,
2 bad arguments.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from app.features.lecture.store import PollStore, PollStoreError, default_db_path

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``export-polls``."""
    parser = argparse.ArgumentParser(
        prog="robot-dynamics-lab export-polls",
        description="Write the answers of lecture polls as CSV, one row per answer.",
    )
    parser.add_argument(
        "--db",
        metavar="PATH|URL",
        default=None,
        help=f"the lecture poll file (default: {default_db_path()}), or the PostgreSQL "
        "database of a server started with --db postgresql://...",
    )
    parser.add_argument(
        "--lecture",
        metavar="NAME",
        action="append",
        default=None,
        help="only this lecture (may be given more than once; default: every lecture)",
    )
    parser.add_argument(
        "-o", "--output", metavar="FILE", default=None, help="write here instead of stdout"
    )
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command; returns the exit code."""
    args = build_parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    in_database = bool(args.db) and str(args.db).startswith(("postgresql://", "postgres://"))
    path: Path | str = Path(args.db) if args.db and not in_database else default_db_path()
    if not in_database and not Path(path).is_file():
        print(f"error: no poll file at {path}", file=sys.stderr)
        return 1
    try:
        if in_database:
            from app.cluster.pgstore import PostgresPollStore

            store: PollStore = PostgresPollStore(args.db)
            path = store.path
        else:
            store = PollStore(path)
    except PollStoreError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    try:
        if args.lecture:
            known = set(store.lecture_names())
            missing = [name for name in args.lecture if name not in known]
            if missing:
                shown = ", ".join(sorted(known)) or "none"
                print(
                    f"error: no lecture called {missing[0]!r} in {path} (lectures: {shown})",
                    file=sys.stderr,
                )
                return 1
        if args.output:
            with open(args.output, "w", encoding="utf-8", newline="") as out:
                n = store.export_csv(out, args.lecture)
            print(f"wrote {n} answers to {args.output}", file=sys.stderr)
        else:
            try:
                store.export_csv(sys.stdout, args.lecture)
                sys.stdout.flush()
            except BrokenPipeError:  # piped into head, say: the reader has enough
                with contextlib.suppress(OSError):
                    sys.stdout = open(os.devnull, "w")
    finally:
        store.close()
    return 0
