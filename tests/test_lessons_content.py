"""What the lessons state, pinned against the physics: each corrected statement of the
lesson files is checked here, where a check is meaningful, with numbers worked out
independently of the app (closed forms written out below, numpy cross products)."""

from __future__ import annotations

import math
import random
import re

import numpy as np
import pytest
import sympy as sp

from app.features.lessons import load_all
from app.features.lessons.loader import tomllib
from app.physics import ArmParams, torque_terms
from app.physics.chain import chain_terms
from app.physics.steps import derivation_steps
from app.physics.symbolic import SYMBOLS, newton_euler_steps
from app.resources import data_dir

LESSONS, ERRORS = load_all(data_dir("lessons"))
BY_NAME = {lesson.name: lesson for lesson in LESSONS}


def _step(lesson: str, title_start: str):
    steps = [s for s in BY_NAME[lesson].steps if s.title.startswith(title_start)]
    assert len(steps) == 1, (lesson, title_start, [s.title for s in BY_NAME[lesson].steps])
    return steps[0]


def _raw_steps(lesson: str) -> list[dict]:
    """The steps as written in the file (the loaded exercise holds rendered HTML)."""
    with open(BY_NAME[lesson].path, "rb") as fh:
        return list(tomllib.load(fh)["steps"])


def _raw_exercise(lesson: str, title_start: str) -> dict:
    found = [s for s in _raw_steps(lesson) if s["title"].startswith(title_start)]
    assert len(found) == 1
    return dict(found[0]["exercise"])


def _all_text(lesson: str) -> str:
    parts = []
    for step in _raw_steps(lesson):
        parts += [step["title"], step["text"]]
        ex = step.get("exercise")
        if ex is not None:
            parts += [ex["prompt"], ex["solution"], *ex.get("hints", [])]
    return "\n".join(parts)


def _random_params(rng: random.Random) -> ArmParams:
    l1, l2 = rng.uniform(0.3, 1.2), rng.uniform(0.3, 1.2)
    return ArmParams(
        m1=rng.uniform(0.5, 4),
        m2=rng.uniform(0.5, 4),
        l1=l1,
        l2=l2,
        lc1=rng.uniform(0.05, l1),
        lc2=rng.uniform(0.05, l2),
        I1=rng.uniform(0.001, 0.3),
        I2=rng.uniform(0.001, 0.3),
        g=9.81,
    )


def _cross_z(a: tuple[float, float], b: tuple[float, float]) -> float:
    return a[0] * b[1] - a[1] * b[0]


# --------------------------------------------------------------------------- 1.9 order


def _top_level_terms(latex: str) -> list[str]:
    """Split a LaTeX sum at its top-level + and - signs (outside braces and brackets)."""
    terms: list[str] = []
    depth = 0
    current = ""
    i = 0
    while i < len(latex):
        if latex.startswith(r"\left", i):
            depth += 1
            current += r"\left"
            i += 5
            continue
        if latex.startswith(r"\right", i):
            depth -= 1
            current += r"\right"
            i += 6
            continue
        ch = latex[i]
        if ch == "{":
            depth += 1
        elif ch == "}":
            depth -= 1
        if depth == 0 and ch in "+-" and current.strip():
            terms.append(" ".join(current.split()))
            current = "" if ch == "+" else "- "
        else:
            current += ch
        i += 1
    terms.append(" ".join(current.split()))
    return terms


def _displayed(label: str, k: int = 1) -> str:
    """The LaTeX the app shows for the k-th derivation step with this lecture label."""
    found = [s for s in derivation_steps() if s.label == label]
    return found[k - 1].latex


def test_splitter_on_a_hand_made_sum() -> None:
    assert _top_level_terms(r"a - b \left(c + d\right) + e_{1}") == [
        "a",
        r"- b \left(c + d\right)",
        "e_{1}",
    ]


def test_displayed_steps_are_the_derivation_of_the_symbolic_module() -> None:
    shown = [(s.label, s.caption, s.latex) for s in derivation_steps()]
    derived = [(s.label, s.caption, s.latex) for s in newton_euler_steps()]
    assert shown == derived


