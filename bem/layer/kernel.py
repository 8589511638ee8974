"""Surface influence of a layer of thickness ``t`` on a rigid base: the real-space point kernel and the
cell influence tables on the BEM lattice (physics.md §3, §9). Frame, signs and units:
:mod:`bem.conventions`; tables have the layout of :func:`bem.operator.influence.influence_table`.

The layer's elastic compliance is the half-space's times ``F(|k| t, nu)`` (:mod:`bem.layer.compliance`), so
its point kernel is the half-space's ``1/r`` plus a correction,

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

Viscoelastic layer: with constant ``nu`` the correspondence principle holds exactly, so the creep operator
of physics.md §3 acts on the layer's elastic kernel unchanged; per Prony term the delayed part is
``(k_j/V) int_0^inf exp(-s/ell_j) [1/rho + c](x + s, y) ds``, ``ell_j = V lambda_j``.

Cell tables (internally ``h = 1``, ``tau = t/h``):

* ``Ic(X, Y) = iint_cell c``: tensor Gauss–Legendre on sub-squares of side ``<= tau/2`` (``c`` varies on the
  scale ``t``), the order set by the strip of analyticity (error ~1e-16 of ``|C(0)|/tau``); where the whole
  cell lies beyond ``rho_cut t`` the correction is exactly ``-I`` (Love's cell integral), so the layer's
  elastic entry ``I + Ic`` is zero there.
* Delayed correction ``Dc = int_0^inf exp(-s/ell) Ic(X + s, Y) ds``: the recursion
  ``Dc(m) = Jc(m) + q Dc(m + 1)``, ``q = e^{-h/ell}``, run (by a linear filter) from the table's last column
  ``min(mx, M)`` down (``M`` the first column beyond the cut-off), started from ``Dc(min(mx, M) + 1)``: the
  path integral of ``Ic`` up to the cut-off (composite Gauss on panels of at most ``2t`` and ``4 ell``) plus
  ``-D`` there (the half-space's delayed integral of a smooth integrand: Gauss on panels graded with the
  distance to the cell); ``Jc(m) = int_0^h exp(-s/ell) Ic(m h + s, n h) ds`` by product integration
  (Chebyshev interpolation of ``Ic`` on sub-panels of length ``<= t/2``, integrated exactly against the
  exponential: uniform in ``ell``). The layer's delayed entry is ``D + Dc`` (``D``:
  :func:`bem.operator.influence.delayed_table`); behind the cut-off (``m < -M``) it is the exact continuation
  ``q^{-M - m} (D + Dc)(-M)`` (the kernel is zero there, only the memory of the load decays), and zero ahead
  of it and beyond it in ``y``. The same path integral gives the entries at arbitrary offsets
  (:func:`layer_influence_at`).

Cost: ``O(min(mx, M) min(my, M))`` correction entries, ``M ~ rho_cut t/h`` (``rho_cut`` is 17–45, largest
for a bonded nearly incompressible layer); each costs ``O(max(1, h/t)^3)`` kernel evaluations, so layers
thinner than a cell are the expensive case.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from functools import lru_cache

import numba as nb
import numpy as np
import scipy.signal
import scipy.special

from bem._runtime.parallel import run_blocks
from bem.conventions import EXP_TAIL
from bem.layer.compliance import check_base, compliance_factor, compliance_factor_minus_one
from bem.material.viscoelastic import Material
from bem.operator.influence import cell_integral, delayed_at, delayed_table, elastic_table

#: Quadrature of C(rho) = int (F - 1) J0(x rho) dx: panels in x = kt and the truncation of the x range.
_X_PANEL = 0.1
_X_MAX = 25.0
_GL_X = np.polynomial.legendre.leggauss(20)
#: Chebyshev representation of C on panels [j, j + 1] in rho = r/t; cut-off search range and threshold.
_RHO_PANEL = 1.0
_DEG = 18
_RHO_SCAN = 80.0
_H_TOL = 1e-15
#: Target of the quadrature orders chosen from the strip of analyticity (|Im| < 2 t).
_LOG_TOL = 37.0
#: Points per block in the vectorised kernel evaluations (memory bound).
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
        raise RuntimeError(f"layer kernel (nu = {nu}, base = {base!r}) does not decay within "
                           f"rho = {_RHO_SCAN}")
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


@nb.njit(cache=True, nogil=True)
def _cell_rule_block(lo: int, hi: int, x: np.ndarray, y: np.ndarray, gx: np.ndarray, gy: np.ndarray,
                     gw: np.ndarray, tau: float, coeffs: np.ndarray, cut: float, out: np.ndarray) -> None:
    """``out[i] = (1/tau) sum_q gw_q C(|(x_i, y_i) - (gx_q, gy_q)|/tau)`` for ``i`` in ``[lo, hi)``."""
    for i in range(lo, hi):
        acc = 0.0
        for q in range(gw.size):
            acc += gw[q] * _C_scalar(math.hypot(x[i] - gx[q], y[i] - gy[q]) / tau, coeffs, cut)
        out[i] = acc / tau


def layer_correction_kernel(r: np.ndarray | float, thickness: float, nu: float,
                            base: str = "bonded") -> np.ndarray:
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


def layer_point_kernel(r: np.ndarray | float, thickness: float, nu: float,
                       base: str = "bonded") -> np.ndarray:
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


# --------------------------------------------------------------------------------------------------
# Cell integrals of the correction (h = 1)
# --------------------------------------------------------------------------------------------------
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
        run_blocks(_cell_rule_block, near.size, np.ascontiguousarray(x[near]), np.ascontiguousarray(y[near]),
                   gx, gy, gw, float(tau), rad.coeffs, float(rad.cut), vals, cost=near.size * gw.size * 60)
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


def _delayed_correction(ell: float, tau: float, rad: _Radial, M: int, m_lo: int, rows: int) -> np.ndarray:
    """``Dc(m, n)`` (h = 1) for ``m = m_lo .. M``, ``n = 0 .. rows - 1``, shape ``(M - m_lo + 1, rows)``;
    ``M`` the first column of the recursion, started from ``Dc(M + 1, n)``: ``-D`` beyond the cut-off
    column, else the path integral :func:`_dc_path`."""
    nsub = max(1, math.ceil(2.0 / tau))
    L = 1.0 / nsub
    p = _order(0.5 * L, tau, _LOG_TOL)
    W = _product_weights(L, ell, p)
    nodes = L * _cheb_nodes01(p)
    ms = np.arange(m_lo, M + 1, dtype=float)
    n = np.arange(rows, dtype=float)
    sub = L * np.arange(nsub)
    xs = ms[:, None, None, None] + sub[None, None, :, None] + nodes[None, None, None, :]
    xs = np.broadcast_to(xs, (ms.size, rows, nsub, p))
    ys = np.broadcast_to(n[None, :, None, None], xs.shape)
    ic = _cell_correction(np.ascontiguousarray(xs).ravel(), np.ascontiguousarray(ys).ravel(), tau, rad)
    phase = np.exp(-sub / ell)
    jc = np.einsum("mnsk,s,k->mn", ic.reshape(xs.shape), phase, W)
    if M + 1 >= rad.cut * tau + 0.5:
        tail = -_smooth_tail(float(M + 1), n, ell)
    else:
        tail = _dc_path(np.full(rows, M + 1.0), n, ell, tau, rad)
    q = math.exp(-1.0 / ell)
    # Dc(m) = Jc(m) + q Dc(m + 1), from m = M down: a first-order recursive filter on the reversed rows
    rev = jc[::-1]
    out, _ = scipy.signal.lfilter([1.0], [1.0, -q], rev, axis=0, zi=(q * tail)[None, :])
    return out[::-1]


# --------------------------------------------------------------------------------------------------
# Layer tables (h = 1)
# --------------------------------------------------------------------------------------------------
def _extent_cut(tau: float, rad: _Radial) -> int:
    """First column ``M`` with the layer kernel zero on and beyond it (cells)."""
    return math.ceil(rad.cut * tau + 0.5)


def _elastic_layer1(tau: float, rad: _Radial, mx: int, my: int) -> np.ndarray:
    """``I + Ic`` (h = 1), shape ``(2 mx + 1, 2 my + 1)``; zero where the cell is beyond the cut-off."""
    M = _extent_cut(tau, rad)
    ex, ey = min(mx, M), min(my, M)
    m, n = np.meshgrid(np.arange(ex + 1.0), np.arange(ey + 1.0), indexing="ij")
    quarter = elastic_table(1.0, ex, ey)[ex:, ey:] + _cell_correction(m.ravel(), n.ravel(), tau,
                                                                        rad).reshape(m.shape)
    out = np.zeros((2 * mx + 1, 2 * my + 1))
    im = np.abs(np.arange(-ex, ex + 1))
    iy = np.abs(np.arange(-ey, ey + 1))
    out[mx - ex : mx + ex + 1, my - ey : my + ey + 1] = quarter[np.ix_(im, iy)]
    return out


def _delayed_layer1(ell: float, tau: float, rad: _Radial, mx: int, my: int) -> np.ndarray:
    """``D + Dc`` (h = 1), shape ``(2 mx + 1, 2 my + 1)``."""
    M = _extent_cut(tau, rad)
    ex, ey = min(mx, M), min(my, M)
    dc = _delayed_correction(ell, tau, rad, ex, -ex, ey + 1)  # rows m = -ex .. ex
    tot = delayed_table(1.0, ell, ex, ey)[:, ey:] + dc[: 2 * ex + 1]  # m = -ex .. ex, n = 0 .. ey
    half = np.zeros((2 * mx + 1, ey + 1))
    half[mx - ex : mx + ex + 1] = tot
    if mx > M:  # behind the cut-off: the memory of the load decays, q^(-M - m)
        k = np.arange(mx - M, 0, -1, dtype=float)  # m = -mx .. -M - 1  ->  -M - m
        half[: mx - M] = np.exp(-k / ell)[:, None] * tot[0][None, :]
    out = np.zeros((2 * mx + 1, 2 * my + 1))
    cols = np.arange(-ey, ey + 1)
    out[:, my - ey : my + ey + 1] = half[:, np.abs(cols)]
    return out


_CACHE: dict[tuple, dict[tuple[int, int], np.ndarray]] = {}
_CACHE_KEYS = 16
_CACHE_LOCK = threading.Lock()


def _check_common(material: Material, velocity: float, h: float, mx: int, my: int, thickness: float,
                  base: str) -> None:
    if not (np.isfinite(h) and h > 0.0):
        raise ValueError(f"h = {h!r}: must be finite and > 0")
    if int(mx) != mx or int(my) != my or mx < 0 or my < 0:
        raise ValueError(f"(mx, my) = ({mx!r}, {my!r}): must be non-negative integers")
    if not (velocity >= 0.0):
        raise ValueError(f"velocity = {velocity!r}: must be >= 0 (0 = relaxed, inf = instantaneous)")
    _check_thickness(thickness)
    check_base(base)


def _layer_table(material: Material, velocity: float, h: float, mx: int, my: int, thickness: float,
                 rad: _Radial) -> np.ndarray:
    """The uncached table of :func:`layer_influence_table`."""
    tau = thickness / h
    pref = (1.0 - material.nu**2) / (np.pi * material.E)
    el = h * _elastic_layer1(tau, rad, mx, my)
    if material.is_elastic or np.isinf(velocity):
        return pref * el
    if velocity == 0.0:
        return (pref * material.c_eff) * el
    arr = el
    for k, lam in zip(material.k, material.lam, strict=True):
        if k > 0.0:
            arr = arr + (k / velocity) * h * h * _delayed_layer1(velocity * lam / h, tau, rad, mx, my)
    return pref * arr


def layer_influence_table(material: Material, velocity: float, h: float, mx: int, my: int, thickness: float,
                          base: str = "bonded") -> np.ndarray:
    """Displacement per unit pressure (length^3/force) of cell ``(0, 0)`` at ``(m h, n h)`` on a layer.

    The layer analogue of :func:`bem.operator.influence.influence_table` (same layout, signs and units):
    its table plus the layer correction,
    ``A = (1 - nu^2)/(pi E) [(I + Ic) + sum_j (k_j/V) (D_j + Dc_j)]`` (module docstring).

    Parameters
    ----------
    material : Material
        Instantaneous ``E`` (force/length^2), constant ``nu``, Prony creep terms.
    velocity : float
        Sliding speed ``V`` (length/time); ``0`` relaxed (long-term moduli), ``inf`` instantaneous.
    h : float
        Cell side (length).
    mx, my : int
        Extent: ``|m| <= mx``, ``|n| <= my``.
    thickness : float
        Layer thickness ``t`` (length).
    base : {"bonded", "frictionless"}
        Condition at the rigid base.

    Returns
    -------
    numpy.ndarray
        Shape ``(2 mx + 1, 2 my + 1)``, entry ``[m + mx, n + my]``; read-only, cached by
        ``(h, E, nu, terms, V, t, base)`` (a smaller extent is a slice of a cached larger table).
    """
    _check_common(material, velocity, h, mx, my, thickness, base)
    mx, my = int(mx), int(my)
    rad = _radial_for(material.nu, base)
    terms = tuple(zip(material.k.tolist(), material.lam.tolist(), strict=True))
    key = (float(h), float(material.E), float(material.nu), terms, float(velocity), float(thickness), base)
    with _CACHE_LOCK:
        tables = _CACHE.get(key)
        if tables is None:
            if len(_CACHE) >= _CACHE_KEYS:
                del _CACHE[next(iter(_CACHE))]
            tables = _CACHE[key] = {}
        hit = tables.get((mx, my))
        known = list(tables.items())
    if hit is not None:
        return hit
    for (bx, by), big in known:
        if bx >= mx and by >= my:
            arr = big[bx - mx : bx + mx + 1, by - my : by + my + 1]
            break
    else:
        arr = _layer_table(material, velocity, h, mx, my, thickness, rad)
        arr.flags.writeable = False
    with _CACHE_LOCK:
        tables[(mx, my)] = arr
    return arr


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


def _delayed_layer_points(x: np.ndarray, y: np.ndarray, ell: float, tau: float, rad: _Radial) -> np.ndarray:
    """``D + Dc`` (h = 1) at arbitrary points (1-d arrays): zero where the path ``(x + s, y)`` stays beyond
    the cut-off, the exact exponential continuation behind it, and in between ``D + Dc`` with ``D`` by
    :func:`bem.operator.influence.delayed_at` and ``Dc`` by :func:`_dc_path`."""
    out = np.zeros(x.size)
    xc = rad.cut * tau + 0.5
    live = (np.abs(y) - 0.5 <= rad.cut * tau) & (x < xc)
    if not np.any(live):
        return out
    xe = np.maximum(x[live], -xc)  # behind -xc the kernel is zero: continue exponentially from there
    decay = np.exp((x[live] - xe) / ell)
    pts, inv = np.unique(np.stack([xe, y[live]], axis=1), axis=0, return_inverse=True)
    tot = delayed_at(1.0, ell, pts[:, 0], pts[:, 1]) + _dc_path(pts[:, 0], pts[:, 1], ell, tau, rad)
    out[live] = decay * tot[inv.ravel()]
    return out


def layer_influence_at(material: Material, velocity: float, h: float, X: np.ndarray | float,
                       Y: np.ndarray | float, thickness: float, base: str = "bonded") -> np.ndarray:
    """Displacement per unit pressure (length^3/force) of the cell at the origin seen from arbitrary real
    offsets ``(X, Y)`` (length) on a layer: the definition of :func:`layer_influence_table` at any point
    (the analogue of :func:`bem.operator.influence.influence_at`; the same quadratures, ~1e-10 relative).
    Parameters as :func:`layer_influence_table`; broadcasts ``X`` against ``Y``."""
    _check_common(material, velocity, h, 0, 0, thickness, base)
    rad = _radial_for(material.nu, base)
    tau = thickness / h
    x, y = np.broadcast_arrays(np.asarray(X, dtype=float) / h, np.asarray(Y, dtype=float) / h)
    shape = x.shape
    x = np.ascontiguousarray(x).ravel()
    y = np.ascontiguousarray(y).ravel()
    el = np.zeros(x.size)
    dist = np.hypot(np.maximum(np.abs(x) - 0.5, 0.0), np.maximum(np.abs(y) - 0.5, 0.0))
    near = dist <= rad.cut * tau
    el[near] = cell_integral(x[near], y[near], 1.0) + _cell_correction(x[near], y[near], tau, rad)
    pref = (1.0 - material.nu**2) / (np.pi * material.E)
    if material.is_elastic or np.isinf(velocity):
        out = pref * h * el
    elif velocity == 0.0:
        out = pref * material.c_eff * h * el
    else:
        acc = h * el
        for k, lam in zip(material.k, material.lam, strict=True):
            if k > 0.0:
                acc = acc + (k / velocity) * h * h * _delayed_layer_points(x, y, velocity * lam / h, tau, rad)
        out = pref * acc
    return out.reshape(shape)


def layer_influence_table_strided(material: Material, velocity: float, h: float, sx: int, sy: int, mx: int,
                                  my: int, thickness: float, base: str = "bonded") -> np.ndarray:
    """Every ``sx``-th entry in x and ``sy``-th in y of :func:`layer_influence_table` (length^3/force),
    ``|m| <= mx``, ``|n| <= my``: the coarse lattice of a far field. The kernel is zero beyond the cut-off in
    y, so only the fine rows up to it are computed (memory ``O(mx sx min(my sy, rho_cut t/h))``); not
    cached. Shape ``(2 mx + 1, 2 my + 1)``, entry ``[m + mx, n + my]``."""
    _check_common(material, velocity, h, mx, my, thickness, base)
    if int(sx) != sx or int(sy) != sy or sx < 1 or sy < 1:
        raise ValueError(f"(sx, sy) = ({sx!r}, {sy!r}): must be integers >= 1")
    mx, my, sx, sy = int(mx), int(my), int(sx), int(sy)
    rad = _radial_for(material.nu, base)
    ny = min(my, _extent_cut(thickness / h, rad) // sy + 1)  # coarse rows that can be nonzero
    fine = _layer_table(material, velocity, h, mx * sx, ny * sy, thickness, rad)
    out = np.zeros((2 * mx + 1, 2 * my + 1))
    out[:, my - ny : my + ny + 1] = fine[::sx, ::sy]
    return out


def layer_periodic_compliance(material: Material, velocity: float, h: float, nx: int, ny: int,
                              thickness: float, base: str = "bonded") -> np.ndarray:
    """Fourier multiplier of the layer on a periodic ``nx x ny`` grid of spacing ``h`` (length^3/force).

    ``w = ifft2(M * fft2(p))`` is the surface displacement (positive into the body) of the periodic pressure
    whose trigonometric interpolant passes through the samples ``p`` (``[ix, iy]``, x = sliding direction):
    ``M(k) = 2 (1 - nu^2)/(E |k|) F(|k| t, nu) [1 + sum_j kappa_j/(1 - i k_x V lambda_j)]``
    (physics.md §3, §9), ``k`` the DFT wavenumbers (``numpy.fft.fftfreq`` order). The mean (``k = 0``) is
    the uniform pressure on the infinite periodic layer: uniaxial strain,
    ``t (1 + nu)(1 - 2 nu)/(E (1 - nu))`` for both bases (the periodic lateral displacement has zero mean
    strain), times ``c_eff`` (fully relaxed). ``velocity`` ``0`` gives ``c_eff`` everywhere, ``inf`` the
    instantaneous compliance. Complex array of shape ``(nx, ny)``.
    """
    _check_common(material, velocity, h, 0, 0, thickness, base)
    if int(nx) != nx or int(ny) != ny or nx < 1 or ny < 1:
        raise ValueError(f"(nx, ny) = ({nx!r}, {ny!r}): must be positive integers")
    nu = material.nu
    kx = 2.0 * np.pi * np.fft.fftfreq(int(nx), d=h)[:, None]
    ky = 2.0 * np.pi * np.fft.fftfreq(int(ny), d=h)[None, :]
    k = np.hypot(kx, ky)
    with np.errstate(divide="ignore", invalid="ignore"):
        el = 2.0 * (1.0 - nu**2) / (material.E * k) * compliance_factor(k * thickness, nu, base)
    el[0, 0] = thickness * (1.0 + nu) * (1.0 - 2.0 * nu) / (material.E * (1.0 - nu))
    if material.is_elastic or np.isinf(velocity):
        factor: np.ndarray = np.ones_like(kx, dtype=complex)
    elif velocity == 0.0:
        factor = np.full_like(kx, material.c_eff, dtype=complex)
    else:
        factor = material.sliding_factor(kx, velocity)
    return el * factor


def clear_cache() -> None:
    """Drop all cached layer tables."""
    with _CACHE_LOCK:
        _CACHE.clear()
