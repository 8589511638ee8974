"""Boussinesq field of the cell-averaged Hertz pressure against the closed-form Hertz field (physics.md §5).

The pressure is the exact cell average of ``p0 sqrt(1 - r^2/a^2)`` on ``n x n`` cells over
``[-1.2 a, 1.2 a]^2`` (:func:`bem.reference.hertz_stress.hertz_patch`); the discretisation error is then
O(h^2).
Tolerances on tabulated values combine the table's rounding (half a unit of its last digit) with a
Richardson estimate of the discretisation error from two grids.
"""

import numpy as np
import pytest

from bem.reference.hertz_stress import hertz_cylindrical, hertz_patch, hertz_stress
from bem.stress import (
    principal_stresses,
    reduced_stress_profile,
    stress_at_points,
    stress_on_plane,
    surface_edge_tension,
    von_mises,
)

EPS = np.finfo(float).eps
# physics.md §5: (nu, max von Mises / p0, its depth / a), four digits
TABLE = [(0.3, 0.6200, 0.4809), (0.47, 0.5452, 0.5377), (0.5, 0.5327, 0.5479)]


def order(hs, errs):
    """Least-squares slope of log(err) against log(h)."""
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0])


# --- the closed form itself ----------------------------------------------------------------------------
def _textbook(r, z, a, nu):
    u = 0.5 * ((r**2 + z**2 - a**2) + np.sqrt((r**2 + z**2 - a**2) ** 2 + 4 * a**2 * z**2))
    su = np.sqrt(u)
    t = z / su
    sr = ((1 - 2 * nu) / 3 * a**2 / r**2 * (1 - t**3) + t**3 * a**2 * u / (u**2 + a**2 * z**2)
          + t * ((1 - nu) * u / (a**2 + u) + (1 + nu) * su / a * np.arctan(a / su) - 2))
    st = (-(1 - 2 * nu) / 3 * a**2 / r**2 * (1 - t**3)
          - t * (2 * nu + (1 - nu) * u / (a**2 + u) - (1 + nu) * su / a * np.arctan(a / su)))
    sz = -(t**3) * a**2 * u / (u**2 + a**2 * z**2)
    trz = -(r * z**2 / (u**2 + a**2 * z**2)) * a**2 * su / (a**2 + u)
    return np.stack([sr, st, sz, trz], -1)


def test_hertz_closed_form_off_axis_matches_textbook():
    rng = np.random.default_rng(0)
    r, z = rng.uniform(0.3, 3, 2000), rng.uniform(0.1, 3, 2000)
    assert np.abs(hertz_cylindrical(r, z, 1.0, 1.0, 0.3) - _textbook(r, z, 1.0, 0.3)).max() < 1e-13


def test_hertz_closed_form_axis_surface_and_continuity():
    nu = 0.47
    z = np.linspace(0.0, 5.0, 501)
    s = hertz_cylindrical(0 * z, z, 1.0, 1.0, nu)
    with np.errstate(divide="ignore", invalid="ignore"):
        sr = -((1 + nu) * (1 - np.where(z > 0, z * np.arctan(1 / z), 0.0)) - 0.5 / (1 + z**2))
    assert np.abs(s[:, 2] + 1 / (1 + z**2)).max() < 4 * EPS
    assert np.abs(s[:, 0] - sr).max() < 8 * EPS and np.abs(s[:, 1] - sr).max() < 8 * EPS
    # approaching the axis: continuous to rounding (the textbook form loses all digits here)
    r = np.array([1e-12, 1e-8, 1e-6])
    near = hertz_cylindrical(r, 0.5 + 0 * r, 1.0, 1.0, nu)
    ax = hertz_cylindrical(0.0, 0.5, 1.0, 1.0, nu)
    assert np.abs(near[:, :3] - ax[:3]).max() < 1e-11
    assert np.abs(near[:, 3] / r - near[0, 3] / r[0]).max() < 1.2e-13  # tau_rz ~ r on the axis: 2.6e-14
    # surface: sigma_z = -p inside, radial tension (1 - 2 nu)/3 (a/r)^2 outside and at the edge
    rs = np.array([0.0, 0.5, 1.0, 1.5])
    su = hertz_cylindrical(rs, 0 * rs, 1.0, 1.0, nu)
    assert np.abs(su[:, 2] + np.sqrt(np.clip(1 - rs**2, 0, None))).max() < 4 * EPS
    assert su[2, 0] == pytest.approx((1 - 2 * nu) / 3, abs=4 * EPS)
    assert su[3, 0] == pytest.approx((1 - 2 * nu) / 3 / 1.5**2, abs=4 * EPS)


