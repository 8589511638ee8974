"""DMA master-curve fit (bem/material/prony_fit.py): a synthetic curve from known Prony terms with 1 % noise.

Error budget of the fit on the default grid (two terms per decade, window + 1 decade each side):
* grid: a comb of Maxwell terms 1/n decade apart ripples in E'' by 2 sech(pi^2 n/ln 10) (5.5 % at n = 1,
  7.6e-4 at n = 2; `test_comb_ripple_formula`), plus edge effects at the ends of the window (noise-free
  fit below 0.5 %, `test_noise_free_fit`);
* noise: the fit is a least-squares projection, so 1 % noise per point gives a pointwise error with
  standard deviation sigma sqrt(leverage) < 1 %: about 0.4 % inside the window, up to 0.9 % at its ends,
  where the fit is one-sided (measured over 200 noise realisations).
So the issue's bound of 2 % holds everywhere except, in a few per cent of noise realisations, at the two
ends of the window (2.2 sigma there); one term per decade cannot meet it for E'' (the ripple alone is 5.5 %).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bem.material.prony import RelaxationSeries, RelaxationTerm, relaxation_to_creep
from bem.material.prony_fit import DEFAULT_PER_DECADE, fit_relaxation, tau_grid
from bem.reference.hertz import Hertz
from bem.solver.contact import solve_contact

NU = 0.47
E_INF = 2.0 * (1.0 + NU)  # G_long = 1 (the presets' units)
CENTRE = -1.0  # log10 of the spectrum's centre time tau_c (s)


def true_series(peak: float = 0.5 * E_INF) -> RelaxationSeries:
    """Known Prony terms: a relaxation spectrum Gaussian in log10 tau (centre 0.1 s, width 1.2 decades),
    five terms per decade placed off the fit's grid (log10 tau = k/5 + 0.07)."""
    lt = np.arange(-4.5, 2.5 + 1e-9, 0.2) + 0.07
    amp = peak * np.exp(-0.5 * ((lt - CENTRE) / 1.2) ** 2)
    return RelaxationSeries(E_INF, tuple(RelaxationTerm(float(a), float(10.0**t)) for a, t in zip(amp, lt,
                                                                                                     strict=True)))


OMEGA = np.logspace(-4, 4, 81)  # rad/s: 8 decades, 10 points per decade


def noisy_curve(series: RelaxationSeries, seed: int, noise: float = 0.01) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    e = series.complex_modulus(OMEGA)
    return (e.real * (1.0 + noise * rng.standard_normal(OMEGA.size)),
            e.imag * (1.0 + noise * rng.standard_normal(OMEGA.size)))


def max_errors(fitted: RelaxationSeries, truth: RelaxationSeries) -> tuple[float, float]:
    a, b = fitted.complex_modulus(OMEGA), truth.complex_modulus(OMEGA)
    return float(np.max(np.abs(a.real / b.real - 1.0))), float(np.max(np.abs(a.imag / b.imag - 1.0)))


def test_noisy_master_curve_fitted_within_2_percent():
    # 200 noise realisations of the synthetic curve, each fitted on the default grid.
    truth = true_series()
    exact = truth.complex_modulus(OMEGA)
    errors, worst = [], []
    for seed in range(1, 201):
        storage, loss = noisy_curve(truth, seed)
        fit = fit_relaxation(OMEGA, storage, loss)
        f = fit.series.complex_modulus(OMEGA)
        errors.append(np.concatenate([f.real / exact.real - 1.0, f.imag / exact.imag - 1.0]))
        worst.append(max(max_errors(fit.series, truth)))
        # the reported error is against the (noisy) data: of the order of the noise
        assert 0.005 < fit.loss_rms_rel_error < 0.015
        assert fit.series.E_inf == pytest.approx(E_INF, rel=0.01)
    errors = np.abs(np.array(errors))
    inner = np.r_[5:76, 86:157]  # all but half a decade at each end of the window, both moduli
    assert errors[:, inner].max() < 0.02  # every realisation, inside the window (measured 1.7 %)
    assert np.mean(np.array(worst) < 0.02) >= 0.95  # whole window incl. its ends (measured 97.5 %)
    assert np.std(errors, axis=0).max() < 0.01  # a projection never amplifies the noise


