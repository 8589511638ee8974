"""FE indentation of an elastic layer on a rigid (bonded or frictionless) base against closed forms.

Reference values come from :mod:`fem_check.layer_reference` (derivations there): the layer compliance factor
``F(kt)`` (checked here against a direct solution of the plane-strain Navier equations), the thin-layer
limits (Winkler, incompressible lubrication) and the thick-layer expansion about Hertz. The FE side is P2
(P2/P1 for ``nu >= 0.49``) with a P1 contact multiplier; its point values converge at order >= 1 in the
cell size ``h0`` (the square-root contact edge), so FE errors are estimated from one mesh halving.

Meshes are sized for ``0.93 a`` so the contact edge falls between surface vertices.
"""

from functools import cache

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.special import ellipe, ellipk, j0, j1

from fem_check import HertzReference, solve_indentation
from fem_check.layer_reference import (
    compliance_factor,
    incompressible_bonded_contact,
    thick_layer_contact,
    winkler_contact,
)
from fem_check.post import sample
from validation.checks import ORDER_SLACK, SAFETY, richardson_estimate

E, R = 1.0, 1.0
#: Hertz contact radius of the standard load (length), ``a_H = 0.1 R``.
A_HERTZ = 0.1


def hertz_load(nu: float) -> float:
    """Load giving the Hertz contact radius ``A_HERTZ`` on the half-space."""
    return 4.0 * E / (1.0 - nu**2) * A_HERTZ**3 / (3.0 * R)


@cache
def layer(nu: float, t_over_a: float, base: str, n: int, extent: float = 8.0):
    P = hertz_load(nu)
    hz = HertzReference(E, nu, R, P)
    res = solve_indentation(
        E, nu, R, P, n, thickness=t_over_a * hz.a, base=base, mesh_radius=0.93 * hz.a, layer_extent=extent
    )
    return hz, res


def observed_order(values: list[float]) -> float:
    """Order from three values on meshes halved twice: ``log2(|q1 - q0| / |q2 - q1|)``."""
    q = np.asarray(values)
    return float(np.log2(abs(q[1] - q[0]) / abs(q[2] - q[1])))


# --- the compliance factor -------------------------------------------------------------------------------


def navier_factor(s: float, nu: float, base: str) -> float:
    """``F(s)`` from the plane-strain Navier equations for ``u_x = U(z) sin kx``, ``u_z = W(z) cos kx``
    integrated across the layer (``t = k = 1``) by the matrix exponential of the first-order system."""
    mu, lam = 1.0 / (2.0 * (1.0 + nu)), nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
    M = np.zeros((4, 4))  # state (U, W, U', W')
    M[0, 2] = M[1, 3] = 1.0
    M[2, 0], M[2, 3] = (lam + 2 * mu) * s**2 / mu, (lam + mu) * s / mu
    M[3, 1], M[3, 2] = mu * s**2 / (lam + 2 * mu), -(lam + mu) * s / (lam + 2 * mu)
    end = expm(M)  # z from 0 (top) to 1 (base), k = s
    top = [[lam * s, 0.0, 0.0, lam + 2 * mu], [0.0, -s, 1.0, 0.0]]  # sigma_zz = -1, sigma_xz = 0
    bottom = [end[0], end[1]] if base == "bonded" else [end[1], end[2]]  # U = W = 0 | W = U' = 0
    y0 = np.linalg.solve(np.array(top + bottom), np.array([-1.0, 0.0, 0.0, 0.0]))
    return float(y0[1] / (2.0 * (1.0 - nu**2) / s))


@pytest.mark.parametrize("base", ["bonded", "frictionless"])
@pytest.mark.parametrize("nu", [0.0, 0.3, 0.47])
def test_compliance_factor_solves_navier(nu, base):
    for s in (0.05, 0.5, 1.3, 3.0, 8.0):
        assert float(compliance_factor(s, nu, base)) == pytest.approx(navier_factor(s, nu, base), rel=1e-9)


