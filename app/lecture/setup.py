"""Starting a lecture on a running app: key, poll file, URLs, the printed notice."""

from __future__ import annotations

import os
import socket
import sys
import threading
import time
from pathlib import Path
from typing import Any

from app.lecture.keys import new_key, presenter_url, shown_host, student_url
from app.lecture.lecture import Lecture
from app.lecture.store import PollStore, default_db_path, default_lecture_name

__all__ = ["SWITCH_INTERVAL_S", "lan_addresses", "start_lecture"]

SWITCH_INTERVAL_S = 0.0005


def lan_addresses() -> list[str]:
    """This computer's IPv4 addresses other than loopback (from the host name; no traffic)."""
    try:
        addresses = socket.gethostbyname_ex(socket.gethostname())[2]
    except OSError:
        return []
    return sorted({a for a in addresses if not a.startswith("127.")})


def start_lecture(app: Any) -> Lecture:
    """Create the lecture, install it on ``app`` (``app.lecture``) and print the URLs."""
    config = app.config
    port = app.port
    wildcard = config.host in ("0.0.0.0", "", "::")
    lan = lan_addresses() if wildcard else []
    here = shown_host(config.host)
    student_host = lan[0] if lan else here
    key = new_key()
    db_path = Path(getattr(config, "lecture_db", None) or default_db_path())
    name = getattr(config, "lecture_name", None) or default_lecture_name()
    store = PollStore(db_path)
    lecture = Lecture(
        app,
        key=key,
        store=store,
        name=name,
        student_url=student_url(student_host, port),
        presenter_url=presenter_url(here, port, key),
        local_only=not wildcard and here.startswith("127."),
        announce=(lambda text: print(text, file=sys.stdout, flush=True))
        if config.verbose
        else None,
    )
    lecture.install()
    app.lecture = lecture
    # The mirror thread and viser's event loop hand the GIL to each other twice per
    # follower update (each redraw wakes the loop). With CPython's default 5 ms
    # switch interval the mirror often waited the full interval for the loop to
    # give it back; 0.5 ms cut the p95 follower latency of bench/lecture_load.py
    # by about a third. A lecture server is all short callbacks, so little is lost.
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    interval = os.environ.get("RDL_LECTURE_STATS")
    if interval:
        _report_stats(lecture, float(interval))
    if config.verbose:
        lines = [
            f"Lecture “{name}”: polls are saved in {db_path}",
            f"  Students open: {lecture.student_url}",
            f"  Presenter opens (keep this link private): {lecture.presenter_url}",
        ]
        if lan:  # the key is printed once: the other address is named, not the link
            lines.append(
                f"  Presenter on another device: the same link with {student_host} "
                f"in place of {here}"
            )
        if lecture.local_only:
            lines.append(
                "  This server listens on this computer only: start it with --host 0.0.0.0 "
                "to let a class in."
            )
        print("\n".join(lines), file=sys.stdout, flush=True)
    return lecture


def _report_stats(lecture: Lecture, interval_s: float) -> None:
    """Print the mirror's counters every ``interval_s`` seconds (``RDL_LECTURE_STATS``)."""

    def loop() -> None:
        last = -1
        while True:
            time.sleep(max(0.5, interval_s))
            if lecture.mirror.applied != last:
                last = lecture.mirror.applied
                print(lecture.mirror.stats(), file=sys.stderr, flush=True)

    threading.Thread(target=loop, name="rdl-lecture-stats", daemon=True).start()
