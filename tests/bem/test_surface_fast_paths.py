"""The height-map solver's fast paths against their plain forms: the interpolated alias sum against the direct
sum on whole grids (Nyquist rows included), the cached symbol against a fresh build, the allocation-free
product against :meth:`SurfaceOperator.apply`, and the fused Polonsky-Keer loop, plain and
preconditioned, against the iteration written out in numpy."""

import numpy as np
import pytest

from bem.material.viscoelastic import Material
from bem.surface import complementarity_residual, solve_map_contact, surface_operator
from bem.surface.cg import RESTART_FRACTION, polonsky_keer
from bem.surface.operator import (
    ALIASES,
    _alias_sum,
    _build_symbol,
    _interpolated_alias_sum,
    periodic_symbol,
    sliding_factors,
)

ELASTIC = Material(E=2.0, nu=0.3)
VISCO = Material.from_c(1.0, 0.47, 5.0, [0.05, 0.003])


def _rough(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    q = np.fft.fftfreq(n) * n
    Q = np.hypot(q[:, None], q[None, :])
    amp = np.where((Q >= 1) & (Q <= n / 4), np.maximum(Q, 1) ** -1.8, 0.0)
    h = np.fft.ifft2(amp * np.exp(2j * np.pi * rng.random((n, n)))).real
    return 0.01 * h / h.std()


@pytest.mark.parametrize("shape", [(32, 32), (21, 10), (16, 48)])
@pytest.mark.parametrize("mat,velocity", [(ELASTIC, 0.0), (VISCO, 0.0), (VISCO, 2.0), (VISCO, np.inf)])
def test_interpolated_alias_sum_equals_the_direct_sum(shape, mat, velocity):
    nx, ny = shape
    d = 1.0 / nx
    a = 0.5 * d * 2 * np.pi * np.fft.fftfreq(nx, d=d)[: nx // 2 + 1]  # the Nyquist row is a = -pi/2
    b = 0.5 * d * 2 * np.pi * np.fft.rfftfreq(ny, d=d)
    m = np.arange(-ALIASES, ALIASES + 1)
    fac = np.ascontiguousarray(sliding_factors(mat, velocity, (2.0 / d) * (a[:, None] + np.pi * m[None, :])))
    direct = _alias_sum(a, b, fac, ALIASES)
    fast = _interpolated_alias_sum(a, b, fac, ALIASES)
    # the Chebyshev interpolant of analytic functions on the square: rounding level (measured 6e-15)
    scale = np.abs(direct).max()
    assert np.max(np.abs(fast - direct)) < 1e-13 * scale


def test_cached_symbol_equals_a_fresh_build_and_is_read_only():
    first = periodic_symbol(VISCO, 1.5, 0.02, (24, 18))
    again = periodic_symbol(VISCO, 1.5, 0.02, (24, 18))
    assert again is first
    assert not first.flags.writeable
    fresh = _build_symbol(VISCO, 1.5, 0.02, 24, 18, ALIASES)
    np.testing.assert_allclose(first, fresh, rtol=0, atol=1e-15 * np.abs(fresh).max())
    # a different parameter is a different entry
    other = periodic_symbol(VISCO, 1.5, 0.02, (24, 20))
    assert other.shape == (24, 11)


@pytest.mark.parametrize("periodic", [True, False])
@pytest.mark.parametrize("mat,velocity", [(ELASTIC, 0.0), (VISCO, 1.0)])
def test_apply_into_equals_apply(periodic, mat, velocity):
    op = surface_operator(mat, velocity, 0.05, (20, 14), periodic)
    p = np.random.default_rng(3).random((20, 14))
    out = np.empty((20, 14))
    work = op.workspace()
    ref = op.apply(p)
    for _ in range(2):  # the buffers are reused: a second product is as good as the first
        op.apply_into(p, out, work)
        np.testing.assert_allclose(out, ref, rtol=0, atol=1e-14 * np.abs(ref).max())


def _numpy_pk(op, f, load, tol, precondition, max_iter=5000):
    """Polonsky & Keer's iteration in plain numpy (the same steps as bem.surface.cg, unfused), plain or
    preconditioned by the circulant inverse on the contact set."""
    d2 = op.pixel**2
    p = np.full(op.shape, load / (d2 * f.size))
    t = np.zeros_like(p)
    g_old, delta = 1.0, 0.0
    for it in range(1, max_iter + 1):
        w = op.apply(p)
        g = w + f
        act = p > 0
        gbar = float(g[act].mean())
        g -= gbar
        if complementarity_residual(p, g, w, load, op.pixel) <= tol:
            return p, gbar, it
        if precondition:
            z = op.circulant_inverse(np.where(act, g, 0.0))
            z = np.where(act, z - float(z[act].mean()), 0.0)
        else:
            z = np.where(act, g, 0.0)
        G = float(np.dot(g[act], z[act]))
        t = np.where(act, z + delta * (G / g_old) * t, 0.0)
        g_old = G
        r = op.apply(t)
        r -= float(r[act].mean())
        den = float(np.dot(r[act], t[act]))
        tau = float(np.dot(g[act], t[act])) / den if den != 0.0 else 0.0
        join = tau * float(np.dot(t[act], t[act])) / den if precondition and den != 0.0 else tau
        p = np.clip(p - tau * t, 0.0, None)
        overlap = (p == 0) & (g < 0)
        delta = 0.0 if overlap.sum() > (RESTART_FRACTION * act.sum() if precondition else 0) else 1.0
        p[overlap] = -join * g[overlap]
        p *= load / (d2 * p.sum())
    raise AssertionError("numpy Polonsky-Keer did not converge")


@pytest.mark.parametrize("periodic", [True, False])
@pytest.mark.parametrize("precondition", [False, True])
def test_fused_polonsky_keer_equals_the_numpy_iteration(periodic, precondition):
    n, d, load, tol = 48, 1.0 / 48, 0.02, 1e-9
    h = _rough(n, 5)
    f = h.max() - h
    op = surface_operator(ELASTIC, 0.0, d, (n, n), periodic)
    p_ref, D_ref, its_ref = _numpy_pk(op, f, load, tol, precondition)
    p, D, _w, its, resid = polonsky_keer(op, f, load, tol, 5000, precondition=precondition)
    # the same iteration up to the summation order: the same steps and the same solution to well below tol
    assert abs(its - its_ref) <= 2
    np.testing.assert_allclose(p, p_ref, rtol=0, atol=1e-8 * p_ref.max())
    assert D == pytest.approx(D_ref, rel=1e-8)
    assert resid <= tol
    if precondition:  # the solver's method
        s = solve_map_contact(ELASTIC, h, d, load=load, tol=tol, periodic=periodic)
        assert s.iterations == its
        np.testing.assert_array_equal(s.pressure, p)
