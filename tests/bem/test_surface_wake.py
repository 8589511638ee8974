"""The wake filter of the viscoelastic height-map operator (bem.surface.wake) and the solve that uses it:
the filter against the sliding factor it discretises, its restricted inverse against a dense solve, the
preconditioner's effect on GMRES, and the single-precision inner solves against double-precision ones."""

import numpy as np
import pytest

from bem.material.viscoelastic import Material
from bem.surface import sliding_factors, solve_map_contact, surface_operator
from bem.surface import solver as surface_solver
from bem.surface.operator import SurfaceOperator
from bem.surface.wake import row_offsets, wake_filter

TWO_TERMS = Material.from_c(1.0, 0.3, 5.0, [0.02, 0.15])


def _dense_filter(wake, n: int) -> np.ndarray:
    """The filter as an n x n matrix along one line: ``y_i = own p_i + sum_j c_j a_j^(l-1) p_(i+l)``, the
    offsets ``l >= 1`` wrapped on a periodic line (summed over the wraps), cut at the edge of a free one."""
    F = np.eye(n) * wake.own
    i, j = np.indices((n, n))
    for c, a in zip(wake.weights, wake.decay, strict=True):
        if wake.periodic:
            lag = (j - i) % n
            lag[lag == 0] = n
            F += c * a ** (lag - 1) / (1.0 - a**n)
        else:
            F += np.where(j > i, c * a ** np.clip(j - i - 1, 0, None), 0.0)
    return F


@pytest.mark.parametrize("periodic", [True, False])
def test_restricted_inverse_solves_the_restricted_filter(periodic):
    n, ny = 64, 5
    wake = wake_filter(TWO_TERMS, 1.0, 0.01, periodic)
    assert wake is not None and wake.periodic == periodic
    F = _dense_filter(wake, n)
    rng = np.random.default_rng(3)
    t = rng.standard_normal((n, ny))
    mask = rng.random((n, ny)) < 0.6
    mask[:, 0] = True  # one full line
    p = wake.restricted_inverse(t, mask)
    assert np.all(p[~mask] == 0.0)
    for col in range(ny):
        on = mask[:, col]
        # P F P^T p = t on the set; the inverse of the dense restricted matrix
        expect = np.linalg.solve(F[np.ix_(on, on)], t[on, col])
        # exact on a free line; on a periodic one to the wrap's exp(-WRAP_DECAYS/2)
        assert np.allclose(p[on, col], expect, rtol=0, atol=1e-6 * np.abs(expect).max())


@pytest.mark.parametrize("periodic", [True, False])
def test_restricted_inverse_of_an_empty_or_full_set(periodic):
    wake = wake_filter(TWO_TERMS, 1.0, 0.01, periodic)
    t = np.random.default_rng(8).standard_normal((40, 3))
    out = np.full_like(t, np.nan)
    empty = np.zeros(t.shape, dtype=bool)
    assert np.all(wake.restricted_inverse(t, empty) == 0.0)
    assert np.all(wake.solve_on_set(np.empty(0), empty, row_offsets(empty), out) == 0.0)
    full = np.ones(t.shape, dtype=bool)
    p = wake.restricted_inverse(t, full)
    F = _dense_filter(wake, 40)
    np.testing.assert_allclose(F @ p, t, rtol=0, atol=1e-6 * np.abs(t).max())
    # the set's vector read directly gives the same
    q = wake.solve_on_set(np.ascontiguousarray(t[full]), full, row_offsets(full), np.empty_like(t))
    np.testing.assert_array_equal(q, p)


def test_filter_symbol_is_the_dense_filter_and_the_sliding_factor_to_second_order():
    velocity, n = 1.0, 64
    # the symbol is the filter's: the circulant matrix's eigenvalues
    wake = wake_filter(TWO_TERMS, velocity, 0.01, True)
    F = _dense_filter(wake, n)
    x = np.random.default_rng(1).standard_normal(n)
    y = np.fft.ifft(np.fft.fft(x) * wake.symbol(n, 0.01)).real
    assert np.allclose(F @ x, y, atol=1e-12 * np.abs(y).max())
    # k = 0: the relaxed factor c_eff; a fixed wavenumber on refined pixels: F_d -> F at O((k d)^2)
    assert wake.symbol(n, 0.01)[0].real == pytest.approx(TWO_TERMS.c_eff, rel=1e-12)
    k = 2 * np.pi * 4.0  # 4 waves per unit length
    exact = sliding_factors(TWO_TERMS, velocity, np.array([k]))[0]
    errs = []
    for cells in (32, 64, 128, 256):
        d = 1.0 / cells
        sym = wake_filter(TWO_TERMS, velocity, d, True).symbol(cells, d)
        errs.append(abs(sym[4] / exact - 1.0))  # fftfreq index 4 = 4 waves per unit length
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all((orders > 1.9) & (orders < 2.1)), (errs, orders)


def test_no_wake_without_creep_or_at_the_limits():
    assert wake_filter(Material(E=1.0, nu=0.3), 1.0, 0.01, True) is None
    assert wake_filter(TWO_TERMS, 0.0, 0.01, True) is None
    assert wake_filter(TWO_TERMS, np.inf, 0.01, True) is None
    assert surface_operator(TWO_TERMS, 1.0, 0.01, (8, 8), True).wake is not None
    assert surface_operator(TWO_TERMS, 1.0, 0.01, (8, 8), True).symmetric_part().wake is None


