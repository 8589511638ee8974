"""The nested viscoelastic (active-set + GMRES) solve of a height map against the unnested one: the same
contact up to what the stopping tolerance leaves open, and fewer active-set steps on the map itself (the
coarse levels' start is close to its contact set)."""

import numpy as np
import pytest

from bem.material.viscoelastic import Material
from bem.surface import solve_map_contact, surface_operator
from bem.surface import solver as surface_solver

N, PRESSURE, TOL, VELOCITY = 256, 0.01, 1e-6, 1.0
VISCO = Material.from_c(1.0, 0.3, 5.0, [4.0 / N])


def _pressure_spread(op, p) -> float:
    """How far the stopping test lets a pressure move, over max p: a gap error of at most ``tol ptp(w)`` per
    pixel (the residual's gap terms) changes the pressure by at most ``||m||_1`` times that, ``m`` the
    kernel of the operator's circulant inverse (exact on full contact), so two solutions that both pass the
    test differ by at most twice ``K tol max p`` with this ``K``."""
    fx, fy = op._fft_shape
    work = op.workspace()
    op.inverse_into(np.zeros(op.shape), np.empty(op.shape), work)  # builds the inverse multiplier
    kernel = np.fft.irfftn(op._inv_mult, s=(fx, fy), axes=(0, 1))
    return float(np.abs(kernel).sum() * np.ptp(op.apply(p)) / p.max())


def test_nested_viscoelastic_solve_is_the_unnested_solution_in_fewer_fine_steps(monkeypatch, rough_map):
    assert surface_solver.NESTED_MIN <= N  # the solver nests on this map
    d, periodic = 1.0 / N, True  # a free viscoelastic map is not nested (bem.surface.solver)
    h = rough_map(N, 7)
    nested = solve_map_contact(VISCO, h, d, pressure=PRESSURE, velocity=VELOCITY, tol=TOL, periodic=periodic)
    monkeypatch.setattr(surface_solver, "NESTED_MIN", 2 * N)
    plain = solve_map_contact(VISCO, h, d, pressure=PRESSURE, velocity=VELOCITY, tol=TOL, periodic=periodic)
    assert nested.method == plain.method == "active-set"
    assert nested.residual <= TOL and plain.residual <= TOL
    assert nested.start_iterations > 0  # the coarse levels ran
    # measured: 8 fine active-set steps against 17
    assert nested.iterations < plain.iterations
    op = surface_operator(VISCO, VELOCITY, d, h.shape, periodic)
    K = _pressure_spread(op, plain.pressure)
    pmax = plain.pressure.max()
    diff = np.abs(nested.pressure - plain.pressure).max()
    # measured: the difference is 9 tol max p, K is about 120
    assert diff <= 2.0 * K * TOL * pmax
    # the contact set: the same pixels up to those whose pressure lies within that spread of 0
    border = np.abs(plain.pressure) <= 2.0 * K * TOL * pmax
    assert np.array_equal((nested.pressure > 0) & ~border, (plain.pressure > 0) & ~border)
    assert nested.area_fraction == pytest.approx(plain.area_fraction, abs=1e-3)
    # the approach: a gap error of tol ptp(w) at most in each (measured: 0.01 tol ptp(w))
    assert abs(nested.approach - plain.approach) <= 2.0 * TOL * float(np.ptp(plain.displacement))
