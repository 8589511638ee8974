"""validation.cases.refine_max: the parabola through the three samples around the largest is exact for a
parabola, and a maximum at either end of the samples is returned as sampled (no neighbour on one side)."""

from __future__ import annotations

import numpy as np
import pytest

from validation.cases import refine_max


def test_exact_for_a_parabola_between_unequal_samples():
    z = np.array([0.0, 0.3, 0.7, 1.2, 2.0])
    f = 2.0 - 3.0 * (z - 0.81) ** 2
    fm, zm = refine_max(z, f)
    assert zm == pytest.approx(0.81, rel=1e-12) and fm == pytest.approx(2.0, rel=1e-12)


@pytest.mark.parametrize("end", [0, -1])
def test_a_maximum_at_an_end_is_the_sample(end):
    z = np.linspace(0.0, 1.0, 6)
    f = z if end == -1 else 1.0 - z
    assert refine_max(z, f) == (float(f[end]), float(z[end]))
