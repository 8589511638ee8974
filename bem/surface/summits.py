"""Summits of a height map for the asperity model (physics.md §8): local maxima over the 8 neighbours, the
radius from the mean curvature there, ``R = -2/(h_xx + h_yy)``, and the height from the map.

Frame: :mod:`bem.conventions` (array axis 0 = ``x``, pixel ``(i, j)`` centred at ``(i d, j d)``, ``d`` =
pixel); heights point toward the elastomer, so a summit is a maximum. Curvatures are the three-point second
differences (``O(d^2)``). A summit is a pixel strictly higher than each of its 8 neighbours (plateaus have
none); on a free map the edge pixels, which lack neighbours, are not candidates; on a periodic map the
neighbours wrap. Summits with ``h_xx + h_yy >= 0`` (no finite positive radius) are dropped.

``refine`` (default) places each summit at the vertex of the separable quadratic through the summit and its
four side neighbours, ``x = i d - d (h_+ - h_-)/(2 (h_+ - 2 h_0 + h_-))`` (same in y), and takes the height of
that quadratic there: exact for a paraboloid, ``O(d^2)`` for a sphere. Without it the centre is the pixel
centre and the height the pixel's. Density and radii depend on the sampling interval (Greenwood): a summit
model is a model, to be compared with the full-map solution.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Summits:
    """``centres`` (n, 2) (length), ``radii`` (n,) (length), ``heights`` (n,) (length, the map's datum),
    ``pixels`` (n, 2) (the summit pixels' indices), ``area`` of the map (length^2)."""

    centres: np.ndarray
    radii: np.ndarray
    heights: np.ndarray
    pixels: np.ndarray
    area: float

    @property
    def count(self) -> int:
        return int(self.radii.size)

    @property
    def density(self) -> float:
        """Summits per unit area (1/length^2)."""
        return self.count / self.area


def find_summits(heights: np.ndarray, pixel: float, periodic: bool, refine: bool = True) -> Summits:
    """Summits of ``heights`` ((nx, ny), length) on square pixels of side ``pixel`` (length); ``periodic``:
    the map is one period (neighbours wrap), else a free map (edge pixels excluded). Module docstring."""
    h = np.asarray(heights, dtype=float)
    if h.ndim != 2 or min(h.shape) < 3:
        raise ValueError(f"heights: shape {h.shape} — a 2-D map of at least 3 x 3 pixels is required")
    if not np.all(np.isfinite(h)):
        raise ValueError("heights: NaN or infinite pixels (fill or crop them first)")
    if not (np.isfinite(pixel) and pixel > 0.0):
        raise ValueError(f"pixel = {pixel!r}: must be finite and > 0 (length per pixel)")
    nx, ny = h.shape
    hp = np.pad(h, 1, mode="wrap" if periodic else "edge")
    core = hp[1:-1, 1:-1]
    peak = np.ones(h.shape, dtype=bool)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di or dj:
                peak &= core > hp[1 + di : 1 + di + nx, 1 + dj : 1 + dj + ny]
    if not periodic:
        peak[[0, -1], :] = False
        peak[:, [0, -1]] = False
    i, j = np.nonzero(peak)
    xm, xp = hp[i, j + 1], hp[i + 2, j + 1]
    ym, yp = hp[i + 1, j], hp[i + 1, j + 2]
    h0 = h[i, j]
    cxx = xp - 2 * h0 + xm
    cyy = yp - 2 * h0 + ym
    lap = (cxx + cyy) / pixel**2
    keep = lap < 0
    i, j, h0, cxx, cyy, lap = i[keep], j[keep], h0[keep], cxx[keep], cyy[keep], lap[keep]
    xm, xp, ym, yp = xm[keep], xp[keep], ym[keep], yp[keep]
    x = i * pixel
    y = j * pixel
    z = h0.copy()
    if refine:
        # strict maximum: cxx, cyy < 0, so the vertex offsets lie within half a pixel
        sx = -(xp - xm) / (2 * cxx)
        sy = -(yp - ym) / (2 * cyy)
        x = x + sx * pixel
        y = y + sy * pixel
        z = h0 - (xp - xm) ** 2 / (8 * cxx) - (yp - ym) ** 2 / (8 * cyy)
    return Summits(
        centres=np.column_stack([x, y]),
        radii=-2.0 / lap,
        heights=z,
        pixels=np.column_stack([i, j]),
        area=float(nx * ny * pixel**2),
    )
