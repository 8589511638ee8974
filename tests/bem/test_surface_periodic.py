"""Periodic height maps: the Polonsky-Keer solve against an independent dense active-set solve of the same
discrete problem, the grid-refined limit of a smooth map with its observed order, and the invariants
(translation by whole pixels, mirror in y, elastic similarity, mu = 0 for an x-symmetric map)."""

import numpy as np
import pytest

from bem.material.viscoelastic import Material
from bem.surface import MapContactError, periodic_symbol, solve_map_contact

ELASTIC = Material(E=2.0, nu=0.3)
VISCO = Material.from_c(1.0, 0.47, 5.0, [0.05])


def _dense_matrix(mat, velocity, d, shape):
    """The periodic operator as a dense matrix: column j = the response to a unit pixel pressure j,
    assembled from the symbol with numpy's complex FFT (not the operator's rfft path)."""
    nx, ny = shape
    S = periodic_symbol(mat, velocity, d, shape)
    full = np.empty((nx, ny), dtype=complex)
    full[:, : ny // 2 + 1] = S
    kx = (-np.arange(nx)) % nx
    for j in range(ny // 2 + 1, ny):
        full[:, j] = np.conj(S[kx, ny - j])
    kernel = np.fft.ifft2(full).real  # response at offset (i, j) to a unit pressure at (0, 0)
    I, J = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    i, j = I.ravel(), J.ravel()
    return kernel[(i[:, None] - i[None, :]) % nx, (j[:, None] - j[None, :]) % ny]


def _dense_active_set(A, f, load, d2):
    """The paper's method: LU solve of [A_SS, -1; 1^T, 0] per active set, drop tension, join penetration."""
    n = f.size
    S = np.ones(n, bool)
    for _ in range(100):
        idx = np.flatnonzero(S)
        K = np.zeros((idx.size + 1, idx.size + 1))
        K[:-1, :-1] = A[np.ix_(idx, idx)]
        K[:-1, -1] = -1.0
        K[-1, :-1] = 1.0
        z = np.linalg.solve(K, np.concatenate([-f[idx], [load / d2]]))
        p = np.zeros(n)
        p[idx] = z[:-1]
        g = A @ p + f - z[-1]
        neg, pen = S & (p < 0), ~S & (g < -1e-14)
        if not neg.any() and not pen.any():
            return p, z[-1]
        S = (S & ~neg) | (pen if not neg.any() else False)
    raise AssertionError("dense active set did not settle")


def test_pk_matches_a_dense_active_set_solve(rough_map):
    n, d = 16, 1.0 / 16
    h = rough_map(n, 2)
    load = 0.02
    s = solve_map_contact(ELASTIC, h, d, load=load, tol=1e-12)
    A = _dense_matrix(ELASTIC, 0.0, d, (n, n))
    p, D = _dense_active_set(A, (h.max() - h).ravel(), load, d * d)
    assert 0.05 < s.area_fraction < 0.6
    np.testing.assert_allclose(s.pressure.ravel(), p, rtol=0, atol=1e-9 * p.max())
    assert s.approach == pytest.approx(D, rel=1e-9)


def test_active_set_gmres_matches_a_dense_viscoelastic_solve(rough_map):
    n, d = 16, 1.0 / 16
    h = rough_map(n, 4)
    load = 0.004
    s = solve_map_contact(VISCO, h, d, load=load, velocity=0.3, tol=1e-11)
    A = _dense_matrix(VISCO, 0.3, d, (n, n))
    p, D = _dense_active_set(A, (h.max() - h).ravel(), load, d * d)
    np.testing.assert_allclose(s.pressure.ravel(), p, rtol=0, atol=1e-8 * p.max())
    # solver-tolerance bound (docs/testing.md): measured 4.2e-14
    assert s.approach == pytest.approx(D, rel=1e-8)
    assert s.friction_coefficient > 0


def test_grid_refined_limit_of_a_smooth_map():
    # two crossed waves in partial contact (peaks between pixels): approach and peak pressure converge at
    # about O(d^2) (measured orders 1.9-2.2); the Richardson limit from 32, 64, 128 pixels predicts 256
    mat = ELASTIC
    vals: dict[str, list[float]] = {"approach": [], "max_pressure": []}
    for n in (32, 64, 128, 256):
        x = (np.arange(n) + 0.5) / n
        h = 0.01 * (np.cos(2 * np.pi * x)[:, None] + np.cos(2 * np.pi * x)[None, :])
        s = solve_map_contact(mat, h, 1.0 / n, pressure=0.01, tol=1e-10)
        vals["approach"].append(s.approach)
        vals["max_pressure"].append(s.max_pressure)
    for key, v in vals.items():
        e1, e2 = v[0] - v[1], v[1] - v[2]
        order = np.log2(abs(e1 / e2))
        assert 1.6 < order < 2.6, (key, v, order)
        limit = v[2] - e2 / (2**order - 1)
        # a convergence check (the error at least halves), not a tolerance: measured 0.078 x the previous
        assert abs(v[3] - limit) < 0.5 * abs(v[2] - limit), (key, v, limit)


@pytest.mark.parametrize("mat,velocity", [(ELASTIC, 0.0), (VISCO, 0.3)])
def test_translation_and_y_mirror(mat, velocity, rough_map):
    n, d = 32, 1.0 / 32
    h = rough_map(n, 7)
    base = solve_map_contact(mat, h, d, pressure=0.01, velocity=velocity, tol=1e-11)
    moved = solve_map_contact(mat, np.roll(h, (5, -3), axis=(0, 1)), d, pressure=0.01, velocity=velocity,
                              tol=1e-11)
    atol = 1e-8 * base.max_pressure
    # solver-tolerance bounds (docs/testing.md): measured 1.4e-15 and 5.0e-12 of the maximum, 7.9e-15 (mu)
    np.testing.assert_allclose(moved.pressure, np.roll(base.pressure, (5, -3), axis=(0, 1)), atol=atol)
    assert moved.friction_coefficient == pytest.approx(base.friction_coefficient, rel=1e-7, abs=1e-12)
    mirror = solve_map_contact(mat, h[:, ::-1], d, pressure=0.01, velocity=velocity, tol=1e-11)
    np.testing.assert_allclose(mirror.pressure, base.pressure[:, ::-1], atol=atol)
    assert mirror.patches == base.patches


def test_elastic_similarity(rough_map):
    n, d, s_ = 32, 1.0 / 32, 3.7
    h = rough_map(n, 9)
    a = solve_map_contact(ELASTIC, h, d, pressure=0.01, tol=1e-11)
    b = solve_map_contact(Material(E=s_ * ELASTIC.E, nu=ELASTIC.nu), h, d, pressure=0.01 * s_, tol=1e-11)
    assert np.array_equal(a.pressure > 0, b.pressure > 0)
    # solver-tolerance bounds (docs/testing.md): measured 6.1e-16 of the maximum and 3.3e-16
    np.testing.assert_allclose(b.pressure / s_, a.pressure, atol=1e-8 * a.max_pressure)
    assert b.approach == pytest.approx(a.approach, rel=1e-8)


def test_mu_zero_for_an_x_symmetric_map_and_nonzero_otherwise(rough_map):
    n, d = 32, 1.0 / 32
    h = rough_map(n, 11)
    sym = 0.5 * (h + np.roll(h[::-1], 1, axis=0))  # h(-x) = h(x) about pixel 0
    s = solve_map_contact(ELASTIC, sym, d, pressure=0.01, tol=1e-11)
    assert abs(s.friction_coefficient) < 1e-12
    asym = solve_map_contact(ELASTIC, h, d, pressure=0.01, tol=1e-11)
    assert abs(asym.friction_coefficient) > 1e-5  # an elastic, asymmetric map: mu is not zero in general
    ve = solve_map_contact(VISCO, sym, d, pressure=0.01, velocity=0.3, tol=1e-10)
    assert ve.friction_coefficient > 1e-3


def test_patches_join_across_the_periodic_edges():
    n, d = 32, 1.0 / 32
    x = np.arange(n) / n
    h = 0.01 * np.cos(2 * np.pi * x)[:, None] * np.cos(2 * np.pi * x)[None, :]  # peaks at 4 corners, centre
    s = solve_map_contact(ELASTIC, h, d, pressure=0.002, tol=1e-10)
    assert s.patches == 2  # the corner peak is one spot across the edges, the centre peak another
    # every contact pixel is labelled, 1..patches, and the corner spot's four pieces carry one label
    assert np.array_equal(s.labels > 0, s.pressure > 0)
    assert sorted(np.unique(s.labels[s.labels > 0])) == [1, 2]
    corners = {s.labels[0, 0], s.labels[0, -1], s.labels[-1, 0], s.labels[-1, -1]}
    assert len(corners) == 1 and corners != {0} and s.labels[n // 2, n // 2] not in corners


def test_non_convergence_raises_with_the_residual(rough_map):
    h = rough_map(32, 3)
    with pytest.raises(MapContactError, match="residual"):
        solve_map_contact(ELASTIC, h, 1 / 32, pressure=0.01, tol=1e-12, max_iter=3)
    with pytest.raises(MapContactError, match="residual"):
        solve_map_contact(VISCO, h, 1 / 32, pressure=0.01, velocity=0.3, tol=1e-12, max_iter=1)


@pytest.mark.parametrize("kwargs,word", [
    ({"load": 1.0, "pressure": 1.0}, "exactly one"),
    ({"load": -1.0}, "load"),
    ({"pressure": 0.0}, "pressure"),
    ({"load": 1.0, "velocity": -1.0}, "velocity"),
    ({"load": 1.0, "tol": 0.5}, "tol"),
    ({"load": 1.0, "max_iter": 0}, "max_iter"),
])
def test_bad_input_names_the_argument(kwargs, word):
    with pytest.raises(ValueError, match=word):
        solve_map_contact(ELASTIC, np.zeros((4, 4)), 0.1, **kwargs)
    with pytest.raises(ValueError, match="heights"):
        solve_map_contact(ELASTIC, np.full((4, 4), np.nan), 0.1, load=1.0)


def test_the_smallest_map_is_two_by_two():
    h = np.array([[0.0, 0.01], [0.005, 0.002]])
    s = solve_map_contact(ELASTIC, h, 0.1, pressure=0.001, tol=1e-8)
    assert s.residual <= 1e-8 and s.pressure.shape == (2, 2)
    for shape in [(1, 4), (4, 1), (2,), (2, 2, 2)]:
        with pytest.raises(ValueError, match="at least 2 x 2"):
            solve_map_contact(ELASTIC, np.zeros(shape), 0.1, load=1.0)


def test_unsettled_active_set_stops_at_its_default_limit(monkeypatch, rough_map):
    """A non-symmetric solve whose contact set never settles (each step's pressure made tensile at one
    contact pixel, so the set always changes) stops after exactly the default 200 active-set steps and
    says so, with the iteration count in the error and its message."""
    import bem.surface.solver as surface_solver

    solve_set, calls = surface_solver._solve_set, []

    def never_settles(op, f, mask, *args):
        p, D, w, its = solve_set(op, f, mask, *args)
        p.ravel()[np.flatnonzero(mask.ravel())[len(calls) % int(mask.sum())]] = -1.0
        calls.append(its)
        return p, D, w, its

    monkeypatch.setattr(surface_solver, "_solve_set", never_settles)
    with pytest.raises(MapContactError, match="did not settle") as err:
        solve_map_contact(VISCO, rough_map(16, 3), 1 / 16, pressure=0.01, velocity=0.3)
    assert err.value.iterations == 200 and len(calls) == 200
    assert "after 200 iterations" in str(err.value)
