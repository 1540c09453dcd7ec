"""The real app in headless Chromium: colours, numbers, accessibility and projector mode.

- every term wears its Okabe-Ito colour (CONVENTIONS.md) wherever the page draws it:
  the preset buttons, the ledger's swatches and bars, the τ sum line, the Show tab;
- the τ1 sum line never overflows its panel, even at the largest inputs;
- the ledger's bar scale stays put until "Rescale bars" is pressed;
- every control has an accessible name (Playwright's aria snapshot), every
  ``label for`` points at an element that can be labelled, tabs work from the keyboard;
- the live region announces the totals once a drag has settled;
- projector mode ("Large text"), for a student too: panel text at least 18 px, the tab
  rows on one line, scene labels at least 16 px (viser draws a label's em at
  12 px × font_screen_scale; the scale is read from what the server sent).
"""

from __future__ import annotations

import json
import re
from typing import Any

from browser_support import (
    RawViserClient,
    number_input,
    press_slider,
    read_torques,
    slider_entry,
    wait_for_state,
)

from app.views.panels import bar_scale

# Straight from CONVENTIONS.md (not from the code under test).
OKABE_ITO = {
    "inertial": (0x00, 0x72, 0xB2),
    "coupling": (0xCC, 0x79, 0xA7),
    "centripetal": (0xE6, 0x9F, 0x00),
    "coriolis": (0xD5, 0x5E, 0x00),
    "gravity": (0x00, 0x9E, 0x73),
    "total": (0x00, 0x00, 0x00),
}
PRESET_TERM = {
    "H11 θ̈1 · inertia": "inertial",
    "H12 θ̈2 · coupling": "coupling",
    "h θ̇1² · centripetal at joint 2": "centripetal",
    "−h θ̇2² · centripetal at joint 1": "centripetal",
    "−2h θ̇1θ̇2 · Coriolis": "coriolis",
    "G1, G2 · gravity": "gravity",
}


def _rgb(css: str) -> tuple[int, int, int]:
    inner = css[css.index("(") + 1 : css.index(")")]
    r, g, b = (round(float(x)) for x in inner.split(",")[:3])
    return (r, g, b)


def test_every_term_wears_its_colour_wherever_it_is_drawn(app_page: Any) -> None:
    page = app_page
    # The ledger: swatch and bar fill per term row, both joints, and the total rows.
    rows = page.evaluate(
        """() => [...document.querySelectorAll('[data-testid^="tau"][data-value]')].map(el => {
            const row = el.closest('.rdl-row');
            return [el.dataset.testid,
                    getComputedStyle(row.querySelector('.rdl-sw')).backgroundColor,
                    getComputedStyle(row.querySelector('.rdl-fill')).backgroundColor];
        })"""
    )
    assert len(rows) == 12
    for testid, swatch, fill in rows:
        term = testid.split("-", 1)[1]
        assert _rgb(swatch) == OKABE_ITO[term], testid
        assert _rgb(fill) == OKABE_ITO[term], testid
    # The τ sum lines: each number underlined in its term's colour.
    chips = page.evaluate(
        """() => [...document.querySelectorAll('[data-testid^="sum-tau"] .rdl-t')]
              .map(el => getComputedStyle(el).borderBottomColor)"""
    )
    expected = [
        OKABE_ITO[t] for t in ("inertial", "coupling", "centripetal", "coriolis", "gravity")
    ]
    expected += [OKABE_ITO[t] for t in ("inertial", "coupling", "centripetal", "gravity")]
    assert [_rgb(c) for c in chips] == expected
    # The preset buttons: the exact colour of their term.
    page.get_by_role("tab", name="Free body").click()
    for text, term in PRESET_TERM.items():
        button = page.get_by_role("button", name=text)
        button.wait_for()
        colour = button.evaluate("el => getComputedStyle(el).backgroundColor")
        assert _rgb(colour) == OKABE_ITO[term], text
    # The Show tab's legend.
    page.get_by_role("tab", name="Show").click()
    legend = page.evaluate(
        """() => [...document.querySelectorAll('span[style*="border-radius:2px"]')]
              .filter(el => el.offsetParent !== null && el.nextSibling)
              .map(el => [el.parentElement.textContent.trim(),
                          getComputedStyle(el).backgroundColor])"""
    )
    by_name = {name.lower(): _rgb(c) for name, c in legend}
    for term in ("inertial", "coupling", "centripetal", "coriolis", "gravity"):
        assert by_name[term] == OKABE_ITO[term], term


