"""Elastic single sphere (c = 1) against Hertz, with the convergence order under mesh refinement.

Expected orders for piecewise-constant pressure with centre collocation (Hertz, smooth interior, square-root
edge): max pressure O(h^2) (smooth centre), approach ~O(h^1.5), contact radius (p^2 edge extrapolation) and
the pressure profile's relative L2 error O(h) (the edge cells dominate).
"""

import numpy as np
import pytest

from bem.material.viscoelastic import Material
from bem.reference.hertz import Hertz
from bem.solver.contact import ContactError, solve_contact

CELLS = (12, 24, 48)


def _order(errors: list[float]) -> float:
    """Least-squares slope of log(error) against log(cells), sign flipped: the observed order."""
    return -np.polyfit(np.log(CELLS), np.log(np.abs(errors)), 1)[0]


def _errors(nu: float, cells: float, method: str = "fast") -> dict[str, float]:
    mat = Material(E=2.0 * (1.0 + nu), nu=nu)
    load = 0.04
    hz = Hertz(load, 1.0, mat.E_star)
    sol = solve_contact(mat, 1.0, np.array([[0.0, 0.0]]), load, 0.0, cells=cells, method=method)
    a = sol.asperities[0]
    patch = sol.patches[0]
    X, Y = np.meshgrid(patch.x, patch.y, indexing="ij")
    exact = hz.pressure(np.hypot(X, Y))
    return {
        "p0": a.max_pressure / hz.p0 - 1.0,
        "approach": sol.approach / hz.approach - 1.0,
        "radius": 0.5 * (a.x_max - a.x_min) / hz.a - 1.0,
        "profile": float(np.sqrt(((patch.p - exact) ** 2).sum() / (exact**2).sum())),
        "load": a.load / load - 1.0,
        "friction": sol.friction_coefficient,
    }


@pytest.mark.parametrize("nu", [0.47, 0.3])
def test_hertz_convergence_orders(nu):
    errs = [_errors(nu, c) for c in CELLS]
    orders = {k: _order([e[k] for e in errs]) for k in ("p0", "approach", "radius", "profile")}
    assert orders["p0"] > 1.7, orders
    assert orders["approach"] > 1.2, orders
    assert orders["radius"] > 0.8, orders
    assert orders["profile"] > 0.8, orders
    fine = errs[-1]
    # Finest grid (48 cells across the diameter): errors of the size the orders predict.
    assert abs(fine["p0"]) < 2e-4
    assert abs(fine["approach"]) < 1.8e-4  # measured 3.7e-5
    assert abs(fine["radius"]) < 5e-3
    assert fine["profile"] < 1.5e-2
    for e in errs:
        # solver-tolerance bounds (docs/testing.md): measured 1.3e-9 (load); friction 0
        assert abs(e["load"]) < 1e-7
        assert abs(e["friction"]) < 1e-10  # symmetric elastic contact: no hysteretic friction


def test_dense_and_fast_agree_elastic():
    d = _errors(0.47, 16, method="dense")
    f = _errors(0.47, 16, method="fast")
    for k in ("p0", "approach", "profile"):
        # solver-tolerance bound (docs/testing.md): measured 4.9e-9
        assert abs(d[k] - f[k]) < 1e-6


def test_non_convergence_raises(monkeypatch):
    import bem.solver.active_set as active_set

    monkeypatch.setattr(active_set, "MAX_ACTIVE_SET_ITERATIONS", 1)
    mat = Material(E=2.94, nu=0.47)
    with pytest.raises(ContactError) as info:
        solve_contact(mat, 1.0, np.array([[0.0, 0.0]]), 0.04, 0.0, cells=16)
    assert info.value.iterations == 1
    assert np.isfinite(info.value.residual)


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"load": -1.0}, "load"),
        ({"radius": 0.0}, "radius"),
        ({"cells": 2}, "cells"),
        ({"velocity": -1.0}, "velocity"),
        ({"method": "magic"}, "method"),
        ({"load": 50.0}, "sphere radius"),  # contact radius > r even at the instantaneous modulus
        ({"radius": np.array([1.0, 2.0])}, "radii given"),
        ({"heights": np.array([0.0, 1.0])}, "heights given"),
    ],
)
def test_invalid_arguments_name_the_parameter(kwargs, word):
    args = {
        "material": Material(E=2.94, nu=0.47),
        "radius": 1.0,
        "centres": np.array([[0.0, 0.0]]),
        "load": 0.04,
        "velocity": 0.0,
        "cells": 16,
    }
    args.update(kwargs)
    with pytest.raises(ValueError, match=word):
        solve_contact(**args)


def test_region_grows_when_contact_reaches_edge():
    mat = Material(E=2.94, nu=0.47)
    hz = Hertz(0.04, 1.0, mat.E_star)
    sol = solve_contact(mat, 1.0, np.array([[0.0, 0.0]]), 0.04, 0.0, cells=16, half_width=0.6 * hz.a)
    r = sol.plan.regions[0]
    assert r.nx * sol.h > 2.0 * hz.a
    assert abs(sol.asperities[0].max_pressure / hz.p0 - 1.0) < 3e-3


def test_elastic_solve_skips_the_coarse_predictor_below_ten_times_its_threshold(monkeypatch):
    """An elastic fast solve starts from the Hertz guess, which is good for a symmetric operator: the
    coarse predictor runs only from PREDICTOR_SYMMETRIC_FACTOR x PREDICTOR_MIN_CELLS candidate cells, so
    a sphere at 80 cells across (above the viscoelastic threshold, below the elastic one) is solved once,
    on its own grid, and still matches Hertz (its p0 to the O(h^2) discretisation error, 1e-3 here)."""
    import bem.solver.contact as bc

    inner, calls = bc._solve_in_frame, []

    def spy(*args, **kwargs):
        calls.append(kwargs.get("cells"))
        return inner(*args, **kwargs)

    monkeypatch.setattr(bc, "_solve_in_frame", spy)
    mat = Material(E=2.94, nu=0.47)
    sol = solve_contact(mat, 1.0, np.array([[0.0, 0.0]]), 0.04, 0.0, cells=80)
    assert bc.PREDICTOR_MIN_CELLS <= sol.plan.cells < bc.PREDICTOR_SYMMETRIC_FACTOR * bc.PREDICTOR_MIN_CELLS
    assert calls == [80]
    hz = Hertz(0.04, 1.0, mat.E_star)
    assert sol.asperities[0].max_pressure == pytest.approx(hz.p0, rel=1e-3)