def test_noise_free_fit():
    truth = true_series()
    e = truth.complex_modulus(OMEGA)
    fit = fit_relaxation(OMEGA, e.real, e.imag)
    assert max(max_errors(fit.series, truth)) < 5e-3
    assert fit.loss_max_rel_error < 5e-3


def test_comb_ripple_formula():
    # Equal Maxwell terms 1/n decade apart: E''(omega) is periodic in log10 omega with relative ripple
    # amplitude 2 sech(pi^2 n/ln 10) (leading Fourier coefficient of sech(ln 10 u)); why the default is 2.
    for n, expected in ((1, 2.0 / math.cosh(math.pi**2 / math.log(10.0))),
                        (2, 2.0 / math.cosh(2.0 * math.pi**2 / math.log(10.0)))):
        comb = RelaxationSeries(1.0, tuple(RelaxationTerm(1.0, 10.0 ** (k / n))
                                           for k in range(-40 * n, 40 * n)))
        loss = comb.complex_modulus(np.logspace(0, 1, 401)).imag
        ripple = (loss.max() - loss.min()) / (loss.max() + loss.min())
        assert ripple == pytest.approx(expected, rel=1e-3)
    assert DEFAULT_PER_DECADE == 2


def test_one_term_per_decade_misses_the_loss_modulus():
    # Measured, not required: one term per decade fits E'' of the smooth spectrum only to ~5-8 %.
    truth = true_series()
    e = truth.complex_modulus(OMEGA)
    fit = fit_relaxation(OMEGA, e.real, e.imag, per_decade=1)
    assert 0.03 < max_errors(fit.series, truth)[1] < 0.1


def test_grid_covers_the_window_plus_one_decade():
    g = tau_grid(1e-2, 1e3, 2)
    assert g[0] == pytest.approx(1e3, rel=1e-12) and g[-1] == pytest.approx(1e-4, rel=1e-12) and len(g) == 15
    assert np.allclose(np.diff(np.log10(g)), -0.5, rtol=1e-12, atol=0)


@pytest.mark.parametrize("deborah", [0.1, 1.0, 10.0])
def test_sliding_friction_of_the_fitted_material(deborah):
    # One sphere (r = 1, P = 0.04) sliding at De = V tau_c / a_long; both materials on the same grid, so
    # the discretisation error cancels and the difference is the fit's (<= ~1.5 % in E'', averaged over the
    # frequencies the contact samples).
    truth = true_series()
    storage, loss = noisy_curve(truth, seed=11)
    fitted = fit_relaxation(OMEGA, storage, loss).series
    r, load = 1.0, 0.04
    a_long = Hertz(load, r, E_INF / (1.0 - NU**2)).a
    velocity = deborah * a_long / 10.0**CENTRE
    mu = [solve_contact(relaxation_to_creep(s, NU), r, np.zeros((1, 2)), load, velocity, cells=16)
          .friction_coefficient for s in (truth, fitted)]
    assert mu[0] > 1e-3  # a real viscoelastic effect at every De
    # measured 0.08, 0.27 and 0.37 % at De = 0.1, 1 and 10
    assert mu[1] == pytest.approx(mu[0], rel=0.01)


def test_fit_rejects_bad_data():
    with pytest.raises(ValueError, match="at least"):
        fit_relaxation(OMEGA[:5], np.ones(5), np.ones(5))
    with pytest.raises(ValueError, match="loss"):
        fit_relaxation(OMEGA, np.ones(81), -np.ones(81))
    # Maxwell fluids (no relaxed plateau: E' keeps falling like omega^2 at the low end), on and off the grid
    for tau in (1.0, 10.0**0.25):
        maxwell = RelaxationSeries(1e-300, (RelaxationTerm(1.0, tau),)).complex_modulus(OMEGA)
        with pytest.raises(ValueError, match="plateau"):
            fit_relaxation(OMEGA, maxwell.real, maxwell.imag)