def _gmres_iterations(op: SurfaceOperator, f, mask, load) -> int:
    p0 = np.where(mask, load / (op.pixel**2 * mask.sum()), 0.0)
    return surface_solver._solve_set(op, f, mask, p0, float(f.mean()), load, 1e-4, 0.0)[3]


@pytest.mark.parametrize("periodic", [True, False])
def test_wake_split_preconditioner_takes_fewer_gmres_iterations(rough_map, periodic):
    n, load = 128, 0.01
    d = 1.0 / n
    visco = Material.from_c(1.0, 0.3, 5.0, [8.0 * d])
    h = rough_map(n, 5)
    f = h.max() - h
    sol = solve_map_contact(visco, h, d, load=load, velocity=1.0, tol=1e-4, periodic=periodic)
    mask = sol.pressure > 0
    op = surface_operator(visco, 1.0, d, h.shape, periodic)
    plain = SurfaceOperator(op.shape, op.pixel, op.periodic, False, symbol=op.symbol, table=op.table)
    assert plain.wake is None and op.wake is not None
    split, circulant = _gmres_iterations(op, f, mask, load), _gmres_iterations(plain, f, mask, load)
    # measured: 14 against 20 (periodic), 12 against 16 (free)
    assert split <= 0.8 * circulant, (split, circulant)


def _double_precision(monkeypatch):
    """The inner GMRES of the active set in double precision: the single-precision products replaced."""
    monkeypatch.setattr(surface_solver, "INNER_SINGLE", False)


@pytest.mark.parametrize("pressure", [0.01, 0.12])  # partial contact; all but 8 of 4096 pixels
def test_single_precision_inner_solves_give_the_double_precision_contact(monkeypatch, rough_map, pressure):
    n, tol = 64, 1e-10
    d = 1.0 / n
    visco = Material.from_c(1.0, 0.3, 5.0, [4.0 * d])
    h = rough_map(n, 2)
    single = solve_map_contact(visco, h, d, pressure=pressure, velocity=1.0, tol=tol)
    _double_precision(monkeypatch)
    double = solve_map_contact(visco, h, d, pressure=pressure, velocity=1.0, tol=tol)
    assert single.residual <= tol and double.residual <= tol
    if pressure > 0.1:
        assert 0.99 < single.area_fraction < 1.0
    # the same steps: each refinement corrects the single-precision error of the last (1e-7 of its
    # correction), so the contacts agree far below the single precision of one product (measured: 3e-15 and
    # 7e-14 of max p) and below what the tolerance alone would allow
    assert (single.iterations, single.linear_iterations) == (double.iterations, double.linear_iterations)
    pmax = double.pressure.max()
    assert np.abs(single.pressure - double.pressure).max() <= 1e-10 * pmax
    assert np.array_equal(single.pressure > 0, double.pressure > 0)


def test_a_floor_too_loose_for_the_tolerance_is_tightened_until_met(monkeypatch, rough_map):
    n, tol = 64, 1e-8
    d = 1.0 / n
    visco = Material.from_c(1.0, 0.3, 5.0, [4.0 * d])
    h = rough_map(n, 4)
    reference = solve_map_contact(visco, h, d, pressure=0.01, velocity=1.0, tol=tol)
    # a floor far above what the tolerance needs: settled sets miss tol and tighten it, step by step
    monkeypatch.setattr(surface_solver, "GAP_FLOOR", 1e5)
    loose = solve_map_contact(visco, h, d, pressure=0.01, velocity=1.0, tol=tol)
    assert loose.residual <= tol
    assert loose.iterations > reference.iterations
    assert np.abs(loose.pressure - reference.pressure).max() <= 1e-5 * reference.pressure.max()
    # no room to tighten: the solve says so instead of returning
    monkeypatch.setattr(surface_solver, "FLOOR_MIN", 1.0)
    with pytest.raises(surface_solver.MapContactError, match="does not meet the tolerance"):
        solve_map_contact(visco, h, d, pressure=0.01, velocity=1.0, tol=tol)


def test_a_coarse_level_ends_at_its_tolerance_with_the_tension_cleared(rough_map):
    n, load, tol = 64, 0.01, 0.1
    d = 1.0 / n
    visco = Material.from_c(1.0, 0.3, 5.0, [4.0 * d])
    h = rough_map(n, 6)
    f = h.max() - h
    op = surface_operator(visco, 1.0, d, h.shape, True)
    p0 = np.full(h.shape, load / (d**2 * h.size))
    start = surface_solver._active_set(op, f, load, tol, 200, p0, float(f.mean()), start=True)
    p, its, resid = start[0], start[3], start[5]
    assert resid <= tol and p.min() >= 0.0
    full = surface_solver._active_set(op, f, load, tol, 200, p0, float(f.mean()))
    # a start may stop with a few pixels in tension, a solution may not (measured: 8 steps against 10)
    assert its < full[3]
    assert full[0].min() >= 0.0 and full[5] <= tol
