"""Independent scikit-fem reference for elastic single-asperity indentation (imports nothing from bem/wear).

Axisymmetric P2 (or mixed P2/P1) finite elements on a graded, truncated half-space with Boussinesq
displacements on the truncation boundary; frictionless unilateral contact with a rigid paraboloid (or
sphere) through a P1 Lagrange multiplier, force controlled. Depth is positive downward, tension positive.
"""

from .hertz_reference import HertzReference
from .output import write_outputs
from .solver import ContactNotConverged, FemResult, solve_indentation, solve_traction

__all__ = [
    "ContactNotConverged",
    "FemResult",
    "HertzReference",
    "solve_indentation",
    "solve_traction",
    "write_outputs",
]
