"""Subsurface stresses of the BEM pressure (physics.md §5): Boussinesq field of piecewise-constant pressure
patches on one lattice, by direct summation or FFT, and the derived reduced-stress quantities.

Frame and signs: :mod:`bem.conventions` (``x`` sliding direction, depth ``z >= 0`` into the body, tension
positive so ``sigma_zz = -p`` on the loaded surface). Stress arrays have a last axis of 6 components in the
order ``(xx, yy, zz, xy, yz, zx)``, in the unit of the pressure; they depend on ``nu`` only, not on ``E``.
"""

from bem.stress.cell_stress import cell_stress
from bem.stress.derived import (
    ProfilePeak,
    ReducedStressProfile,
    SurfaceTension,
    default_depths,
    principal_stresses,
    reduced_stress_profile,
    refine_profile_peak,
    surface_edge_tension,
    von_mises,
)
from bem.stress.evaluate import merge_patches, stress_at_points, stress_on_plane, stress_on_xz_plane

__all__ = [
    "ProfilePeak",
    "ReducedStressProfile",
    "SurfaceTension",
    "cell_stress",
    "default_depths",
    "merge_patches",
    "principal_stresses",
    "reduced_stress_profile",
    "refine_profile_peak",
    "stress_at_points",
    "stress_on_plane",
    "stress_on_xz_plane",
    "surface_edge_tension",
    "von_mises",
]
