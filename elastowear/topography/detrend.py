"""Removing the tilt and form of a measured map: least-squares polynomial fits over the valid pixels.

Modes: ``"none"``; ``"mean"`` (a constant); ``"plane"`` (``a + b x + c y``); ``"curvature"`` (plus ``x^2``,
``x y``, ``y^2``). The fit minimises the squared residual over pixels with data only (``mask`` false);
pixels without data are left as they are (NaN). Coordinates are the pixel indices scaled to ``[-1, 1]``,
which keeps the normal equations well conditioned; their Gram matrix is assembled from matrix-vector
products with the mask (``sum_ij m_ij x_i^a y_j^b = x^a . (m y^b)``), so a 4096 x 4096 map needs no
design matrix of ``n`` rows.
"""

from __future__ import annotations

import numpy as np

from elastowear.topography.errors import SurfaceError

#: Detrending modes and their polynomial terms (exponents of x and y).
DETREND_TERMS: dict[str, tuple[tuple[int, int], ...]] = {
    "none": (),
    "mean": ((0, 0),),
    "plane": ((0, 0), (1, 0), (0, 1)),
    "curvature": ((0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2)),
}


def _unit_coordinate(n: int) -> np.ndarray:
    return np.linspace(-1.0, 1.0, n) if n > 1 else np.zeros(1)


def detrend(heights: np.ndarray, mask: np.ndarray, mode: str) -> tuple[np.ndarray, list[float]]:
    """Subtract the least-squares polynomial of ``mode`` fitted over the valid pixels.

    Parameters
    ----------
    heights
        ``[ix, iy]`` heights (length); values under ``mask`` are ignored.
    mask
        ``True`` where a pixel has no data.
    mode
        ``"none"`` | ``"mean"`` | ``"plane"`` | ``"curvature"``.

    Returns
    -------
    heights, coefficients
        The residual heights (a new array; masked pixels NaN) and the fitted coefficients (length), in
        the order of ``DETREND_TERMS[mode]``, for coordinates scaled to ``[-1, 1]`` over the pixel centres.
    """
    if mode not in DETREND_TERMS:
        raise SurfaceError(f"surface.detrend = {mode!r}: allowed: {', '.join(map(repr, DETREND_TERMS))}")
    terms = DETREND_TERMS[mode]
    if not terms:
        return np.array(heights, dtype=np.float64), []
    nx, ny = heights.shape
    x, y = _unit_coordinate(nx), _unit_coordinate(ny)
    valid = ~mask
    w = valid.astype(np.float64)
    hv = np.where(valid, heights, 0.0)
    if len(terms) > int(np.count_nonzero(valid)):
        raise SurfaceError(f"surface.detrend = {mode!r}: {int(np.count_nonzero(valid))} valid pixels cannot "
                           f"fix {len(terms)} coefficients; use a lower mode")
    xp = [x**k for k in range(3)]
    yp = [y**k for k in range(5)]
    # moments sum_ij w_ij x_i^a y_j^b for a, b <= 4, and sum_ij h_ij x_i^a y_j^b for a, b <= 2
    wy = [w @ yp[b] for b in range(5)]
    hy = [hv @ yp[b] for b in range(3)]
    xp4 = [x**k for k in range(5)]
    gram = np.array([[xp4[a1 + a2] @ wy[b1 + b2] for (a2, b2) in terms] for (a1, b1) in terms])
    rhs = np.array([xp[a] @ hy[b] for (a, b) in terms])
    try:
        coef = np.linalg.solve(gram, rhs)
    except np.linalg.LinAlgError:
        raise SurfaceError(f"surface.detrend = {mode!r}: the valid pixels do not determine a {mode} fit "
                           "(they lie on a line); use a lower mode") from None
    out = np.array(heights, dtype=np.float64)
    # the fit as sum_b p_b(x) y^b, subtracted one power of y at a time (at most three passes over the map)
    for b in sorted({b for _, b in terms}):
        px = sum(coef[i] * xp[a] for i, (a, bb) in enumerate(terms) if bb == b)
        if b == 0:
            out -= np.asarray(px)[:, None]
        else:
            out -= np.multiply.outer(px, yp[b])
    out[mask] = np.nan
    return out, [float(c) for c in coef]
