"""Surface influence of a layer of thickness ``t`` on a rigid base: the cell influence tables on the BEM
lattice (physics.md §3, §9). Frame, signs and units:
:mod:`bem.conventions`; tables have the layout of :func:`bem.operator.influence.influence_table`.

The point kernel ``1/r + c(r)`` and its cut-off: :mod:`bem.layer.radial`; the cell integrals of ``c``:
:mod:`bem.layer.cells`.

Viscoelastic layer: with constant ``nu`` the correspondence principle holds exactly, so the creep operator
of physics.md §3 acts on the layer's elastic kernel unchanged; per Prony term the delayed part is
``(k_j/V) int_0^inf exp(-s/ell_j) [1/rho + c](x + s, y) ds``, ``ell_j = V lambda_j``.

Cell tables (internally ``h = 1``, ``tau = t/h``):

* elastic entry ``I + Ic`` (``I``: :func:`bem.operator.influence.elastic_table`; ``Ic``:
  :mod:`bem.layer.cells`), zero where the cell lies beyond the cut-off ``rho_cut t``.
* Delayed correction ``Dc = int_0^inf exp(-s/ell) Ic(X + s, Y) ds``: the recursion
  ``Dc(m) = Jc(m) + q Dc(m + 1)``, ``q = e^{-h/ell}``, run (by a linear filter) from the table's last column
  ``min(mx, M)`` down (``M`` the first column beyond the cut-off), started from ``Dc(min(mx, M) + 1)``: the
  path integral of ``Ic`` up to the cut-off (composite Gauss on panels of at most ``2t`` and ``4 ell``) plus
  ``-D`` there (the half-space's delayed integral of a smooth integrand: Gauss on panels graded with the
  distance to the cell); ``Jc(m) = int_0^h exp(-s/ell) Ic(m h + s, n h) ds`` by product integration
  (Chebyshev interpolation of ``Ic`` on sub-panels of length ``<= t/2``, integrated exactly against the
  exponential: uniform in ``ell``; for ``t >= 4 h`` the nodes' ``Ic`` come from Chebyshev panels ``t`` long
  along each row, :func:`bem.layer.cells._correction_on_rows`). The layer's delayed entry is ``D + Dc``
  (``D``: :func:`bem.operator.influence.delayed_table`); behind the cut-off (``m < -M``) it is the exact
  continuation ``q^{-M - m} (D + Dc)(-M)`` (the kernel is zero there, only the memory of the load
  decays), and zero ahead of it and beyond it in ``y``. The same path integral gives the entries at
  arbitrary offsets (:func:`layer_influence_at`).

Cost: ``O(min(mx, M) min(my, M))`` correction entries, ``M ~ rho_cut t/h`` (``rho_cut`` is 17–45, largest
for a bonded nearly incompressible layer); each costs ``O(max(1, h/t)^3)`` kernel evaluations, so layers
thinner than a cell are the expensive case.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import scipy.signal

from bem.layer.cells import (
    _LOG_TOL,
    _cell_correction,
    _cheb_nodes01,
    _correction_on_rows,
    _dc_path,
    _order,
    _product_weights,
    _smooth_tail,
)
from bem.layer.compliance import check_base
from bem.layer.radial import _check_thickness, _Radial, _radial_for
from bem.material.viscoelastic import Material
from bem.operator.extent_cache import ExtentCache
from bem.operator.influence import cell_integral, delayed_at, delayed_table, elastic_table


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
    xs = ms[:, None, None] + sub[None, :, None] + nodes[None, None, :]  # (m, sub-panel, node)
    ic = _correction_on_rows(xs.ravel(), rows, tau, rad).reshape(xs.shape + (rows,))
    phase = np.exp(-sub / ell)
    jc = np.einsum("mskn,s,k->mn", ic, phase, W)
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
    # Ic on the quarter: interpolated along the rows where that needs fewer kernel evaluations (t > 18 h)
    corr = _correction_on_rows(np.arange(ex + 1.0), ey + 1, tau, rad)
    quarter = elastic_table(1.0, ex, ey)[ex:, ey:] + corr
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


_CACHE = ExtentCache(keys=16)
#: The dimensionless (h = 1) elastic and delayed tables by what determines them, ``(t/h, nu, base)`` and the
#: wake ``V lambda/h``: shared by the tables of other moduli, creep strengths and speeds of the same wake,
#: and by a viscoelastic table's elastic part and its preconditioner's instantaneous table.
_UNIT = ExtentCache(keys=8)


def _check_common(
    material: Material, velocity: float, h: float, mx: int, my: int, thickness: float, base: str
) -> None:
    if not (np.isfinite(h) and h > 0.0):
        raise ValueError(f"h = {h!r}: must be finite and > 0")
    if int(mx) != mx or int(my) != my or mx < 0 or my < 0:
        raise ValueError(f"(mx, my) = ({mx!r}, {my!r}): must be non-negative integers")
    if not (velocity >= 0.0):
        raise ValueError(f"velocity = {velocity!r}: must be >= 0 (0 = relaxed, inf = instantaneous)")
    _check_thickness(thickness)
    check_base(base)


def _layer_table(
    material: Material, velocity: float, h: float, mx: int, my: int, thickness: float, rad: _Radial, base: str
) -> np.ndarray:
    """The table of :func:`layer_influence_table` from the cached dimensionless ones."""
    tau = float(thickness / h)
    pref = (1.0 - material.nu**2) / (np.pi * material.E)
    kind = (tau, 0.0 if base == "frictionless" else float(material.nu), base)
    el = h * _UNIT.get(("elastic", *kind), mx, my, lambda: _elastic_layer1(tau, rad, mx, my))
    if material.is_elastic or np.isinf(velocity):
        return pref * el
    if velocity == 0.0:
        return (pref * material.c_eff) * el
    arr = el
    for k, lam in zip(material.k, material.lam, strict=True):
        if k > 0.0:
            ell = float(velocity * lam / h)
            build = functools.partial(_delayed_layer1, ell, tau, rad, mx, my)
            unit = _UNIT.get(("delayed", ell, *kind), mx, my, build)
            arr = arr + (k / velocity) * h * h * unit
    return pref * arr


def layer_influence_table(
    material: Material, velocity: float, h: float, mx: int, my: int, thickness: float, base: str = "bonded"
) -> np.ndarray:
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
    return _CACHE.get(key, mx, my, lambda: _layer_table(material, velocity, h, mx, my, thickness, rad, base))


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


def layer_influence_at(
    material: Material,
    velocity: float,
    h: float,
    X: np.ndarray | float,
    Y: np.ndarray | float,
    thickness: float,
    base: str = "bonded",
) -> np.ndarray:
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


def layer_influence_table_strided(
    material: Material,
    velocity: float,
    h: float,
    sx: int,
    sy: int,
    mx: int,
    my: int,
    thickness: float,
    base: str = "bonded",
) -> np.ndarray:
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
    fine = _layer_table(material, velocity, h, mx * sx, ny * sy, thickness, rad, base)
    out = np.zeros((2 * mx + 1, 2 * my + 1))
    out[:, my - ny : my + ny + 1] = fine[::sx, ::sy]
    return out


def clear_cache() -> None:
    """Drop all cached layer tables (the dimensionless ones too)."""
    _CACHE.clear()
    _UNIT.clear()
