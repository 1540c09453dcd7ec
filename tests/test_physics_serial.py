"""term_split and link_wrenches on SerialArm against Pinocchio, the closed form and physics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_physics_reference import accels, angles, closed_form, rates, valid_params
from test_physics_serial_reference import (
    kinetic_and_potential,
    pinocchio_from_links,
    pinocchio_planar,
    pinocchio_reference,
    planar_arms,
    random_link_specs,
)

from app.physics import (
    TERM_NAMES,
    ArmParams,
    Link,
    SerialArm,
    link_wrenches,
    term_split,
    torque_terms,
)
from app.physics.split import split_with_wrenches

TOL = 1e-9


def _general(arm: SerialArm) -> SerialArm:
    """The same arm without ``planar``'s parameters, so without the 2-link closed form."""
    return SerialArm(links=arm.links, gravity=arm.gravity, tip=arm.tip)


def _arm_from_spec(spec, gravity) -> SerialArm:
    links = tuple(
        Link(
            name=f"link{i + 1}",
            joint=f"joint{i + 1}",
            joint_type=s["type"],
            origin=s["origin"],
            axis=s["axis"],
            mass=s["mass"],
            com=s["com"],
            inertia=s["inertia"],
        )
        for i, s in enumerate(spec)
    )
    return SerialArm(links=links, gravity=np.asarray(gravity, float))


def _close(actual, expected, scale=1.0):
    np.testing.assert_allclose(np.asarray(actual), np.asarray(expected), rtol=TOL, atol=TOL * scale)


def _check_against_pinocchio(arm, model, data, q, qd, qdd):
    """term_split and link_wrenches, and the room's one call that gives both
    (split_with_wrenches), against Pinocchio."""
    ref = pinocchio_reference(model, data, q, qd, qdd)
    together, kin, together_wrenches = split_with_wrenches(arm, q, qd, qdd)
    scale = 1.0 + np.abs(ref["tau"]).max() + np.abs(ref["H"]).max()
    _close(kin.p[:, :, 0].T, ref["origins"], scale)  # the joints' origins, world frame
    for R_ours, R_pin in zip(kin.R[:, 0], ref["rotations"], strict=True):
        _close(R_ours, R_pin)
    t = term_split(arm, q, qd, qdd)
    wrenches = link_wrenches(arm, q, qd, qdd)
    for split, diagrams in ((t, wrenches), (together, together_wrenches)):
        _check_split(arm, split, ref, qd, qdd, scale)
        # link forces and moments: Pinocchio's data.f is f_{i-1,i}, N_{i-1,i} in joint
        # i's frame
        for w, (f_lin, f_ang), R in zip(diagrams, ref["forces"], ref["rotations"], strict=True):
            _close(R.T @ w.f_in, f_lin, scale)
            _close(R.T @ w.n_in, f_ang, scale)
        _close([w.tau for w in diagrams], ref["tau"], scale)
    return t


def _check_split(arm, t, ref, qd, qdd, scale):
    _close(t.total, ref["tau"], scale)
    _close(t.H, ref["H"], scale)
    _close(t.G, ref["G"], scale)
    _close(t.C, ref["C"], scale)
    _close(t.christoffel, ref["h"], scale)
    _close(np.einsum("ijk,k->ij", t.christoffel, qd), ref["C_mat"], scale)
    # the Christoffel sums: centripetal from h_ijj, Coriolis from h_ijk, j < k
    n = arm.n
    cent = np.array([sum(ref["h"][i, j, j] * qd[j] ** 2 for j in range(n)) for i in range(n)])
    cor = np.array(
        [
            sum(2 * ref["h"][i, j, k] * qd[j] * qd[k] for j in range(n) for k in range(j + 1, n))
            for i in range(n)
        ]
    )
    _close(t.centripetal, cent, scale)
    _close(t.coriolis, cor, scale)
    _close(t.inertial, np.diag(ref["H"]) * qdd, scale)
    _close(t.coupling, ref["H"] @ qdd - np.diag(ref["H"]) * qdd, scale)


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6])
def test_planar_arms_match_pinocchio(n: int) -> None:
    rng = np.random.default_rng(100 + n)
    for _ in range(10):
        m = rng.uniform(0.2, 3.0, n)
        l = rng.uniform(0.2, 1.0, n)  # noqa: E741
        lc = l * rng.uniform(0.0, 1.0, n)
        I = rng.uniform(0.0, 0.2, n)  # noqa: E741
        g = float(rng.choice([0.0, 9.81]))
        arm = SerialArm.planar(m, l, lc, I, g)
        assert arm.n == n and arm.joint_types == ("revolute",) * n
        assert arm.joint_names == tuple(f"joint{i + 1}" for i in range(n))
        model, data = pinocchio_planar(m, l, lc, I, g)
        q, qd, qdd = rng.normal(size=(3, n)) * np.array([[2.0], [3.0], [5.0]])
        _check_against_pinocchio(arm, model, data, q, qd, qdd)
        if n == 2:  # and the Newton-Euler route, not only the closed-form fast path
            _check_against_pinocchio(_general(arm), model, data, q, qd, qdd)


