"""Volumetric locking: at nu = 0.49 the default (mixed P2/P1) element keeps the Hertz pressure, P1 not."""

import pytest

from fem_check import HertzReference, solve_indentation

E, R, P = 1.0, 1.0, 0.05


def p0_error(nu, n, **kw):
    hz = HertzReference(E, nu, R, P)
    res = solve_indentation(E, nu, R, P, cells_per_radius=n, mesh_radius=0.93 * hz.a, **kw)
    return res, abs(res.max_pressure / hz.p0 - 1.0)


def test_mixed_is_default_and_converges_at_nu_049():
    errors = []
    for n in (4, 8, 16):
        res, err = p0_error(0.49, n)
        assert res.params["mixed"] is True
        errors.append(err)
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 1e-3


def test_incompressible_limit_runs_mixed():
    e4, e8 = p0_error(0.5, 4)[1], p0_error(0.5, 8)[1]
    assert e8 < e4 < 1e-2


def test_linear_elements_lock():
    """P1 at the same cell size overestimates the pressure by tens of per cent; P2/P1 is within 1e-3."""
    _, err_p1 = p0_error(0.49, 16, mixed=False, degree=1)
    _, err_mixed = p0_error(0.49, 16)
    assert err_p1 > 0.3 > 300 * err_mixed


def test_mixed_needs_degree_two():
    with pytest.raises(ValueError, match="degree"):
        solve_indentation(E, 0.49, R, P, cells_per_radius=4, mixed=True, degree=1)
