"""Polonsky & Keer's constrained conjugate gradients (Wear 231 (1999) 206) on a height map's grid: the
load-controlled frictionless contact of a symmetric operator (:mod:`bem.surface.solver`), plain or
preconditioned.

One plain iteration is two operator products (:meth:`bem.surface.operator.SurfaceOperator.apply_into`, into
buffers allocated once) and five passes over the grid, each a compiled loop that fuses what would be
several numpy expressions with their temporaries: the gap and its mean over the contact set, the
complementarity residual (:func:`bem.surface.solver.complementarity_residual`, the same quantity), the
conjugate direction, the step length, the projected update. The load normalisation of the pressure is a
factor carried to the next product and update (the product is linear: ``A (s p) = s A p``), not a pass.

Preconditioned (the FFT preconditioner of Vollebregt, J. Comput. Phys. 257 (2014) 333, in Polonsky &
Keer's iteration): the conjugate directions are built from ``z = P_S M P_S g`` instead of the gap ``g``,
``P_S`` the restriction to the contact set ``S`` and ``M`` the operator's circulant inverse
(:meth:`~bem.surface.operator.SurfaceOperator.inverse_into`, the ``|q|``-type multiplier ``1/S(k)``, one
more product per iteration), less its mean over ``S``: the direction keeps the load (``sum_S t = 0``) and
``g . z = g_S . M g_S >= 0`` (``M`` is positive on zero-mean fields), so ``beta = (g . z) / (g . z)_old``
is Fletcher-Reeves for the preconditioned system. ``M`` inverts the operator exactly on full contact and
approximately away from the set's edges, so the directions resolve all wavelengths at once; the plain
iteration's count grows with the resolution (150, 389, 1794 at 512², 1024², 4096² on
benchmarks/bench_surface.py's map), the preconditioned one's much less (docs/performance.md). A pixel that
penetrates off the set joins it with ``-tau (t . t)/(t . A t) g``: the plain iteration's ``-tau g`` in
pressure units (there ``t ~ g``, here ``t ~ M g`` is a pressure and ``tau`` dimensionless); a joining
pixel's own compliance instead, ``-g / A_ii``, overshoots when neighbours join together (measured: the
iteration stalls at 77 % contact on a 512² map of 20 %). The conjugacy restarts only when more than
:data:`RESTART_FRACTION` of the set joins at once.

Precision: preconditioned, the circulant inverse and the search product ``A t`` run in single precision
(float32 and complex64 transforms: ``inverse_into`` and ``apply_into`` with float32 outputs), the gap's
product ``A p`` in double. The two only shape the direction and its step, while the gap, and with it the
residual, the stopping test and the result, is formed anew in double precision each iteration (measured on
benchmarks/bench_surface.py's 1024² map, tol 1e-6: the same 30 + 37 iterations as in double precision,
residual 8.4333e-7 against 8.4347e-7).

Units: pressure force/length^2, gaps and displacements length, ``load`` force, ``pixel`` length.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from bem.surface.operator import SurfaceOperator

#: Preconditioned iteration: the conjugacy restarts when more than this fraction of the contact set joins
#: it in one step (the plain iteration restarts on any join, Polonsky & Keer's rule). Restarting on every
#: join reduces the preconditioned iteration to steepest descent while a few edge pixels keep joining:
#: measured on benchmarks/bench_surface.py's map, tol 1e-6, 49 / 99 iterations at 512² / 1024² against 28 /
#: 41 with 0.01, 29 / 39 with 0.03 and 30 / 38 never restarting.
RESTART_FRACTION = 0.01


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
def _shift_pass(g: np.ndarray, act: np.ndarray, gbar: float, m: np.ndarray) -> tuple:
    """``g -= gbar`` in place and, when ``m`` is not empty, ``m = g`` on the contact set, 0 off it (the
    preconditioner's input). Returns ``max |g|`` on the contact set, the largest penetration ``max(-g, 0)``
    off it, ``sum g^2`` on it, ``min g`` and ``max g``."""
    mask = m.size > 0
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
        if mask:
            m[i] = gi if act[i] else 0.0
    return gap_on, pen, G, gmin, gmax


@nb.njit(cache=True, nogil=True)
def _preconditioned_sums(z: np.ndarray, g: np.ndarray, act: np.ndarray) -> tuple:
    """Over the contact set: the mean of ``z`` and ``g . (z - mean z)``."""
    zsum = 0.0
    gz = 0.0
    gsum = 0.0
    nact = 0
    for i in range(z.size):
        if act[i]:
            zsum += z[i]
            gz += g[i] * z[i]
            gsum += g[i]
            nact += 1
    zbar = zsum / max(nact, 1)
    return zbar, gz - zbar * gsum


@nb.njit(cache=True, nogil=True)
def _direction_pass(g: np.ndarray, act: np.ndarray, t: np.ndarray, beta: float, shift: float) -> None:
    """``t = g - shift + beta t`` on the contact set, 0 off it (in place)."""
    for i in range(t.size):
        t[i] = g[i] - shift + beta * t[i] if act[i] else 0.0


@nb.njit(cache=True, nogil=True)
def _step_length(r: np.ndarray, t: np.ndarray, g: np.ndarray, act: np.ndarray) -> tuple:
    """``tau = (g . t) / ((r - mean r) . t)`` over the contact set (0 when the denominator vanishes), in one
    pass: ``(r - mean r) . t = r . t - mean r sum t``. Returns ``tau`` and ``(t . t) / ((r - mean r) . t)``,
    the step that moves a pressure ``t`` by the gap ``A t`` it produces (0 with ``tau``)."""
    rsum = 0.0
    tsum = 0.0
    rt = 0.0
    gt = 0.0
    tt = 0.0
    nact = 0
    for i in range(r.size):
        if act[i]:
            ri = r[i]
            ti = t[i]
            rsum += ri
            tsum += ti
            rt += ri * ti
            gt += g[i] * ti
            tt += ti * ti
            nact += 1
    den = rt - rsum / max(nact, 1) * tsum
    if den == 0.0:
        return 0.0, 0.0
    return gt / den, tt / den


@nb.njit(cache=True, nogil=True)
def _update_pass(
    p: np.ndarray, t: np.ndarray, g: np.ndarray, scale: float, tau: float, join: float
) -> tuple:
    """``p = max(scale p - tau t, 0)``, then ``p = -join g`` where the new ``p`` is 0 and ``g < 0`` (the
    overlapping pixels). Returns the number of overlapping pixels and ``sum p``."""
    overlap = 0
    psum = 0.0
    for i in range(p.size):
        pi = max(scale * p[i] - tau * t[i], 0.0)
        if pi == 0.0 and g[i] < 0.0:
            pi = -join * g[i]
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
    precondition: bool = False,
) -> tuple[np.ndarray, float, np.ndarray, int, float]:
    """Polonsky & Keer's CG on the gap ``g = f - D + A p`` (``f``: rigid surface, length), stopped when the
    complementarity residual of the iterate is at most ``tol`` (dimensionless). Start: ``p0`` clipped at 0,
    else the uniform pressure; both scaled to the ``load`` (force). ``precondition``: the conjugate
    directions from the preconditioned gap (module docstring). Returns ``(p, D, w, iterations,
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
    act = np.empty(shape, dtype=np.bool_)
    # r = A t, and the preconditioner's input m (the gap on the set) and output z: preconditioned, r and z in
    # single precision (module docstring)
    r = np.empty(shape, dtype=np.float32 if precondition else float)
    m = np.empty(shape) if precondition else np.empty((0, 0))
    z = np.empty(shape if precondition else (0, 0), dtype=np.float32)
    work = op.workspace()
    work_single = op.workspace(single=True) if precondition else ()
    pv, wv, gv, tv, rv, av, mv = (a.reshape(-1) for a in (p, w, g, t, r, act, m))
    g_old, delta, scale = 1.0, 0.0, 1.0
    resid = np.inf
    for it in range(1, max_iter + 1):
        # p holds the pressure over scale (its load normalisation is pending): A (scale p) = scale A p
        op.apply_into(p, w, work)
        gsum, nact, wmin, wmax, psum, pmin = _gap_pass(wv, fr, pv, scale, gv, av)
        gbar = gsum / nact if nact else 0.0
        gap_on, pen, G, gmin, gmax = _shift_pass(gv, av, gbar, mv)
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
        if precondition:
            zv = op.inverse_into(m, z, work_single).reshape(-1)
            zbar, G = _preconditioned_sums(zv, gv, av)
            _direction_pass(zv, av, tv, delta * (G / g_old), zbar)
            op.apply_into(t, r, work_single)
        else:
            _direction_pass(gv, av, tv, delta * (G / g_old), 0.0)
            op.apply_into(t, r, work)
        g_old = G
        tau, stiff = _step_length(rv, tv, gv, av)
        overlap, psum = _update_pass(pv, tv, gv, scale, tau, tau * stiff if precondition else tau)
        delta = 0.0 if overlap > (RESTART_FRACTION * nact if precondition else 0) else 1.0
        scale = load / (d2 * psum)
    return p * scale, math.nan, w * scale, max_iter, resid
