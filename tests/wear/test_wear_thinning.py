"""Wear of a layer that wears thin (wear.thinning): the profile family's interpolation, its measured error,
and the kinetics that follow the remaining thickness down to the worn-through event."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from test_wear_damage import hertz_axis_profile

from wear.kinetics import WearParameters, run_kinetics
from wear.thinning import (
    ProfileFamily,
    constant_family,
    interpolation_error,
    refine_family,
    run_thinning_kinetics,
)

POINTS = 501


def layer_sigma(zeta: np.ndarray, t: float) -> np.ndarray:
    """A closed-form stand-in for a layer's sigma_tilde(zeta; t): the Hertz axis profile (contact radius 1),
    stronger as the layer thins, plus a boundary layer at the base that grows as it thins; smooth in both."""
    zeta = np.asarray(zeta, dtype=float)
    return 0.2 * (1.0 + 0.5 / t) * hertz_axis_profile(zeta) + 0.05 / t * np.exp(-(t - zeta) / (0.25 * t))


def solve(t: float) -> tuple[np.ndarray, np.ndarray]:
    """The stand-in's profile of a layer of thickness t, from the surface to the base."""
    near = min(t, 5.0)  # uniform over the contact's depths (cell 0.01 or finer), geometric below
    z = np.unique(np.concatenate((np.linspace(0.0, near, POINTS), np.geomspace(near, t, 200))))
    return z, layer_sigma(z, t)


def family_of(thicknesses: np.ndarray) -> ProfileFamily:
    t = np.sort(np.asarray(thicknesses, dtype=float))
    return ProfileFamily(t, tuple(solve(x)[0] for x in t), tuple(solve(x)[1] for x in t))


def worst_midpoint_error(n: int, key: str) -> float:
    t = 4.0 * 0.1 ** (np.arange(n + 1) / n)  # geometric from 4 down to 0.4
    fam = family_of(t)
    mids = np.sqrt(t[:-1] * t[1:])
    return max(interpolation_error(fam, float(tm), *solve(float(tm)), m=0.3, window=2.0)[key] for tm in mids)


def test_members_are_reproduced_and_the_interpolation_is_second_order():
    """At a solved thickness the family returns that member (to the depth sampling, ~1e-6); between them
    the error falls like the square of the spacing in ln t: observed orders in [1.8, 2.2] for the sigma
    and the integrand errors (linear interpolation of a smooth family: exactly 2 asymptotically; measured
    1.9-2.0 here)."""
    fam = family_of(4.0 * 0.1 ** (np.arange(5) / 4))
    for t in fam.thickness:
        z, s = solve(float(t))
        np.testing.assert_allclose(fam(z, float(t)), s, rtol=0.0, atol=1e-12)
    for key in ("sigma", "integrand"):
        errs = [worst_midpoint_error(n, key) for n in (4, 8, 16)]
        orders = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
        assert all(1.8 <= p <= 2.2 for p in orders), (key, errs, orders)


def test_refinement_meets_its_tolerance_and_counts_its_solves():
    calls: list[float] = []

    def counted(t: float) -> tuple[np.ndarray, np.ndarray]:
        calls.append(t)
        return solve(t)

    results = {}
    for tol in (0.01, 0.0025):
        calls.clear()
        fam, rep = refine_family(counted, 4.0, 0.4, tol, 200, m=0.3, window=2.0, top=solve(4.0))
        assert rep.tolerance_met and rep.worst()["integrand"] <= tol
        assert rep.solves == len(calls) + 1  # the thickest profile was given, not solved
        assert len(set(calls)) == len(calls)  # no thickness solved twice
        # every interval of the family has its own mid-point check, the members are not among the checks
        assert len(rep.checks) == fam.thickness.size - 1
        assert all(c["lower"] < c["mid"] < c["upper"] for c in rep.checks)
        results[tol] = fam.thickness.size
    assert results[0.0025] > results[0.01]
    # a small budget: fewer, wider start intervals, each still checked, and the shortfall stated
    fam, rep = refine_family(solve, 4.0, 0.4, 1e-4, 5, m=0.3, window=2.0)
    assert rep.solves <= 5 and len(rep.checks) == fam.thickness.size - 1 == 2
    assert not rep.tolerance_met and "budget" in (rep.note or "")
    assert fam.thickness[0] == pytest.approx(0.4, rel=1e-12) and fam.thickness[-1] == pytest.approx(4.0)
    with pytest.raises(ValueError, match="max_solves"):
        refine_family(solve, 4.0, 0.4, 0.01, 2, m=0.3, window=2.0)
    # nothing thinner than the layer can be solved: the initial profile alone, and said so
    fam, rep = refine_family(solve, 0.4, 0.5, 0.01, 10, m=0.3, window=2.0)
    assert fam.thickness.size == 1 and rep.solves == 1 and not rep.checks and rep.note


