"""Long-range coupling of bem.operator.contact_operator at real Deborah numbers: the far-pair Chebyshev
approximation against
the exact all-near operator (every region in one FFT cluster), in geometries that really have far pairs.

The bound is the module's: for FAR_RATIO = 2 the relative error of the far contribution is below about
4^-CHEB_NODES (~9.5e-7 with 10 nodes); on the contact solution it propagates to at most that fraction of the
peak pressure (the far contribution is smaller than the total displacement).

Guards against: the wake rule being disabled or mis-sized (a target in a source's viscoelastic wake coupled
by Chebyshev interpolation across the log-singular wake line: pressure error 1e-4 at De = 1, 5e-2 at De = 10)
and any far-field error above the stated bound. Before this file the long range was tested only at V = 0
and De = 1e-3, where the wake is negligible.
"""

import numpy as np
import pytest

from bem.material.viscoelastic import Material
from bem.operator.contact_operator import CHEB_NODES, WAKE_REACH, ActiveSetOperator, ContactOperator
from bem.operator.farfield import FAR_TOL, GRID_ORDER, GRID_SPACING, NEAR_RADIUS, CoarseGrid
from bem.operator.influence import influence_at
from bem.plan.regions import plan_regions
from bem.reference.hertz import Hertz
from bem.solver.contact import solve_contact
from validation import cases

MAT = cases.one_term(5.0)
ELASTIC = Material(E=MAT.E, nu=MAT.nu)
A_LONG = Hertz(cases.LOAD, cases.RADIUS, MAT.E_star_long).a
BOUND = 4.0**-CHEB_NODES
#: A source B ahead of A (A lies in B's wake at De >= 1: coupled exactly by the wake rule although the pair
#: is far by distance), and C offset in y (no wake overlap), far from both: 4 ordered far pairs.
WAKE_AND_FAR = np.array([[0.0, 0.0], [10.0, 0.0], [5.0, 10.0]]) * A_LONG


def _operators(centres: np.ndarray, deborah: float):
    V = cases.deborah_velocity(MAT, deborah)
    plan = plan_regions(MAT, cases.RADIUS, centres, len(centres) * cases.LOAD, cells=12)
    return plan, ContactOperator(MAT, V, plan), ContactOperator(MAT, V, plan, long_range=False)


def _far_part(op: ContactOperator, exact: ContactOperator, p: list[np.ndarray]) -> np.ndarray:
    """The exact displacement contributed by the pairs ``op`` treats as far (dense matrix, masked)."""
    regions = op.plan.regions
    label = np.concatenate([np.full(r.size, op.cluster_of[k]) for k, r in enumerate(regions)])
    A = exact.dense()
    return (A * (label[:, None] != label[None, :])) @ np.concatenate([q.ravel() for q in p])


@pytest.mark.parametrize("deborah", [1.0, 10.0])
def test_far_field_within_bound_with_wake_pairs_coupled_exactly(deborah):
    plan, op, exact = _operators(WAKE_AND_FAR, deborah)
    assert len(op.far_pairs) == 4  # C <-> A, C <-> B; the wake pair A, B is one exact cluster
    assert op.cluster_of[0] == op.cluster_of[1] != op.cluster_of[2]
    assert exact.far_pairs == []
    rng = np.random.default_rng(1)
    p = [rng.uniform(0.0, 1.0, (r.nx, r.ny)) for r in plan.regions]
    err = max(float(np.abs(a - b).max()) for a, b in zip(op.apply(p), exact.apply(p), strict=True))
    far = float(np.abs(_far_part(op, exact, p)).max())
    assert far > 0.0
    # the far-field approximation's accuracy target (BOUND), a specification: measured 5.8e-7 x it
    assert err <= BOUND * far, (err / far, BOUND)


