"""Refused inputs of the wear package name the value and the rule: a window of zero (of the profile's peak
and of the window-rate estimate), the first bad stress of a profile, a negative or infinite threshold and a
history that is not a 2-D array of the equivalent amplitude."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wear.cycles import equivalent_amplitude
from wear.damage import window_rate
from wear.profile import DepthProfile


def test_a_window_must_be_positive():
    prof = DepthProfile(np.array([0.0, 0.5, 1.0]), np.array([0.1, 0.3, 0.2]))
    for bad in (0.0, -1.0):
        with pytest.raises(ValueError, match=r"window = .*: must be > 0 \(inf allowed\)"):
            prof.peak(bad)
    depth, value = prof.peak(math.inf)
    assert depth == pytest.approx(0.5, abs=1e-15) and value == pytest.approx(0.3, abs=1e-15)


def test_the_first_bad_stress_is_named():
    """A zero stress is allowed; the first negative one is named with its index."""
    with pytest.raises(ValueError, match=r"sigma_tilde: -0\.2 at index 2: must be finite and >= 0"):
        DepthProfile(np.array([0.0, 0.5, 1.0, 1.5]), np.array([0.1, 0.0, -0.2, 0.1]))


def test_the_equivalent_amplitude_refuses_a_negative_or_infinite_threshold():
    histories = np.array([[0.0, 0.0], [1.0, 0.5], [0.0, 0.0]])
    for bad in (-0.1, math.inf, math.nan):
        with pytest.raises(ValueError, match="threshold"):
            equivalent_amplitude(histories, 2.0, False, threshold=bad)
    # a single-peak history: the peak itself (the paper's law), to rounding
    assert equivalent_amplitude(histories, 2.0, False) == pytest.approx([1.0, 0.5], rel=1e-12)


def test_the_window_rate_refuses_a_window_of_zero_by_name_and_rule():
    depth, sigma = np.array([0.0, 0.5, 1.0]), np.array([0.1, 0.3, 0.2])
    for bad in (0.0, -2.0):
        with pytest.raises(ValueError) as info:
            window_rate(depth, sigma, 1.0, 1.0, 1.0, 0.0, bad, 1.0)
        assert str(info.value) == f"window = {bad!r}: must be > 0 (inf for an unbounded window)"


@pytest.mark.parametrize("shape", [(5,), (2, 3, 4)])
def test_the_equivalent_amplitude_refuses_a_history_that_is_not_2d(shape):
    with pytest.raises(ValueError) as info:
        equivalent_amplitude(np.ones(shape), 2.0, False)
    assert str(info.value) == f"histories: shape {shape} — (points along x, depths) required"
