"""A single sinusoidal wave along x in full contact (Westergaard; Johnson, Contact Mechanics §13.2):
``p(x) = p_mean + p* cos(2 pi x / lambda)``, ``p* = pi E* amplitude / lambda`` for the elastic half-space, and
for the moving viscoelastic one the Fourier form of physics.md §3, exact per mode: the pressure mode is the
height mode over the multiplier. On the pixel grid the multiplier is the periodic pixel symbol (exact to
rounding) and tends to the continuous one at O((k d)^2)."""

import numpy as np
import pytest

from bem.material.viscoelastic import Material
from bem.surface import continuous_multiplier, periodic_symbol, solve_map_contact

AMP = 0.01
WAVE = 1.0
P_MEAN = 0.2  # well above p* (full contact)


def _wave(n: int) -> np.ndarray:
    x = np.arange(n) * WAVE / n
    return AMP * np.cos(2 * np.pi * x / WAVE)[:, None] * np.ones((1, 4))


def _mode(p: np.ndarray) -> complex:
    """Complex amplitude c of p = p_mean + 2 Re(c e^{ikx}) along axis 0 (k = one wave per cell)."""
    return complex(np.fft.fft(p[:, 0])[1] / p.shape[0])


def test_elastic_full_contact_is_westergaard_to_order_two():
    mat = Material(E=2.0, nu=0.3)
    p_star = np.pi * mat.E_star * AMP / WAVE
    errs = []
    for n in (32, 64, 128):
        s = solve_map_contact(mat, _wave(n), WAVE / n, pressure=P_MEAN, tol=1e-12)
        assert s.area_fraction == 1.0 and s.patches == 1
        c = _mode(s.pressure)
        # exact for the discrete operator: the pressure mode is the height mode over the pixel symbol
        S = periodic_symbol(mat, 0.0, WAVE / n, (n, 4))[1, 0]
        assert abs(c - 0.5 * AMP / S) <= 1e-10 * abs(c)
        # a pure cosine: no other mode, the mean is the nominal pressure
        np.testing.assert_allclose(s.pressure, P_MEAN + 2 * (c * np.exp(2j * np.pi * np.arange(n) / n)).real[
            :, None] * np.ones((1, 4)), rtol=0, atol=1e-11 * P_MEAN)
        errs.append(abs(2 * abs(c) / p_star - 1.0))
        assert s.friction_coefficient == pytest.approx(0.0, abs=1e-14)
    # e = c2 (k d)^2 + c3 (k d)^3 + ...: observed orders rise toward 2 (measured 1.95, 1.98)
    order = np.log2(errs[0] / errs[1]), np.log2(errs[1] / errs[2])
    assert 1.85 < order[0] < order[1] < 2.05, (errs, order)
    assert errs[-1] < 2e-4


@pytest.mark.parametrize("velocity", [0.05, 0.3, 2.0])
def test_viscoelastic_full_contact_mode_and_friction(velocity):
    mat = Material.from_c(1.0, 0.47, 10.0, [0.2])
    k = 2 * np.pi / WAVE
    errs, errs_mu = [], []
    for n in (32, 64, 128):
        d = WAVE / n
        s = solve_map_contact(mat, _wave(n), d, pressure=P_MEAN, velocity=velocity, tol=1e-11)
        assert s.area_fraction == 1.0 and s.method == "active-set"
        c = _mode(s.pressure)
        S = periodic_symbol(mat, velocity, d, (n, 4))[1, 0]
        assert abs(c - 0.5 * AMP / S) <= 1e-9 * abs(c)
        # mu = -<p dh/dx>/p_mean; central differences give dh/dx = -AMP sin(kx) sin(kd)/d, so
        # mu = -(AMP sin(kd)/d) Im(c)/p_mean exactly on the grid
        mu_grid = -(AMP * np.sin(k * d) / d) * c.imag / P_MEAN
        assert s.friction_coefficient == pytest.approx(mu_grid, rel=1e-9)
        # continuum (physics.md §3): c = AMP / (2 M(k)), mu = -AMP k Im(c) / p_mean > 0
        c_cont = 0.5 * AMP / continuous_multiplier(mat, velocity, k, 0.0)
        mu_cont = -AMP * k * c_cont.imag / P_MEAN
        assert mu_cont > 0
        errs.append(abs(c / c_cont - 1.0))
        errs_mu.append(abs(s.friction_coefficient / mu_cont - 1.0))
    # the mode at O((k d)^2); mu also carries the central difference's -(k d)^2/6, which partly cancels the
    # symbol's error (observed orders 2.3-2.5): at least second order
    order = np.log2(errs[0] / errs[1]), np.log2(errs[1] / errs[2])
    assert 1.8 < order[0] <= order[1] + 0.05 < 2.1, (errs, order)
    order_mu = np.log2(errs_mu[0] / errs_mu[1]), np.log2(errs_mu[1] / errs_mu[2])
    assert min(order_mu) > 1.8, (errs_mu, order_mu)
