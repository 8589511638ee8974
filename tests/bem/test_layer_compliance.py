"""Layer compliance factor F(kt, nu) (bem.layer.compliance): an independent boundary-value solve per
wavenumber, the exact limits and the thin-layer expansions of both bases."""

from __future__ import annotations

import numpy as np
import pytest

from bem.layer.compliance import (
    compliance_factor,
    compliance_factor_minus_one,
    compliance_over_kt,
    thin_slope,
)

EPS = np.finfo(float).eps


# --------------------------------------------------------------------------------------------------
# An exp-polynomial field  sum_sigma e^{sigma s} (a_0 + a_1 s)  with exact derivatives, used to build the
# plane-strain mode of the Papkovich–Neuber solution and check it against Navier's equations.
# --------------------------------------------------------------------------------------------------
class ExpPoly:
    """``sum_{sigma=-1,+1} e^{sigma s} P_sigma(s)`` with ``P_sigma`` polynomials in ``s``, and coefficient
    vectors (length 4: the unknowns A, B, C, D) in place of numbers."""

    def __init__(self, parts: dict[int, list[np.ndarray]]):
        self.parts = parts  # sigma -> [coefficient of s^0, s^1, ...], each a length-4 vector

    def d(self) -> ExpPoly:
        out: dict[int, list[np.ndarray]] = {}
        for sig, poly in self.parts.items():
            deriv = [sig * c for c in poly] + [np.zeros(4)]
            for n in range(1, len(poly)):
                deriv[n - 1] = deriv[n - 1] + n * poly[n]
            out[sig] = deriv
        return ExpPoly(out)

    def __add__(self, other: ExpPoly) -> ExpPoly:
        out: dict[int, list[np.ndarray]] = {}
        for sig in set(self.parts) | set(other.parts):
            a = self.parts.get(sig, [])
            b = other.parts.get(sig, [])
            n = max(len(a), len(b))
            out[sig] = [(a[i] if i < len(a) else 0.0) + (b[i] if i < len(b) else 0.0) for i in range(n)]
        return ExpPoly(out)

    def scale(self, f: float) -> ExpPoly:
        return ExpPoly({sig: [f * c for c in poly] for sig, poly in self.parts.items()})

    def row(self, s: float, x: float) -> np.ndarray:
        """Coefficient row at ``s``, the growing exponential scaled by ``e^{-x}`` (bounded on [0, x])."""
        acc = np.zeros(4)
        for sig, poly in self.parts.items():
            w = np.exp(-s) if sig < 0 else np.exp(s - x)
            acc = acc + w * sum(c * s**n for n, c in enumerate(poly))
        return acc

    def is_zero(self, tol: float) -> bool:
        return all(np.all(np.abs(c) <= tol) for poly in self.parts.values() for c in poly)


def _unit(i: int) -> np.ndarray:
    e = np.zeros(4)
    e[i] = 1.0
    return e


def _mode_fields(nu: float) -> dict[str, ExpPoly]:
    """Plane-strain mode ``exp(i xi)`` (k = 1, 2G = 1) from the potentials
    ``phi = A e^{-s} + B e^{s}``, ``psi = C e^{-s} + D e^{s}``:
    ``u = 4 (1 - nu) psi e_z - grad(z psi + phi)``,
    stored as ``u_xi = i Ux``, ``tau_xz = i T`` (real exp-polynomials)."""
    z = np.zeros(4)
    phi = ExpPoly({-1: [_unit(0)], 1: [_unit(1)]})
    psi = ExpPoly({-1: [_unit(2)], 1: [_unit(3)]})
    zpsi = ExpPoly({-1: [z, _unit(2)], 1: [z, _unit(3)]})
    chi = zpsi + phi
    ux = chi.scale(-1.0)  # -d/dxi -> -i: u_xi = -i chi = i (-chi)
    uz = psi.scale(4.0 * (1.0 - nu)) + chi.d().scale(-1.0)
    mu = 0.5
    lam = 2.0 * mu * nu / (1.0 - 2.0 * nu)
    # i k u_xi = -Ux ; sigma_xixi = (lam + 2mu)(-Ux) + lam Uz' ; sigma_zz = lam (-Ux) + (lam + 2mu) Uz'
    sxx = ux.scale(-(lam + 2 * mu)) + uz.d().scale(lam)
    szz = ux.scale(-lam) + uz.d().scale(lam + 2 * mu)
    T = (ux.d() + uz).scale(mu)
    return {"ux": ux, "uz": uz, "sxx": sxx, "szz": szz, "T": T}


