"""Elastomer layer of finite thickness on a rigid base, bonded or frictionless (physics.md §9): the surface
compliance factor, the cell influence tables on the BEM lattice, and the subsurface stress field.

Frame and signs: :mod:`bem.conventions` (depth ``z`` into the body, tension positive, displacement positive
into the body). The layer occupies ``0 <= z <= t``; the rigid base is at ``z = t``.
"""

from bem.layer.compliance import (
    BASES,
    compliance_factor,
    compliance_factor_minus_one,
    compliance_over_kt,
    thin_slope,
)
from bem.layer.kernel import layer_influence_at, layer_influence_table, layer_influence_table_strided
from bem.layer.periodic import layer_periodic_compliance
from bem.layer.radial import correction_cutoff, layer_correction_kernel, layer_point_kernel
from bem.layer.stress import layer_mode_fields, layer_stress_on_grid, layer_von_mises, mode_coefficients

__all__ = [
    "BASES",
    "compliance_factor",
    "compliance_factor_minus_one",
    "compliance_over_kt",
    "correction_cutoff",
    "layer_correction_kernel",
    "layer_influence_at",
    "layer_influence_table",
    "layer_influence_table_strided",
    "layer_mode_fields",
    "layer_periodic_compliance",
    "layer_point_kernel",
    "layer_stress_on_grid",
    "layer_von_mises",
    "mode_coefficients",
    "thin_slope",
]