def test_far_pair_beyond_the_wake_reach():
    """Two regions on the x axis, 45 a_long apart at De = 1: behind each other but beyond WAKE_REACH wake
    lengths (40 V lambda = 40 a_long), so far; the truncated wake (exp(-45)) is below the bound too."""
    centres = np.array([[0.0, 0.0], [45.0 * A_LONG, 0.0]])
    assert 45.0 > WAKE_REACH * 1.0 + 4.0  # beyond the reach plus the region sizes
    plan, op, exact = _operators(centres, 1.0)
    assert len(op.far_pairs) == 2
    p = [np.ones((r.nx, r.ny)) for r in plan.regions]
    err = max(float(np.abs(a - b).max()) for a, b in zip(op.apply(p), exact.apply(p), strict=True))
    # the far-field approximation's accuracy target (BOUND): measured 2.8e-8 x it
    assert err <= BOUND * float(np.abs(_far_part(op, exact, p)).max())


@pytest.mark.parametrize("deborah", [1.0, 10.0])
def test_contact_with_long_range_equals_exact_coupling(deborah):
    V = cases.deborah_velocity(MAT, deborah)
    kw = dict(cells=12, tol=1e-11)
    approx = solve_contact(MAT, cases.RADIUS, WAKE_AND_FAR, 3 * cases.LOAD, V, **kw)
    exact = solve_contact(MAT, cases.RADIUS, WAKE_AND_FAR, 3 * cases.LOAD, V, long_range=False, **kw)
    assert approx.far_pairs == 4 and exact.far_pairs == 0
    err = max(float(np.abs(a.p - e.p).max()) for a, e in zip(approx.patches, exact.patches, strict=True))
    # the far-field approximation's accuracy target (BOUND): measured 6.3e-8 x it
    assert err <= BOUND * exact.max_pressure, err / exact.max_pressure
    assert abs(approx.approach / exact.approach - 1) <= BOUND


# -- the precorrected-FFT far field (bem.operator.farfield)
# ----------------------------------------------------------
#: A jittered 6 x 5 field, spacing 12 a_long (neighbours' boxes 5..13 a_long apart, some closer than the
#: precorrection radius for some pairs, farther for most): clusters of one to a few regions, and rows along x
#: so that many targets lie in their neighbours' wakes (ell = De a_long: 18 wake lengths at De = 1 reach two
#: neighbours behind, at De = 10 the whole row).
_RNG = np.random.default_rng(7)
FIELD = (np.stack(np.meshgrid(np.arange(6.0), np.arange(5.0), indexing="ij"), -1).reshape(-1, 2) * 12.0
         + _RNG.uniform(-2.0, 2.0, (30, 2))) * A_LONG


def _field_operators(material, deborah: float, wake: str = "auto"):
    V = cases.deborah_velocity(MAT, deborah) if deborah else 0.0
    plan = plan_regions(material, cases.RADIUS, FIELD, len(FIELD) * cases.LOAD, cells=12, velocity=V)
    op = ContactOperator(material, V, plan, far="grid", wake=wake)
    return plan, op, ContactOperator(material, V, plan, long_range=False)


def _box(plan):
    r = plan.regions
    i0, j0 = min(q.i0 for q in r), min(q.j0 for q in r)
    return i0, max(q.i0 + q.nx for q in r), j0, max(q.j0 + q.ny for q in r)


def _grid_errors(plan, op, exact):
    """Largest error of ``op`` against the exact operator, and the largest far displacement (the part the
    grid carries: exact minus the clusters' own exact FFTs), for a random pressure on every cell."""
    rng = np.random.default_rng(3)
    masks = [np.ones((r.nx, r.ny), dtype=bool) for r in plan.regions]
    x = rng.uniform(0.0, 1.0, sum(r.size for r in plan.regions))
    aso = ActiveSetOperator(op, masks)
    y = aso.matvec(x)
    aso.grid = None
    near = aso.matvec(x)
    ex = ActiveSetOperator(exact, masks).matvec(x)
    return float(np.abs(y - ex).max()), float(np.abs(ex - near).max())


