"""Pixels without data: harmonic fill and the largest valid rectangle.

* :func:`harmonic_fill` solves Laplace's equation over the missing pixels with the valid pixels as
  boundary values (Dirichlet), on the 5-point stencil: each missing pixel takes the mean of its in-map
  neighbours (a zero normal derivative across the map's edge, where the stencil loses a neighbour; a
  periodic map wraps round instead). One sparse linear solve over the missing pixels. The 5-point
  Laplacian is exact for quadratics, so a harmonic quadratic (``x^2 - y^2``, a plane) is reproduced to
  rounding; a general harmonic function with an error of second order in the pixel size.
* :func:`largest_valid_rectangle` finds the axis-aligned rectangle of maximal area holding only valid
  pixels: for each row the column heights of consecutive valid pixels (a histogram), and the largest
  rectangle under each histogram by the monotone stack, ``O(nx ny)`` in all.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla


def harmonic_fill(heights: np.ndarray, mask: np.ndarray, periodic: bool = False) -> np.ndarray:
    """Heights with every masked pixel replaced by the discrete harmonic interpolant of the valid ones.

    Parameters
    ----------
    heights
        ``[ix, iy]`` heights (length); values under ``mask`` are ignored.
    mask
        ``True`` where a pixel has no data; at least one pixel must be valid.
    periodic
        The map is one period: the stencil wraps round at the edges.

    Returns
    -------
    numpy.ndarray
        A new array, equal to ``heights`` on the valid pixels.
    """
    out = np.array(heights, dtype=np.float64)
    miss = np.flatnonzero(mask.ravel())
    if miss.size == 0:
        return out
    nx, ny = mask.shape
    index = np.full(mask.size, -1, dtype=np.int64)
    index[miss] = np.arange(miss.size)
    ix, iy = np.divmod(miss, ny)
    flat = out.ravel()
    rows, cols = [], []
    rhs = np.zeros(miss.size)
    degree = np.zeros(miss.size)
    for sx, sy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        jx, jy = ix + sx, iy + sy
        if periodic:
            jx, jy, inside = jx % nx, jy % ny, np.ones(miss.size, dtype=bool)
        else:
            inside = (jx >= 0) & (jx < nx) & (jy >= 0) & (jy < ny)
        k = np.flatnonzero(inside)
        nb_flat = jx[k] * ny + jy[k]
        degree[k] += 1.0
        unknown = index[nb_flat]
        u = unknown >= 0
        rows.append(k[u])
        cols.append(unknown[u])
        np.add.at(rhs, k[~u], flat[nb_flat[~u]])
    r = np.concatenate(rows)
    c = np.concatenate(cols)
    a = sp.csr_matrix((np.full(r.size, -1.0), (r, c)), shape=(miss.size, miss.size))
    a = a + sp.diags(degree)
    flat[miss] = spla.spsolve(a.tocsc(), rhs)
    return out


def largest_valid_rectangle(mask: np.ndarray) -> tuple[slice, slice]:
    """The axis-aligned rectangle of maximal area (pixels) without masked pixels.

    Parameters
    ----------
    mask
        ``True`` where a pixel has no data.

    Returns
    -------
    (slice, slice)
        Index ranges ``[ix0:ix1, iy0:iy1]`` of the rectangle (the first of maximal area in row order);
        empty slices when every pixel is masked.
    """
    # the compiled kernel is imported on first use: importing this package does not load numba
    from elastowear.topography._rectangle_kernel import max_rectangle

    _, i0, i1, j0, j1 = max_rectangle(np.ascontiguousarray(~np.asarray(mask, dtype=bool)))
    return slice(int(i0), int(i1)), slice(int(j0), int(j1))
