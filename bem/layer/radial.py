"""The radial correction of a layer's point kernel (physics.md §9): the layer on a rigid base has the
half-space's compliance times ``F(|k| t, nu)`` (:mod:`bem.layer.compliance`), so its point kernel is the
half-space's ``1/r`` plus a correction,

    ``w(x) = (1 - nu^2)/(pi E) iint p(xi) [1/rho + c(rho)] dxi``,
    ``c(r) = int_0^inf (F(kt) - 1) J0(k r) dk = C(r/t)/t``,

the Hankel transform of ``F - 1`` (the 2-D inverse transform of ``2 (1 - nu^2)/(E k) (F - 1)`` with
physics.md §3's convention). ``C`` is bounded and analytic (``F - 1`` decays like ``e^{-2x}``, so ``C`` is
analytic in the strip ``|Im rho| < 2``), and ``C(rho) = -1/rho + H(rho)`` with ``H`` exponentially small
(the layer's kernel ``1/rho + c`` is local: the rigid base carries the load within a few ``t``). ``C`` is
computed once per ``(nu, base)`` by composite Gauss–Legendre quadrature in ``x = kt`` (integrand smooth,
truncated where ``|F - 1| < 1e-18``), represented by Chebyshev interpolants on unit panels of ``rho`` up to
the cut-off ``rho_cut`` beyond which ``|H| < 1e-15 |C(0)|`` (the quadrature noise is ~2e-16), and by
``-1/rho`` beyond.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numba as nb
import numpy as np
import scipy.special

from bem.layer.compliance import check_base, compliance_factor_minus_one

#: Quadrature of C(rho) = int (F - 1) J0(x rho) dx: panels in x = kt and the truncation of the x range.
_X_PANEL = 0.1
_X_MAX = 25.0
_GL_X = np.polynomial.legendre.leggauss(20)
#: Chebyshev representation of C on panels [j, j + 1] in rho = r/t; cut-off search range and threshold.
_RHO_PANEL = 1.0
_DEG = 18
_RHO_SCAN = 80.0
_H_TOL = 1e-15
#: Points per block in the vectorised quadrature (memory bound).
_BLOCK = 1 << 21


def _check_thickness(thickness: float) -> float:
    if not (np.isfinite(thickness) and thickness > 0.0):
        raise ValueError(f"thickness = {thickness!r}: must be finite and > 0")
    return float(thickness)


# --------------------------------------------------------------------------------------------------
# The radial correction C(rho)
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Radial:
    coeffs: np.ndarray  # (panels, _DEG + 1) Chebyshev coefficients of C on [j, j + 1]
    cut: float  # rho_cut: C = -1/rho beyond
    c0: float  # C(0)


def _hankel_quadrature(rho: np.ndarray, nu: float, base: str) -> np.ndarray:
    """``C(rho) = int_0^{X_MAX} (F(x) - 1) J0(x rho) dx`` by composite Gauss–Legendre (absolute error
    ~1e-16: smooth integrand, panels 0.1 wide resolve J0 up to rho ~ 150)."""
    g, w = _GL_X
    edges = np.arange(0.0, _X_MAX + 0.5 * _X_PANEL, _X_PANEL)
    half = 0.5 * _X_PANEL
    x = ((edges[:-1] + half)[:, None] + half * g).ravel()
    wx = np.tile(half * w, edges.size - 1) * compliance_factor_minus_one(x, nu, base)
    out = np.empty(rho.size)
    step = max(1, _BLOCK // x.size)
    for i in range(0, rho.size, step):
        out[i : i + step] = wx @ scipy.special.j0(np.outer(x, rho[i : i + step]))
    return out


@lru_cache(maxsize=16)
def _radial(nu: float, base: str) -> _Radial:
    """``C`` for ``(nu, base)`` (frictionless: ``nu`` ignored, pass 0)."""
    scan = np.arange(0.25, _RHO_SCAN, 0.25)
    H = _hankel_quadrature(scan, nu, base) + 1.0 / scan
    c0 = float(_hankel_quadrature(np.zeros(1), nu, base)[0])
    big = np.nonzero(np.abs(H) > _H_TOL * abs(c0))[0]
    if big.size and scan[big[-1]] > _RHO_SCAN - 10.0:
        raise RuntimeError(
            f"layer kernel (nu = {nu}, base = {base!r}) does not decay within rho = {_RHO_SCAN}"
        )
    cut = float(math.ceil((scan[big[-1]] if big.size else 1.0) + 1.0))
    panels = int(round(cut / _RHO_PANEL))
    nodes = 0.5 * (1.0 - np.cos((2.0 * np.arange(_DEG + 1) + 1.0) * np.pi / (2.0 * (_DEG + 1))))
    rho = (_RHO_PANEL * (np.arange(panels)[:, None] + nodes[None, :])).ravel()
    vals = _hankel_quadrature(rho, nu, base).reshape(panels, _DEG + 1)
    V = np.polynomial.chebyshev.chebvander(2.0 * nodes - 1.0, _DEG)
    coeffs = np.linalg.solve(V, vals.T).T
    coeffs.flags.writeable = False
    return _Radial(coeffs=coeffs, cut=cut, c0=c0)


def _radial_for(nu: float, base: str) -> _Radial:
    check_base(base)
    if not (np.isfinite(nu) and 0.0 <= nu <= 0.5):
        raise ValueError(f"nu = {nu!r}: must be in [0, 0.5]")
    return _radial(0.0 if base == "frictionless" else float(nu), base)


def _eval_C(rad: _Radial, rho: np.ndarray) -> np.ndarray:
    """``C(rho)`` at an array of ``rho >= 0`` (Clenshaw on the panel of each point)."""
    out = np.empty(rho.shape)
    inside = rho < rad.cut
    with np.errstate(divide="ignore"):
        out[~inside] = -1.0 / rho[~inside]
    r = rho[inside]
    idx = np.minimum((r / _RHO_PANEL).astype(np.intp), rad.coeffs.shape[0] - 1)
    u = 2.0 * (r / _RHO_PANEL - idx) - 1.0
    c = rad.coeffs[idx]
    b1 = np.zeros_like(u)
    b2 = np.zeros_like(u)
    for j in range(_DEG, 0, -1):
        b1, b2 = c[:, j] + 2.0 * u * b1 - b2, b1
    out[inside] = c[:, 0] + u * b1 - b2
    return out


@nb.njit(cache=True, nogil=True)
def _C_scalar(rho: float, coeffs: np.ndarray, cut: float) -> float:
    """``C(rho)``: Clenshaw on the panel of ``rho`` below the cut-off, ``-1/rho`` beyond."""
    if rho >= cut:
        return -1.0 / rho
    i = min(int(rho / _RHO_PANEL), coeffs.shape[0] - 1)
    u = 2.0 * (rho / _RHO_PANEL - i) - 1.0
    b1 = 0.0
    b2 = 0.0
    for j in range(coeffs.shape[1] - 1, 0, -1):
        b0 = coeffs[i, j] + 2.0 * u * b1 - b2
        b2 = b1
        b1 = b0
    return coeffs[i, 0] + u * b1 - b2


def layer_correction_kernel(
    r: np.ndarray | float, thickness: float, nu: float, base: str = "bonded"
) -> np.ndarray:
    """Correction ``c(r) = int_0^inf (F(kt) - 1) J0(k r) dk`` (1/length) of the layer's point kernel.

    Parameters
    ----------
    r : array_like
        Radial distance on the surface (length), ``>= 0``.
    thickness : float
        Layer thickness ``t`` (length).
    nu : float
        Poisson's ratio in ``[0, 1/2]``.
    base : {"bonded", "frictionless"}
        Condition at the rigid base.

    Returns
    -------
    numpy.ndarray
        ``c(r)``; bounded (``c(0) = C(0)/t < 0``), ``c = -1/r`` beyond ``rho_cut t``. The layer's point
        kernel is ``(1 - nu^2)/(pi E) [1/r + c(r)]`` (displacement per unit force).
    """
    t = _check_thickness(thickness)
    rr = np.asarray(r, dtype=float)
    if np.any(~(rr >= 0.0)):
        raise ValueError("r: must be >= 0")
    rad = _radial_for(nu, base)
    return _eval_C(rad, rr.ravel() / t).reshape(rr.shape) / t


def layer_point_kernel(
    r: np.ndarray | float, thickness: float, nu: float, base: str = "bonded"
) -> np.ndarray:
    """The layer's Green's function ``1/r + c(r)`` (1/length; times ``(1 - nu^2)/(pi E)`` it is the surface
    displacement per unit normal force). Singular like ``1/r`` at 0, exponentially small beyond a few
    ``t``; parameters as :func:`layer_correction_kernel`."""
    rr = np.asarray(r, dtype=float)
    with np.errstate(divide="ignore"):
        return 1.0 / rr + layer_correction_kernel(rr, thickness, nu, base)


def correction_cutoff(nu: float, base: str = "bonded") -> float:
    """``rho_cut`` (dimensionless, in units of ``t``): beyond ``rho_cut t`` the layer's point kernel is below
    ``1e-15 |C(0)|/t`` and is taken as zero."""
    return _radial_for(nu, base).cut
