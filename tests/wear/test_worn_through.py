"""``wear.worn_through.end_at_depth``: the wear curve of a layer stops where the worn depth reaches its
thickness, interpolated within a segment of surface wear, at the jump's path for a delamination."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from wear.kinetics import WearParameters, run_kinetics
from wear.worn_through import end_at_depth


@pytest.fixture(scope="module")
def curve():
    """A kinetics result whose curve is replaced by a known one: surface wear 0 -> 0.2 over S' = 0..2,
    a delamination at S' = 2 from 0.2 to 0.5, then surface wear to 0.6 at S' = 3."""
    z = np.linspace(0.0, 2.0, 201)
    r = run_kinetics(z, np.exp(-z), WearParameters(m=1.0, window=0.5, path=3.0))
    events = [{"kind": "incubation", "path": 0.5, "depth": 0.0},
              {"kind": "delamination", "path": 2.0, "depth": 0.2},
              {"kind": "delamination", "path": 2.0, "depth": 0.5}]
    return dataclasses.replace(r, path=np.array([0.0, 1.0, 2.0, 2.0, 3.0]),
                               wear=np.array([0.0, 0.1, 0.2, 0.5, 0.6]), events=events, incubation_path=0.5)


def test_surface_wear_ends_by_linear_interpolation(curve):
    out = end_at_depth(curve, 0.15)
    # h = 0.15 on the segment (1, 0.1) -> (2, 0.2): S' = 1 + 0.05 / 0.1 = 1.5 (to rounding)
    assert out.path == pytest.approx([0.0, 1.0, 1.5], abs=1e-12)
    assert out.wear == pytest.approx([0.0, 0.1, 0.15], abs=1e-12)
    assert [e["kind"] for e in out.events] == ["incubation", "worn_through"]
    assert out.events[-1]["path"] == pytest.approx(1.5, abs=1e-12)
    assert out.events[-1]["depth"] == pytest.approx(0.15, abs=1e-15)
    assert math.isnan(out.steady_rate) and out.incubation_path == pytest.approx(0.5, abs=1e-15)


def test_a_delamination_through_the_base_ends_at_its_path(curve):
    out = end_at_depth(curve, 0.3)
    assert out.path == pytest.approx([0.0, 1.0, 2.0, 2.0], abs=1e-15)
    assert out.wear == pytest.approx([0.0, 0.1, 0.2, 0.3], abs=1e-15)
    # the delamination reaching 0.2 at S' = 2 comes before the base; the one to 0.5 does not
    assert [e["kind"] for e in out.events] == ["incubation", "delamination", "worn_through"]
    assert [e["depth"] for e in out.events] == pytest.approx([0.0, 0.2, 0.3], abs=1e-15)


def test_before_incubation_and_unreached_depths(curve):
    early = dataclasses.replace(curve, incubation_path=2.5)
    out = end_at_depth(early, 0.15)
    assert out.incubation_path == pytest.approx(1.5, abs=1e-12)  # the layer is gone first
    assert end_at_depth(curve, 0.7) is curve
    for bad in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(ValueError, match="depth = .*must be finite and > 0"):
            end_at_depth(curve, bad)