@pytest.mark.parametrize("n", [1, 2, 3, 4, 6])
def test_spatial_arms_with_prismatic_joints_and_full_tensors_match_pinocchio(n: int) -> None:
    """Rotated joint origins, tilted axes, off-diagonal inertias, prismatic joints."""
    rng = np.random.default_rng(200 + n)
    for _ in range(8):
        spec = random_link_specs(rng, n)
        gravity = rng.normal(size=3) * 5.0
        arm = _arm_from_spec(spec, gravity)
        model, data = pinocchio_from_links(spec, gravity)
        q, qd, qdd = rng.normal(size=(3, n)) * np.array([[1.5], [2.0], [4.0]])
        _check_against_pinocchio(arm, model, data, q, qd, qdd)


def test_batches_equal_single_states() -> None:
    rng = np.random.default_rng(7)
    spec = random_link_specs(rng, 4)
    spec[0]["type"] = "prismatic"  # a sliding first joint, then revolute, prismatic, revolute
    arm = _arm_from_spec(spec, [0, 0, -9.81])
    model, data = pinocchio_from_links(spec, [0, 0, -9.81])
    Q, QD, QDD = rng.normal(size=(3, 30, 4))
    batch = term_split(arm, Q, QD, QDD)
    assert batch.christoffel.shape == (30, 4, 4, 4) and batch.H.shape == (30, 4, 4)
    for i in range(30):
        one = term_split(arm, Q[i], QD[i], QDD[i])
        if i < 3:
            _check_against_pinocchio(arm, model, data, Q[i], QD[i], QDD[i])
        for name in one._fields:
            np.testing.assert_allclose(
                getattr(batch, name)[i], getattr(one, name), rtol=1e-12, atol=1e-12
            )
    # one state broadcasts against a batch
    mixed = term_split(arm, Q, QD[0], QDD[0])
    _close(mixed.total[5], term_split(arm, Q[5], QD[0], QDD[0]).total)
    with pytest.raises(ValueError):
        batch.total[0, 0] = 1.0
    with pytest.raises(ValueError):
        one.christoffel[0, 0, 0] = 1.0


@pytest.mark.parametrize("n", [1, 2, 3, 5, 6])
def test_the_jacobian_form_equals_the_newton_euler_passes(n: int) -> None:
    """term_split's H, G, h_ijk (Jacobian form) equal the unit-rate and -acceleration passes."""
    from app.physics.split import CHUNK, _split, _split_by_passes, _split_one

    rng = np.random.default_rng(300 + n)
    for kind in ("spatial", "all prismatic", "planar"):
        if kind == "planar":
            m, l, I = rng.uniform(0.2, 1.0, (3, n))  # noqa: E741
            arm = _general(SerialArm.planar(m, l, l * rng.uniform(0, 1, n), I, 9.81))
        else:
            spec = random_link_specs(rng, n)
            if kind == "all prismatic":
                for s in spec:
                    s["type"] = "prismatic"
            arm = _arm_from_spec(spec, rng.normal(size=3) * 5.0)
        for N in (1, 7, CHUNK + 9):  # one state, a block, and more than one block
            Q, QD, QDD = rng.normal(size=(3, N, n)) * np.array([[[1.5]], [[2.0]], [[4.0]]])
            pairs = [(_split(arm, Q, QD, QDD), _split_by_passes(arm, Q, QD, QDD, False))]
            if N == 1:  # and the one-state code that term_split takes for one state
                pairs.append(
                    (
                        _split_one(arm, Q[0], QD[0], QDD[0])[0],
                        _split_by_passes(arm, Q, QD, QDD, True),
                    )
                )
            for fast, ref in pairs:
                scale = 1.0 + np.abs(ref.total).max() + np.abs(ref.H).max()
                for name in fast._fields:
                    got, want = getattr(fast, name), getattr(ref, name)
                    assert got.shape == want.shape, name
                    _close(got, want, scale)


