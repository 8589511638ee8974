"""bem.plan.regions.small_region: the smallest candidate region of an asperity that joins the solve late
(recessed, its apex reached by the approach) holds exactly the lattice cells whose centres lie within
MIN_HALF_CELLS cells of its apex, in x and in y."""

from __future__ import annotations

import numpy as np

from bem.material.viscoelastic import Material
from bem.plan.regions import MIN_HALF_CELLS, plan_regions, small_region


def test_small_region_is_the_square_of_cells_around_the_apex():
    mat = Material(E=2.94, nu=0.47)
    centres = np.array([[-1.0, 0.0], [0.37, 0.213], [1.0, 0.0]])
    plan = plan_regions(mat, 1.0, centres, 0.08, cells=12, heights=np.array([0.0, -0.5, 0.0]))
    h, hw = plan.h, MIN_HALF_CELLS * plan.h
    for k in range(3):
        r = small_region(plan, k)
        assert r.members == (k,)
        x, y = r.x(h), r.y(h)
        cx, cy = centres[k]
        assert np.all(np.abs(x - cx) <= hw * (1 + 1e-12)) and np.all(np.abs(y - cy) <= hw * (1 + 1e-12))
        # the next cell on either side is outside
        for lo, hi, c in ((x[0], x[-1], cx), (y[0], y[-1], cy)):
            assert abs(lo - h - c) > hw and abs(hi + h - c) > hw
