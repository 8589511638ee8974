"""The kinetics' node budget and its late-rate rule, at their edges.

* The budget (``wear.kinetics.MAX_NODES``) is checked before any work with the estimate
  ``need = 1.25 W_path / dz + 4 k_active + 64`` nodes, and the refusal names the largest path that fits,
  ``path_max``, from the same estimate solved for the path: so a path just below ``path_max`` runs and one
  just above is refused. The budget is lowered here so that both runs are small.
* ``rate_between`` is the secant between the first and the last failure in the range, also when the first
  two failures share a path (several nodes failing together).
* Without a finite window-integral rate the plan forecasts no wear, so the budget counts the examined zone
  only; the planning parameters default to the kinetics' (no threshold).
* A run advanced one failure at a time gives the failures of the compiled front loop.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from test_wear_damage import hertz_axis_profile

from wear import kinetics
from wear.kinetics import KineticsTooLarge, WearParameters, run_kinetics

DEPTH = np.linspace(0.0, 5.0, 501)
SIGMA = hertz_axis_profile(DEPTH, nu=0.3, amp=0.12)
BUDGET = 6000


def test_the_refusal_names_the_largest_path_that_fits(monkeypatch):
    monkeypatch.setattr(kinetics, "MAX_NODES", BUDGET)
    params = WearParameters(m=0.6, window=np.inf, path=1e6, threshold=0.0, resolution=20)
    with pytest.raises(KineticsTooLarge) as info:
        run_kinetics(DEPTH, SIGMA, params)
    path_max = info.value.path_max
    assert path_max is not None and 0 < path_max < 1e6
    assert f"{path_max:.3g}" in str(info.value)
    # just below: within the budget, runs to the end; just above: refused
    below = run_kinetics(DEPTH, SIGMA, dataclasses.replace(params, path=path_max * (1 - 1e-7)))
    assert below.path[-1] == pytest.approx(path_max * (1 - 1e-7), rel=1e-12)
    with pytest.raises(KineticsTooLarge):
        run_kinetics(DEPTH, SIGMA, dataclasses.replace(params, path=path_max * (1 + 1e-7)))


def test_late_rate_is_the_secant_from_the_first_to_the_last_failure():
    r = run_kinetics(DEPTH, SIGMA, WearParameters(window=2.0, path=6.0))
    s = np.array([1.0, 1.0, 2.0, 3.0])
    h = np.array([0.1, 0.3, 0.5, 0.9])
    rr = dataclasses.replace(r, failure_path=s, failure_depth=h)
    assert rr.rate_between(0.5, 3.5) == pytest.approx((0.9 - 0.1) / (3.0 - 1.0), rel=1e-15)
    assert rr.rate_between(1.5, 3.5) == pytest.approx((0.9 - 0.5) / (3.0 - 2.0), rel=1e-15)
    assert np.isnan(rr.rate_between(0.5, 1.5))  # two failures at one path: no secant


def test_folded_history_equals_the_exact_sum(monkeypatch):
    """Long windows fold completed blocks of front cells into a far-field damage by FFT convolution; the
    result must equal the direct history sum (folding off) to rounding. Small blocks make the fold happen
    within a short run."""
    params = WearParameters(m=0.6, window=np.inf, path=40.0, resolution=20)
    monkeypatch.setattr(kinetics, "HISTORY_BLOCK", 1 << 30)  # k_window <= 2 blocks: no folding
    exact = run_kinetics(DEPTH, SIGMA, params)
    monkeypatch.setattr(kinetics, "HISTORY_BLOCK", 16)
    folded = run_kinetics(DEPTH, SIGMA, params)
    assert len(exact.failure_path) > 8 * 16  # many blocks folded
    np.testing.assert_allclose(folded.failure_path, exact.failure_path, rtol=1e-10)
    np.testing.assert_allclose(folded.wear, exact.wear, rtol=1e-10, atol=1e-12)


def test_a_plateau_fails_together_at_its_deepest_node():
    """sigma~ flat over [0, 0.3] (above a threshold that leaves the material below undamaged): every node of
    the plateau has the same damage rate, so at S'* = L' (1 - Q0)/(sigma~ - th)^m they fail together and
    the whole plateau comes off as one layer (the kinetics' rule: the deepest of simultaneous failures);
    the next one after another S'*, the fresh material below having the same history."""
    z = np.linspace(0.0, 2.0, 2001)
    s = np.where(z <= 0.3, 0.1, 0.01)
    th, m = 0.05, 0.3
    r = run_kinetics(z, s, WearParameters(m=m, window=np.inf, threshold=th, path=5.5, resolution=20))
    s_star = 1.0 / (0.1 - th) ** m
    assert r.incubation_path == pytest.approx(s_star, rel=1e-12)
    assert r.first_layer_thickness == pytest.approx(0.3, rel=1e-12)
    dela = [e for e in r.events if e["kind"] == "delamination"]
    assert [e["depth"] for e in dela] == pytest.approx([0.3, 0.6], rel=1e-12)
    assert [e["path"] for e in dela] == pytest.approx([s_star, 2 * s_star], rel=1e-12)


def test_wear_curve_has_two_points_per_delamination_and_one_per_surface_step():
    """The curve through the failures (module docstring): a delamination is a jump, two points at one path
    (the surface before and after it); a surface-wear step is one point (the depth reached)."""
    z = np.linspace(0.0, 2.0, 2001)
    s = np.where(z <= 0.3, 0.1, 0.01)
    r = run_kinetics(z, s, WearParameters(m=0.3, window=np.inf, threshold=0.05, path=5.5, resolution=20))
    jumps = [(r.path[i], r.wear[i - 1], r.wear[i]) for i in range(1, len(r.path))
             if r.path[i] == r.path[i - 1]]
    dela = [e for e in r.events if e["kind"] == "delamination"]
    assert len(jumps) == len(dela) == 2
    for (path, before, after), e in zip(jumps, dela, strict=True):
        assert path == e["path"] and after == pytest.approx(e["depth"], rel=1e-12)
        assert after - before == pytest.approx(e["thickness"], rel=1e-12)
    # surface wear (m = 0.3, a Hertz profile, no threshold): no jumps after the first layer
    r2 = run_kinetics(DEPTH, SIGMA, WearParameters(window=2.0, path=6.0))
    n_dela = sum(e["kind"] == "delamination" for e in r2.events)
    n_jumps = sum(r2.path[i] == r2.path[i - 1] for i in range(1, len(r2.path)))
    assert n_jumps == n_dela and len(r2.failure_path) + n_dela + 2 == len(r2.path)


def test_an_all_zero_profile_is_refused_by_name():
    from wear.profile import DepthProfile

    with pytest.raises(ValueError, match=r"^sigma_tilde: all values are 0: the maximum must be > 0$"):
        DepthProfile(DEPTH, np.zeros_like(DEPTH))


# the panel loop must end: a loop that does not is a failure of this test, not a hung suite (the integral
# takes milliseconds; the limit leaves room for a loaded machine and the first compilation)
@pytest.mark.timeout(120, method="thread")
@pytest.mark.parametrize("window", [3.0, np.inf])
@pytest.mark.parametrize("m", [0.3, 2.0])
def test_thresholded_tail_integral_against_adaptive_quadrature(m, window):
    """The profile's 1/z^2 extension above a threshold, integrated to the power m: against scipy's adaptive
    quadrature of the same integrand (independent of the Gauss-Jacobi panels; both converge to rounding,
    the tolerance is quad's)."""
    from scipy.integrate import quad

    from wear.profile import DepthProfile

    s0, th = 0.2, 0.01
    prof = DepthProfile(np.array([0.0, 1.0]), np.array([s0, s0]))
    zeta_th = np.sqrt(s0 / th)
    end = min(window, zeta_th)
    tail, _ = quad(lambda z: (s0 / z**2 - th) ** m, 1.0, end, epsabs=0.0, epsrel=1e-12, limit=200)
    expected = (s0 - th) ** m + tail
    assert prof.integral_of_power(m, window, th) == pytest.approx(expected, rel=1e-10)


def test_one_failure_at_a_time_repeats_the_compiled_front_loop():
    """The kinetics' front step in Python (a run advanced one failure at a time) and the compiled loop
    that a full run uses after the first failure are the same arithmetic: the same failures, nodes and
    kinds, the paths equal to rounding (the compiled loop adds the damage node by node)."""
    from wear.profile import DepthProfile

    params = WearParameters(m=1.0, window=1.5, path=150.0, resolution=20)
    full = run_kinetics(DEPTH, SIGMA, params)
    step = kinetics._Run(DepthProfile(DEPTH, SIGMA), params)
    while True:
        before = len(step.ev_path)
        step.advance(1)
        if len(step.ev_path) == before:
            break
    assert len(full.failure_path) > 50 and len(step.ev_path) == len(full.failure_path)
    np.testing.assert_allclose(step.ev_path, full.failure_path, rtol=1e-12, atol=0.0)
    np.testing.assert_array_equal(np.asarray(step.ev_node) * step.dz, full.failure_depth)
    n_dela = sum(e["kind"] == "delamination" for e in full.events)
    assert n_dela >= 2 and sum(int(k) == 1 for k in step.ev_kind) == n_dela


def test_a_divergent_rate_estimate_does_not_count_towards_the_node_budget(monkeypatch):
    """W = inf with m = 0.3: the window integral diverges, so no wear can be forecast and the plan counts
    only the examined zone; a short run then fits a budget of exactly that many nodes (a forecast of any
    finite wear would add 1.25 wear / dz nodes, 167 here, and refuse it before any work)."""
    params = WearParameters(m=0.3, window=np.inf, path=1.2 / SIGMA.max() ** 0.3, resolution=200)
    plan = kinetics.planned_nodes(DEPTH, SIGMA, params)
    assert plan.estimate == np.inf and plan.expected == 0.0
    monkeypatch.setattr(kinetics, "MAX_NODES", int(plan.nodes))
    r = run_kinetics(DEPTH, SIGMA, params)  # 0.2 past the incubation: no node beyond the first allocation
    assert r.path[-1] == params.path and len(r.failure_path) > 100


def test_plan_parameters_default_to_the_threshold_free_law():
    """Planning without importing the kinetics: PlanParameters without a threshold plan the same grid as
    the kinetics' own parameters, whose default is the paper's law (no threshold)."""
    from wear.node_plan import PlanParameters

    fields = {"g": 2.0, "m": 0.6, "cycle_time": 0.5, "window": 2.5, "initial_damage": 0.1, "path": 30.0,
              "spacing_ratio": 1.3, "resolution": 14}
    assert kinetics.planned_nodes(DEPTH, SIGMA, PlanParameters(**fields)) == \
        kinetics.planned_nodes(DEPTH, SIGMA, WearParameters(**fields))
    assert kinetics.planned_nodes(DEPTH, SIGMA, PlanParameters(**fields)) == \
        kinetics.planned_nodes(DEPTH, SIGMA, WearParameters(**fields, threshold=0.0))
