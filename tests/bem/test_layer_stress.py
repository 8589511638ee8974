"""Stress field of a layer on a rigid base (bem.layer.stress): boundary conditions to rounding, Navier's
equations and Hooke's law by finite differences in depth, the surface compliance, equilibrium, and the
half-space Hertz field for a thick layer."""

from __future__ import annotations

import numpy as np
import pytest

from bem.layer.compliance import compliance_factor
from bem.layer.stress import layer_mode_fields, layer_stress_on_grid, layer_von_mises
from bem.reference.hertz_stress import hertz_patch, hertz_stress
from bem.stress.derived import von_mises

EPS = np.finfo(float).eps
KT = np.array([0.05, 0.3, 1.0, 2.0, 5.0, 20.0, 100.0, 400.0, 2000.0])


@pytest.mark.parametrize("base", ["bonded", "frictionless"])
@pytest.mark.parametrize("nu", [0.0, 0.3, 0.5])
def test_boundary_conditions_to_rounding(base: str, nu: float) -> None:
    top = layer_mode_fields(KT, 0.0, nu, base)
    bot = layer_mode_fields(KT, 1.0, nu, base)
    # conditioning of the 4 x 4 solve grows like (kt)^-3 for thin layers
    tol = 20 * EPS * (1.0 + KT**-3)
    assert np.all(np.abs(top["szz"] + 1.0) <= tol) and np.all(np.abs(top["txiz"]) <= tol)
    assert np.all(np.abs(bot["Euz"]) <= tol)
    if base == "bonded":
        assert np.all(np.abs(bot["Euxi"]) <= tol)
    else:
        assert np.all(np.abs(bot["txiz"]) <= tol)
    # the surface displacement is the closed-form compliance (an independent formula)
    F = compliance_factor(KT, nu, base)
    np.testing.assert_allclose(top["Euz"].real / (2 * (1 - nu**2)), F, rtol=20 * EPS * (1 + KT**-3).max())


@pytest.mark.parametrize("base", ["bonded", "frictionless"])
@pytest.mark.parametrize("nu", [0.2, 0.45])
def test_navier_and_hooke_by_finite_differences(base: str, nu: float) -> None:
    """Mode e^{i xi} (k = 1): i s_xixi + d_z t_xiz = 0, i t_xiz + d_z s_zz = 0, and Hooke's law for s_zz and
    t_xiz from E u, checked by central differences (error O(dz^2))."""
    kt = np.array([0.5, 2.0, 6.0])
    t = kt  # k = 1
    G = 1.0 / (2 * (1 + nu))  # per unit E
    lam = 2 * G * nu / (1 - 2 * nu)
    for zt in (0.2, 0.5, 0.8):
        errs = []
        for dz in (1e-2, 5e-3):
            f = layer_mode_fields(kt, zt, nu, base)
            fp = layer_mode_fields(kt, zt + dz / t, nu, base)
            fm = layer_mode_fields(kt, zt - dz / t, nu, base)

            def d(name: str) -> np.ndarray:
                return (fp[name] - fm[name]) / (2 * dz)  # noqa: B023

            div = 1j * f["Euxi"] + d("Euz")  # E div u
            res = [1j * f["sxixi"] + d("txiz"), 1j * f["txiz"] + d("szz"),
                   f["szz"] - (lam * div + 2 * G * d("Euz")), f["txiz"] - G * (d("Euxi") + 1j * f["Euz"]),
                   f["sxixi"] - (lam * div + 2 * G * 1j * f["Euxi"]), f["sperp"] - lam * div]
            errs.append(max(np.abs(r).max() for r in res))
        assert errs[1] < 1e-4
        assert errs[0] / errs[1] == pytest.approx(4.0, rel=6e-5)  # second order (measured 1.3e-5)


def test_grid_surface_traction_periodic() -> None:
    """Trigonometric samples on a periodic grid: sigma_zz = -p and no shear at z = 0 at the grid points."""
    rng = np.random.default_rng(3)
    p = rng.uniform(0.0, 2.0, (24, 20))
    for base in ("bonded", "frictionless"):
        s = layer_stress_on_grid(p, 0.1, np.array([0.0]), 0.7, 0.35, base, periodic=True, cells=False)[0]
        np.testing.assert_allclose(s[..., 2], -p, rtol=0, atol=50 * EPS * p.max())
        np.testing.assert_allclose(s[..., 4:], 0.0, rtol=0, atol=50 * EPS * p.max())


@pytest.mark.parametrize("base", ["bonded", "frictionless"])
def test_uniform_pressure_is_uniaxial_strain(base: str) -> None:
    p = np.full((8, 8), 3.0)
    s = layer_stress_on_grid(p, 0.2, np.array([0.0, 0.3, 1.0]), 1.0, 0.3, base, periodic=True)
    np.testing.assert_allclose(s[..., 2], -3.0, rtol=1e-15)
    np.testing.assert_allclose(s[..., 0], -3.0 * 0.3 / 0.7, rtol=1e-15)
    np.testing.assert_allclose(s[..., 3:], 0.0, atol=1e-15)


