"""FE indentation against the closed-form Hertz solution (nu = 0.47 and 0.3) on three refined meshes.

The mesh is sized for 0.93 a_Hertz so the contact edge falls between surface vertices (the default sizing
puts a vertex exactly at a). Tolerances come from the meshes: norms must fall at order >= 1 per halving of
h0, point values are bounded by the converging norms, locations by the cell size h0.
"""

from functools import cache

import numpy as np
import pytest

from fem_check import HertzReference, solve_indentation
from validation.checks import SAFETY, richardson_estimate

E, R, P = 1.0, 1.0, 0.05
MESHES = (8, 16, 32)
#: Convergence order assumed for FE point values (P2 displacement, P1 multiplier at a square-root edge: the
#: conservative lower bound also used by validation/elastic.py).
FEM_ORDER = 1.0


@cache
def run(nu: float, n: int):
    hz = HertzReference(E, nu, R, P)
    return hz, solve_indentation(E, nu, R, P, cells_per_radius=n, mesh_radius=0.93 * hz.a)


def pressure_error(hz, res, r_max):
    inside = res.r_nodes <= r_max
    return float(np.max(np.abs(res.pressure[inside] - hz.pressure(res.r_nodes[inside]))) / hz.p0)


def axis_error(hz, res, key):
    ref = hz.axis_stresses(res.axis_depth)
    fe = res.axis_stress if key == "von_mises" else res.axis_components[key]
    return float(np.max(np.abs(fe - ref[key])) / hz.p0)


def assert_order(errors, order=1.0):
    """Each halving of h0 divides the error by at least 2**order."""
    e = np.asarray(errors)
    assert np.all(e[1:] <= e[:-1] / 2.0**order), e


@pytest.mark.parametrize("nu", [0.47, 0.3])
def test_norms_converge(nu):
    runs = [run(nu, n) for n in MESHES]
    assert_order([abs(res.approach / hz.approach - 1.0) for hz, res in runs])
    for key in ("rr", "zz", "von_mises"):
        assert_order([axis_error(hz, res, key) for hz, res in runs])
    # away from the edge (whose error depends on where a falls between vertices) the pressure converges
    assert_order([pressure_error(hz, res, 0.8 * hz.a) for hz, res in runs])


@pytest.mark.parametrize("nu", [0.47, 0.3])
def test_point_values_within_converging_norms(nu):
    for n in MESHES:
        hz, res = run(nu, n)
        vm, z_vm = hz.max_von_mises()
        h0 = res.params["h0"]
        # |max f - max g| <= sup |f - g| on the sampled axis
        # a bound from the converging norms, not a measurement: measured 0.19 x it; the depth within an
        # element h0 (a location on the mesh): measured 0.047 x
        assert abs(res.max_reduced_stress - vm) / hz.p0 <= axis_error(hz, res, "von_mises")
        assert abs(res.depth_of_max - z_vm) <= h0
        # On the finest mesh, the pressure peak and the stress maximum against SAFETY x the Richardson
        # estimate at the FE order 1 (validation/elastic.py), guarded by the coarser pair (three meshes; a
        # two-mesh estimate is pre-asymptotic at 16/a). Guards against the old bound |max lambda - p0| <=
        # max |lambda - p(r)|, true by construction (the nodal maximum sits at r = 0, where p = p0) and 5-9 %
        # wide because of the contact edge; the new one is 1.4e-3 (nu = 0.47) and 8.8e-4 (nu = 0.3).
        if n == MESHES[-1]:
            all_meshes = [run(nu, m)[1] for m in MESHES]
            # SAFETY x the estimate, not a measurement: measured 0.032 x (pressure) and 0.038 x (stress)
            est_p = richardson_estimate([r.max_pressure for r in all_meshes], FEM_ORDER) / hz.p0
            assert abs(res.max_pressure / hz.p0 - 1.0) <= SAFETY * est_p, (n, est_p)
            est_vm = richardson_estimate([r.max_reduced_stress for r in all_meshes], FEM_ORDER) / hz.p0
            assert abs(res.max_reduced_stress - vm) / hz.p0 <= SAFETY * est_vm, (n, est_vm)
        lo, hi = res.contact_radius_bracket
        assert lo < hz.a < hi and hi - lo <= 1.01 * h0
        assert abs(res.contact_radius - hz.a) <= 0.25 * h0
        assert res.force == pytest.approx(P, rel=1e-12)
        assert res.residual <= 1e-12


def test_target_accuracy_on_finest_ci_mesh():
    """physics.md §5: 0.5452 p0 at 0.5377 a (nu = 0.47), 0.6200 p0 at 0.4809 a (nu = 0.3); <= 1e-3 p0."""
    for nu, vm_ref, z_ref in ((0.47, 0.5452, 0.5377), (0.3, 0.6200, 0.4809)):
        hz, res = run(nu, MESHES[-1])
        # physics.md §5's target (1e-3 p0), a specification: measured 5.2e-5
        assert res.max_reduced_stress / hz.p0 == pytest.approx(vm_ref, abs=1e-3)
        assert res.depth_of_max / hz.a == pytest.approx(z_ref, abs=res.params["h0"] / hz.a)
        assert abs(res.max_pressure / hz.p0 - 1.0) <= 1.4e-4  # measured 2.8e-5


