"""A-priori estimate of a sphere's contact on a layer (physics.md §9): the Hertz contact with the layer's
compliance averaged over the contact's own wavenumbers, used to plan the lattice and to start the solve.

A Hertz pressure of radius ``a``, ``p = p0 sqrt(1 - r^2/a^2)``, has the order-0 Hankel transform
``p0 a^2 j1(ka)/(ka)`` (``j1`` the spherical Bessel function); on the layer each wavenumber's displacement is
the half-space's times ``F(kt, nu)`` (:mod:`bem.layer.compliance`). So the layer turns the half-space's

* relative approach ``w(0) - w(a) = a^2/(2R)`` into ``Phi a^2/(2R)``,
  ``Phi(t/a) = 1 + (8/pi) int_0^inf (F(x t/a) - 1) j1(x)/x (1 - J0(x)) dx``, and
* centre displacement ``w(0)`` into ``Phi0 w(0)``, ``Phi0(t/a) = 1 + (4/pi) int_0^inf (F - 1) j1(x)/x dx``

(``x = ka``; ``int j1(x)/x (1 - J0(x)) dx = pi/8``, ``int j1(x)/x dx = pi/4``). The sphere's contact is then
Hertz with the modulus ``E*/Phi(t/a)``: ``a^3 = 3 P R Phi(t/a)/(4 E*)`` (solved for ``a``; the planner's
:func:`bem.plan.regions.expected_contacts` does so), and its approach from the base
``D = (Phi0/Phi) a^2/R``. The estimate keeps the Hertz pressure's shape: its radius lies 4 % below the
solved one at t/a = 0.5, within 0.7 % at t >= a (tests/bem/test_layer_estimate.py), and 8-10 % below the
thin-layer closed forms (Winkler, ``Phi ~ t/a``; bonded incompressible, where the Hertz pressure's slowly
decaying spectrum gives ``Phi ~ (t/a)^1.5`` instead of the lubrication law's ``(t/a)^3``;
``python -m bem.layer.estimate`` prints the comparison). The planner takes the radius (the first active
set and the cell size); its start keeps the Hertz-equivalent approach ``a^2/R``: starting from
``(Phi0/Phi) a^2/R``, closer to the solved one, took 31 instead of 24 operator products at 48 cells
(benchmarks/bench_layer.py's elastic layer; the loose first solve then reduces a smaller residual).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import scipy.interpolate
import scipy.special

from bem.layer.compliance import check_base, check_nu, compliance_factor_minus_one

#: Tabulated range of t/a (log-spaced nodes); beyond it the thin power law and the thick 1 - O((a/t)^3).
_TAU_MIN, _TAU_MAX, _TAU_NODES = 0.02, 50.0, 40
#: F - 1 is below 1e-24 beyond x t/a = 30: the integrals are truncated there.
_X_TAIL = 30.0
_X_PANEL = 1.0
_GAUSS = np.polynomial.legendre.leggauss(8)


@lru_cache(maxsize=16)
def _table(nu: float, base: str) -> tuple[scipy.interpolate.CubicSpline, scipy.interpolate.CubicSpline]:
    """Cubic splines of ``log Phi`` and ``log Phi0`` in ``log(t/a)`` on the tabulated range."""
    g, w = _GAUSS
    edges = np.arange(0.0, _X_TAIL / _TAU_MIN + _X_PANEL, _X_PANEL)
    half = 0.5 * _X_PANEL
    x = ((edges[:-1] + half)[:, None] + half * g).ravel()
    wx = np.tile(half * w, edges.size - 1)
    j1 = scipy.special.spherical_jn(1, x) / x
    w_rel = wx * j1 * (1.0 - scipy.special.j0(x)) * (8.0 / math.pi)
    w_centre = wx * j1 * (4.0 / math.pi)
    tau = np.geomspace(_TAU_MIN, _TAU_MAX, _TAU_NODES)
    phi = np.empty(tau.size)
    phi0 = np.empty(tau.size)
    for i, ta in enumerate(tau):  # 40 nodes, each a vectorised quadrature over its own x range
        n = int(np.searchsorted(x, _X_TAIL / ta))
        fm1 = compliance_factor_minus_one(x[:n] * ta, nu, base)
        phi[i] = 1.0 + float(fm1 @ w_rel[:n])
        phi0[i] = 1.0 + float(fm1 @ w_centre[:n])
    lt = np.log(tau)
    return scipy.interpolate.CubicSpline(lt, np.log(phi)), scipy.interpolate.CubicSpline(lt, np.log(phi0))


def _evaluate(spline: scipy.interpolate.CubicSpline, tau: np.ndarray) -> np.ndarray:
    lt = np.log(np.clip(tau, _TAU_MIN, _TAU_MAX))
    out = spline(lt)
    thin = tau < _TAU_MIN  # the thin limit's power law, continued with the table's end slope
    out[thin] += spline(math.log(_TAU_MIN), 1) * (np.log(tau[thin]) - math.log(_TAU_MIN))
    res = np.exp(out)
    thick = tau > _TAU_MAX  # Phi - 1 ~ (a/t)^3 (the curvature term of the thick-layer expansion)
    res[thick] = 1.0 + (res[thick] - 1.0) * (_TAU_MAX / tau[thick]) ** 3
    return res


def layer_hertz_factors(
    t_over_a: np.ndarray | float, nu: float, base: str = "bonded"
) -> tuple[np.ndarray, np.ndarray]:
    """``(Phi, Phi0)`` (dimensionless, in ``(0, 1]``) of a Hertz pressure of radius ``a`` on a layer of
    thickness ``t`` (module docstring): the factors of its relative approach and of its centre displacement
    against the half-space's. ``t_over_a``: thickness over contact radius (dimensionless, ``> 0``; ``inf``
    is the half-space, 1); ``nu`` Poisson's ratio in ``[0, 1/2]``; ``base`` ``"bonded"`` or
    ``"frictionless"``. Interpolated from a table per ``(nu, base)`` (relative error below 1e-4)."""
    check_base(base)
    nu = check_nu(nu)
    tau = np.atleast_1d(np.asarray(t_over_a, dtype=float))
    if np.any(~(tau > 0.0)):
        raise ValueError("t_over_a: must be > 0")
    s_rel, s_centre = _table(0.0 if base == "frictionless" else nu, base)
    shape = np.shape(t_over_a)
    return _evaluate(s_rel, tau).reshape(shape), _evaluate(s_centre, tau).reshape(shape)


def _compare() -> None:
    """Print the estimate's radius against the thin-layer closed forms and the half-space."""
    from bem.layer.asymptotics import incompressible_contact, winkler_contact

    E, R, P, t = 1.0, 1.0, 1e-3, 1e-3
    for nu, base in ((0.3, "bonded"), (0.3, "frictionless"), (0.5, "bonded")):
        E_star = E / (1.0 - nu**2)
        a = (3.0 * P * R / (4.0 * E_star)) ** (1.0 / 3.0)
        for _ in range(200):  # fixed point of a^3 = 3 P R Phi(t/a)/(4 E*)
            a = (3.0 * P * R * float(layer_hertz_factors(t / a, nu, base)[0]) / (4.0 * E_star)) ** (1.0 / 3.0)
        exact = incompressible_contact(E, R, P, t) if nu == 0.5 else winkler_contact(E, nu, R, P, t, base)
        print(f"nu = {nu}, {base}: t/a = {t / a:.3f}, estimate a = {a:.5g}, thin limit {exact.a:.5g} "
              f"({a / exact.a - 1.0:+.1%})")


if __name__ == "__main__":
    _compare()
