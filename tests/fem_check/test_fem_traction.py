"""Traction check: the Hertz pressure as a prescribed load (no contact) against the closed-form
displacements (Johnson 3.41) and stresses (Huber). Errors fall at order >= 1 per halving of h0."""

from functools import cache

import numpy as np
import pytest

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


def test_traction_result_reports_the_applied_hertz_load_and_its_inputs():
    """The prescribed-traction result: the pressure at the surface vertices is Hertz's closed form
    p0 sqrt(1 - r^2/a^2) (a = (3PR/4E*)^(1/3), p0 = 3P/(2 pi a^2)) out to 1.5 a, no contact iteration was
    run (0 iterations, residual 0), the von Mises maximum on the axis lies at Huber's depth 0.5377 a
    (nu = 0.47, physics.md §5) within an element h0, and ``params`` records the inputs as given."""
    n, radii = 8, 12.0
    res = solve_traction(E, NU, R, P, cells_per_radius=n, domain_radii=radii)
    a = (3.0 * P * R * (1.0 - NU**2) / (4.0 * E)) ** (1.0 / 3.0)
    p0 = 3.0 * P / (2.0 * np.pi * a**2)
    r = res.r_nodes
    assert r.min() == 0.0 and r.max() <= 1.5 * a and r.max() > 1.5 * a - a / n
    exact = p0 * np.sqrt(np.clip(1.0 - (r / a) ** 2, 0.0, None))
    assert np.allclose(res.pressure, exact, rtol=1e-12, atol=1e-12 * p0)
    assert np.all(res.pressure[r > a] == 0.0) and np.all(res.pressure[r < a] > 0.0)
    assert res.iterations == 0 and res.residual == 0.0
    assert abs(res.depth_of_max / a - 0.5377) <= 1.0 / n
    for key, value in {"E": E, "nu": NU, "radius": R, "load": P, "cells_per_radius": n,
                       "domain_radii": radii}.items():
        assert res.params[key] == value, key
    assert res.params["h0"] == pytest.approx(a / n, rel=1e-12)
