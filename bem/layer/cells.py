"""Cell integrals of a layer's kernel correction on the BEM lattice (internally ``h = 1``, ``tau = t/h``;
:mod:`bem.layer.radial` for ``c``, :mod:`bem.layer.kernel` for the tables they build):

* ``Ic(X, Y) = iint_cell c``: tensor Gauss–Legendre on sub-squares of side ``<= tau/2`` (``c`` varies on the
  scale ``t``), the order set by the strip of analyticity (error ~1e-16 of ``|C(0)|/tau``); where the whole
  cell lies beyond ``rho_cut t`` the correction is exactly ``-I`` (Love's cell integral), so the layer's
  elastic entry ``I + Ic`` is zero there.
* Delayed path integrals ``int e^{-s/ell} Ic(X + s, Y) ds`` (composite Gauss on panels of at most ``2 tau``
  and ``4 ell``; beyond the cut-off ``-D``, the half-space's delayed integral of a smooth integrand), and
  the product weights of ``int_0^L e^{-s/ell} L_k(s) ds`` for Chebyshev interpolation (uniform in ``ell``).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numba as nb
import numpy as np

from bem._runtime.parallel import run_blocks
from bem.conventions import EXP_TAIL
from bem.layer.radial import _C_scalar, _Radial
from bem.operator.influence import cell_integral

#: Target of the quadrature orders chosen from the strip of analyticity (|Im| < 2 t).
_LOG_TOL = 37.0
#: Points per block in the vectorised kernel evaluations (memory bound).
_BLOCK = 1 << 21


@nb.njit(cache=True, nogil=True)
def _cell_rule_block(
    lo: int,
    hi: int,
    x: np.ndarray,
    y: np.ndarray,
    gx: np.ndarray,
    gy: np.ndarray,
    gw: np.ndarray,
    tau: float,
    coeffs: np.ndarray,
    cut: float,
    out: np.ndarray,
) -> None:
    """``out[i] = (1/tau) sum_q gw_q C(|(x_i, y_i) - (gx_q, gy_q)|/tau)`` for ``i`` in ``[lo, hi)``."""
    for i in range(lo, hi):
        acc = 0.0
        for q in range(gw.size):
            acc += gw[q] * _C_scalar(math.hypot(x[i] - gx[q], y[i] - gy[q]) / tau, coeffs, cut)
        out[i] = acc / tau


def _order(half_length: float, tau: float, log_tol: float) -> int:
    """Gauss/Chebyshev order for a panel of this half-length: ``rho_B^-n <= e^-log_tol`` with the Bernstein
    ellipse ``rho_B`` of the strip ``|Im| < 2 tau``."""
    a = 2.0 * tau / half_length
    return max(2, math.ceil(log_tol / math.log(a + math.sqrt(a * a + 1.0))))


@lru_cache(maxsize=32)
def _cell_rule(tau: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tensor rule on the unit cell: ``ns x ns`` sub-squares of side ``<= tau/2``, ``n x n`` Gauss nodes."""
    ns = max(1, math.ceil(2.0 / tau))
    s = 1.0 / ns
    n = _order(0.5 * s, tau, 0.5 * _LOG_TOL)  # Gauss: error ~ rho_B^{-2n}
    g, w = np.polynomial.legendre.leggauss(n)
    x1 = (-0.5 + s * (np.arange(ns)[:, None] + 0.5 + 0.5 * g)).ravel()
    w1 = np.tile(0.5 * s * w, ns)
    X, Y = np.meshgrid(x1, x1, indexing="ij")
    return X.ravel(), Y.ravel(), np.outer(w1, w1).ravel()