_CONTROL = r"- (slider|textbox|checkbox|combobox|button|spinbutton|switch|tab|radio)\b"


def _set_slider(page: Any, label: str, value: float) -> None:
    entry = slider_entry(page, label)
    entry.fill(str(value))
    entry.press("Enter")


def test_sum_line_wraps_instead_of_overflowing_at_extreme_states(app_page: Any) -> None:
    page = app_page
    page.get_by_role("tab", name="Arm").click()
    for name, value in (("m1", 50), ("m2", 50), ("l1", 2), ("l2", 2), ("lc2", 2), ("I1", 10)):
        number_input(page, name).fill(str(value))
        wait_for_state(page, lambda s, n=name, v=value: s["params"][n] == float(v))
    for label, value, field, index in (
        ("θ̇1", -10, "qd", 0),
        ("θ̇2", 10, "qd", 1),
        ("θ̈1", -20, "qdd", 0),
        ("θ̈2", 20, "qdd", 1),
    ):  # one at a time: viser's page sends only the newest GUI update of each 50 ms
        _set_slider(page, label, value)
        wait_for_state(page, lambda s, f=field, i=index, v=value: s[f][i] == float(v))
    page.wait_for_timeout(300)
    torques = read_torques(page)
    assert abs(torques["tau1-total"]) > 5e3  # really extreme: four- and five-digit terms
    sizes = page.evaluate(
        """() => [...document.querySelectorAll('[data-testid^="sum-tau"], .rdl-row')].map(el => {
            const panel = el.closest('.rdl');
            return [el.dataset.testid || el.className, el.scrollWidth, el.clientWidth,
                    el.getBoundingClientRect().right, panel.getBoundingClientRect().right];
        })"""
    )
    for name, scroll_w, client_w, right, panel_right in sizes:
        assert scroll_w <= client_w, f"{name} overflows: {scroll_w} > {client_w}"
        assert right <= panel_right + 0.5, f"{name} sticks out of its panel"
    total = page.get_by_test_id("sum-tau1").inner_text()
    assert total.rstrip().endswith(page.get_by_test_id("tau1-total").inner_text().lstrip("+"))


def test_bar_scale_stays_until_rescale_is_pressed(app_page: Any) -> None:
    page = app_page
    first = float(page.get_by_test_id("bar-scale").get_attribute("data-value"))
    assert "kept until you press" in page.get_by_test_id("bar-scale").inner_text()
    _set_slider(page, "θ̇1", 10)
    _set_slider(page, "θ̈2", 20)
    wait_for_state(page, lambda s: s["qd"][0] == 10.0 and s["qdd"][1] == 20.0)
    page.wait_for_timeout(300)
    assert float(page.get_by_test_id("bar-scale").get_attribute("data-value")) == first
    page.get_by_test_id("bar-beyond").wait_for()  # the page says the bars ran out
    page.get_by_role("button", name="Rescale bars").click()
    values = list(read_torques(page).values())
    page.wait_for_function(
        "(old) => +document.querySelector('[data-testid=bar-scale]').dataset.value !== old",
        arg=first,
    )
    assert float(page.get_by_test_id("bar-scale").get_attribute("data-value")) == bar_scale(values)
    assert page.get_by_test_id("bar-beyond").count() == 0


def test_every_control_has_an_accessible_name(app_page: Any) -> None:
    page = app_page
    page.wait_for_timeout(300)
    seen: list[str] = []
    for tab in ("Arm", "Show", "Simulate", "Lessons"):
        page.get_by_role("tab", name=tab).click()
        page.get_by_role("tab", name="Free body").click()
        page.wait_for_timeout(200)
        snapshot = page.locator("body").aria_snapshot()
        seen.append(snapshot)
        unnamed = [
            line.strip()
            for line in snapshot.splitlines()
            if re.match(_CONTROL, line.strip()) and not re.match(r'- [a-z]+ "', line.strip())
        ]
        assert not unnamed, f"unnamed controls with the {tab} tab open: {unnamed}"
    snapshot = "\n".join(seen)
    assert 'slider "θ1 (deg)"' in snapshot
    assert 'textbox "θ1 (deg), typed value"' in snapshot
    assert 'textbox "m1 (kg)"' in snapshot
    assert 'combobox "3D view"' in snapshot
    # Every label's "for" names an element that exists and can be labelled.
    broken = page.evaluate(
        """() => [...document.querySelectorAll('label[for]')].filter(l => {
            const t = document.getElementById(l.htmlFor);
            return !t || !t.matches('input,select,textarea,button,meter,output,progress');
        }).map(l => l.textContent.trim())"""
    )
    assert broken == []


