"""Fatigue threshold (physics.md §6, "Fatigue threshold"): rate g (sigma~ - sigma~_th)_+^m, the damaged
zone, its exact integrals, the exact incubation, late-rate convergence, W-independence, a steady state for
m = 0.3, continuity to the paper's law, no wear above the maximum, and the double-resolution check."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from test_wear_damage import hertz_axis_profile
from test_wear_kinetics import DEPTH

from elastowear import catalog as presets
from elastowear.pipeline import run_scene
from wear.damage import damage_per_path, damage_rate, window_rate, window_sensitivity
from wear.kinetics import KineticsTooLarge, WearParameters, resolution_check, run_kinetics
from wear.profile import DepthProfile

SIGMA = hertz_axis_profile(DEPTH, amp=0.12)  # subsurface maximum 0.0744 at 0.48, 1/z^2 tail
S_MAX = float(SIGMA.max())


def test_damage_law_has_no_damage_below_the_threshold():
    s = np.array([0.0, 0.05, 0.1, 0.2])
    np.testing.assert_allclose(damage_rate(s, 2.0, 0.5, threshold=0.1), [0.0, 0.0, 0.0, 2.0 * 0.1**0.5],
                               rtol=1e-12)
    np.testing.assert_allclose(damage_per_path(s, 0.5, 2.0, threshold=0.1), [0.0, 0.0, 0.0, 0.1**0.5 / 2.0],
                               rtol=1e-12)
    np.testing.assert_array_equal(damage_rate(s, 2.0, 0.5), damage_rate(s, 2.0, 0.5, threshold=0.0))
    with pytest.raises(ValueError, match=r"threshold = -0\.1: must be finite and >= 0"):
        damage_rate(s, 1.0, 1.0, threshold=-0.1)
    with pytest.raises(ValueError, match=r"threshold = nan: must be a finite number >= 0"):
        WearParameters(threshold=math.nan)


def test_damaged_depth():
    p = DepthProfile(np.array([0.0, 1.0, 2.0]), np.array([0.1, 0.4, 0.2]))
    assert p.damaged_depth(0.0) == math.inf
    assert p.damaged_depth(0.3) == pytest.approx(1.5, rel=1e-12)  # linear 0.4 -> 0.2 crosses 0.3 at 1.5
    assert p.damaged_depth(0.05) == pytest.approx(2.0 * math.sqrt(0.2 / 0.05), rel=1e-12)  # in the 1/z^2 tail
    assert p.damaged_depth(0.4) == 0.0 and p.damaged_depth(1.0) == 0.0


@pytest.mark.parametrize("m", [0.3, 1.0, 2.7])
@pytest.mark.parametrize("window", [0.7, 2.5, 5.0, math.inf])
@pytest.mark.parametrize("threshold", [0.03, 0.1, 0.15])
def test_thresholded_integral_is_exact_for_the_extension(m, window, threshold):
    """Piecewise-linear part split at the threshold crossings (closed form), the tail above the threshold
    by Gauss-Jacobi panels: both against adaptive quadrature of the extension itself, to 1e-9."""
    depth = np.array([0.2, 0.5, 0.9, 1.4, 2.0])
    sigma = np.array([0.05, 0.2, 0.12, 0.16, 0.12])  # crosses 0.1 and 0.15 several times, tail above 0.03
    p = DepthProfile(depth, sigma)
    end = min(window, p.damaged_depth(threshold))
    breaks = sorted({0.0, end, *[float(z) for z in depth if z < end]})
    ref = sum(quad(lambda z: float(p.power(z, m, threshold)), lo, hi, limit=200, epsabs=1e-15,
                   epsrel=1e-12)[0] for lo, hi in zip(breaks[:-1], breaks[1:], strict=True))
    assert p.integral_of_power(m, window, threshold) == pytest.approx(ref, rel=1e-9, abs=1e-15)


def test_thresholded_integral_tends_to_the_paper_law():
    """Finite window: the change is O(threshold). Unbounded window, m = 1: the tail above the threshold
    ends at zeta_th = z_K sqrt(s_K / th), so the change is the closed form
    c/zeta_th + th (zeta_th - z_K), c = s_K z_K^2 (of order sqrt(th): continuous, not smooth, at 0)."""
    p = DepthProfile(DEPTH, SIGMA)
    th = 1e-10 * S_MAX
    # the change is O(th) = 1e-10 S_max: 4.8e-11 (measured)
    assert p.integral_of_power(0.3, 2.0, th) == pytest.approx(p.integral_of_power(0.3, 2.0), rel=2e-10)
    z_k, s_k = DEPTH[-1], SIGMA[-1]
    zeta_th = z_k * math.sqrt(s_k / th)
    inner = p.integral_of_power(1.0, z_k, th)  # above the tail: sigma~ - th, linear pieces
    assert inner == pytest.approx(p.integral_of_power(1.0, z_k) - th * z_k, rel=1e-13)
    tail = s_k * z_k**2 * (1.0 / z_k - 1.0 / zeta_th) - th * (zeta_th - z_k)
    assert p.integral_of_power(1.0, math.inf, th) == pytest.approx(inner + tail, rel=1e-12)
    assert p.integral_of_power(1.0, math.inf) - (inner + tail) < 3 * s_k * z_k**2 / zeta_th


@pytest.mark.parametrize("m", [0.3, 1.0, 3.0])
@pytest.mark.parametrize("q0", [0.0, 0.2])
@pytest.mark.parametrize("fraction", [0.25, 0.6])
def test_incubation_first_layer_and_residual_damage_are_exact(m, q0, fraction):
    th, lp = fraction * S_MAX, 1.7
    p = WearParameters(m=m, window=math.inf, threshold=th, initial_damage=q0,
                       path=3.0 * lp / (S_MAX - th) ** m, spacing_ratio=lp)
    r = run_kinetics(DEPTH, SIGMA, p)
    k = int(np.argmax(SIGMA))
    s_star = lp * (1.0 - q0) / (S_MAX - th) ** m  # physics.md §6, fatigue threshold
    assert r.incubation_path == pytest.approx(s_star, rel=1e-12)
    assert r.first_layer_thickness == pytest.approx(DEPTH[k], abs=1e-12)
    expected = q0 + s_star * np.maximum(np.interp(r.residual_depth, DEPTH, SIGMA) - th, 0.0) ** m / lp
    np.testing.assert_allclose(r.residual_damage, expected, rtol=1e-12, atol=1e-15)
    assert r.damaged_depth == pytest.approx(DepthProfile(DEPTH, SIGMA).damaged_depth(th), rel=1e-12)
    assert r.note is None and r.to_summary()["threshold"] == th


def linear_profile() -> tuple[np.ndarray, np.ndarray]:
    """sigma~ = 0.2 (1 - zeta/2) to zeta = 2, then 0: with threshold 0.1 the damage driver is exactly
    0.1 (1 - zeta) on [0, 1] (surface maximum, steady surface wear), its half-decay depth is 1/2, so the
    bottom of the damaged zone zeta_th = 1 is a cell boundary at every resolution."""
    return np.array([0.0, 2.0, 5.0]), np.array([0.2, 0.0, 0.0])


@pytest.mark.parametrize(("m", "order"), [(0.3, 1.3), (0.6, 1.6)])
def test_late_rate_converges_to_the_threshold_integral_at_order_one_plus_m(m, order):
    """The steady surface-wear rate is the midpoint rule of int (sigma~ - sigma~_th)_+^m; the integrand ends
    like (zeta_th - zeta)^m, so the error falls like dz^(1 + m) (Navot's endpoint expansion: a constant
    coefficient because zeta_th stays a cell boundary). Checked: each halving divides the error by
    2^(1 + m) to within 5 %, and the finest error is below 4.5e-4."""
    z, s = linear_profile()
    errors = []
    for resolution in (10, 20, 40, 80):
        r = run_kinetics(z, s, WearParameters(m=m, window=math.inf, threshold=0.1, path=40.0 / 0.1**m,
                                              resolution=resolution))
        assert [e["kind"] for e in r.events] == ["surface"]
        errors.append(r.steady_rate / r.steady_rate_estimate - 1.0)
    est = window_rate(z, s, m, 1.0, 1.0, 0.0, math.inf, 1.0, 0.1)
    assert est == pytest.approx(0.1**m / (1.0 + m), rel=1e-12)  # int_0^1 (0.1 (1 - zeta))^m
    ratios = np.abs(np.array(errors[:-1]) / np.array(errors[1:]))
    np.testing.assert_allclose(ratios, 2.0**order, rtol=0.05)
    assert abs(errors[-1]) < 4.5e-4  # 9.7e-5 (measured, the larger of the two m)


def test_results_do_not_depend_on_the_window_once_it_covers_the_damaged_zone():
    th = 0.4 * S_MAX
    zeta_th = DepthProfile(DEPTH, SIGMA).damaged_depth(th)
    runs = [run_kinetics(DEPTH, SIGMA, WearParameters(m=0.3, window=w, threshold=th, path=40.0))
            for w in (1.2 * zeta_th, 3.0 * zeta_th, math.inf)]
    for r in runs[1:]:
        np.testing.assert_array_equal(r.path, runs[0].path)
        np.testing.assert_array_equal(r.wear, runs[0].wear)
        assert r.steady_rate_estimate == pytest.approx(runs[0].steady_rate_estimate, rel=1e-14)
    short = run_kinetics(DEPTH, SIGMA, WearParameters(m=0.3, window=0.5 * zeta_th, threshold=th, path=40.0))
    assert short.steady_rate_estimate < 0.95 * runs[0].steady_rate_estimate
    windows = [0.5 * zeta_th, zeta_th, 2 * zeta_th, math.inf]
    sens = window_sensitivity(DEPTH, SIGMA, 0.3, 1.0, 1.0, 0.0, windows, 1.0, th)
    assert sens[2]["log_slope"] == pytest.approx(0.0, abs=1e-12)
    assert sens[3]["steady_rate_estimate"] == pytest.approx(sens[1]["steady_rate_estimate"], rel=1e-12)


def test_steady_state_exists_for_m_03():
    """Subsurface maximum, m = 0.3, unbounded window: with a threshold the wear rate over the four quarters
    of a long path (about 45 incubation paths) settles (the last two within 1 %), while without one it
    keeps growing (physics.md §6)."""
    th, path = 0.25 * S_MAX, 100.0
    quarters = np.linspace(0.0, path, 5)
    r = run_kinetics(DEPTH, SIGMA, WearParameters(m=0.3, window=math.inf, threshold=th, path=path))
    rates = [r.rate_between(a, b) for a, b in zip(quarters[:-1], quarters[1:], strict=True)]
    changes = np.abs(np.diff(rates)) / rates[-1]
    assert changes[-1] < 0.01 and changes[-1] <= changes[0]
    assert r.steady_rate == pytest.approx(rates[-1], rel=1e-12)
    paper = run_kinetics(DEPTH, SIGMA, WearParameters(m=0.3, window=math.inf, path=path / 4))
    q = np.linspace(0.0, path / 4, 5)
    grow = [paper.rate_between(a, b) for a, b in zip(q[1:-1], q[2:], strict=True)]
    assert grow[1] > 1.2 * grow[0]


@pytest.mark.parametrize("window", [2.0, math.inf])
def test_vanishing_threshold_recovers_the_paper_law(window):
    path = 6.0 / S_MAX**0.3
    base = run_kinetics(DEPTH, SIGMA, WearParameters(m=0.3, window=window, path=path))
    zero = run_kinetics(DEPTH, SIGMA, WearParameters(m=0.3, window=window, path=path, threshold=0.0))
    np.testing.assert_array_equal(zero.wear, base.wear)
    tiny = run_kinetics(DEPTH, SIGMA, WearParameters(m=0.3, window=window, path=path, threshold=1e-9 * S_MAX))
    # the change is O(th) = 1e-9 S_max: 3.0e-10 relative, 8.7e-6 absolute in the wear (measured)
    assert tiny.incubation_path == pytest.approx(base.incubation_path, rel=1.5e-9)
    assert [e["kind"] for e in tiny.events] == [e["kind"] for e in base.events]
    h = np.linspace(0.1, 1.0, 10) * path
    np.testing.assert_allclose(np.interp(h, tiny.path, tiny.wear), np.interp(h, base.path, base.wear),
                               rtol=8e-7, atol=8e-10)


def test_threshold_above_the_maximum_gives_no_wear_and_says_so():
    r = run_kinetics(DEPTH, SIGMA, WearParameters(threshold=1.01 * S_MAX, window=math.inf))
    assert r.events == [] and r.wear.max() == 0.0 and math.isnan(r.incubation_path)
    s = r.to_summary()
    assert s["steady_rate_estimate"] == 0.0 and s["damaged_depth"] == 0.0
    assert "no damage accrues, no wear" in s["note"] and f"{S_MAX:.6g}" in s["note"]
    check = resolution_check(DEPTH, SIGMA, WearParameters(threshold=1.01 * S_MAX, window=math.inf), r)
    assert check["events_agree"] is True and check["delaminations"] == [0, 0]


def test_resolution_check_reports_the_differences():
    p = WearParameters(m=1.0, window=1.5, path=60.0, resolution=20)
    z = DEPTH
    s = 0.2 / (1.0 + z**2)
    check = resolution_check(z, s, p)
    assert (check["resolution"], check["doubled"]) == (20, 40)
    d = check["differences"]
    assert d["incubation_path"] == 0.0 and d["first_layer_thickness"] == 0.0
    coarse, fine = run_kinetics(z, s, p), run_kinetics(z, s, WearParameters(m=1.0, window=1.5, path=60.0,
                                                                             resolution=40))
    assert d["steady_rate"] == pytest.approx(abs(fine.steady_rate - coarse.steady_rate) / fine.steady_rate,
                                                 rel=1e-12)
    # second-order midpoint error at 20 cells per half-decay depth: 2.23e-5 (measured)
    assert 0.0 < d["steady_rate"] < 1.1e-4
    assert check["events_agree"] is True and check["note"] is None


def test_pipeline_covers_the_damaged_zone_and_reports_no_wear(tmp_path):
    """Threshold with the automatic window and depth: the profile reaches below the damaged zone; the
    summary carries threshold, damaged depth, the resolution check; above the maximum it says 'no wear'."""
    want = 'output.want=["stress_profile", "wear"]'
    base = ["mesh.cells=16", "stress.points=60", want, "wear.window=\"auto\""]
    s = run_scene(presets.load("single", base + ["wear.threshold=0.01"]), tmp_path / "th", progress=False)
    w = s["wear"]
    assert s["scene"]["wear"]["window"] == "auto" and w["window"] is None and w["threshold"] == 0.01
    prof = np.genfromtxt(tmp_path / "th" / "stress_profile.csv", delimiter=",", names=True)
    assert prof["sigma_tilde"][-1] <= 0.01 < prof["sigma_tilde"].max()
    assert 0.0 < w["damaged_depth"] <= prof["depth"][-1]
    assert w["resolution_check"]["doubled"] == 80 and w["note"] is None
    top = s["stress"]["max_reduced_stress_over_E_long"]
    s2 = run_scene(presets.load("single", base + [f"wear.threshold={2 * top}"]), tmp_path / "none",
                   progress=False)
    assert s2["wear"]["events"] == [] and "no wear" in s2["wear"]["note"]


def test_resolution_check_flags_a_grid_scale_train_of_delaminations():
    """Threshold 0.5 max, m = 0.3: at 10 cells per half-decay depth the later layers are 2 cells thick and
    their number nearly doubles at 20 (85 -> 152): flagged; at 80 -> 160 the train is resolved (197, 198)."""
    p = WearParameters(m=0.3, window=math.inf, threshold=0.5 * S_MAX, path=40.0, resolution=10)
    r = run_kinetics(DEPTH, SIGMA, p)
    coarse = resolution_check(DEPTH, SIGMA, p, r)
    assert coarse["events_agree"] is True and "train of delaminations is not resolved" in coarse["note"]
    assert coarse["delaminations"][1] > 1.5 * coarse["delaminations"][0]
    # the note quotes the coarse run's later layers (the ones that are too thin), in length and in cells
    later = np.mean([e["thickness"] for e in r.events[1:] if e["kind"] == "delamination"])
    assert f"(mean later layer {later:.3g} = {later / r.grid_spacing:.1f} cells)" in coarse["note"]
    fine = resolution_check(DEPTH, SIGMA, WearParameters(m=0.3, window=math.inf, threshold=0.5 * S_MAX,
                                                         path=40.0, resolution=80))
    assert fine["note"] is None and abs(fine["delaminations"][1] - fine["delaminations"][0]) <= 2
    t1, t2 = fine["later_layer_thickness"]
    assert t2 == pytest.approx(t1, rel=0.02)


def test_resolution_check_says_why_the_doubled_run_was_not_made():
    """A doubled run that cannot be made (here: over the node budget) leaves the figures undefined and
    the note quotes the reason."""
    p = WearParameters(m=1.0, window=1.5, path=20.0, resolution=12)
    coarse = run_kinetics(DEPTH, SIGMA, p)
    reason = "wear kinetics would need about 5e+06 material nodes"

    def runner(params: WearParameters):
        assert params.resolution == 24
        raise KineticsTooLarge(reason, None)

    check = resolution_check(DEPTH, SIGMA, p, coarse, runner=runner)
    assert check == {"resolution": 12, "doubled": 24, "differences": None, "delaminations": None,
                     "later_layer_thickness": None, "events_agree": None,
                     "note": f"doubled-resolution check not run: {reason}"}
