"""Event-driven wear kinetics: exact incubation, steady rate vs the window integral, wear regimes by m."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from test_wear_damage import hertz_axis_profile

from wear.kinetics import WearParameters, WearResult, run_kinetics

DEPTH = np.linspace(0.0, 5.0, 501)


def surface_peak_profile(zeta: np.ndarray) -> np.ndarray:
    """Maximum at the surface, 1/zeta^2 tail."""
    return 0.2 / (1.0 + np.asarray(zeta) ** 2)


def delaminations(result: WearResult) -> list[dict]:
    return [e for e in result.events if e["kind"] == "delamination"]


@pytest.mark.parametrize("nu", [0.3, 0.47])
@pytest.mark.parametrize("q0", [0.0, 0.3])
@pytest.mark.parametrize("resolution", [7, 40])
def test_incubation_first_layer_and_residual_damage_are_exact(nu, q0, resolution):
    g, dt, lp, m = 3.0, 0.01, 1.7, 0.3
    s = hertz_axis_profile(DEPTH, nu=nu, amp=0.12)
    p = WearParameters(g=g, m=m, cycle_time=dt, window=2.0, initial_damage=q0, path=5.0,
                       spacing_ratio=lp, resolution=resolution)
    r = run_kinetics(DEPTH, s, p)
    k = int(np.argmax(s))
    n_star = (1.0 - q0) / (g * dt * s[k] ** m)  # physics.md §6, with Q0
    assert r.incubation_path == pytest.approx(g * n_star * dt * lp, rel=1e-12)
    assert r.incubation_path == pytest.approx(lp * (1.0 - q0) / s[k] ** m, rel=1e-12)
    assert r.first_layer_thickness == pytest.approx(DEPTH[k], abs=1e-12)
    first = r.events[0]
    assert first["kind"] == "delamination" and first["depth"] == pytest.approx(DEPTH[k], abs=1e-12)
    assert r.residual_depth[0] > DEPTH[k] and r.residual_depth.size >= 3
    expected = q0 + n_star * g * dt * np.interp(r.residual_depth, DEPTH, s) ** m
    np.testing.assert_allclose(r.residual_damage, expected, rtol=1e-12)


def test_damage_stays_at_q0_below_the_window():
    s = hertz_axis_profile(DEPTH, amp=0.12)
    r = run_kinetics(DEPTH, s, WearParameters(window=0.8, initial_damage=0.1, path=3.0, resolution=30))
    deep = r.residual_depth > 0.8 + 1e-12
    assert deep.any() and (~deep).any()
    np.testing.assert_array_equal(r.residual_damage[deep], 0.1)
    assert np.all(r.residual_damage[~deep] > 0.5)


@pytest.mark.parametrize("m", [0.3, 1.0, 3.0])
def test_surface_maximum_gives_surface_wear_from_the_start(m):
    s = surface_peak_profile(DEPTH)
    r = run_kinetics(DEPTH, s, WearParameters(m=m, window=1.5, initial_damage=0.2, path=6.0 / 0.2**m))
    assert r.incubation_path == pytest.approx(0.8 / 0.2**m, rel=1e-12)
    assert r.first_layer_thickness == 0.0
    assert [e["kind"] for e in r.events] == ["surface"]
    e = r.events[0]
    assert e["path"] == r.incubation_path and e["depth"] == 0.0 and e["depth_end"] > 10 * r.grid_spacing


@pytest.mark.parametrize("m", [1.0, 2.0])
def test_steady_rate_converges_to_the_window_integral_at_second_order(m):
    s = surface_peak_profile(DEPTH)
    errors = []
    for resolution in (10, 20, 40, 80):
        r = run_kinetics(DEPTH, s, WearParameters(m=m, window=1.5, path=20.0 / 0.2**m, resolution=resolution))
        errors.append(abs(r.steady_rate / r.steady_rate_estimate - 1.0))
    ratios = np.array(errors[1:-1]) / np.array(errors[2:])
    # midpoint rule: error ~ dz^2; the ratios are within 1.38e-2 of 4 (measured, m = 1 and 2)
    np.testing.assert_allclose(ratios, 4.0, rtol=0.06)
    assert errors[-1] < 5e-6


def test_hertz_late_rate_matches_the_window_integral_and_grows_with_the_window():
    """m = 0.3: the delaminations die out (windows >= 3 here) and the rate grows with W like the integral.
    (Windows below about 2 keep delaminating periodically; the late rate is then an average, see report.)"""
    s = hertz_axis_profile(DEPTH)
    rates = []
    for window in (3.0, 6.0):
        r = run_kinetics(DEPTH, s, WearParameters(m=0.3, window=window, path=30.0 / s.max() ** 0.3))
        assert delaminations(r)[-1]["path"] < 10.0 / s.max() ** 0.3
        assert r.steady_rate == pytest.approx(r.steady_rate_estimate, rel=1e-4)
        rates.append(r.steady_rate)
    assert rates[1] > 1.4 * rates[0]


def test_unbounded_window_with_m_03_accelerates():
    s = hertz_axis_profile(DEPTH)
    s_star = 1.0 / s.max() ** 0.3
    r = run_kinetics(DEPTH, s, WearParameters(m=0.3, window=math.inf, path=8.0 * s_star))
    assert math.isinf(r.steady_rate_estimate) and r.to_summary()["steady_rate_estimate"] is None
    assert r.to_summary()["window"] is None
    h = np.interp(s_star * np.array([2.0, 4.0, 6.0, 8.0]), r.path, r.wear)
    increments = np.diff(h)
    assert increments[0] > 0 and np.all(increments[1:] > 1.2 * increments[:-1])
    assert r.steady_rate > 1.5 * (h[1] - h[0]) / (2.0 * s_star)


@pytest.mark.parametrize(("m", "repeated"), [(1.0, False), (2.0, False), (3.0, True), (4.0, True)])
def test_delaminations_repeat_only_for_large_m(m, repeated):
    """physics.md §6: for m <= 2 the first delamination is followed only by surface wear; larger m gives
    repeated delaminations (Hertz-axis profile, nu = 0.3, unbounded window)."""
    s = hertz_axis_profile(DEPTH)
    r = run_kinetics(DEPTH, s, WearParameters(m=m, window=math.inf, path=20.0 / s.max() ** m))
    layers = delaminations(r)
    if repeated:
        assert len(layers) >= 2 and layers[1]["thickness"] >= 3 * r.grid_spacing
    else:
        assert len(layers) == 1 and r.wear[-1] > 10 * r.first_layer_thickness
        assert [e["kind"] for e in r.events] == ["delamination", "surface"]


def test_curve_events_and_summary_are_consistent():
    s = hertz_axis_profile(DEPTH, amp=0.12)
    p = WearParameters(m=1.0, window=1.5, path=150.0)
    r = run_kinetics(DEPTH, s, p)
    assert r.path[0] == 0.0 and r.wear[0] == 0.0 and r.path[-1] == p.path
    assert np.all(np.diff(r.path) >= 0.0) and np.all(np.diff(r.wear) >= 0.0)
    assert len(delaminations(r)) >= 2
    surface = 0.0
    for prev, ev in zip(r.events[:-1], r.events[1:], strict=True):  # contiguous in path and depth
        assert ev["path"] >= prev["path_end"]
        if ev["kind"] == "surface":  # a run starts where the preceding delamination left the surface
            assert prev["kind"] == "delamination"
            assert (ev["path"], ev["depth"]) == (prev["path"], prev["depth"])
        else:  # the layer's top is where the surface was
            assert ev["depth"] - ev["thickness"] == pytest.approx(prev["depth_end"], abs=1e-12)
    for ev in r.events:
        if ev["kind"] == "surface":
            assert ev["thickness"] == pytest.approx(ev["depth_end"] - ev["depth"], abs=1e-12)
        else:
            assert ev["kind"] == "delamination"
            assert (ev["path_end"], ev["depth_end"]) == (ev["path"], ev["depth"])
        assert ev["thickness"] > 0.0
        surface += ev["thickness"]
        # every event is on the wear curve
        assert ev["depth_end"] in r.wear
    assert surface == pytest.approx(r.wear[-1], rel=1e-12)
    summary = r.to_summary()
    assert set(summary) == {"incubation_path", "first_layer_thickness", "steady_rate", "steady_rate_estimate",
                            "events", "window", "threshold", "damaged_depth", "resolution", "note"}
    assert summary["window"] == 1.5 and summary["events"] == r.events
    json.dumps(summary, allow_nan=False)


def test_a_result_built_without_a_note_summarises_it_as_null():
    """``note`` is a sentence only when there is no wear; a result built from its figures alone has none,
    and its summary says so with a JSON null (not an empty sentence)."""
    r = WearResult(path=np.array([0.0, 2.0]), wear=np.array([0.0, 0.3]), events=[], incubation_path=1.0,
                   first_layer_thickness=0.0, steady_rate=0.3, steady_rate_estimate=0.3, window=1.0)
    assert r.note is None
    assert json.loads(json.dumps(r.to_summary(), allow_nan=False))["note"] is None


def test_no_failure_before_the_end_of_the_path():
    s = hertz_axis_profile(DEPTH, amp=0.12)
    r = run_kinetics(DEPTH, s, WearParameters(path=0.5))
    assert r.events == [] and math.isnan(r.incubation_path) and math.isnan(r.steady_rate)
    np.testing.assert_array_equal(r.wear, [0.0, 0.0])
    assert r.to_summary()["incubation_path"] is None


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"g": 0.0}, r"g = 0\.0: must be a finite number > 0"),
        ({"m": -0.3}, r"m = -0\.3: must be a finite number > 0"),
        ({"cycle_time": math.nan}, r"cycle_time = nan"),
        ({"path": math.inf}, r"path = inf: must be a finite number > 0"),
        ({"spacing_ratio": 0}, r"spacing_ratio = 0"),
        ({"window": -1.0}, r"window = -1\.0: must be > 0 \(inf for unbounded\)"),
        ({"initial_damage": 1.0}, r"initial_damage = 1\.0: must be in \[0, 1\)"),
        ({"resolution": 1}, r"resolution = 1: must be an integer >= 2"),
        ({"resolution": 10.5}, r"resolution = 10\.5: must be an integer >= 2"),
    ],
)
def test_bad_parameters_are_rejected(kwargs, match):
    with pytest.raises(ValueError, match=match):
        WearParameters(**kwargs)
