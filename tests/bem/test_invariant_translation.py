"""The contact solver's lattice moves with the scene (:func:`bem.plan.regions.lattice_origin`): centres
moved by any (dx, dy) give the same cell size and pressures, every coordinate moved by exactly (dx, dy)."""

from __future__ import annotations

import numpy as np
import pytest

from bem.material.viscoelastic import CreepTerm, Material
from bem.plan.regions import lattice_origin
from bem.solver.contact import solve_contact

RADII = np.array([1.0, 0.7, 1.3])
CENTRES = np.array([[-1.2, 0.1], [0.05, -0.3], [1.4, 0.25]])
TOL = 1e-8


@pytest.mark.parametrize("thickness", [None, 0.5])
@pytest.mark.parametrize("shift", [(0.3712, -0.9031), (-25.0173, 13.00457)])
def test_moved_centres_move_every_coordinate_only(thickness: float | None,
                                                  shift: tuple[float, float]) -> None:
    mat = Material(E=3.0, nu=0.45, terms=(CreepTerm(k=2.0, lam=0.5),), thickness=thickness)
    d = np.array(shift)
    a = solve_contact(mat, RADII, CENTRES, 0.2, 0.7, cells=12, tol=TOL)
    b = solve_contact(mat, RADII, CENTRES + d, 0.2, 0.7, cells=12, tol=TOL)
    assert b.h == pytest.approx(a.h, rel=1e-12)
    np.testing.assert_allclose(np.subtract(b.origin, a.origin), d, rtol=0, atol=1e-12 * (1 + np.abs(d).max()))
    assert b.approach == pytest.approx(a.approach, rel=TOL)
    assert len(a.patches) == len(b.patches)
    pmax = max(p.p.max() for p in a.patches)
    for pa, pb in zip(a.patches, b.patches, strict=True):
        assert pb.x0 - pa.x0 == pytest.approx(d[0], abs=1e-9)
        assert pb.y0 - pa.y0 == pytest.approx(d[1], abs=1e-9)
        np.testing.assert_allclose(pb.p, pa.p, rtol=0, atol=TOL * pmax)
    for ra, rb in zip(a.asperities, b.asperities, strict=True):
        for k in ("x", "x_min", "x_max"):
            assert getattr(rb, k) - getattr(ra, k) == pytest.approx(d[0], abs=1e-9)
        assert rb.y - ra.y == pytest.approx(d[1], abs=1e-9)
        assert rb.load == pytest.approx(ra.load, rel=TOL, abs=TOL * 0.2)
        assert rb.friction_force == pytest.approx(ra.friction_force, rel=1e-6, abs=TOL * 0.2)


def test_lattice_origin_is_the_mean_of_the_centres() -> None:
    np.testing.assert_allclose(lattice_origin(CENTRES), CENTRES.mean(axis=0), rtol=1e-15)
    # a layout centred on 0 keeps the origin, so its symmetric lattice is unchanged
    assert np.all(lattice_origin(np.array([[-1.5, 0.0], [0.0, 0.0], [1.5, 0.0]])) == 0.0)
    assert np.all(lattice_origin(np.array([[np.nan, 0.0]])) == 0.0)  # refused later by the plan
