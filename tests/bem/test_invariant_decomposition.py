"""Decomposition: far-apart viscoelastic spheres of unequal radii solved together equal their solo solves.

Three spheres (R = 0.5, 1, 2) 40 apart, c = 5, De ~ 1, share one rigid approach D. Solved alone, each at
the load the system gave it and on the same lattice (the solo plan's cell size matched to the system's,
the sphere's apex on a cell centre), each must reproduce its own contact: load (by construction), maximum
pressure, area, friction coefficient mu_i = (1/(P_i R_i)) sum p (x - x_i) h^2, and its reduced-stress
profile on its own track. The system's mu is the load-weighted mean of the mu_i (physics.md §3: T = sum T_i).

What the neighbours change: a nearly uniform displacement delta_i = sum_j P_j (1 - nu^2)/(pi E_long d_ij)
(Boussinesq's far field with the long-term modulus: the wakes, V lambda ~ 0.2, have died out long before
d = 40), which shifts the solo approach by delta_i, and its gradient over the contact, a relative effect
~ (a/d) delta_i / D on the pressure and mu. The tolerances are that estimate times 5 (measured: mu 2.5e-5,
maximum pressure 6e-6, against 8e-5 and 7e-5).
"""

from __future__ import annotations

import numpy as np
import pytest

from bem.grid import PressurePatch
from bem.material.viscoelastic import Material
from bem.plan.regions import plan_regions
from bem.solver.contact import solve_contact
from bem.stress import reduced_stress_profile

NU = 0.47
MATERIAL = Material.from_c(2.0 * (1.0 + NU) * 5.0, NU, 5.0, [0.16])  # E_long = 2.94, G_long = 1
VELOCITY = 1.25
RADII = np.array([0.5, 1.0, 2.0])
CENTRES = np.array([[-40.0, -40.0], [0.0, 40.0], [40.0, 0.0]])  # commensurate: apexes on cell centres
LOAD = 0.12
CELLS = 20
TOL = 1e-10
DEPTHS = np.linspace(0.0, 0.6, 25)


def _solo(k: int, load: float, h: float):
    """Asperity k alone at the origin under ``load``, on a lattice of cell size ``h``."""
    probe = plan_regions(MATERIAL, RADII[k], np.zeros((1, 2)), load, cells=10.0, velocity=VELOCITY).h
    cells = 10.0 * probe / h  # h = 2 a_ref / cells for a single centre at the origin (no alignment)
    sol = solve_contact(MATERIAL, RADII[k], np.zeros((1, 2)), load, VELOCITY, cells=cells, tol=TOL)
    assert sol.h == pytest.approx(h, rel=1e-13)
    return sol


@pytest.fixture(scope="module")
def system():
    sol = solve_contact(MATERIAL, RADII, CENTRES, LOAD, VELOCITY, cells=CELLS, tol=TOL)
    assert len(sol.patches) == 3
    solos = [_solo(k, a.load, sol.h) for k, a in enumerate(sol.asperities)]
    return sol, solos


def _delta(sol) -> np.ndarray:
    """Boussinesq's far displacement of the others' loads at each centre, long-term modulus (length)."""
    d = np.linalg.norm(CENTRES[:, None, :] - CENTRES[None, :, :], axis=-1)
    loads = np.array([a.load for a in sol.asperities])
    c = np.where(d > 0, (1 - NU**2) / (np.pi * MATERIAL.E_long * np.where(d > 0, d, 1.0)), 0.0)
    return c @ loads


def test_each_far_asperity_equals_its_solo_solve(system):
    sol, solos = system
    delta = _delta(sol)
    for k, (a, solo) in enumerate(zip(sol.asperities, solos, strict=True)):
        s = solo.asperities[0]
        a_k = 0.5 * (s.x_max - s.x_min)
        d_min = 40.0
        grad = a_k / d_min * delta[k] / sol.approach  # relative effect of the neighbours' gradient
        assert s.load == pytest.approx(a.load, rel=1e-9)
        # the neighbours lift the surface by delta: the solo approach is smaller by that (measured:
        # |D - D_solo - delta| / delta <= 6e-4, the neighbours' finite size and their fading wakes)
        assert sol.approach - solo.approach == pytest.approx(delta[k], rel=3e-3)
        # a bound from the far field's gradient (5 grad), an estimate: measured 6.2e-6 of 6.4e-5
        assert a.max_pressure == pytest.approx(s.max_pressure, rel=5 * grad + 1e-9)
        assert a.contact_area == pytest.approx(s.contact_area, rel=1e-12)  # same cells in contact
        mu_sys = a.friction_force / a.load
        mu_solo = solo.friction_coefficient
        assert mu_solo > 0.01  # De ~ 1: the friction is large
        assert mu_sys == pytest.approx(mu_solo, rel=5 * grad + 1e-9)
        # the stress under it on its own track: from the system's pressure under it and from the solo
        # pressure moved onto its centre (the neighbours' own stresses here, ~ P_j / (2 pi d^2), are left
        # out of both: the lattice box around all three would hold 1e7 cells)
        moved = [PressurePatch(p.x0 + CENTRES[k, 0], p.y0 + CENTRES[k, 1], p.h, p.p) for p in solo.patches]
        mine = [p for p in sol.patches
                if np.hypot(p.x.mean() - CENTRES[k, 0], p.y.mean() - CENTRES[k, 1]) < 0.5 * d_min]
        assert len(mine) == 1
        p_sys = reduced_stress_profile(mine, NU, DEPTHS, y=CENTRES[k, 1])
        p_solo = reduced_stress_profile(moved, NU, DEPTHS, y=CENTRES[k, 1])
        np.testing.assert_allclose(p_sys.sigma_max, p_solo.sigma_max, rtol=5 * grad + 1e-9)
        # bound from the gradient estimate (5 grad a_k): measured 2.0e-6 of 1.3e-5
        np.testing.assert_allclose(p_sys.x_of_max, p_solo.x_of_max, atol=5 * grad * a_k + 1e-9)


def test_system_mu_is_the_load_weighted_mean_of_the_solo_mu(system):
    sol, solos = system
    loads = np.array([a.load for a in sol.asperities])
    mus = np.array([s.friction_coefficient for s in solos])
    delta = _delta(sol)
    grad = max(0.5 * (a.x_max - a.x_min) / 40.0 * d / sol.approach
               for a, d in zip(sol.asperities, delta, strict=True))
    # identity of the definition: T = sum_i T_i, P = sum_i P_i (rounding)
    total = sum(a.friction_force for a in sol.asperities)
    assert sol.friction_coefficient == pytest.approx(total / LOAD, rel=1e-13)
    # bound from the gradient estimate: measured 9.5e-8 of 6.4e-5
    assert sol.friction_coefficient == pytest.approx(float(loads @ mus) / LOAD, rel=5 * grad + 1e-9)
    # unequal radii: mu_i differs between the spheres (mu ~ V lambda^2 k / (c R) at low De, not one number)
    assert np.ptp(mus) > 0.1 * mus.mean()
