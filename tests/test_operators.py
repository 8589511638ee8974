"""Long-range coupling of bem.operators at real Deborah numbers: the far-pair Chebyshev approximation against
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

from bem.contact import solve_contact
from bem.hertz import Hertz
from bem.operators import CHEB_NODES, WAKE_REACH, ContactOperator
from bem.regions import plan_regions
from validation import cases

MAT = cases.one_term(5.0)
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
    assert err <= BOUND * float(np.abs(_far_part(op, exact, p)).max())


@pytest.mark.parametrize("deborah", [1.0, 10.0])
def test_contact_with_long_range_equals_exact_coupling(deborah):
    V = cases.deborah_velocity(MAT, deborah)
    kw = dict(cells=12, tol=1e-11)
    approx = solve_contact(MAT, cases.RADIUS, WAKE_AND_FAR, 3 * cases.LOAD, V, **kw)
    exact = solve_contact(MAT, cases.RADIUS, WAKE_AND_FAR, 3 * cases.LOAD, V, long_range=False, **kw)
    assert approx.far_pairs == 4 and exact.far_pairs == 0
    err = max(float(np.abs(a.p - e.p).max()) for a, e in zip(approx.patches, exact.patches, strict=True))
    assert err <= BOUND * exact.max_pressure, err / exact.max_pressure
    assert abs(approx.approach / exact.approach - 1) <= BOUND