@pytest.mark.parametrize("n", [1, 3, 4, 6])
def test_planar_arms_take_the_plane_route_equal_to_the_passes(n: int) -> None:
    """Planar arms (n != 2) take the 2-D form; it equals the passes, one state and batches."""
    from app.physics.split import _plane_constants, _split_by_passes, plane_chunk

    rng = np.random.default_rng(400 + n)
    for trial in range(4):
        m, l, I = rng.uniform(0.2, 1.5, (3, n))  # noqa: E741
        lc = l * rng.uniform(0, 1, n)
        if trial == 1:
            lc[0] = 0.0  # a centroid on the joint: the kernel leaves its zero terms out
        arm = SerialArm.planar(m, l, lc, I, 0.0 if trial == 2 else 9.81)
        assert _plane_constants(arm) is not None
        for N in (1, 9, plane_chunk(n) + 5):  # one state, a block, more than one block
            Q, QD, QDD = rng.normal(size=(3, N, n)) * np.array([[[1.5]], [[2.0]], [[4.0]]])
            args = (Q[0], QD[0], QDD[0]) if N == 1 else (Q, QD, QDD)
            fast = term_split(arm, *args)
            ref = _split_by_passes(_general(arm), Q, QD, QDD, N == 1)
            scale = 1.0 + np.abs(ref.total).max() + np.abs(ref.H).max()
            for name in fast._fields:
                got, want = getattr(fast, name), getattr(ref, name)
                assert got.shape == want.shape, name
                assert not got.flags.writeable, name
                _close(got, want, scale)
        # a single rate broadcasts against a batch of configurations
        mixed = term_split(arm, Q, QD[0], QDD[0])
        ref = _split_by_passes(_general(arm), Q, np.broadcast_to(QD[0], Q.shape),
                               np.broadcast_to(QDD[0], Q.shape), False)  # fmt: skip
        _close(mixed.total, ref.total, 1.0 + np.abs(ref.total).max())
        _close(mixed.christoffel, ref.christoffel, 1.0 + np.abs(ref.H).max())


def _turning_about_z(rng: np.random.Generator, n: int) -> list[dict]:
    """Links whose joints all turn about world z, not built by SerialArm.planar: origins
    turned about z and lifted in z, axes +z or -z (any length), centroids off the link
    line and out of the plane, full inertia tensors."""
    spec = random_link_specs(rng, n, prismatic=False)
    for s in spec:
        yaw = rng.uniform(-math.pi, math.pi)
        c, s_ = math.cos(yaw), math.sin(yaw)
        s["origin"][:3, :3] = [[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]]
        s["axis"] = np.array([0.0, 0.0, rng.choice([-1.0, 1.0]) * rng.uniform(0.5, 2.0)])
    return spec