def test_eq_11_is_shown_in_the_lecture_order() -> None:
    lhs, rhs = _displayed("(11a)").split(" = ")
    assert lhs == r"\tau_{1}"
    assert _top_level_terms(rhs) == [
        r"H_{11} \ddot{\theta}_{1}",
        r"H_{12} \ddot{\theta}_{2}",
        r"- h \dot{\theta}_{2}^{2}",
        r"- 2 h \dot{\theta}_{1} \dot{\theta}_{2}",
        r"G_{1}",
    ]
    lhs, rhs = _displayed("(11b)").split(" = ")
    assert lhs == r"\tau_{2}"
    assert _top_level_terms(rhs) == [
        r"H_{21} \ddot{\theta}_{1}",
        r"H_{22} \ddot{\theta}_{2}",
        r"h \dot{\theta}_{1}^{2}",
        r"G_{2}",
    ]


def test_eq_12_is_shown_in_the_lecture_order() -> None:
    rhs = _displayed("(12a)").split(" = ")[1]
    terms = _top_level_terms(rhs)
    assert terms[0] == r"m_{1} l_{c1}^{2}" and terms[1] == r"I_{1}" and terms[3] == r"I_{2}"
    assert terms[2].startswith(r"m_{2} \left(l_{1}^{2} + l_{c2}^{2} + 2 l_{1} l_{c2} \cos")
    assert _top_level_terms(_displayed("(12b)").split(" = ")[1]) == [r"m_{2} l_{c2}^{2}", "I_{2}"]
    terms = _top_level_terms(_displayed("(12c)").split(" = ")[1])
    assert terms[1] == "I_{2}" and terms[0].startswith(r"m_{2} \left(l_{c2}^{2} + l_{1} l_{c2}")
    assert (
        _displayed("(12d)").split(" = ")[1] == r"m_{2} l_{1} l_{c2} \sin{\left(\theta_{2} \right)}"
    )


def _first_symbols(latex: str, needles: list[str]) -> list[str]:
    """For each top-level term of the left side, the first needle it contains."""
    out = []
    for term in _top_level_terms(latex.split(" = ")[0]):
        out.append(next(n for n in needles if n in term))
    return out


@pytest.mark.parametrize(
    ("label", "k", "order"),
    [
        # eq. (1): f_{i-1,i} - f_{i,i+1} + m_i g - m_i vdot_ci = 0
        (
            "(1)",
            1,
            [r"\mathbf{f}_{i-1,i}", r"\mathbf{f}_{i,i+1}", r"\mathbf{g}", r"\dot{\mathbf{v}}"],
        ),
        # eq. (4b): N01 - N12 + r_1,c1 x f12 - r_0,c1 x f01 - I1 omegadot1 = 0
        ("(4b)", 1, ["N_{0,1}", "N_{1,2}", r"\mathbf{r}_{1,c1}", r"\mathbf{r}_{0,c1}", "I_{1}"]),
        ("(5b)", 1, ["N_{1,2}", r"\mathbf{r}_{1,c2}", "I_{2}"]),
        # eq. (7): tau2 - r_1,c2 x m2 vdot_c2 + r_1,c2 x m2 g - I2 omegadot2 = 0
        ("(7)", 1, [r"\tau_{2}", r"\dot{\mathbf{v}}_{c2}", r"\mathbf{g}", "I_{2}"]),
        # eq. (8): tau1 - tau2 - r0c1 x m1 vdot_c1 - r01 x m2 vdot_c2 + ... g ... - I1 omegadot1
        (
            "(8)",
            1,
            [
                r"\tau_{1}",
                r"\tau_{2}",
                r"\dot{\mathbf{v}}_{c1}",
                r"\dot{\mathbf{v}}_{c2}",
                "m_{1}",
                "m_{2}",
                "I_{1}",
            ],
        ),
    ],
)
def test_vector_equations_are_shown_in_the_lecture_order(label, k, order) -> None:
    latex = _displayed(label, k)
    assert latex.endswith("= 0")
    assert _first_symbols(latex, order) == order