def test_compliance_factor_limits():
    s = np.array([0.04, 0.02, 0.01])
    # thin: Winkler slopes (compressible bonded, frictionless) and the cubic of the incompressible bond; the
    # next terms are O(s^2), so the relative deviation falls by 4 per halving of s
    nu = 0.3
    for ratio in (
        compliance_factor(s, nu, "bonded") / (s * (1 - 2 * nu) / (2 * (1 - nu) ** 2)),
        compliance_factor(s, nu, "frictionless") / (s / 2),
        compliance_factor(s, 0.5, "bonded") / (2 * s**3 / 3),
    ):
        dev = np.abs(ratio - 1.0)
        assert np.all(dev[1:] <= dev[:-1] / 3.9) and dev[-1] < 1e-3, dev
    # thick: the half-space, with no overflow
    for base in ("bonded", "frictionless"):
        assert float(compliance_factor(1e3, 0.3, base)) == 1.0
        assert np.all(np.diff(compliance_factor(np.linspace(0.0, 8.0, 200), 0.3, base)) > 0.0)


# --- bad input --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"thickness": 0.0}, ("thickness", "0.0", "positive")),
        ({"thickness": -0.1}, ("thickness", "-0.1", "positive")),
        ({"thickness": float("nan")}, ("thickness", "nan", "positive")),
        ({"base": "bonded"}, ("base", "'bonded'", "thickness")),
        ({"thickness": 0.1, "base": "glued"}, ("base", "'glued'", "frictionless")),
        ({"thickness": 0.1, "cells_across": 1}, ("cells_across", "1", ">= 2")),
    ],
)
def test_bad_layer_input(kwargs, words):
    with pytest.raises(ValueError) as err:
        solve_indentation(E, 0.3, R, hertz_load(0.3), 8, **kwargs)
    for word in words:
        assert word in str(err.value)


# --- limits ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("base", ["bonded", "frictionless"])
def test_thick_layer_is_hertz_with_the_layer_correction(base):
    """t = 10 a: Hertz plus the thick-layer expansion (curvature and approach shifts, relative error
    O((a/t)^2) of the shifts), within the FE error estimated from the last mesh halving (order >= 1)."""
    nu = 0.3
    runs = [layer(nu, 10.0, base, n) for n in (16, 32)]
    hz, res = runs[-1]
    ref = thick_layer_contact(E, nu, R, hz.P, 10.0 * hz.a, base)
    shift_error = 1e-2 * max(abs(ref.approach / hz.approach - 1.0), ref.delta)  # (a/t)^2 of the shifts
    for key, exact in (("max_pressure", ref.p0), ("contact_radius", ref.a), ("approach", ref.approach)):
        fe = getattr(res, key)
        fe_error = abs(fe - getattr(runs[-2][1], key))  # order >= 1: the error is below one halving's change
        assert abs(fe - exact) <= fe_error + abs(exact) * shift_error, (key, fe, exact, fe_error)
    # the layer matters: the approach differs from Hertz by far more than the FE error
    assert abs(res.approach / hz.approach - 1.0) > 20 * abs(res.approach / runs[-2][1].approach - 1.0)


@pytest.mark.parametrize("base", ["bonded", "frictionless"])
def test_thick_layer_stresses_tend_to_huber(base):
    """The base perturbs the stresses near the contact by a field varying on the scale t with stresses
    ~ P / t^2, i.e. O((a/t)^2) p0: over t/a = 10, 20, 40 (the same cells near the contact, so the FE error
    cancels in the differences) the von Mises maximum changes at order 2 in a/t, and its extrapolation to
    t -> inf matches Huber's maximum within the FE error at t/a = 40 (SAFETY x the three-mesh Richardson
    estimate at order 1, as for the half-space)."""
    nu = 0.3
    runs = [layer(nu, ratio, base, 16) for ratio in (10.0, 20.0, 40.0)]
    hz = runs[0][0]
    vm, z_vm = hz.max_von_mises()
    assert len({res.params["h0"] for _, res in runs}) == 1
    values = [res.max_reduced_stress for _, res in runs]
    order = observed_order(values)
    print(f"{base}: von Mises maximum vs a/t, observed order {order:.2f}")
    assert order >= 2.0 - ORDER_SLACK, values
    limit = values[-1] - (values[-2] - values[-1]) / 3.0  # Richardson at order 2
    meshes = [layer(nu, 40.0, base, n)[1].max_reduced_stress for n in (8, 16, 32)]
    fe_error = SAFETY * richardson_estimate(meshes, 1.0)
    assert abs(limit - vm) <= fe_error, (limit, vm, fe_error)
    for _, res in runs:
        # within an element h0 (a location on the mesh, not a converging error): measured 0.013 x
        assert abs(res.depth_of_max - z_vm) <= res.params["h0"]


