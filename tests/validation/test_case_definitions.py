"""The validation items' own definitions, without their solves: every robustness case's label states the
parameters it runs with (a reader of the report's table trusts the label), the full list contains the
quick one, and the wear item's helpers on curves with known answers."""

from __future__ import annotations

import math
import re
from types import SimpleNamespace

import numpy as np
import pytest

from validation import cases
from validation.stress_test import case_list
from validation.wearcheck import _dwell, _quarter_rates

NUMBER = r"(\d+(?:\.\d+)?(?:e[+-]?\d+)?)"


def claims(label: str) -> dict[str, float]:
    """The parameters a case's label states, by the label's own words."""
    out: dict[str, float] = {}
    for key, pattern in (("c", rf"\bc = {NUMBER}"), ("nu", rf"\bnu = {NUMBER}"),
                         ("deborah", rf"\bDe = {NUMBER}"), ("cells", rf"\b{NUMBER} cells across"),
                         ("spacing_a", rf"spacing {NUMBER} a\b"), ("n", rf"\b{NUMBER} spheres"),
                         ("count", rf"\b{NUMBER} asperities"), ("m", rf"\bm = {NUMBER}"),
                         ("height_std", rf"height_std {NUMBER}"), ("fem_cells", rf"\b{NUMBER} per radius")):
        found = re.search(pattern, label)
        if found:
            out[key] = float(found.group(1))
    if re.search(r"\belastic\b", label) and "viscoelastic" not in label:
        out["c"] = 1.0
    return out


@pytest.mark.parametrize("quick", [True, False])
def test_every_case_label_states_the_parameters_it_runs_with(quick):
    listed = case_list(quick)
    assert len({name for name, _, _ in listed}) == len(listed), "labels are unique"
    for name, params, fn in listed:
        assert isinstance(name, str) and len(name) > 5 and callable(fn)
        for key, value in params.items():
            if key in ("centres_a", "radii", "heights_d"):
                assert np.all(np.isfinite(np.asarray(value, dtype=float))), (name, key)
            else:
                assert isinstance(value, (int, float)) and math.isfinite(value), (name, key, value)
        said = claims(name)
        for key, value in said.items():
            if key == "spacing_a" and "centres_a" in params:  # a system: each centre's nearest other one
                centres = params["centres_a"]
                nearest = [min(math.dist(p, q) for q in centres if q is not p) for p in centres]
                assert max(nearest) == pytest.approx(min(nearest), rel=1e-12), name
                got = nearest[0]
            elif key == "fem_cells":
                continue  # a FEM case's mesh is an argument of its callable, not a parameter
            else:
                # the defaults of contact_case (nu, one sphere) and of the systems (De = 1: velocity
                # a / lambda_1)
                system = "centres_a" in params or "count" in params
                got = params.get(key, {"nu": cases.NU, "n": 1, "deborah": 1.0 if system else None}.get(key))
            assert got == pytest.approx(value, rel=1e-12), (name, key)
        if "load (" in name:
            factor = float(re.search(rf"load \({NUMBER} x\)", name).group(1))
            assert params["load"] == pytest.approx(factor * cases.LOAD, rel=1e-12), name
        if "radii (" in name:
            stated = [float(x) for x in re.search(r"radii \(([^)]*)\)", name).group(1).split(",")]
            assert params["radii"] == pytest.approx(stated), name
        if " D low" in name:
            depth = float(re.search(rf"{NUMBER} D low", name).group(1))
            assert min(params["heights_d"]) == pytest.approx(-depth), name


def test_the_full_case_list_extends_the_quick_one():
    quick = [(n, p) for n, p, _ in case_list(True)]
    full = [(n, p) for n, p, _ in case_list(False)]
    assert all(case in full for case in quick) and len(full) > len(quick)


def test_dwell_and_quarter_rates_on_a_linear_wear_curve():
    """On a wear curve h = k s (S' units) the path spent within b of a level L inside the range is 2 b / k
    (to the sampling of 40001 points over the path), and each quarter's mean rate is k."""
    path, k = 8.0, 0.5
    curve = SimpleNamespace(path=np.array([0.0, path]), wear=np.array([0.0, k * path]),
                            rate_between=lambda a, b: (k * b - k * a) / (b - a))
    assert _dwell(curve, path, 2.0, 0.25) == pytest.approx(2 * 0.25 / k, abs=2 * path / 40000)
    assert _dwell(curve, path, 0.1, 0.25) == pytest.approx((0.1 + 0.25) / k, abs=2 * path / 40000)
    assert _dwell(curve, path, -1.0, 0.25) == 0.0
    assert _quarter_rates(curve, path) == pytest.approx([k] * 4, rel=1e-12)


