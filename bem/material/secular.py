"""Roots and residues of the secular functions of Prony interconversion, stable for any number of terms
and time constants over hundreds of decades.

In the log-time variable ``X = ln T`` both directions of the relaxation <-> creep conversion
(:mod:`bem.material.prony`) need the zeros of

    ``g(X) = 1 + sum_i w_i phi(X - L_i)``,   ``w_i > 0``, ``L_i = ln`` (time constant ``i``),

with ``phi = phi_creep(y) = -1/expm1(y)`` (relaxation -> creep: the zeros are the log retardation times)
or ``phi = phi_relax(y) = -1/expm1(-y)`` (creep -> relaxation: the zeros are the log relaxation times).
Each ``phi`` has one pole at ``y = 0`` and is monotone on both sides of it (increasing for
``phi_creep``, decreasing for ``phi_relax``), so ``g`` runs monotonically from one infinity to the other
between consecutive poles: **exactly one zero in each interval between poles**, and one more outside them
(above the largest pole for ``phi_creep``, below the smallest for ``phi_relax``, within
``ln(2 c)``, ``c = 1 + sum w_i``). No polynomial is formed (a product over the terms overflows beyond a
few dozen terms).

Numerics of one interval:

* the sign of ``g`` at the interval's midpoint tells which half holds the zero; the zero is then sought
  as an offset ``t`` from the nearer pole ``L_a``, so that every ``y_i = t + (L_a - L_i)`` and ``y_a = t``
  keep full relative accuracy however close the zero lies to the pole (a tiny amplitude puts it within
  ``~w_a`` of it);
* the function is scaled by ``|expm1(t)|`` (positive: the sign is kept), which removes the pole:
  ``|expm1(t)| phi_creep(t) = -sign(t)`` and ``|expm1(t)| phi_relax(t) = sign(t) e^t``;
* Brent's method (:func:`bracketed_root`: interpolation safeguarded by bisection) in
  ``s = ln |t|`` between ``LOG_OFFSET_MIN`` and the midpoint; the outer interval's far half is bracketed
  directly in ``X``.

The residues need the derivative of ``g``: ``dg/dX = sum_i w_i psi(X - L_i)`` with
``psi(y) = 1/(4 sinh^2(y/2))`` for both ``phi`` (a sum of positive terms: no cancellation, no overflow).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

#: Smallest offset ``ln |t|`` of a zero from its pole that is sought (``e^-700 ~ 1e-304``): a zero closer
#: than that belongs to a term whose amplitude is below double precision; it is put on the pole.
LOG_OFFSET_MIN = -700.0
#: Relative tolerance of the root finder (in ``ln |t|`` and in ``X``).
RTOL = 4.0 * np.finfo(float).eps

Kind = Literal["creep", "relax"]


def phi(y: np.ndarray, kind: Kind) -> np.ndarray:
    """``phi_creep(y) = -1/expm1(y)`` or ``phi_relax(y) = -1/expm1(-y)`` (dimensionless; pole at 0)."""
    with np.errstate(divide="ignore", over="ignore"):
        return -1.0 / np.expm1(y if kind == "creep" else -y)


def psi(y: np.ndarray) -> np.ndarray:
    """``d phi/dy`` up to sign: ``1/(4 sinh^2(y/2))`` (dimensionless, > 0; 0 where ``sinh`` overflows)."""
    with np.errstate(divide="ignore", over="ignore"):
        return 1.0 / (4.0 * np.sinh(0.5 * np.asarray(y)) ** 2)


@dataclass(frozen=True)
class SecularRoots:
    """The zeros of ``g`` (module docstring) as ``log_time = L_anchor + offset`` and the derivative there.

    ``log_time`` (n,): the zeros ``X_j`` (ln time, ascending); ``anchor`` (n,): the index of the pole each is
    measured from; ``offset`` (n,): ``X_j - L_anchor`` to full relative accuracy; ``slope`` (n,):
    ``sum_i w_i psi(X_j - L_i)`` (> 0).
    """

    log_time: np.ndarray
    anchor: np.ndarray
    offset: np.ndarray
    slope: np.ndarray


def _g(t: float, a: int, log_poles: np.ndarray, w: np.ndarray, kind: Kind) -> float:
    """``g`` at ``X = L_a + t``, unscaled."""
    y = t + (log_poles[a] - log_poles)
    y[a] = t
    return float(1.0 + np.sum(w * phi(y, kind)))


def _g_scaled(t: float, a: int, log_poles: np.ndarray, w: np.ndarray, kind: Kind) -> float:
    """``|expm1(t)| g(L_a + t)`` with the pole of term ``a`` cancelled analytically (same sign as ``g``)."""
    y = t + (log_poles[a] - log_poles)
    y[a] = 1.0  # placeholder: term a is added in closed form below
    scale = abs(math.expm1(t))
    terms = w * phi(y, kind)
    terms[a] = 0.0
    rest = scale * (1.0 + float(np.sum(terms)))
    pole = -math.copysign(1.0, t) if kind == "creep" else math.copysign(math.exp(t), t)
    return rest + float(w[a]) * pole


def bracketed_root(func: Callable[[float], float], lo: float, hi: float) -> float:
    """The zero of ``func`` in ``[lo, hi]``, where it changes sign: Brent's method (inverse quadratic
    interpolation and secant steps, each accepted only while it shrinks the bracket fast enough, else
    bisection; the algorithm of scipy's ``brentq``), to ``RTOL`` relative. Plain Python: no scipy import
    on this path (every viscoelastic contact solve builds a creep filter). Raises ``ArithmeticError``
    without a sign change."""
    xpre, xcur = float(lo), float(hi)
    fpre, fcur = func(xpre), func(xcur)
    if fpre == 0.0:
        return xpre
    if fcur == 0.0:
        return xcur
    if fpre * fcur > 0.0:
        raise ArithmeticError(f"no sign change in [{lo!r}, {hi!r}]")
    xblk = fblk = spre = scur = 0.0
    for _ in range(1000):
        if fpre * fcur < 0.0:
            xblk, fblk = xpre, fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre, xcur, xblk = xcur, xblk, xcur
            fpre, fcur, fblk = fcur, fblk, fcur
        delta = 0.5 * (1e-300 + RTOL * abs(xcur))
        sbis = 0.5 * (xblk - xcur)
        if fcur == 0.0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:  # secant
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:  # inverse quadratic interpolation
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2.0 * abs(stry) < min(abs(spre), 3.0 * abs(sbis) - delta):
                spre, scur = scur, stry
            else:
                spre = scur = sbis
        else:
            spre = scur = sbis
        xpre, fpre = xcur, fcur
        xcur += scur if abs(scur) > delta else math.copysign(delta, sbis)
        fcur = func(xcur)
    return xcur


def _near_pole(a: int, side: float, width: float, log_poles: np.ndarray, w: np.ndarray,
               kind: Kind) -> float:
    """The offset ``t`` (sign ``side``, ``|t| <= width``) of the zero next to pole ``a``."""
    def f(s: float) -> float:
        return _g_scaled(side * math.exp(s), a, log_poles, w, kind)

    hi = math.log(width)
    lo = min(LOG_OFFSET_MIN, hi - 1.0)
    f_lo, f_hi = f(lo), f(hi)
    if f_hi == 0.0:
        return side * width
    if f_lo == 0.0 or f_lo * f_hi > 0.0:  # closer than e^LOG_OFFSET_MIN: on the pole
        return 0.0
    s = bracketed_root(f, lo, hi)
    return side * math.exp(s)


def secular_roots(log_poles: np.ndarray, weights: np.ndarray, kind: Kind) -> SecularRoots:
    """All zeros of ``g(X) = 1 + sum_i w_i phi(X - L_i)`` (module docstring), one per pole.

    Parameters
    ----------
    log_poles
        ``L_i``, ln of the time constants (ln time), strictly ascending, finite.
    weights
        ``w_i > 0`` (dimensionless).
    kind
        ``"creep"`` (relaxation -> creep: zeros at the log retardation times) or ``"relax"`` (creep ->
        relaxation: zeros at the log relaxation times).

    Returns
    -------
    SecularRoots
        The zeros in ascending order and ``dg/dX`` there.
    """
    L = np.asarray(log_poles, dtype=float)
    w = np.asarray(weights, dtype=float)
    if L.ndim != 1 or L.shape != w.shape or L.size == 0:
        raise ValueError(f"log_poles and weights: equal 1-d non-empty arrays needed, got {L.shape}, "
                         f"{w.shape}")
    if not (np.all(np.isfinite(L)) and np.all(np.diff(L) > 0.0)):
        raise ValueError("log_poles: finite and strictly ascending needed")
    if not (np.all(np.isfinite(w)) and np.all(w > 0.0)):
        raise ValueError("weights: finite and > 0 needed")
    n = L.size
    c = 1.0 + float(np.sum(w))
    # g increases between poles for phi_creep (from -inf right of a pole to +inf left of the next), decreases
    # for phi_relax; the outer zero lies above the last pole (creep) or below the first (relax).
    rising = kind == "creep"
    anchors, offsets = np.empty(n, dtype=np.int64), np.empty(n)
    for k in range(n - 1):
        width = float(L[k + 1] - L[k])
        g_mid = _g(0.5 * width, k, L, w, kind)
        if g_mid == 0.0:
            anchors[k], offsets[k] = k, 0.5 * width
        elif (g_mid > 0.0) == rising:  # the zero is in the lower half: next to pole k, t > 0
            anchors[k], offsets[k] = k, _near_pole(k, 1.0, 0.5 * width, L, w, kind)
        else:
            anchors[k], offsets[k] = k + 1, _near_pole(k + 1, -1.0, 0.5 * width, L, w, kind)
    # the outer zero: within ln(2c) of the extreme pole (the sign at that bound is checked, widened if not)
    a, side = (n - 1, 1.0) if rising else (0, -1.0)
    reach = math.log(2.0 * c)
    while _g(side * reach, a, L, w, kind) <= 0.0 and reach < 1e4:
        reach *= 2.0
    g_mid = _g(side * 0.5 * reach, a, L, w, kind)
    if g_mid >= 0.0:  # g is -inf at the pole and > 0 at the bound: the zero is in the half next to the pole
        t = _near_pole(a, side, 0.5 * reach, L, w, kind)
    else:
        lo, hi = sorted((side * 0.5 * reach, side * reach))
        t = bracketed_root(lambda u: _g(u, a, L, w, kind), lo, hi)
    out = n - 1 if rising else 0
    inner = slice(0, n - 1) if rising else slice(1, n)
    anchors_all, offsets_all = np.empty(n, dtype=np.int64), np.empty(n)
    anchors_all[inner], offsets_all[inner] = anchors[: n - 1], offsets[: n - 1]
    anchors_all[out], offsets_all[out] = a, t
    y = offsets_all[:, None] + (L[anchors_all][:, None] - L[None, :])
    y[np.arange(n), anchors_all] = offsets_all
    slope = np.sum(w[None, :] * psi(y), axis=1)
    log_time = L[anchors_all] + offsets_all
    return SecularRoots(log_time=log_time, anchor=anchors_all, offset=offsets_all, slope=slope)