def _boundary_value_F(x: float, nu: float, base: str) -> float:
    f = _mode_fields(nu)
    rows = [f["szz"].row(0.0, x), f["T"].row(0.0, x), f["uz"].row(x, x)]
    rows.append(f["ux"].row(x, x) if base == "bonded" else f["T"].row(x, x))
    coef = np.linalg.solve(np.array(rows), np.array([-1.0, 0.0, 0.0, 0.0]))
    uz0 = f["uz"].row(0.0, x) @ coef  # 2G u_z with 2G = 1, per unit p, k = 1
    E = 1.0 + nu  # 2G (1 + nu) with 2G = 1
    return float(uz0 * E / (2.0 * (1.0 - nu**2)))


@pytest.mark.parametrize("nu", [0.0, 0.3, 0.45])
def test_papkovich_mode_satisfies_navier(nu: float) -> None:
    f = _mode_fields(nu)
    # i sigma_xixi + i T' = 0 and -T + sigma_zz' = 0 (k = 1), identically in s and in A..D
    assert (f["sxx"] + f["T"].d()).is_zero(1e-14)
    assert (f["T"].scale(-1.0) + f["szz"].d()).is_zero(1e-14)


@pytest.mark.parametrize("base", ["bonded", "frictionless"])
@pytest.mark.parametrize("nu", [0.0, 0.25, 0.45, 0.499])
def test_closed_form_equals_boundary_value_solve(base: str, nu: float) -> None:
    xs = np.array([1e-3, 0.05, 0.3, 0.5, 0.7, 1.0, 2.0, 5.0, 12.0, 40.0])
    bvp = np.array([_boundary_value_F(x, nu, base) for x in xs])
    F = compliance_factor(xs, nu, base)
    # rounding: the 4x4 solve is conditioned like lam/mu ~ 1/(1 - 2 nu) and like 1/x^2 for thin layers
    tol = 50 * EPS * (1.0 / (1.0 - 2.0 * nu)) * (1.0 + 1.0 / xs**2)
    np.testing.assert_array_less(np.abs(bvp - F) / F, tol)


def test_frictionless_is_independent_of_nu() -> None:
    xs = np.geomspace(1e-4, 50.0, 40)
    np.testing.assert_array_equal(compliance_factor(xs, 0.0, "frictionless"),
                                  compliance_factor(xs, 0.5, "frictionless"))


@pytest.mark.parametrize("base", ["bonded", "frictionless"])
@pytest.mark.parametrize("nu", [0.0, 0.3, 0.5])
def test_range_and_monotone(base: str, nu: float) -> None:
    xs = np.concatenate(([0.0], np.geomspace(1e-6, 1e3, 400)))
    F = compliance_factor(xs, nu, base)
    assert F[0] == 0.0
    assert np.all(F[1:] > 0.0) and np.all(F <= 1.0)
    assert np.all(np.diff(F) >= 0.0)  # a thicker layer is never stiffer
    np.testing.assert_allclose(compliance_factor_minus_one(xs, nu, base), F - 1.0, rtol=0, atol=2 * EPS)


@pytest.mark.parametrize("base", ["bonded", "frictionless"])
@pytest.mark.parametrize("nu", [0.0, 0.3, 0.5])
def test_thick_limit_exponential(base: str, nu: float) -> None:
    """``1 - F ~ (4/kappa) x^2 e^{-2x}`` (bonded), ``4 x e^{-2x}`` (frictionless)."""
    xs = np.array([20.0, 40.0, 80.0, 160.0, 320.0])
    power = 2 if base == "bonded" else 1
    r = -compliance_factor_minus_one(xs, nu, base) / (xs**power * np.exp(-2.0 * xs))
    lead = 4.0 / (3.0 - 4.0 * nu) if base == "bonded" else 4.0
    # next order is O(1/x) (the (2x + 1)^2 and 1 + 2x factors)
    np.testing.assert_allclose(r, lead, rtol=1.5 / xs.min())
    assert np.all(np.abs(np.diff(r)) > 0) and abs(r[-1] - lead) < abs(r[0] - lead)
    F = compliance_factor(np.array([400.0, 1e4, np.inf]), nu, base)
    assert np.all(np.isfinite(F)) and np.all(F == 1.0)


