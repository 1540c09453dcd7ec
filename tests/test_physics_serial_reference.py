"""Independent references for the serial-arm tests: Pinocchio models and plain kinematics.

Pinocchio (the ``pin`` package) is a separate implementation of rigid-body dynamics;
the models here are built from the same numbers as a ``SerialArm`` (programmatically or
from the same URDF text), never from ``app.physics`` results.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from hypothesis import strategies as st


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF's rpy: R = Rz(yaw) Ry(pitch) Rx(roll), written out."""
    cr, sr, cp, sp, cy, sy = (
        math.cos(roll),
        math.sin(roll),
        math.cos(pitch),
        math.sin(pitch),
        math.cos(yaw),
        math.sin(yaw),
    )
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def pinocchio_planar(m, l, lc, I, g):  # noqa: E741
    """A planar chain built in Pinocchio: revolute-z joints, link i from joint i along x."""
    model = pin.Model()
    model.gravity.linear = np.array([0.0, -g, 0.0])
    parent = 0
    for i in range(len(m)):
        offset = np.array([l[i - 1] if i else 0.0, 0.0, 0.0])
        j = model.addJoint(parent, pin.JointModelRZ(), pin.SE3(np.eye(3), offset), f"joint{i + 1}")
        inertia = pin.Inertia(m[i], np.array([lc[i], 0.0, 0.0]), np.diag([0.0, I[i], I[i]]))
        model.appendBodyToJoint(j, inertia, pin.SE3.Identity())
        parent = j
    return model, model.createData()


def pinocchio_from_links(spec: list[dict], gravity) -> tuple:
    """A chain from plain dicts: origin (4x4), axis, type, mass, com, inertia."""
    model = pin.Model()
    model.gravity.linear = np.asarray(gravity, dtype=float)
    parent = 0
    for i, s in enumerate(spec):
        axis = np.asarray(s["axis"], dtype=float)
        axis = axis / np.linalg.norm(axis)
        if s["type"] == "prismatic":
            joint = pin.JointModelPrismaticUnaligned(axis)
        else:
            joint = pin.JointModelRevoluteUnaligned(axis)
        T = np.asarray(s["origin"], dtype=float)
        j = model.addJoint(parent, joint, pin.SE3(T[:3, :3], T[:3, 3]), f"j{i}")
        inertia = pin.Inertia(s["mass"], np.asarray(s["com"], float), np.asarray(s["inertia"]))
        model.appendBodyToJoint(j, inertia, pin.SE3.Identity())
        parent = j
    return model, model.createData()


def pinocchio_reference(model, data, q, qd, qdd) -> dict:
    """tau, H, C (vector), G, the Coriolis matrix and h_ijk from Pinocchio alone.

    computeCoriolisMatrix gives the C whose entries are sum_k h_ijk qd_k with the
    Christoffel symbols, so C(q, e_k)[i, j] = h_ijk.
    """
    n = model.nv
    q, qd, qdd = (np.asarray(x, dtype=float) for x in (q, qd, qdd))
    tau = pin.rnea(model, data, q, qd, qdd).copy()
    forces = [(f.linear.copy(), f.angular.copy()) for f in data.f[1:]]
    pin.forwardKinematics(model, data, q)
    rotations = [data.oMi[i].rotation.copy() for i in range(1, n + 1)]
    origins = np.array([data.oMi[i].translation.copy() for i in range(1, n + 1)])
    H = pin.crba(model, data, q).copy()
    H = np.triu(H) + np.triu(H, 1).T
    G = pin.computeGeneralizedGravity(model, data, q).copy()
    C_mat = pin.computeCoriolisMatrix(model, data, q, qd).copy()
    nle = pin.nonLinearEffects(model, data, q, qd).copy()
    h = np.empty((n, n, n))
    for k in range(n):
        h[:, :, k] = pin.computeCoriolisMatrix(model, data, q, np.eye(n)[k])
    return {
        "tau": tau,
        "H": H,
        "G": G,
        "C": nle - G,
        "C_mat": C_mat,
        "h": h,
        "forces": forces,
        "rotations": rotations,
        "origins": origins,
    }


