"""What a worker reads of the other workers' counts (app.cluster.lecture._census_entry):
only four numbers of a sane size; anything else is left out of the class's count."""

from __future__ import annotations

import json

import pytest

from app.cluster.lecture import _census_entry


def test_a_well_formed_entry_is_read() -> None:
    assert _census_entry(json.dumps([12, 7, 1, 1766624400.25]).encode()) == (
        12,
        7,
        1,
        1766624400.25,
    )


@pytest.mark.parametrize(
    "raw",
    [
        b"not json",
        b"[1, 2, 3]",
        json.dumps([1, 2, 3, 4, 5]).encode(),
        json.dumps([-1, 0, 0, 1.0]).encode(),
        json.dumps([10**7, 0, 0, 1.0]).encode(),
        json.dumps([1.5, 0, 0, 1.0]).encode(),
        json.dumps([True, 0, 0, 1.0]).encode(),
        json.dumps([1, 0, 0, "now"]).encode(),
        json.dumps({"students": 1}).encode(),
        b"[" * 150 + b"]" * 150,
        b"1" * 500,
        None,
    ],
)
def test_anything_else_is_left_out(raw: object) -> None:
    assert _census_entry(raw) is None
