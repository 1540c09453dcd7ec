"""The free-body tab in headless Chromium: the listed vectors belong to the page's own state.

Expected values come from ``app.physics.link_wrenches`` / ``torque_terms`` evaluated
on the state that the page's ``data-testid="state"`` element reports. Screenshots of
the free-body view and of every preset go to the artifacts directory.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

from browser_support import dismiss_notifications, isclose, press_slider, read_state

from app.features.fbd import FBD_NAMES, PRESET_BUTTONS
from app.physics import ArmParams, link_wrenches, torque_terms
from app.physics.interpretation import PRESETS, is_special_case


def _read_fbd(page: Any) -> dict[str, list[float]]:
    raw = page.evaluate(
        """() => Object.fromEntries(
            [...document.querySelectorAll('[data-testid^="fbd"][data-value]')]
              .map(el => [el.dataset.testid, el.dataset.value]))"""
    )
    return {k: json.loads(v) for k, v in raw.items()}


def _mode(page: Any) -> str:
    return json.loads(page.get_by_test_id("state").get_attribute("data-mode"))


def _wait(page: Any, condition: Any, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise TimeoutError("condition not met in time")
        page.wait_for_timeout(50)  # Playwright delivers page events only inside its calls


def _panel_matches_physics(page: Any) -> bool:
    """True when every listed vector equals link_wrenches at the page's state."""
    state = read_state(page)
    shown = _read_fbd(page)
    if set(shown) != {f"fbd{i}-{n}" for i in (1, 2) for n in FBD_NAMES}:
        return False
    wrenches = link_wrenches(ArmParams(**state["params"]), state["q"], state["qd"], state["qdd"])
    for k, w in enumerate(wrenches):
        for name in FBD_NAMES:
            want = [float(x) for x in getattr(w, name)]
            got = shown[f"fbd{k + 1}-{name}"]
            if not all(isclose(a, b) for a, b in zip(got, want, strict=True)):
                return False
    return True


def _checks(page: Any) -> list[dict[str, str]]:
    return page.evaluate(
        """() => [...document.querySelectorAll('[data-testid^="interp-check"]')]
              .map(el => ({...el.dataset}))"""
    )


def test_free_body_tab_lists_link_wrenches_and_presets_match_terms(
    app_page: Any, artifacts_dir: Path
) -> None:
    page = app_page
    page.get_by_role("tab", name="Free body").click()
    page.get_by_label("3D view").click()
    page.get_by_role("option", name="Free-body diagrams").click()
    _wait(page, lambda: _mode(page) == "fbd")
    _wait(page, lambda: _panel_matches_physics(page))
    balance = page.get_by_test_id("fbd1-balance")
    assert balance.get_attribute("data-ok") == "true"
    assert page.get_by_test_id("fbd2-balance").get_attribute("data-ok") == "true"
    scale = page.get_by_test_id("fbd-scale")
    assert (
        "0.2 m =" in scale.inner_text() and float(scale.get_attribute("data-newton-per-metre")) > 0
    )
    dismiss_notifications(page)
    page.screenshot(path=str(artifacts_dir / "fbd_assembled.png"))
    start = read_state(page)

    page.get_by_label("Exploded (links apart)").check()
    _wait(
        page,
        lambda: (
            page.get_by_label("Exploded (links apart)").is_checked()
            and _panel_matches_physics(page)
        ),
    )
    page.wait_for_timeout(500)
    page.screenshot(path=str(artifacts_dir / "fbd_exploded.png"))

    for preset in PRESETS:
        text, _colour = PRESET_BUTTONS[preset]
        page.get_by_role("button", name=text).click()
        _wait(page, lambda p=preset: _mode(page) == f"interpretation:{p}")
        state = read_state(page)
        assert is_special_case(preset, state["qd"], state["qdd"])
        assert state["q"] == start["q"]  # a preset keeps the arm where it is
        terms = torque_terms(ArmParams(**state["params"]), state["q"], state["qd"], state["qdd"])

        def agrees(p: str = preset, t: Any = terms) -> bool:
            rows = _checks(page)
            if not rows or page.get_by_test_id("interp").get_attribute("data-preset") != p:
                return False
            for row in rows:
                want = float(getattr(t, row["term"])[int(row["joint"]) - 1])
                built = float(row["built"])
                if not (float(row["expected"]) == want and isclose(built, want)):
                    return False
                if row["agree"] != "true":
                    return False
            return True

        _wait(page, agrees)
        page.wait_for_timeout(500)
        page.screenshot(path=str(artifacts_dir / f"interpretation_{preset}.png"))

    # Back to the free-body view, then a slider move: the list follows the new state.
    # (Last, because the arrow keys that move the slider also turn viser's camera.)
    page.get_by_label("3D view").click()
    page.get_by_role("option", name="Free-body diagrams").click()
    _wait(page, lambda: _mode(page) == "fbd" and _panel_matches_physics(page))
    before = read_state(page)
    after = press_slider(page, "θ2", "ArrowRight", 3)
    assert math.isclose(after["q"][1], before["q"][1] + math.radians(3), rel_tol=1e-12)
    _wait(page, lambda: _panel_matches_physics(page))
