"""The depth of the reduced-stress maximum refined below the sample spacing (bem.stress.refine_profile_peak).

* Hertz, nu = 0.3: the maximum of von Mises is on the axis at 0.4809 a (physics.md §5); the closed form
  (bem.reference.hertz_stress) maximised to 1e-12 is the reference. On the default grid (48 cells, 200
  graded depths: a spacing of 0.012 a there, i.e. 2.5 % of the depth) the refined depth is within
  2.5e-4 of it (measured 5.2e-5 at 48 cells, 1.5e-4 at 24, 1.5e-5 at 96: the BEM error, order ~1.6),
  where the sampled depth is off by 0.6 %.
* The refined depth is a property of the pressure, not of the sampling: 200 and 57 sampled depths give
  the same depth to the search's tolerance (1e-6 relative; measured 4e-7).
* A viscoelastic sphere (c = 5, De ~ 1): the depth converges under refinement, 40, 80, 160 cells, with
  an observed order of about 2 (measured 1.9: differences 4.3e-4 and 1.2e-4 of the depth). The contact
  edge enters cell by cell, so on coarser or other grid sequences the error oscillates at ~2e-3 of the
  depth; the test asserts the order on this sequence and the bound that the Richardson estimate implies.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from bem.material.viscoelastic import Material
from bem.reference.hertz import Hertz
from bem.reference.hertz_stress import hertz_stress
from bem.solver.contact import solve_contact
from bem.stress import default_depths, reduced_stress_profile, refine_profile_peak, von_mises


def _hertz_peak_depth(hz: Hertz, nu: float) -> float:
    res = minimize_scalar(lambda z: -von_mises(hertz_stress(np.array([[0.0, 0.0, z]]), hz.a, hz.p0, nu))[0],
                          bounds=(0.3 * hz.a, 0.7 * hz.a), method="bounded", options={"xatol": 1e-12})
    return float(res.x)


def test_hertz_depth_within_the_bem_error_on_the_default_grid():
    nu = 0.3
    mat = Material(E=2 * (1 + nu), nu=nu)
    hz = Hertz(0.04, 1.0, mat.E_star)
    z_exact = _hertz_peak_depth(hz, nu)
    assert z_exact / hz.a == pytest.approx(0.4809, abs=5e-5)  # physics.md §5's table value
    sol = solve_contact(mat, 1.0, np.zeros((1, 2)), 0.04, 0.0, cells=48)
    a = np.sqrt(sol.contact_area / np.pi)
    depths = default_depths(a)
    prof = reduced_stress_profile(sol.patches, nu, depths)
    peak = refine_profile_peak(sol.patches, nu, depths, prof.sigma_max)
    assert abs(peak.depth / z_exact - 1) <= 2.5e-4
    assert abs(prof.peak_depth / z_exact - 1) > 2e-3  # the samples alone cannot resolve it
    # physics.md §5's 4-digit table value: measured 1.2e-5
    assert peak.stress >= prof.peak_stress and peak.stress / hz.p0 == pytest.approx(0.6200, abs=5.5e-5)
    assert abs(peak.x) <= 1e-12  # on the axis: the symmetric grid's line maximum
    # another sampling of the same pressure: the same depth
    coarse = default_depths(a, points=57)
    samples = reduced_stress_profile(sol.patches, nu, coarse).sigma_max
    other = refine_profile_peak(sol.patches, nu, coarse, samples)
    assert other.depth == pytest.approx(peak.depth, rel=2e-6)
    assert other.stress == pytest.approx(peak.stress, rel=1e-10)  # a flat maximum: second order in depth


def test_a_maximum_at_the_first_or_last_sample_is_returned_as_sampled():
    nu = 0.3
    mat = Material(E=2 * (1 + nu), nu=nu)
    sol = solve_contact(mat, 1.0, np.zeros((1, 2)), 0.04, 0.0, cells=16)
    depths = np.linspace(0.5, 2.0, 12)  # below the maximum: the profile falls from the first depth
    prof = reduced_stress_profile(sol.patches, nu, depths)
    peak = refine_profile_peak(sol.patches, nu, depths, prof.sigma_max)
    assert (peak.depth, peak.evaluations) == (0.5, 0)
    assert peak.stress == pytest.approx(prof.sigma_max[0], rel=1e-12)
    with pytest.raises(ValueError, match="strictly increasing"):
        refine_profile_peak(sol.patches, nu, depths[::-1], prof.sigma_max[::-1])


def test_viscoelastic_depth_converges_under_refinement():
    nu = 0.47
    mat = Material.from_c(2.94 * 5.0, nu, 5.0, [0.16])
    depths = default_depths(0.15)
    z = []
    for cells in (40, 80, 160):
        sol = solve_contact(mat, 1.0, np.zeros((1, 2)), 0.04, 1.25, cells=cells)
        prof = reduced_stress_profile(sol.patches, nu, depths)
        peak = refine_profile_peak(sol.patches, nu, depths, prof.sigma_max)
        assert peak.x > 0.5 * sol.asperities[0].x_max  # viscoelastic: the maximum leans to the leading edge
        z.append(peak.depth)
    d1, d2 = abs(z[1] - z[0]), abs(z[2] - z[1])
    order = np.log2(d1 / d2)
    assert 1.5 <= order <= 2.5, order
    # Richardson at the observed order: the finest depth's error estimate, a few 1e-5 of the depth
    assert d2 / (2**order - 1) <= 1e-3 * z[2]