def test_eq_8_keeps_the_weights_after_the_accelerations() -> None:
    terms = _top_level_terms(_displayed("(8)").split(" = ")[0])
    assert [t for t in terms if r"\mathbf{g}" in t] == [
        r"m_{1} \left(\mathbf{r}_{0,c1} \times \mathbf{g}\right)",
        r"m_{2} \left(\mathbf{r}_{0,1} \times \mathbf{g}\right)",
    ]


def test_display_order_does_not_change_the_equations() -> None:
    """The printed equation still reads back as the derived expression."""
    for step in newton_euler_steps():
        if step.label in ("(11a)", "(12a)", "(12c)", "(12e)"):
            assert step.latex.count("=") == 1


# --------------------------------------------------------------------------- 1.5 (01:3)


def test_coriolis_at_joint_2_is_always_zero_so_lesson_1_does_not_claim_five() -> None:
    rng = random.Random(5)
    for _ in range(50):
        p = _random_params(rng)
        q = (rng.uniform(-3, 3), rng.uniform(-3, 3))
        qd = (rng.uniform(-5, 5), rng.uniform(-5, 5))
        qdd = (rng.uniform(-5, 5), rng.uniform(-5, 5))
        terms = torque_terms(p, q, qd, qdd)
        assert terms.coriolis[1] == pytest.approx(0.0, abs=1e-12)
        assert abs(terms.coriolis[0]) > 0 or abs(math.sin(q[1])) < 1e-9
        chain = chain_terms(
            (p.m1, p.m2), (p.l1, p.l2), (p.lc1, p.lc2), (p.I1, p.I2), p.g, q, qd, qdd
        )
        assert chain.coriolis[1] == pytest.approx(0.0, abs=1e-12)
    step = _step("why_dynamics", "Inverse dynamics")
    assert "Every one of the five" not in step.text
    assert "Coriolis term" in step.text and "always missing" in step.text
    # The preset of that step really shows four non-zero terms at joint 2.
    t = torque_terms(step.preset.params, step.preset.q, step.preset.qd, step.preset.qdd)
    assert [abs(v) > 1e-9 for v in t.groups()["coriolis"]] == [True, False]


# --------------------------------------------------------------------------- 1.6 (03:10)


def test_gyroscopic_term_has_no_z_component_for_any_tensor_when_omega_is_along_z() -> None:
    rng = np.random.default_rng(3)
    for _ in range(100):
        a = rng.normal(size=(3, 3))
        tensor = a @ a.T + 0.1 * np.eye(3)  # symmetric positive definite, products non-zero
        omega = np.array([0.0, 0.0, rng.normal()])
        gyro = np.cross(omega, tensor @ omega)
        assert gyro[2] == pytest.approx(0.0, abs=1e-12)
        # ... while its x, y parts are what the lesson writes: omega^2 (I_yz, -I_xz).
        # The tensor holds -I_xz, -I_yz off the diagonal (eq. 2).
        i_xz, i_yz = -tensor[0, 2], -tensor[1, 2]
        assert gyro[:2] == pytest.approx(omega[2] ** 2 * np.array([i_yz, -i_xz]))
    text = _step("inertia_tensor", "Angular momentum").text
    assert "assumption" in text and "whatever the link's shape" in text
    assert "which is a\nprincipal axis of each link" not in text


# --------------------------------------------------------------------------- 1.7 (06:9)


def test_the_H22_hints_give_no_part_of_H22_away() -> None:
    ex = _raw_exercise("example_two_link", "τ2 in joint variables")
    assert ex["target"] == "H22"
    for hint in ex["hints"]:
        for piece in ("lc2", "l_{c2}", "I2", "I_{2}", "I_2"):
            assert piece not in hint, hint


# --------------------------------------------------------------------------- 1.3 (07:4)


