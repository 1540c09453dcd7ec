"""Pure physics core of Robot Dynamics Lab: serial-arm dynamics by Newton-Euler.

No viser, no I/O, and no sympy or trimesh at import time: the symbolic derivations
(``app.physics.symbolic``, ``app.physics.lagrange``) are imported only where needed,
and the numbers come from kernels generated from them (``app.physics.codegen``).
"""

from app.physics.chain import ChainCoefficients, chain_coefficients, chain_terms
from app.physics.inertia import (
    box_inertia,
    box_inertia_about_corner,
    box_inertia_from_mesh,
    inertia_from_mesh,
    parallel_axis,
    principal_axes,
    rod_inertia_about_center,
    rod_inertia_about_end,
    rotate_inertia,
    solid_cylinder_inertia,
    solid_sphere_inertia,
)
from app.physics.params import ArmParams
from app.physics.serial import Link, SerialArm
from app.physics.simulate import SimulationResult, energy, simulate
from app.physics.split import SplitTerms, term_split
from app.physics.steps import DerivationStep, derivation_steps
from app.physics.terms import TERM_NAMES, TorqueTerms, torque_terms
from app.physics.wrenches import LinkWrench, link_wrenches

__all__ = [
    "TERM_NAMES",
    "ArmParams",
    "ChainCoefficients",
    "DerivationStep",
    "Link",
    "LinkWrench",
    "SerialArm",
    "SimulationResult",
    "SplitTerms",
    "TorqueTerms",
    "box_inertia",
    "box_inertia_about_corner",
    "box_inertia_from_mesh",
    "chain_coefficients",
    "chain_terms",
    "derivation_steps",
    "energy",
    "inertia_from_mesh",
    "link_wrenches",
    "parallel_axis",
    "principal_axes",
    "rod_inertia_about_center",
    "rod_inertia_about_end",
    "rotate_inertia",
    "simulate",
    "solid_cylinder_inertia",
    "solid_sphere_inertia",
    "term_split",
    "torque_terms",
]
