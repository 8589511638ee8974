"""Polonsky & Keer's constrained conjugate gradients (Wear 231 (1999) 206) on a height map's grid: the
load-controlled frictionless contact of a symmetric operator (:mod:`bem.surface.solver`).

One iteration is two operator products (:meth:`bem.surface.operator.SurfaceOperator.apply_into`, into
buffers allocated once) and five passes over the grid, each a compiled loop that fuses what would be
several numpy expressions with their temporaries: the gap and its mean over the contact set, the
complementarity residual (:func:`bem.surface.solver.complementarity_residual`, the same quantity), the
conjugate direction, the step length, the projected update. The load normalisation of the pressure is
folded into the next gap pass (the product is linear: ``A (s p) = s A p``).

Units: pressure force/length^2, gaps and displacements length, ``load`` force, ``pixel`` length.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from bem.surface.operator import SurfaceOperator


@nb.njit(cache=True, nogil=True)
def _gap_pass(w: np.ndarray, f: np.ndarray, p: np.ndarray, scale: float, g: np.ndarray) -> tuple:
    """Scale ``p`` and ``w`` by ``scale`` in place, ``g = w + f``. Returns the sum of ``g`` and the count
    over the contact set ``p > 0``, ``min w``, ``max w``, ``sum p`` and ``max(-p, 0)``."""
    gsum = 0.0
    nact = 0
    wmin = np.inf
    wmax = -np.inf
    psum = 0.0
    ten = 0.0
    for i in range(p.size):
        pi = p[i] * scale
        p[i] = pi
        wi = w[i] * scale
        w[i] = wi
        gi = wi + f[i]
        g[i] = gi
        wmin = min(wmin, wi)
        wmax = max(wmax, wi)
        psum += pi
        if pi > 0.0:
            gsum += gi
            nact += 1
        elif -pi > ten:
            ten = -pi
    return gsum, nact, wmin, wmax, psum, ten


@nb.njit(cache=True, nogil=True)
def _shift_pass(g: np.ndarray, p: np.ndarray, gbar: float) -> tuple:
    """``g -= gbar`` in place. Returns ``max |g|`` on the contact set, the largest penetration ``max(-g, 0)``
    off it, ``sum g^2`` on it, ``min g`` and ``max g``."""
    gap_on = 0.0
    pen = 0.0
    G = 0.0
    gmin = np.inf
    gmax = -np.inf
    for i in range(g.size):
        gi = g[i] - gbar
        g[i] = gi
        gmin = min(gmin, gi)
        gmax = max(gmax, gi)
        if p[i] > 0.0:
            gap_on = max(gap_on, abs(gi))
            G += gi * gi
        elif -gi > pen:
            pen = -gi
    return gap_on, pen, G, gmin, gmax


@nb.njit(cache=True, nogil=True)
def _direction_pass(g: np.ndarray, p: np.ndarray, t: np.ndarray, beta: float) -> None:
    """``t = g + beta t`` on the contact set, 0 off it (in place)."""
    for i in range(t.size):
        t[i] = g[i] + beta * t[i] if p[i] > 0.0 else 0.0


@nb.njit(cache=True, nogil=True)
def _step_length(r: np.ndarray, t: np.ndarray, g: np.ndarray, p: np.ndarray) -> float:
    """``tau = (g . t) / ((r - mean r) . t)`` over the contact set (0 when the denominator vanishes)."""
    rsum = 0.0
    nact = 0
    for i in range(r.size):
        if p[i] > 0.0:
            rsum += r[i]
            nact += 1
    rbar = rsum / max(nact, 1)
    den = 0.0
    num = 0.0
    for i in range(r.size):
        if p[i] > 0.0:
            den += (r[i] - rbar) * t[i]
            num += g[i] * t[i]
    return num / den if den != 0.0 else 0.0


@nb.njit(cache=True, nogil=True)
def _update_pass(p: np.ndarray, t: np.ndarray, g: np.ndarray, tau: float) -> tuple:
    """``p = max(p - tau t, 0)``, then ``p -= tau g`` where the new ``p`` is 0 and ``g < 0`` (the
    overlapping pixels). Returns the number of overlapping pixels and ``sum p``."""
    overlap = 0
    psum = 0.0
    for i in range(p.size):
        pi = p[i] - tau * t[i]
        if pi < 0.0:
            pi = 0.0
        if pi == 0.0 and g[i] < 0.0:
            pi -= tau * g[i]
            overlap += 1
        p[i] = pi
        psum += pi
    return overlap, psum


def polonsky_keer(
    op: SurfaceOperator,
    f: np.ndarray,
    load: float,
    tol: float,
    max_iter: int,
    p0: np.ndarray | None = None,
) -> tuple[np.ndarray, float, np.ndarray, int, float]:
    """Polonsky & Keer's CG on the gap ``g = f - D + A p`` (``f``: rigid surface, length), stopped when the
    complementarity residual of the iterate is at most ``tol`` (dimensionless). Start: ``p0`` clipped at 0,
    else the uniform pressure; both scaled to the ``load`` (force). Returns ``(p, D, w, iterations,
    residual)`` with ``p`` (force/length^2), ``D`` (length) and ``w = A p`` (length); after ``max_iter``
    iterations without convergence ``D`` is NaN and ``residual`` the last one (the caller raises)."""
    d2 = op.pixel**2
    shape = op.shape
    p = np.full(shape, load / (d2 * f.size)) if p0 is None else np.ascontiguousarray(np.clip(p0, 0.0, None))
    p *= load / (d2 * p.sum())
    fr = np.ascontiguousarray(f, dtype=float).reshape(-1)
    w = np.empty(shape)
    g = np.empty(shape)
    t = np.zeros(shape)
    r = np.empty(shape)
    work = op.workspace()
    pv, wv, gv, tv, rv = (a.reshape(-1) for a in (p, w, g, t, r))
    g_old, delta, scale = 1.0, 0.0, 1.0
    resid = np.inf
    for it in range(1, max_iter + 1):
        op.apply_into(p, w, work)  # A of the unscaled p: scaled with p below
        gsum, nact, wmin, wmax, psum, ten = _gap_pass(wv, fr, pv, scale, gv)
        gbar = gsum / nact if nact else 0.0
        gap_on, pen, G, gmin, gmax = _shift_pass(gv, pv, gbar)
        # complementarity_residual of (p, g, w): gap on / penetration off the set over the displacement
        # range (the gap's range when w is uniform), tension over the mean contact pressure, force balance
        wr = wmax - wmin
        span = wr if wr > 0.0 else max(gmax - gmin, float(np.finfo(float).tiny))
        pmean = load / (d2 * max(1, nact))
        resid = max(gap_on / span, pen / span, ten / pmean, abs(d2 * psum - load) / load)
        if resid <= tol:
            return p, gbar, w, it, resid
        _direction_pass(gv, pv, tv, delta * (G / g_old))
        g_old = G
        op.apply_into(t, r, work)
        tau = _step_length(rv, tv, gv, pv)
        overlap, psum = _update_pass(pv, tv, gv, tau)
        delta = 0.0 if overlap else 1.0
        scale = load / (d2 * psum)
    return p, math.nan, w, max_iter, resid