@pytest.mark.parametrize("n", [1, 2, 3, 5, 6])
def test_arms_turning_about_z_take_the_plane_route_and_match_pinocchio(n: int) -> None:
    from app.physics.split import _plane_constants, _split_by_passes

    rng = np.random.default_rng(500 + n)
    for _ in range(5):
        spec = _turning_about_z(rng, n)
        gravity = rng.normal(size=3) * 5.0  # its z part turns no joint
        arm = _arm_from_spec(spec, gravity)
        assert _plane_constants(arm) is not None
        model, data = pinocchio_from_links(spec, gravity)
        q, qd, qdd = rng.normal(size=(3, n)) * np.array([[2.0], [3.0], [5.0]])
        _check_against_pinocchio(arm, model, data, q, qd, qdd)
        Q, QD, QDD = rng.normal(size=(3, 6, n)) * 2.0
        batch = term_split(arm, Q, QD, QDD)
        ref = _split_by_passes(arm, Q, QD, QDD, False)
        scale = 1.0 + np.abs(ref.total).max() + np.abs(ref.H).max()
        for name in batch._fields:
            _close(getattr(batch, name), getattr(ref, name), scale)
    # a tilted axis or a prismatic joint leaves the plane: the general route
    spec = _turning_about_z(rng, 3)
    spec[1]["axis"] = np.array([0.0, 0.01, 1.0])
    assert _plane_constants(_arm_from_spec(spec, [0, 0, -9.81])) is None
    spec = _turning_about_z(rng, 3)
    spec[2]["type"] = "prismatic"
    assert _plane_constants(_arm_from_spec(spec, [0, 0, -9.81])) is None


@settings(max_examples=60, deadline=None)
@given(
    valid_params(), st.tuples(angles, angles), st.tuples(rates, rates), st.tuples(accels, accels)
)
def test_two_links_equal_the_closed_form_and_torque_terms(p, q, qd, qdd) -> None:
    a = ArmParams(**p)
    arm = SerialArm.from_arm_params(a)
    ref = closed_form(p, q, qd, qdd)
    old = torque_terms(a, q, qd, qdd)
    scale = 1.0 + max(abs(x) for x in ref["total"])
    for route in (arm, _general(arm)):
        t = term_split(route, q, qd, qdd)
        for name in (*TERM_NAMES, "total"):
            _close(getattr(t, name), ref[name], scale)
            _close(getattr(t, name), getattr(old, name), scale)
        _close(t.H, ref["H"], scale)
        h = ref["h"]
        _close(t.christoffel, [[[0, -h], [-h, -h]], [[h, 0], [0, 0]]], scale)
    # link_wrenches on ArmParams and on the SerialArm agree
    scale_f = scale + 10 * (p["m1"] + p["m2"]) * (1 + p["g"])
    for old_w, new_w in zip(
        link_wrenches(a, q, qd, qdd), link_wrenches(arm, q, qd, qdd), strict=True
    ):
        for name in (
            "p_joint",
            "p_end",
            "p_com",
            "omega",
            "omega_dot",
            "v_dot_com",
            "f_in",
            "n_in",
            "f_out",
            "n_out",
            "weight",
            "inertial_force",
            "inertial_torque",
        ):
            _close(getattr(new_w, name), getattr(old_w, name), scale_f)
        assert math.isclose(new_w.tau, old_w.n_in[2], rel_tol=TOL, abs_tol=TOL * scale_f)


def _random_spatial(seed: int, n: int) -> tuple[list[dict], np.ndarray, SerialArm]:
    rng = np.random.default_rng(seed)
    spec = random_link_specs(rng, n)
    gravity = np.array([0.0, 0.0, -9.81])
    return spec, gravity, _arm_from_spec(spec, gravity)


