"""Traction check: the Hertz pressure as a prescribed load (no contact) against the closed-form
displacements (Johnson 3.41) and stresses (Huber). Errors fall at order >= 1 per halving of h0."""

from functools import cache

import numpy as np

from fem_check import HertzReference, solve_traction
from fem_check.post import sample

E, NU, R, P = 1.0, 0.47, 1.0, 0.05
MESHES = (4, 8, 16)
HZ = HertzReference(E, NU, R, P)


@cache
def run(n):
    return solve_traction(E, NU, R, P, cells_per_radius=n)


def errors(res):
    a, p0 = HZ.a, HZ.p0
    near = res.surface_r <= 5 * a
    w = np.max(np.abs(res.surface_uz[near] - HZ.surface_displacement(res.surface_r[near]))) / HZ.approach
    ref = HZ.axis_stresses(res.axis_depth)
    axis = max(np.max(np.abs(res.axis_components[k] - ref[k])) for k in ("rr", "tt", "zz")) / p0
    r = np.linspace(0.1, 3.0, 60) * a
    for_line = sample(res.field, r, np.full_like(r, 0.5 * a))
    exact = HZ.stresses(r, 0.5 * a)
    line = max(np.max(np.abs(for_line[k] - exact[k])) for k in ("rr", "tt", "zz", "rz")) / p0
    return {
        "w": w,
        "approach": abs(res.approach / HZ.approach - 1),
        "axis": axis,
        "line": line,
        "force": abs(res.force / P - 1),
    }


def test_traction_errors_fall_at_first_order_or_better():
    table = [errors(run(n)) for n in MESHES]
    for key in table[0]:
        e = np.array([row[key] for row in table])
        assert np.all(e[1:] <= e[:-1] / 2.0), (key, e)