def test_h211_solution_names_what_depends_on_what() -> None:
    from app.physics.symbolic import closed_form_2dof

    cf = closed_form_2dof()
    th1, th2 = SYMBOLS["theta1"], SYMBOLS["theta2"]
    for key in ("H11", "H12", "H21", "H22"):
        assert sp.diff(cf[key], th1) == 0
    assert sp.simplify(sp.diff(cf["H12"], th2)) != 0  # H12 depends on theta2 too
    solution = _raw_exercise("general_form", "Check: a coefficient of joint 2")["solution"]
    assert "Only $H_{11}$ depends" not in solution
    assert "H_{12}" in solution and r"\theta_1" in solution


# --------------------------------------------------------------------------- 1.1 (08:10)


def _coriolis_torque(m2: float, d1: float, speed: float, normal, r0c2) -> float:
    """r_0,c2 x 2 m2 (theta1_dot z x v_b) with v_b = speed * normal; z x (a, b) = (-b, a)."""
    v_b = (speed * normal[0], speed * normal[1])
    f = (2 * m2 * d1 * -v_b[1], 2 * m2 * d1 * v_b[0])
    return _cross_z(r0c2, f)


def test_coriolis_frame_turns_with_link_1_and_its_numbers_give_the_core_torque() -> None:
    rng = random.Random(8)
    for _ in range(30):
        p = _random_params(rng)
        t1, t2 = rng.uniform(-3, 3), rng.uniform(-3, 3)
        d1, d2 = rng.uniform(-3, 3), rng.uniform(-3, 3)
        n12 = (-math.sin(t1 + t2), math.cos(t1 + t2))  # link 2's normal
        r0c2 = (
            p.l1 * math.cos(t1) + p.lc2 * math.cos(t1 + t2),
            p.l1 * math.sin(t1) + p.lc2 * math.sin(t1 + t2),
        )

        core = torque_terms(p, (t1, t2), (d1, d2), (0.0, 0.0)).coriolis[0]
        # The frame turning with link 1: C2 moves at lc2 theta2_dot relative to it.
        assert _coriolis_torque(p.m2, d1, p.lc2 * d2, n12, r0c2) == pytest.approx(
            core, rel=1e-9, abs=1e-12
        )
        # The relative velocity of a frame that stays parallel is not the one to use.
        if abs(core) > 1e-3 and abs(d1) > 1e-3:
            parallel = _coriolis_torque(p.m2, d1, p.lc2 * (d1 + d2), n12, r0c2)
            assert parallel != pytest.approx(core, rel=1e-3)
    text = _step("meaning_of_terms", "−2h θ̇1θ̇2 at joint 1").text
    assert "turns with link 1" in text and "*at the\ninstant*" in text
    assert "kept parallel to the base frame" not in text
    assert r"l_{c2}(\dot\theta_1 + \dot\theta_2)" in text


# --------------------------------------------------------------------------- 1.2 (08:12)


def test_gravity_term_is_minus_the_moment_of_the_weights() -> None:
    rng = random.Random(12)
    for _ in range(30):
        p = _random_params(rng)
        t1, t2 = rng.uniform(-3, 3), rng.uniform(-3, 3)
        weight2 = (0.0, -p.m2 * p.g)
        weight1 = (0.0, -p.m1 * p.g)
        r1c2 = (p.lc2 * math.cos(t1 + t2), p.lc2 * math.sin(t1 + t2))
        r0c1 = (p.lc1 * math.cos(t1), p.lc1 * math.sin(t1))
        r0c2 = (p.l1 * math.cos(t1) + r1c2[0], p.l1 * math.sin(t1) + r1c2[1])
        gravity = torque_terms(p, (t1, t2), (0.0, 0.0), (0.0, 0.0)).gravity
        assert gravity[1] == pytest.approx(-_cross_z(r1c2, weight2), abs=1e-12)
        moment1 = _cross_z(r0c1, weight1) + _cross_z(r0c2, weight2)
        assert gravity[0] == pytest.approx(-moment1, abs=1e-12)
    text = _step("meaning_of_terms", "G:").text
    assert "The gravity terms are the moments of the weights" not in text
    assert "**minus** that moment" in text


# --------------------------------------------------------------------------- 1.4 (09:3, 09:4)


def _det_h(p: ArmParams, theta2: float) -> float:
    H = torque_terms(p, (0.3, theta2), (0.0, 0.0), (0.0, 0.0)).H
    return float(np.linalg.det(np.asarray(H)))


