"""Viscoelastic sliding: exact limits, the two friction asymptotes (physics.md §4), the shape of mu(V),
multi-asperity load sharing, dense vs fast, and the long-range approximation's error bound."""

import numpy as np
import pytest

from bem.material.viscoelastic import Material
from bem.reference.hertz import Hertz
from bem.solver.contact import solve_contact

NU = 0.47
LOAD = 0.04
ONE = np.array([[0.0, 0.0]])
# c = 5 with one retardation time; long-term modulus fixed as in the paper's units (G_long = 1).
MAT = Material.from_c(E=5.0 * 2.0 * (1.0 + NU), nu=NU, c=5.0, lambdas=[1.0])
A_LONG = Hertz(LOAD, 1.0, MAT.E_star_long).a


def _v(deborah: float) -> float:
    """Velocity for a Deborah number V lambda / a_long."""
    return deborah * A_LONG / MAT.lam[0]


def _elastic(E: float, cells: float, sol):
    """Elastic solve on the same lattice as the viscoelastic solve ``sol`` with ``cells`` (h is set from the
    radius ``sol.plan.a_ref`` the plan expected at the engaged modulus)."""
    mat = Material(E=E, nu=NU)
    a = Hertz(LOAD, 1.0, mat.E_star).a
    return solve_contact(mat, 1.0, ONE, LOAD, 0.0, cells=cells * a / sol.plan.a_ref)


@pytest.mark.parametrize(("deborah", "modulus"), [(1e-7, "long"), (1e7, "instantaneous")])
def test_slow_and_fast_limits_are_hertz(deborah, modulus):
    E = MAT.E_long if modulus == "long" else MAT.E
    sol = solve_contact(MAT, 1.0, ONE, LOAD, _v(deborah), cells=40)
    ref = _elastic(E, 40, sol)  # same grid: differs only by the O(De) / O(1/De) viscoelastic terms
    hz = Hertz(LOAD, 1.0, E / (1 - NU**2))
    # against the reference grid: measured 1.8e-6 and 8.9e-8; against Hertz 7.1e-5 and 1.4e-4; mu 2.2e-8
    assert sol.approach == pytest.approx(ref.approach, rel=8.5e-6)
    assert sol.max_pressure == pytest.approx(ref.max_pressure, rel=4e-7)
    # ... and Hertz to the discretisation error of >= 23 cells across the contact (test_contact_hertz).
    assert sol.approach == pytest.approx(hz.approach, rel=3.5e-4)
    assert sol.max_pressure == pytest.approx(hz.p0, rel=7e-4)
    assert abs(sol.friction_coefficient) < 1e-7


def _mu(velocity: float, cells: int) -> float:
    return solve_contact(MAT, 1.0, ONE, LOAD, velocity, cells=cells).friction_coefficient


def test_low_speed_friction_asymptote_converges():
    V = _v(1e-3)
    asym = V / (MAT.c_eff * 1.0) * float(np.sum(MAT.k * MAT.lam**2))
    errs = [abs(_mu(V, c) / asym - 1) for c in (12, 24, 48)]
    # The edge-dominated low-speed friction converges about O(h) (physics.md §4).
    order = -np.polyfit(np.log([12, 24, 48]), np.log(errs), 1)[0]
    assert order > 0.7, errs
    assert errs[-1] < 0.06, errs


def test_high_speed_friction_asymptote_converges():
    V = _v(2e3)
    a0 = Hertz(LOAD, 1.0, MAT.E_star).a
    asym = 0.8 * a0**2 * float(np.sum(MAT.k)) / (1.0 * V)
    errs = [abs(_mu(V, c) / asym - 1) for c in (12, 24, 48)]
    assert errs[0] > errs[1] > errs[2], errs
    assert errs[-1] < 0.011, errs  # measured 2.2e-3


