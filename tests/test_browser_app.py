"""The real app in headless Chromium: what a student sees and does.

The expected torques come from ``app.physics.torque_terms`` evaluated on the state
the page itself reports, so a test fails if the page shows a number that does not
belong to its own state.
"""

from __future__ import annotations

import math
from typing import Any

from browser_support import (
    PARAM_KEYS,
    TERM_KEYS,
    isclose,
    number_input,
    png_pixel_std,
    press_slider,
    read_state,
    read_torques,
    slider_thumb,
    wait_for_state,
)

from app.physics import ArmParams, torque_terms


def _assert_page_matches_physics(page: Any) -> dict[str, Any]:
    state = read_state(page)
    shown = read_torques(page)
    expected = torque_terms(ArmParams(**state["params"]), state["q"], state["qd"], state["qdd"])
    assert set(shown) == {f"tau{i}-{t}" for i in (1, 2) for t in TERM_KEYS}
    for i in (1, 2):
        for term in TERM_KEYS:
            want = float(getattr(expected, term)[i - 1])
            got = shown[f"tau{i}-{term}"]
            assert isclose(got, want), f"tau{i}-{term}: page {got!r}, physics {want!r}"
    return state


def test_moving_sliders_updates_every_term_to_the_physics(app_page: Any) -> None:
    page = app_page
    start = _assert_page_matches_physics(page)

    state = press_slider(page, "θ2", "ArrowRight", 5)  # five 1-degree steps
    assert math.isclose(state["q"][1], start["q"][1] + math.radians(5), rel_tol=1e-12)
    _assert_page_matches_physics(page)

    state = press_slider(page, "θ\u03071", "ArrowRight", 3)  # θ̇1 += 3 × 0.1 rad/s
    assert math.isclose(state["qd"][0], start["qd"][0] + 0.3, rel_tol=1e-9)
    _assert_page_matches_physics(page)

    state = press_slider(page, "θ\u03081", "ArrowLeft", 4)  # θ̈1 -= 4 × 0.1 rad/s²
    assert math.isclose(state["qdd"][0], start["qdd"][0] - 0.4, rel_tol=1e-9, abs_tol=1e-12)
    final = _assert_page_matches_physics(page)

    # Only the three moved entries changed.
    assert final["q"][0] == start["q"][0]
    assert final["qd"][1] == start["qd"][1]
    assert final["qdd"][1] == start["qdd"][1]
    assert final["params"] == start["params"]


def test_invalid_mass_shows_a_message_and_changes_nothing(app_page: Any) -> None:
    page = app_page
    before_state = read_state(page)
    before_values = read_torques(page)

    box = number_input(page, "m1")
    box.fill("-1")
    alert = page.get_by_role("alert").filter(has_text="m1")
    alert.wait_for(timeout=10_000)
    assert "m1 must be > 0" in alert.inner_text()
    page.wait_for_timeout(300)  # give a wrong update every chance to arrive
    assert read_state(page) == before_state
    assert read_torques(page) == before_values

    # Other fields still work while m1 shows its message.
    state = press_slider(page, "θ1", "ArrowRight", 1)
    assert state["params"]["m1"] == before_state["params"]["m1"]
    _assert_page_matches_physics(page)

    # Fixing the value clears the message and applies it.
    box.fill("3")
    wait_for_state(page, lambda s: s["params"]["m1"] == 3.0)
    alert.wait_for(state="detached", timeout=10_000)
    _assert_page_matches_physics(page)


