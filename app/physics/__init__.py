"""Pure physics core of Robot Dynamics Lab: 2-DOF planar arm dynamics by Newton-Euler.

No viser, no I/O, and no sympy or trimesh at import time (the symbolic derivation
lives in ``app.physics.symbolic`` and is imported only where it is needed).
"""

from app.physics.params import ArmParams
from app.physics.terms import TERM_NAMES, TorqueTerms, torque_terms
from app.physics.wrenches import LinkWrench, link_wrenches

__all__ = [
    "TERM_NAMES",
    "ArmParams",
    "LinkWrench",
    "TorqueTerms",
    "link_wrenches",
    "torque_terms",
]