@pytest.mark.parametrize("base", ["bonded", "frictionless"])
def test_equilibrium_thin_layer(base: str) -> None:
    """A thin layer carries the load within a few t of it: the integral of sigma_zz over the loaded grid is
    -P at every depth. A Gaussian pressure (band-limited to rounding on this grid, ~1e-15 at the grid's
    edge), so the only loss is the load beyond the grid."""
    h, t, n, w = 0.025, 0.05, 200, 0.25
    x = h * (np.arange(n) - (n - 1) / 2)
    p = np.exp(-(x[:, None] ** 2 + x[None, :] ** 2) / (2 * w * w))
    z = np.linspace(0.0, t, 5)
    for cells in (False, True):
        s = layer_stress_on_grid(p, h, z, t, 0.3, base, pad=2, cells=cells)
        np.testing.assert_allclose(s[..., 2].sum(axis=(1, 2)), -p.sum(), rtol=1e-12)


def test_thick_layer_is_the_hertz_field() -> None:
    """t = 1000 a: the Boussinesq field of the Hertz pressure (bem.reference.hertz_stress, closed form).
    Cell-averaged pressure, piecewise constant: second order in h for sigma_zz, the shears and the deviatoric
    in-plane part. The in-plane trace carries, in addition, the periodic images of the zero-padded box
    (period L):
    their far fields sum to ``S (1 + nu) z P/(pi L^3)``, S = sum' |n|^-3 = 9.03 (square lattice)."""
    a, nu, zs = 1.0, 0.3, np.array([0.25, 0.5, 1.0])
    errs, trace = [], []
    for cells in (24, 48, 96):
        patch = hertz_patch(a, 1.0, cells, half_width=1.25)
        s = layer_stress_on_grid(patch.p, patch.h, zs, 1e3 * a, nu, pad=8)
        X, Y = np.meshgrid(patch.x, patch.y, indexing="ij")
        e, tr = 0.0, 0.0
        for iz, z in enumerate(zs):
            pts = np.c_[X.ravel(), Y.ravel(), np.full(X.size, z)]
            ref = hertz_stress(pts, a, 1.0, nu).reshape(X.shape + (6,))
            d = s[iz] - ref
            e = max(e, np.abs(d[..., 2:]).max(), np.abs(d[..., 0] - d[..., 1]).max())
            L = 8 * cells * patch.h
            tr = np.abs(d[..., 0] + d[..., 1]).max() / ((1 + nu) * z * patch.load / (np.pi * L**3))
        errs.append(e)
        trace.append(tr)
    assert errs[-1] < 3e-4
    assert errs[0] / errs[1] > 3.3 and errs[1] / errs[2] > 3.3
    assert 8.0 < trace[-1] < 10.0 and abs(trace[-1] - 9.03) < abs(trace[0] - 9.03)


def test_von_mises_is_the_projects() -> None:
    rng = np.random.default_rng(0)
    s = rng.normal(size=(5, 6))
    np.testing.assert_array_equal(layer_von_mises(s), von_mises(s))


@pytest.mark.parametrize(
    "kwargs, match",
    [({"thickness": -1.0}, "thickness = -1.0"), ({"depths": np.array([2.0])}, "depths"),
     ({"base": "x"}, "base = 'x'"), ({"nu": 0.7}, "nu = 0.7"), ({"pad": 0}, "pad = 0"),
     ({"h": 0.0}, "h = 0.0")],
)
def test_bad_input(kwargs: dict, match: str) -> None:
    args = {"p": np.ones((4, 4)), "h": 0.1, "depths": np.array([0.5]), "thickness": 1.0, "nu": 0.3,
            "base": "bonded"} | kwargs
    with pytest.raises(ValueError, match=match):
        layer_stress_on_grid(**args)


@pytest.mark.parametrize("periodic", [False, True])
def test_mirror_symmetry_to_rounding(periodic: bool) -> None:
    """A pressure mirrored in y (or in x) gives the mirrored field, the shear components odd in that
    coordinate negated, on even grids too: the odd multipliers vanish on the Nyquist line, whose mode is
    real (a sign there would break the symmetry by the pressure's content at the grid scale)."""
    rng = np.random.default_rng(11)
    p = rng.random((12, 10))  # even sizes, rough at the grid scale: the Nyquist modes carry weight
    z = np.array([0.0, 0.04, 0.2])
    args = dict(h=0.05, depths=z, thickness=0.3, nu=0.4, base="bonded", periodic=periodic, pad=2)
    s = layer_stress_on_grid(p, **args)
    scale = np.abs(s).max()
    odd_y = np.array([1.0, 1.0, 1.0, -1.0, -1.0, 1.0])  # xx yy zz xy yz zx
    odd_x = np.array([1.0, 1.0, 1.0, -1.0, 1.0, -1.0])
    if periodic:  # the periodic mirror maps cell j to -j (mod n)
        my = layer_stress_on_grid(np.roll(p[:, ::-1], 1, axis=1), **args)
        mx = layer_stress_on_grid(np.roll(p[::-1, :], 1, axis=0), **args)
        back_y = np.roll(my[:, :, ::-1], 1, axis=2)
        back_x = np.roll(mx[:, ::-1], 1, axis=1)
    else:
        back_y = layer_stress_on_grid(p[:, ::-1], **args)[:, :, ::-1]
        back_x = layer_stress_on_grid(p[::-1, :], **args)[:, ::-1]
    np.testing.assert_allclose(back_y, s * odd_y, rtol=0, atol=1e-13 * scale)
    np.testing.assert_allclose(back_x, s * odd_x, rtol=0, atol=1e-13 * scale)
