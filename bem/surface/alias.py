"""The aliases' part of the periodic stress spectra (:mod:`bem.surface.stress`): sampling the field of the
pixel pressure at the pixel centres folds the wave numbers ``q = k + G``, ``G = 2 pi (m, n)/d``, onto ``k``.

The mode ``k`` itself (``G = 0``) is summed by the stress kernels; this module gives the sum over ``G != 0``
of the unit pressure mode's six stress coefficients at depth ``z``. Alias ``G`` is damped by
``exp(-|k + G| z)`` and ``|k + G| >= 2 pi (R + 1/2)/d`` on ring ``R + 1`` (``k`` up to the Nyquist
``pi/d``), so the rings ``max(|m|, |n|) <= R`` are summed, whole, with ``R`` the fewest whose next ring is
below ``exp(-ALIAS_DECAY)`` = 1e-10 for every ``k``; at most ``MAX_RINGS`` (shallower than
``ALIAS_DECAY/(2 pi (MAX_RINGS + 1/2))``, 0.22 d), with half weights on the last ring (at ``z = 0`` that
leaves 1.6e-5 of max p in ``s_zz = -p``, measured).

The sum over ``G != 0`` is analytic in ``k`` on the quarter zone ``0 <= kx, ky <= pi/d`` (its terms are
singular only at ``k = -G``, at least ``pi/d`` beyond the zone, and the sincs are entire), so on a map of
more than :data:`DIRECT_MODES` modes it is evaluated at :data:`CHEBYSHEV_NODES` x :data:`CHEBYSHEV_NODES`
Chebyshev points of the quarter zone and interpolated (barycentric formula): 24 points leave at most
5.2e-15 of the unit mode at depths 0 to 2.5 d, independent of the grid (``benchmarks/bench_surface_parts.py
--only stress``, against the sum at every mode of a 1024^2 map; deeper, the whole sum is damped as
``exp(-pi z/d)``, its nearest alias at ``pi/d``; the convergence with the number of points:
tests/bem/test_surface_alias.py).
The cost per depth is ``O(R^2)`` alias terms at 576 points and one small matrix product per component,
instead of ``O(R^2)`` terms at every mode.
``kx < 0`` follows from ``m -> -m`` (``xy`` and ``zx`` change sign).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

#: Rings are summed until the first omitted one is damped by exp(-ALIAS_DECAY) ...
ALIAS_DECAY = 23.0
#: ... or at most this many rings.
MAX_RINGS = 16
#: Chebyshev points per axis of the quarter zone from which the aliases' sum is interpolated.
CHEBYSHEV_NODES = 24
#: Maps with at most this many modes in the quarter zone sum the aliases at every mode instead.
DIRECT_MODES = 4 * CHEBYSHEV_NODES**2

#: The six stress coefficients of a mode, ``(xx, yy, zz, xy, yz, zx)``.
Six = tuple[float, float, float, float, float, float]


def alias_rings(z: float, pixel: float) -> int:
    """Alias rings summed at depth ``z`` (length) on pixels of side ``pixel`` (module docstring)."""
    if z <= 0.0:
        return MAX_RINGS
    # ring R + 1 comes closest to the origin at |q| = 2 pi (R + 1/2)/d (k up to the Nyquist pi/d)
    return int(min(MAX_RINGS, max(0, np.ceil(ALIAS_DECAY * pixel / (2.0 * np.pi * z) - 0.5))))


def sinc_table(k: np.ndarray, pixel: float, rings: int) -> np.ndarray:
    """``(k.size, 2 rings + 1)``: ``sinc(q d/2)`` of the aliases ``q = k + 2 pi m/d``, ``|m| <= rings``, with
    half weights on the last ring (``k`` in 1/length; ``rings = 0``: the pixel's own sinc)."""
    m = np.arange(-rings, rings + 1)
    t = 0.5 * (k[:, None] + (2.0 * np.pi / pixel) * m[None, :]) * pixel
    safe = np.where(t == 0.0, 1.0, t)
    s = np.where(t == 0.0, 1.0, np.sin(safe) / safe)
    if rings > 0:
        s[:, [0, -1]] *= 0.5
    return s


@nb.njit(cache=True)
def mode_stress(qx: float, qy: float, z: float, nu: float, w: float) -> Six:
    """The six stress coefficients ``(xx, yy, zz, xy, yz, zx)`` at depth ``z`` of the pressure mode
    ``w exp(i q.x)``, ``q = (qx, qy) != 0`` (:mod:`bem.surface.stress`'s plane-strain solution rotated to
    ``(x, y)``); ``yz``, ``zx`` are ``i`` times the values (the unit of ``w``)."""
    Q = math.sqrt(qx * qx + qy * qy)
    cx = qx / Q
    cy = qy / Q
    e = math.exp(-Q * z)
    sxp = -w * (1.0 - Q * z) * e
    syp = -2.0 * nu * w * e
    tau = w * Q * z * e
    return (sxp * cx * cx + syp * cy * cy, sxp * cy * cy + syp * cx * cx, -w * (1.0 + Q * z) * e,
            (sxp - syp) * cx * cy, tau * cy, tau * cx)


@nb.njit(cache=True)
def _alias_sum(
    qx0: float, ky: float, z: float, nu: float, g: float, rings: int, sxt: np.ndarray, syt: np.ndarray
) -> Six:
    """The six coefficients ``(xx, yy, zz, xy, yz, zx)`` of the unit mode ``(qx0, ky)`` at depth ``z``
    summed over the aliases ``0 < max(|m|, |n|) <= rings`` (``yz``, ``zx``: ``i`` times the values);
    ``sxt``/``syt`` the weighted sincs of the alias columns/rows (:func:`sinc_table`)."""
    a0 = a1 = a2 = a3 = a4 = a5 = 0.0
    for m in range(-rings, rings + 1):
        qx = qx0 + g * m
        wx = sxt[m + rings]
        for n in range(-rings, rings + 1):
            if m == 0 and n == 0:
                continue
            b0, b1, b2, b3, b4, b5 = mode_stress(qx, ky + g * n, z, nu, wx * syt[n + rings])
            a0 += b0
            a1 += b1
            a2 += b2
            a3 += b3
            a4 += b4
            a5 += b5
    return a0, a1, a2, a3, a4, a5


@nb.njit(cache=True, parallel=True)
def _alias_grid(
    kx: np.ndarray, ky: np.ndarray, z: float, nu: float, g: float, rings: int, sxt: np.ndarray,
    syt: np.ndarray, out: np.ndarray,
) -> None:
    """``out[c, a, b]``: :func:`_alias_sum` at ``(kx[a], ky[b])``."""
    for a in nb.prange(kx.size):
        for b in range(ky.size):
            s = _alias_sum(kx[a], ky[b], z, nu, g, rings, sxt[a], syt[b])
            for c in range(6):
                out[c, a, b] = s[c]


def chebyshev_points(n: int, upper: float) -> np.ndarray:
    """``n >= 2`` Chebyshev points of the second kind (extrema) on ``[0, upper]``, ascending."""
    return 0.5 * upper * (1.0 - np.cos(np.pi * np.arange(n) / (n - 1)))


def barycentric_matrix(nodes: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``(x.size, nodes.size)``: the values at ``x`` of the polynomial through Chebyshev points of the second
    kind ``nodes`` (:func:`chebyshev_points`) as weights of the nodal values (barycentric formula; a point
    on a node takes that node's value)."""
    w = (-1.0) ** np.arange(nodes.size)
    w[[0, -1]] *= 0.5
    diff = x[:, None] - nodes[None, :]
    hit = diff == 0.0
    b = w / np.where(hit, 1.0, diff)
    b /= b.sum(axis=1, keepdims=True)
    on = hit.any(axis=1)
    b[on] = hit[on]
    return b


def alias_coefficients(shape: tuple[int, int], pixel: float, nu: float, z: float, rings: int) -> np.ndarray:
    """``(6, nx // 2 + 1, ny // 2 + 1)``: the aliases' sum (module docstring) of the unit pressure mode at
    ``|kx| = 2 pi i/(nx d)``, ``ky = 2 pi j/(ny d)``, depth ``z`` (length), ``rings >= 1`` rings; components
    ``(xx, yy, zz, xy, yz, zx)``, the last two ``i`` times the values (the unit of the pressure)."""
    nx, ny = shape
    g = 2.0 * np.pi / pixel
    kx = g * np.arange(nx // 2 + 1) / nx
    ky = g * np.arange(ny // 2 + 1) / ny
    if kx.size * ky.size <= DIRECT_MODES:
        out = np.empty((6, kx.size, ky.size))
        _alias_grid(kx, ky, z, nu, g, rings, sinc_table(kx, pixel, rings), sinc_table(ky, pixel, rings), out)
        return out
    nodes = chebyshev_points(CHEBYSHEV_NODES, 0.5 * g)
    table = sinc_table(nodes, pixel, rings)
    at_nodes = np.empty((6, nodes.size, nodes.size))
    _alias_grid(nodes, nodes, z, nu, g, rings, table, table, at_nodes)
    return barycentric_matrix(nodes, kx) @ at_nodes @ barycentric_matrix(nodes, ky).T