def test_friction_has_one_maximum_and_pressure_leans_forward():
    deb = np.logspace(-3, 3, 13)
    sols = [solve_contact(MAT, 1.0, ONE, LOAD, _v(d), cells=16) for d in deb]
    mu = np.array([s.friction_coefficient for s in sols])
    assert np.all(mu > 0)
    rises = np.diff(mu) > 0
    assert rises[0] and not rises[-1]
    assert np.count_nonzero(np.diff(rises.astype(int)) != 0) == 1  # exactly one change of direction
    assert mu[0] < 0.05 * mu.max() and mu[-1] < 0.05 * mu.max()
    k = int(np.argmax(mu))
    assert 0.1 < deb[k] < 10.0  # near De ~ 1 for one term
    s = sols[k]
    patch, asp = s.patches[0], s.asperities[0]
    i, _ = np.unravel_index(np.argmax(patch.p), patch.p.shape)
    assert patch.x[i] > 0.0  # the pressure peak moves to the leading edge (+x)
    assert asp.x_max > -asp.x_min  # the contact shifts forward
    # and the approach falls from the long-term to the instantaneous Hertz value
    D = np.array([s.approach for s in sols])
    assert np.all(np.diff(D) < 1e-12)
    assert D[0] == pytest.approx(Hertz(LOAD, 1.0, MAT.E_star_long).approach, rel=1.3e-3)  # 2.8e-4
    # At De = 1e3 the approach is above the instantaneous value by O(kappa ln(De)/De) (physics.md §3).
    bound = float(MAT.kappa.sum()) * np.log(deb[-1]) / deb[-1]
    assert 0 < D[-1] / Hertz(LOAD, 1.0, MAT.E_star).approach - 1 < bound


ROW = np.array([[-0.6, 0.0], [0.0, 0.0], [0.6, 0.0]])


def test_dense_and_fast_agree_viscoelastic_row():
    kw = dict(cells=10, tol=1e-10)
    V = _v(1.0)
    d = solve_contact(MAT, 1.0, ROW, 3 * LOAD, V, method="dense", **kw)
    f = solve_contact(MAT, 1.0, ROW, 3 * LOAD, V, method="fast", **kw)
    # solver-tolerance bounds (docs/testing.md): measured 6.1e-12 and 3.6e-10 of the maximum
    assert f.approach == pytest.approx(d.approach, rel=1e-8)
    for pd, pf in zip(d.patches, f.patches, strict=True):
        assert np.abs(pd.p - pf.p).max() < 1e-7 * pd.p.max()


def test_elastic_row_is_symmetric_with_outer_asperities_loaded_more():
    sol = solve_contact(Material(E=2.94, nu=NU), 1.0, ROW, 3 * LOAD, 0.0, cells=16)
    loads = [a.load for a in sol.asperities]
    # solver-tolerance bounds (docs/testing.md): measured 3.3e-16 (mirror) and 7.7e-10 (sum)
    assert loads[0] == pytest.approx(loads[2], rel=1e-8)
    assert loads[0] > loads[1]
    assert sum(loads) == pytest.approx(3 * LOAD, rel=1e-8)


def test_leading_asperity_carries_most_in_viscoelastic_sliding():
    sol = solve_contact(MAT, 1.0, ROW, 3 * LOAD, _v(1.0), cells=16)
    loads = [a.load for a in sol.asperities]
    assert loads[2] == max(loads)  # the leading asperity has the largest x
    assert loads[0] < loads[2]


def test_long_range_error_within_bound():
    """Far pairs (centre distance >= 2 x the sum of region half-diagonals) use Chebyshev coupling; its
    error on the loads and pressures is bounded by ~4^-CHEB_NODES relative to the far contribution, far
    below the discretisation error: we require 1e-6 relative on the pressures."""
    far = np.array([[-2.0, 0.0], [0.0, 0.0], [2.0, 0.5]])
    for V in (0.0, _v(1e-3)):
        approx = solve_contact(MAT, 1.0, far, 3 * LOAD, V, cells=12, tol=1e-11)
        exact = solve_contact(MAT, 1.0, far, 3 * LOAD, V, cells=12, tol=1e-11, long_range=False)
        assert len(approx.plan.regions) == 3
        assert approx.far_pairs == 6 and exact.far_pairs == 0
        for pa, pe in zip(approx.patches, exact.patches, strict=True):
            # solver-tolerance bounds (docs/testing.md): measured 1.1e-12 of the maximum and 2.5e-15
            assert np.abs(pa.p - pe.p).max() < 1e-6 * pe.p.max()
        assert approx.approach == pytest.approx(exact.approach, rel=1e-7)


