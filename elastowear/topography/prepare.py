"""Preparing a height map for the contact solver: units, scale, missing data, detrending, sliding frame,
grid.

The steps, in this order (each one's choice and effect is recorded in the report):

1. ``missing = "refuse"`` refuses a map with pixels without data before any work.
2. Units: a file that carries units is converted to the scene's ``length_unit`` (required for it: no
   silent guess); a file without units is taken in scene units. ``pixel_size`` (scene units) is required
   where the file carries no physical size, and refused where it does (no silent override).
3. ``height_scale`` multiplies the heights.
4. ``missing = "crop"``: the largest axis-aligned rectangle of valid pixels
   (:func:`~elastowear.topography.missing.largest_valid_rectangle`).
5. ``detrend``: least squares over the pixels with data (:mod:`~elastowear.topography.detrend`).
6. ``missing = "fill"``: harmonic fill of the pixels without data
   (:func:`~elastowear.topography.missing.harmonic_fill`), after detrending, so that the fitted form is
   taken from measured pixels only.
7. ``sliding_angle`` (or non-square pixels): rotation onto square pixels in the sliding frame, cubic
   spline (:func:`~elastowear.topography.resample.rotate`); the side is the smaller of ``dx``, ``dy``.
   A periodic map must have square pixels and cannot be rotated (its period would change).
8. ``mesh.refine`` / ``mesh.coarsen``.
9. Statistics (:mod:`~elastowear.topography.statistics`) of the final map.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from elastowear.topography import read, statistics
from elastowear.topography.detrend import DETREND_TERMS, detrend
from elastowear.topography.errors import SurfaceError
from elastowear.topography.heightmap import HeightMap
from elastowear.topography.missing import harmonic_fill, largest_valid_rectangle
from elastowear.topography.resample import SPLINE_ORDER, coarsen, refine, rotate
from elastowear.topography.units import SCENE_UNITS, canonical_unit, unit_factor

#: Rules for pixels without data.
MISSING_RULES = ("refuse", "fill", "crop")
#: Relative difference of ``dx`` and ``dy`` below which pixels count as square.
SQUARE_RTOL = 1e-9


@dataclass(frozen=True)
class PreparedSurface:
    """A rigid rough surface ready for the contact solver, in scene length units.

    Attributes
    ----------
    heights
        ``[ix, iy]`` heights (scene length), x the sliding direction; no missing pixels. Heights point
        toward the elastomer (the highest point touches first).
    pixel_size
        Side of the square pixels (scene length).
    periodic
        ``True``: the map is one period in x and y; ``False``: an isolated patch.
    model
        ``"full"`` or ``"summits"`` (``[surface] model``).
    report
        The ``surface`` block of summary.json: what was read and done, and the statistics.
    """

    heights: np.ndarray
    pixel_size: float
    periodic: bool
    model: str
    report: dict[str, Any] = field(default_factory=dict)

    @property
    def pixels(self) -> tuple[int, int]:
        """Grid points ``(nx, ny)``."""
        return (int(self.heights.shape[0]), int(self.heights.shape[1]))

    @property
    def size(self) -> tuple[float, float]:
        """Physical size ``(nx h, ny h)`` (scene length)."""
        return (self.pixels[0] * self.pixel_size, self.pixels[1] * self.pixel_size)


def surface_statistics(heights: np.ndarray, pixel_size: float, periodic: bool) -> dict[str, float]:
    """``rms_height`` (length), ``rms_slope`` (neighbour differences) and ``rms_slope_central`` of a map
    with square pixels (:mod:`elastowear.topography.statistics`)."""
    px = (pixel_size, pixel_size)
    return {
        "rms_height": statistics.rms_height(heights),
        "rms_slope": statistics.rms_slope(heights, px, periodic),
        "rms_slope_central": statistics.rms_slope_central(heights, px, periodic),
    }


def to_scene_units(hm: HeightMap, length_unit: str | None, pixel_size: float | None) -> HeightMap:
    """The map with heights and pixel size in scene length units (step 2 of the module docstring).

    Parameters
    ----------
    hm
        The map as read.
    length_unit
        What one scene length unit is (``"m"``, ``"mm"``, ``"um"``/``"µm"``, ``"nm"``), or ``None``.
    pixel_size
        Scene length per pixel, for a file without a physical size; else ``None``.
    """
    factor = 1.0
    unit = None
    if hm.unit is not None:
        if length_unit is None:
            raise SurfaceError(
                f"surface.length_unit is required: {hm.provenance.get('file')!r} gives "
                f"lengths in {hm.unit!r}; say what one scene length unit is "
                f"({', '.join(SCENE_UNITS)})"
            )
        unit = canonical_unit(length_unit, "surface.length_unit")
        factor = unit_factor(hm.unit, unit)
    elif length_unit is not None:
        unit = canonical_unit(length_unit, "surface.length_unit")
    if hm.pixel_size is None:
        if pixel_size is None:
            raise SurfaceError(
                f"surface.pixel_size is required: {hm.provenance.get('file')!r} carries no "
                "physical size; give the scene length per pixel"
            )
        px = (float(pixel_size), float(pixel_size))
    else:
        if pixel_size is not None:
            raise SurfaceError(
                f"surface.pixel_size = {pixel_size}: {hm.provenance.get('file')!r} carries "
                f"its own pixel size ({hm.pixel_size[0]:.6g} x {hm.pixel_size[1]:.6g} "
                f"{hm.unit or 'scene units'}); remove the key"
            )
        px = (hm.pixel_size[0] * factor, hm.pixel_size[1] * factor)
    heights = hm.heights * factor if factor != 1.0 else hm.heights
    return HeightMap(
        heights=heights,
        pixel_size=px,
        unit=unit,
        mask=hm.mask,
        provenance={**hm.provenance, "file_unit": hm.unit, "unit_factor": factor},
    )


def prepare(
    hm: HeightMap,
    *,
    length_unit: str | None = None,
    pixel_size: float | None = None,
    height_scale: float = 1.0,
    detrend_mode: str = "plane",
    missing: str = "refuse",
    periodic: bool = False,
    sliding_angle: float = 0.0,
    refine_by: int = 1,
    coarsen_by: int = 1,
    model: str = "full",
) -> PreparedSurface:
    """Prepare a map as read for the solver (steps of the module docstring).

    Parameters
    ----------
    hm
        The map as read (:func:`~elastowear.topography.read.read_height_map`).
    length_unit, pixel_size
        See :func:`to_scene_units`.
    height_scale
        Factor on the heights after conversion (dimensionless).
    detrend_mode
        ``"none"`` | ``"mean"`` | ``"plane"`` | ``"curvature"``.
    missing
        ``"refuse"`` | ``"fill"`` | ``"crop"``.
    periodic
        The map is one period (then ``sliding_angle`` must be 0).
    sliding_angle
        Degrees from the file's x axis to the sliding direction.
    refine_by, coarsen_by
        ``mesh.refine`` and ``mesh.coarsen`` (at most one above 1).
    model
        ``"full"`` | ``"summits"``, passed through.

    Returns
    -------
    PreparedSurface
    """
    _check_options(detrend_mode, missing, periodic, sliding_angle, refine_by, coarsen_by)
    check_refined_memory(hm.pixels, refine_by)
    n_missing = hm.missing_count
    if n_missing and missing == "refuse":
        raise SurfaceError(
            f"surface.missing = 'refuse': {hm.provenance.get('file')!r} has {n_missing} of "
            f"{hm.heights.size} pixels without data; choose 'fill' or 'crop'"
        )
    scene = to_scene_units(hm, length_unit, pixel_size)
    heights, mask = scene.heights, scene.mask
    assert scene.pixel_size is not None  # set by to_scene_units
    px: tuple[float, float] = scene.pixel_size
    if height_scale != 1.0:
        heights = heights * height_scale
    report: dict[str, Any] = {
        **{k: v for k, v in scene.provenance.items() if k != "bytes"},
        "length_unit": scene.unit,
        "height_scale": height_scale,
        "pixel_size_read": [px[0], px[1]],
        "missing": missing,
        "missing_count": n_missing,
    }
    if missing == "crop" and n_missing:
        sx, sy = largest_valid_rectangle(mask)
        heights, mask = heights[sx, sy], mask[sx, sy]
        report["crop"] = [[sx.start, sx.stop], [sy.start, sy.stop]]
        if min(heights.shape) < 2:
            raise SurfaceError(
                f"surface.missing = 'crop': the largest rectangle of valid pixels is "
                f"{heights.shape[0]} x {heights.shape[1]}; it needs at least 2 x 2"
            )
    heights, coef = detrend(heights, mask, detrend_mode)
    report["detrend"] = detrend_mode
    report["detrend_coefficients"] = dict(zip(_term_names(detrend_mode), coef, strict=True))
    if mask.any():
        heights = harmonic_fill(heights, mask, periodic)
    square = abs(px[0] - px[1]) <= SQUARE_RTOL * max(px)
    if periodic and not square:
        raise SurfaceError(
            f"surface.periodic = true: the map's pixels are {px[0]:.6g} x {px[1]:.6g}; "
            "resampling them to square pixels would change the period; give square pixels"
        )
    if sliding_angle != 0.0 or not square:
        heights, pixel = rotate(heights, px, sliding_angle)
        report["interpolation"] = f"cubic spline (order {SPLINE_ORDER})"
    else:
        pixel = px[0]
    report["sliding_angle"] = sliding_angle
    if refine_by > 1:
        heights = refine(heights, refine_by, periodic)
        pixel /= refine_by
    if coarsen_by > 1:
        heights, dropped = coarsen(heights, coarsen_by, periodic)
        pixel *= coarsen_by
        report["coarsen_dropped"] = list(dropped)
    report.update(
        {
            "refine": refine_by,
            "coarsen": coarsen_by,
            "periodic": periodic,
            "pixels": [int(heights.shape[0]), int(heights.shape[1])],
            "pixel_size": pixel,
            "size": [heights.shape[0] * pixel, heights.shape[1] * pixel],
        }
    )
    report.update(surface_statistics(heights, pixel, periodic))
    return PreparedSurface(heights=heights, pixel_size=pixel, periodic=periodic, model=model, report=report)


def check_refined_memory(pixels: tuple[int, int], refine_by: int) -> None:
    """Refuse ``mesh.refine`` where the refined grid's working memory exceeds ``read.MAX_MAP_BYTES``."""
    fine = (pixels[0] * refine_by, pixels[1] * refine_by)
    if refine_by > 1 and read.map_bytes(fine) > read.MAX_MAP_BYTES:
        raise SurfaceError(
            f"mesh.refine = {refine_by}: the refined {fine[0]} x {fine[1]} map needs about "
            f"{read.map_bytes(fine)} bytes, more than the limit of {read.MAX_MAP_BYTES} bytes"
        )


