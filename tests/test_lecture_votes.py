"""Votes: new browser ids are rate-limited per address, sign-in names are checked, and
the CSV export cannot be turned into spreadsheet formulas.

The rate limit is tested with raw websocket clients, each with a fresh local storage
(so each brings a new id), against an in-process lecture server on 127.0.0.1.
"""

from __future__ import annotations

import contextlib
import csv
import io
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from test_lecture_support import LectureClient, lecture_app, wait_until

from app.config import DEFAULT_NEW_IDS_PER_MINUTE
from app.features.lecture.identity import (
    SIGN_IN_MAX_LENGTH,
    IdentityRefused,
    NewIdGate,
    check_sign_in,
    client_address,
)
from app.features.lecture.store import CSV_COLUMNS, PollOption, PollStore, csv_safe
from app.server import LabApp

# --------------------------------------------------------------------------- the gate


class Clock:
    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


def test_the_gate_lets_a_burst_in_then_one_id_every_three_seconds() -> None:
    clock = Clock()
    gate = NewIdGate(20, lambda _sid: False, clock=clock)
    assert gate.burst == 5
    for i in range(5):
        gate.admit(f"id-{i}", "10.0.0.7")
    with pytest.raises(IdentityRefused, match=r"Try again in 3 s"):
        gate.admit("id-5", "10.0.0.7")
    gate.admit("id-0", "10.0.0.7")  # an admitted id is never held back
    clock.now += 2.9
    with pytest.raises(IdentityRefused):
        gate.admit("id-5", "10.0.0.7")
    clock.now += 0.2  # 3.1 s after the burst: one more
    gate.admit("id-5", "10.0.0.7")
    with pytest.raises(IdentityRefused):
        gate.admit("id-6", "10.0.0.7")
    gate.admit("id-6", "10.0.0.8")  # another address has its own allowance
    clock.now += 3600  # refilled to the burst, not beyond
    for i in range(7, 12):
        gate.admit(f"id-{i}", "10.0.0.7")
    with pytest.raises(IdentityRefused):
        gate.admit("id-12", "10.0.0.7")
    assert gate.refused == 4


def test_known_ids_pass_and_zero_means_no_limit() -> None:
    known = {"returning-student"}
    gate = NewIdGate(4, lambda sid: sid in known, clock=Clock())
    gate.admit("a-new-one", "10.0.0.9")  # burst 1
    with pytest.raises(IdentityRefused):
        gate.admit("another-new-one", "10.0.0.9")
    gate.admit("returning-student", "10.0.0.9")  # answered before: not new
    open_gate = NewIdGate(0, lambda _sid: False, clock=Clock())
    for i in range(1000):
        open_gate.admit(f"id-{i}", "10.0.0.9")
    with pytest.raises(ValueError):
        NewIdGate(-1, lambda _sid: False)


def test_addresses_are_grouped_as_one_machine_would_hold_them() -> None:
    from app.features.lecture.identity import _address_key

    assert _address_key("2001:db8:1:2::5") == _address_key("2001:db8:1:2:ffff::9")
    assert _address_key("2001:db8:1:2::5") != _address_key("2001:db8:1:3::5")
    assert _address_key("::ffff:10.1.2.3") == "10.1.2.3"
    assert _address_key("10.1.2.3") != _address_key("10.1.2.4")


# --------------------------------------------------------------------------- raw clients


@pytest.fixture(scope="module")
def app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LabApp]:
    db = tmp_path_factory.mktemp("votes") / "polls.sqlite3"
    with lecture_app(db, features=("app.features.lecture:install",), name="votes") as running:
        yield running


def _notices(client: LectureClient) -> list[str]:
    with client._lock:
        return [
            str(m["props"]["title"]) + ": " + str(m["props"]["body"])
            for m in client.messages
            if m.get("type") == "NotificationShowMessage"
        ]


