"""Sphere contact on a layer through bem.solver.contact.solve_contact (Material.thickness): convergence, the
thick-layer limit, stiffening with thinner layers, and the thin-layer asymptotics (bem.layer.asymptotics)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bem.layer import layer_correction_kernel
from bem.layer.asymptotics import incompressible_contact, winkler_contact, winkler_modulus
from bem.material.viscoelastic import CreepTerm, Material
from bem.plan.regions import plan_regions
from bem.solver.contact import solve_contact

E, NU, LOAD = 2.6, 0.3, 0.04
CENTRE = np.array([[0.0, 0.0]])
CREEP = (CreepTerm(k=2.0, lam=1.0),)


def _solve(mat: Material, V: float = 0.0, cells: float = 24, half_width: float | None = None):
    sol = solve_contact(mat, 1.0, CENTRE, LOAD, V, cells=cells, half_width=half_width)
    assert sol.converged
    assert sol.load == pytest.approx(LOAD, rel=1e-9)
    # solver-tolerance bound (docs/testing.md): measured 1.0e-8
    assert sum(a.load for a in sol.asperities) == pytest.approx(LOAD, rel=1e-7)
    return sol


@pytest.mark.parametrize("terms, V", [((), 0.0), (CREEP, 0.3)])
def test_thick_layer_is_the_half_space_shifted(terms: tuple, V: float) -> None:
    """t -> inf: the correction is uniform to O(r^2/t^3) (c(r) = c(0) + O(r^2/t^3)), so the pressure is the
    half-space's and the approach is shifted by the rigid displacement c_eff (1 - nu^2) C(0) P/(pi E t): a
    uniform kernel sees the whole load history, so its delayed part is fully relaxed at every speed. The
    remainder falls like 1/t^2 relative to the shift."""
    half = _solve(Material(E=E, nu=NU, terms=terms), V)
    width = half.plan.regions[0].nx * half.h / 2.0
    c0 = float(layer_correction_kernel(0.0, 1.0, NU))
    rel = []
    for t in (25.0, 50.0, 100.0):
        # the half-space's grid: the plan sizes cells from the layer's (slightly smaller) expected contact
        mat = Material(E=E, nu=NU, terms=terms, thickness=t)
        a_ref = plan_regions(mat, 1.0, CENTRE, LOAD, velocity=V).a_ref
        lay = _solve(mat, V, 24 * a_ref / half.plan.a_ref, width)
        assert lay.h == pytest.approx(half.h, rel=1e-12)
        p_h, p_l = half.patches[0], lay.patches[0]
        assert p_l.p.shape == p_h.p.shape
        # O(1/t^2): measured 6.1e-3 / t^2 x the maximum at the worst t
        np.testing.assert_allclose(p_l.p, p_h.p, rtol=0, atol=0.03 / t**2 * p_h.p.max())
        shift = Material(E=E, nu=NU, terms=terms).c_eff * (1 - NU**2) * c0 * LOAD / (math.pi * E * t)
        rel.append((lay.approach - half.approach) / shift - 1.0)
    # second order: finest 8.0e-6, ratios within 1.8e-2 of 4 (measured)
    assert abs(rel[-1]) < 3.9e-5
    assert rel[0] / rel[1] == pytest.approx(4.0, rel=0.085)
    assert rel[1] / rel[2] == pytest.approx(4.0, rel=0.085)


@pytest.mark.parametrize("base", ["bonded", "frictionless"])
@pytest.mark.parametrize("terms, V", [((), 0.0), (CREEP, 0.3)])
def test_thinner_layer_is_stiffer(base: str, terms: tuple, V: float) -> None:
    sols = [_solve(Material(E=E, nu=NU, terms=terms, thickness=t, base=base), V) for t in (1.0, 0.3, 0.1)]
    D = [s.approach for s in sols]
    p = [s.max_pressure for s in sols]
    assert D[0] > D[1] > D[2] and p[0] < p[1] < p[2]
    half = _solve(Material(E=E, nu=NU, terms=terms), V)
    assert half.approach > D[0] and half.max_pressure < p[0]


@pytest.mark.parametrize("base", ["bonded", "frictionless"])
def test_thin_compressible_layer_is_winkler(base: str) -> None:
    """a >> t: the Winkler foundation K = E/(2 (1 - nu^2) s t); the approach and the peak pressure approach
    it as t/a falls (edge layers of width ~t), within 1 % at t/a ~ 0.18 on this grid."""
    errs = []
    for t in (0.1, 0.05, 0.025):
        ref = winkler_contact(E, NU, 1.0, LOAD, t, base)
        sol = _solve(Material(E=E, nu=NU, thickness=t, base=base))
        errs.append(max(abs(sol.approach / ref.approach - 1), abs(sol.max_pressure / ref.p_max - 1)))
    assert errs[-1] < 1e-2 and errs[-1] < errs[0]


def test_thin_incompressible_layer_approaches_johnson() -> None:
    """Bonded, nu -> 1/2: Johnson §5.9's thin-layer solution (D = a^2/(4R), p_max = 3 G a^4/(32 R t^3)), with
    O(t/a) corrections: the error falls with t/a (nu = 0.49999 keeps the compressible term below 2 %)."""
    errs, ratios = [], []
    for t in (0.1, 0.05, 0.025):
        ref = incompressible_contact(E, 1.0, LOAD, t)
        sol = _solve(Material(E=E, nu=0.49999, thickness=t))
        errs.append(max(abs(sol.approach / ref.approach - 1), abs(sol.max_pressure / ref.p_max - 1)))
        ratios.append(t / ref.a)
    assert errs[0] > errs[1] > errs[2]
    # first order in t/a: the error over t/a stays bounded as t/a falls
    slope = np.array(errs) / np.array(ratios)
    assert slope.max() / slope.min() < 2.0


@pytest.mark.parametrize("t", [2.0, 0.3])
def test_far_pairs_on_a_layer(t: float) -> None:
    """Three separated spheres: the far-pair coupling (layer_influence_at at Chebyshev nodes) reproduces the
    exact single-cluster operator; on a thin layer the asperities barely interact (equal loads)."""
    mat = Material(E=E, nu=NU, thickness=t)
    centres = np.array([[0.0, 0.0], [3.0, 0.0], [6.0, 0.5]])
    fast = solve_contact(mat, 1.0, centres, 3 * LOAD, 0.0, cells=16)
    exact = solve_contact(mat, 1.0, centres, 3 * LOAD, 0.0, cells=16, long_range=False)
    assert fast.far_pairs > 0 and fast.converged and exact.converged
    assert fast.approach == pytest.approx(exact.approach, rel=1e-10)
    loads = np.array([a.load for a in fast.asperities])
    np.testing.assert_allclose(loads, [a.load for a in exact.asperities], rtol=1e-9)
    if t < 1.0:
        np.testing.assert_allclose(loads, LOAD, rtol=3e-6)  # measured 6.5e-7


def test_winkler_modulus_limits() -> None:
    uniaxial = E * (1 - NU) / ((1 + NU) * (1 - 2 * NU))
    assert winkler_modulus(E, NU, 0.1, "bonded") == pytest.approx(uniaxial / 0.1, rel=1e-12)
    assert winkler_modulus(E, NU, 0.1, "frictionless") == pytest.approx(E / ((1 - NU**2) * 0.1), rel=1e-12)
    with pytest.raises(ValueError, match="nu = 0.5"):
        winkler_modulus(E, 0.5, 0.1, "bonded")


@pytest.mark.parametrize(
    "kwargs, match",
    [({"thickness": 0.0}, "thickness = 0.0"), ({"thickness": -2.0}, "thickness = -2.0"),
     ({"thickness": float("inf")}, "thickness = inf"), ({"base": "glued"}, "base = 'glued'")],
)
def test_material_layer_validation(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        Material(E=E, nu=NU, **kwargs)


def test_time_shift_keeps_the_layer() -> None:
    m = Material(E=E, nu=NU, terms=CREEP, thickness=0.3, base="frictionless").time_shifted(2.0)
    assert m.thickness == 0.3 and m.base == "frictionless" and m.lam[0] == 2.0