@pytest.mark.parametrize(("nu", "vm", "depth"), TABLE)
def test_hertz_closed_form_table(nu, vm, depth):
    from scipy.optimize import minimize_scalar

    def f(z):
        return -von_mises(hertz_stress(np.array([[0.0, 0.0, z]]), 1.0, 1.0, nu))[0]

    res = minimize_scalar(f, bounds=(0.3, 0.8), method="bounded", options={"xatol": 1e-9})
    assert -res.fun == pytest.approx(vm, abs=5e-5)
    assert res.x == pytest.approx(depth, abs=5e-5)


# --- BEM (cell-averaged pressure) against the closed form ----------------------------------------------
PROBES = np.array([
    [0.0, 0.0, 0.5],    # axis, near the maximum
    [0.3, 0.2, 0.3],    # off axis
    [0.05, 0.0, 0.1],   # near the surface
    [1.0, 0.0, 0.1],    # below the contact edge
    [0.9, 0.3, 0.2],    # near the edge, off the plane y = 0
    [1.5, 0.0, 0.5],    # outside the contact
    [0.2, 0.1, 3.0],    # deep
])


def test_bem_converges_to_hertz_at_second_order():
    nu = 0.47
    ex = hertz_stress(PROBES, 1.0, 1.0, nu)
    grids = [64, 128, 256]  # h <= 0.0375 a: below the shallowest probe depth (asymptotic regime)
    errs = np.array([np.abs(stress_at_points(hertz_patch(1.0, 1.0, n), nu, PROBES) - ex).max(axis=1)
                     for n in grids])
    hs = 2.4 / np.array(grids)
    orders = np.array([order(hs, errs[:, k]) for k in range(len(PROBES))])
    # midpoint-type error of the piecewise-constant cell averages: O(h^2); the cells cut by the contact
    # edge add an irregular O(h^2.5) part that scatters the fitted order near the edge
    assert np.all(orders > 1.8), orders
    assert np.all(orders < 2.3), orders


@pytest.mark.parametrize(("nu", "vm", "depth"), TABLE)
def test_bem_max_von_mises_and_depth(nu, vm, depth):
    depths = np.linspace(depth - 0.02, depth + 0.02, 41)  # spacing 1e-3 a
    vals = []
    for n in (64, 128):
        prof = reduced_stress_profile(hertz_patch(1.0, 1.0, n), nu, depths)
        vals.append(prof.peak_stress)
        assert abs(prof.peak_x) < 1e-12  # on the axis (symmetric grid: the refinement finds x = 0)
        # table rounding + half the spacing (a location on the samples); measured 0.0
        assert prof.peak_depth == pytest.approx(depth, abs=5e-5 + 0.5e-3)
    rich = (4 * vals[1] - vals[0]) / 3
    assert abs(vals[1] - vm) < 5e-5 + abs(vals[1] - vals[0])  # order >= 1 bound on the error at n = 128
    # the value at the sampled depth is below the true maximum by <= (curvature ~ 1) * (0.5e-3)^2
    assert abs(rich - vm) < 5e-5 + 1e-6


