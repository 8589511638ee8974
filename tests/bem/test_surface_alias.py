"""The aliases' sum of the periodic stress spectra: its Chebyshev interpolation converges spectrally to the
direct sum at every mode, the barycentric weights are exact for polynomials, and the interpolated path of
the stress planes equals the alias sum written out directly."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import bem.surface.alias as al
from bem.stress import von_mises
from bem.surface.stress import stress_plane

NU = 0.47


def _direct(monkeypatch, shape, d, z):
    monkeypatch.setattr(al, "DIRECT_MODES", 10**9)
    return al.alias_coefficients(shape, d, NU, z, al.alias_rings(z, d))


def _interpolated(monkeypatch, shape, d, z, nodes):
    monkeypatch.setattr(al, "DIRECT_MODES", 0)
    monkeypatch.setattr(al, "CHEBYSHEV_NODES", nodes)
    return al.alias_coefficients(shape, d, NU, z, al.alias_rings(z, d))


@pytest.mark.parametrize("zd", [0.0, 0.3, 1.0, 2.5])
def test_interpolation_converges_spectrally_to_the_direct_sum(monkeypatch, zd):
    """The sum is analytic on the quarter zone (nearest singularity pi/d beyond it): the error falls by orders
    of magnitude per 4 nodes, and the default nodes leave roundoff (errors in units of the unit mode)."""
    shape, d = (96, 70), 0.01
    ref = _direct(monkeypatch, shape, d, zd * d)
    errs = [np.abs(_interpolated(monkeypatch, shape, d, zd * d, n) - ref).max() for n in (8, 12, 16)]
    assert errs[1] < 1e-2 * errs[0] and errs[2] < 1e-2 * errs[1], errs
    monkeypatch.undo()
    default = _interpolated(monkeypatch, shape, d, zd * d, al.CHEBYSHEV_NODES)
    assert np.abs(default - ref).max() <= 1e-13, np.abs(default - ref).max()


def test_the_sum_leaves_out_the_mode_itself_and_scales_with_the_pixel(monkeypatch):
    """At the surface the whole sum (mode and aliases) of s_zz is -1 at every k (Poisson: the pixel's sincs
    over all aliases sum to 1), so the aliases' part is -1 + sinc sinc up to the ring cut, whose half-weighted
    last ring leaves O(R^-3) (measured 4.9e-3, 6.2e-4, 7.8e-5 at 4, 8, 16 rings); and with k and z in pixel
    units the coefficients do not depend on the pixel."""
    shape, d = (40, 30), 0.01
    kx = 2 * np.pi * np.arange(21) / (40 * d)
    ky = 2 * np.pi * np.arange(16) / (30 * d)
    own = np.sinc(kx * d / (2 * np.pi))[:, None] * np.sinc(ky * d / (2 * np.pi))[None, :]
    monkeypatch.setattr(al, "DIRECT_MODES", 10**9)
    err = [np.abs(al.alias_coefficients(shape, d, NU, 0.0, r)[2] + 1.0 - own).max() for r in (4, 8, 16)]
    assert err[2] < 1e-4, err  # measured 7.8e-5
    assert 7.0 < err[0] / err[1] < 9.0 and 7.0 < err[1] / err[2] < 9.0, err
    a = _direct(monkeypatch, shape, d, 0.013)
    np.testing.assert_allclose(_direct(monkeypatch, shape, 0.37, 0.37 * 1.3), a, rtol=1e-12, atol=1e-15)


@given(st.integers(2, 12), st.integers(0, 2**31 - 1))
def test_barycentric_weights_are_exact_for_polynomials(n, seed):
    rng = np.random.default_rng(seed)
    nodes = al.chebyshev_points(n, 3.0)
    coef = rng.standard_normal(n)
    x = np.concatenate([rng.uniform(0.0, 3.0, 7), nodes[[0, -1]], [nodes[n // 2]]])
    b = al.barycentric_matrix(nodes, x)
    np.testing.assert_allclose(b @ np.polyval(coef, nodes), np.polyval(coef, x), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(b.sum(axis=1), 1.0, rtol=1e-12)
    assert np.all(np.diff(nodes) > 0) and nodes[0] == 0.0 and np.isclose(nodes[-1], 3.0)


@pytest.mark.parametrize("shape", [(96, 96), (101, 98)])
def test_interpolated_planes_equal_the_direct_alias_sum(shape, direct_periodic_stress):
    """Above DIRECT_MODES the planes take the interpolated sum: at the surface, within the ring cap and at a
    depth of two rings they equal the stress written out directly (every mode and alias) to 1e-12 of the
    largest stress."""
    assert (shape[0] // 2 + 1) * (shape[1] // 2 + 1) > al.DIRECT_MODES
    rng = np.random.default_rng(5)
    p = np.clip(rng.normal(0.0, 1.0, shape), 0.0, None)
    d, nu = 0.1, 0.3
    for zk in d * np.array([0.0, 0.3, 1.0, 2.5]):
        ref = von_mises(direct_periodic_stress(p, d, nu, zk))
        assert np.abs(von_mises(stress_plane(p, d, nu, zk, True)) - ref).max() <= 1e-12 * ref.max(), zk
