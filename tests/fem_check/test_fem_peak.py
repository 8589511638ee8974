"""The FEM axis von Mises maximum and its depth (what ``elastowear fem`` reports as ``max_reduced_stress``
and ``depth_of_max``) against Huber's closed form, on the command's default mesh and one refinement.

Guards against taking the maximum from the largest sample of the recovered stress (a fault that puts the
depth 4.4 % off at 16 elements per radius, ν = 0.47): the flat peak's depth must come from the smooth
least-squares fit (fem_check.post.axis_profile). The stress error of the P2 recovery falls at order ~2 in
h0 (test_fem_hertz); at 16 elements per radius it is ~1e-3 p0, and the fitted depth error is bounded by
the same relative size (measured: 0.26 %, 0.07 %, 0.01 % at 8, 16, 32), so the bound 2e-3 at 16 holds
with a margin of ~3 and the error must fall under refinement.
"""

from functools import cache

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from fem_check import HertzReference, solve_indentation

E, NU, R, P = 2.94, 0.47, 1.0, 0.04  # the `single` preset that `elastowear fem` runs by default


@cache
def run(n: int):
    return solve_indentation(E, NU, R, P, cells_per_radius=n)


@cache
def huber_peak() -> tuple[float, float]:
    hz = HertzReference(E, NU, R, P)
    res = minimize_scalar(lambda z: -hz.axis_stresses(np.array([z]))["von_mises"][0],
                          bounds=(0.2 * hz.a, 1.0 * hz.a), method="bounded", options={"xatol": 1e-12})
    return float(-res.fun), float(res.x)


def test_depth_of_max_from_the_smooth_peak():
    _, z = huber_peak()
    err = {n: abs(run(n).depth_of_max / z - 1.0) for n in (8, 16)}
    assert err[16] <= 2e-3 and err[16] < err[8], err


@pytest.mark.parametrize("n, bound", [(8, 1.5e-2), (16, 4e-3)])
def test_max_reduced_stress(n, bound):
    """Value of the peak: measured 5.2e-3 and 1.3e-3 relative; bounds ~3x that (order-2 recovery)."""
    vm, _ = huber_peak()
    assert abs(run(n).max_reduced_stress / vm - 1.0) <= bound


@pytest.mark.parametrize("curvature, window, fitted", [(64.0, 8, False), (50.0, 9, True)])
def test_peak_fit_needs_more_than_twice_its_degree_samples(monkeypatch, curvature, window, fitted):
    """The quartic is fitted only through more than 2 x 4 samples within 90 % of the largest: on the
    parabola 1 - c (z - 0.503)^2 sampled every 0.01, a window of 8 samples keeps the largest sample
    (z = 0.50, on the grid), one of 9 gives the fitted vertex 0.503 (a quartic reproduces a parabola to
    rounding)."""
    import fem_check.post as post

    def parabola(field, r, z):
        return {"von_mises": 1.0 - curvature * (np.asarray(z) - 0.503) ** 2}

    monkeypatch.setattr(post, "sample", parabola)
    prof = post.axis_profile(None, depth=1.0, spacing=0.01)
    vm = prof.components["von_mises"]
    assert np.count_nonzero(vm >= 0.9 * vm.max()) == window
    if fitted:
        assert prof.max_depth == pytest.approx(0.503, rel=1e-9) and prof.max_value == pytest.approx(1.0)
    else:
        assert prof.max_depth == pytest.approx(0.50, rel=1e-12) and prof.max_value == vm.max()
