"""Starting a lecture on a running app: poll file, lock, name, key, URLs, the notice.

The poll file is opened and locked by ``prepare_lecture`` *before* the server
listens (``app.cli`` calls it), so a bad file or a second server on the same file
stops the command with a message and nothing is ever served without the lecture's
guards. ``start_lecture`` (the feature, run once the server answers) takes that
prepared file; started any other way it prepares one itself and raises
``LectureStartError``, which the server treats as fatal.

Which lecture: ``--lecture-name NAME`` resumes NAME if the file has it (the notice
says "Resuming lecture NAME (N polls, M answers)"). Without a name the lecture is
called after today's date; if that lecture already holds polls (a rehearsal, or a
server that was stopped), a new lecture "DATE (2)" is started instead and the
notice says how to resume the earlier one. ``--new-lecture`` always starts a new
lecture, numbering the name when it is taken. A lecture without polls holds
nothing to mix up, so a start uses it as a new one.

Importing this module loads the lecture (viser); ``prepare_lecture`` needs only the
store, so ``app.cli`` imports ``app.features.lecture.store`` and this module lazily.
"""

from __future__ import annotations

import ipaddress
import os
import socket
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from app.features.lecture.keys import new_key, presenter_url, shown_host, student_url
from app.features.lecture.store import (
    LectureFileLock,
    LectureSummary,
    PollStore,
    PollStoreError,
    check_poll_file,
    default_db_path,
    default_lecture_name,
)
from app.protocols import LabAPI

if TYPE_CHECKING:
    from app.features.lecture.lecture import Lecture

__all__ = [
    "SWITCH_INTERVAL_S",
    "LectureStartError",
    "PreparedLecture",
    "lan_addresses",
    "prepare_lecture",
    "start_lecture",
]

SWITCH_INTERVAL_S = 0.0005
_MAX_NUMBERED = 1000


class LectureStartError(RuntimeError):
    """The lecture cannot start; the server must not run without it.

    ``fatal`` tells ``app.server`` to stop with a non-zero exit code.
    """

    fatal = True


@dataclass
class PreparedLecture:
    """An opened, checked and locked poll file, and the lecture chosen in it."""

    db_path: Path | str
    """The poll file, or for several workers a description of the shared store."""
    store: PollStore
    lock: LectureFileLock
    name: str
    resumed: LectureSummary | None
    """What the lecture held already when it is resumed; None for a new lecture."""
    earlier: LectureSummary | None
    """An earlier lecture of the default name that was *not* resumed (see the notice)."""

    def notice(self) -> str:
        """The first line of the lecture's start-up notice."""
        if self.resumed is not None:
            r = self.resumed
            head = (
                f"Resuming lecture “{self.name}” ({_count(r.polls, 'poll')}, "
                f"{_count(r.answers, 'answer')}): polls are saved in {self.db_path}\n"
                "  (start with --new-lecture to begin a new lecture instead)"
            )
        else:
            head = f"New lecture “{self.name}”: polls are saved in {self.db_path}"
        if self.earlier is not None:
            e = self.earlier
            head += (
                f"\n  An earlier lecture “{e.name}” ({_count(e.polls, 'poll')}, "
                f"{_count(e.answers, 'answer')}) is in that file; to carry on with it, "
                f'start with --lecture-name "{e.name}"'
            )
        return head


def _count(n: int, word: str) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


_handed_over: list[PreparedLecture] = []


def prepare_lecture(config: Any, *, hand_over: bool = False) -> PreparedLecture:
    """Open and lock the poll file of ``config`` and choose the lecture in it.

    Raises ``LectureStartError`` naming the file and the fix. With ``hand_over``
    the result is kept for ``start_lecture`` of this process (``app.cli``).
    """
    if getattr(config, "db_url", None):
        prepared = _prepare_in_database(config)
        if hand_over:
            _handed_over.append(prepared)
        return prepared
    db_path = Path(getattr(config, "lecture_db", None) or default_db_path()).expanduser()
    lock = LectureFileLock(db_path)
    try:
        check_poll_file(db_path)  # before the lock file is made next to it
        lock.acquire()
    except PollStoreError as exc:
        raise LectureStartError(str(exc)) from None
    try:
        store = PollStore(db_path)
    except PollStoreError as exc:
        lock.release()
        raise LectureStartError(str(exc)) from None
    store.file_lock = lock  # a stopped lecture (store.close) lets the file go
    try:
        prepared = _choose(config, db_path, store, lock)
    except Exception:
        store.close()
        lock.release()
        raise
    if hand_over:
        _handed_over.append(prepared)
    return prepared


def _prepare_in_database(config: Any) -> PreparedLecture:
    """The polls in the PostgreSQL database of ``--db``: no file, no lock (each change
    is one transaction)."""
    from app.cluster.lecture import NoLock
    from app.cluster.pgstore import PostgresPollStore

    try:
        store = PostgresPollStore(str(config.db_url))
    except PollStoreError as exc:
        raise LectureStartError(str(exc)) from None
    try:
        return _choose(config, _where(config), store, NoLock())  # type: ignore[arg-type]
    except Exception:
        store.close()
        raise