def test_tabs_and_controls_work_from_the_keyboard(app_page: Any) -> None:
    page = app_page
    arm = page.get_by_role("tab", name="Arm")
    arm.focus()
    page.keyboard.press("ArrowRight")
    show = page.get_by_role("tab", name="Show")
    assert show.get_attribute("aria-selected") == "true"
    assert page.evaluate("() => document.activeElement.textContent.trim()") == "Show"
    # From the tab, Tab goes to the first term's checkbox; Space switches it off.
    for _ in range(6):
        page.keyboard.press("Tab")
        if page.evaluate("() => document.activeElement.type") == "checkbox":
            break
    assert page.evaluate("() => document.activeElement.type") == "checkbox"
    page.keyboard.press("Space")
    page.get_by_test_id("tau1-inertial").wait_for(state="hidden")
    # The slider thumbs take the keyboard too (arrow keys).
    state = press_slider(page, "θ1", "ArrowRight", 2)
    assert state["q"][0] > 0.52


def test_live_region_announces_totals_once_a_drag_settles(app_page: Any) -> None:
    page = app_page
    live = page.get_by_test_id("torque-live")
    assert live.get_attribute("aria-live") == "polite"
    page.wait_for_function(
        "() => document.querySelector('[data-testid=torque-live]').textContent.includes('τ1')"
    )
    page.evaluate(
        """() => { window.__rdlChanges = 0;
            new MutationObserver(() => window.__rdlChanges++).observe(
              document.querySelector('[data-testid=torque-live]'),
              {childList: true, characterData: true, subtree: true}); }"""
    )
    thumb = page.locator('[role="slider"][aria-label="θ2 (deg)"]')
    thumb.focus()
    for _ in range(8):  # one quick drag: eight steps, as fast as keys repeat
        page.keyboard.press("ArrowRight")
        page.wait_for_timeout(60)
    thumb_state = wait_for_state(page, lambda s: s["q"][1] > 0.9)
    changes_during = page.evaluate("() => window.__rdlChanges")
    page.wait_for_timeout(1500)
    changes_after = page.evaluate("() => window.__rdlChanges")
    # Eight updates, announced once when they stop (twice at most when a loaded
    # machine delivers them with a pause longer than the settle time in between).
    assert 1 <= changes_after <= 2, (changes_during, changes_after)
    total = read_torques(page)["tau1-total"]
    shown = f"{abs(total):.3f}"
    assert shown in live.inner_text()
    assert thumb_state["q"][1] > 0.9


def _font_px(page: Any) -> list[tuple[str, float]]:
    """Every visible text in the panels (not sub/superscripts or math) and its font size."""
    return page.evaluate(
        """() => {
          const out = [];
          const walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
          while (walker.nextNode()) {
            const node = walker.currentNode, el = node.parentElement;
            if (!node.textContent.trim() || !el || !el.closest('.mantine-Paper-root')) continue;
            if (el.closest('math,sub,sup,svg,[data-testid=torque-live]')) continue;
            const r = el.getBoundingClientRect();
            if (r.width === 0 || r.height === 0 || el.closest('[hidden]')) continue;
            const px = parseFloat(getComputedStyle(el).fontSize);
            out.push([node.textContent.trim().slice(0, 30), px]);
          }
          return out;
        }"""
    )


def test_projector_mode_for_a_student_makes_text_large(new_app_page: Any) -> None:
    page = new_app_page()
    page.set_viewport_size({"width": 1920, "height": 1080})
    page.get_by_label("Large text (projector mode)").check()
    page.wait_for_function("() => !!document.querySelector('style[data-rdl=projector]')")
    page.wait_for_timeout(500)
    for tab in ("Torques", "Matrices", "Free body"):
        page.get_by_role("tab", name=tab).click()
        page.wait_for_timeout(200)
        small = [(t, px) for t, px in _font_px(page) if px < 18.0]
        assert not small, f"text under 18 px with {tab} open: {small[:8]}"
    # Each tab row stays on one line.
    tops = page.evaluate(
        """() => [...document.querySelectorAll('[role=tablist]')].map(list =>
            [...list.querySelectorAll('[role=tab]')]
              .map(t => Math.round(t.getBoundingClientRect().top)))"""
    )
    assert tops and all(len(set(row)) == 1 for row in tops), tops


