"""Contact radius below the mesh resolution from the pressure's square-root edge.

At a smooth contact edge (a sphere on a half-space or on a layer, frictionless) the pressure vanishes like
``sqrt(a - r)``, so ``p^2`` is a smooth function of ``r`` through the edge (for Hertz linear in ``r^2``).
The contact multiplier on the surface vertices oscillates from vertex to vertex near the edge (by up to
0.08 p0 on the last vertices of a Hertz contact at 16 elements per radius), so the mean of each pair of
neighbouring vertices, at their midpoint, is fitted: a least-squares polynomial of degree 2 in ``r^2``
through ``p^2`` on a band inside the edge, its root nearest the last contact vertex is the radius
(degree 1 where the quadratic has no real root).
Lengths and stresses in any consistent units.
"""

from __future__ import annotations

import numpy as np

#: The band: midpoints with ``r_lo < r < a0 - BAND_SKIP h`` (``a0`` the last contact vertex, ``h`` the
#: element size there), ``r_lo = min(BAND_INNER a0, a0 - (BAND_SKIP + BAND_MIN) h)``: the last elements,
#: whose multiplier carries the edge's oscillation, are left out, and a coarse mesh keeps BAND_MIN pairs.
BAND_INNER = 0.5
BAND_SKIP = 3.0
BAND_MIN = 6


def pressure_edge_radius(r: np.ndarray, p: np.ndarray, bracket: tuple[float, float]) -> float:
    """Contact radius (length) from the square-root edge of the nodal pressure ``p`` (stress) at the surface
    vertices ``r`` (length, ascending from the axis); ``bracket``: the last contact vertex and the first
    open one (length). Raises ``ValueError`` when the band holds too few loaded vertices (a mesh too coarse
    for the estimate)."""
    r = np.asarray(r, dtype=float).ravel()
    p = np.asarray(p, dtype=float).ravel()
    a0, h = float(bracket[0]), float(bracket[1] - bracket[0])
    rm, pm = 0.5 * (r[1:] + r[:-1]), 0.5 * (p[1:] + p[:-1])
    r_lo = min(BAND_INNER * a0, a0 - (BAND_SKIP + BAND_MIN) * h)
    sel = (pm > 0.0) & (rm > r_lo) & (rm < a0 - BAND_SKIP * h)
    if int(sel.sum()) < 4:  # a quadratic and one pair to spare
        raise ValueError(f"{int(sel.sum())} loaded vertex pairs in the edge band: the mesh is too coarse")
    x, y = rm[sel] ** 2 - a0**2, pm[sel] ** 2
    # degree 2 in r^2: 1 is exact for Hertz, 2 follows a layer's pressure (degree 1 is 2 % low at t/a = 1
    # over this band, measured on validation/layers.py's case)
    c0, c1, c2 = np.polynomial.polynomial.polyfit(x, y, 2)
    disc = c1 * c1 - 4.0 * c0 * c2
    if disc < 0.0:  # no real root (coarse meshes): the linear fit's, Hertz's law
        c0, c1 = np.polynomial.polynomial.polyfit(x, y, 1)
        root = -c0 / c1
    else:  # the root nearest a0^2, in the form without cancellation
        root = -2.0 * c0 / (c1 + np.copysign(np.sqrt(disc), c1))
    return float(np.sqrt(a0**2 + root))