@contextlib.contextmanager
def _forwarded_for(header: str) -> Iterator[None]:
    """Raw clients made inside send ``X-Forwarded-For: header``, as a proxy would."""
    import websockets.sync.client as ws_client

    original = ws_client.connect

    def connect(*args: Any, **kwargs: Any) -> Any:
        extra = dict(kwargs.pop("additional_headers", None) or {})
        extra["X-Forwarded-For"] = header
        return original(*args, additional_headers=extra, **kwargs)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(ws_client, "connect", connect)
        yield


def test_thirty_fresh_ids_from_one_address_do_not_cast_thirty_votes(app: LabApp) -> None:
    assert DEFAULT_NEW_IDS_PER_MINUTE == 20 and app.config.lecture_new_ids_per_minute == 20
    lecture = app.lecture  # type: ignore[attr-defined]
    # One honest student answers first (their id is then part of the lecture).
    honest_storage: dict[str, str] = {}
    honest = LectureClient(app.port, storage=honest_storage)
    honest.html_with("lecture-status", timeout=120)
    (client_id,) = list(lecture.students)
    assert client_address(app.server, client_id) == "127.0.0.1"  # the websocket's peer
    poll = lecture.polls.ask(
        source="typed",
        question_text="Which term holds an arm at rest?",
        question_html="Which term holds an arm at rest?",
        options=(PollOption("gravity", "gravity"), PollOption("Coriolis", "Coriolis")),
        correct_index=0,
    )
    honest.set_value(honest.uuid_of("Answer"), "A")
    wait_until(lambda: lecture.store.counts(poll.poll_id, 2) == [1, 0], 30, "honest vote")
    honest.close()

    started = time.monotonic()
    clients = [LectureClient(app.port, storage={}) for _ in range(30)]
    try:
        for client in clients:
            client.html_with("poll-card", timeout=120)
        buttons = [client.uuid_of("Answer") for client in clients]
        vote_start = time.monotonic()
        for client, uuid in zip(clients, buttons, strict=True):
            client.set_value(uuid, "B")
        voting = time.monotonic() - vote_start
        time.sleep(2.0)  # let every vote that would count reach the store
        elapsed = time.monotonic() - started
        counted = lecture.store.counts(poll.poll_id, 2)[1]
        allowed = 5 + int(elapsed / 3.0) + 1  # the burst, plus one id per 3 s since
        assert voting < 3.0, f"sending took {voting:.1f} s"
        assert 1 <= counted <= allowed, (counted, allowed, elapsed)
        assert counted < 30
        refused = [c for c in clients if any("not counted" in n for n in _notices(c))]
        assert len(refused) >= 30 - counted - 1  # the others were told
        text = _notices(refused[0])[0]
        assert text.startswith("Your vote was not counted: Too many new browsers")

        # The honest student comes back (a reload) and changes their answer: not new.
        again = LectureClient(app.port, storage=honest_storage)
        try:
            again.html_with("poll-card", timeout=60)
            again.set_value(again.uuid_of("Answer"), "B")
            wait_until(
                lambda: lecture.store.answer_of(poll.poll_id, honest_storage["rdl-student"]) == 1,
                30,
                "the returning student's vote",
            )
            assert not _notices(again)
        finally:
            again.close()

        # Through a reverse proxy on this computer, a student counts as the address
        # the proxy saw (the last X-Forwarded-For entry), with an allowance of its own.
        with _forwarded_for("203.0.113.50, 198.51.100.7"):
            proxied = LectureClient(app.port, storage={})
        try:
            proxied.html_with("poll-card", timeout=60)
            proxied_id = max(lecture.students)  # the newest client
            assert client_address(app.server, proxied_id) == "198.51.100.7"
            before = lecture.store.counts(poll.poll_id, 2)[1]
            proxied.set_value(proxied.uuid_of("Answer"), "B")
            wait_until(
                lambda: lecture.store.counts(poll.poll_id, 2)[1] == before + 1,
                30,
                "the proxied student's vote",
            )
            assert not _notices(proxied)
        finally:
            proxied.close()
    finally:
        for client in clients:
            client.close()


# --------------------------------------------------------------------------- sign-in