def _cell_correction(x: np.ndarray, y: np.ndarray, tau: float, rad: _Radial) -> np.ndarray:
    """``Ic(x, y)`` for ``h = 1``: ``(1/tau) iint_cell C(|(x, y) - xi|/tau) dxi`` (1-d arrays)."""
    out = np.empty(x.size)
    dist = np.hypot(np.maximum(np.abs(x) - 0.5, 0.0), np.maximum(np.abs(y) - 0.5, 0.0))
    far = dist > rad.cut * tau
    if np.any(far):
        out[far] = -cell_integral(x[far], y[far], 1.0)
    near = np.nonzero(~far)[0]
    if near.size:
        gx, gy, gw = _cell_rule(tau)
        vals = np.empty(near.size)
        run_blocks(
            _cell_rule_block,
            near.size,
            np.ascontiguousarray(x[near]),
            np.ascontiguousarray(y[near]),
            gx,
            gy,
            gw,
            float(tau),
            rad.coeffs,
            float(rad.cut),
            vals,
            cost=near.size * gw.size * 60,
        )
        out[near] = vals
    return out


# --------------------------------------------------------------------------------------------------
# Delayed correction (h = 1)
# --------------------------------------------------------------------------------------------------
def _cheb_nodes01(p: int) -> np.ndarray:
    return 0.5 * (1.0 - np.cos((2.0 * np.arange(p) + 1.0) * np.pi / (2.0 * p)))


def _product_weights(length: float, ell: float, p: int) -> np.ndarray:
    """``W_k = int_0^length exp(-s/ell) L_k(s) ds`` for the Lagrange basis at the ``p`` Chebyshev nodes of
    ``[0, length]`` (fine Gauss rule on sub-panels of at most ``2 ell``, up to ``EXP_TAIL ell``)."""
    gx, gw0 = np.polynomial.legendre.leggauss(24)
    top = min(length, EXP_TAIL * ell)
    nsub = max(1, math.ceil(top / (2.0 * ell)))
    edges = np.linspace(0.0, top, nsub + 1)
    half = 0.5 * np.diff(edges)
    s = ((edges[:-1] + half)[:, None] + half[:, None] * gx).ravel()
    gw = (half[:, None] * gw0).ravel() * np.exp(-s / ell)
    t_nodes = np.cos((2.0 * np.arange(p) + 1.0) * np.pi / (2.0 * p))[::-1]
    tj_nodes = np.polynomial.chebyshev.chebvander(t_nodes, p - 1)
    tj_nodes[:, 1:] *= 2.0
    basis = np.polynomial.chebyshev.chebvander(2.0 * s / length - 1.0, p - 1) @ tj_nodes.T / p
    return gw @ basis


def _smooth_tail(x0: float, y: np.ndarray, ell: float) -> np.ndarray:
    """``D(x0, y) = int_0^inf exp(-s/ell) I(x0 + s, y) ds`` (h = 1) for ``x0 >= 1`` where ``I`` is analytic
    on the path: Gauss on panels at most half the distance to the cell and at most ``2 ell`` long."""
    g, w = np.polynomial.legendre.leggauss(16)
    top = EXP_TAIL * ell
    a = 0.0
    starts, lens = [], []
    while a < top:
        length = min(0.5 * (x0 - 0.5 + a), 2.0 * ell, top - a)
        starts.append(a)
        lens.append(length)
        a += length
    st = np.array(starts)
    ln = np.array(lens)
    s = (st[:, None] + 0.5 * ln[:, None] * (1.0 + g)).ravel()
    ws = (0.5 * ln[:, None] * w).ravel() * np.exp(-s / ell)
    X = np.broadcast_to(x0 + s, (y.size, s.size))
    Y = np.broadcast_to(y[:, None], X.shape)
    return cell_integral(X, Y, 1.0) @ ws