def test_near_surface_maximum_sits_at_the_contact_edge():
    nu, z = 0.47, 0.05
    prof = {n: reduced_stress_profile(hertz_patch(1.0, 1.0, n), nu, np.array([z])) for n in (128, 256)}
    xs = np.linspace(0.0, 1.5, 30001)
    vm = von_mises(hertz_stress(np.column_stack([xs, 0 * xs, z + 0 * xs]), 1.0, 1.0, nu))
    x_ex, v_ex = xs[np.argmax(vm)], vm.max()
    assert 0.9 < x_ex < 1.0  # the exact field: the near-surface maximum is at the edge, not on the axis
    assert vm[0] < 0.7 * v_ex
    for n, p in prof.items():
        # a location on the sampled line: within a cell is the claim (the error jumps with n, it does not
        # converge smoothly); measured 2.3e-3 at the worst of n = 128, 256
        assert abs(abs(p.x_of_max[0]) - x_ex) < 2.4 / n  # within a cell of the exact location
    diff = abs(prof[256].sigma_max[0] - prof[128].sigma_max[0])
    assert abs(prof[256].sigma_max[0] - v_ex) < diff


def test_far_field_decays_like_inverse_square():
    nu = 0.47
    prof = reduced_stress_profile(hertz_patch(1.0, 1.0, 64), nu, np.array([10.0, 20.0, 40.0]))
    q = prof.sigma_max * prof.depth**2  # -> (3/2 - (1 + nu)/3) = 1.01 (physics.md §5), p0 = a = 1
    dev = np.abs(q - (1.5 - (1 + nu) / 3))
    assert dev[-1] < 1e-3
    assert np.all(dev[1:] < dev[:-1] / 3)  # the correction falls like (a/z)^2: factor 4 per doubling
    assert np.all(np.abs(prof.x_of_max) < 2.4 / 64)  # on the axis


def test_surface_edge_tension_converges_to_hertz():
    nu = 0.47
    grids = [64, 128, 256]
    st = [surface_edge_tension(hertz_patch(1.0, 1.0, n), nu) for n in grids]
    exact = (1 - 2 * nu) / 3
    errs = np.array([abs(s.value - exact) for s in st])
    for s, n in zip(st, grids, strict=True):
        assert abs(np.hypot(s.x, s.y) - 1.0) < 2.4 / n  # at the contact edge, within a cell
    # the maximum sits at the cell centre nearest the edge: O(h)
    assert order(2.4 / np.array(grids), errs) > 0.9
    rich = 2 * st[-1].value - st[-2].value
    assert abs(rich - exact) < errs[-1]  # a claim, not a tolerance: measured 0.039 x


def test_equilibrium_on_a_deep_plane():
    nu, z = 0.47, 2.0
    patch = hertz_patch(1.0, 1.0, 32)
    x, y, s = stress_on_plane(patch, nu, z, margin=160)
    h = patch.h
    # exact share of each cell's load (as a point load at its centre) inside the finite square at depth z:
    # iint 3 z^3/(2 pi rho^5) = corner sum of
    #   [z XY (rho^2 + z^2)/(rho (X^2+z^2)(Y^2+z^2)) + atan(XY/(z rho))]/(2 pi)
    xl, xu, yl, yu = x[0] - h / 2, x[-1] + h / 2, y[0] - h / 2, y[-1] + h / 2
    X, Y = np.meshgrid(patch.x, patch.y, indexing="ij")

    def prim(u, v):
        r = np.sqrt(u * u + v * v + z * z)
        return (z * u * v * (r * r + z * z) / (r * (u * u + z * z) * (v * v + z * z))
                + np.arctan(u * v / (z * r))) / (2 * np.pi)

    share = prim(xu - X, yu - Y) - prim(xl - X, yu - Y) - prim(xu - X, yl - Y) + prim(xl - X, yl - Y)
    inside = float((patch.p * share).sum() * h * h)
    total = float(s[..., 2].sum() * h * h)
    assert inside < 0.999 * patch.load  # the tail matters at this box size: the test is not trivial
    # midpoint rule of a field smooth on the scale z = 2a >> h: spectrally accurate; the point-load
    # share differs from the cell share by O(h^2 d2(share)) ~ (h/box)^2 tail ~ 1e-9
    # the estimate above bounds it; measured 0.0 on this grid (the two sums agree to the last bit)
    assert total == pytest.approx(-inside, rel=1e-8)


