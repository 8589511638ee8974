"""A free map sampled from a sphere is the sphere solver's problem on the same lattice: the two solvers
agree to their tolerance (elastic and viscoelastic), and the map solution converges toward Hertz at the
orders of tests/test_contact_hertz.py (max pressure O(h^2), approach about O(h^1.5))."""

import numpy as np
import pytest

from bem.material.viscoelastic import Material
from bem.reference.hertz import Hertz
from bem.solver.contact import solve_contact
from bem.surface import solve_map_contact

NU = 0.47
LOAD = 0.04
R = 1.0


def _sphere_map(h: float, reach: float) -> np.ndarray:
    """Heights of the sphere (paraboloid) at pixel centres i h, |i| <= reach / h: apex at the centre pixel."""
    m = int(np.ceil(reach / h))
    x = h * np.arange(-m, m + 1)
    return -(x[:, None] ** 2 + x[None, :] ** 2) / (2 * R)


def _compare(mat, velocity, cells, tol):
    sol = solve_contact(mat, R, np.array([[0.0, 0.0]]), LOAD, velocity, cells=cells, tol=tol)
    a = Hertz(LOAD, R, mat.E_star_long).a
    hmap = _sphere_map(sol.h, 1.6 * a)
    s = solve_map_contact(mat, hmap, sol.h, load=LOAD, velocity=velocity, periodic=False, tol=tol)
    assert s.pressure[0].max() == 0 and s.pressure[-1].max() == 0  # the contact is inside the map
    return sol, s


@pytest.mark.parametrize("velocity,c", [(0.0, 1.0), (0.3, 4.0)])
def test_free_sphere_map_reproduces_the_sphere_solver(velocity, c):
    mat = Material.from_c(2.0 * (1.0 + NU), NU, c, [0.5] if c > 1 else [])
    tol = 1e-9
    sol, s = _compare(mat, velocity, 16, tol)
    asp = sol.asperities[0]
    assert s.load == pytest.approx(LOAD, rel=1e-12)
    # solver-tolerance bounds (docs/testing.md): measured 9.1e-11, 5.9e-9 and 5.0e-12 (mu)
    assert s.approach == pytest.approx(sol.approach, rel=100 * tol)
    assert s.max_pressure == pytest.approx(asp.max_pressure, rel=100 * tol)
    mu = sol.friction_coefficient
    assert s.friction_coefficient == pytest.approx(mu, rel=1e-6, abs=100 * tol)
    if velocity > 0:
        assert mu > 1e-3
    # the pressure field itself, cell by cell on the common lattice
    patch = sol.patches[0]
    m = (s.pressure.shape[0] - 1) // 2
    i0 = int(round(patch.x0 / sol.h)) + m
    j0 = int(round(patch.y0 / sol.h)) + m
    nx, ny = patch.p.shape
    mine = np.zeros_like(s.pressure)
    mine[max(i0, 0): i0 + nx, max(j0, 0): j0 + ny] = patch.p[max(-i0, 0):, max(-j0, 0):][
        : mine.shape[0] - max(i0, 0), : mine.shape[1] - max(j0, 0)]
    # solver-tolerance bound (docs/testing.md): measured 0.067 x it
    np.testing.assert_allclose(s.pressure, mine, rtol=0, atol=100 * tol * asp.max_pressure)


def test_free_sphere_map_converges_toward_hertz():
    mat = Material(E=2.0 * (1.0 + NU), nu=NU)
    hz = Hertz(LOAD, R, mat.E_star)
    cells = (12, 24, 48)
    ep, ed = [], []
    for c in cells:
        h = 2 * hz.a / c
        s = solve_map_contact(mat, _sphere_map(h, 1.4 * hz.a), h, load=LOAD, periodic=False, tol=1e-10)
        ep.append(abs(s.max_pressure / hz.p0 - 1))
        ed.append(abs(s.approach / hz.approach - 1))
        assert abs(s.friction_coefficient) < 1e-12  # symmetric map, elastic: mu = 0 to rounding
        assert s.patches == 1
    order = lambda e: -np.polyfit(np.log(cells), np.log(e), 1)[0]  # noqa: E731
    assert order(ep) > 1.7, ep
    assert order(ed) > 1.2, ed
    assert ep[-1] < 2e-3 and ed[-1] < 2e-3
