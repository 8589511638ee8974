"""Accuracy and cost of the material inputs (relaxation series, DMA fit, time-temperature shift).

Run: ``python benchmarks/bench_materials.py`` from the repository root. Prints

1. the relaxation -> creep conversion: round-trip error and the E', E'' difference over 12 decades for a
   13-term series (one per decade, 1e-8 .. 1e4 s), and the time per conversion;
2. the DMA fit of a synthetic master curve (a Gaussian relaxation spectrum in log tau, five known terms per
   decade off the fit grid; 81 points over 8 decades, 1 % noise, seeds 1..200): for one, two (default) and
   three terms per decade the worst E', E'' error against the noise-free curve, the same without half a
   decade at each end of the window, the share of realisations within 2 % everywhere, the largest
   pointwise standard deviation of the error, and the time per fit;
3. the friction coefficient of one sliding sphere from the fitted vs the true material at De = 0.1, 1, 10
   (``mesh.cells = 16``);
4. time-temperature superposition: the contact at T with WLF a_T = 0.1 against T_ref at V x 0.1.

The same cases, with their bounds, are asserted in tests/bem/test_prony.py, tests/bem/test_prony_fit.py and
tests/bem/test_time_temperature.py.
"""

from __future__ import annotations

import time

import numpy as np

from bem.material.prony import RelaxationSeries, RelaxationTerm, creep_to_relaxation, relaxation_to_creep
from bem.material.prony_fit import fit_relaxation
from bem.material.time_temperature import wlf_log10_shift
from bem.reference.hertz import Hertz
from bem.solver.contact import solve_contact

NU = 0.47
E_INF = 2.0 * (1.0 + NU)
OMEGA = np.logspace(-4, 4, 81)


def wide_series() -> RelaxationSeries:
    rng = np.random.default_rng(1)
    return RelaxationSeries(1.0, tuple(RelaxationTerm(float(e), float(t)) for e, t in
                                       zip(rng.uniform(0.5, 50.0, 13), np.logspace(-8, 4, 13), strict=True)))


def gaussian_series() -> RelaxationSeries:
    lt = np.arange(-4.5, 2.5 + 1e-9, 0.2) + 0.07
    amp = 0.5 * E_INF * np.exp(-0.5 * ((lt + 1.0) / 1.2) ** 2)
    return RelaxationSeries(E_INF, tuple(RelaxationTerm(float(a), float(10.0**t))
                                         for a, t in zip(amp, lt, strict=True)))


def best_of(fn, repeat: int = 5) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def conversion() -> None:
    s = wide_series()
    m = relaxation_to_creep(s, NU)
    back = creep_to_relaxation(m)
    order = np.argsort(s.tau)[::-1]
    rt = max(np.max(np.abs(back.E / s.E[order] - 1)), np.max(np.abs(back.tau / s.tau[order] - 1)))
    w = np.logspace(-6, 6, 1201)
    a, b = s.complex_modulus(w), 1.0 / m.complex_compliance(w)
    print("1. conversion, 13 terms over 12 decades")
    print(f"   round trip max rel error {rt:.2e}; E' {np.max(np.abs(b.real / a.real - 1)):.2e}, "
          f"E'' {np.max(np.abs(b.imag / a.imag - 1)):.2e} over 1e-6..1e6 rad/s; "
          f"{best_of(lambda: relaxation_to_creep(s, NU)) * 1e3:.2f} ms per conversion")


def fits() -> RelaxationSeries:
    truth = gaussian_series()
    e = truth.complex_modulus(OMEGA)
    print("2. DMA fit, 81 points over 8 decades, 1 % noise, 200 realisations (errors against the true curve)")
    kept = None
    inner = np.r_[5:76]
    for per in (1, 2, 3):
        err = []
        for seed in range(1, 201):
            rng = np.random.default_rng(seed)
            fit = fit_relaxation(OMEGA, e.real * (1 + 0.01 * rng.standard_normal(81)),
                                 e.imag * (1 + 0.01 * rng.standard_normal(81)), per_decade=per)
            f = fit.series.complex_modulus(OMEGA)
            err.append([f.real / e.real - 1, f.imag / e.imag - 1])
            if per == 2 and seed == 11:
                kept = fit.series
        a = np.abs(np.array(err))  # (realisation, modulus, point)
        share = np.mean(a.max(axis=(1, 2)) < 0.02)
        t = best_of(lambda per=per: fit_relaxation(OMEGA, e.real, e.imag, per_decade=per))
        print(f"   {per} per decade: worst E' {a[:, 0].max():.4f}, E'' {a[:, 1].max():.4f}; without the ends "
              f"E' {a[:, 0, inner].max():.4f}, E'' {a[:, 1, inner].max():.4f}; within 2 % everywhere in "
              f"{share:.1%}; max pointwise std {np.std(np.array(err), axis=0).max():.4f}; "
              f"{t * 1e3:.2f} ms per fit")
    return kept


def friction(fitted: RelaxationSeries) -> None:
    truth = gaussian_series()
    a_long = Hertz(0.04, 1.0, E_INF / (1 - NU**2)).a
    print("3. sliding sphere, friction coefficient, fitted (2 per decade, seed 11) vs true material")
    for de in (0.1, 1.0, 10.0):
        v = de * a_long / 0.1
        mu = [solve_contact(relaxation_to_creep(s, NU), 1.0, np.zeros((1, 2)), 0.04, v, cells=16)
              .friction_coefficient for s in (truth, fitted)]
        print(f"   De = {de:5.1f}: mu true {mu[0]:.6f}, fitted {mu[1]:.6f}, "
              f"rel diff {mu[1] / mu[0] - 1:+.2e}")


def superposition() -> None:
    s = RelaxationSeries(E_INF, (RelaxationTerm(6.0, 0.05), RelaxationTerm(5.8, 0.3)))
    C1, C2, T_ref = 8.86, 101.6, 20.0
    T = T_ref + C2 / (C1 - 1.0)
    a_T = 10.0 ** wlf_log10_shift(T, T_ref, C1, C2)
    centre = np.zeros((1, 2))
    hot = solve_contact(relaxation_to_creep(s.time_shifted(a_T), NU), 1.0, centre, 0.04, 2.0, cells=24)
    slow = solve_contact(relaxation_to_creep(s, NU), 1.0, centre, 0.04, 0.2, cells=24)
    print(f"4. WLF T = {T:.4f} (a_T = {a_T:.15g}) at V = 2 vs T_ref at V = 0.2: rel diff mu "
          f"{abs(hot.friction_coefficient / slow.friction_coefficient - 1):.1e}, approach "
          f"{abs(hot.approach / slow.approach - 1):.1e}, max pressure "
          f"{abs(hot.max_pressure / slow.max_pressure - 1):.1e}")


if __name__ == "__main__":
    conversion()
    friction(fits())
    superposition()