@pytest.mark.parametrize("nu", [0.4999, 0.0])
def test_extreme_creep_converges_with_complementarity(nu):
    """c = 1000 at De = 1: a strongly non-symmetric operator whose contact is a few cells across at the
    instantaneous size; the damped active set must settle, with complementarity on the whole region."""
    terms = Material.from_c(1.0, nu, 1000.0, [1.0]).terms
    mat = Material.from_long_term(2.0 * (1.0 + nu), nu, terms)
    a = Hertz(LOAD, 1.0, mat.E_star_long).a
    sol = solve_contact(mat, 1.0, ONE, LOAD, a, cells=24)
    assert sol.iterations < 60
    # solver-tolerance bounds (docs/testing.md): measured residual 3.0e-9, load 6.3e-10
    assert sol.residual < 1e-6
    p = sol.patches[0].p
    assert np.all(p >= 0) and np.isfinite(p).all()
    assert p.sum() * sol.h**2 == pytest.approx(LOAD, rel=1e-7)
    assert sol.friction_coefficient > 0


@pytest.mark.parametrize("deborah", [1.0, 3.0])
def test_nested_iteration_predictor_same_answer_fewer_iterations(deborah, monkeypatch):
    """The nested-iteration predictor (bem.solver.contact: a fast solve with >= PREDICTOR_MIN_CELLS candidate
    cells
    first solves a PREDICTOR_COARSENING x coarser problem and starts from its active set and pressure) on a
    problem above its threshold (80 cells across: 11 025 candidate cells), against the same solve with the
    predictor switched off.

    Guards against: the predictor never running in the suite (the largest problem had 2 883 cells), and a
    predictor that mispredicts (prolongation misplaced or dropped) -- it must cut the fine-grid active-set
    iterations, which is what it is for. Both solves end on the same active set, so their pressures differ
    only by the linear solves: <= 2 x 1e3 x tol of p_max (condition number of the active-set system below
    ~1e3 at this size, as for dense vs fast in validation/multi.py). Measured (active-set iterations with /
    without the predictor): De = 1 6 / 9, De = 3 5 / 8; at De = 0.3, 8 / 7 since the first active set is
    each contact at its engaged Hertz approach (bem.plan.regions.Plan.start_approach; 8 / 12 from the approach
    between the engaged and the instantaneous one), so that case is no longer one the predictor is for.
    """
    import bem.solver.contact as bc

    V, tol = _v(deborah), 1e-10
    inner, calls = bc._solve_in_frame, []

    def spy(*args, **kwargs):
        calls.append(kwargs.get("cells"))
        return inner(*args, **kwargs)

    monkeypatch.setattr(bc, "_solve_in_frame", spy)
    with_pred = bc.solve_contact(MAT, 1.0, ONE, LOAD, V, cells=80, tol=tol)
    assert with_pred.plan.cells >= bc.PREDICTOR_MIN_CELLS
    assert calls == [80, 80 / bc.PREDICTOR_COARSENING]  # the predictor ran, once, on the coarse grid
    monkeypatch.setattr(bc, "PREDICTOR_MIN_CELLS", 10**12)
    without = bc.solve_contact(MAT, 1.0, ONE, LOAD, V, cells=80, tol=tol)
    assert calls == [80, 80 / bc.PREDICTOR_COARSENING, 80]
    p1, p0 = with_pred.patches[0].p, without.patches[0].p
    assert p1.shape == p0.shape and np.array_equal(p1 > 0, p0 > 0)
    # solver-tolerance bounds (docs/testing.md): measured 4.5e-9 of the maximum and 2.4e-11
    assert np.abs(p1 - p0).max() <= 2e3 * tol * without.max_pressure
    assert with_pred.approach == pytest.approx(without.approach, rel=2e3 * tol)
    assert with_pred.iterations < without.iterations
