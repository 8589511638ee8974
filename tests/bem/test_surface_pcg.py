"""The preconditioned and nested Polonsky-Keer solve of a height map against the plain iteration: the same
contact up to what the stopping tolerance leaves open, a converged residual, MapContactError when the cap
is too small, far fewer iterations than the plain iteration (a broken preconditioner would not), and the
allocation-free circulant inverse against :meth:`SurfaceOperator.circulant_inverse`, the product split
over threads against the serial one."""

import numpy as np
import pytest

from bem._runtime import parallel
from bem.material.viscoelastic import Material
from bem.surface import MapContactError, complementarity_residual, solve_map_contact, surface_operator
from bem.surface.cg import polonsky_keer
from bem.surface.solver import NESTED_MIN

ELASTIC = Material(E=2.0, nu=0.3)
N, LOAD, TOL = 256, 0.02, 1e-6


def _pressure_spread(op, p) -> float:
    """How far the stopping test lets a pressure move, over max p: a gap error of at most
    ``tol ptp(w)`` per pixel (the residual's gap terms) changes the pressure by at most ``||m||_1`` times
    that, ``m`` the kernel of the inverse operator (exact on full contact; the circulant inverse's kernel
    on a free map), so two solutions that both pass the test differ by at most twice ``K tol max p`` with
    this ``K``."""
    fx, fy = op._fft_shape
    work = op.workspace()
    op.inverse_into(np.zeros(op.shape), np.empty(op.shape), work)  # builds the inverse multiplier
    kernel = np.fft.irfftn(op._inv_mult, s=(fx, fy), axes=(0, 1))
    return float(np.abs(kernel).sum() * np.ptp(op.apply(p)) / p.max())


@pytest.mark.parametrize("periodic", [True, False])
def test_preconditioned_nested_solve_is_the_plain_solution(periodic, rough_map):
    assert N >= NESTED_MIN  # the solver nests on this map: its coarse levels are part of what is checked
    d = 1.0 / N
    h = rough_map(N, 7)
    op = surface_operator(ELASTIC, 0.0, d, h.shape, periodic)
    plain, D_plain, _w, its_plain, resid_plain = polonsky_keer(op, h.max() - h, LOAD, TOL, 5000)
    s = solve_map_contact(ELASTIC, h, d, load=LOAD, tol=TOL, periodic=periodic)
    assert s.start_iterations > 0  # the coarse levels ran
    K = _pressure_spread(op, plain)
    # measured: the difference is 3-9 tol max p, K is about 37 (periodic)
    assert np.abs(s.pressure - plain).max() <= 2.0 * K * TOL * plain.max()
    # the contact set: the same pixels up to those whose pressure lies within that spread of 0
    border = np.abs(plain) <= 2.0 * K * TOL * plain.max()
    assert np.array_equal((s.pressure > 0) & ~border, (plain > 0) & ~border)
    assert s.area_fraction == pytest.approx(float((plain > 0).mean()), abs=1e-3)
    # the approach: a gap error of tol ptp(w) at most in each
    assert abs(s.approach - D_plain) <= 2.0 * TOL * float(np.ptp(s.displacement))


@pytest.mark.parametrize("periodic", [True, False])
def test_reported_residual_is_the_solution_s_and_below_tol(periodic, rough_map):
    d = 1.0 / N
    h = rough_map(N, 11)
    s = solve_map_contact(ELASTIC, h, d, load=LOAD, tol=TOL, periodic=periodic)
    assert s.method == "pk" and s.residual <= TOL
    g = (h.max() - h) - s.approach + s.displacement
    w = surface_operator(ELASTIC, 0.0, d, h.shape, periodic).apply(s.pressure)
    np.testing.assert_allclose(s.displacement, w, rtol=0, atol=1e-12 * np.ptp(w))
    resid = complementarity_residual(s.pressure, g, s.displacement, LOAD, d)
    assert resid == pytest.approx(s.residual, rel=1e-6)
    assert s.load == pytest.approx(d**2 * s.pressure.sum(), rel=1e-12)


