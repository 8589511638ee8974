"""Height maps of rigid rough counter-surfaces for the ``[surface]`` scene section: reading the files users
measure (:mod:`.read`), preparing them for the solver (:mod:`.prepare`: units, detrending, missing data,
sliding frame, grid) and synthesising self-affine surfaces (:mod:`.synthetic`). :func:`load_surface` does
all of it for one ``[surface]`` table.

Index order of every map is ``[ix, iy]`` (:mod:`bem.conventions`); lengths in the unit each function states.
"""

from elastowear.topography.detrend import DETREND_TERMS, detrend
from elastowear.topography.errors import SurfaceError
from elastowear.topography.heightmap import HeightMap
from elastowear.topography.missing import harmonic_fill, largest_valid_rectangle
from elastowear.topography.prepare import (
    MISSING_RULES,
    PreparedSurface,
    prepare,
    surface_statistics,
    to_scene_units,
)
from elastowear.topography.read import MAX_FILE_BYTES, MAX_MAP_BYTES, check_file, read_height_map
from elastowear.topography.resample import coarsen, inscribed_rectangle, refine, rotate
from elastowear.topography.statistics import rms_height, rms_slope, rms_slope_central
from elastowear.topography.surface import SURFACE_KEYS, SYNTHETIC_KEYS, load_surface, synthetic_spec
from elastowear.topography.synthetic import (
    SyntheticSpec,
    power_spectrum_shape,
    rms_gradient_spectral,
    synthesise,
)
from elastowear.topography.units import METRES_PER_UNIT, SCENE_UNITS, canonical_unit, unit_factor

__all__ = [
    "DETREND_TERMS",
    "MAX_FILE_BYTES",
    "MAX_MAP_BYTES",
    "METRES_PER_UNIT",
    "MISSING_RULES",
    "SCENE_UNITS",
    "SURFACE_KEYS",
    "SYNTHETIC_KEYS",
    "HeightMap",
    "PreparedSurface",
    "SurfaceError",
    "SyntheticSpec",
    "canonical_unit",
    "check_file",
    "coarsen",
    "detrend",
    "harmonic_fill",
    "inscribed_rectangle",
    "largest_valid_rectangle",
    "load_surface",
    "power_spectrum_shape",
    "prepare",
    "read_height_map",
    "refine",
    "rms_gradient_spectral",
    "rms_height",
    "rms_slope",
    "rms_slope_central",
    "rotate",
    "surface_statistics",
    "synthesise",
    "synthetic_spec",
    "to_scene_units",
    "unit_factor",
]
