"""The paper's trends (physics.md §7) through the whole pipeline (contact -> sigma_p(z) -> wear) on the
built-in presets, coarse mesh (16 cells across a contact): the Deborah-scaled families show them, the
literal parameters give almost no velocity effect. Two stated trends do not hold on the Deborah-scaled
presets and are reported by `elastowear validate` instead of tested here: "lower V, thicker first layer"
(not monotone) and "c 1 -> 5 changes much more than 5 -> 50" (the two changes are comparable)."""

import tempfile
from pathlib import Path

import numpy as np
import pytest

from elastowear import catalog as presets
from elastowear.pipeline import run_scene

OVERRIDES = ["mesh.cells=16", "stress.points=100", 'output.want=["contact", "stress_profile", "wear"]']


def _figures(name: str) -> dict[str, float]:
    with tempfile.TemporaryDirectory() as tmp:
        s = run_scene(presets.load(name, OVERRIDES), Path(tmp) / "out", progress=False)
    return {
        "incubation": s["wear"]["incubation_path"],
        "first_layer": s["wear"]["first_layer_thickness"],
        "rate": s["wear"]["steady_rate"],
        "sigma": s["stress"]["max_reduced_stress_over_E_long"],
        "depth": s["stress"]["depth_of_max"],
    }


@pytest.fixture(scope="module")
def by_velocity():
    return [_figures(f"fig5_v{v}_de") for v in ("0.5", "1.25", "3")]


@pytest.fixture(scope="module")
def by_c():
    return [_figures(f"fig6_v3_c{c}_de") for c in (1, 5, 20, 50)]


def test_higher_velocity_shorter_incubation(by_velocity):
    inc = [f["incubation"] for f in by_velocity]
    assert inc[0] > inc[1] > inc[2]


def test_c_one_longest_incubation_and_lowest_rate(by_c):
    inc = np.array([f["incubation"] for f in by_c])
    rate = np.array([f["rate"] for f in by_c])
    sigma = np.array([f["sigma"] for f in by_c])
    depth = np.array([f["depth"] for f in by_c])
    assert np.all(np.diff(inc) < 0) and inc[0] == inc.max()
    assert rate[0] == rate.min()
    # sigma_p/E_long grows with c and its maximum moves toward the surface
    assert np.all(np.diff(sigma) > 0) and np.all(np.diff(depth) < 0)


def test_literal_parameters_velocity_effect_is_small():
    slow, fast = _figures("fig5_v0.5"), _figures("fig5_v3")
    # the claim (physics.md: the velocity effect is a few per cent at most), not a discretisation
    # tolerance: 2.9e-4 (incubation) and 9.7e-4 (sigma) measured
    assert abs(fast["incubation"] / slow["incubation"] - 1) < 0.05
    assert abs(fast["sigma"] / slow["sigma"] - 1) < 0.05