def _term_names(mode: str) -> list[str]:
    names = {(0, 0): "1", (1, 0): "x", (0, 1): "y", (2, 0): "x^2", (1, 1): "xy", (0, 2): "y^2"}
    return [names[t] for t in DETREND_TERMS[mode]]


def _check_options(
    detrend_mode: str, missing: str, periodic: bool, sliding_angle: float, refine_by: int, coarsen_by: int
) -> None:
    if detrend_mode not in DETREND_TERMS:
        raise SurfaceError(
            f"surface.detrend = {detrend_mode!r}: allowed: {', '.join(map(repr, DETREND_TERMS))}"
        )
    if missing not in MISSING_RULES:
        raise SurfaceError(f"surface.missing = {missing!r}: allowed: {', '.join(map(repr, MISSING_RULES))}")
    if not math.isfinite(sliding_angle):
        raise SurfaceError(f"surface.sliding_angle = {sliding_angle}: a finite number of degrees")
    if periodic and sliding_angle != 0.0:
        raise SurfaceError(
            f"surface.sliding_angle = {sliding_angle}: a periodic map cannot be rotated (the "
            "rotated map is not periodic); give 0 or periodic = false"
        )
    for key, k in (("mesh.refine", refine_by), ("mesh.coarsen", coarsen_by)):
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or k < 1:
            raise SurfaceError(f"{key} = {k!r}: a whole number >= 1")
    if refine_by > 1 and coarsen_by > 1:
        raise SurfaceError(
            f"mesh.refine = {refine_by}, mesh.coarsen = {coarsen_by}: give at most one of them"
        )
