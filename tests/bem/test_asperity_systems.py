"""General asperity systems: unequal radii and apex heights, merging contacts, random fields, and
closely spaced scenes that an a-priori overlap rule would refuse (physics.md §4, scene-format.md)."""

from __future__ import annotations

import numpy as np
import pytest

from bem.material.viscoelastic import Material
from bem.operator.contact_operator import ContactOperator
from bem.plan.regions import lattice_origin, plan_regions
from bem.reference.hertz import Hertz
from bem.solver.contact import ContactModelError, solve_contact
from elastowear.scene import load_scene

NU = 0.47
ELASTIC = Material(E=2.0 * (1.0 + NU), nu=NU)  # G = 1
ROW = np.array([[-1.0, 0.0], [0.0, 0.0], [1.0, 0.0]])


def _gaps(sol, material: Material, velocity: float) -> list[np.ndarray]:
    """Gaps g = w + f - D on every candidate cell, recomputed independently of the solver."""
    op = ContactOperator(material, velocity, sol.plan, long_range=False)
    w = op.apply([pt.p for pt in sol.patches])
    return [wi + sol.plan.surface(r)[0] - sol.approach for wi, r in zip(w, sol.plan.regions, strict=True)]


# -- unequal radii and heights ---------------------------------------------------------------------------
def test_far_spheres_of_different_radii_each_follow_their_own_hertz():
    """Two spheres (R = 0.5 and 2) ten apart share one approach: each contact is Hertz for its own radius
    and its own load. The far neighbour adds a nearly uniform displacement (its gradient over the contact
    is ~a/d = 2 % of a 1 % effect), so the remaining error is the discretisation error of ~25-50 cells
    across a contact (test_contact_hertz: p0 converges at order 2, ~1e-3 at 24 cells across the diameter,
    i.e. 0.15 (h/a)^2: 1.0e-3 and 2.6e-4 here for the measured 5.6e-4 and 1.1e-4)."""
    radii = np.array([0.5, 2.0])
    centres = np.array([[-5.0, 0.0], [5.0, 0.0]])
    sol = solve_contact(ELASTIC, radii, centres, 0.08, 0.0, cells=36, tol=1e-10)
    assert sum(a.load for a in sol.asperities) == pytest.approx(0.08, rel=1e-9)
    for a, R in zip(sol.asperities, radii, strict=True):
        hz = Hertz(a.load, R, ELASTIC.E_star)
        assert a.max_pressure == pytest.approx(hz.p0, rel=0.15 * (sol.h / hz.a) ** 2)
        assert 0.5 * (a.x_max - a.x_min) == pytest.approx(hz.a, rel=1e-2)
        wrong = Hertz(a.load, radii.sum() - R, ELASTIC.E_star)  # the other sphere's radius: far off
        assert abs(a.max_pressure / wrong.p0 - 1) > 0.3
    # the larger sphere carries more (P ~ sqrt(R) D^1.5 at a common approach)
    assert sol.asperities[1].load > sol.asperities[0].load


def test_recessed_asperity_whose_gap_stays_open_carries_exactly_nothing():
    """The middle apex lies below the approach (a rigid interference), but the outer contacts deflect the
    surface under it by more: its gap stays open and it carries exactly 0."""
    far = solve_contact(ELASTIC, 1.0, ROW, 0.08, 0.0, cells=16, heights=np.array([0.0, -1.0, 0.0]))
    D0 = far.approach
    assert far.asperities[1].load == 0.0
    op = ContactOperator(ELASTIC, 0.0, far.plan, long_range=False)
    # deflection at the middle apex from the outer contacts: a probe region at the origin
    w_mid = _deflection_at_origin(far, op)
    assert 0.0 < w_mid < D0
    recess = D0 - 0.5 * w_mid  # apex below the approach, above the deflected surface
    sol = solve_contact(ELASTIC, 1.0, ROW, 0.08, 0.0, cells=16, heights=np.array([0.0, -recess, 0.0]))
    assert sol.approach > recess  # rigidly it would penetrate
    assert sol.asperities[1].load == 0.0 and sol.asperities[1].contact_area == 0.0
    assert min(float(g.min()) for g in _gaps(sol, ELASTIC, 0.0)) > -1e-8 * sol.approach
    # ... and a shallower recess makes it touch
    touch = solve_contact(ELASTIC, 1.0, ROW, 0.08, 0.0, cells=16, heights=np.array([0.0, -0.5 * recess, 0.0]))
    assert touch.asperities[1].load > 0.0


def _deflection_at_origin(sol, op: ContactOperator) -> float:
    """Surface displacement at (0, 0) due to the solved pressure (exact lattice sum of the kernel)."""
    from bem.operator.influence import influence_at

    w = 0.0
    for pt in sol.patches:
        X, Y = np.meshgrid(pt.x, pt.y, indexing="ij")
        w += float((influence_at(op.material, 0.0, sol.h, -X.ravel(), -Y.ravel()) * pt.p.ravel()).sum())
    return w