def test_number_boxes_take_exactly_what_is_typed_or_say_why_not(app_page: Any) -> None:
    """Each text either becomes exactly that number (scientific notation too) or gets
    the refusal under its field, naming the field, with the state unchanged."""
    page = app_page
    page.get_by_role("tab", name="Arm").click()
    m2 = number_input(page, "m2")
    lc1 = number_input(page, "lc1")
    alerts = page.get_by_role("alert")

    cases = (("abc", "m2", "'abc'"), ("1e9", "m2", "1000000000"), ("2 kg", "m2", "'2 kg'"))
    for text, field, shows in (*cases, ("1e", "lc1", "'1e'")):
        before = read_state(page)
        (m2 if field == "m2" else lc1).fill(text)
        # This text's own message (the previous one may still be on its way out).
        alert = alerts.filter(has_text=field).filter(has_text=shows)
        alert.wait_for(timeout=10_000)
        message = alert.inner_text()
        assert message.lstrip("⚠ ").startswith(field + " "), message
        if text == "1e9":  # read as 1e9 (not 19) and refused as out of range
            assert "must be between" in message and "1000000000" in message, message
        page.wait_for_timeout(300)  # a wrong update has every chance to arrive
        assert read_state(page) == before
        assert (m2 if field == "m2" else lc1).input_value() == text  # the text stays, flagged

    for text, value in (("1.5e-1", 0.15), ("2.5E0", 2.5), ("4e-3", 0.004)):
        m2.fill(text)
        state = wait_for_state(page, lambda s, v=value: s["params"]["m2"] == v)
        assert state["params"]["m2"] == value  # exactly, not rounded
        alerts.filter(has_text="m2").wait_for(state="detached", timeout=10_000)
        _assert_page_matches_physics(page)
    lc1.fill("1.25e-1")
    state = wait_for_state(page, lambda s: s["params"]["lc1"] == 0.125)
    alerts.filter(has_text="lc1").wait_for(state="detached", timeout=10_000)
    assert state["params"]["m2"] == 0.004
    _assert_page_matches_physics(page)


def test_centroid_beyond_link_is_refused_with_both_names(app_page: Any) -> None:
    page = app_page
    before = read_state(page)
    number_input(page, "lc2").fill("0.9")  # l2 is 0.6 m by default
    alert = page.get_by_role("alert").filter(has_text="lc2")
    alert.wait_for(timeout=10_000)
    assert "l2" in alert.inner_text()
    assert read_state(page) == before


def test_two_pages_have_independent_state(new_app_page: Any) -> None:
    first, second = new_app_page(), new_app_page()
    start_first, start_second = read_state(first), read_state(second)
    assert start_first == start_second  # both start at the defaults

    moved = press_slider(first, "θ1", "ArrowRight", 3)
    assert moved["q"][0] != start_first["q"][0]
    second.wait_for_timeout(300)
    assert read_state(second) == start_second
    _assert_page_matches_physics(second)

    moved_second = press_slider(second, "θ\u03072", "ArrowLeft", 2)
    assert moved_second["qd"][1] != start_second["qd"][1]
    first.wait_for_timeout(300)
    assert read_state(first) == moved
    _assert_page_matches_physics(first)


def test_term_toggle_hides_a_term_and_reset_restores_everything(app_page: Any) -> None:
    page = app_page
    defaults = read_state(page)
    page.get_by_role("tab", name="Show").click()
    page.get_by_label("Coriolis").uncheck()
    coriolis = page.get_by_test_id("tau1-coriolis")
    coriolis.wait_for(state="hidden", timeout=10_000)
    assert page.get_by_test_id("tau1-gravity").is_visible()
    assert page.get_by_text("Hidden: Coriolis").is_visible()

    press_slider(page, "θ2", "ArrowLeft", 2)
    page.get_by_role("tab", name="Arm").click()
    number_input(page, "g").fill("0")
    wait_for_state(page, lambda s: s["params"]["g"] == 0.0)
    assert read_torques(page)["tau1-gravity"] == 0.0

    page.get_by_role("button", name="Reset everything").click()
    wait_for_state(page, lambda s: s == defaults)
    coriolis.wait_for(state="visible", timeout=10_000)
    assert float(number_input(page, "g").input_value()) == defaults["params"]["g"]
    assert slider_thumb(page, "θ2").get_attribute("aria-valuenow") == "45"
    _assert_page_matches_physics(page)


def test_state_element_reports_every_parameter(app_page: Any) -> None:
    state = read_state(app_page)
    assert list(state["params"]) == list(PARAM_KEYS)
    assert state["params"] == ArmParams.default().as_dict()
    assert len(state["q"]) == len(state["qd"]) == len(state["qdd"]) == 2


def test_screenshot_shows_a_drawn_scene(app_page: Any, artifacts_dir: Any) -> None:
    page = app_page
    page.wait_for_timeout(1500)  # let the meshes arrive and render
    canvas = page.locator("canvas").first
    png = canvas.screenshot()
    (artifacts_dir / "app_canvas.png").write_bytes(png)
    (artifacts_dir / "app_full.png").write_bytes(page.screenshot())
    # A blank or single-colour canvas has a standard deviation near zero; the
    # grid, links, labels and arrows give a clearly textured image.
    assert png_pixel_std(png) > 8.0