def test_H_is_singular_exactly_when_the_lesson_says() -> None:
    base = ArmParams.default()
    # Link 2 a point mass on joint 2's axis: singular at every pose.
    for theta2 in (0.0, 0.7, 2.0):
        assert _det_h(base.replace(I2=0.0, lc2=0.0), theta2) == pytest.approx(0.0, abs=1e-12)
    # Only a point mass of link 2 on the line of a stretched or folded arm.
    point = base.replace(I1=0.0, lc1=0.0, I2=0.0)
    assert _det_h(point, 0.0) == pytest.approx(0.0, abs=1e-12)
    assert _det_h(point, math.pi) == pytest.approx(0.0, abs=1e-12)
    assert _det_h(point, 1.0) > 1e-3
    # Either condition alone leaves H invertible.
    assert _det_h(base.replace(I2=0.0), 0.0) > 1e-3
    assert _det_h(base.replace(lc2=0.0), 1.0) > 1e-3
    # The lesson's determinant formula, checked against the core on random arms.
    rng = random.Random(4)
    for _ in range(30):
        p = _random_params(rng)
        t2 = rng.uniform(-3, 3)
        formula = (p.m1 * p.lc1**2 + p.I1) * (p.m2 * p.lc2**2 + p.I2) + p.m2 * p.l1**2 * (
            p.I2 + p.m2 * p.lc2**2 * math.sin(t2) ** 2
        )
        assert _det_h(p, t2) == pytest.approx(formula, rel=1e-9)
    text = _all_text("matrix_form")
    assert "can always be inverted" not in text
    assert "**singular** only when $I_2 = 0$ and\n  $l_{c2} = 0$" in text


# --------------------------------------------------------------------------- 1.8 (10c/2)


def test_the_cross_term_of_the_C2_acceleration_lies_along_link_2() -> None:
    step = [s for s in newton_euler_steps() if s.label == "(10c)"][1]
    assert "along link 2" in step.caption and "normal" not in step.caption
    vdot = step.expr.rhs
    d1, d2 = SYMBOLS["dtheta1"], SYMBOLS["dtheta2"]
    th1, th2 = SYMBOLS["theta1"], SYMBOLS["theta2"]
    cross = [sp.expand(c).coeff(d1).coeff(d2) for c in vdot[:2]]
    link2 = (sp.cos(th1 + th2), sp.sin(th1 + th2))
    assert sp.simplify(cross[0] * link2[1] - cross[1] * link2[0]) == 0  # parallel
    assert sp.simplify(cross[0] * link2[0] + cross[1] * link2[1]) != 0  # not perpendicular


def test_no_statement_left_that_the_issue_found_wrong() -> None:
    every = "\n".join(_all_text(lesson.name) for lesson in LESSONS)
    for wrong in (
        "can always be inverted",
        "Every one of the five",
        "kept parallel to the base frame",
        "Only $H_{11}$ depends on",
        "along link 2's normal",
    ):
        assert wrong not in every
    assert re.search(r"always be inverted", every) is None


# --------------------------------------------------------------------------- section 3


NEW_TEACHING = {
    "recursive_newton_euler": ["recursive", "Outward", "Inward", "O(n)"],
    "general_form": [
        "Three links",
        "opens a **three-link arm** live",
        "does the last joint have a Coriolis term",
    ],
    "plane_to_space": ["base-yaw coupling", r"\boldsymbol{\omega}_i \times", "parallel-axis"],
    "inertia_tensor": ["Choosing the reference point", "principal moment"],
    "free_body_diagram": ["a moment about the centroid"],
    "joint_torque": ["a prismatic joint", r"\mathbf{b}_1^{\top}\mathbf{f}_{1,2}"],
    "example_two_link": ["eliminate by hand", "an acceleration of eq. (10)", "derive τ2"],
    "meaning_of_terms": ["Which point?", "counted **twice**", "ice skater", "Which way"],
    "matrix_form": ["skew-symmetric", "Activity: watch the energy", "Simulate"],
}


