"""Wear of a layer that wears thin through the pipeline: the profile family is solved only for a layer
scene that asks for wear, its measured interpolation error is in the summary, the curve ends at the base,
and a thick layer wears like the half-space."""

from __future__ import annotations

import numpy as np
import pytest

import elastowear as ew
import elastowear.thinning_stage as thinning_stage
from wear.kinetics import WearParameters, run_kinetics

SMALL = {"mesh.cells": 12, "stress.points": 60, "wear.resolution": 12}


def test_a_coating_wears_through_with_its_stated_interpolation_error():
    """coating_t2 on a coarse grid: the thicknesses from t down to the smallest, within the solve budget,
    every interval checked at its mid-point within the tolerance, and the curve ends at the base."""
    res = ew.run("coating_t2", want=["contact", "stress_profile", "wear"],
                 set={**SMALL, "wear.thinning_tolerance": 0.05, "wear.thinning_solves": 12})
    w = res.summary["wear"]
    th = w["thinning"]
    t = res.summary["scene"]["material"]["thickness"]
    ts = th["thicknesses"]
    assert ts[0] == pytest.approx(t, rel=1e-12) and ts[-1] == pytest.approx(th["smallest"], rel=1e-12)
    assert all(a > b for a, b in zip(ts, ts[1:], strict=False))
    assert th["solves"] <= 12 and th["solves"] == len(ts) + len(th["checks"])
    assert len(th["checks"]) == len(ts) - 1
    worst = th["interpolation_error"]
    assert worst["integrand"] == pytest.approx(max(c["integrand"] for c in th["checks"]), rel=1e-12)
    assert th["tolerance_met"] == (worst["integrand"] <= 0.05)
    assert "layer_note" not in w
    last = w["events"][-1]
    assert w["worn_through"] and last["kind"] == "worn_through"
    assert last["depth"] == pytest.approx(t, rel=1e-12)
    assert res.wear_curve["wear"][-1] == pytest.approx(t, rel=1e-12)
    assert th["worn_through_path"][0] == pytest.approx(last["path"], rel=1e-12)


@pytest.mark.parametrize("scene, want", [("single_viscoelastic", ["contact", "stress_profile", "wear"]),
                                          ("coating_t2", ["contact", "stress_profile"])])
def test_no_thickness_is_solved_unless_a_layer_wears(monkeypatch, scene, want):
    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("the profile family was solved for a scene that does not need it")

    monkeypatch.setattr(thinning_stage, "profile_family", refuse)
    monkeypatch.setattr(thinning_stage, "layer_solver", refuse)
    s = ew.run(scene, want=want, set=SMALL).summary
    assert s["wear"] is None or "thinning" not in s["wear"]


def test_a_thick_layer_wears_like_the_half_space():
    """t = 40 a_long (h stays below 0.1 t): the thinning run equals the kinetics on the layer's initial
    profile (incubation and final wear to rounding, the late rate within 1 %, measured 0.17 %), and the
    half-space's incubation within 1.25 % (measured 0.25 %: the layer's and the half-space's stress solutions
    differ by 0.8 % at the maximum on this grid, times m = 0.3)."""
    common = {**SMALL, "wear.path": 3.0, "wear.resolution": 16}
    lay = ew.run("single_viscoelastic", want=["contact", "stress_profile", "wear"],
                 set={**common, "material.thickness": 8.0})
    half = ew.run("single_viscoelastic", want=["contact", "stress_profile", "wear"], set=common)
    wl, wh = lay.summary["wear"], half.summary["wear"]
    assert not wl["worn_through"] and lay.wear_curve["wear"][-1] < 0.1 * 8.0
    p = lay.profile
    held = run_kinetics(p["depth"], p["sigma_tilde"],
                        WearParameters(m=0.3, window=2.0, path=3.0, resolution=16))
    assert wl["incubation_path"] == pytest.approx(held.incubation_path, rel=1e-12)
    assert lay.wear_curve["wear"][-1] == pytest.approx(held.wear[-1], rel=1e-12)
    assert wl["steady_rate"] == pytest.approx(held.steady_rate, rel=0.01)
    assert wl["incubation_path"] == pytest.approx(wh["incubation_path"], rel=0.0125)
    assert np.isfinite(wl["thinning"]["interpolation_error"]["integrand"])