state = st.lists(st.floats(-3.0, 3.0), min_size=6, max_size=6)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 6), state, state, state)
def test_properties_of_spatial_arms(seed, n, q, qd, qdd) -> None:
    """H symmetric positive-definite, Hdot - 2C skew, split adds up, energy balance."""
    spec, gravity, arm = _random_spatial(seed, n)
    q, qd, qdd = (np.array(x[:n]) for x in (q, qd, qdd))
    t = term_split(arm, q, qd, qdd)
    scale = 1.0 + np.abs(t.total).max()
    # the five groups add up to the Newton-Euler torque
    _close(sum(t.groups().values()), t.total, scale)
    _close(t.H @ qdd + t.C + t.G, t.total, scale)
    np.testing.assert_allclose(t.H, t.H.T, atol=1e-12 * scale)
    assert np.linalg.eigvalsh(t.H).min() > 0.0
    np.testing.assert_allclose(t.christoffel, np.swapaxes(t.christoffel, -1, -2), atol=1e-12)
    # Hdot - 2C is skew-symmetric, with C_ij = sum_k h_ijk qd_k and Hdot by central differences
    eps = 1e-6
    H_plus = term_split(arm, q + eps * qd, qd, qdd).H
    H_minus = term_split(arm, q - eps * qd, qd, qdd).H
    Hdot = (H_plus - H_minus) / (2 * eps)
    C_mat = np.einsum("ijk,k->ij", t.christoffel, qd)
    Nm = Hdot - 2 * C_mat
    np.testing.assert_allclose(Nm + Nm.T, 0.0, atol=1e-6 * (1 + np.abs(Hdot).max()))

    # energy balance: d/dt (T + V) = qd . tau along the motion, T and V from the geometry
    def E(x, v):
        return kinetic_and_potential(spec, gravity, x, v)

    dE = (E(q + eps * qd, qd + eps * qdd) - E(q - eps * qd, qd - eps * qdd)) / (2 * eps)
    assert math.isclose(float(qd @ t.total), dE, rel_tol=1e-5, abs_tol=1e-5 * (1 + abs(dE)))


@settings(max_examples=40, deadline=None)
@given(planar_arms(), st.data())
def test_properties_of_planar_arms(arm_args, data) -> None:
    arm = SerialArm.planar(**arm_args)
    n = arm.n
    vec = st.lists(st.floats(-3.0, 3.0), min_size=n, max_size=n)
    q, qd, qdd = (np.array(data.draw(vec)) for _ in range(3))
    t = term_split(arm, q, qd, qdd)
    scale = 1.0 + np.abs(t.total).max()
    _close(sum(t.groups().values()), t.total, scale)
    assert np.linalg.eigvalsh(t.H).min() > 0.0
    # each link's diagram balances
    for w in link_wrenches(arm, q, qd, qdd):
        atol = 1e-9 * (scale + 10 * sum(arm_args["m"]) * (1 + arm_args["g"]))
        np.testing.assert_allclose(w.force_residual(), 0.0, atol=atol)
        np.testing.assert_allclose(w.moment_residual(), 0.0, atol=atol)
        assert not w.gyroscopic_torque.any() or np.abs(w.gyroscopic_torque).max() < 1e-9


def test_spatial_diagrams_balance_and_show_the_gyroscopic_moment() -> None:
    _spec, _gravity, arm = _random_spatial(5, 3)
    q, qd, qdd = np.array([0.3, -0.2, 0.9]), np.array([2.0, -1.0, 1.5]), np.array([1, 2, 3.0])
    ws = link_wrenches(arm, q, qd, qdd)
    for i, w in enumerate(ws):
        np.testing.assert_allclose(w.force_residual(), 0.0, atol=1e-9)
        np.testing.assert_allclose(w.moment_residual(), 0.0, atol=1e-9)
        if i + 1 < len(ws):  # action and reaction
            np.testing.assert_array_equal(w.f_out, -ws[i + 1].f_in)
            np.testing.assert_array_equal(w.n_out, -ws[i + 1].n_in)
    # a spinning, tilted body has a gyroscopic moment -omega x (I omega)
    w = ws[-1]
    assert np.abs(w.gyroscopic_torque).max() > 1e-3
    assert not w.f_out.any() and not w.n_out.any()


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"m": [1.0, -1.0]}, "m2"),
        ({"l": [1.0, 0.0]}, "l2"),
        ({"lc": [0.5, 2.0]}, "lc2"),
        ({"I": [0.1, -0.1]}, "I2"),
        ({"g": -1.0}, "g"),
        ({"m": [1.0] * 7, "l": [1.0] * 7, "lc": [0.5] * 7, "I": [0.1] * 7}, "m must have 1 to 6"),
        ({"l": [1.0]}, "l must have 2"),
        ({"m": "12"}, "m must be a sequence"),
    ],
)
def test_planar_inputs_are_validated(kwargs, field) -> None:
    args = {"m": [1.0, 1.0], "l": [1.0, 1.0], "lc": [0.5, 0.5], "I": [0.1, 0.1], "g": 9.81}
    args.update(kwargs)
    with pytest.raises(ValueError, match=field):
        SerialArm.planar(**args)


