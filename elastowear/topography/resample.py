"""Resampling a height map: rotation into the sliding frame, refinement and coarsening.

* :func:`rotate` turns the map so that its x axis is the sliding direction, on square pixels, and keeps
  the largest axis-aligned rectangle inscribed in the rotated map. Heights at the rotated pixel centres are
  cubic-spline interpolants (``scipy.ndimage.map_coordinates``, ``order=3``): exact at the map's pixel
  centres, error of fourth order in the pixel size for a smooth surface. The spline is fitted to the map
  extended by ``EDGE_PAD`` pixels of odd reflection about its edge pixels (``2 h[0] - h[k]``): that
  extension continues a plane exactly, so a plane rotates to rounding, and keeps the spline's end
  condition (whose influence decays by 0.27 per pixel) away from the map; within a few pixels of the
  edges the error is of lower order (the extension's curvature jumps there). Rotated centres up to half a
  pixel beyond the map's outermost centres are interpolated in that extension.
* :func:`refine` interpolates ``k`` times finer with the same cubic spline (``scipy.ndimage.zoom`` with
  ``grid_mode=True``: pixel areas align, the physical size is kept), on the same odd-reflection extension
  (a periodic map wraps round instead).
* :func:`coarsen` averages blocks of ``k x k`` pixels (the mean height is kept exactly).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from elastowear.topography.errors import SurfaceError

#: Order of the interpolating spline (cubic).
SPLINE_ORDER = 3
#: Pixels of odd-reflection extension around a map before spline interpolation (0.27^24 ~ 1e-14).
EDGE_PAD = 24
#: Tolerance on pixel counts of the inscribed rectangle (rounding of the trigonometry).
_COUNT_EPS = 1e-9


def inscribed_rectangle(width: float, height: float, angle: float) -> tuple[float, float]:
    """Sides of the largest-area axis-aligned rectangle inside a ``width x height`` rectangle rotated by
    ``angle`` (radians) about its centre; both centred at the same point. Lengths in any one unit."""
    sin_a, cos_a = abs(math.sin(angle)), abs(math.cos(angle))
    long_side, short_side = (width, height) if width >= height else (height, width)
    if short_side <= 2.0 * sin_a * cos_a * long_side or abs(sin_a - cos_a) < 1e-12:
        # the short side limits: a half-constrained rectangle touching both long sides
        half = 0.5 * short_side
        wr, hr = (half / sin_a, half / cos_a) if width >= height else (half / cos_a, half / sin_a)
    else:
        cos_2a = cos_a * cos_a - sin_a * sin_a
        wr, hr = (width * cos_a - height * sin_a) / cos_2a, (height * cos_a - width * sin_a) / cos_2a
    return wr, hr


def rotate(
    heights: np.ndarray, pixel_size: tuple[float, float], angle_deg: float
) -> tuple[np.ndarray, float]:
    """The map in the sliding frame, on square pixels.

    Parameters
    ----------
    heights
        ``[ix, iy]`` heights (length), no missing pixels.
    pixel_size
        ``(dx, dy)`` (length).
    angle_deg
        Degrees from the map's x axis to the sliding direction (the x axis of the result), counter-clockwise.

    Returns
    -------
    heights, pixel
        Heights on the largest inscribed axis-aligned rectangle, pixel side ``min(dx, dy)`` (length).
        ``h'(x', y') = h(x' cos a - y' sin a, x' sin a + y' cos a)`` about the map's centre; a rotation by
        a multiple of 90 degrees on square pixels is a permutation of the pixels.
    """
    nx, ny = heights.shape
    dx, dy = pixel_size
    pixel = min(dx, dy)
    a = math.radians(angle_deg)
    wr, hr = inscribed_rectangle(nx * dx, ny * dy, a)
    mx, my = int(math.floor(wr / pixel + _COUNT_EPS)), int(math.floor(hr / pixel + _COUNT_EPS))
    if mx < 2 or my < 2:
        raise SurfaceError(
            f"surface.sliding_angle = {angle_deg}: the rotated map keeps {mx} x {my} pixels; "
            "it needs at least 2 x 2"
        )
    xs = (np.arange(mx) - 0.5 * (mx - 1)) * pixel
    ys = (np.arange(my) - 0.5 * (my - 1)) * pixel
    c, s = math.cos(a), math.sin(a)
    # snap cos/sin of multiples of 90 degrees to exact values so those rotations are pixel permutations
    c, s = (round(c) if abs(c - round(c)) < 1e-12 else c), (round(s) if abs(s - round(s)) < 1e-12 else s)
    xg, yg = xs[:, None], ys[None, :]
    ix = (xg * c - yg * s) / dx + 0.5 * (nx - 1)
    iy = (xg * s + yg * c) / dy + 0.5 * (ny - 1)
    out = ndimage.map_coordinates(
        _extend(heights), [ix + EDGE_PAD, iy + EDGE_PAD], order=SPLINE_ORDER, mode="nearest", prefilter=True
    )
    return out, pixel


def _extend(heights: np.ndarray) -> np.ndarray:
    """The map extended by ``EDGE_PAD`` pixels of odd reflection on every side (a plane continues)."""
    return np.pad(np.asarray(heights, dtype=np.float64), EDGE_PAD, mode="reflect", reflect_type="odd")


def refine(heights: np.ndarray, k: int, periodic: bool = False) -> np.ndarray:
    """Cubic-spline interpolation onto a grid ``k`` times finer in x and y (``(k nx, k ny)`` pixels of
    side ``1/k`` of the original; heights in length)."""
    if k == 1:
        return np.array(heights, dtype=np.float64)
    if periodic:
        return ndimage.zoom(
            np.asarray(heights, dtype=np.float64), k, order=SPLINE_ORDER, mode="grid-wrap", grid_mode=True
        )
    fine = ndimage.zoom(_extend(heights), k, order=SPLINE_ORDER, mode="nearest", grid_mode=True)
    cut = k * EDGE_PAD
    return fine[cut:-cut, cut:-cut]


def coarsen(heights: np.ndarray, k: int, periodic: bool = False) -> tuple[np.ndarray, tuple[int, int]]:
    """Mean of each block of ``k x k`` pixels (heights in length).

    Returns the coarse map and the pixels dropped at the high-index ends of x and y where a side is not a
    multiple of ``k`` (refused on a periodic map, whose period would change).
    """
    nx, ny = heights.shape
    drop = (nx % k, ny % k)
    if k > min(nx, ny):
        raise SurfaceError(f"mesh.coarsen = {k}: more than the map's {nx} x {ny} pixels")
    if periodic and drop != (0, 0):
        raise SurfaceError(f"mesh.coarsen = {k}: a periodic {nx} x {ny} map needs sides divisible by it")
    h = np.asarray(heights, dtype=np.float64)[: nx - drop[0], : ny - drop[1]]
    return h.reshape(nx // k, k, ny // k, k).mean(axis=(1, 3)), drop
