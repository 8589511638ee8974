"""Cell stress closed form against brute-force quadrature of the Boussinesq point load; the evaluation
strategies (per-cell sum, direct summation by parts, FFT plane, FFT line) against each other."""

import warnings

import numpy as np
import pytest
from scipy.integrate import IntegrationWarning, quad

from bem.grid import PressurePatch
from bem.stress import cell_stress, stress_at_points, stress_on_plane, stress_on_xz_plane
from bem.stress.cell_stress import FAR
from bem.stress.evaluate import merge_patches
from bem.stress.line_engine import LineEngine

EPS = np.finfo(float).eps


def boussinesq(x, y, z, nu):
    """Point load (unit force) stresses, Johnson eq 3.18 (the xy term from the polar decomposition
    ``T = A I + B e_r e_r`` of the (1 - 2 nu) part of sigma_xx), tension positive, z into the body."""
    r2 = x * x + y * y
    rho = np.sqrt(r2 + z * z)
    c, o = 1.0 - 2.0 * nu, 1.0 - z / rho
    sx = c / r2 * (o * (x * x - y * y) / r2 + z * y * y / rho**3) - 3 * z * x * x / rho**5
    sy = c / r2 * (o * (y * y - x * x) / r2 + z * x * x / rho**3) - 3 * z * y * y / rho**5
    sz = -3 * z**3 / rho**5
    txy = c / r2 * (2 * o * x * y / r2 - x * y * z / rho**3) - 3 * x * y * z / rho**5
    return np.array([sx, sy, sz, txy, -3 * y * z * z / rho**5, -3 * x * z * z / rho**5]) / (2 * np.pi)


def quad_cell(px, py, z, h, nu, comp):
    """Brute-force 2-D adaptive quadrature over the cell [-h/2, h/2]^2, breaking at the field point."""
    bx = [px] if abs(px) < h / 2 else None
    by = [py] if abs(py) < h / 2 else None

    def inner(xi):
        return quad(lambda e: boussinesq(px - xi, py - e, z, nu)[comp], -h / 2, h / 2, points=by,
                    epsabs=1e-14, epsrel=1e-12, limit=400)[0]

    with warnings.catch_warnings():  # roundoff warnings: the tolerance asked for is near machine precision
        warnings.simplefilter("ignore", IntegrationWarning)
        return quad(inner, -h / 2, h / 2, points=bx, epsabs=1e-14, epsrel=1e-12, limit=400)[0]


# inside, outside, below an edge and a corner, near-surface (z -> 0) inside and at an edge, and 3 h away
# (z -> 0 needs many quadrature panels: those points are marked slow; the fast z -> 0 check is analytic)
NEAR = [(0.1, 0.2, 0.3), (0.7, -0.3, 0.05), (3.0, 1.0, 2.0),
        pytest.param((0.5, 0.13, 0.01), marks=pytest.mark.slow),
        pytest.param((0.5, 0.5, 1e-3), marks=pytest.mark.slow),
        pytest.param((0.2, 0.1, 1e-3), marks=pytest.mark.slow)]


@pytest.mark.parametrize("pt", NEAR)
def test_cell_closed_form_matches_quadrature_near(pt):
    px, py, z = pt
    cs = cell_stress(px, py, z, 1.0, 0.3)
    q = np.array([quad_cell(px, py, z, 1.0, 0.3, c) for c in range(6)])
    # the quadrature is asked for 1e-12 relative (the values are O(1)); the closed form is exact to rounding
    assert np.abs(cs - q).max() < 1e-11


@pytest.mark.parametrize("d", [0.8 * FAR, 1.2 * FAR, 1e5])
def test_cell_far_field_matches_quadrature(d):
    """Both sides of the switch to the Gauss point-load expansion, and far beyond, relative accuracy."""
    px, py, z = 0.6 * d, -0.3 * d, 0.74 * d
    cs = cell_stress(px, py, z, 1.0, 0.47)
    q = np.array([quad_cell(px, py, z, 1.0, 0.47, c) for c in range(6)])
    scale = np.abs(q).max()
    # corner sums lose (d/h)^2 ulps below FAR, the expansion's truncation is 1e-2 (h/d)^6 above it;
    # the quadrature is asked for 1e-12 relative
    assert np.abs(cs - q).max() < 1e-11 * scale


def test_cell_surface_limits():
    nu = 0.3
    under = cell_stress(0.1, -0.2, 1e-12, 1.0, nu)
    assert under[2] == pytest.approx(-1.0, abs=1e-11)
    assert np.abs(under[4:]).max() < 1e-11  # frictionless surface
    exact0 = cell_stress(0.1, -0.2, 0.0, 1.0, nu)
    assert np.abs(exact0 - under).max() < 1e-11  # z -> 0 is continuous off the cell edges
    outside = cell_stress(2.0, 0.3, 0.0, 1.0, nu)
    assert outside[2] == 0.0 and outside[4] == 0.0 and outside[5] == 0.0