def extrapolate_to_zero(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Value at ``x = 0`` of the quadratic through three points and the sum of |Lagrange weights| there."""
    w = np.array([np.prod([-x[j] / (x[i] - x[j]) for j in range(3) if j != i]) for i in range(3)])
    return float(w @ y), float(np.sum(np.abs(w)))


THIN = np.array([0.1, 0.05, 0.025])  # t / a of the thin-layer closed form


def thin_runs(model: str, nu: float, n: int, across: int):
    out = []
    for ratio in THIN:
        t = ratio * A_HERTZ
        if model == "incompressible":
            base = "bonded"
            ref = incompressible_bonded_contact(E, R, 1.0, t)
            ref = incompressible_bonded_contact(E, R, (A_HERTZ / ref.a) ** 6, t)  # contact radius A_HERTZ
        else:
            base = model
            ref = winkler_contact(E, nu, R, 1.0, t, base)
            ref = winkler_contact(E, nu, R, (A_HERTZ / ref.a) ** 4, t, base)
        res = solve_indentation(
            E, nu, R, ref.load, n, thickness=t, base=base, mesh_radius=0.93 * ref.a, cells_across=across
        )
        out.append((ref, res))
    return out


@pytest.mark.parametrize(
    ("model", "nu"), [("incompressible", 0.5), ("bonded", 0.3), ("frictionless", 0.3), ("frictionless", 0.5)]
)
def test_thin_layer_limit(model, nu):
    """t << a: the FE tends to the thin-layer closed form as t/a -> 0.

    The closed form's error is a series in t/a starting at O(t/a) (the contact edge); the quadratic in t/a
    through t/a = 0.1, 0.05, 0.025 extrapolates it to 0 up to O((t/a)^3), so the extrapolated FE-minus-
    closed-form difference must vanish within the FE error propagated by the extrapolation weights (the FE
    error at each thickness bounded by its change under one mesh halving, order >= 1). A wrong limit would
    leave a constant that no extrapolation removes. The mesh follows the thickness (four cells across).
    """
    fine = thin_runs(model, nu, 16, 4)
    coarse = thin_runs(model, nu, 8, 2)
    for key, attr in (("max_pressure", "p0"), ("contact_radius", "a"), ("approach", "approach")):
        err = np.array([getattr(res, key) / getattr(ref, attr) - 1.0 for ref, res in fine])
        fe = np.array(
            [
                abs(getattr(f, key) - getattr(c, key)) / getattr(r, attr)
                for (r, f), (_, c) in zip(fine, coarse, strict=True)
            ]
        )
        limit, weights = extrapolate_to_zero(THIN, err)
        assert abs(limit) <= weights * fe.max(), (key, err, limit, fe)
    # the pressure profile inside the contact approaches the closed form's shape as the layer thins
    dev = []
    for ref, res in fine:
        inside = res.r_nodes <= 0.8 * ref.a
        dev.append(np.max(np.abs(res.pressure[inside] - ref.pressure(res.r_nodes[inside]))) / ref.p0)
    assert dev[-1] < dev[0], dev  # a trend, not a tolerance: measured dev[-1] = 0.063 x dev[0]


# --- truncation, convergence, boundary conditions -----------------------------------------------------------

KEYS = ("max_pressure", "contact_radius", "approach", "max_reduced_stress", "depth_of_max")


@pytest.mark.parametrize("base", ["bonded", "frictionless"])
@pytest.mark.parametrize("ratio", [1.0, 10.0])
def test_outer_radius_doubling_below_discretisation_error(ratio, base):
    """R_out = 8 max(a, t) -> 16 max(a, t) changes every result by less than a tenth of what one mesh
    halving does: what the outer boundary truncates decays exponentially in R_out / t (the frictionless
    base's algebraic membrane mode is carried exactly by its Robin condition)."""
    nu = 0.47
    base_run = layer(nu, ratio, base, 8)[1]
    big = layer(nu, ratio, base, 8, extent=16.0)[1]
    fine = layer(nu, ratio, base, 16)[1]
    assert big.params["domain_size"] >= 2 * base_run.params["domain_size"] - 1e-12
    for key in KEYS:
        trunc = abs(getattr(big, key) - getattr(base_run, key))
        disc = abs(getattr(fine, key) - getattr(base_run, key))
        assert trunc < 0.1 * disc, (key, trunc, disc)


def check_convergence(nu: float, base: str) -> None:
    """t = a on three meshes (h0 halved twice, 16 to 64 cells per radius: at 8 the contact edge is still
    pre-asymptotic): the peak pressure, approach and stress maximum converge at an observed order >= 1
    (P2 displacements, P1 multiplier at the square-root contact edge)."""
    runs = [layer(nu, 1.0, base, n)[1] for n in (16, 32, 64)]
    for key in ("max_pressure", "approach", "max_reduced_stress"):
        values = [getattr(r, key) for r in runs]
        order = observed_order(values)
        print(f"nu={nu} {base} t=a {key}: {values}, observed order {order:.2f}")
        assert order >= 1.0, (key, values)
    for r in runs:
        assert r.force == pytest.approx(r.params["load"], rel=1e-12)
        assert r.residual <= 1e-12


def test_convergence_under_refinement():
    check_convergence(0.3, "bonded")


@pytest.mark.slow
@pytest.mark.parametrize("base", ["bonded", "frictionless"])
def test_convergence_under_refinement_nearly_incompressible(base):
    check_convergence(0.4999, base)


@pytest.mark.parametrize("base", ["bonded", "frictionless"])
def test_base_and_free_surface_conditions(base):
    """The base condition holds exactly (it is imposed), the natural conditions (no shear on a frictionless
    base; no traction on the free surface outside the contact) converge to zero under refinement. Sampled
    where the cells are h0 (within 1.25 a_H of the axis top; farther out the graded cells do not shrink)."""
    nu, ratio = 0.3, 1.0
    runs = [layer(nu, ratio, base, n) for n in (8, 16, 32)]
    shear_base, traction_top = [], []
    for hz, res in runs:
        f, t = res.field, ratio * hz.a
        at_base = np.abs(f.points[1] + t) < 1e-12 * t
        assert np.all(f.displacement[1, at_base] == 0.0)
        if base == "bonded":
            assert np.all(f.displacement[0, at_base] == 0.0)
        else:
            assert np.max(np.abs(f.displacement[0, at_base])) > 0.0  # the base slides
        r = np.linspace(0.0, 0.7 * hz.a, 40)
        s_base = sample(f, r, np.full_like(r, t))
        r_out = np.linspace(1.05 * hz.a, 1.2 * hz.a, 20)
        s_top = sample(f, r_out, np.zeros_like(r_out))
        shear_base.append(np.max(np.abs(s_base["rz"])) / hz.p0)
        traction_top.append(max(np.max(np.abs(s_top["zz"])), np.max(np.abs(s_top["rz"]))) / hz.p0)
    assert traction_top[-1] < traction_top[0] / 2.0 and traction_top[-1] < 1e-2, traction_top
    if base == "frictionless":
        assert shear_base[-1] < shear_base[0] / 2.0 and shear_base[-1] < 1e-2, shear_base
    else:  # the bond carries shear, comparable to the contact pressure
        assert shear_base[-1] > 0.05, shear_base


def test_frictionless_base_more_compliant_and_both_tend_to_halfspace():
    """At equal load the frictionless base gives a larger approach and contact radius and a lower peak
    pressure than the bonded one; both approach Hertz monotonically as t grows."""
    nu = 0.3
    ratios = (0.5, 1.0, 2.0, 5.0, 10.0)
    dev = {}
    for base in ("bonded", "frictionless"):
        runs = [layer(nu, q, base, 8) for q in ratios]
        hz = runs[0][0]
        dev[base] = np.array([1.0 - res.approach / hz.approach for _, res in runs])
    for q in ratios:
        _, b = layer(nu, q, "bonded", 8)
        _, f = layer(nu, q, "frictionless", 8)
        assert (
            f.approach > b.approach
            and f.contact_radius > b.contact_radius
            and f.max_pressure < b.max_pressure
        )
    for base, d in dev.items():
        assert np.all(d > 0.0) and np.all(np.diff(d) < 0.0), (base, d)


# --- the layer's elastic response against the exact layer solution (Hankel transform) ----------------------


def disc_displacement(r: np.ndarray, c: np.ndarray, nu: float) -> np.ndarray:
    """Half-space surface displacement at radii ``r`` of unit pressure on discs of radii ``c`` (matrix
    ``len(r) x len(c)``), Johnson eq. 3.29 with complete elliptic integrals of parameter ``m``."""
    r, c = np.asarray(r, dtype=float)[:, None], np.asarray(c, dtype=float)[None, :]
    f = 4.0 * (1.0 - nu**2) / (np.pi * E)
    inside = r <= c
    m_in = np.where(inside, (r / c) ** 2, 0.0)
    m_out = np.where(inside, 0.0, (c / np.where(inside, 1.0, r)) ** 2)
    return np.where(inside, f * c * ellipe(m_in), f * r * (ellipe(m_out) - (1.0 - m_out) * ellipk(m_out)))


def layer_displacement(r, r_nodes, p_nodes, nu, t, base, rings=1500, knodes=600):
    """Exact surface displacement of the layer under the piecewise-linear pressure ``p_nodes``: rings of
    constant pressure (midpoint values) on the half-space (closed form) plus the layer's correction
    ``int (2(1-nu^2)/E) (F(kt) - 1) p_hat(k) J0(kr) dk``, whose integrand decays like exp(-2kt):
    Gauss-Legendre on [0, 40/t]."""
    edges = np.linspace(0.0, r_nodes[-1], rings + 1)
    p = np.interp(0.5 * (edges[1:] + edges[:-1]), r_nodes, p_nodes)
    outer = disc_displacement(r, edges[1:], nu)
    inner = np.hstack([np.zeros((len(r), 1)), outer[:, :-1]])
    half_space = (outer - inner) @ p
    x, wq = np.polynomial.legendre.leggauss(knodes)
    k, wq = 20.0 / t * (x + 1.0), 20.0 / t * wq
    ring_moment = edges[None, 1:] * j1(np.outer(k, edges[1:])) - edges[None, :-1] * j1(
        np.outer(k, edges[:-1])
    )
    p_hat = (ring_moment @ p) / k
    g = 2.0 * (1.0 - nu**2) / E * (compliance_factor(k * t, nu, base) - 1.0) * p_hat * wq
    return half_space + j0(np.outer(r, k)) @ g


@pytest.mark.parametrize(
    ("nu", "ratio", "base"),
    [
        (0.3, 1.0, "bonded"),
        (0.3, 1.0, "frictionless"),
        pytest.param(0.4999, 1.0, "bonded", marks=pytest.mark.slow),
        pytest.param(0.4999, 0.5, "frictionless", marks=pytest.mark.slow),
    ],
)
def test_surface_displacement_matches_exact_layer_solution(nu, ratio, base):
    """The FE loads the layer with exactly the P1 traction of its multiplier; the exact layer solution for
    that traction (half-space closed form plus the compliance factor F, an independent method) must match
    the FE surface displacement over 0 <= r <= 2 a_H, with an error falling under refinement (order >= 1
    less the slack on the last halving; at 8 cells per radius the contact edge is pre-asymptotic)."""
    errors = []
    for n in (8, 16, 32):
        hz, res = layer(nu, ratio, base, n)
        keep = res.surface_r <= 2.0 * hz.a
        exact = layer_displacement(res.surface_r[keep], res.r_nodes, res.pressure, nu, ratio * hz.a, base)
        errors.append(float(np.max(np.abs(res.surface_uz[keep] - exact)) / hz.approach))
    print(f"nu={nu} t/a={ratio} {base}: max |u_z - exact| / D_H = {errors}")
    assert errors[1] / errors[2] >= 2.0 ** (1.0 - ORDER_SLACK) and errors[2] < errors[0], errors


def test_frictionless_base_depends_on_nu_only_through_the_plane_strain_modulus():
    """F_f does not depend on nu, so the frictionless-base compliance is (1 - nu^2)/E times a function of kt:
    normalised by Hertz (same E*), pressure, contact radius and approach are the same for every nu (here the
    displacement element at 0.3 against the mixed one at 0.4999) within the FE error of one mesh halving."""
    out = {}
    for nu in (0.3, 0.4999):
        runs = [layer(nu, 1.0, "frictionless", n) for n in (8, 16)]
        hz = runs[0][0]
        out[nu] = [
            np.array([r.max_pressure / hz.p0, r.contact_radius / hz.a, r.approach / hz.approach])
            for _, r in runs
        ]
    fe_error = np.maximum(*(np.abs(v[1] - v[0]) for v in out.values()))
    assert np.all(np.abs(out[0.3][1] - out[0.4999][1]) <= fe_error), (out, fe_error)


def test_layer_mesh_names_the_bad_argument():
    """Each refused argument of ``layer_mesh`` is named with its value; the outer radius must clear the
    uniform zone, 2 x uniform_radii contact radii (2.5 a by default)."""
    from fem_check.layer_mesh import layer_mesh

    with pytest.raises(ValueError, match=r"cells_across must be an integer >= 1, got 0"):
        layer_mesh(0.1, 1.0, 8, cells_across=0)
    with pytest.raises(ValueError, match=r"cells_per_radius must be an integer >= 1, got 2.5"):
        layer_mesh(0.1, 1.0, 2.5)
    with pytest.raises(ValueError, match=r"thickness must be positive and finite, got -1"):
        layer_mesh(0.1, -1.0, 8)
    with pytest.raises(ValueError, match=r"must exceed 2\.5 a, got extent 2\.0"):
        layer_mesh(1.0, 1.0, 8, extent=2.0)


def test_layer_mesh_covers_exactly_the_layer():
    """The mesh is the rectangle [0, R_out] x [-t, 0] (surface at y = 0, base at y = -t), R_out = the
    returned size >= extent max(a, t): its vertices span exactly that box and its cells tile its area."""
    from fem_check.layer_mesh import layer_mesh

    a, t, extent = 1.0, 0.5, 3.0
    lm = layer_mesh(a, t, 2, cells_across=2, extent=extent)
    p = lm.mesh.p
    assert (p[0].min(), p[1].min(), p[1].max()) == (0.0, -t, 0.0)
    assert p[0].max() == pytest.approx(lm.size, rel=1e-12) and lm.size >= extent * max(a, t)
    corners = p[:, lm.mesh.t]
    area = 0.5 * np.abs((corners[0, 1] - corners[0, 0]) * (corners[1, 2] - corners[1, 0])
                        - (corners[0, 2] - corners[0, 0]) * (corners[1, 1] - corners[1, 0]))
    assert area.sum() == pytest.approx(lm.size * t, rel=1e-12)


def test_saddle_factors_use_the_symmetric_fill_reducing_ordering(monkeypatch):
    """The P2/P1 layer matrix (nu = 0.5, t = a, 16 elements per radius, 8 across) is factorised without
    the pivoted fallback, solves to rounding, and the symmetric minimum-degree ordering keeps its factors
    well below the fill of the column ordering: measured 0.70 x here, 0.60 x at 24 elements per radius
    (the gap grows with the mesh, which is what makes the ~70k-unknown layer fast); asserted 0.85 x."""
    import scipy.sparse as sp
    from scipy.sparse.linalg import splu

    import fem_check.layer_model as layer_model
    from fem_check.layer_mesh import layer_mesh

    def no_fallback(*args, **kwargs):
        raise AssertionError("the pivoted factorisation was used")

    lm = layer_mesh(0.3, 0.3, 16, 8, 8.0)
    disc = layer_model.discretise_layer(lm, 1.0, 0.5, True, "bonded", 2)
    A = sp.csc_matrix(disc.K[disc.free][:, disc.free])
    monkeypatch.setattr(layer_model, "factorise", no_fallback)
    lu = layer_model.factorise_saddle(A)
    b = np.cos(np.arange(A.shape[0]))
    assert np.linalg.norm(A @ lu.solve(b) - b) <= 1e-10 * np.linalg.norm(b)
    column = splu(A, permc_spec="COLAMD", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    assert lu.nnz < 0.85 * column.nnz, (lu.nnz, column.nnz)