def test_a_constant_family_is_the_single_profile_kinetics():
    """Every member the same profile, the window always within the upper half of the remaining layer: the
    thinning kinetics are the kinetics of :mod:`wear.kinetics` on that profile, to rounding (1e-12)."""
    z = np.linspace(0.0, 40.0, 4001)
    s = 0.2 * hertz_axis_profile(z)
    params = WearParameters(m=0.3, window=2.0, path=12.0, resolution=12)
    fam = constant_family(z, s, [10.0, 20.0, 40.0])
    thin = run_thinning_kinetics(fam, 40.0, params)
    ref = run_kinetics(z, s, params)
    assert ref.wear[-1] < 40.0 / 2 - 2.0  # the window never reaches the stretched lower half
    assert thin.grid_spacing == pytest.approx(ref.grid_spacing, rel=1e-12)
    np.testing.assert_allclose(thin.path, ref.path, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(thin.wear, ref.wear, rtol=1e-12, atol=1e-12)
    assert [e["kind"] for e in thin.events] == [e["kind"] for e in ref.events]
    assert thin.incubation_path == pytest.approx(ref.incubation_path, rel=1e-12)
    assert thin.steady_rate == pytest.approx(ref.steady_rate, rel=1e-12)


def test_thick_limit_is_the_half_space():
    """The stand-in tends to the half-space profile like 1/t (its amplitude; the base term vanishes like
    exp(-4)/t below the window). The incubation path differs from the half-space's by -0.15/t (m times the
    amplitude's 0.5/t): its ratio from t = 100 to 400 is 1/4 (within [0.2, 0.3]); the final wear is the
    half-space's within one material cell (the event granularity; measured 0 and 1 cell) and the late rate
    within 1 % (measured 0.4 % and 0.04 %)."""
    params = WearParameters(m=0.3, window=2.0, path=10.0, resolution=16)
    z = np.linspace(0.0, 40.0, 4001)
    ref = run_kinetics(z, 0.2 * hertz_axis_profile(z), params)
    inc = []
    for t in (100.0, 400.0):
        fam = family_of(t * np.array([0.25, 0.5, 1.0]))
        r = run_thinning_kinetics(fam, t, params)
        assert not any(e["kind"] == "worn_through" for e in r.events)
        inc.append((r.incubation_path - ref.incubation_path) / ref.incubation_path)
        assert inc[-1] == pytest.approx(-0.15 / t, rel=0.05)  # measured 1.2 % off: the base term's share
        assert abs(r.wear[-1] - ref.wear[-1]) <= 1.01 * r.grid_spacing
        assert r.steady_rate == pytest.approx(ref.steady_rate, rel=0.01)
    assert 0.2 <= inc[1] / inc[0] <= 0.3, inc


def test_worn_through_at_the_base():
    """A layer thinner than the wear the path produces: the curve ends with a ``worn_through`` event at the
    base (h = t), after the last failure; h never exceeds t and never decreases; the run stops there."""
    params = WearParameters(m=0.3, window=2.0, path=50.0, resolution=16)
    t = 1.0
    fam = family_of(t * 0.5 ** np.arange(4)[::-1])
    r = run_thinning_kinetics(fam, t, params)
    last = r.events[-1]
    assert last["kind"] == "worn_through" and last["depth"] == pytest.approx(t, rel=1e-12)
    assert r.wear[-1] == pytest.approx(t, rel=1e-12) and r.path[-1] == pytest.approx(last["path"], rel=1e-12)
    assert np.all(np.diff(r.wear) >= 0.0) and np.all(np.diff(r.path) >= 0.0) and r.wear.max() <= t
    assert last["path"] < params.path and math.isnan(r.steady_rate)
    # the thinning layer wears faster than one whose profile keeps its initial shape (a single member,
    # its depths scaled to the remaining layer): the stand-in's stress rises as it thins
    held = run_thinning_kinetics(constant_family(*solve(t), [t]), t, params)
    assert last["path"] < held.events[-1]["path"]


def test_uniform_stress_delaminates_through_the_base_at_the_incubation_path():
    """sigma_tilde the same at every depth and an unbounded window: every node reaches Q = 1 together at
    S'* = L' (1 - Q0) / sigma^m, and the whole layer comes off (the deepest simultaneous failure)."""
    sigma, q0, lp, m, t = 0.2, 0.25, 1.5, 0.3, 0.7
    fam = ProfileFamily(np.array([0.2, t]), (np.array([0.0, 0.2]), np.array([0.0, t])),
                        (np.full(2, sigma), np.full(2, sigma)))
    params = WearParameters(m=m, window=math.inf, path=100.0, initial_damage=q0, spacing_ratio=lp,
                            resolution=8, threshold=0.0)
    r = run_thinning_kinetics(fam, t, params)
    s_star = lp * (1.0 - q0) / sigma**m
    assert [e["kind"] for e in r.events] == ["worn_through"]  # the jump to the base is the event itself
    assert r.events[0]["depth"] == pytest.approx(t, rel=1e-12)
    assert r.events[0]["path"] == pytest.approx(s_star, rel=1e-12)
    np.testing.assert_allclose(r.wear, [0.0, 0.0, t], rtol=1e-12)
    np.testing.assert_allclose(r.path, [0.0, s_star, s_star], rtol=1e-12)


def test_scaling_all_lengths_leaves_the_dimensionless_curve_unchanged():
    """Depths, thicknesses and the window times 3: the same S' path and h/3 (to rounding, 1e-9)."""
    params = WearParameters(m=0.3, window=2.0, path=50.0, resolution=16)
    base = family_of(0.5 ** np.arange(4)[::-1])
    k = 3.0
    scaled = ProfileFamily(k * base.thickness, tuple(k * d for d in base.depth), base.sigma)
    r1 = run_thinning_kinetics(base, 1.0, params)
    r3 = run_thinning_kinetics(scaled, k, dataclasses.replace(params, window=k * params.window))
    np.testing.assert_allclose(r3.path, r1.path, rtol=1e-9)
    np.testing.assert_allclose(r3.wear / k, r1.wear, rtol=1e-9, atol=1e-12)
    assert [e["kind"] for e in r3.events] == [e["kind"] for e in r1.events]


def test_family_validation():
    with pytest.raises(ValueError, match="strictly increasing"):
        ProfileFamily(np.array([1.0, 1.0]), (np.array([0.0, 1.0]),) * 2, (np.ones(2),) * 2)
    with pytest.raises(ValueError, match="below its base"):
        ProfileFamily(np.array([1.0]), (np.array([0.0, 2.0]),), (np.ones(2),))