def test_unconverged_solve_raises_with_its_cap(rough_map):
    h = rough_map(N, 7)
    with pytest.raises(MapContactError) as err:
        solve_map_contact(ELASTIC, h, 1.0 / N, load=LOAD, tol=TOL, max_iter=3)
    assert err.value.iterations == 3
    assert err.value.residual > TOL


@pytest.mark.parametrize("periodic", [True, False])
def test_preconditioner_cuts_the_iterations(periodic, rough_map):
    # measured on this map: plain 65 / 72 iterations (periodic / free), preconditioned 25 / 24, nested 15 / 17
    # on the finest map; the preconditioner's exact inverse on full contact makes the first step close most
    # of the gap, a wrong or missing one falls back to about the plain count
    d = 1.0 / N
    h = rough_map(N, 7)
    f = h.max() - h
    op = surface_operator(ELASTIC, 0.0, d, h.shape, periodic)
    its_plain = polonsky_keer(op, f, LOAD, TOL, 5000)[3]
    its_pcg = polonsky_keer(op, f, LOAD, TOL, 5000, precondition=True)[3]
    assert its_pcg <= its_plain / 2
    s = solve_map_contact(ELASTIC, h, d, load=LOAD, tol=TOL, periodic=periodic, operator=op)
    assert s.iterations < its_pcg  # the coarse start saves finest-level iterations


@pytest.mark.parametrize("periodic", [True, False])
def test_inverse_into_equals_circulant_inverse(periodic):
    op = surface_operator(ELASTIC, 0.0, 0.05, (20, 14), periodic)
    r = np.random.default_rng(4).random((20, 14))
    out = np.empty((20, 14))
    work = op.workspace()
    ref = op.circulant_inverse(r)
    before = op.products
    for _ in range(2):  # the buffers are reused
        op.inverse_into(r, out, work)
        np.testing.assert_allclose(out, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    assert op.products == before
    # on a periodic map it inverts the operator up to the mean
    if periodic:
        back = op.inverse_into(op.apply(r), out, work)
        np.testing.assert_allclose(back, r - r.mean(), rtol=0, atol=1e-10)


@pytest.mark.parametrize("periodic", [True, False])
@pytest.mark.parametrize("shape", [(21, 10), (16, 48)])
def test_threaded_product_equals_the_serial_one(monkeypatch, periodic, shape):
    op = surface_operator(ELASTIC, 0.0, 0.05, shape, periodic)
    p = np.random.default_rng(5).random(shape)
    work = op.workspace()
    serial, threaded = np.empty(shape), np.empty(shape)
    old = parallel.set_threads(1)
    try:
        op.apply_into(p, serial, work)
        parallel.set_threads(3)  # more blocks than some of the passes have rows or columns to split
        monkeypatch.setattr(parallel, "MAP_FFT_PARALLEL_MIN", 1)
        op.apply_into(p, threaded, work)
    finally:
        parallel.set_threads(old)
    np.testing.assert_array_equal(threaded, serial)  # the same one-dimensional transforms, split over lines


@pytest.mark.parametrize("periodic", [True, False])
def test_single_precision_products_into_buffers(periodic):
    # float32 outputs with the single-precision workspace: the products to single precision, twice in a
    # row from the same buffers; on a periodic map a field with a large mean keeps its remainder (the mean
    # is cast off in double precision)
    op = surface_operator(ELASTIC, 0.0, 0.05, (20, 14), periodic)
    r = 3.0 + 1e-3 * np.random.default_rng(6).random((20, 14))
    work = op.workspace(single=True)
    out = np.empty((20, 14), dtype=np.float32)
    for ref, into in ((op.apply(r), op.apply_into), (op.circulant_inverse(r), op.inverse_into)):
        for _ in range(2):
            got = into(r, out, work)
            assert got is out and got.dtype == np.float32
            np.testing.assert_allclose(got, ref, rtol=0, atol=2e-6 * np.abs(ref).max())