def test_links_and_states_are_validated() -> None:
    base = {
        "name": "b",
        "joint": "j",
        "joint_type": "revolute",
        "origin": np.eye(4),
        "axis": [0, 0, 1],
        "mass": 1.0,
        "com": [0, 0, 0],
        "inertia": np.eye(3),
    }
    Link(**base)
    for change, message in [
        ({"joint_type": "ball"}, "joint type"),
        ({"axis": [0, 0, 0]}, "axis must be a non-zero"),
        ({"mass": 0.0}, "mass must be > 0"),
        ({"inertia": np.diag([1.0, 1.0, 3.0])}, "triangle inequality"),
        ({"inertia": np.diag([1.0, -1.0, 1.0])}, "negative principal moment"),
        ({"inertia": [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]}, "symmetric"),
        ({"origin": np.diag([1.0, 2.0, 1.0, 1.0])}, "origin must hold a rotation"),
        ({"com": [0, np.nan, 0]}, "com contains a non-finite"),
        ({"lower": 1.0, "upper": -1.0}, "lower <= upper"),
    ]:
        with pytest.raises(ValueError, match=message):
            Link(**{**base, **change})
    arm = SerialArm.planar([1.0, 1.0, 1.0], [1.0] * 3, [0.5] * 3, [0.1] * 3)
    with pytest.raises(ValueError, match="qd must have shape"):
        term_split(arm, [0.0] * 3, [0.0] * 2, [0.0] * 3)
    with pytest.raises(ValueError, match="q contains a non-finite"):
        term_split(arm, [0.0, np.inf, 0.0], [0.0] * 3, [0.0] * 3)
    # float64 vectors take a shorter check; it still names the argument
    for bad in ("q", "qd", "qdd"):
        values = {"q": np.zeros(3), "qd": np.zeros(3), "qdd": np.zeros(3)}
        values[bad] = np.array([0.0, np.nan, 1.0])
        with pytest.raises(ValueError, match=f"^{bad} contains a non-finite"):
            term_split(arm, **values)
    # finite values whose sum overflows are accepted (the short check only defers)
    huge = np.array([1e308, 1e308, 0.0])
    assert term_split(arm, np.zeros(3), huge * 0.0, huge).total.shape == (3,)
    with pytest.raises(ValueError, match="link_wrenches takes one state"):
        link_wrenches(arm, np.zeros((2, 3)), np.zeros(3), np.zeros(3))
    with pytest.raises(TypeError):
        term_split("arm", [0.0], [0.0], [0.0])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="split_with_wrenches takes one state"):
        split_with_wrenches(arm, np.zeros((2, 3)), np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match=r"^qdd contains a non-finite"):
        split_with_wrenches(arm, np.zeros(3), np.zeros(3), [0.0, np.nan, 0.0])


def test_loading_robots_and_splitting_never_imports_viser() -> None:
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from app.physics import term_split\n"
        "from app.robots import load_robot\n"
        "arm = load_robot('scara')\n"
        "term_split(arm, [0.1] * arm.n, [0.2] * arm.n, [0.3] * arm.n)\n"
        "print('viser' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_description_for_the_app() -> None:
    arm = SerialArm.planar([2.0, 1.5, 1.0], [0.8, 0.6, 0.4], [0.4, 0.3, 0.2], [0.1, 0.05, 0.01])
    d = arm.describe()
    assert d["n"] == 3 and [j["name"] for j in d["joints"]] == ["joint1", "joint2", "joint3"]
    assert d["gravity"] == [0.0, -9.81, 0.0] and d["links"][2]["mass"] == 1.0
    assert arm.arm_params() is None
    two = SerialArm.from_arm_params(ArmParams.default())
    assert two.arm_params() == ArmParams.default()
    moon = arm.with_gravity((0.0, -1.62, 0.0))
    t = term_split(moon, [0.0] * 3, [0.0] * 3, [0.0] * 3)
    earth = term_split(arm, [0.0] * 3, [0.0] * 3, [0.0] * 3)
    np.testing.assert_allclose(t.G, earth.G * 1.62 / 9.81, rtol=1e-12)