def _random_patches():
    rng = np.random.default_rng(1)
    return [PressurePatch(x0=-0.3, y0=0.2, h=0.1, p=rng.uniform(0, 1, (7, 5))),
            PressurePatch(x0=0.6, y0=-0.4, h=0.1, p=rng.uniform(0, 1, (3, 4)))]


def _rounding(patches):
    """Worst-case rounding of a sum over all cells of O(1) terms times the pressure."""
    lat = merge_patches(patches)
    return 16 * EPS * lat.p.size * np.abs(lat.p).max()


def test_direct_equals_sum_of_cells():
    patches = _random_patches()
    pts = np.array([[0.05, 0.33, 0.07], [1.0, -1.0, 0.5], [0.0, 0.0, 0.0], [-0.3, 0.2, 0.01], [5, 5, 3]])
    ref = np.zeros((len(pts), 6))
    for pt in patches:
        for i in range(pt.p.shape[0]):
            for j in range(pt.p.shape[1]):
                dx, dy = pts[:, 0] - pt.x[i], pts[:, 1] - pt.y[j]
                ref += pt.p[i, j] * cell_stress(dx, dy, pts[:, 2], pt.h, 0.3)
    assert np.abs(stress_at_points(patches, 0.3, pts) - ref).max() < _rounding(patches)


@pytest.mark.parametrize("z", [0.0, 0.05, 2.0])
def test_fft_plane_equals_direct(z):
    patches = _random_patches()
    x, y, s = stress_on_plane(patches, 0.3, z, margin=3)
    X, Y = np.meshgrid(x, y, indexing="ij")
    d = stress_at_points(patches, 0.3, np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, z)]))
    assert np.abs(d.reshape(s.shape) - s).max() < _rounding(patches)


@pytest.mark.parametrize("ny", [6, 7])
def test_fft_line_equals_direct(ny):
    """Line engine: general columns, bounding-box columns (X parity) and rows symmetric about y (Y parity)."""
    rng = np.random.default_rng(ny)
    patches = _random_patches()
    lat = merge_patches(patches)
    xs = lat.x0 + lat.h * np.arange(-4, 15)
    zz = np.array([0.0, 0.03, 0.5])
    a = stress_on_xz_plane(patches, 0.3, xs, zz, y=0.25)
    X, Z = np.meshgrid(xs, zz, indexing="ij")
    b = stress_at_points(patches, 0.3, np.column_stack([X.ravel(), np.full(X.size, 0.25), Z.ravel()]))
    assert np.abs(a - b.reshape(a.shape)).max() < _rounding(patches)
    sym = PressurePatch(x0=-0.35, y0=-(ny - 1) / 2 * 0.1, h=0.1, p=rng.uniform(0, 1, (8, ny)))
    eng = LineEngine(merge_patches(sym), 0.3, 0.0, 0, 8)
    assert eng.ysym and eng.symx
    # z > 0 only: with an even row count y = 0 is a cell edge, where the surface stress jumps
    c = eng.stress(zz[1:])
    for k, zk in enumerate(zz[1:]):
        d = stress_at_points(sym, 0.3, np.column_stack([eng.x, 0 * eng.x, np.full(8, zk)]))
        assert np.abs(c[k] - d).max() < _rounding([sym])


def test_xz_plane_off_lattice_uses_direct():
    patches = _random_patches()
    xs = np.linspace(-0.5, 1.0, 7) + 0.0123
    zz = np.array([0.1, 0.4])
    a = stress_on_xz_plane(patches, 0.3, xs, zz, y=0.1)
    X, Z = np.meshgrid(xs, zz, indexing="ij")
    b = stress_at_points(patches, 0.3, np.column_stack([X.ravel(), np.full(X.size, 0.1), Z.ravel()]))
    assert np.array_equal(a, b.reshape(a.shape))


def test_lattice_checks():
    p = np.ones((2, 2))
    with pytest.raises(ValueError, match="differs"):
        merge_patches([PressurePatch(0, 0, 0.1, p), PressurePatch(0, 0, 0.2, p)])
    with pytest.raises(ValueError, match="not on the lattice"):
        merge_patches([PressurePatch(0, 0, 0.1, p), PressurePatch(0.05, 0, 0.1, p)])
    with pytest.raises(ValueError, match="z must be >= 0"):
        stress_at_points(PressurePatch(0, 0, 0.1, p), 0.3, np.array([[0.0, 0.0, -1.0]]))