def random_link_specs(rng: np.random.Generator, n: int, prismatic: bool = True) -> list[dict]:
    """Spatial links with rotated origins, tilted axes and full inertia tensors."""
    spec = []
    for i in range(n):
        T = np.eye(4)
        T[:3, :3] = rpy_matrix(*rng.uniform(-math.pi, math.pi, 3))
        T[:3, 3] = rng.uniform(-0.5, 0.5, 3)
        # a principal tensor that obeys the triangle inequality, turned to random axes
        a, b = rng.uniform(0.2, 1.0, 2)
        moments = np.array([a, b, rng.uniform(abs(a - b) + 0.05, a + b)]) * rng.uniform(0.01, 0.3)
        Q = rpy_matrix(*rng.uniform(-math.pi, math.pi, 3))
        spec.append(
            {
                "origin": T,
                "axis": rng.normal(size=3),
                "type": "prismatic" if prismatic and i % 3 == 1 else "revolute",
                "mass": float(rng.uniform(0.2, 4.0)),
                "com": rng.uniform(-0.3, 0.3, 3),
                "inertia": Q @ np.diag(moments) @ Q.T,
            }
        )
    return spec


def kinetic_and_potential(spec: list[dict], gravity, q, qd) -> float:
    """T + V from link poses and a Jacobian built from the geometry (no dynamics).

    omega_k = sum_{j<=k, revolute} b_j qd_j; v_ck = sum_{j<=k} (b_j x (c_k - p_j) or b_j) qd_j.
    """
    T_prev = np.eye(4)
    poses = []
    for s, qi in zip(spec, q, strict=True):
        axis = np.asarray(s["axis"], float) / np.linalg.norm(s["axis"])
        M = np.eye(4)
        if s["type"] == "prismatic":
            M[:3, 3] = axis * qi
        else:
            K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
            M[:3, :3] = np.eye(3) + math.sin(qi) * K + (1 - math.cos(qi)) * K @ K
        T_prev = T_prev @ np.asarray(s["origin"], float) @ M
        poses.append((T_prev.copy(), axis))
    energy = 0.0
    g = np.asarray(gravity, float)
    for k, s in enumerate(spec):
        Tk = poses[k][0]
        c = Tk[:3, :3] @ np.asarray(s["com"], float) + Tk[:3, 3]
        omega = np.zeros(3)
        v = np.zeros(3)
        for j in range(k + 1):
            Tj, axis = poses[j]
            b = Tj[:3, :3] @ axis
            if spec[j]["type"] == "prismatic":
                v += b * qd[j]
            else:
                omega += b * qd[j]
                v += np.cross(b, c - Tj[:3, 3]) * qd[j]
        I_w = Tk[:3, :3] @ np.asarray(s["inertia"]) @ Tk[:3, :3].T
        energy += 0.5 * s["mass"] * v @ v + 0.5 * omega @ I_w @ omega - s["mass"] * g @ c
    return float(energy)


@st.composite
def planar_arms(draw, max_links: int = 6) -> dict:
    n = draw(st.integers(1, max_links))
    m = [draw(st.floats(0.1, 10.0)) for _ in range(n)]
    l = [draw(st.floats(0.1, 2.0)) for _ in range(n)]  # noqa: E741
    lc = [li * draw(st.floats(0.0, 1.0)) for li in l]
    I = [draw(st.floats(1e-3, 1.0)) for _ in range(n)]  # noqa: E741
    g = draw(st.sampled_from([0.0, 9.81, 1.62]))
    return {"m": m, "l": l, "lc": lc, "I": I, "g": g}


def test_pendulum_reference_by_hand() -> None:
    """The Pinocchio builder itself, on a pendulum: tau = (I + m lc^2) qdd + m g lc cos q."""
    m, l, lc, I, g = 1.3, 0.9, 0.35, 0.02, 9.81  # noqa: E741
    model, data = pinocchio_planar([m], [l], [lc], [I], g)
    ref = pinocchio_reference(model, data, [0.4], [1.5], [2.5])
    assert math.isclose(ref["tau"][0], (I + m * lc**2) * 2.5 + m * g * lc * math.cos(0.4))
    # T + V of the same pendulum from the geometry helper
    spec = [
        {
            "origin": np.eye(4),
            "axis": [0, 0, 1],
            "type": "revolute",
            "mass": m,
            "com": [lc, 0, 0],
            "inertia": np.diag([0.0, I, I]),
        }
    ]
    E = kinetic_and_potential(spec, [0, -g, 0], [0.4], [1.5])
    expected = 0.5 * (I + m * lc**2) * 1.5**2 + m * g * lc * math.sin(0.4)
    assert math.isclose(E, expected, rel_tol=1e-12)