def test_projector_mode_on_a_small_screen_keeps_tabs_on_one_line_and_formulas_whole(
    new_app_page: Any,
) -> None:
    page = new_app_page()
    page.set_viewport_size({"width": 1024, "height": 768})
    page.get_by_label("Large text (projector mode)").check()
    page.wait_for_function("() => !!document.querySelector('style[data-rdl=projector]')")
    page.wait_for_timeout(1500)  # the panels take their widths for the window
    tops = page.evaluate(
        """() => [...document.querySelectorAll('[role=tablist]')].map(list =>
            [...list.querySelectorAll('[role=tab]')]
              .map(t => Math.round(t.getBoundingClientRect().top)))"""
    )
    assert tops and all(len(set(row)) == 1 for row in tops), tops
    _assert_symbolic_lines_fit(page)


_SYMBOLIC_LINES = """() => [...document.querySelectorAll('.rdl-formula')]
    .filter(el => el.clientWidth > 0).map(el => {
        const panel = el.closest('.rdl').getBoundingClientRect();
        const terms = [...el.querySelectorAll('math')].map(m => m.getBoundingClientRect());
        return {scroll: el.scrollWidth, client: el.clientWidth, terms: terms.length,
                right: Math.max(...terms.map(r => r.right)), panel: panel.right,
                text: el.textContent};
    })"""


def _assert_symbolic_lines_fit(page: Any) -> None:
    """Both τ_i formulas (eqs. 11-12) are whole: no scrolling, every term inside its panel."""
    lines = page.evaluate(_SYMBOLIC_LINES)
    assert len(lines) == 2, lines
    for line in lines:
        assert line["scroll"] <= line["client"], line
        assert line["right"] <= line["panel"] + 0.5, line
    assert [line["terms"] for line in lines] == [5, 4], lines  # one <math> per term
    assert lines[0]["text"].replace(" ", "").endswith("G1"), lines


def test_symbolic_torque_lines_fit_a_small_screen(new_app_page: Any) -> None:
    page = new_app_page()
    page.set_viewport_size({"width": 1024, "height": 768})
    page.wait_for_timeout(1500)  # the panels take their widths for the window
    _assert_symbolic_lines_fit(page)
    tops = page.evaluate(
        """() => [...document.querySelector('.rdl-formula').querySelectorAll('math')]
            .map(m => Math.round(m.getBoundingClientRect().top))"""
    )
    assert len(set(tops)) >= 2, tops  # τ1's five terms do not fit one line here: it wraps


def test_projector_mode_draws_scene_labels_at_least_16_px(app_server: Any) -> None:
    client = RawViserClient(app_server.url)
    try:
        uuid = client.uuid_for_label("Large text (projector mode)")
        client.wait_for(lambda: len(_labels(client)) >= 6)
        before = _labels(client)
        client.set_value(uuid, True)
        client.wait_for(lambda: all(12.0 * s >= 16.0 for s in _labels(client).values()), 15.0)
        after = _labels(client)
        assert set(after) >= set(before)
        assert min(after.values()) * 12.0 >= 16.0, after
    finally:
        client.close()


def _labels(client: RawViserClient) -> dict[str, float]:
    """font_screen_scale of every label node the server sent (latest value)."""
    out: dict[str, float] = {}
    with client._lock:
        for message in client.messages:
            kind = message.get("type")
            if kind == "LabelMessage":
                out[message["name"]] = float(message["props"]["font_screen_scale"])
            elif kind == "SceneNodeUpdateMessage" and message.get("name") in out:
                updates = message.get("updates", {})
                if "font_screen_scale" in updates:
                    out[message["name"]] = float(updates["font_screen_scale"])
    return out


def test_computed_torque_mode_says_it_sets_the_rates(app_page: Any) -> None:
    page = app_page
    page.get_by_role("tab", name="Simulate").click()
    page.get_by_role("combobox", name="Mode").click()
    page.get_by_role("option", name="Computed torque: track q_r(t)").click()
    note = page.get_by_test_id("sim-start-note")
    note.wait_for()
    qd = json.loads(note.get_attribute("data-qd"))
    assert "θ̇1" in note.inner_text() and "θ̇2" in note.inner_text()
    state = wait_for_state(
        page, lambda s: all(abs(a - b) < 1e-9 for a, b in zip(s["qd"], qd, strict=True))
    )
    assert len(state["qd"]) == 2  # the rates the note names are the page's rates