def test_candidate_zone_grows():
    hz = HertzReference(E, 0.47, R, P)
    res = solve_indentation(E, 0.47, R, P, cells_per_radius=16, mesh_radius=0.5 * hz.a)
    assert res.params["candidate_growths"] >= 1
    lo, hi = res.contact_radius_bracket
    assert lo <= hz.a <= hi
    assert res.force == pytest.approx(P, rel=1e-12)
    ref = run(0.47, 8)[1]  # 0.5 a / 16 is finer than 0.93 a / 8
    assert abs(res.max_pressure / hz.p0 - 1) <= abs(ref.max_pressure / hz.p0 - 1)


def test_exact_sphere_is_deeper_than_paraboloid():
    hz = HertzReference(E, 0.47, R, P)
    par, sph = (
        run(0.47, 16)[1],
        solve_indentation(E, 0.47, R, P, 16, mesh_radius=0.93 * hz.a, exact_sphere=True),
    )
    # f_sphere - f_parab = r^4 / (8 R^3) + ...: the sphere carries the load on a smaller, higher-pressure area
    assert sph.max_pressure > par.max_pressure and sph.contact_radius < par.contact_radius
    assert sph.max_pressure / par.max_pressure - 1 < (hz.a / R) ** 2


def test_bad_input_is_rejected():
    with pytest.raises(ValueError, match="nu"):
        solve_indentation(E, 0.6, R, P)
    with pytest.raises(ValueError, match="load"):
        solve_indentation(E, 0.3, R, -1.0)
    with pytest.raises(ValueError, match="exact_sphere"):
        solve_indentation(E, 0.3, R, 10.0, cells_per_radius=4, exact_sphere=True)


def test_axis_stresses_are_the_full_tensor_on_the_axis():
    """``axis_stresses``: all four components and the von Mises stress on r = 0. On the axis the shear
    rz vanishes and rr = tt (axisymmetry), zz = -p0 at the surface, and von Mises is the tensor's
    (recomputed from the components; to rounding, 1e-14 p0)."""
    hz = HertzReference(1.0, 0.3, 1.0, 0.05)
    z = np.linspace(0.0, 3.0 * hz.a, 31)
    s = hz.axis_stresses(z)
    assert set(s) == {"rr", "tt", "zz", "rz", "von_mises"}
    tol = 1e-14 * hz.p0
    assert np.abs(s["rz"]).max() < tol and np.abs(s["rr"] - s["tt"]).max() < tol
    assert abs(s["zz"][0] + hz.p0) < tol
    vm = np.sqrt(0.5 * ((s["rr"] - s["tt"]) ** 2 + (s["tt"] - s["zz"]) ** 2 + (s["zz"] - s["rr"]) ** 2)
                 + 3.0 * s["rz"] ** 2)
    assert np.abs(vm - s["von_mises"]).max() < tol


def test_profiles_cover_the_edge_and_five_radii_of_depth():
    """The multiplier profile is reported on the uniform-zone vertices (spacing h0 from the axis) up to four
    cells past the first open vertex, positive up to the last contact vertex and zero beyond it; the axis
    profile of the half-space runs from the surface to 5 a_Hertz (a = (3PR/4E*)^(1/3), here well inside
    half the truncation, 10 a)."""
    nu, n = 0.47, 6
    res = solve_indentation(E, nu, R, P, cells_per_radius=n)
    a = (3.0 * P * R * (1.0 - nu**2) / (4.0 * E)) ** (1.0 / 3.0)
    h0 = res.params["h0"]
    lo, hi = res.contact_radius_bracket
    assert res.params["candidate_nodes"] > len(res.r_nodes)  # the profile is cut, not the candidate zone
    assert np.allclose(res.r_nodes / h0, np.arange(len(res.r_nodes)), rtol=0, atol=1e-9)
    assert res.r_nodes[-1] == pytest.approx(hi + 4.0 * h0, rel=1e-12)
    assert np.all(res.pressure[res.r_nodes <= lo] > 0.0) and np.all(res.pressure[res.r_nodes >= hi] == 0.0)
    assert res.axis_depth[0] == 0.0 and res.axis_depth[-1] == pytest.approx(5.0 * a, rel=1e-12)


def test_gap_opening_radius_is_the_root_of_the_three_halves_power_gap():
    """For a gap opening exactly as k (r - a)^(3/2) the line through g^(2/3) at the first two nodes past
    the bracket is exact: the estimate is a to rounding. A gap that does not open between those nodes
    falls back to the bracket's midpoint."""
    from fem_check.solver import _gap_opening_radius

    a, h = 0.37, 0.05  # P2 surface nodes at h, vertices at 2h; bracket = (last contact, first open vertex)
    r = np.arange(0.0, 1.0 + h / 2, h)
    gap = 0.8 * np.clip(r - a, 0.0, None) ** 1.5
    assert _gap_opening_radius(r, gap, (0.3, 0.4)) == pytest.approx(a, rel=1e-12)
    flat = np.where(r < 0.4, 0.0, 1e-3)
    assert _gap_opening_radius(r, flat, (0.3, 0.4)) == pytest.approx(0.35, rel=1e-12)