def test_symmetric_pressure_gives_symmetric_field():
    nu = 0.3
    patch = hertz_patch(1.0, 1.0, 48)
    _, _, s = stress_on_plane(patch, nu, 0.4, margin=4)
    flip = s[::-1]
    sign = np.array([1, 1, 1, -1, 1, -1])  # x -> -x: xy and zx change sign
    tol = 16 * EPS * patch.p.size  # rounding of sums over all cells of O(p0) terms
    assert np.abs(flip - s * sign).max() < tol
    assert np.abs(s.transpose(1, 0, 2)[..., [1, 0, 2, 3, 5, 4]] - s).max() < tol  # x <-> y


def test_asymmetric_pressure_gives_asymmetric_field():
    """A Hertz-like pressure leaning to +x (the viscoelastic trend at the leading edge) moves the maximum
    to +x. (The full viscoelastic check needs bem.solver.contact and is not part of this module.)"""
    nu = 0.47
    patch = hertz_patch(1.0, 1.0, 64)
    lean = patch.p * (1.0 + 0.5 * patch.x)[:, None]
    from bem.grid import PressurePatch

    skew = PressurePatch(patch.x0, patch.y0, patch.h, lean)
    prof = reduced_stress_profile(skew, nu, np.linspace(0.3, 0.7, 21))
    assert prof.peak_x > 2 * patch.h
    x = np.array([0.3, 0.6])
    pts = np.array([[v, 0.0, 0.4] for v in (*x, *(-x))])
    vm = von_mises(stress_at_points(skew, nu, pts))
    assert np.all(vm[:2] > vm[2:] + 1e-3)


def test_principal_and_von_mises_consistent():
    rng = np.random.default_rng(2)
    s = rng.normal(size=(200, 6))
    p = principal_stresses(s)
    assert np.all(np.diff(p, axis=1) <= 0)
    vm_p = np.sqrt(0.5 * ((p[:, 0] - p[:, 1]) ** 2 + (p[:, 1] - p[:, 2]) ** 2 + (p[:, 2] - p[:, 0]) ** 2))
    assert np.abs(vm_p - von_mises(s)).max() < 64 * EPS * np.abs(s).max()
    assert np.abs(p.sum(axis=1) - s[:, :3].sum(axis=1)).max() < 64 * EPS * np.abs(s).max()


def test_hertz_patch_point_values_at_the_cell_centres():
    """``hertz_patch(average=False)``: p0 sqrt(1 - r^2/a^2) at each cell centre (recomputed from the
    grid; to rounding, 1e-14 p0), on the same grid as the cell averages, none outside the contact."""
    a, p0, n = 0.5, 2.0, 24
    pt = hertz_patch(a, p0, n, average=False)
    av = hertz_patch(a, p0, n)
    assert pt.p.shape == av.p.shape == (n, n)
    assert abs(pt.x0 - av.x0) < 1e-15 and abs(pt.h - av.h) < 1e-15 and abs(pt.h - 2.4 * a / n) < 1e-15
    x = pt.x0 + pt.h * np.arange(n)
    X, Y = np.meshgrid(x, x, indexing="ij")
    exact = p0 * np.sqrt(np.maximum(1.0 - (X**2 + Y**2) / a**2, 0.0))
    assert np.abs(pt.p - exact).max() < 1e-14 * p0
    assert np.all(pt.p[np.hypot(X, Y) >= a] <= 0.0) and pt.p.max() <= p0