@pytest.mark.parametrize(
    ("text", "name"),
    [
        ("Ann O'Brien", "Ann O'Brien"),
        ("  José   Núñez ", "José Núñez"),
        ("s1234567", "s1234567"),
        ("Zoë-Maë d’Arc", "Zoë-Maë d’Arc"),
        ("李小龍", "李小龍"),
        ("x" * SIGN_IN_MAX_LENGTH, "x" * SIGN_IN_MAX_LENGTH),
    ],
)
def test_sign_in_accepts_names_and_student_numbers(text: str, name: str) -> None:
    assert check_sign_in(text) == (name, None)


@pytest.mark.parametrize(
    ("text", "why"),
    [
        ("", "Type your name"),
        ("   ", "Type your name"),
        (None, "Type your name"),
        (12345, "Type your name"),
        ('=HYPERLINK("http://evil.example")', "starting with a letter or a digit"),
        ("+1+1", "starting with a letter or a digit"),
        ("-2", "starting with a letter or a digit"),
        ("@SUM(A1)", "starting with a letter or a digit"),
        ("<b>Ann</b>", "letters, digits, spaces"),
        ("Ann\x00", "letters, digits, spaces"),
        ("Ann\tBob", "Ann Bob"),  # a tab is whitespace: collapsed, accepted
        ("_ann", "starting with a letter or a digit"),
        ("x" * (SIGN_IN_MAX_LENGTH + 1), f"at most {SIGN_IN_MAX_LENGTH} characters"),
        ("x" * 100_000, f"at most {SIGN_IN_MAX_LENGTH} characters"),
    ],
)
def test_sign_in_refuses_what_is_not_a_name(text: object, why: str) -> None:
    name, reason = check_sign_in(text)
    if why == "Ann Bob":
        assert (name, reason) == ("Ann Bob", None)
        return
    assert name is None and reason is not None and why in reason


# --------------------------------------------------------------------------- CSV


@pytest.mark.parametrize("lead", ["=", "+", "-", "@", "\t", "\r", "\n", "＝", "  ="])
def test_a_cell_that_a_spreadsheet_would_run_gets_an_apostrophe(lead: str) -> None:
    cell = lead + 'HYPERLINK("http://evil.example","x")'
    assert csv_safe(cell) == "'" + cell


@pytest.mark.parametrize("text", ["gravity", "2 m", "", "a=b", "O'Brien", "1e-3", " x"])
def test_ordinary_cells_are_left_alone(text: str) -> None:
    assert csv_safe(text) == text


def test_the_export_carries_the_sign_in_and_no_formula(tmp_path: Path) -> None:
    store = PollStore(tmp_path / "p.sqlite3")
    lecture = store.lecture("=cmd|' /C calc'!A0")
    poll = store.create_poll(
        lecture,
        source="@typed",
        question_text="-1+1 or +2?",
        question_html="q",
        options=(PollOption("=1+1", "x"), PollOption("\t2", "y")),
        correct_index=0,
    )
    store.answer(poll.poll_id, "student-ann-0001", 0)
    store.answer(poll.poll_id, "student-bob-0002", 1)
    store.sign_in(lecture, "student-ann-0001", "Ann O'Brien")
    rows = list(csv.DictReader(io.StringIO(store.export_csv_text())))
    assert list(rows[0]) == list(CSV_COLUMNS) and "signed_in_as" in CSV_COLUMNS
    by_student = {r["student"]: r for r in rows}
    assert by_student["student-ann-0001"]["signed_in_as"] == "Ann O'Brien"
    assert by_student["student-bob-0002"]["signed_in_as"] == ""
    for row in rows:
        for column, value in row.items():
            assert value[:1] not in ("=", "+", "-", "@", "\t", "\r"), (column, value)
    ann = by_student["student-ann-0001"]
    assert ann["lecture"] == "'=cmd|' /C calc'!A0" and ann["answer_text"] == "'=1+1"
    assert ann["question"] == "'-1+1 or +2?" and ann["source"] == "'@typed"
    assert by_student["student-bob-0002"]["answer_text"] == "'\t2"
    store.close()
