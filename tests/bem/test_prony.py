"""Relaxation Prony series <-> creep form (bem/material/prony.py): exact conversion, round trips, the SLS
case.

The conversion is exact, so every tolerance here is rounding: the roots are found to ~4 ulp in ln r and
the amplitudes are residues evaluated without cancellation, so relative errors of order
(number of terms) x c_eff x eps are expected; 1e-10 (the issue's round-trip figure) leaves a wide margin.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bem.material.prony import (
    RelaxationSeries,
    RelaxationTerm,
    compliance_check,
    creep_to_relaxation,
    debye,
    relaxation_to_creep,
)
from bem.material.viscoelastic import CreepTerm, Material

EPS = np.finfo(float).eps


def wide_series(seed: int = 1, n: int = 13) -> RelaxationSeries:
    """A rubber-like series: n terms one per decade from 1e-8 to 1e4, amplitudes 0.5..50, E_inf = 1."""
    rng = np.random.default_rng(seed)
    tau = np.logspace(-8, 4, n)
    amp = rng.uniform(0.5, 50.0, n)
    return RelaxationSeries(1.0, tuple(RelaxationTerm(float(e), float(t))
                                       for e, t in zip(amp, tau, strict=True)))


SCENE_FORMAT_EXAMPLE = RelaxationSeries(2.94, (RelaxationTerm(6.0, 2e-4), RelaxationTerm(5.8, 1e-3)))


@pytest.mark.parametrize("c", [1.0 + 1e-6, 1.5, 5.0, 1000.0])
def test_standard_linear_solid_exact(c):
    # One term: c = E(0)/E_inf and lambda = c tau exactly (to rounding), kappa = c - 1.
    tau = 0.37
    m = relaxation_to_creep(RelaxationSeries(2.0, (RelaxationTerm(2.0 * (c - 1.0), tau),)), nu=0.47)
    assert len(m.terms) == 1
    assert m.c_eff == pytest.approx(c, rel=8 * EPS)
    assert m.lam[0] == pytest.approx(c * tau, rel=8 * EPS)
    assert m.E == pytest.approx(2.0 * c, rel=2 * EPS) and m.E_long == pytest.approx(2.0, rel=8 * EPS)


@pytest.mark.parametrize("series", [wide_series(1), wide_series(7), SCENE_FORMAT_EXAMPLE],
                         ids=["wide1", "wide7", "scene-format"])
def test_round_trip_relaxation_creep_relaxation(series):
    m = relaxation_to_creep(series, nu=0.47)
    back = creep_to_relaxation(m)
    order = np.argsort(series.tau)[::-1]
    assert back.E_inf == pytest.approx(series.E_inf, rel=1e-10)
    assert np.max(np.abs(back.tau / series.tau[order] - 1.0)) < 1e-10
    assert np.max(np.abs(back.E / series.E[order] - 1.0)) < 1e-10


def test_round_trip_creep_relaxation_creep():
    # The paper's shorthand (Deborah-scaled Fig. 2 times): creep -> relaxation -> creep.
    m = Material.from_c(E=14.7, nu=0.47, c=5.0, lambdas=[0.3, 1.5, 0.06])
    back = relaxation_to_creep(creep_to_relaxation(m), nu=0.47)
    order = np.argsort(m.lam)[::-1]
    assert np.max(np.abs(back.lam / m.lam[order] - 1.0)) < 1e-10
    assert np.max(np.abs(back.k / m.k[order] - 1.0)) < 1e-10
    assert back.E == pytest.approx(m.E, rel=1e-14)


def test_storage_and_loss_equal_over_12_decades():
    series = wide_series(3)
    m = relaxation_to_creep(series, nu=0.3)
    omega = np.logspace(-6, 6, 1201)  # 12 decades around the (1e-8 .. 1e4) spectrum's centre
    e_in = series.complex_modulus(omega)
    e_out = 1.0 / m.complex_compliance(omega)
    assert np.max(np.abs(e_out.real / e_in.real - 1.0)) < 1e-10
    assert np.max(np.abs(e_out.imag / e_in.imag - 1.0)) < 1e-10
    # and the time domain: E(t) of the round trip
    t = np.logspace(-10, 6, 161)
    assert np.max(np.abs(creep_to_relaxation(m).modulus(t) / series.modulus(t) - 1.0)) < 1e-10


def test_rates_are_the_eigenvalues_of_the_rank_one_update():
    # Independent check of the root finder: retardation rates = eig(diag(1/tau) - b b^T/E0), b = sqrt(E/tau);
    # relaxation rates = eig(diag(1/lambda) + w w^T), w = sqrt(k). A dense eigensolver is accurate to
    # ~eps * max rate in absolute terms, so compare over 4 decades at 1e-11.
    series = RelaxationSeries(0.8, tuple(RelaxationTerm(e, t) for e, t in
                                         [(3.0, 1e-3), (1.0, 1e-2), (4.0, 1e-1), (0.5, 1.0), (2.0, 10.0)]))
    b = np.sqrt(series.E / series.tau)
    eig = np.sort(np.linalg.eigvalsh(np.diag(1.0 / series.tau) - np.outer(b, b) / series.E0))
    m = relaxation_to_creep(series, nu=0.4)
    assert np.max(np.abs(np.sort(1.0 / m.lam) / eig - 1.0)) < 1e-11
    w = np.sqrt(m.k)
    eig2 = np.sort(np.linalg.eigvalsh(np.diag(1.0 / m.lam) + np.outer(w, w)))
    assert np.max(np.abs(np.sort(1.0 / series.tau) / eig2 - 1.0)) < 1e-11


def test_interlacing_moduli_and_positivity():
    series = wide_series(5)
    m = relaxation_to_creep(series, nu=0.47)
    tau = np.sort(series.tau)[::-1]
    lam = m.lam  # descending
    assert np.all(m.k > 0)
    assert tau[0] < lam[0] <= series.E0 / series.E_inf * tau[0]
    assert np.all((lam[1:] > tau[1:]) & (lam[1:] < tau[:-1]))
    assert m.E == pytest.approx(series.E0, rel=1e-15)
    assert m.E_long == pytest.approx(series.E_inf, rel=1e-12)


def test_equal_times_merge_and_zero_terms():
    split = RelaxationSeries(1.0, (RelaxationTerm(1.0, 0.1), RelaxationTerm(2.0, 0.1),
                                   RelaxationTerm(4.0, 1.0)))
    whole = RelaxationSeries(1.0, (RelaxationTerm(3.0, 0.1), RelaxationTerm(4.0, 1.0)))
    a, b = relaxation_to_creep(split, 0.3), relaxation_to_creep(whole, 0.3)
    assert len(a.terms) == 2 and np.allclose(a.lam, b.lam, rtol=1e-14, atol=0)
    assert np.allclose(a.k, b.k, rtol=1e-14, atol=0)
    elastic = relaxation_to_creep(RelaxationSeries(3.0, ()), 0.3)
    assert elastic.is_elastic and elastic.E == 3.0
    assert creep_to_relaxation(Material(E=2.0, nu=0.3, terms=(CreepTerm(0.0, 1.0),))).terms == ()


def test_time_shift_commutes_with_the_conversion():
    series, a_T = wide_series(2), 0.0137
    m1 = relaxation_to_creep(series.time_shifted(a_T), 0.47)
    m2 = relaxation_to_creep(series, 0.47).time_shifted(a_T)
    assert np.max(np.abs(m1.lam / m2.lam - 1.0)) < 1e-12
    assert np.max(np.abs(m1.kappa / m2.kappa - 1.0)) < 1e-12


def test_compliance_check_is_tiny_and_can_fail():
    series = wide_series(4)
    m = relaxation_to_creep(series, 0.47)
    check = compliance_check(series, m)
    assert check.max_rel_diff < 1e-12
    assert np.log10(check.omega_max / check.omega_min) >= 12.0
    # a 1 % error in one retardation time is seen
    wrong = Material(E=m.E, nu=m.nu, terms=(CreepTerm(m.terms[0].k, 1.01 * m.terms[0].lam), *m.terms[1:]))
    assert compliance_check(series, wrong).max_rel_diff > 1e-4


def test_invalid_series():
    with pytest.raises(ValueError, match="E_inf"):
        RelaxationSeries(0.0, ())
    with pytest.raises(ValueError, match="tau"):
        RelaxationTerm(1.0, -1.0)
    with pytest.raises(ValueError, match="a_T"):
        SCENE_FORMAT_EXAMPLE.time_shifted(0.0)


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(st.floats(-8.0, 4.0), st.floats(-3.0, 4.0)), min_size=1, max_size=12))
def test_property_random_series(pairs):
    # Any series (times 1e-8..1e4, amplitudes 1e-3..1e4 x E_inf, at least 0.01 decade apart): the
    # compliances agree to rounding, and each term's round trip is accurate to ~eps |ln tau| / d, d the log
    # distance of its relaxation time from the nearest retardation time (module docstring, Conditioning),
    # down to a rounding floor of a few hundred eps that no distance removes (hypothesis found
    # err = 2.6e-14 at d = 9.2): err * min(d, 1) < 1e-13.
    lt = sorted({round(t, 2) for t, _ in pairs})
    amp = {round(t, 2): a for t, a in pairs}
    series = RelaxationSeries(1.0, tuple(RelaxationTerm(10.0 ** amp[t], 10.0**t) for t in lt))
    m = relaxation_to_creep(series, 0.3)
    assert compliance_check(series, m).max_rel_diff < 1e-12
    back = creep_to_relaxation(m)
    order = np.argsort(series.tau)[::-1]
    d = np.min(np.abs(np.log(m.lam[None, :] / series.tau[order][:, None])), axis=1)
    err = np.abs(back.E / series.E[order] - 1.0)
    assert np.all(err * np.minimum(d, 1.0) < 1e-13), (err, d)
    assert np.all(np.abs(back.tau / series.tau[order] - 1.0) < 1e-12)


def test_debye_factors_over_the_whole_double_range():
    """``debye(x)`` = (1/(1 + x^2), x^2/(1 + x^2), x/(1 + x^2)), finite from 0 to the largest double:
    the first two sum to 1 and the third squared is their product (identities, to 4 eps), against the
    direct forms where they do not overflow (x <= 1e150)."""
    x = np.concatenate([[0.0], np.logspace(-300, 300, 61), [np.finfo(float).max]])
    lo, hi, peak = debye(x)
    assert np.all(np.isfinite(lo) & np.isfinite(hi) & np.isfinite(peak))
    assert np.all((lo >= 0) & (lo <= 1) & (hi >= 0) & (hi <= 1) & (peak >= 0) & (peak <= 0.5))
    assert np.allclose(lo + hi, 1.0, rtol=0, atol=4 * np.finfo(float).eps)
    assert np.allclose(peak**2, lo * hi, rtol=4 * np.finfo(float).eps, atol=1e-300)
    direct = x <= 1e150
    xd = x[direct]
    assert np.allclose(lo[direct], 1.0 / (1.0 + xd * xd), rtol=4 * np.finfo(float).eps, atol=0)
    assert np.allclose(peak[direct], xd / (1.0 + xd * xd), rtol=4 * np.finfo(float).eps, atol=0)
    assert lo[0] == pytest.approx(1.0, abs=1e-15) and hi[-1] == pytest.approx(1.0, abs=1e-15)
