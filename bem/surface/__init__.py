"""Contact, stress and summits of a rigid height map sliding over the viscoelastic half-space
(physics.md §3, §8). Frame and signs: :mod:`bem.conventions` (array axis 0 = sliding direction ``x``)."""

from bem.surface.operator import (
    SurfaceOperator,
    continuous_multiplier,
    periodic_symbol,
    sliding_factors,
    surface_operator,
)
from bem.surface.solver import (
    MapContactError,
    MapContactSolution,
    complementarity_residual,
    contact_patches,
    slope_x,
    solve_map_contact,
)

__all__ = [
    "MapContactError",
    "MapContactSolution",
    "SurfaceOperator",
    "complementarity_residual",
    "contact_patches",
    "continuous_multiplier",
    "periodic_symbol",
    "sliding_factors",
    "slope_x",
    "solve_map_contact",
    "surface_operator",
]
