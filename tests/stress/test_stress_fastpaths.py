"""The fast paths of the line engine against direct summation: the vectorised atan2, the half-length
(DCT-I / DST-I) transforms of symmetric kernel rows, the Y-even-only evaluation of a pressure symmetric
about the line, and the exact off-lattice refinement points (`LineEngine.at`)."""

import math

import numba as nb
import numpy as np
import pytest

from bem.grid import PressurePatch
from bem.reference.hertz_stress import hertz_patch
from bem.stress import reduced_stress_profile, stress_at_points, stress_on_xz_plane, von_mises
from bem.stress.cell_stress import atan2p
from bem.stress.evaluate import _direct_on_lattice, merge_patches
from bem.stress.line_engine import LineEngine

EPS = np.finfo(float).eps


@nb.njit
def _atan2p_many(y, x):
    out = np.empty(y.size)
    for i in range(y.size):
        out[i] = atan2p(y[i], x[i])
    return out


def test_atan2p_matches_libm():
    rng = np.random.default_rng(0)
    n = 200_000
    y = rng.standard_normal(n) * np.exp(rng.uniform(-40, 40, n))
    x = np.abs(rng.standard_normal(n)) * np.exp(rng.uniform(-40, 40, n))
    x[:10], y[10:20], x[20:30] = 0.0, 0.0, np.abs(y[20:30])  # x = 0, y = 0, |y| = x
    x[30], y[30] = 0.0, 0.0
    ref = np.arctan2(y, x)
    got = _atan2p_many(y, x)
    assert np.all(np.abs(got - ref) <= 2 * EPS * np.abs(ref))
    assert got[30] == 0.0 and np.all(got[:10] == math.copysign(math.pi / 2, 1.0) * np.sign(y[:10]))


def _rounding(lat):
    return 16 * EPS * lat.p.size * np.abs(lat.p).max()


@pytest.mark.parametrize(("nx", "ny"), [(8, 6), (9, 7), (13, 1)])
def test_symmetric_pressure_even_only_line_equals_direct(nx, ny):
    """A pressure symmetric about y = 0 on a symmetric box: only xx, yy, zz, zx are computed (xy = yz = 0),
    through the half-length transforms; all six agree with direct summation."""
    rng = np.random.default_rng(nx + ny)
    q = rng.uniform(0, 1, (nx, ny))
    sym = PressurePatch(x0=-(nx - 1) / 2 * 0.1, y0=-(ny - 1) / 2 * 0.1, h=0.1, p=q + q[:, ::-1])
    eng = LineEngine(merge_patches(sym), 0.3, 0.0, 0, nx)
    assert eng.symx and eng.ysym and eng.even_only
    zz = np.array([0.03, 0.4, 3.0]) if ny % 2 == 0 else np.array([0.0, 0.03, 0.4, 3.0])
    c = eng.stress(zz)
    for k, zk in enumerate(zz):
        d = stress_at_points(sym, 0.3, np.column_stack([eng.x, 0 * eng.x, np.full(nx, zk)]))
        assert np.abs(c[k] - d).max() < _rounding(sym)
        xr = eng.x + 0.37 * sym.h
        r = eng.at(xr, np.full(nx, zk))
        d = stress_at_points(sym, 0.3, np.column_stack([xr, 0 * xr, np.full(nx, zk)]))
        assert np.abs(r - d).max() < _rounding(sym)


def test_symmetric_window_wider_than_box_equals_direct():
    """XZ plane on a column window centred on the box and wider than it (symmetric kernel rows, output
    columns wrapping the circular period) and on a narrower centred window."""
    rng = np.random.default_rng(5)
    pt = PressurePatch(x0=0.0, y0=-0.2, h=0.1, p=rng.uniform(0, 1, (10, 6)))
    zz = np.array([0.0, 0.05, 1.0])
    for lo, hi in ((-6, 16), (2, 8)):
        xs = pt.x0 + pt.h * np.arange(lo, hi)
        a = stress_on_xz_plane(pt, 0.3, xs, zz, y=0.13)
        X, Z = np.meshgrid(xs, zz, indexing="ij")
        b = stress_at_points(pt, 0.3, np.column_stack([X.ravel(), np.full(X.size, 0.13), Z.ravel()]))
        assert np.abs(a - b.reshape(a.shape)).max() < _rounding(pt)


def test_profile_refinement_is_exact_at_the_reported_x():
    """The reported maximum is the exact von Mises stress at the reported x (direct summation, all six
    components), for a pressure symmetric in y only to rounding (the Hertz cell averages)."""
    patch = hertz_patch(1.0, 1.0, 48)
    z = np.array([0.0, 0.02, 0.3, 0.55, 2.0])
    prof = reduced_stress_profile(patch, 0.47, z)
    pts = np.column_stack([prof.x_of_max, 0 * z, z])
    vm = von_mises(_direct_on_lattice(merge_patches(patch), 0.47, pts))
    assert np.abs(vm - prof.sigma_max).max() < 64 * EPS