def test_summit_figures_convert_paths_to_sliding_distance_with_the_mean_summit_radius():
    """validation.summits._figures: x = S' r / (g dt), r the mean summit radius (1 length unit for a map,
    which has no summits); the wear per distance is the rate per S' divided by the same factor."""
    from validation.summits import _figures

    def summary(radii, contact):
        derived = {"summits": {"radii": radii}} if radii else {}
        return {"contact": contact, "stress": {"max_reduced_stress_over_E_long": 0.2, "depth_of_max": 0.5},
                "wear": {"incubation_path": 3.0, "steady_rate": 0.6},
                "scene": {"wear": {"g": 2.0, "cycle_time": 0.25}}, "derived": derived}

    spheres = {"asperities": [{"contact_area": 1.5}, {"contact_area": 2.5}], "friction_coefficient": 0.1}
    got = _figures(summary([2.0, 4.0], spheres), area=16.0)
    per = 3.0 / (2.0 * 0.25)  # mean radius 3
    assert got == pytest.approx({"area_fraction": 0.25, "friction_coefficient": 0.1, "max_sigma": 0.2,
                                 "depth_of_max": 0.5, "incubation_distance": 3.0 * per,
                                 "wear_per_distance": 0.6 / per}, rel=1e-15)
    full_map = {"area_fraction": 0.3, "friction_coefficient": 0.2}
    got = _figures(summary(None, full_map), area=16.0)
    assert (got["area_fraction"], got["incubation_distance"]) == (0.3, pytest.approx(3.0 / 0.5, rel=1e-15))
    no_failure = summary(None, full_map)
    no_failure["wear"] = {"incubation_path": None, "steady_rate": None}
    got = _figures(no_failure, 16.0)
    assert math.isnan(got["incubation_distance"]) and math.isnan(got["wear_per_distance"])


def _item(monkeypatch, run, figs):
    import validation.wearcheck as wearcheck

    monkeypatch.setattr(wearcheck, "save", lambda fig, out, name: figs.append(fig) or name)
    return {c.name: c for fig in run(cases.Mode(True), None) for c in fig.checks}


@pytest.mark.parametrize("rise", [0.0, 0.05])
def test_the_window_slope_check_fails_a_slope_that_does_not_fall(monkeypatch, rise):
    """The wear-kinetics item's tail check, on the real window rates (it passes) and on the same rates with
    their log slopes made to rise by a small step at every window (a model without the 1/z^2 tail's
    approach from above: it must fail)."""
    import validation.wearcheck as wearcheck

    real = wearcheck.window_sensitivity

    def rising(*args, **kwargs):
        rows = real(*args, **kwargs)
        k = 0
        for row in rows:
            if row["log_slope"] is not None and rise:
                row["log_slope"] = 0.5 + rise * k
                k += 1
        return rows

    monkeypatch.setattr(wearcheck, "window_sensitivity", rising)
    checks = _item(monkeypatch, wearcheck.kinetics, [])
    assert checks["m = 0.3: d ln rate / d ln W falls toward 1 - 2m = 0.4 from above"].passed is (rise == 0.0)


def test_the_wear_laws_plot_puts_each_panel_where_its_title_says(monkeypatch):
    """The wear-laws figure: the three laws' curves, the windowed plateaus, the rate by quarter (its points
    the quarter rates of each law's run) and the window sensitivity, one panel each."""
    import validation.wearcheck as wearcheck

    figs: list = []
    _item(monkeypatch, wearcheck.laws, figs)
    fig = figs[0]
    titles = [ax.get_title() for ax in fig.axes]
    assert titles[0].startswith("three laws") and titles[1].startswith("windowed law")
    assert titles[2] == "rate by quarter" and titles[3].startswith("W-sensitivity")
    quarters = fig.axes[2].lines
    assert [ln.get_label() for ln in quarters] == ["paper (W = inf)", "windowed W = 2", "threshold (W = inf)"]
    assert all(len(ln.get_xdata()) == 4 for ln in quarters)
    assert [ln.get_label() for ln in fig.axes[3].lines][:2] == ["no threshold", "threshold 0.5 max"]
