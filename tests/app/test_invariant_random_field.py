"""Statistics of a generated asperity field (``[asperities.random]``) against its spec.

The generator's contract (scene-format.md): centres uniform in the square [-side/2, side/2]^2 with no two
closer than ``min_distance``, apex heights normal with mean 0 and standard deviation ``height_std``, radii
normal around ``radius`` with ``radius_std`` (truncated to > 0, negligible at 5 standard deviations). Each
sample moment must lie within 4 of its standard errors of the spec (a false alarm once in ~16 000 seeds;
the seeds are fixed, so the test is deterministic): mean sigma/sqrt(n), standard deviation
sigma/sqrt(2(n-1)) for a normal sample, the count in a sub-square binomial. The field in a scene is the
generator's field (the resolved scene repeats it exactly).
"""

from __future__ import annotations

import numpy as np
import pytest

import elastowear as ew
from elastowear.scene.asperities import RandomFieldSpec, random_field

N, SIDE, D_MIN = 3000, 300.0, 1.0
H_STD, R_MEAN, R_STD = 0.01, 1.0, 0.2
K = 4.0


def _within(sample: float, expected: float, stderr: float, what: str) -> None:
    assert abs(sample - expected) <= K * stderr, f"{what}: {sample} vs {expected} +- {K} x {stderr}"


@pytest.mark.parametrize("seed", [1, 2])
def test_sample_moments_within_four_standard_errors(seed):
    spec = RandomFieldSpec(count=N, side=SIDE, min_distance=D_MIN, height_std=H_STD, radius_std=R_STD,
                           seed=seed)
    centres, radii, heights = random_field(spec, R_MEAN)
    assert centres.shape == (N, 2) and radii.shape == (N,) and heights.shape == (N,)
    # heights ~ N(0, H_STD)
    _within(heights.mean(), 0.0, H_STD / np.sqrt(N), "height mean")
    _within(heights.std(ddof=1), H_STD, H_STD / np.sqrt(2 * (N - 1)), "height std")
    # radii ~ N(R_MEAN, R_STD), all > 0
    assert np.all(radii > 0)
    _within(radii.mean(), R_MEAN, R_STD / np.sqrt(N), "radius mean")
    _within(radii.std(ddof=1), R_STD, R_STD / np.sqrt(2 * (N - 1)), "radius std")
    # centres: inside the square, uniform (mean 0, variance side^2/12 per axis), no pair too close.
    # At this coverage (pi d^2/4 n / side^2 = 3e-2) the exclusion changes the moments by less than 1e-3
    # of a standard error.
    assert np.all(np.abs(centres) <= SIDE / 2)
    for ax in (0, 1):
        _within(centres[:, ax].mean(), 0.0, SIDE / np.sqrt(12 * N), f"centre mean {ax}")
        # variance of a uniform sample: fourth central moment side^4/80, so se(var) = sqrt((1/80 - 1/144)/N)
        se = SIDE**2 * np.sqrt((1 / 80 - 1 / 144) / N)
        _within(centres[:, ax].var(ddof=1), SIDE**2 / 12, se, f"centre variance {ax}")
    # density: the count in each quadrant is binomial(N, 1/4)
    q = (centres[:, 0] > 0).astype(int) * 2 + (centres[:, 1] > 0)
    for k in range(4):
        _within(float(np.count_nonzero(q == k)), N / 4, np.sqrt(N * 0.25 * 0.75), f"quadrant {k}")
    from scipy.spatial import cKDTree

    dist, _ = cKDTree(centres).query(centres, k=2)
    assert dist[:, 1].min() >= D_MIN


def test_the_scene_resolves_the_generators_field():
    spec = {"count": 40, "side": 20.0, "min_distance": 1.0, "height_std": 0.002, "radius_std": 0.1,
            "seed": 9}
    scene = ew.load_scene({"material": {"nu": 0.47, "E_long": 2.94},
                           "asperities": {"radius": 1.0, "random": spec},
                           "sliding": {"load": 0.4, "velocity": 1.0}, "mesh": {"cells": 8},
                           "output": {"want": ["contact"]}})
    centres, radii, heights = random_field(RandomFieldSpec(**spec), 1.0)
    res = scene.asperities.resolved()
    np.testing.assert_array_equal(np.array(res["positions"]), centres)
    np.testing.assert_array_equal(np.array(res["radii"]), radii)
    np.testing.assert_array_equal(np.array(res["heights"]), heights)


@pytest.mark.parametrize("key", ["height_std", "radius_std", "min_distance"])
def test_a_negative_spread_is_refused_naming_key_and_rule(key):
    spec = {"count": 3, "side": 5.0, key: -0.1}
    message = rf"^asperities\.random\.{key} = -0\.1: .*; allowed: {key} >= 0 \(length\)$"
    with pytest.raises(ew.SceneError, match=message):
        ew.load_scene({"asperities": {"radius": 1.0, "random": spec}, "sliding": {"load": 0.1}})