def test_raising_one_apex_moves_load_to_it_monotonically():
    loads = []
    for dz in (-0.01, 0.0, 0.002, 0.005, 0.01):
        sol = solve_contact(ELASTIC, 1.0, ROW, 0.12, 0.0, cells=16, heights=np.array([0.0, dz, 0.0]))
        ld = [a.load for a in sol.asperities]
        assert sum(ld) == pytest.approx(0.12, rel=1e-7)  # 10 x the solver tolerance (1e-8)
        # solver-tolerance bounds (docs/testing.md): measured 6.2e-10 (sum) and 1.3e-15 (mirror)
        assert ld[0] == pytest.approx(ld[2], rel=1e-7)  # mirror symmetry of the row
        loads.append(ld[1])
    assert np.all(np.diff(loads) > 0), loads
    assert loads[-1] > 0.12 / 3 > loads[0]


# -- merging contacts --------------------------------------------------------------------------------------
@pytest.mark.parametrize(("material", "velocity", "axis"), [
    (ELASTIC, 0.0, 0),
    (Material.from_long_term(2.0 * (1.0 + NU), NU, Material.from_c(1.0, NU, 5.0, [0.2]).terms), 1.0, 1),
])
def test_merging_contacts_are_symmetric_and_equal_the_dense_single_region(material, velocity, axis):
    """Two equal spheres 0.3 apart under 0.2 (isolated Hertz radius 0.27 each: the contacts overlap across
    the ridge of the envelope) along x (elastic) or side by side in y (viscoelastic, mirror-symmetric
    about y = 0): one region, equal loads, and the pressure equals the paper's dense method on one large
    region covering both, to the solver tolerance. On this coarse grid (h = 0.0375, three times the
    width of the strip in which the exact contact opens along the ridge; next test) the ridge cells carry
    load, so their half-and-half ownership is exercised: pressure > 0 all the way between the centres."""
    centres = np.zeros((2, 2))
    centres[:, axis] = [-0.15, 0.15]
    sol = solve_contact(material, 1.0, centres, 0.2, velocity, cells=12, tol=1e-10)
    assert len(sol.plan.regions) == 1 and sol.plan.regions[0].members == (0, 1)
    a, b = sol.asperities
    # solver-tolerance bound (docs/testing.md): measured 5.6e-16
    assert a.load == pytest.approx(b.load, rel=1e-8)
    assert a.load + b.load == pytest.approx(0.2, rel=1e-10)
    pt = sol.patches[0]
    between = np.abs(pt.x if axis == 0 else pt.y) <= 0.15 + 1e-9
    centre_line = np.argmin(np.abs(pt.y if axis == 0 else pt.x))
    segment = pt.p[between, centre_line] if axis == 0 else pt.p[centre_line, between]
    assert segment.min() > 0  # the ridge column is loaded on this grid
    ref = solve_contact(material, 1.0, centres, 0.2, velocity, cells=12, tol=1e-10, method="dense",
                        half_width=0.75)
    assert ref.plan.h == sol.plan.h
    big, small = ref.patches[0], sol.patches[0]
    di = int(round((small.x0 - big.x0) / sol.h))
    dj = int(round((small.y0 - big.y0) / sol.h))
    inner = big.p[di : di + small.p.shape[0], dj : dj + small.p.shape[1]]
    # solver-tolerance bound (docs/testing.md): measured 3.5e-9 of the maximum
    assert np.abs(inner - small.p).max() < 1e-7 * small.p.max()
    outside = np.ones(big.p.shape, dtype=bool)
    outside[di : di + small.p.shape[0], dj : dj + small.p.shape[1]] = False
    assert not np.any(big.p[outside])  # nothing outside the fast solver's region: zero, not small
    # solver-tolerance bound (docs/testing.md): measured 3.6e-11
    assert sol.approach == pytest.approx(ref.approach, rel=1e-8)


def test_merged_region_converges_at_the_isolated_orders():
    """Two spheres 0.55 apart under 0.1 (contacts 0.41 wide, 0.17 apart): their candidate regions overlap
    and are merged into one. Approach and maximum pressure, fitted against the 96-cell solution over
    12, 24, 48 cells (against the actual cell sizes, 0.275/8, /16, /31: the plan puts the centres on cell
    centres), converge at order >= 1.7, as the isolated Hertz contact does (2.08 and 2.0 in
    test_contact_hertz; measured here 2.39 and 2.11); loads stay symmetric at every level. (Contacts that
    join across the ridge of the envelope: the next test.)"""
    centres = np.array([[-0.275, 0.0], [0.275, 0.0]])
    rows, sizes = [], []
    for cells in (12, 24, 48, 96):
        sol = solve_contact(ELASTIC, 1.0, centres, 0.1, 0.0, cells=cells)
        assert len(sol.plan.regions) == 1
        # solver-tolerance bound (docs/testing.md): measured 6.5e-9
        assert sol.asperities[0].load == pytest.approx(sol.asperities[1].load, rel=1e-7)
        assert sol.asperities[1].x_min > 0.05  # the contacts stay apart
        rows.append((sol.approach, sol.max_pressure))
        sizes.append(sol.h)
    err = np.abs(np.array(rows[:3]) - np.array(rows[3]))
    orders = [np.polyfit(np.log(sizes[:3]), np.log(err[:, k]), 1)[0] for k in range(2)]
    assert min(orders) >= 1.7, orders