@pytest.mark.parametrize(("deborah", "wake"), [(0.0, "auto"), (1.0, "pairs"), (10.0, "pairs"), (1.0, "rows"),
                                             (10.0, "rows")])
def test_grid_far_field_against_the_exact_field(deborah, wake):
    """30 regions, elastic (V = 0) and with wakes at De = 1 and 10, both grids of a delayed kernel (isotropic
    with the wake pairs exact, and row-sampled): the precorrected grid against one exact FFT over the whole
    field; error below FAR_TOL of the far contribution (the grid's kernel error bound on every pair it
    couples). Fails with the grid off (error = the far part), without the precorrection (the near pairs
    counted twice) and with an isotropic grid that leaves the wake pairs to the grid (next test)."""
    plan, op, exact = _field_operators(MAT, deborah, wake)
    assert op.grid is not None and op.far_pairs == []
    assert op.grid.m == ((4, 1) if (deborah and wake == "rows") else (4, 4))
    n = len(plan.regions)
    assert len(op.near_pairs) < n * n / 4  # most pairs coupled by the grid
    if deborah and wake == "pairs":
        assert len(op.near_pairs) > n  # wake pairs exist
    err, far = _grid_errors(plan, op, exact)
    assert far > 1e-3 * float(np.abs(exact.apply([np.ones((r.nx, r.ny)) for r in plan.regions])[0]).max())
    # the far-field approximation's accuracy target (FAR_TOL): measured at most 4.4e-3 x it
    assert err <= FAR_TOL * far, (err / far, FAR_TOL)


@pytest.mark.parametrize("deborah", [0.0, 1.0])
def test_close_regions_are_coupled_exactly_both_ways(deborah):
    """Two regions a fraction of a coarse spacing apart (the grid's stencils overlap: its error there is
    ~1e-2) and a third far away: the two close ones are a near pair, coupled exactly in both directions,
    so the operator equals the exact one to rounding on them (and to FAR_TOL of the far part overall)."""
    V = cases.deborah_velocity(MAT, deborah) if deborah else 0.0
    centres = np.array([[0.0, 0.0], [3.4, 0.5], [40.0, 25.0]]) * A_LONG
    plan = plan_regions(MAT, cases.RADIUS, centres, 3 * cases.LOAD, cells=12, velocity=V)
    op = ContactOperator(MAT, V, plan, far="grid")
    exact = ContactOperator(MAT, V, plan, long_range=False)
    assert {(0, 1), (1, 0)} <= {tuple(p) for p in op.near_pairs.tolist()}
    rng = np.random.default_rng(2)
    p = [rng.uniform(0.0, 1.0, (r.nx, r.ny)) for r in plan.regions]
    p[2][:] = 0.0  # the far one unloaded: the close pair alone
    got, ref = op.apply(p), exact.apply(p)
    scale = max(float(np.abs(r).max()) for r in ref)
    assert max(float(np.abs(a - b).max()) for a, b in zip(got[:2], ref[:2], strict=True)) <= 1e-12 * scale


@pytest.mark.parametrize("deborah", [1.0, 10.0])
def test_isotropic_grid_without_wake_pairs_fails(deborah):
    """Why the isotropic grid of a delayed kernel couples the wake pairs exactly: left to the grid, the log
    singularity on each source's wake line (decaying only like exp(-r/ell)) is interpolated across; on this
    field the error then exceeds FAR_TOL of the far part more than tenfold (bem.operator.farfield docstring:
    2e-1
    at 2 ell, 6e-7 at 18 ell behind, on the line)."""
    plan, op, exact = _field_operators(MAT, deborah, "pairs")
    with_wake = len(op.near_pairs)
    op.near_pairs = op._grid_near_pairs(plan.regions, wake=False)
    assert len(op.near_pairs) < with_wake
    err, far = _grid_errors(plan, op, exact)
    assert err > 10.0 * FAR_TOL * far


