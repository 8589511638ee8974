"""Influence coefficients of piecewise-constant pressure on square cells for the moving viscoelastic
half-space (physics.md §3). Frame, signs and units: :mod:`bem.conventions` (``x`` = sliding direction,
leading edge at ``+x``, displacement positive into the body).

A cell of side ``h`` centred at the origin carrying unit pressure displaces the surface point ``(X, Y)`` by

    ``A(X, Y) = (1 - nu^2)/(pi E) [ I(X, Y) + sum_j (k_j/V) D_j(X, Y) ]``,

    ``I(X, Y) = iint_cell dxi deta / rho(X - xi, Y - eta)``            (length; Love's closed form),
    ``D_j(X, Y) = int_0^inf exp(-sigma/ell_j) I(X + sigma, Y) dsigma``  (length^2), ``ell_j = V lambda_j``.

The delayed integral ``D`` is log-singular along the wake line behind a cell (``Y = 0``, ``X < 0``, at the
cell edges ``X + sigma = +-h/2``). The lattice tables use, per Prony term,

1. the exact recursion ``D(m) = J(m) + q D(m + 1)``, ``q = exp(-h/ell)``, run from ``m = mx`` down, started
   from the tail ``D(mx + 1)`` computed by adaptive composite Gauss–Legendre on graded panels;
2. ``J(m) = int_0^h exp(-sigma/ell) I(m h + sigma, n h) dsigma`` by *product integration*: ``I`` is
   interpolated at Chebyshev nodes and the interpolant integrated exactly against ``exp(-sigma/ell)``, so
   the rule is uniform in ``ell`` (``ell -> 0`` gives ``ell I``, no silent instantaneous answer). Far
   offsets use one panel ``[0, h]``; the near box ``|m|, |n| <= R`` uses panels bisected toward the
   (real or complex) singularities of ``I`` at the cell edges, down to ``2^-levels h`` at the wake-line
   log singularity.

Internally everything is computed for ``h = 1`` and scaled (``I ~ h``, ``D ~ h^2``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import lru_cache

import numba as nb
import numpy as np
import numpy.typing as npt

from bem._runtime.parallel import run_blocks
from bem.conventions import EXP_TAIL
from bem.material.viscoelastic import Material
from bem.operator.extent_cache import ExtentCache

#: Beyond ``rho > _FAR h`` the cell integral uses its multipole expansion to order ``(h/rho)^6``
#: (Love's corner differences lose about ``(rho/h)^2`` ulps; the truncation error is ~1e-14 at 20 h).
_FAR = 20.0
#: Near box half-width (cells), Chebyshev nodes per panel (far, near), bisection depth at the log
#: singularity: the defaults give <= 5e-13 of max |D| (~1e-11 entry-wise; benchmarks/bench_influence.py).
_R_NEAR = 6
_P_FAR = 8
_P_NEAR = 16
_LEVELS = 20
#: Gauss–Legendre order of the adaptive composite rule and of the fine rule for the product weights.
_GL_X, _GL_W = np.polynomial.legendre.leggauss(10)
_FINE_X, _FINE_W = np.polynomial.legendre.leggauss(24)
_STACK = 512
#: Input sizes from which the point kernels run multi-threaded (:func:`bem._runtime.parallel.run_blocks`).
_PAR_MIN_CELL = 4096
_PAR_MIN_DELAYED = 8


# --------------------------------------------------------------------------------------------------
# The elastic cell integral (h = 1)
# --------------------------------------------------------------------------------------------------
@nb.njit(cache=True, inline="always")
def _xasinh(a: float, b: float) -> float:
    """``a asinh(b/|a|)`` with its limit 0 at ``a = 0``."""
    if a == 0.0:
        return 0.0
    return a * math.asinh(b / abs(a))


@nb.njit(cache=True)
def _cell1(x: float, y: float) -> float:
    """Cell integral ``I(x, y)`` for ``h = 1``: Love's corner formula, multipole expansion far away."""
    ax = abs(x)
    ay = abs(y)
    r2 = ax * ax + ay * ay
    if r2 > _FAR * _FAR:
        ir2 = 1.0 / r2
        c = ax * ax * ay * ay * ir2 * ir2
        c4 = (7.0 / 1920.0) * (20.0 * c - 1.0)
        c6 = (3.0 / 7168.0) * (28.0 * c - 1.0)
        return math.sqrt(ir2) * (1.0 + ir2 * (1.0 / 24.0 + ir2 * (c4 + ir2 * c6)))
    xp = ax + 0.5
    xm = ax - 0.5
    yp = ay + 0.5
    ym = ay - 0.5
    fpp = _xasinh(xp, yp) + _xasinh(yp, xp)
    fpm = _xasinh(xp, ym) + _xasinh(ym, xp)
    fmp = _xasinh(xm, yp) + _xasinh(yp, xm)
    fmm = _xasinh(xm, ym) + _xasinh(ym, xm)
    return (fpp - fpm) - (fmp - fmm)