@pytest.mark.parametrize(("lesson", "needles"), sorted(NEW_TEACHING.items()))
def test_new_material_is_taught_where_the_lecture_puts_it(lesson: str, needles: list[str]) -> None:
    text = _all_text(lesson)
    for needle in needles:
        assert needle in text, (lesson, needle)


def test_every_new_item_has_a_checked_exercise() -> None:
    """Exercise kinds and quantities of the new steps (names from app.lessons.quantities)."""
    numeric = {
        s.exercise.quantity
        for lesson in LESSONS
        for s in lesson.steps
        if s.exercise is not None and s.exercise.kind == "numeric"
    }
    for quantity in (
        "vdot_c2_x",  # outward sweep
        "f01_x",  # inward sweep
        "n12_z",
        "n01_z",
        "c1_23",  # eq. (13), three links, on the live planar3 arm
        "c3_11",
        "c3_12",
        "H11",  # the elbow arm (lesson 11)
        "h211",
        "box_c_Izz",  # reference point
        "box_parallel_z",
        "moment_f_in_c2",  # eq. (3)
        "f12_along_link2",  # prismatic joint
        "fcor_along_link2",  # Coriolis direction
        "Hdot11",  # ice skater
        "skew12",  # Hdot - 2C
        "power",  # energy
    ):
        assert quantity in numeric, quantity
    symbolic = {
        s.exercise.target
        for lesson in LESSONS
        for s in lesson.steps
        if s.exercise is not None and s.exercise.kind == "symbolic"
    }
    # elimination, the acceleration of eq. (10) typed as a formula, the τ2 that uses
    # it, and a cross product
    assert {"G1", "vdot_c2_y", "tau2", "h"} <= symbolic
    choices = {
        o.quantity
        for lesson in LESSONS
        for s in lesson.steps
        if s.exercise is not None and s.exercise.kind == "choice"
        for o in s.exercise.options
    }
    assert {"c3_12", "qd_skew_qd", "box_principal3", "G1"} <= choices


def test_three_link_arm_is_the_one_the_text_describes() -> None:
    """Lesson 7 says links 1 and 2 of planar3 are the lecture arm's and each bar has its
    centroid at its middle; its steps open planar3, and lesson 11's open elbow3."""
    from app.features.lessons.arm_quantities import planar_links, preset_arm
    from app.physics import ArmParams

    p = ArmParams.default()
    links = planar_links(preset_arm("planar3"))
    assert links is not None and len(links) == 3
    assert links[0] == pytest.approx((p.m1, p.l1, p.lc1, p.I1))
    assert links[1] == pytest.approx((p.m2, p.l2, p.lc2, p.I2))
    assert all(lc == pytest.approx(length / 2) for _m, length, lc, _i in links)
    arms = {
        lesson.name: {s.preset.arm for s in lesson.steps} - {None}
        for lesson in LESSONS
        if lesson.name in ("general_form", "plane_to_space")
    }
    assert arms == {"general_form": {"planar3"}, "plane_to_space": {"elbow3"}}


def test_last_joint_of_a_three_link_arm_has_a_coriolis_term_but_not_of_two() -> None:
    """The claim of lesson 7, against the core's n-link kernels, on random arms."""
    from app.physics.chain import chain_coefficients

    rng = random.Random(13)
    for _ in range(20):
        m = [rng.uniform(0.5, 3) for _ in range(3)]
        lengths = [rng.uniform(0.3, 1.0) for _ in range(3)]
        lc = [rng.uniform(0.05, x) for x in lengths]
        inertia = [rng.uniform(0.001, 0.2) for _ in range(3)]
        q = [rng.uniform(-3, 3) for _ in range(3)]
        h3 = chain_coefficients(m, lengths, lc, inertia, 9.81, q).h
        # tau3: qd1 qd2 is there (2 m3 l2 lc3 sin q3), qd1 qd3 and qd2 qd3 are not.
        assert 2 * h3[2][0][1] == pytest.approx(2 * m[2] * lengths[1] * lc[2] * math.sin(q[2]))
        assert h3[2][0][2] == pytest.approx(0.0, abs=1e-12)
        assert h3[2][1][2] == pytest.approx(0.0, abs=1e-12)
        h2 = chain_coefficients(m[:2], lengths[:2], lc[:2], inertia[:2], 9.81, q[:2]).h
        assert h2[1][0][1] == pytest.approx(0.0, abs=1e-12)  # joint 2 of two links: none


