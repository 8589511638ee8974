"""Damage law, profile extension and the window estimate of the steady wear rate (physics.md §6)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from wear.damage import damage_per_path, damage_rate, path_per_cycle, window_rate, window_sensitivity
from wear.profile import DepthProfile


def hertz_axis_profile(zeta: np.ndarray, nu: float = 0.3, a: float = 1.0, amp: float = 1.0) -> np.ndarray:
    """Von Mises stress on the Hertz axis / p0 times ``amp`` (Johnson eq. 3.46): subsurface maximum near
    0.48a (nu = 0.3) and a 1/zeta^2 tail, a closed-form stand-in for sigma_tilde(zeta)."""
    s = np.asarray(zeta, dtype=float) / a
    sr = -((1.0 + nu) * (1.0 - s * np.arctan2(1.0, s)) - 0.5 / (1.0 + s**2))
    sz = -1.0 / (1.0 + s**2)
    return amp * np.abs(sr - sz)


def test_profile_extension_rules():
    depth = np.array([0.5, 1.0, 2.0])
    sigma = np.array([0.3, 0.4, 0.1])
    p = DepthProfile(depth, sigma)
    # closed forms of the extension rules: equal in exact arithmetic, so rounding tolerances
    np.testing.assert_allclose(p([0.0, 0.25, 0.75, 1.5]), [0.3, 0.3, 0.35, 0.25], rtol=1e-12)
    np.testing.assert_allclose(p([4.0, 20.0]), [0.1 * (2.0 / 4.0) ** 2, 0.1 * (2.0 / 20.0) ** 2],
                               rtol=1e-12)
    assert p.peak() == (1.0, 0.4)
    assert p.peak(window=0.8) == (0.8, pytest.approx(0.36, rel=1e-12))
    assert p.monotone_depth == 1.0
    assert p.half_decay_depth() == pytest.approx(1.0 + 0.2 / 0.3, rel=1e-12)


@pytest.mark.parametrize("m", [0.3, 0.5, 1.0, 2.7])
@pytest.mark.parametrize("window", [0.3, 1.7, 6.0, math.inf])
def test_integral_of_power_is_exact_for_the_extension(m, window):
    depth = np.array([0.2, 0.5, 0.9, 1.4, 3.0])
    sigma = np.array([0.05, 0.2, 0.2000000001, 0.08, 0.02])  # a nearly flat segment exercises the series
    p = DepthProfile(depth, sigma)
    breaks = [0.0, *depth]
    pieces = [(lo, min(hi, window)) for lo, hi in zip(breaks[:-1], breaks[1:], strict=True) if lo < window]
    ref = sum(quad(lambda z: float(p(z)) ** m, lo, hi, epsabs=0, epsrel=1e-13)[0] for lo, hi in pieces)
    if window > depth[-1]:
        if math.isinf(window) and m <= 0.5:
            assert p.integral_of_power(m, window) == math.inf
            return
        ref += quad(lambda z: float(p(z)) ** m, depth[-1], window, epsabs=0, epsrel=1e-12, limit=200)[0]
    assert p.integral_of_power(m, window) == pytest.approx(ref, rel=1e-10)


def test_damage_units_and_window_rate_formula():
    g, dt, lp, m, q0 = 3.0, 0.02, 1.7, 0.3, 0.25
    sigma = np.array([0.1, 0.2])
    np.testing.assert_allclose(damage_rate(sigma, g, m), g * sigma**m, rtol=1e-12)
    assert path_per_cycle(g, dt, lp) == pytest.approx(g * dt * lp, rel=1e-12)
    np.testing.assert_allclose(
        damage_per_path(sigma, m, lp), damage_rate(sigma, g, m) * dt / path_per_cycle(g, dt, lp), rtol=1e-14
    )
    z = np.linspace(0.0, 5.0, 201)
    s = hertz_axis_profile(z, amp=0.12)
    integral = DepthProfile(z, s).integral_of_power(m, 2.0)
    per_cycle = g * dt / (1.0 - q0) * integral  # physics.md §6: dh/dN
    assert window_rate(z, s, m, g, dt, q0, 2.0, lp) == pytest.approx(per_cycle / (g * dt * lp), rel=1e-14)
    # g and dt cancel in S' units
    assert window_rate(z, s, m, 1.0, 1.0, q0, 2.0, lp) == pytest.approx(per_cycle / (g * dt * lp), rel=1e-14)


def test_window_integral_converges_at_second_order_in_the_depth_grid():
    m, window = 0.3, 2.0
    exact = quad(lambda z: float(hertz_axis_profile(z)) ** m, 0.0, window, epsabs=0, epsrel=1e-13)[0]
    errors = []
    for n in (40, 80, 160, 320):
        z = np.linspace(0.0, 4.0, n + 1)
        errors.append(abs(window_rate(z, hertz_axis_profile(z), m, 1.0, 1.0, 0.0, window, 1.0) - exact))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    # trapezoid rule on a smooth profile, deterministic: orders within 1.04e-3 of 2 and the finest relative
    # error 9.5e-6 (measured), bounds about 5x those
    np.testing.assert_allclose(orders, 2.0, atol=5e-3)
    assert errors[-1] < 4e-5 * exact


def test_rate_keeps_growing_with_the_window_for_m_below_one_half():
    z = np.linspace(0.0, 5.0, 501)
    s = hertz_axis_profile(z, amp=0.12)
    rows = window_sensitivity(z, s, 0.3, 1.0, 1.0, 0.0, [1.0, 10.0, 100.0, 1e3, 1e4, 1e5, math.inf], 1.0)
    rates = [r["steady_rate_estimate"] for r in rows]
    assert all(b > 1.5 * a for a, b in zip(rates[:-2], rates[1:-1], strict=True))
    assert rates[-1] == math.inf and rows[-1]["log_slope"] is None and rows[0]["log_slope"] is None
    slopes = [r["log_slope"] for r in rows[1:-1]]
    # d ln(rate)/d ln(W) tends to 1 - 2m = 0.4 (from above for this profile): W^(1-2m) growth
    assert all(b < a for a, b in zip(slopes[:-1], slopes[1:], strict=True))
    assert 0.4 < slopes[-1] < 0.41


def test_rate_converges_with_the_window_for_m_above_one_half():
    z = np.linspace(0.0, 5.0, 501)
    s = hertz_axis_profile(z, amp=0.12)
    unbounded = window_rate(z, s, 0.8, 1.0, 1.0, 0.0, math.inf, 1.0)
    far = window_rate(z, s, 0.8, 1.0, 1.0, 0.0, 1e8, 1.0)
    assert math.isfinite(unbounded) and far == pytest.approx(unbounded, rel=6e-5) and far < unbounded
    # the tail beyond W = 1e8 is of order W^(1 - 2m) = 1.6e-5 here; measured 1.29e-5


@pytest.mark.parametrize(
    ("depth", "sigma", "match"),
    [
        ([0.0], [0.1], "depth"),
        ([0.0, 1.0], [0.1, 0.2, 0.3], "sigma_tilde: shape"),
        ([-0.1, 1.0], [0.1, 0.2], r"depth: first value -0\.1"),
        ([0.0, 1.0, 1.0], [0.1, 0.2, 0.3], "strictly increasing"),
        ([0.0, 1.0], [0.1, -0.2], r"sigma_tilde: -0\.2 at index 1"),
        ([0.0, 1.0], [0.1, np.nan], "sigma_tilde: nan"),
        ([0.0, 1.0], [0.0, 0.0], "maximum must be > 0"),
    ],
)
def test_bad_profiles_are_rejected(depth, sigma, match):
    with pytest.raises(ValueError, match=match):
        DepthProfile(np.array(depth), np.array(sigma))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"initial_damage": 1.0}, r"initial_damage = 1\.0: must be in \[0, 1\)"),
        ({"window": 0.0}, r"window = 0\.0: must be > 0"),
        ({"m": -1.0}, r"m = -1\.0: must be finite and > 0"),
        ({"g": 0.0}, r"g = 0\.0: must be finite and > 0"),
        ({"cycle_time": math.inf}, r"cycle_time = inf"),
        ({"spacing_ratio": -2.0}, r"spacing_ratio = -2\.0"),
    ],
)
def test_bad_window_rate_arguments_are_rejected(kwargs, match):
    args = {"m": 0.3, "g": 1.0, "cycle_time": 1.0, "initial_damage": 0.0, "window": 2.0, "spacing_ratio": 1.0}
    args.update(kwargs)
    z = np.linspace(0.0, 3.0, 31)
    with pytest.raises(ValueError, match=match):
        window_rate(z, hertz_axis_profile(z), **args)


@pytest.mark.parametrize("m", [0.3, 2.0, 3.0])
@pytest.mark.parametrize("spread", [3e-7, 9e-7])
def test_integral_of_a_nearly_constant_segment_is_exact_to_rounding(m, spread):
    """A segment whose ends differ by less than 1e-6 relative is integrated by the series of the mean of
    s^m in the relative spread (the closed form cancels there): against 8-point Gauss-Legendre of the
    linear segment to the power m, exact to rounding for an integrand this smooth. The series' first
    correction m (m - 1) spread^2 / 24 is 1e-14 .. 2e-12 relative here, its remainder O(spread^4)."""
    lo = 0.2
    hi = lo * (1.0 + spread)
    p = DepthProfile(np.array([0.0, 1.0]), np.array([lo, hi]))
    x, w = np.polynomial.legendre.leggauss(8)
    exact = 0.5 * np.sum(w * (lo + (hi - lo) * 0.5 * (x + 1.0)) ** m)
    assert p.integral_of_power(m, 1.0) == pytest.approx(exact, rel=1e-14, abs=0.0)


def test_a_profile_of_unsigned_integers_is_read_as_numbers():
    """Samples given as unsigned integers (e.g. read from an image) are the same profile as their float
    values: it rises to its maximum at depth 1 and falls strictly below, so that is where the examined zone
    of the kinetics ends, whatever the dtype (integer differences must not wrap around)."""
    depth = np.linspace(0.0, 3.0, 7)
    counts = np.array([1, 3, 5, 4, 3, 2, 1], dtype=np.uint8)
    p = DepthProfile(depth, counts)
    assert p.monotone_depth == 1.0
    assert p.sigma.dtype == np.float64
    np.testing.assert_array_equal(p.sigma, [1.0, 3.0, 5.0, 4.0, 3.0, 2.0, 1.0])
