"""The FE reference's summary and its refined peak, against the result they describe.

* ``fem_summary.json`` (fem_check.output.summary) carries the contract keys and the extras ``force``,
  ``iterations``, ``residual``, ``contact_radius_bracket`` and ``params`` with the result's values, and the
  force balances the load (the multiplier's resultant; its tolerance is the contact iteration's).
* The depth of the axis maximum comes from the smooth fit, not from a sample: it lies off the sample grid,
  and two samplings of the same stress field (spacings h0/16 and h0/5) give the same depth to the fit's
  resolution (measured 2e-4 of the depth), where the largest samples of the two grids differ by up to a
  spacing.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from fem_check import solve_indentation
from fem_check.output import SUMMARY_KEYS, summary
from fem_check.post import axis_profile

E, NU, R, P = 2.94, 0.47, 1.0, 0.04


@cache
def result():
    return solve_indentation(E, NU, R, P, cells_per_radius=8)


def test_summary_holds_the_results_values():
    res = result()
    s = summary(res)
    for k in SUMMARY_KEYS:
        assert s[k] == getattr(res, k), k
    assert s["force"] == res.force and s["iterations"] == res.iterations and s["residual"] == res.residual
    assert s["contact_radius_bracket"] == list(res.contact_radius_bracket)
    assert s["params"] == dict(res.params)
    assert s["force"] == pytest.approx(P, rel=1e-12)  # measured 1.7e-16


def test_peak_depth_is_refined_off_the_samples():
    res = result()
    h0 = float(res.params["h0"])
    depth = 5.0 * res.contact_radius
    fine = axis_profile(res.field, depth, h0 / 16.0)
    coarse = axis_profile(res.field, depth, h0 / 5.0)
    for prof in (fine, coarse):
        assert np.min(np.abs(prof.depth - prof.max_depth)) > 1e-6 * prof.max_depth  # not a sample
    assert coarse.max_depth == pytest.approx(fine.max_depth, rel=1e-3)
    assert res.depth_of_max == pytest.approx(fine.max_depth, rel=1e-12)


def test_traction_solve_chooses_mixed_elements_near_incompressibility():
    """solve_traction's default at nu >= 0.49 is the mixed P2/P1 element (as solve_indentation's): the same
    numbers as mixed=True, and not those of the displacement element."""
    from fem_check import solve_traction

    default = solve_traction(E, 0.49, R, P, cells_per_radius=4)
    mixed = solve_traction(E, 0.49, R, P, cells_per_radius=4, mixed=True)
    plain = solve_traction(E, 0.49, R, P, cells_per_radius=4, mixed=False)
    assert default.params["mixed"] is True
    assert default.approach == mixed.approach and default.max_reduced_stress == mixed.max_reduced_stress
    assert plain.approach != mixed.approach