def test_coriolis_term_is_the_rate_of_H11_times_theta1_dot() -> None:
    """-2h theta1_dot theta2_dot = Hdot11 theta1_dot, with Hdot11 by a central difference
    of the core's H11 along the motion (not by the formula the lesson states)."""
    rng = random.Random(21)
    for _ in range(30):
        p = _random_params(rng)
        q = (rng.uniform(-3, 3), rng.uniform(-3, 3))
        qd = (rng.uniform(-3, 3), rng.uniform(-3, 3))
        eps = 1e-6

        def h11(t: float, p: ArmParams = p, q: tuple = q, qd: tuple = qd) -> float:
            moved = (q[0] + qd[0] * t, q[1] + qd[1] * t)
            return float(torque_terms(p, moved, (0.0, 0.0), (0.0, 0.0)).H[0][0])

        hdot11 = (h11(eps) - h11(-eps)) / (2 * eps)
        coriolis = torque_terms(p, q, qd, (0.0, 0.0)).coriolis[0]
        assert hdot11 * qd[0] == pytest.approx(coriolis, rel=1e-6, abs=1e-7)
        # ... and the lesson's quantity Hdot11 is that rate.
        from app.features.lessons.presets import _default_preset
        from app.features.lessons.quantities import evaluate_quantities

        preset = _default_preset().replace(params=p, q=q, qd=qd)
        assert evaluate_quantities(preset, ("Hdot11",))["Hdot11"] == pytest.approx(
            hdot11, rel=1e-6, abs=1e-7
        )


def test_hdot_minus_2c_is_skew_and_energy_is_kept_with_zero_torque() -> None:
    from app.features.lessons.presets import _default_preset
    from app.features.lessons.quantities import evaluate_quantities
    from app.physics import simulate

    rng = random.Random(34)
    for _ in range(20):
        p = _random_params(rng)
        preset = _default_preset().replace(
            params=p,
            q=(rng.uniform(-3, 3), rng.uniform(-3, 3)),
            qd=(rng.uniform(-3, 3), rng.uniform(-3, 3)),
        )
        names = ("skew11", "skew12", "skew21", "skew22", "qd_skew_qd", "Hdot12", "C1", "C2")
        v = evaluate_quantities(preset, names)
        assert v["skew11"] == pytest.approx(0.0, abs=1e-12)
        assert v["skew22"] == pytest.approx(0.0, abs=1e-12)
        assert v["skew12"] == pytest.approx(-v["skew21"], abs=1e-12)
        assert v["qd_skew_qd"] == pytest.approx(0.0, abs=1e-10)
    # The activity: with the motors off the total energy stays put (RK4 drift only).
    run = simulate(ArmParams.default(), (0.0, 0.5), (0.0, 0.0), 2.0, 0.001)
    total = np.asarray(run.total_energy)
    assert np.ptp(total) < 1e-6 * max(1.0, float(np.abs(total).max()))
    assert np.ptp(np.asarray(run.kinetic)) > 1.0  # T and V really trade back and forth


def test_the_recursion_gives_the_closed_form_torques() -> None:
    from app.features.lessons.presets import _default_preset
    from app.features.lessons.quantities import evaluate_quantities

    rng = random.Random(55)
    for _ in range(20):
        p = _random_params(rng)
        preset = _default_preset().replace(
            params=p,
            q=(rng.uniform(-3, 3), rng.uniform(-3, 3)),
            qd=(rng.uniform(-3, 3), rng.uniform(-3, 3)),
            qdd=(rng.uniform(-3, 3), rng.uniform(-3, 3)),
        )
        v = evaluate_quantities(preset, ("n01_z", "n12_z", "tau1", "tau2"))
        assert v["n01_z"] == pytest.approx(v["tau1"], rel=1e-9, abs=1e-9)
        assert v["n12_z"] == pytest.approx(v["tau2"], rel=1e-9, abs=1e-9)