def test_auto_wake_choice_follows_the_wake_pair_count(monkeypatch):
    """``wake="auto"``: the isotropic grid while the wake pairs are few per region, the row-sampled grid
    beyond :data:`GRID_WAKE_PAIRS` per region."""
    import bem.operator.contact_operator as operators

    assert _field_operators(MAT, 1.0)[1].grid.m == (4, 4)
    monkeypatch.setattr(operators, "GRID_WAKE_PAIRS", 0)
    assert _field_operators(MAT, 1.0)[1].grid.m == (4, 1)


def _pair_errors(q: int, separation: float, pairs: int = 40) -> float:
    """Largest relative error of the grid-mediated kernel (order q, spacing GRID_SPACING) over random
    lattice pairs at separations ``separation .. 1.3 separation`` coarse spacings."""
    m = GRID_SPACING
    rng = np.random.default_rng(11)
    grid = CoarseGrid(ELASTIC, 0.0, 1.0, (0, 400, 0, 400), spacing=(m, m), order=(q, q))
    worst = 0.0
    for _ in range(pairs):
        s = rng.integers(150, 250, 2)
        ang = rng.uniform(0.0, 2.0 * np.pi)
        d = separation * m * (1.0 + 0.3 * rng.random())
        t = s + np.rint(d * np.array([np.cos(ang), np.sin(ang)])).astype(int)
        cells = np.array([[s[0], s[1], 1, 1], [t[0], t[1], 1, 1]])  # two one-cell boxes, each near itself
        pre = grid.precorrection(cells, np.array([[0, 0], [1, 1]]))
        plan = grid.plan(np.array([s[0], t[0]]), np.array([s[1], t[1]]), np.array([0, 1]), pre)
        got = plan.far(np.array([1.0, 0.0]))[1]
        ref = influence_at(ELASTIC, 0.0, 1.0, float(t[0] - s[0]), float(t[1] - s[1]))
        worst = max(worst, abs(got / ref - 1.0))
    return worst


def test_grid_error_falls_at_the_interpolation_order():
    """The grid-mediated kernel's error falls like (H/d)^(q+1): from 8 H to 12 H by at least
    1.5^(q-1) (one order of slack for the max over random pairs) for q = 6 and 8, and the production
    order meets FAR_TOL at the precorrection radius NEAR_RADIUS H."""
    for q in (6, 8):
        e8, e12 = _pair_errors(q, 8.0), _pair_errors(q, 12.0)
        assert e8 / e12 >= 1.5 ** (q - 1), (q, e8, e12)
    # the far-field approximation's accuracy target (FAR_TOL): measured 0.11 x it (0.014 x in the wake case)
    assert _pair_errors(GRID_ORDER, NEAR_RADIUS) <= FAR_TOL
    assert _pair_errors(8, 12.0) < _pair_errors(6, 12.0)


@pytest.mark.parametrize("deborah", [1.0])
def test_contact_on_the_grid_equals_exact_coupling(deborah):
    """The full contact solve of the 30-asperity field takes the grid automatically (many far pairs) and
    equals the exactly coupled solve to FAR_TOL (pressures relative to the peak, approach)."""
    V = cases.deborah_velocity(MAT, deborah)
    kw = dict(cells=12, tol=1e-10)
    load = len(FIELD) * cases.LOAD
    approx = solve_contact(MAT, cases.RADIUS, FIELD, load, V, **kw)
    exact = solve_contact(MAT, cases.RADIUS, FIELD, load, V, long_range=False, **kw)
    assert approx.far_pairs > 0 and exact.far_pairs == 0
    err = max(float(np.abs(a.p - e.p).max()) for a, e in zip(approx.patches, exact.patches, strict=True))
    # the far-field approximation's accuracy target (FAR_TOL): measured 0.014 x it
    assert err <= FAR_TOL * exact.max_pressure, err / exact.max_pressure
    assert abs(approx.approach / exact.approach - 1) <= FAR_TOL