def _dc_path(px: np.ndarray, py: np.ndarray, ell: float, tau: float, rad: _Radial) -> np.ndarray:
    """``Dc(x, y) = int_0^inf e^{-s/ell} Ic(x + s, y) ds`` (h = 1) at points with ``x < x_c`` (the cut-off
    column): ``int_0^{s_c} e^{-s/ell} Ic ds - e^{-s_c/ell} D(x_c, y)``, ``s_c = x_c - x``, the first part by
    composite Gauss (16 nodes) on panels of at most ``2 tau`` (``Ic`` is analytic in a strip of half-width
    ``2 tau``) and ``4 ell``, truncated at ``EXP_TAIL ell``; the second, where ``Ic = -I`` is smooth, by
    :func:`_smooth_tail`."""
    xc = rad.cut * tau + 0.5
    out = np.zeros(px.size)
    span = np.minimum(xc - px, EXP_TAIL * ell)
    g, w = np.polynomial.legendre.leggauss(16)
    plen = min(2.0 * tau, 4.0 * ell)
    npan = np.maximum(1, np.ceil(span / plen).astype(int))
    for npv in np.unique(npan):  # points grouped by panel count: one vectorised evaluation per group
        sel = np.nonzero(npan == npv)[0]
        L = span[sel] / npv
        s = L[:, None, None] * (np.arange(npv)[None, :, None] + 0.5 * (1.0 + g)[None, None, :])
        xs = (px[sel, None, None] + s).ravel()
        ys = np.broadcast_to(py[sel, None, None], s.shape).ravel()
        ic = _cell_correction(xs, ys, tau, rad).reshape(s.shape)
        out[sel] = np.einsum("pnk,k->p", ic * np.exp(-s / ell), 0.5 * w) * L
    reach = xc - px <= EXP_TAIL * ell  # the cut-off column within the wake's memory: its tail
    if np.any(reach):
        yu, yi = np.unique(py[reach], return_inverse=True)
        out[reach] -= np.exp(-(xc - px[reach]) / ell) * _smooth_tail(xc, yu, ell)[yi.ravel()]
    return out


#: From this ``tau`` on, ``Ic`` along a row is interpolated (Chebyshev panels ``tau`` cells long) instead of
#: evaluated at every node of the wake quadrature: fewer kernel evaluations per cell (18/tau against ~10).
_INTERP_TAU = 4.0


def _correction_on_rows(x: np.ndarray, rows: int, tau: float, rad: _Radial) -> np.ndarray:
    """``Ic(x_i, n)`` (h = 1) for the 1-d array ``x`` and the rows ``n = 0 .. rows - 1``, shape
    ``(x.size, rows)``. For ``tau >= 4``, where that takes fewer kernel evaluations, by Chebyshev
    interpolation along each row on panels of length ``tau`` (``Ic`` is analytic in a strip of half-width
    ``2 tau``: Bernstein parameter 8.1, 18 nodes give ~1e-16); else directly."""
    n = np.arange(rows, dtype=float)
    lo, hi = float(x.min()), float(x.max())
    npan = max(1, math.ceil((hi - lo) / tau))
    plen = max(hi - lo, 1e-12) / npan
    q = _order(0.5 * plen, tau, _LOG_TOL)
    if tau < _INTERP_TAU or npan * q >= x.size:
        X = np.broadcast_to(x[:, None], (x.size, rows))
        Y = np.broadcast_to(n[None, :], X.shape)
        return _cell_correction(
            np.ascontiguousarray(X).ravel(), np.ascontiguousarray(Y).ravel(), tau, rad
        ).reshape(X.shape)
    t_nodes = np.cos((2.0 * np.arange(q) + 1.0) * np.pi / (2.0 * q))[::-1]  # ascending, on [-1, 1]
    xn = (lo + plen * (np.arange(npan)[:, None] + 0.5 * (t_nodes + 1.0))).ravel()
    X = np.broadcast_to(xn[:, None], (xn.size, rows))
    Y = np.broadcast_to(n[None, :], X.shape)
    vals = _cell_correction(
        np.ascontiguousarray(X).ravel(), np.ascontiguousarray(Y).ravel(), tau, rad
    ).reshape(npan, q, rows)
    V = np.polynomial.chebyshev.chebvander(t_nodes, q - 1)
    coef = np.linalg.solve(V, vals.transpose(1, 0, 2).reshape(q, -1)).reshape(q, npan, rows)
    idx = np.minimum(((x - lo) / plen).astype(np.intp), npan - 1)
    u = (2.0 * ((x - lo) / plen - idx) - 1.0)[:, None]
    b1 = np.zeros((x.size, rows))
    b2 = np.zeros_like(b1)
    for j in range(q - 1, 0, -1):
        b1, b2 = coef[j, idx] + 2.0 * u * b1 - b2, b1
    return coef[0, idx] + u * b1 - b2