@pytest.mark.parametrize("nu", [0.0, 0.2, 0.35, 0.45])
def test_bonded_thin_compressible(nu: float) -> None:
    """``F = a1 x + a3 x^3 + ...``, ``a1 = 4 (kappa - 1)/(1 + kappa)^2`` (uniaxial strain)."""
    kap = 3.0 - 4.0 * nu
    a1 = 4.0 * (kap - 1.0) / (1.0 + kap) ** 2
    assert a1 == pytest.approx(thin_slope(nu, "bonded"), rel=1e-15)
    xs = np.array([1e-2, 5e-3, 2.5e-3])
    a3 = (8.0 * kap / 3.0) / (1.0 + kap) ** 2 - 16.0 * (kap - 1.0) / (1.0 + kap) ** 3
    err = compliance_factor(xs, nu, "bonded") - a1 * xs - a3 * xs**3
    np.testing.assert_array_less(np.abs(err), 20.0 * xs**5)  # O(x^5) remainder
    assert compliance_over_kt(0.0, nu, "bonded") == pytest.approx(a1, rel=1e-15)
    # uniaxial strain: w/p = 2(1 - nu^2)/(E k) a1 kt = t (1 + nu)(1 - 2nu)/(E (1 - nu))
    assert 2.0 * (1.0 - nu**2) * a1 == pytest.approx((1.0 + nu) * (1.0 - 2.0 * nu) / (1.0 - nu), rel=1e-14)


def test_bonded_thin_incompressible() -> None:
    """``nu = 1/2``: ``F = (2/3) x^3 - (6/5) x^5 + O(x^7)``, i.e. ``w = -(t^3/(3G)) lap p`` (Johnson §5.9);
    the sinh series keeps the x^3 law to full relative precision where the naive form cancels."""
    xs = np.geomspace(1e-6, 1e-2, 9)
    F = compliance_factor(xs, 0.5, "bonded")
    ref = (2.0 / 3.0) * xs**3 - 1.2 * xs**5
    assert np.all(np.abs(F - ref) <= (10 * xs**4 + 4 * EPS) * ref)
    assert compliance_over_kt(0.0, 0.5, "bonded") == 0.0


def test_frictionless_thin() -> None:
    """``F = x/2 - x^5/90 + O(x^7)`` for every nu (w = (1 - nu^2) p t/E: free lateral expansion)."""
    xs = np.geomspace(1e-5, 3e-2, 9)
    F = compliance_factor(xs, 0.3, "frictionless")
    ref = xs / 2 - xs**5 / 90.0
    assert np.all(np.abs(F - ref) <= (xs**6 + 4 * EPS) * ref)


def test_switch_is_continuous() -> None:
    """The two evaluation forms meet at x = 1/2 to rounding."""
    for base in ("bonded", "frictionless"):
        for nu in (0.0, 0.3, 0.5):
            lo, hi = compliance_factor(np.array([0.5, np.nextafter(0.5, 1.0)]), nu, base)
            assert abs(hi - lo) < 8 * EPS


@pytest.mark.parametrize(
    "kwargs, match",
    [({"nu": 0.6}, "nu = 0.6"), ({"nu": -0.1}, "nu = -0.1"), ({"base": "glued"}, "base = 'glued'")],
)
def test_bad_input(kwargs: dict, match: str) -> None:
    args = {"kt": 1.0, "nu": 0.3, "base": "bonded"} | kwargs
    with pytest.raises(ValueError, match=match):
        compliance_factor(**args)
    with pytest.raises(ValueError, match="kt"):
        compliance_factor(-1.0, 0.3)
