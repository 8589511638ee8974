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
    n_valid = heights.size - int(np.count_nonzero(mask))
    if len(terms) > n_valid:
        raise SurfaceError(
            f"surface.detrend = {mode!r}: {n_valid} valid pixels cannot fix {len(terms)} "
            "coefficients; use a lower mode"
        )
    xp = [x**k for k in range(5)]
    yp = [y**k for k in range(5)]
    complete = n_valid == heights.size
    # moments sum_ij w_ij x_i^a y_j^b (w = 1 on valid pixels) for a, b <= 4, and sum_ij h_ij x_i^a y_j^b
    if complete:  # separable sums; the heights used as they are
        wy = [np.full(nx, yp[b].sum()) for b in range(5)]
        hv = np.asarray(heights, dtype=np.float64)
    else:
        w = (~mask).astype(np.float64)
        wy = [w @ yp[b] for b in range(5)]
        hv = np.where(mask, 0.0, heights)
    hy = [hv @ yp[b] for b in range(3)]
    gram = np.array([[xp[a1 + a2] @ wy[b1 + b2] for (a2, b2) in terms] for (a1, b1) in terms])
    rhs = np.array([xp[a] @ hy[b] for (a, b) in terms])
    try:
        coef = np.linalg.solve(gram, rhs)
    except np.linalg.LinAlgError:
        raise SurfaceError(
            f"surface.detrend = {mode!r}: the valid pixels do not determine a {mode} fit "
            "(they lie on a line); use a lower mode"
        ) from None
    # the fit as A(x) + B(y) + c_xy x y: the separable parts are subtracted by broadcasting (no
    # temporaries of the map's size), the cross term (curvature only) as one outer product
    fx = np.zeros(nx)
    fy = np.zeros(ny)
    out = np.array(heights, dtype=np.float64)
    for c, (a, b) in zip(coef, terms, strict=True):
        if b == 0:
            fx += c * xp[a]
        elif a == 0:
            fy += c * yp[b]
        else:
            out -= np.multiply.outer(c * xp[a], yp[b])
    out -= fx[:, None]
    out -= fy[None, :]
    if not complete:
        out[mask] = np.nan
    return out, [float(c) for c in coef]
