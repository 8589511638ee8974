"""Polonsky & Keer's constrained conjugate gradients (Wear 231 (1999) 206) on a height map's grid: the
load-controlled frictionless contact of a symmetric operator (:mod:`bem.surface.solver`).

One iteration is two operator products (:meth:`bem.surface.operator.SurfaceOperator.apply_into`, into
buffers allocated once) and five passes over the grid, each a compiled loop that fuses what would be
several numpy expressions with their temporaries: the gap and its mean over the contact set, the
complementarity residual (:func:`bem.surface.solver.complementarity_residual`, the same quantity), the
conjugate direction, the step length, the projected update. The load normalisation of the pressure is a
factor carried to the next product and update (the product is linear: ``A (s p) = s A p``), not a pass.

Units: pressure force/length^2, gaps and displacements length, ``load`` force, ``pixel`` length.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from bem.surface.operator import SurfaceOperator


@nb.njit(cache=True, nogil=True)
def _gap_pass(
    w: np.ndarray, f: np.ndarray, p: np.ndarray, scale: float, g: np.ndarray, act: np.ndarray
) -> tuple:
    """``g = scale w + f`` and the contact set ``act = p > 0`` of the pressure ``scale p``. Returns the sum of
    ``g`` over the set, its size, ``min w``, ``max w``, ``sum p`` and ``min p`` (of the unscaled ``w``,
    ``p``)."""
    gsum = 0.0
    nact = 0
    wmin = np.inf
    wmax = -np.inf
    psum = 0.0
    pmin = np.inf
    for i in range(p.size):
        wi = w[i]
        gi = scale * wi + f[i]
        g[i] = gi
        wmin = min(wmin, wi)
        wmax = max(wmax, wi)
        pi = p[i]
        psum += pi
        pmin = min(pmin, pi)
        on = pi > 0.0
        act[i] = on
        if on:
            gsum += gi
            nact += 1
    return gsum, nact, wmin, wmax, psum, pmin


@nb.njit(cache=True, nogil=True)
def _shift_pass(g: np.ndarray, act: np.ndarray, gbar: float) -> tuple:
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
        if act[i]:
            gap_on = max(gap_on, abs(gi))
            G += gi * gi
        else:
            pen = max(pen, -gi)
    return gap_on, pen, G, gmin, gmax


@nb.njit(cache=True, nogil=True)
def _direction_pass(g: np.ndarray, act: np.ndarray, t: np.ndarray, beta: float) -> None:
    """``t = g + beta t`` on the contact set, 0 off it (in place)."""
    for i in range(t.size):
        t[i] = g[i] + beta * t[i] if act[i] else 0.0


@nb.njit(cache=True, nogil=True)
def _step_length(r: np.ndarray, t: np.ndarray, g: np.ndarray, act: np.ndarray) -> float:
    """``tau = (g . t) / ((r - mean r) . t)`` over the contact set (0 when the denominator vanishes), in one
    pass: ``(r - mean r) . t = r . t - mean r sum t``."""
    rsum = 0.0
    tsum = 0.0
    rt = 0.0
    gt = 0.0
    nact = 0
    for i in range(r.size):
        if act[i]:
            ri = r[i]
            ti = t[i]
            rsum += ri
            tsum += ti
            rt += ri * ti
            gt += g[i] * ti
            nact += 1
    den = rt - rsum / max(nact, 1) * tsum
    return gt / den if den != 0.0 else 0.0


@nb.njit(cache=True, nogil=True)
def _update_pass(p: np.ndarray, t: np.ndarray, g: np.ndarray, scale: float, tau: float) -> tuple:
    """``p = max(scale p - tau t, 0)``, then ``p -= tau g`` where the new ``p`` is 0 and ``g < 0`` (the
    overlapping pixels). Returns the number of overlapping pixels and ``sum p``."""
    overlap = 0
    psum = 0.0
    for i in range(p.size):
        pi = max(scale * p[i] - tau * t[i], 0.0)
        if pi == 0.0 and g[i] < 0.0:
            pi = -tau * g[i]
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
    act = np.empty(shape, dtype=np.bool_)
    work = op.workspace()
    pv, wv, gv, tv, rv, av = (a.reshape(-1) for a in (p, w, g, t, r, act))
    g_old, delta, scale = 1.0, 0.0, 1.0
    resid = np.inf
    for it in range(1, max_iter + 1):
        # p holds the pressure over scale (its load normalisation is pending): A (scale p) = scale A p
        op.apply_into(p, w, work)
        gsum, nact, wmin, wmax, psum, pmin = _gap_pass(wv, fr, pv, scale, gv, av)
        gbar = gsum / nact if nact else 0.0
        gap_on, pen, G, gmin, gmax = _shift_pass(gv, av, gbar)
        # complementarity_residual of (p, g, w): gap on / penetration off the set over the displacement
        # range (the gap's range when w is uniform), tension over the mean contact pressure, force balance
        wr = scale * (wmax - wmin)
        span = wr if wr > 0.0 else max(gmax - gmin, float(np.finfo(float).tiny))
        ten = max(-scale * pmin, 0.0) / (load / (d2 * max(1, nact)))
        resid = max(gap_on / span, pen / span, ten, abs(d2 * scale * psum - load) / load)
        if resid <= tol:
            p *= scale
            w *= scale
            return p, gbar, w, it, resid
        _direction_pass(gv, av, tv, delta * (G / g_old))
        g_old = G
        op.apply_into(t, r, work)
        tau = _step_length(rv, tv, gv, av)
        overlap, psum = _update_pass(pv, tv, gv, scale, tau)
        delta = 0.0 if overlap else 1.0
        scale = load / (d2 * psum)
    return p * scale, math.nan, w * scale, max_iter, resid
