"""The multi-asperity reduced-stress profile sigma_p(z) = max_x sigma_p(x, 0, z) (bem.stress.derived), the
quantity behind every preset's wear, on the viscoelastic row of three (c = 5, De = 1): against a brute-force
maximum over x of point stresses summed patch by patch; far-apart asperities against one sphere; and its
convergence under refinement.

Guards against: the profile being evaluated over a subset of the patches (e.g. the first only: -2e-2 p_max
on this row, -7.8 % on max sigma~_p of fig2_de), and any error of the FFT line engine or of the refinement
that the old checks (FFT = direct on a plane, sigma_zz = -p) could not see.
"""

import numpy as np
import pytest

from bem.plan.regions import plan_regions
from bem.reference.hertz import Hertz
from bem.solver.contact import solve_contact
from bem.stress import default_depths, reduced_stress_profile, stress_at_points, von_mises
from validation import cases
from validation.checks import ORDER_SLACK, SAFETY, richardson_estimate

NU = cases.NU
MAT = cases.one_term(5.0)
V = cases.deborah_velocity(MAT, 1.0)
A_LONG = Hertz(cases.LOAD, cases.RADIUS, MAT.E_star_long).a
ROW = np.array([[-0.6, 0.0], [0.0, 0.0], [0.6, 0.0]])  # spacing 3 a_long
EPS = np.finfo(float).eps
#: Theoretical order of the peak of the profile: an integral of the pressure against a kernel smooth at the
#: depth of the maximum, dominated by the O(h^1.5) error of the square-root contact edge (as the axis
#: maximum in validation/elastic.py).
PEAK_ORDER = 1.5


def _row(cells: float, centres: np.ndarray = ROW):
    return solve_contact(MAT, cases.RADIUS, centres, len(centres) * cases.LOAD, V, cells=cells)


def _brute_force(sol, z: np.ndarray, step: int):
    """Von Mises stress on a fine x grid (spacing h/step, every step-th sample on a lattice column) of the
    line y = 0 over the whole row plus a_long on each side, at the depths z: the sum over the patches of
    their point stresses by direct summation (patch by patch, no merging), shape (nx, nz)."""
    h = sol.h
    lo = min(pt.x0 for pt in sol.patches) - np.ceil(A_LONG / h) * h
    hi = max(pt.x0 + h * (pt.p.shape[0] - 1) for pt in sol.patches) + np.ceil(A_LONG / h) * h
    x = lo + (h / step) * np.arange(int(round((hi - lo) / (h / step))) + 1)
    X, Z = np.meshgrid(x, z, indexing="ij")
    pts = np.column_stack([X.ravel(), np.zeros(X.size), Z.ravel()])
    s = sum(stress_at_points(pt, NU, pts) for pt in sol.patches)
    return x, von_mises(s).reshape(X.shape)