@nb.njit(cache=True, nogil=True)
def _cell1_points(lo: int, hi: int, x: np.ndarray, y: np.ndarray, out: np.ndarray) -> None:
    for i in range(lo, hi):
        out[i] = _cell1(x[i], y[i])


def _cell1_flat(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``I`` (h = 1) at 1-d arrays of points; threads only for large inputs (a thread pool round trip
    per small call is slow, badly so on a loaded machine)."""
    out = np.empty(x.size)
    if x.size >= _PAR_MIN_CELL:
        run_blocks(_cell1_points, x.size, x, y, out)
    else:
        _cell1_points(0, x.size, x, y, out)
    return out


@nb.njit(cache=True, nogil=True)
def _elastic_rows(lo: int, hi: int, out: np.ndarray) -> None:
    """Rows ``m = lo .. hi - 1`` of the quarter table ``out[m, n] = I(m, n)`` (h = 1)."""
    for m in range(lo, hi):
        for n in range(out.shape[1]):
            out[m, n] = _cell1(float(m), float(n))


def _elastic_quarter(mx: int, my: int) -> np.ndarray:
    out = np.empty((mx + 1, my + 1))
    run_blocks(_elastic_rows, mx + 1, out)
    return out


def cell_integral(X: np.ndarray | float, Y: np.ndarray | float, h: float) -> np.ndarray:
    """Integral of ``1/rho`` over the square cell ``|xi|, |eta| <= h/2`` seen from ``(X, Y)``.

    ``I(X, Y) = iint dxi deta / sqrt((X - xi)^2 + (Y - eta)^2)`` (length; ``X, Y, h`` in length). Love's
    closed form, exact at ``X = 0``, ``Y = 0`` and on cell edges; multipole expansion
    ``h^2/rho + h^4/(24 rho^3) + O(h^6/rho^5)`` (to order 8) for ``rho > 20 h``.
    ``I(0, 0) = 4 h ln(1 + sqrt 2)``. Broadcasts ``X`` against ``Y``.
    """
    _check_h(h)
    x, y = np.broadcast_arrays(np.asarray(X, dtype=float) / h, np.asarray(Y, dtype=float) / h)
    out = _cell1_flat(np.ascontiguousarray(x).ravel(), np.ascontiguousarray(y).ravel())
    return h * out.reshape(x.shape)


def elastic_table(h: float, mx: int, my: int) -> np.ndarray:
    """Cell integrals ``I(m h, n h)`` (length) on the lattice ``m in [-mx, mx]``, ``n in [-my, my]``.

    Shape ``(2 mx + 1, 2 my + 1)``, entry ``[m + mx, n + my]``.
    """
    _check_h(h)
    _check_extent(mx, my)
    quarter = _elastic_quarter(mx, my)
    return h * quarter[np.ix_(np.abs(np.arange(-mx, mx + 1)), np.abs(np.arange(-my, my + 1)))]


# --------------------------------------------------------------------------------------------------
# Delayed integral at one point: adaptive composite Gauss on bisected panels (h = 1)
# --------------------------------------------------------------------------------------------------
@nb.njit(cache=True)
def _delayed_point(x: float, y: float, ell: float, gx: np.ndarray, gw: np.ndarray) -> float:
    """``int_0^inf exp(-s/ell) I(x + s, y) ds`` for ``h = 1``, truncated at ``EXP_TAIL ell``.

    ``I(x + s, y)`` is singular (branch points) at ``s = -x -+ 1/2 + i delta`` with
    ``delta = |y| - 1/2`` (``0`` if ``|y| <= 1/2``: a real log singularity). A panel is accepted when it
    is at most ``4 ell`` long and its half-length is at most a third of the distance from its centre to
    the nearest singularity (Bernstein ellipse parameter >= 5.8), or when it is shorter than ``tmin``.
    """
    smax = EXP_TAIL * ell
    ay = abs(y)
    delta = ay - 0.5 if ay > 0.5 else 0.0
    s1 = -x - 0.5
    s2 = -x + 0.5
    tmin = max(1e-10 * min(1.0, smax), 1e-14 * (abs(x) + 1.0))
    bp = np.empty(4)
    nbp = 1
    bp[0] = 0.0
    if 0.0 < s1 < smax:
        bp[nbp] = s1
        nbp += 1
    if 0.0 < s2 < smax:
        bp[nbp] = s2
        nbp += 1
    bp[nbp] = smax
    nbp += 1
    su = np.empty(_STACK)
    sv = np.empty(_STACK)
    total = 0.0
    for i in range(nbp - 1):
        su[0] = bp[i]
        sv[0] = bp[i + 1]
        top = 1
        while top > 0:
            top -= 1
            u = su[top]
            v = sv[top]
            length = v - u
            c = 0.5 * (u + v)
            d = min(math.hypot(c - s1, delta), math.hypot(c - s2, delta))
            if length <= tmin or (length <= 4.0 * ell and 1.5 * length <= d) or top >= _STACK - 2:
                acc = 0.0
                for k in range(gx.size):
                    s = c + 0.5 * length * gx[k]
                    acc += gw[k] * math.exp(-s / ell) * _cell1(x + s, y)
                total += 0.5 * length * acc
            else:
                su[top] = c
                sv[top] = v
                su[top + 1] = u
                sv[top + 1] = c
                top += 2
    return total


@nb.njit(cache=True, nogil=True)
def _delayed_points(lo: int, hi: int, x: np.ndarray, y: np.ndarray, ell: float, gx: np.ndarray,
                    gw: np.ndarray, out: np.ndarray) -> None:
    for i in range(lo, hi):
        out[i] = _delayed_point(x[i], y[i], ell, gx, gw)


def _delayed_flat(x: np.ndarray, y: np.ndarray, ell: float) -> np.ndarray:
    """``D`` (h = 1) at 1-d arrays of points by the adaptive rule; threads only for several points."""
    out = np.empty(x.size)
    if x.size >= _PAR_MIN_DELAYED:
        run_blocks(_delayed_points, x.size, x, y, float(ell), _GL_X, _GL_W, out)
    else:
        _delayed_points(0, x.size, x, y, float(ell), _GL_X, _GL_W, out)
    return out


# --------------------------------------------------------------------------------------------------
# Product integration against exp(-s/ell) at Chebyshev nodes
# --------------------------------------------------------------------------------------------------
def _cheb_nodes(p: int) -> np.ndarray:
    """First-kind Chebyshev nodes on [0, 1]."""
    return 0.5 * (1.0 - np.cos((2.0 * np.arange(p) + 1.0) * np.pi / (2.0 * p)))


def _product_weights(length: float, ell: float, p: int) -> np.ndarray:
    """``W_k = int_0^length exp(-s/ell) L_k(s) ds`` for the Lagrange basis ``L_k`` at the ``p`` Chebyshev
    nodes of ``[0, length]``. Fine Gauss rule on sub-panels of at most ``2 ell`` up to ``EXP_TAIL ell``."""
    top = min(length, EXP_TAIL * ell)
    nsub = max(1, math.ceil(top / (2.0 * ell)))
    edges = np.linspace(0.0, top, nsub + 1)
    half = 0.5 * np.diff(edges)
    s = ((edges[:-1] + half)[:, None] + half[:, None] * _FINE_X).ravel()
    gw = (half[:, None] * _FINE_W).ravel() * np.exp(-s / ell)
    # Lagrange basis through the discrete orthogonality of T_j at first-kind nodes (stable, no division).
    t_nodes = np.cos((2.0 * np.arange(p) + 1.0) * np.pi / (2.0 * p))[::-1]  # ascending = _cheb_nodes
    t = 2.0 * s / length - 1.0
    tj_nodes = np.polynomial.chebyshev.chebvander(t_nodes, p - 1)  # (p, p)
    tj_s = np.polynomial.chebyshev.chebvander(t, p - 1)  # (ns, p)
    tj_nodes[:, 1:] *= 2.0
    basis = tj_s @ tj_nodes.T / p  # (ns, p): L_k(s)
    return gw @ basis


@lru_cache(maxsize=8)
def _near_panels(R: int, p: int, levels: int) -> tuple[np.ndarray, ...]:
    """ell-independent data of the near box ``|m| <= R``, ``0 <= n <= R`` (h = 1): for every panel its
    owner ``(m, n)``, start ``a``, bisection level (length ``2^-level``) and ``I`` at its Chebyshev nodes."""
    owners_m, owners_n, starts, levs = [], [], [], []
    for m in range(-R, R + 1):
        for n in range(R + 1):
            delta = n - 0.5 if n > 0 else 0.0
            sing = (-m - 0.5, -m + 0.5)
            stack = [(0.0, 0)]
            while stack:
                a, lev = stack.pop()
                length = 2.0**-lev
                c = a + 0.5 * length
                d = min(math.hypot(c - s, delta) for s in sing)
                if lev >= levels or 1.5 * length <= d:
                    owners_m.append(m)
                    owners_n.append(n)
                    starts.append(a)
                    levs.append(lev)
                else:
                    stack += [(a, lev + 1), (c, lev + 1)]
    om = np.array(owners_m)
    on = np.array(owners_n)
    start = np.array(starts)
    level = np.array(levs)
    nodes = start[:, None] + (2.0 ** -level.astype(float))[:, None] * _cheb_nodes(p)
    xs = om[:, None] + nodes
    ys = np.broadcast_to(on[:, None].astype(float), xs.shape)
    vals = _cell1_flat(np.ascontiguousarray(xs).ravel(), np.ascontiguousarray(ys).ravel()).reshape(xs.shape)
    for arr in (om, on, start, level, vals):
        arr.flags.writeable = False
    return om, on, start, level, vals


def _near_j(ell: float, R: int, p: int, levels: int) -> np.ndarray:
    """``J(m, n)`` (h = 1) on the near box, indexed ``[m + R, n]``."""
    om, on, a, lev, vals = _near_panels(R, p, levels)
    wl = np.array([_product_weights(2.0**-k, ell, p) for k in range(int(lev.max()) + 1)])
    contrib = np.exp(-a / ell) * np.einsum("ik,ik->i", vals, wl[lev])
    out = np.zeros((2 * R + 1, R + 1))
    np.add.at(out, (om + R, on), contrib)
    return out


def _delayed_rows(
    tau: np.ndarray, w: np.ndarray, q: float, tail: np.ndarray, jnear: np.ndarray, R: int, mx: int, my: int
) -> np.ndarray:
    """Recursion ``D(m) = J(m) + q D(m+1)`` from ``m = mx`` down to ``-mx``, rows ``n`` on the kernel
    threads; far ``J`` by the one-panel product rule on the shifted lattice ``m + tau_k``."""
    out = np.empty((2 * mx + 1, my + 1))
    run_blocks(_delayed_row_block, my + 1, tau, w, float(q), tail, jnear, int(R), int(mx), 1, 1, out)
    return out


def _delayed_table1(
    ell: float,
    mx: int,
    my: int,
    p_far: int = _P_FAR,
    p_near: int = _P_NEAR,
    R: int = _R_NEAR,
    levels: int = _LEVELS,
) -> np.ndarray:
    """``D(m, n)`` for ``h = 1`` and wake length ``ell`` (in cells), shape ``(2 mx + 1, 2 my + 1)``."""
    tau = _cheb_nodes(p_far)
    w = _product_weights(1.0, ell, p_far)
    tail = _delayed_flat(np.full(my + 1, mx + 1.0), np.arange(my + 1.0), ell)
    jnear = _near_j(ell, R, p_near, levels)
    half = _delayed_rows(tau, w, math.exp(-1.0 / ell), tail, jnear, R, mx, my)
    return half[:, np.abs(np.arange(-my, my + 1))]


def delayed_table(h: float, ell: float, mx: int, my: int) -> np.ndarray:
    """Delayed cell integrals ``D(m h, n h) = int_0^inf exp(-s/ell) I(m h + s, n h) ds`` (length^2).

    ``h`` cell side and ``ell`` wake length ``V lambda`` (both length, ``ell > 0`` finite). Shape
    ``(2 mx + 1, 2 my + 1)``, entry ``[m + mx, n + my]``. Measured error <= 5e-13 of ``max |D|`` for
    ``ell/h`` in [1e-8, 1e6] (benchmarks/bench_influence.py; method in the module docstring).
    """
    _check_h(h)
    _check_extent(mx, my)
    if not (np.isfinite(ell) and ell > 0.0):
        raise ValueError(f"ell = {ell!r}: must be finite and > 0")
    return h * h * _delayed_table1(ell / h, mx, my)


@nb.njit(cache=True, nogil=True)
def _delayed_row_block(lo: int, hi: int, tau: np.ndarray, w: np.ndarray, q: float, tail: np.ndarray,
                       jnear: np.ndarray, R: int, mx: int, sx: int, sy: int, out: np.ndarray) -> None:
    """Rows ``n = lo .. hi - 1`` of :func:`_delayed_rows` (``sx = sy = 1``) or, for the coarse lattice, of
    :func:`_delayed_table1_strided`: the fine recursion on lattice row ``y = n sy``, every ``sx``-th value
    kept."""
    for n in range(lo, hi):
        d = tail[n]
        ny = n * sy
        yn = float(ny)
        for m in range(mx * sx, -mx * sx - 1, -1):
            if abs(m) <= R and ny <= R:
                j = jnear[m + R, ny]
            else:
                j = 0.0
                for k in range(tau.size):
                    j += w[k] * _cell1(m + tau[k], yn)
            d = j + q * d
            if m % sx == 0:
                out[m // sx + mx, n] = d


def _delayed_table1_strided(ell: float, sx: int, sy: int, mx: int, my: int) -> np.ndarray:
    """``D(m sx, n sy)`` for ``h = 1``, ``|m| <= mx``, ``|n| <= my``: the same recursion and quadrature as
    :func:`_delayed_table1` (so equal to its entries), run only on the rows ``n sy``."""
    tau = _cheb_nodes(_P_FAR)
    w = _product_weights(1.0, ell, _P_FAR)
    tail = _delayed_flat(np.full(my + 1, mx * sx + 1.0), sy * np.arange(my + 1.0), ell)
    jnear = _near_j(ell, _R_NEAR, _P_NEAR, _LEVELS)
    half = np.empty((2 * mx + 1, my + 1))
    run_blocks(_delayed_row_block, my + 1, tau, w, math.exp(-1.0 / ell), tail, jnear, _R_NEAR,
               int(mx), int(sx), int(sy), half)
    return half[:, np.abs(np.arange(-my, my + 1))]


@nb.njit(cache=True, nogil=True)
def _elastic_rows_strided(lo: int, hi: int, sx: int, sy: int, out: np.ndarray) -> None:
    for m in range(lo, hi):
        for n in range(out.shape[1]):
            out[m, n] = _cell1(float(m * sx), float(n * sy))


# --------------------------------------------------------------------------------------------------
# Material-level influence coefficients
# --------------------------------------------------------------------------------------------------
_CACHE = ExtentCache(keys=16)


def _material_key(material: Material, velocity: float, h: float) -> tuple:
    terms = tuple(
        zip(np.asarray(material.k, float).tolist(), np.asarray(material.lam, float).tolist(), strict=True)
    )
    layer = None if material.thickness is None else (float(material.thickness), material.base)
    return (float(h), float(material.E), float(material.nu), terms, float(velocity), layer)


def _check_h(h: float) -> None:
    if not (np.isfinite(h) and h > 0.0):
        raise ValueError(f"h = {h!r}: must be finite and > 0")


def _check_extent(mx: int, my: int) -> None:
    if int(mx) != mx or int(my) != my or mx < 0 or my < 0:
        raise ValueError(f"(mx, my) = ({mx!r}, {my!r}): must be non-negative integers")


def _check_velocity(velocity: float) -> None:
    if not (velocity >= 0.0):  # also rejects NaN
        raise ValueError(f"velocity = {velocity!r}: must be >= 0 (0 = relaxed, inf = instantaneous)")


def _combine(
    material: Material,
    velocity: float,
    h: float,
    elastic: Callable[[], np.ndarray],
    delayed: Callable[[float], np.ndarray],
) -> np.ndarray:
    """``(1 - nu^2)/(pi E) [I + sum_j (k_j/V) D_j]`` with the V = 0 and V = inf limits."""
    pref = (1.0 - material.nu**2) / (np.pi * material.E)
    el = elastic()
    if material.is_elastic or np.isinf(velocity):
        return pref * el
    if velocity == 0.0:
        return (pref * material.c_eff) * el
    out = el.copy()
    for k, lam in zip(np.asarray(material.k, float), np.asarray(material.lam, float), strict=True):
        if k > 0.0:
            out += (k / velocity) * delayed(velocity * lam)
    return pref * out


def influence_table(material: Material, velocity: float, h: float, mx: int, my: int) -> np.ndarray:
    """Displacement per unit pressure ``A(m, n)`` (length^3/force) of cell ``(0, 0)`` at ``(m h, n h)``.

    ``A = (1 - nu^2)/(pi E) [I + sum_j (k_j/V) D_j]`` with ``D_j = delayed_table(h, V lambda_j, ...)``;
    ``velocity`` (length/time) ``= 0`` gives the relaxed ``c_eff`` times the elastic table, ``= inf`` the
    instantaneous elastic one. Shape ``(2 mx + 1, 2 my + 1)``, entry ``[m + mx, n + my]``.
    Cached by ``(h, E, nu, terms, velocity, mx, my)``; the result is read-only and a smaller extent is a
    slice of a cached larger table.
    """
    _check_h(h)
    _check_extent(mx, my)
    _check_velocity(velocity)
    if material.thickness is not None:  # a layer on a rigid base: its own (cached) kernel
        from bem.layer.kernel import layer_influence_table

        return layer_influence_table(material, velocity, h, mx, my, material.thickness, material.base)
    mx, my = int(mx), int(my)
    return _CACHE.get(
        _material_key(material, velocity, h), mx, my,
        lambda: _combine(
            material,
            velocity,
            h,
            lambda: elastic_table(h, mx, my),
            lambda ell: delayed_table(h, ell, mx, my),
        ),
    )


def influence_table_strided(material: Material, velocity: float, h: float, sx: int, sy: int, mx: int,
                            my: int) -> np.ndarray:
    """``A(m sx h, n sy h)`` (length^3/force) for ``|m| <= mx``, ``|n| <= my``: every ``sx``-th entry in x
    and ``sy``-th in y of :func:`influence_table` (same definition and quadrature, cost O(rows x extent)
    instead of the whole fine table), for coarse far-field lattices. Shape ``(2 mx + 1, 2 my + 1)``,
    entry ``[m + mx, n + my]``; not cached."""
    _check_h(h)
    _check_extent(mx, my)
    _check_velocity(velocity)
    if int(sx) != sx or int(sy) != sy or sx < 1 or sy < 1:
        raise ValueError(f"(sx, sy) = ({sx!r}, {sy!r}): must be integers >= 1")
    mx, my, sx, sy = int(mx), int(my), int(sx), int(sy)
    if material.thickness is not None:  # a layer: every (sx, sy)-th entry of its fine table
        from bem.layer.kernel import layer_influence_table_strided

        return layer_influence_table_strided(material, velocity, h, sx, sy, mx, my, material.thickness,
                                             material.base)

    def elastic() -> np.ndarray:
        quarter = np.empty((mx + 1, my + 1))
        run_blocks(_elastic_rows_strided, mx + 1, sx, sy, quarter)
        return h * quarter[np.ix_(np.abs(np.arange(-mx, mx + 1)), np.abs(np.arange(-my, my + 1)))]

    return _combine(material, velocity, h, elastic,
                    lambda ell: h * h * _delayed_table1_strided(ell / h, sx, sy, mx, my))


def influence_at(material: Material, velocity: float, h: float, X: npt.ArrayLike,
                 Y: npt.ArrayLike) -> np.ndarray:
    """Displacement per unit pressure ``A(X, Y)`` (length^3/force) at arbitrary real offsets (length).

    Same definition as :func:`influence_table`; the delayed integrals use adaptive composite Gauss
    quadrature graded toward the cell-edge singularities, relative accuracy ~1e-10 (also on the wake
    line far behind the cell). Broadcasts ``X`` against ``Y``.
    """
    _check_h(h)
    _check_velocity(velocity)
    if material.thickness is not None:  # a layer on a rigid base
        from bem.layer.kernel import layer_influence_at

        xs, ys = np.asarray(X, dtype=float), np.asarray(Y, dtype=float)
        return layer_influence_at(material, velocity, h, xs, ys, material.thickness, material.base)
    x, y = np.broadcast_arrays(np.asarray(X, dtype=float) / h, np.asarray(Y, dtype=float) / h)
    shape = x.shape
    x = np.ascontiguousarray(x).ravel()
    y = np.ascontiguousarray(y).ravel()
    out = _combine(
        material,
        velocity,
        h,
        lambda: h * _cell1_flat(x, y),
        lambda ell: h * h * _delayed_flat(x, y, ell / h),
    )
    return out.reshape(shape)


def delayed_at(h: float, ell: float, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Delayed cell integral ``D(X, Y) = int_0^inf exp(-s/ell) I(X + s, Y) ds`` (length^2) at arbitrary
    offsets ``X, Y`` (length, 1-d arrays) for cell side ``h`` and wake length ``ell`` (length): the adaptive
    rule of :func:`influence_at` for one Prony term."""
    _check_h(h)
    if not (np.isfinite(ell) and ell > 0.0):
        raise ValueError(f"ell = {ell!r}: must be finite and > 0")
    x = np.ascontiguousarray(np.asarray(X, dtype=float) / h).ravel()
    y = np.ascontiguousarray(np.asarray(Y, dtype=float) / h).ravel()
    return h * h * _delayed_flat(x, y, ell / h)


def clear_cache() -> None:
    """Drop all cached influence tables (for timing and memory control)."""
    _CACHE.clear()
