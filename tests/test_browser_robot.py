"""Any serial arm in the browser: the robot room, driven in headless Chromium.

What a student sees is checked against Pinocchio, built here from the same URDF
file (``buildModelFromUrdf``), not against the app's own physics:

- the total τ_i is Pinocchio's rnea;
- inertial = H_ii q̈_i and coupling = (H q̈)_i − H_ii q̈_i, with H from crba;
- gravity = Pinocchio's generalized gravity;
- centripetal = Σ_j c_i(e_j) q̇_j², where c(v) = rnea(q, v, 0) − g(q) is the velocity
  product vector for the rate v (so c_i(e_j) = h_ijj); Coriolis = c_i(q̇) − centripetal.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from browser_support import open_app, slider_entry, slider_thumb, start_app

from app.robots import ROBOTS, robot_path

TERMS = ("inertial", "coupling", "centripetal", "coriolis", "gravity")


def pinocchio_terms(name: str, q: Any, qd: Any, qdd: Any) -> dict[str, np.ndarray]:
    model = pin.buildModelFromUrdf(str(robot_path(name)))
    model.gravity.linear = np.array(ROBOTS[name].gravity)
    data = model.createData()
    angles, qd, qdd = (np.asarray(x, dtype=float) for x in (q, qd, qdd))
    config: list[float] = []
    for joint in list(model.joints)[1:]:
        value = angles[joint.idx_v]
        # a continuous joint is a unit complex number (cos, sin) in Pinocchio
        config += [np.cos(value), np.sin(value)] if joint.nq == 2 else [value]
    q = np.array(config)
    n = model.nv
    zero = np.zeros(n)
    total = pin.rnea(model, data, q, qd, qdd).copy()
    H = pin.crba(model, data, q).copy()
    H = np.triu(H) + np.triu(H, 1).T
    g = pin.computeGeneralizedGravity(model, data, q).copy()

    def c(v: np.ndarray) -> np.ndarray:
        return pin.rnea(model, data, q, v, zero).copy() - g

    diag = np.diag(H) * qdd
    centripetal = sum(c(np.eye(n)[j]) * qd[j] ** 2 for j in range(n))
    return {
        "inertial": diag,
        "coupling": H @ qdd - diag,
        "centripetal": np.asarray(centripetal),
        "coriolis": c(qd) - centripetal,
        "gravity": g,
        "total": total,
    }


def read_room(page: Any) -> dict[str, Any]:
    el = page.get_by_test_id("state")
    return {k: json.loads(el.get_attribute(f"data-{k}")) for k in ("q", "qd", "qdd", "arm")}


def shown_torques(page: Any) -> dict[str, float]:
    raw = page.evaluate(
        """() => Object.fromEntries(
            [...document.querySelectorAll('[data-testid^="tau"]')]
              .map(el => [el.dataset.testid, el.dataset.value]))"""
    )
    return {k: float(v) for k, v in raw.items()}


def check_against_pinocchio(page: Any, name: str) -> dict[str, Any]:
    state = read_room(page)
    assert state["arm"]["key"] == name
    n = state["arm"]["n"]
    shown = shown_torques(page)
    assert set(shown) == {f"tau{i}-{t}" for i in range(1, n + 1) for t in (*TERMS, "total")}
    ref = pinocchio_terms(name, state["q"], state["qd"], state["qdd"])
    for i in range(1, n + 1):
        parts = [shown[f"tau{i}-{t}"] for t in TERMS]
        assert sum(parts) == pytest.approx(shown[f"tau{i}-total"], abs=1e-9)
        for term in (*TERMS, "total"):
            assert shown[f"tau{i}-{term}"] == pytest.approx(ref[term][i - 1], abs=1e-9), (
                name,
                i,
                term,
            )
    return state


def wait_room(page: Any, n: int, timeout_ms: float = 90_000) -> None:
    page.get_by_test_id(f"tau{n}-total").wait_for(state="attached", timeout=timeout_ms)
    page.get_by_test_id("state").wait_for(state="attached", timeout=timeout_ms)


def wait_changed(page: Any, before: dict[str, Any], timeout_ms: int = 10_000) -> dict[str, Any]:
    for _ in range(timeout_ms // 20):
        state = read_room(page)
        if state["q"] != before["q"]:
            return state
        page.wait_for_timeout(20)
    raise AssertionError(f"the state did not change from {before['q']}")


_ARM_KEY = """() => { const s = document.querySelector('[data-testid=state]');
    return s ? JSON.parse(s.dataset.arm || '{}').key : null; }"""


def choose(page: Any, option: str) -> None:
    """Open the "Arm" chooser and pick ``option`` as a student would, then wait for
    that arm's page. The server refuses a switch while one is still being built or
    within 1 s of the last (the chooser then goes back), so a refused pick is made
    again a little later, as a student would."""
    for _attempt in range(4):
        page.get_by_label("Arm", exact=True).first.click()
        page.get_by_role("option", name=option, exact=True).click()
        try:
            page.wait_for_function(f"() => ({_ARM_KEY})() === {json.dumps(option)}", timeout=30_000)
            return
        except Exception:
            page.wait_for_timeout(1500)
    raise AssertionError(f"the page never showed the {option} arm")


def test_planar3_moving_theta3_updates_every_term_of_every_joint(browser_context: Any) -> None:
    with start_app("--arm", "planar3") as app:
        page = open_app(browser_context, app.url)
        try:
            wait_room(page, 3)
            before = check_against_pinocchio(page, "planar3")
            assert page.get_by_test_id("tau4-total").count() == 0
            # the boxes show the angles as set, not the radian round trip (30.000000000000004)
            boxes = [slider_entry(page, f"θ{i} (").input_value() for i in (1, 2, 3)]
            assert boxes == ["30", "45", "-30"], boxes
            thumb = slider_thumb(page, "θ3 (")
            thumb.focus()
            for _ in range(5):
                thumb.press("ArrowRight")
                page.wait_for_timeout(30)
            page.wait_for_timeout(300)
            after = wait_changed(page, before)
            # θ3 moved by whole slider steps of 1°; nothing else moved
            assert after["q"][:2] == before["q"][:2]
            assert after["q"][2] != before["q"][2]
            step_deg = np.degrees(after["q"][2] - before["q"][2])
            assert step_deg == pytest.approx(round(step_deg), abs=1e-9)
            page.wait_for_timeout(500)
            check_against_pinocchio(page, "planar3")
            # the slider shows the angle in degrees
            shown = float(thumb.get_attribute("aria-valuenow"))
            assert shown == pytest.approx(np.degrees(read_room(page)["q"][2]), abs=1e-6)

            # let it swing: no motor torque, so every joint's five terms add up to zero
            page.get_by_role("tab", name="Motion").click()
            page.get_by_role("button", name="Let it swing (τ = 0)").click()
            motion = page.get_by_test_id("robot-motion")
            for _ in range(600):
                if float(motion.get_attribute("data-t") or 0.0) > 0.2:
                    break
                page.wait_for_timeout(50)
            page.get_by_role("button", name="Pause").click()
            page.wait_for_timeout(500)
            t_paused = float(motion.get_attribute("data-t"))
            assert t_paused > 0.2
            shown = shown_torques(page)
            for i in (1, 2, 3):
                assert abs(shown[f"tau{i}-total"]) < 1e-9
            energy = float(motion.get_attribute("data-energy"))
            start = float(motion.get_attribute("data-start-energy"))
            # planar3's joints have no stops: only the integrator's error changes E
            assert energy == pytest.approx(start, rel=1e-3)
            check_against_pinocchio(page, "planar3")  # q̈ shown is the free motion's
            page.wait_for_timeout(500)
            assert float(motion.get_attribute("data-t")) == t_paused  # paused stays paused
        finally:
            page.close()


def test_the_chooser_opens_the_elbow_arm_and_the_scara_and_returns(browser_context: Any) -> None:
    with start_app() as app:
        page = open_app(browser_context, app.url)
        try:
            page.get_by_test_id("tau2-total").wait_for(state="attached", timeout=90_000)
            arm = json.loads(page.get_by_test_id("state").get_attribute("data-arm"))
            assert arm["key"] == "lecture2" and arm["n"] == 2
            choose(page, "elbow3")
            wait_room(page, 3)
            elbow = check_against_pinocchio(page, "elbow3")
            assert [j["type"] for j in elbow["arm"]["joints"]] == ["revolute"] * 3
            # the joint limits bound the sliders: the shoulder turns ±90°
            root = slider_thumb(page, "θ2 (")
            assert float(root.get_attribute("aria-valuemax")) == pytest.approx(90.0)
            assert float(root.get_attribute("aria-valuemin")) == pytest.approx(-90.0)
            # every link's diagram balances on screen, and τ_i read off it matches
            page.get_by_role("tab", name="Free body").click()
            balance = page.get_by_test_id("robot-balance")
            balance.wait_for(state="attached", timeout=10_000)
            assert "Every link balances" in balance.inner_text()
            for i in range(1, 4):
                fbd = float(page.get_by_test_id(f"fbd-tau{i}").get_attribute("data-value"))
                total = float(page.get_by_test_id(f"tau{i}-total").get_attribute("data-value"))
                assert fbd == pytest.approx(total, abs=1e-9)
                residuals = page.get_by_test_id(f"balance-link{i}").inner_text()
                force, moment = (float(x.split()[0]) for x in residuals.split("\t")[1:3])
                assert force < 1e-9 and moment < 1e-9, residuals
            page.get_by_role("tab", name="Torques").click()

            choose(page, "scara")
            wait_room(page, 4)
            scara = check_against_pinocchio(page, "scara")
            kinds = [j["type"] for j in scara["arm"]["joints"]]
            assert kinds == ["revolute", "revolute", "prismatic", "revolute"]
            assert page.get_by_test_id("state").count() == 1  # one page, not two
            # the quill's slider is in metres and bounded by its travel
            quill = slider_thumb(page, "d3 (m)")
            assert float(quill.get_attribute("aria-valuemin")) == pytest.approx(0.0)
            assert float(quill.get_attribute("aria-valuemax")) == pytest.approx(
                ROBOT_QUILL_TRAVEL_M
            )

            choose(page, "lecture2")
            page.get_by_test_id("tau2-total").wait_for(state="attached", timeout=90_000)
            page.wait_for_timeout(500)
            assert page.get_by_test_id("tau3-total").count() == 0
            arm = json.loads(page.get_by_test_id("state").get_attribute("data-arm"))
            assert arm["key"] == "lecture2"
        finally:
            page.close()


ROBOT_QUILL_TRAVEL_M = 0.15  # the SCARA's quill in assets/robots/scara/scara.urdf


def test_eq13_formulas_fit_a_small_screen_in_projector_mode(browser_context: Any) -> None:
    with start_app("--arm", "arm6") as app:
        page = open_app(browser_context, app.url)
        try:
            wait_room(page, 6)
            page.set_viewport_size({"width": 1024, "height": 768})
            page.get_by_label("Large text (projector mode)").check()
            page.wait_for_function("() => !!document.querySelector('style[data-rdl=projector]')")
            page.wait_for_timeout(1500)  # the panels take their widths for the window
            lines = page.evaluate(
                """() => [...document.querySelectorAll('.rdl-formula')].map(el => {
                    const panel = el.closest('.rdl').getBoundingClientRect();
                    const terms = [...el.querySelectorAll('math')]
                        .map(m => m.getBoundingClientRect());
                    return [el.scrollWidth, el.clientWidth, terms.length,
                            Math.max(...terms.map(r => r.right)), panel.right,
                            new Set(terms.map(r => Math.round(r.top))).size];
                })"""
            )
            assert len(lines) == 6, lines  # one τ_i per joint
            for scroll, client, terms, right, panel_right, rows in lines:
                assert terms == 5  # the five groups of eq. 13, each its own <math>
                assert scroll <= client and right <= panel_right + 0.5, lines
                assert rows >= 2  # too long for one line at this width: it wraps
        finally:
            page.close()


def test_computed_torque_in_the_room_tracks_and_a_dropped_term_shows(browser_context: Any) -> None:
    with start_app("--arm", "planar3") as app:
        page = open_app(browser_context, app.url)
        try:
            wait_room(page, 3)
            page.get_by_role("tab", name="Motion").click()
            page.get_by_label("Torque law").click()
            page.get_by_role("option", name="Computed torque: track q_r(t)").click()
            motion = page.get_by_test_id("robot-motion")
            page.wait_for_function(
                "() => document.querySelector('[data-testid=robot-motion]')"
                ".dataset.mode === 'computed'"
            )
            page.get_by_role("button", name="Start the motion").click()
            for _ in range(600):
                if float(motion.get_attribute("data-t") or 0.0) > 2.0:
                    break
                page.wait_for_timeout(50)
            page.get_by_role("button", name="Pause").click()
            page.wait_for_timeout(500)
            # the terms shown are those of the driven motion: Pinocchio's rnea of the
            # shown q, q̇, q̈ gives every τ_i, and the five terms add up to it
            check_against_pinocchio(page, "planar3")
            errors = json.loads(motion.get_attribute("data-errors"))
            assert max(abs(e) for e in errors) < 0.02  # rad: it tracks q_r(t)
            energy = float(motion.get_attribute("data-energy"))
            start = float(motion.get_attribute("data-start-energy"))
            work = float(motion.get_attribute("data-work"))
            assert energy - start == pytest.approx(work, abs=1e-3)  # E − E0 = W
            assert "tracking error" in motion.inner_text()

            page.get_by_label("leave out: gravity").check()
            page.get_by_role("button", name="Start the motion").click()
            t0 = float(motion.get_attribute("data-t"))
            for _ in range(600):
                if float(motion.get_attribute("data-t")) > t0 + 1.5:
                    break
                page.wait_for_timeout(50)
            page.get_by_role("button", name="Pause").click()
            page.wait_for_timeout(500)
            missed = json.loads(motion.get_attribute("data-errors"))
            assert max(abs(e) for e in missed) > 2 * max(abs(e) for e in errors)
            check_against_pinocchio(page, "planar3")
            # the τ(t) plot of joint 1 is drawn
            page.get_by_role("tab", name="τ(t) plots").click()
            page.locator(".uplot canvas").first.wait_for(timeout=10_000)
            assert "τ1(t) by term" in page.locator(".uplot").first.inner_text()
        finally:
            page.close()