def test_joined_contacts_open_along_the_ridge_and_converge_at_the_predicted_orders():
    """Two spheres 0.4 apart under 0.2 (isolated Hertz radius 0.27: the contacts overlap by a third) on
    grids h = s/k, k = 8..64, sphere centres and the envelope's ridge on cell centres at every level
    (validation/merged.py has the analysis). The ridge is a notch of the indenter: the contact opens
    along it in a strip (0.03-0.04 wide here, 3 cells and more from k = 16), so the crease itself costs no
    accuracy once resolved, but the strip's straight, lattice-parallel edges leave the approach at the
    square-root edge's order 1.5 (fitted 1.51 over k = 16, 32 against the Richardson extrapolation of
    32/64; successive-difference orders 2.67, 1.52), below the isolated contact's averaged 2.08; the
    maximum pressure, inside the lobes, keeps order 2 (fitted 3.1). Each bound is the theoretical order
    minus ORDER_SLACK; the k = 32 value must lie within SAFETY x its Richardson estimate of the k = 64
    one; loads symmetric and summing to the load to 100 x the solver tolerance on every grid. Also: at
    k = 8 the region equals the paper's dense method on one larger region to the solver tolerance."""
    from validation import merged

    levels = merged.study(False, merged.QUICK_LEVELS)
    failed = [(c.name, c.error, c.tolerance) for c in merged.checks_for(levels, "joined") if not c.passed]
    assert not failed, failed
    assert all(0.0 < lv.strip < 0.05 for lv in levels)  # one strip, far narrower than the contact
    _, fast = merged.pair(8)
    centres = fast.plan.system.centres
    cells = 2.0 * fast.plan.a_ref / fast.h * (1 - 1e-9)  # the same lattice
    ref = solve_contact(ELASTIC, 1.0, centres, merged.LOAD, 0.0, cells=cells, tol=merged.TOL, method="dense",
                        half_width=0.4)
    assert ref.h == pytest.approx(fast.h, rel=1e-12)
    big, small = ref.patches[0], fast.patches[0]
    di, dj = int(round((small.x0 - big.x0) / fast.h)), int(round((small.y0 - big.y0) / fast.h))
    inner = big.p[di : di + small.p.shape[0], dj : dj + small.p.shape[1]]
    assert inner.shape == small.p.shape
    # solver-tolerance bound (docs/testing.md): measured 1.0e-3 x the bound
    assert np.abs(inner - small.p).max() < 1e3 * merged.TOL * small.p.max()  # cond(A_SS) < 1e3
    assert big.p.sum() == pytest.approx(inner.sum(), rel=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("viscoelastic", [False, True])
def test_joined_contacts_full_refinement_study(viscoelastic):
    """The report's study (validation/merged.py, k = 8..128), elastic along x and viscoelastic (c = 5,
    De ~ 0.9) side by side across the sliding direction: every check of the report item passes."""
    from validation import merged

    levels = merged.study(viscoelastic)
    failed = [(c.name, c.error, c.tolerance) for c in merged.checks_for(levels, "joined") if not c.passed]
    assert not failed, failed


# -- scenes the overlap rule refused ----------------------------------------------------------------------
def test_three_soft_spheres_at_spacing_one_run():
    scene = load_scene({
        "material": {"E": 1.0, "nu": NU, "c": 5.0, "lambdas": [0.001, 0.005, 0.0002]},
        "asperities": {"count": 3, "spacing": 1.0, "radius": 1.0},
        "sliding": {"load": 0.0408, "velocity": 1.0}, "mesh": {"cells": 16},
    })
    asp = scene.asperities
    sol = solve_contact(scene.material.build(), asp.radii_array(), asp.centres(), 0.0408, 1.0, cells=16)
    loads = [a.load for a in sol.asperities]
    # solver-tolerance bound (docs/testing.md): measured 2.1e-9
    assert sum(loads) == pytest.approx(0.0408, rel=1e-7) and min(loads) > 0
    # the contacts are wide (long-term modulus E/5 at these Deborah numbers) but apart
    assert sol.asperities[0].x_max < sol.asperities[1].x_min


def test_extreme_creep_at_high_speed_is_near_instantaneous_hertz():
    """c = 1000, V = 1e4, De = V lambda / a ~ 1e4 >> c: the long-term Hertz radius (1.17) exceeds r, but
    the material answers with its instantaneous modulus and the contact is within a few per cent of
    the instantaneous Hertz size (the delayed compliance ~ (c - 1)/De = 6 %)."""
    scene = load_scene({
        "material": {"E": 14.7, "nu": NU, "c": 1000.0, "lambdas": [0.16]},
        "asperities": {"count": 1}, "sliding": {"load": 0.04, "velocity": 1e4}, "mesh": {"cells": 24},
    })
    mat = scene.material.build()
    assert Hertz(0.04, 1.0, mat.E_star_long).a > 1.0
    sol = solve_contact(mat, 1.0, np.zeros((1, 2)), 0.04, 1e4, cells=24)
    hi = Hertz(0.04, 1.0, mat.E_star)
    a_eq = np.sqrt(sol.contact_area / np.pi)
    assert 1.0 <= a_eq / hi.a < 1.06
    assert sol.approach / hi.approach < 1.4


def test_contact_reaching_the_sphere_radius_is_refused_early():
    mat = Material.from_c(1.0, NU, 1000.0, [0.001, 0.005, 0.0002])
    with pytest.raises(ContactModelError, match="sphere radius"):
        solve_contact(mat, 1.0, ROW, 0.12, 1e4, cells=24)


# -- random fields -----------------------------------------------------------------------------------------
FIELD = {"asperities": {"random": {"count": 12, "side": 6.0, "min_distance": 1.0, "height_std": 0.05,
                                   "radius_std": 0.1, "seed": 7}},
         "sliding": {"load": 0.1, "velocity": 0.0}, "mesh": {"cells": 10}}


def _solve(scene, order=None):
    asp = scene.asperities
    idx = np.arange(asp.n) if order is None else order
    return solve_contact(scene.material.build(), asp.radii_array()[idx], asp.centres()[idx],
                         scene.sliding.load, scene.sliding.velocity, cells=scene.mesh.cells,
                         heights=asp.heights_array()[idx], tol=1e-10)


def test_random_field_same_seed_same_result_loads_sum_and_permutation_invariance():
    scene = load_scene(FIELD)
    a, b = _solve(scene), _solve(load_scene(FIELD))
    assert [x.load for x in a.asperities] == [x.load for x in b.asperities]
    loads = np.array([x.load for x in a.asperities])
    assert loads.sum() == pytest.approx(0.1, rel=1e-9)
    assert (loads == 0).sum() >= 3 and (loads > 0).sum() >= 3  # low apexes carry nothing
    perm = np.random.default_rng(0).permutation(scene.asperities.n)
    c = _solve(scene, perm)
    assert np.allclose([x.load for x in c.asperities], loads[perm], rtol=0, atol=1e-8 * loads.max())
    # solver-tolerance bound (docs/testing.md): measured 1.4e-16
    assert c.approach == pytest.approx(a.approach, rel=1e-8)


def test_field_through_the_pipeline_track_and_outputs(tmp_path):
    """A small field end to end: the resolved field in summary.json reruns to the same loads; the profile
    and the XZ plane run along the most loaded asperity's y unless stress.track names another; per-asperity
    loads and the load-share histogram are written."""
    import csv
    import json

    from elastowear.pipeline import run_scene

    data = {**FIELD, "mesh": {"cells": 8}, "stress": {"points": 20},
            "output": {"want": ["contact", "stress_profile", "stress_xz", "plots"]}}
    s = run_scene(load_scene(data), tmp_path / "a", progress=False)
    loads = [a["load"] for a in s["contact"]["asperities"]]
    top = s["contact"]["asperities"][int(np.argmax(loads))]
    assert s["stress"]["track"] == top["y"] and s["stress_xz"]["track"] == top["y"]
    assert {"asperity_loads.csv", "load_shares.png"} <= set(s["files"])
    with open(tmp_path / "a" / "asperity_loads.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["load"]) for r in rows] == pytest.approx(loads, rel=1e-12)
    # solver-tolerance bound (docs/testing.md): measured 1.5e-9
    assert sum(float(r["load_share"]) for r in rows) == pytest.approx(1.0, rel=1e-7)
    scene = json.loads((tmp_path / "a" / "summary.json").read_text())["scene"]
    assert "random" not in scene["asperities"] and len(scene["asperities"]["positions"]) == 12
    again = run_scene(load_scene({**scene, "output": {"want": ["contact"]}}), tmp_path / "b", progress=False)
    assert [a["load"] for a in again["contact"]["asperities"]] == pytest.approx(loads, rel=1e-9, abs=1e-14)
    other = run_scene(load_scene({**data, "stress": {"points": 20, "track": 0.1234}}), tmp_path / "c",
                      progress=False)
    assert other["stress"]["track"] == 0.1234
    assert other["stress"]["max_reduced_stress"] != s["stress"]["max_reduced_stress"]


@pytest.mark.parametrize("seed", range(4))
def test_region_overlap_sweep_equals_all_pairs(seed):
    """The x sweep that finds overlapping candidate regions (bem.plan.regions._overlapping_pairs, used to
    merge
    them) returns exactly the pairs an all-pairs comparison finds, on random boxes full of shared edges."""
    from bem.plan.regions import _overlapping_pairs

    rng = np.random.default_rng(seed)
    for _ in range(50):
        m = int(rng.integers(1, 60))
        i0, j0 = rng.integers(-30, 30, m), rng.integers(-30, 30, m)
        b = np.column_stack([i0, i0 + rng.integers(1, 15, m), j0, j0 + rng.integers(1, 15, m)])
        ov = ((b[:, None, 0] < b[None, :, 1]) & (b[None, :, 0] < b[:, None, 1])
              & (b[:, None, 2] < b[None, :, 3]) & (b[None, :, 2] < b[:, None, 3]))
        ref = {tuple(sorted(p)) for p in zip(*np.nonzero(np.triu(ov, 1)), strict=True)}
        got = {tuple(sorted(p)) for p in zip(*_overlapping_pairs(b), strict=True)}
        assert got == ref


# -- the fast solver on merged regions (separate and joined contacts sharing one region) ------------------
def test_separate_contacts_in_one_region_need_few_gmres_iterations():
    """Two separate contacts in one merged region (0.55 apart, 96 cells, 13 000 active cells): the
    preconditioner works per connected component of the active set (bem.solver.precondition.
    ComponentPreconditioner), so each tight solve needs about as many GMRES iterations as an isolated
    contact (8-12, bem.solver.precondition); one box around both (the former preconditioner) needed 1722 in 7
    active-set iterations here, close to the cap of 1200 per solve."""
    sol = solve_contact(ELASTIC, 1.0, np.array([[-0.275, 0.0], [0.275, 0.0]]), 0.1, 0.0, cells=96)
    assert sol.linear_iterations <= 10 * sol.iterations, (sol.linear_iterations, sol.iterations)


def test_far_apart_contacts_in_one_fft_cluster_need_few_gmres_iterations():
    """Ten viscoelastic contacts (c = 5, wake length 1e-3) 8 Hertz radii apart in a row (the operator
    couples them by one FFT over the whole system or by its far field): one preconditioner box around
    all ten (a single FFT cluster) needed 742 GMRES iterations in 6 active-set iterations, and at 30
    contacts GMRES did not converge (residual 2.7e-6 after 1200; benchmarks/bench_contact.py's n-table);
    a box per component (the wakes are far shorter than the gaps) needs about as many as one isolated
    contact."""
    mat = Material.from_c(E=5.0 * 2.0 * (1.0 + NU), nu=NU, c=5.0, lambdas=[1e-3])
    a = Hertz(0.04, 1.0, mat.E_star_long).a
    centres = np.column_stack([8.0 * a * (np.arange(10) - 4.5), np.zeros(10)])
    sol = solve_contact(mat, 1.0, centres, 0.4, 1.0, cells=24)
    assert len(sol.plan.regions) == 10
    assert sol.linear_iterations <= 10 * sol.iterations, (sol.linear_iterations, sol.iterations)


def test_region_too_small_grows_within_the_iteration_same_answer_few_extra_solves():
    """A viscoelastic sphere (c = 5, De ~ 1, 24 cells) started from a region far too small (half-width
    0.05, the contact radius is ~0.3) grows as soon as a solved pressure reaches a side and iterates on,
    instead of converging on each too-small region first: the same solution as a region large enough from
    the start (to the solver tolerance), with at most 4 more active-set iterations and 30 % more GMRES
    iterations (measured 12/48 against 8/37; growing only after convergence took 23/111). The large region
    starts from each contact's engaged Hertz approach (bem.plan.regions.Plan.start_approach), the small one
    from
    the part of it inside the region: the 4 are the growth steps (1.5x per side each, from 0.05 to 0.45)
    that a contact starting in 5 x 5 cells needs before its set can settle (10/42 for the large region when
    it started between the engaged and the instantaneous approach, with at most 3 more then)."""
    mat = Material.from_c(1.0, NU, 5.0, [0.15])
    small = solve_contact(mat, 1.0, np.zeros((1, 2)), 0.04, 1.0, cells=24, half_width=0.05, tol=1e-10)
    big = solve_contact(mat, 1.0, np.zeros((1, 2)), 0.04, 1.0, cells=24, half_width=0.6, tol=1e-10)
    assert big.plan.cells == plan_regions(mat, 1.0, np.zeros((1, 2)), 0.04, cells=24, half_width=0.6,
                                          velocity=1.0).cells  # the large region never grew
    assert small.plan.cells > 10 * plan_regions(mat, 1.0, np.zeros((1, 2)), 0.04, cells=24, half_width=0.05,
                                                 velocity=1.0).cells
    # solver-tolerance bounds (docs/testing.md): measured 5.1e-11 and 1.8e-10
    assert small.approach == pytest.approx(big.approach, rel=1e-8)
    assert small.max_pressure == pytest.approx(big.max_pressure, rel=1e-7)
    assert small.iterations <= big.iterations + 4, (small.iterations, big.iterations)
    assert small.linear_iterations <= 1.3 * big.linear_iterations, (small.linear_iterations,
                                                                     big.linear_iterations)


def test_initial_active_set_is_each_asperitys_hertz_contact_from_its_own_apex():
    """The first active set of a field with unequal apex heights (height_std 0.05, about the approach)
    is each asperity's Hertz contact at its own approach D - d_i: within 10 % of the solved contact area
    (measured 674 of 677 cells). Counting the height from the tallest apex instead (f < D/2) started
    with 432 and took 7 active-set iterations instead of 5."""
    scene = load_scene(FIELD)
    asp = scene.asperities
    active = []
    sol = solve_contact(scene.material.build(), asp.radii_array(), asp.centres(), scene.sliding.load, 0.0,
                        cells=scene.mesh.cells, heights=asp.heights_array(),
                        progress=lambda it, res, n: active.append(n))
    final = sum(int((pt.p > 0).sum()) for pt in sol.patches)
    assert abs(active[0] / final - 1) <= 0.1, (active[0], final)


def test_polonsky_keer_on_unequal_heights_agrees_with_the_active_set_solver():
    """The Polonsky-Keer baseline starts from the same per-asperity Hertz contacts (its start had counted
    heights from the tallest apex) and converges on the unequal-height field to the fast solver's
    solution: approach and loads within 1e-6 (both converge to tol 1e-8 on the same operator; the CG's
    stopping test is on the pressure change, so the solutions agree to about its tolerance)."""
    scene = load_scene(FIELD)
    asp = scene.asperities
    args = (scene.material.build(), asp.radii_array(), asp.centres(), scene.sliding.load, 0.0)
    kw = dict(cells=scene.mesh.cells, heights=asp.heights_array())
    fast = solve_contact(*args, **kw)
    pk = solve_contact(*args, method="pk", **kw)
    # solver-tolerance bounds (docs/testing.md): measured 4.1e-9 and 1.3e-9 of the total load
    assert abs(pk.approach / fast.approach - 1) < 1e-6
    loads = np.array([a.load for a in fast.asperities])
    assert np.abs(np.array([a.load for a in pk.asperities]) - loads).max() < 1e-6 * loads.sum()


def test_three_merging_contacts_at_c1000_converge():
    """Three contacts 1.5 long-term Hertz radii apart along x at c = 1000, De = 1: each lies in the wake of
    the one ahead, the operator is far from normal and GMRES(30) stagnated (residual 5e-3 after 1200
    iterations; the stress test's former expected ContactError). The long-restart phase converges it;
    checked independently: complementarity and force balance on a fresh operator."""
    from validation import stress_test

    name = "three merging (spacing 1.5 a, c = 1000, De = 1)"
    assert stress_test.expected(name).error is None  # the stress test now expects convergence
    out = next(fn for n, _, fn in stress_test.system_cases(quick=False) if n == name)()
    assert out["touching"] == 3.0 and out["regions"] == 1.0
    assert out["force imbalance"] < stress_test.VERIFY and out["penetration/D"] < stress_test.VERIFY


def test_long_restart_converges_the_non_normal_c1000_system_in_fewer_iterations():
    """The three merging contacts at c = 1000 above, one linear solve on their converged active set from
    zero to 1e-8: restarted GMRES(30) needs 389 iterations, continuing with the long restart after four
    short cycles 249 (measured). Bound 300: the long restart must cut them by more than 20 %. (Since the
    active-set iteration grows regions within the iteration and starts from each asperity's own Hertz
    contact, the full solve no longer stalls with GMRES(30) alone, as it did with a 1200-iteration cap.)"""
    from bem.solver.active_set import FastSystem, _gather
    from validation import cases

    mat = cases.one_term(1000.0, cases.NU)
    hz = Hertz(cases.LOAD, cases.RADIUS, mat.E_star_long)
    centres = hz.a * np.array([[-1.5, 0.0], [0.0, 0.0], [1.5, 0.0]])
    V = hz.a / float(mat.lam[0])
    sol = solve_contact(mat, cases.RADIUS, centres, 3 * cases.LOAD, V, cells=16, tol=1e-8)
    op = ContactOperator(mat, V, sol.plan)
    masks = [pt.p > 0 for pt in sol.patches]
    f = [sol.plan.surface(r)[0] for r in sol.plan.regions]
    n = sum(int(m.sum()) for m in masks)
    p, D, its, _ = FastSystem(op, 1e-8).solve(masks, _gather(f, masks), np.zeros(n), sol.approach, 1e-8,
                                             3 * cases.LOAD)
    assert its <= 300, its
    # solver-tolerance bound (docs/testing.md): measured 1.4e-9
    assert D == pytest.approx(sol.approach, rel=1e-6)


def test_gmres_that_does_not_converge_says_why(monkeypatch):
    """A linear solve capped below what it needs ends in ContactError naming both restart lengths, the
    residual, the iterations and the rounding level of the operator (the attainable residual), and that
    the tolerance is above it. (The first solve needs 4 iterations, measured; the cap is 3. A cap of 35 no
    longer binds: with scipy's GMRES it had failed because a second call for the long phase reset the inner
    target that the first had adapted; bem.solver.gmres continues it, and the solve converges in 4.)"""
    import bem.solver.active_set as bc

    monkeypatch.setattr(bc, "GMRES_SHORT_CYCLES", 1)
    monkeypatch.setattr(bc, "GMRES_MAX_ITERATIONS", 3)
    with pytest.raises(bc.ContactError, match=r"restart 30, then \d+; not a rounding limit") as e:
        solve_contact(ELASTIC, 1.0, np.array([[-0.275, 0.0], [0.275, 0.0]]), 0.1, 0.0, cells=96, tol=1e-10)
    assert e.value.iterations <= 3 and e.value.residual > 1e-10


def test_tolerance_below_double_precision_is_named():
    """tol = 1e-16 is below the rounding level of the residual (2 eps |A z| / |b| ~ 4e-16): the error says
    so, with the residual GMRES did reach (about 5e-16)."""
    from bem.solver.contact import ContactError

    with pytest.raises(ContactError, match=r"tolerance 1\.0e-16 is below the rounding level [1-9]\.\de-16"):
        solve_contact(ELASTIC, 1.0, np.array([[-0.275, 0.0], [0.275, 0.0]]), 0.1, 0.0, cells=24, tol=1e-16)


@pytest.mark.parametrize("velocity", [0.0, 1.0])
def test_products_per_active_set_iteration_and_the_same_solution_without_their_reuse(velocity, monkeypatch):
    """Operator products of a fast solve on the 12-asperity field (elastic, and viscoelastic at c = 5): at
    most GMRES iterations + 2 per active-set iteration + 1 (the border scale): each iteration forms its
    start's residual with at most one product (none when the complementarity check's product gives it:
    no cell left the set) and checks complementarity with one product on all candidate cells, which is
    also the solve's true-residual check (bem.solver.gmres ``check``). scipy's GMRES formed both residuals
    itself:
    one product more per iteration (measured on bench_field.py's fields: 44 -> 38 at n = 100). Reusing
    the products changes no iterate beyond rounding: the same solve with every start residual formed by
    its own product gives the same iterations and pressures to 1e-12 of p_max (the solves are the same
    arithmetic but for the rounding of two ways of forming one product)."""
    import bem.solver.active_set as bc

    data = {**FIELD, "sliding": {**FIELD["sliding"], "velocity": velocity}}
    if velocity:
        data["material"] = {"E_long": 2.0 * (1.0 + NU), "nu": NU, "c": 5.0, "lambdas": [0.2]}
    scene = load_scene(data)
    sol = _solve(scene)
    assert sol.products <= sol.linear_iterations + 2 * sol.iterations + 1, (sol.products, sol.iterations,
                                                                             sol.linear_iterations)
    real = bc.FastSystem.solve
    monkeypatch.setattr(bc.FastSystem, "solve", lambda self, *a: real(self, *a[:6]))  # never w0
    ref = _solve(scene)
    assert (sol.iterations, sol.linear_iterations) == (ref.iterations, ref.linear_iterations)
    assert ref.products > sol.products
    for a, b in zip(sol.patches, ref.patches, strict=True):
        assert np.abs(a.p - b.p).max() <= 1e-12 * ref.max_pressure


def _bench_field(n: int, viscoelastic: bool):
    """benchmarks/bench_field.py's random field of n asperities (contacts of radius ~0.15, 16 cells), elastic
    or viscoelastic (c = 5, De = 1), and a function that solves it."""
    from elastowear.scene import load_scene

    e_long, nu, a = 2.94, 0.47, 0.15
    material = {"E_long": e_long, "nu": nu}
    if viscoelastic:
        material.update(c=5.0, lambdas=[a])
    sc = load_scene({
        "material": material,
        "asperities": {"random": {"count": n, "side": 1.4 * np.sqrt(n), "min_distance": 1.0,
                                  "height_std": 0.01, "seed": 1}},
        "sliding": {"load": n * 4.0 / 3.0 * e_long / (1 - nu**2) * a**3, "velocity": 1.0},
        "mesh": {"cells": 16},
    })
    asp = sc.asperities

    def solve():
        return solve_contact(sc.material.build(), asp.radii_array(), asp.centres(), sc.sliding.load,
                             sc.sliding.velocity, cells=16, heights=asp.heights_array())

    return sc, solve


def _same_solution(a, b) -> None:
    # solver-tolerance bounds (docs/testing.md): measured 6.5e-9 and 8.8e-8 of the mean load
    assert a.approach == pytest.approx(b.approach, rel=1e-7)
    loads = np.array([x.load for x in b.asperities])
    assert np.abs(np.array([x.load for x in a.asperities]) - loads).max() < 1e-6 * loads.mean()


def test_expected_contacts_include_the_field_s_collective_settlement(monkeypatch):
    """The plan's estimate (bem.plan.regions.expected_contacts) of benchmarks/bench_field.py's elastic field
    at
    n = 100 couples the expected Hertz contacts through point loads: every contact also sinks under the
    others' loads, which lifts the approach far above that of independent contacts. Against the solve:
    approach within 1e-4 (measured 2.8e-5) and every asperity's load within 1 % of the mean load (measured
    0.09 %); the first active set within 5 % of the solved one (measured 2.5 %); no region grows (each
    is at least REGION_MARGIN_CELLS beyond its expected contact: without, two small contacts reach a side).
    Independent contacts (the mean field off) miss the approach by 32 % and a load by 63 % of the mean."""
    import bem.plan.regions as regions

    sc, _ = _bench_field(100, viscoelastic=False)
    asp = sc.asperities
    args = (sc.material.build(), asp.radii_array(), asp.centres(), sc.sliding.load)
    first: list[int] = []
    sol = solve_contact(*args, sc.sliding.velocity, cells=16, heights=asp.heights_array(),
                        progress=lambda it, res, n: first.append(n) if it == 1 else None)
    loads = np.array([a.load for a in sol.asperities])

    def errors():
        plan = plan_regions(*args, cells=16, velocity=sc.sliding.velocity, heights=asp.heights_array())
        return (abs(plan.expected_approach / sol.approach - 1.0),
                float(np.abs(plan.shares - loads).max() / loads.mean()))

    approach, load = errors()
    assert approach <= 1e-4 and load <= 1e-2, (approach, load)
    local = args[2] - lattice_origin(args[2])  # the solver plans in its lattice frame
    planned = plan_regions(args[0], args[1], local, args[3], cells=16, velocity=sc.sliding.velocity,
                           heights=asp.heights_array())
    assert sol.plan.regions == planned.regions  # none grew
    final = sum(int((pt.p > 0).sum()) for pt in sol.patches)
    assert abs(first[0] / final - 1.0) <= 0.05, (first[0], final)
    monkeypatch.setattr(regions, "MEAN_FIELD_MAX", 1)  # independent contacts
    monkeypatch.setattr(regions, "_expected_contacts", regions._expected_contacts.__wrapped__)  # not kept
    approach, load = errors()
    assert approach > 0.2 and load > 0.3, (approach, load)


def test_the_components_coupling_gives_the_same_solution_on_a_100_asperity_field(monkeypatch):
    """The elastic random field of benchmarks/bench_field.py at n = 100: with the components' coupling in
    the preconditioner (:class:`bem.solver.precondition.Coupling`, right-preconditioned GMRES, the border by
    its Schur complement) the same solution to the solver tolerance as without, in about as many GMRES
    iterations (measured 21 / 30 against 21 / 30, 21 / 32 against 21 / 30 with the lattice moved by half a
    cell: at this size the gain is below the lattice's effect; it is large for n = 1000, 22 / 33 against
    38 / 53, benchmarks/bench_field.py). What the coupling does to the operator is checked directly in
    tests/bem/test_precondition.py."""
    import bem.solver.precondition as precondition

    _, solve = _bench_field(100, viscoelastic=False)
    coupled = solve()
    monkeypatch.setattr(precondition, "COUPLING_MAX_COMPONENTS", 1)  # never formed
    local = solve()
    assert coupled.linear_iterations <= local.linear_iterations + 2, (coupled.linear_iterations,
                                                                      local.linear_iterations)
    _same_solution(coupled, local)


def test_exact_component_blocks_halve_the_products_of_a_viscoelastic_100_asperity_field(monkeypatch):
    """The viscoelastic random field of benchmarks/bench_field.py at n = 100 (c = 5, De = 1): with each
    component's block inverted exactly (:class:`bem.solver.precondition.ExactBlocks`, right-preconditioned
    GMRES) at most half the operator products of the filtered circulant inverses (measured 40 against 90;
    0.385-0.444 of them with the lattice moved by 0, 1/4, 1/2 and 3/4 of a cell), and the same solution to the
    solver tolerance."""
    import bem.solver.precondition as precondition

    _, solve = _bench_field(100, viscoelastic=True)
    exact = solve()
    monkeypatch.setattr(precondition, "EXACT_BLOCK_CELLS", 0)  # no box gets exact blocks
    local = solve()
    assert exact.products <= 0.5 * local.products, (exact.products, local.products)
    _same_solution(exact, local)