def _where(config: Any) -> Path | str:
    """Where the polls are kept, as the notice names it."""
    url = getattr(config, "db_url", None)
    if url:
        from app.cluster.pgstore import shown_url

        return f"PostgreSQL {shown_url(str(url))}"
    return Path(getattr(config, "lecture_db", None) or default_db_path()).expanduser()


def _choose(
    config: Any, db_path: Path | str, store: PollStore, lock: LectureFileLock
) -> PreparedLecture:
    asked = getattr(config, "lecture_name", None)
    fresh = bool(getattr(config, "lecture_new", False))
    base = (asked or default_lecture_name()).strip()
    existing = store.summary(base)
    if existing is None or existing.polls == 0:  # nothing in it to mix up
        return PreparedLecture(db_path, store, lock, base, None, None)
    if asked is not None and not fresh:
        return PreparedLecture(db_path, store, lock, base, existing, None)
    for n in range(2, _MAX_NUMBERED):
        name = f"{base} ({n})"
        taken = store.summary(name)
        if taken is None or taken.polls == 0:
            break  # free, or left empty by an earlier start: use it
        existing = taken
    else:
        raise LectureStartError(
            f"{db_path}: {_MAX_NUMBERED} lectures are called “{base} (n)”; "
            "choose a name with --lecture-name NAME"
        )
    return PreparedLecture(db_path, store, lock, name, None, None if fresh else existing)


def choose_lecture(config: Any, where: Path | str, store: Any, lock: Any) -> PreparedLecture:
    """Which lecture a start opens in ``store`` (the rules of the module docstring);
    ``where`` names the store in the notice. The supervisor of several workers uses it
    once for all of them (app.cluster.supervisor)."""
    return _choose(config, where, store, lock)


def _take_handed_over(config: Any) -> PreparedLecture | None:
    wanted = _where(config)
    for prepared in list(_handed_over):
        if prepared.db_path == wanted:
            _handed_over.remove(prepared)
            return prepared
    return None


def lan_addresses() -> list[str]:
    """This computer's IPv4 addresses other than loopback (from the host name; no traffic)."""
    try:
        addresses = socket.gethostbyname_ex(socket.gethostname())[2]
    except OSError:
        return []
    return sorted({a for a in addresses if not a.startswith("127.")})


def start_lecture(app: LabAPI) -> Lecture:
    """Create the lecture, install it on ``app`` (``app.features.lecture``) and print the URLs.

    Raises ``LectureStartError`` when the poll file cannot be used.
    """
    from app.features.lecture.lecture import Lecture

    config = app.config
    if getattr(config, "redis_url", None):  # several workers: polls and key in Redis
        from app.cluster.lecture import prepare_shared_lecture

        prepared = prepare_shared_lecture(config, _bus(app))
    else:
        prepared = _take_handed_over(config) or prepare_lecture(config)
    try:
        return _start(app, Lecture, prepared)
    except BaseException:
        prepared.store.close()
        prepared.lock.release()
        raise


def _bus(app: LabAPI) -> Any:
    from app.cluster.bus import Bus

    if getattr(app, "bus", None) is None:
        url = app.config.redis_url
        if not url:
            raise ValueError("redis_url: a shared lecture needs --redis")
        app.bus = Bus(url)
    return app.bus


def _start(app: LabAPI, lecture_cls: type[Lecture], prepared: PreparedLecture) -> Lecture:
    config = app.config
    port = app.port
    wildcard = config.host in ("0.0.0.0", "", "::")
    lan = lan_addresses() if config.host in ("0.0.0.0", "") else []
    here = shown_host(config.host)
    student_host = lan[0] if lan else here
    shared = bool(getattr(config, "redis_url", None))
    key = None
    if shared:
        from app.cluster.lecture import presenter_key_from_env

        key = presenter_key_from_env()
    key = key or new_key()
    name = prepared.name
    lecture = lecture_cls(
        app,
        key=key,
        store=prepared.store,
        name=name,
        student_url=student_url(student_host, port),
        presenter_url=presenter_url(here, port, key),
        local_only=not wildcard and _is_loopback(config.host),
        announce=(lambda text: print(text, file=sys.stdout, flush=True))
        if config.verbose
        else None,
    )
    if shared:
        from app.cluster.lecture import ClusterRelay, SharedPresenterKeys

        public_port = _public_port(config, port)
        lecture.keys = SharedPresenterKeys(key, public_port, _bus(app), name)
    lecture.install()
    if shared:
        ClusterRelay(lecture, _bus(app)).install()
    app.lecture = lecture
    app.lecture_prepared = prepared  # the lock lives as long as the app
    prepared.lock.describe(f"serving {student_url(here, port)}")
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
            prepared.notice(),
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
        if getattr(config, "lecture_sign_in", False):
            lines.append("  Sign-in is on: students may give a name or student number.")
        print("\n".join(lines), file=sys.stdout, flush=True)
    return lecture


def _public_port(config: Any, port: int) -> int:
    """The port browsers use: nginx's behind the supervisor, else this server's."""
    address = getattr(config, "public_address", None)
    if address:
        tail = str(address).rsplit(":", 1)[-1]
        if tail.isdigit():
            return int(tail)
    return port


def _is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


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
