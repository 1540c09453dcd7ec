"""The HTML panels, rendered without a server and read back with an HTML parser."""

from __future__ import annotations

import json
import math
from html.parser import HTMLParser

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.physics import ArmParams, torque_terms
from app.state import TERMS, ArmState, ViewOptions, recompute
from app.views.controls import error_html
from app.views.mathml import fmt, fmt_many
from app.views.panels import (
    MATRIX_DEFINITIONS,
    bar_scale,
    render_matrices,
    render_state,
    render_torques,
)


class _Collect(HTMLParser):
    """Every start tag with its (unescaped) attributes, and all text."""

    def __init__(self) -> None:
        super().__init__()
        self.tags: list[tuple[str, dict[str, str | None]]] = []
        self.text: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append((tag, dict(attrs)))

    def handle_data(self, data: str) -> None:
        self.text.append(data)


def _parse(html_text: str) -> _Collect:
    parser = _Collect()
    parser.feed(html_text)
    parser.close()
    return parser


def _by_testid(html_text: str) -> dict[str, list[dict[str, str | None]]]:
    out: dict[str, list[dict[str, str | None]]] = {}
    for _tag, attrs in _parse(html_text).tags:
        testid = attrs.get("data-testid")
        if testid:
            out.setdefault(testid, []).append(attrs)
    return out


STATE = ArmState(
    q=(0.4, -1.1),
    qd=(1.3, -0.7),
    qdd=(-2.0, 0.6),
    params=ArmParams(m1=1.2, m2=2.3, l1=0.9, l2=0.4, lc1=0.5, lc2=0.25, I1=0.2, I2=0.03, g=3.7),
)


def test_torque_panel_has_one_hook_per_term_with_full_precision_values() -> None:
    hooks = _by_testid(render_torques(STATE, recompute(STATE)))
    assert {"sum-tau1", "sum-tau2", "bar-scale"} <= set(hooks)
    found = {k: v for k, v in hooks.items() if k.startswith("tau")}
    core = torque_terms(STATE.params, STATE.q, STATE.qd, STATE.qdd)
    expected_ids = {f"tau{i}-{t}" for i in (1, 2) for t in (*TERMS, "total")}
    assert set(found) == expected_ids
    for testid, elements in found.items():
        assert len(elements) == 1, testid
        joint, term = int(testid[3]), testid.split("-", 1)[1]
        want = float(getattr(core, term)[joint - 1])
        assert elements[0]["data-value"] == repr(want)


def test_hidden_terms_keep_their_hooks_but_are_not_displayed() -> None:
    state = STATE.replace(view=ViewOptions().with_term("centripetal", False))
    text = render_torques(state, recompute(state))
    parsed = _parse(text)
    hidden_bodies = [
        a
        for t, a in parsed.tags
        if t == "div"
        and "rdl-term" in (a.get("class") or "")
        and "display:none" in (a.get("style") or "")
    ]
    assert len(hidden_bodies) == 2  # one centripetal row per joint
    assert all("#E69F00" in (a["style"] or "") for a in hidden_bodies)
    assert "Hidden: centripetal (still counted in τ)." in "".join(parsed.text)
    tau_hooks = {k for k in _by_testid(text) if k.startswith("tau")}
    assert tau_hooks == {f"tau{i}-{t}" for i in (1, 2) for t in (*TERMS, "total")}


def test_term_colours_follow_the_conventions() -> None:
    text = render_torques(STATE, recompute(STATE))
    for colour in ("#0072B2", "#CC79A7", "#E69F00", "#D55E00", "#009E73", "#000000"):
        assert f"--c:{colour}" in text


def test_state_element_round_trips_through_html_escaping() -> None:
    nasty = '"><img src=x onerror=alert(1)>'
    state = STATE.replace(view=ViewOptions(mode=nasty))
    text = render_state(state)
    assert "<img" not in text
    (attrs,) = _by_testid(text)["state"]
    assert json.loads(attrs["data-q"] or "") == list(STATE.q)
    assert json.loads(attrs["data-qd"] or "") == list(STATE.qd)
    assert json.loads(attrs["data-qdd"] or "") == list(STATE.qdd)
    assert json.loads(attrs["data-params"] or "") == STATE.params.as_dict()
    assert json.loads(attrs["data-mode"] or "") == nasty


def test_error_messages_are_escaped() -> None:
    text = error_html("m1 must be a number (got '<script>alert(1)</script>')")
    assert "<script>" not in text
    assert "&lt;script&gt;" in text
    assert 'role="alert"' in text


def test_matrix_panel_shows_h_c_g_and_tau_as_numbers() -> None:
    derived = recompute(STATE)
    text = render_matrices(STATE, derived)
    words = "".join(_parse(text).text)
    t = derived.terms
    for value in (t.H[0, 0], t.H[0, 1], t.H[1, 1], t.C[0], t.C[1], t.G[0], t.G[1]):
        assert fmt(float(value), 3).lstrip("−") in words
    for value in t.total:
        assert fmt(float(value), 3).lstrip("−") in words
    assert "Christoffel" in "".join(_parse(MATRIX_DEFINITIONS).text)
    assert "−63.0°" in words  # θ2 = −1.1 rad, with a true minus sign


@pytest.mark.parametrize(
    ("value", "digits", "sign", "text"),
    [
        (-0.0001, 3, False, "0.000"),
        (-1.5, 2, False, "−1.50"),
        (2.0, 3, True, "+2.000"),
        (0.0, 3, True, "\u20070.000"),
        (math.nan, 3, False, "—"),
    ],
)
def test_number_format(value: float, digits: int, sign: bool, text: str) -> None:
    assert fmt(value, digits, sign=sign) == text


@settings(max_examples=300, deadline=None)
@given(
    values=st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=40),
    digits=st.integers(0, 9),
    sign=st.booleans(),
)
def test_many_numbers_format_as_each_one_alone(
    values: list[float], digits: int, sign: bool
) -> None:
    # the ledger and the matrices format their numbers in one call: the same text
    assert fmt_many(values, digits, sign=sign) == [fmt(v, digits, sign=sign) for v in values]
    assert fmt_many([-0.0, -1e-9, 5e-4, -5e-4, 7], 3, sign=True) == [
        "\u20070.000", "\u20070.000", "+0.001", "−0.001", "+7.000"
    ]  # fmt: skip


def test_bar_scale_is_a_round_number_covering_every_value() -> None:
    assert bar_scale([0.3, -0.7]) == 1.0
    assert bar_scale([19.3, 1.2]) == 20.0
    assert bar_scale([-130.0]) == 200.0
    assert bar_scale([0.0, 0.0]) == 1.0
    assert bar_scale([4.9]) == 5.0