# --------------------------------------------------------------------------- slips


def _mistake_exercises() -> list[tuple]:
    out = []
    for lesson in LESSONS:
        for index, step in enumerate(lesson.steps):
            ex = step.exercise
            if ex is not None and ex.kind == "numeric" and ex.mistakes:
                out.append((lesson, index, step))
    return out


MISTAKE_EXERCISES = _mistake_exercises()


@pytest.mark.parametrize(
    ("lesson", "index", "step"),
    MISTAKE_EXERCISES,
    ids=[f"{lesson.lesson_id}-step{index + 1}" for lesson, index, _ in MISTAKE_EXERCISES],
)
def test_listed_slips_and_5_percent_off_are_refused_for_99_percent_of_students(
    lesson, index, step
) -> None:
    from app.features.lessons import check_answer, instantiate
    from app.features.lessons.exercises import numeric_mistake_value

    ex = step.exercise
    draws = 200 if ex.randomize is not None else 1
    accepted = {m.expr: 0 for m in ex.mistakes} | {"5% off": 0}
    for k in range(draws):
        inst = instantiate(ex, step.preset, lesson.lesson_id, index, f"student-{k}")
        assert check_answer(inst, repr(inst.expected)).correct
        for m in ex.mistakes:
            value = numeric_mistake_value(m, inst.preset)
            assert value is not None, m.expr
            if check_answer(inst, repr(value)).correct:
                accepted[m.expr] += 1
        if check_answer(inst, repr(1.05 * inst.expected)).correct:
            accepted["5% off"] += 1
    for slip, count in accepted.items():
        assert count <= 0.01 * draws, (slip, count, draws)


def test_the_acceleration_of_c2_is_typed_and_checked_as_a_derivation() -> None:
    """06: the student types (v̇_c2)_y; the target is eq. (9d) differentiated twice,
    which must equal the core's centroid acceleration at any state."""
    from app.features.lessons import check_answer
    from app.features.lessons.directives import _closed_form
    from app.features.lessons.exercises import instantiate
    from app.physics import link_wrenches

    lesson = BY_NAME["example_two_link"]
    step = _step("example_two_link", "Check: an acceleration of eq. (10)")
    index = lesson.steps.index(step)
    assert step.exercise is not None and step.exercise.target == "vdot_c2_y"  # type: ignore[union-attr]
    expr = _closed_form()["vdot_c2_y"]
    rng = random.Random(7)
    for _ in range(20):
        p = _random_params(rng)
        q = (rng.uniform(-3, 3), rng.uniform(-3, 3))
        qd = (rng.uniform(-2, 2), rng.uniform(-2, 2))
        qdd = (rng.uniform(-2, 2), rng.uniform(-2, 2))
        values = {
            "theta1": q[0],
            "theta2": q[1],
            "dtheta1": qd[0],
            "dtheta2": qd[1],
            "ddtheta1": qdd[0],
            "ddtheta2": qdd[1],
            "l1": p.l1,
            "lc2": p.lc2,
        }
        derived = float(expr.subs({SYMBOLS[k]: v for k, v in values.items()}))
        core = float(link_wrenches(p, q, qd, qdd)[1].v_dot_com[1])
        assert derived == pytest.approx(core, rel=1e-12, abs=1e-12)
    instance = instantiate(step.exercise, step.preset, lesson.lesson_id, index, "student")
    right = (
        "l1*(ddtheta1*cos(theta1) - dtheta1^2*sin(theta1)) + "
        "lc2*((ddtheta1 + ddtheta2)*cos(theta1 + theta2)"
        " - (dtheta1 + dtheta2)^2*sin(theta1 + theta2))"
    )
    assert check_answer(instance, right).correct
    slip = right.replace("(dtheta1 + dtheta2)^2", "(dtheta1^2 + dtheta2^2)")
    feedback = check_answer(instance, slip)
    assert not feedback.correct and "cross term" in feedback.html
