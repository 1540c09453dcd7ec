"""The real app in headless Chromium: one style for every number a student reads.

Issue "Readable on a projector": one unit style (N·m, never "N m"), one minus sign
(U+2212, never the ASCII hyphen before a digit), and never a negative zero such as
"−0.000". The arm is put at rest so that several terms are exactly zero (and the
centripetal term −h θ̇2² is a negative zero in floating point), then every panel the
app draws is read as the student sees it: the ledger, the sum lines, the matrices,
the free-body tab and the simulation's readouts.
"""

from __future__ import annotations

import re
from typing import Any

from browser_support import read_torques, slider_entry, wait_for_state

# A minus sign that is not U+2212: an ASCII hyphen or an en dash right before a number.
_WRONG_MINUS = re.compile(r"(?:^|[\s(=,:+·×/\[])[-\u2013]\d")
# A zero with a sign in front: −0, −0.0, −0.000, and the same with a hyphen.
_NEGATIVE_ZERO = re.compile(r"[−\-\u2013]0(?:\.0+)?(?![\d.])")
_SPACED_UNIT = re.compile(r"\bN m\b")

# The text of each side panel's open tab (viser draws the tab's content as the tab row's
# sibling, with no role of its own), as the student reads it.
_PANEL_TEXT = """() => [...document.querySelectorAll('[role="tablist"]')].flatMap(row =>
    [...row.parentElement.children]
        .filter(el => el !== row && el.offsetParent !== null)
        .map(el => el.innerText))"""


def _set_slider(page: Any, label: str, value: float) -> None:
    entry = slider_entry(page, label)
    entry.fill(str(value))
    entry.press("Enter")


def _panel_text(page: Any) -> str:
    texts = page.evaluate(_PANEL_TEXT)
    assert texts, "no panel text found"
    return "\n".join(texts)


def _check(text: str, where: str) -> None:
    for pattern, what in (
        (_WRONG_MINUS, "an ASCII hyphen used as a minus sign"),
        (_NEGATIVE_ZERO, "a negative zero"),
        (_SPACED_UNIT, '"N m" instead of "N·m"'),
    ):
        found = pattern.search(text)
        if found is not None:
            near = text[max(0, found.start() - 40) : found.end() + 40]
            raise AssertionError(f"{where}: {what}: …{near}…")


def test_every_panel_uses_one_minus_one_unit_style_and_no_negative_zero(app_page: Any) -> None:
    page = app_page
    # One slider at a time, each applied before the next: viser's page sends only the
    # newest GUI update of each 50 ms, so values typed faster than that can be lost.
    rates = (("θ̇1", "qd", 0), ("θ̇2", "qd", 1), ("θ̈1", "qdd", 0), ("θ̈2", "qdd", 1))
    for label, field, index in rates:
        _set_slider(page, label, 0)
        wait_for_state(page, lambda s, f=field, i=index: s[f][i] == 0.0)
    _set_slider(page, "θ2", -60)  # a negative angle must show a true minus sign
    wait_for_state(page, lambda s: s["q"][1] < 0.0)
    page.wait_for_timeout(300)
    torques = read_torques(page)
    # At rest only gravity is left: the zero terms are the ones a sign could spoil.
    assert torques["tau1-centripetal"] == 0.0 and torques["tau2-coriolis"] == 0.0
    assert torques["tau1-gravity"] != 0.0
    ledger = _panel_text(page)
    _check(ledger, "Torques tab")
    assert "N·m" in ledger
    assert "−" in ledger  # θ2 = −60° or a negative torque is written with U+2212
    for tab in ("Matrices", "τ(t) plots"):
        page.get_by_role("tab", name=tab).click()
        page.wait_for_timeout(300)
        _check(_panel_text(page), f"{tab} tab")
    # The free-body view: every link's forces and moments, in the tab and on the arrows.
    page.get_by_role("tab", name="Free body").click()
    page.get_by_label("3D view").click()
    page.get_by_role("option", name="Free-body diagrams").click()
    page.wait_for_function(
        "() => document.querySelector('[data-testid=fbd-scale]') !== null", timeout=30_000
    )
    page.wait_for_timeout(300)
    fbd = _panel_text(page)
    _check(fbd, "Free body tab, free-body view")
    assert "N·m" in fbd and "−" in fbd
