"""Height and slope statistics of a height map (the ``surface`` block of summary.json).

Slopes are finite differences on the pixel grid, in two forms:

* :func:`rms_slope` -- differences between neighbouring pixels, ``(h[i+1, j] - h[i, j]) / dx`` and the same
  along ``y``: the exact slope of the map's piecewise-linear interpolant along each axis (second-order
  accurate at the midpoints between pixels). ``rms = sqrt(<(dh/dx)^2> + <(dh/dy)^2>)``, each mean over its
  ``(nx - 1) ny`` or ``nx (ny - 1)`` differences (``+ 1`` each on a periodic map, wrapping round). This is
  SurfaceTopography's ``rms_gradient`` and the figure instrument software reports.
* :func:`rms_slope_central` -- central differences ``(h[i+1, j] - h[i-1, j]) / (2 dx)`` at the interior
  pixels (all pixels on a periodic map), second-order accurate at the pixels. A central difference does
  not see the shortest wavelength on the grid (two pixels; its transfer function is ``sin(q dx) / dx``
  instead of ``q``), so on a rough measured map it is markedly smaller than :func:`rms_slope`.
"""

from __future__ import annotations

import numpy as np


def rms_height(heights: np.ndarray) -> float:
    """Root-mean-square height about the mean (length): ``sqrt(<(h - <h>)^2>)`` over all pixels."""
    h = np.asarray(heights, dtype=np.float64)
    return float(np.sqrt(_mean_square(h - h.mean())))


def _mean_square(d: np.ndarray) -> float:
    """``<d^2>`` of a freshly computed (contiguous) difference array, by one dot product."""
    flat = d.reshape(-1)
    return float(np.dot(flat, flat)) / flat.size


def rms_slope(heights: np.ndarray, pixel_size: tuple[float, float], periodic: bool = False) -> float:
    """Root-mean-square slope from differences between neighbouring pixels (dimensionless).

    Parameters
    ----------
    heights
        ``[ix, iy]`` heights (length).
    pixel_size
        ``(dx, dy)`` (length, same unit as ``heights``).
    periodic
        The map is one period: the differences wrap round (``h[0] - h[n-1]`` counts too).
    """
    h = np.asarray(heights, dtype=np.float64)
    dx, dy = pixel_size
    if periodic:
        mx = _mean_square(np.roll(h, -1, axis=0) - h)
        my = _mean_square(np.roll(h, -1, axis=1) - h)
    else:
        mx = _mean_square(h[1:, :] - h[:-1, :])
        my = _mean_square(h[:, 1:] - h[:, :-1])
    return float(np.sqrt(mx / dx**2 + my / dy**2))


def rms_slope_central(heights: np.ndarray, pixel_size: tuple[float, float], periodic: bool = False) -> float:
    """Root-mean-square slope ``sqrt(<|grad h|^2>)`` from central differences (dimensionless).

    Mean over the interior pixels ``1 <= i <= nx - 2``, ``1 <= j <= ny - 2`` (all pixels when ``periodic``).
    Parameters as :func:`rms_slope`.
    """
    h = np.asarray(heights, dtype=np.float64)
    dx, dy = pixel_size
    if periodic:
        mx = _mean_square(np.roll(h, -1, axis=0) - np.roll(h, 1, axis=0))
        my = _mean_square(np.roll(h, -1, axis=1) - np.roll(h, 1, axis=1))
    else:
        mx = _mean_square(h[2:, 1:-1] - h[:-2, 1:-1])
        my = _mean_square(h[1:-1, 2:] - h[1:-1, :-2])
    return float(np.sqrt(mx / (2 * dx) ** 2 + my / (2 * dy) ** 2))