def test_profile_equals_brute_force_maximum_over_all_patches():
    """Three statements, each exact or with a bound derived from sampling:

    * the reported maximum is the all-patch field at the reported x (direct summation, to rounding);
    * it is at least the maximum over the lattice columns of the brute-force field (the profile maximises
      over those columns, then refines upward): to rounding;
    * it is within the half-cell drop of the brute-force maximum on an h/8 grid: the true maximum x* is
      within h/2 of a lattice column, so for a field unimodal there the column maximum is at least
      min(f(x* - h/2), f(x* + h/2)); and it cannot exceed the true maximum, which exceeds the h/8 grid
      maximum by at most the drop over h/16.
    """
    sol = _row(16)
    h, pmax = sol.h, sol.max_pressure
    z = np.geomspace(h, 3.0 * A_LONG, 16)  # z >= h: below one cell the field ripples on the cell scale
    prof = reduced_stress_profile(sol.patches, NU, z)
    step = 8
    x, vm = _brute_force(sol, z, step)
    rounding = 1e3 * EPS * pmax
    at_x = von_mises(sum(stress_at_points(pt, NU, np.column_stack([prof.x_of_max, 0 * z, z]))
                         for pt in sol.patches))
    assert np.abs(at_x - prof.sigma_max).max() <= rounding
    on_columns = vm[::step].max(axis=0)
    assert np.all(prof.sigma_max >= on_columns - rounding), (on_columns - prof.sigma_max).max() / pmax
    cols = np.arange(len(z))
    k = vm.argmax(axis=0)
    assert np.all((k >= step) & (k < len(x) - step))  # the maximum is inside the sampled window
    fine_max = vm[k, cols]
    half_cell = fine_max - np.minimum(vm[k - step // 2, cols], vm[k + step // 2, cols])
    half_step = fine_max - np.minimum(vm[k - 1, cols], vm[k + 1, cols])
    assert np.all(fine_max - prof.sigma_max <= half_cell + rounding)
    assert np.all(prof.sigma_max - fine_max <= half_step + rounding)
    # the bound is informative below the near-surface layer (the maximum sits at a steep leading-edge
    # ridge above ~0.3 a): there it is far below the effect of leaving out patches (2e-2 p_max here)
    deep = z >= 0.5 * A_LONG
    assert half_cell[deep].max() < 2e-3 * pmax, half_cell / pmax


def test_far_apart_asperities_reproduce_the_single_sphere_profile():
    """Three spheres 20 a_long and 50 a_long apart on the lattice of one sphere (spacing a multiple of h, and
    the cells across the row's expected contact chosen so that the cell size is the same to 1e-12) against
    one sphere with the load per asperity.

    Interaction to first order in a/L: the neighbours' relaxed displacement at distance L,
    P(1 - nu^2)/(pi E_long L) = (4/(3 pi)) (a/L) D_long per neighbour (<= 2 neighbours), shifts the load
    share by at most 3/2 of that over the approach (>= the instantaneous D_long c^(-2/3)), and the peak
    stress scales as P^(1/3): |d sigma|/sigma <= (4/(3 pi)) c^(2/3) a/L. The direct stress of the
    neighbours at the peak depth is O((a/L)^2). The difference must also fall at least like 1/L.
    """
    cells = 16
    one = solve_contact(MAT, cases.RADIUS, cases.ONE, cases.LOAD, V, cells=cells)
    z = default_depths(A_LONG, 3.0 * A_LONG, 60)
    single = reduced_stress_profile(one.patches, NU, z)
    diffs = {}
    for spacing in (20.0, 50.0):
        L = round(spacing * A_LONG / one.h) * one.h * (1.0 - 1e-12)
        centres = np.column_stack([L * (np.arange(3) - 1.0), np.zeros(3)])
        # the row's expected contacts include the neighbours' deflection (bem.plan.regions.expected_contacts),
        # so its cell size is set to the single sphere's through the cells across its mean contact
        a_ref = plan_regions(MAT, cases.RADIUS, centres, 3 * cases.LOAD, cells=cells, velocity=V).a_ref
        sol = _row(2.0 * a_ref / one.h, centres)
        assert abs(sol.h / one.h - 1.0) < 1e-11
        group = reduced_stress_profile(sol.patches, NU, z)
        bound = 4.0 / (3.0 * np.pi) * MAT.c_eff ** (2.0 / 3.0) * A_LONG / L
        diffs[spacing] = abs(group.peak_stress / single.peak_stress - 1.0)
        # an analytic bound (the neighbours' far field at spacing L), not an estimate: measured 1.5e-2 x it
        assert diffs[spacing] <= bound, (spacing, diffs[spacing], bound)
        assert np.abs(group.sigma_max - single.sigma_max).max() <= bound * single.peak_stress
        # the maximum sits on one asperity at the single sphere's offset (to a cell)
        offset = group.peak_x - L * np.rint(group.peak_x / L)
        assert abs(offset - single.peak_x) <= 0.011 * sol.h  # 2.4e-3 h (measured)
        far_pairs = sol.far_pairs
    assert far_pairs > 0  # at 50 a_long the neighbours are coupled through the far field
    # the claim is a decay at least like 1/L (the far field's leading term); measured 8e-3 x the bound
    assert diffs[50.0] <= 1.2 * (20.0 / 50.0) * diffs[20.0]


def _peak(cells: int) -> float:
    sol = _row(cells)
    return reduced_stress_profile(sol.patches, NU, default_depths(A_LONG, 3.0 * A_LONG, 200)).peak_stress


def test_row_peak_converges_under_refinement():
    """10, 20, 40 cells across a contact: the observed order of the peak of the profile reaches the
    theoretical PEAK_ORDER minus ORDER_SLACK (validation.checks)."""
    q = [_peak(c) for c in (10, 20, 40)]
    observed = np.log2(abs(q[1] - q[0]) / abs(q[2] - q[1]))
    assert observed >= PEAK_ORDER - ORDER_SLACK, (q, observed)


@pytest.mark.slow
def test_row_peak_richardson_estimate_holds():
    """24, 48 cells predict the error of the 48-cell peak (SAFETY x Richardson at PEAK_ORDER); the 96-cell
    value must lie within it (about 11 s: marked slow, run by `elastowear validate`)."""
    q = [_peak(c) for c in (24, 48, 96)]
    est = richardson_estimate(q[:2], PEAK_ORDER)
    assert abs(q[2] - q[1]) <= SAFETY * est, (q, est)
