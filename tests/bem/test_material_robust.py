"""Prony interconversion and the inverse creep filter for many terms over many decades.

Independent check: the Laplace-domain identity of the two forms, ``M(s) C(s) = 1`` with the operational
modulus ``M(s) = E_inf + sum E_i s tau_i/(1 + s tau_i)`` of the relaxation series and the operational
compliance ``C(s) = (1/E)[1 + sum kappa_j/(1 + s lambda_j)]`` of the creep form, evaluated as direct sums
at many real ``s`` (no root finding involved). Both are sums of positive terms, so each is evaluated to a
relative error of at most ``n eps`` (n terms); the identity then holds to rounding, ``IDENTITY_TOL``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bem.material.prony import (
    MAX_MODULUS_RATIO,
    RelaxationSeries,
    RelaxationTerm,
    compliance_check,
    creep_to_relaxation,
    relaxation_to_creep,
)
from bem.material.secular import secular_roots
from bem.material.viscoelastic import CreepTerm, Material
from bem.operator.creep_filter import CreepFilter

EPS = np.finfo(float).eps


def identity_tol(n: int) -> float:
    """Rounding bound of ``|M C - 1|``: two positive sums of n + 1 terms, each term a few ulps, and the
    computed times and amplitudes each to a few ulps relative: 64 (n + 1) eps."""
    return 64.0 * (n + 1) * EPS


def operational_modulus(series: RelaxationSeries, s: np.ndarray) -> np.ndarray:
    st = s[:, None] * series.tau[None, :]
    return series.E_inf + np.sum(series.E * (st / (1.0 + st)), axis=1)


def operational_compliance(material: Material, s: np.ndarray) -> np.ndarray:
    return (1.0 + np.sum(material.kappa / (1.0 + s[:, None] * material.lam[None, :]), axis=1)) / material.E


def laplace_points(*times: np.ndarray) -> np.ndarray:
    """Real s over the rates of all time constants, two decades beyond, 8 per decade and at every rate."""
    rates = 1.0 / np.concatenate(times)
    lo, hi = math.log10(rates.min()) - 2.0, math.log10(rates.max()) + 2.0
    return np.concatenate([np.logspace(lo, hi, int(8 * (hi - lo)) + 1), rates])


def random_series(rng: np.random.Generator, n: int, decades: float, spread: float) -> RelaxationSeries:
    """n terms with times log-uniform over ``decades`` and amplitudes log-uniform over ``spread`` decades
    (relative to E_inf = 1), total ratio E(0)/E_inf kept below 1e11."""
    tau = 10.0 ** rng.uniform(-decades / 2, decades / 2, n)
    E = 10.0 ** rng.uniform(-spread, 0.0, n)
    E *= min(1.0, 1e11 / E.sum()) * 10.0 ** rng.uniform(-2, 3)
    return RelaxationSeries(1.0, tuple(RelaxationTerm(float(e), float(t))
                                       for e, t in zip(E, tau, strict=True)))


CASES = [(n, d, spread) for n in (1, 2, 5, 13, 36, 50, 60) for d in (1, 6, 18, 30) for spread in (0.0, 10.0)]


@pytest.mark.parametrize(("n", "decades", "spread"), CASES)
def test_relaxation_to_creep_satisfies_the_laplace_identity(n, decades, spread):
    rng = np.random.default_rng(1000 * n + 10 * decades + int(spread))
    series = random_series(rng, n, decades, spread)
    material = relaxation_to_creep(series, 0.47)
    assert len(material.terms) == n  # one retardation time per relaxation time (no term is negligible)
    s = laplace_points(series.tau, material.lam)
    err = np.abs(operational_modulus(series, s) * operational_compliance(material, s) - 1.0)
    assert err.max() < identity_tol(n), (err.max(), identity_tol(n))
    assert material.E == pytest.approx(series.E0, rel=4 * n * EPS)
    assert material.E_long == pytest.approx(series.E_inf, rel=identity_tol(n))


@pytest.mark.parametrize(("n", "decades", "spread"), CASES[::3])
def test_creep_to_relaxation_satisfies_the_laplace_identity(n, decades, spread):
    rng = np.random.default_rng(7 + n + decades)
    lam = 10.0 ** rng.uniform(-decades / 2, decades / 2, n)
    kappa = 10.0 ** rng.uniform(-spread, 0.0, n) * 10.0 ** rng.uniform(-2, 3)
    material = Material(E=3.0, nu=0.3, terms=tuple(CreepTerm(k=float(k / lj), lam=float(lj))
                                                   for k, lj in zip(kappa, lam, strict=True)))
    series = creep_to_relaxation(material)
    assert len(series.terms) == n
    s = laplace_points(series.tau, material.lam)
    err = np.abs(operational_modulus(series, s) * operational_compliance(material, s) - 1.0)
    assert err.max() < identity_tol(n)


def test_retardation_times_interlace_the_relaxation_times():
    """Exactly one retardation time above each relaxation time and below the next (the largest below
    c_eff times the largest relaxation time): the bracketing the root finder relies on."""
    tau = np.logspace(-15, 15, 50)
    series = RelaxationSeries(0.5, tuple(RelaxationTerm(1.0, float(t)) for t in tau))
    lam = np.sort(relaxation_to_creep(series, 0.4).lam)
    assert np.all(lam > tau) and np.all(lam[:-1] < tau[1:])
    assert lam[-1] < series.E0 / series.E_inf * tau[-1]


def test_standard_linear_solid_is_exact():
    """lambda = c tau, kappa = c - 1; ln lambda is found to a few ulps of ln c (the offset from its pole)."""
    for c in (1.0 + 1e-11, 2.0, 1e6, 1e11):
        series = RelaxationSeries(1.0, (RelaxationTerm(c - 1.0, 2e-3),))
        (term,) = relaxation_to_creep(series, 0.3).terms
        rel = 8 * EPS * max(1.0, math.log(c))
        assert term.lam == pytest.approx(c * 2e-3, rel=rel)
        assert term.kappa == pytest.approx(c - 1.0, rel=rel)


@pytest.mark.parametrize("tau", [1e-90, 1e90])
def test_extreme_time_constants(tau):
    series = RelaxationSeries(1.0, (RelaxationTerm(1.0, tau), RelaxationTerm(2.0, 1.0)))
    material = relaxation_to_creep(series, 0.47)
    check = compliance_check(series, material)
    assert math.isfinite(check.max_rel_diff) and check.max_rel_diff < identity_tol(2)
    s = laplace_points(series.tau, material.lam)
    assert np.max(np.abs(operational_modulus(series, s) * operational_compliance(material, s) - 1)) < 1e-14


def test_negligible_term_is_dropped_and_the_rest_is_exact():
    series = RelaxationSeries(1.0, (RelaxationTerm(1.0, 1e-3), RelaxationTerm(1e-20, 1e-2)))
    material = relaxation_to_creep(series, 0.47)
    assert len(material.terms) == 1
    (term,) = material.terms
    assert term.lam == pytest.approx(2e-3, rel=8 * EPS) and term.kappa == pytest.approx(1.0, rel=1e-14)


def test_modulus_ratio_beyond_the_limit_is_refused():
    with pytest.raises(ValueError, match=r"E\(0\)/E_inf = 1e\+180: beyond 1e\+12"):
        relaxation_to_creep(RelaxationSeries(1e-90, (RelaxationTerm(1e90, 1e-3),)), 0.47)
    ok = RelaxationSeries(1.0, (RelaxationTerm(MAX_MODULUS_RATIO - 1.0, 1e-3),))
    assert relaxation_to_creep(ok, 0.47).c_eff == pytest.approx(MAX_MODULUS_RATIO, rel=1e-12)


def test_secular_roots_are_zeros_to_rounding():
    """g at each computed zero, relative to the size of its terms, is at the rounding level."""
    rng = np.random.default_rng(3)
    L = np.sort(rng.uniform(-35, 35, 60))
    w = 10.0 ** rng.uniform(-6, 2, 60)
    for kind in ("creep", "relax"):
        roots = secular_roots(L, w, kind)
        y = roots.log_time[:, None] - L[None, :]
        phi = -1.0 / np.expm1(y if kind == "creep" else -y)
        g = 1.0 + np.sum(w * phi, axis=1)
        size = 1.0 + np.sum(np.abs(w * phi), axis=1)
        # |dg/dX| * |dX| with |dX| ~ eps |X| is the error a correctly rounded zero leaves
        bound = size * 64 * EPS + roots.slope * 4 * EPS * np.maximum(1.0, np.abs(roots.log_time))
        assert np.all(np.abs(g) <= bound), kind


def test_round_trip_recovers_the_modulus():
    rng = np.random.default_rng(11)
    series = random_series(rng, 50, 30, 4.0)
    back = creep_to_relaxation(relaxation_to_creep(series, 0.4))
    t = np.concatenate([[0.0], np.logspace(-18, 18, 300)])
    assert np.max(np.abs(back.modulus(t) / series.modulus(t) - 1.0)) < identity_tol(50)


# -- the inverse creep filter -----------------------------------------------------------------------------
@pytest.mark.parametrize(("n", "decades"), [(1, 1), (3, 2), (36, 18), (50, 30), (60, 30)])
def test_creep_filter_inverts_the_sliding_factor(n, decades):
    """Fourier symbol of the filter, ``1 + sum_r w_r mu_r/(1 - i k mu_r)``, times the sliding factor
    ``1 + sum kappa_j/(1 - i k V lambda_j)`` is 1 at every wavenumber (to rounding)."""
    lam = np.logspace(-decades / 2, decades / 2, n)
    material = Material(E=1.0, nu=0.47, terms=tuple(CreepTerm(k=1.0 / lj, lam=float(lj)) for lj in lam))
    velocity = 1.25
    filt = CreepFilter.inverse_of(material, velocity, 0.01)
    assert filt is not None and filt.mu.size == n
    assert np.all(filt.weight < 0.0) and np.all(filt.mu > 0.0)
    k = np.concatenate([-np.logspace(-decades, decades, 200), np.logspace(-decades, decades, 200)])
    k = k / velocity
    symbol = 1.0 + np.sum(filt.weight * filt.mu / (1.0 - 1j * k[:, None] * filt.mu), axis=1)
    err = np.abs(symbol * material.sliding_factor(k, velocity) - 1.0)
    assert err.max() < identity_tol(n) * (1.0 + material.c_eff)
