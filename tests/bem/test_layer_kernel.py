"""Layer point kernel and cell influence tables (bem.layer.kernel): independent quadrature, the thick-layer
and velocity limits, the exact k = 0 sum rule, and a zero-padded FFT evaluation of the Fourier multiplier."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.integrate import IntegrationWarning, dblquad, quad
from scipy.special import j0

from bem.layer import (
    correction_cutoff,
    layer_correction_kernel,
    layer_influence_at,
    layer_influence_table,
    layer_influence_table_strided,
    layer_periodic_compliance,
    layer_point_kernel,
)
from bem.layer.compliance import compliance_factor, compliance_factor_minus_one, thin_slope
from bem.material.viscoelastic import CreepTerm, Material
from bem.operator.influence import influence_table

ELASTIC = Material(E=2.0, nu=0.3)
VISCO = Material(E=2.0, nu=0.3, terms=(CreepTerm(k=1.5, lam=1.0), CreepTerm(k=0.2, lam=4.0)))


def _pref(m: Material) -> float:
    return (1.0 - m.nu**2) / (math.pi * m.E)


@pytest.mark.parametrize("base, nu", [("bonded", 0.3), ("bonded", 0.49), ("frictionless", 0.2)])
def test_correction_kernel_against_adaptive_quadrature(base: str, nu: float) -> None:
    """c(r) t = int_0^inf (F - 1) J0(x r/t) dx by scipy's adaptive quad (oscillatory, split at J0 zeros)."""
    t = 0.7
    for rho in (0.0, 0.3, 1.0, 2.5, 6.0, 11.0):
        zeros = np.arange(1, 40) * math.pi / max(rho, 1e-9)
        pts = [0.0, *zeros[zeros < 30.0].tolist(), 30.0]
        def integrand(x: float, rho: float = rho) -> float:
            return float(compliance_factor_minus_one(x, nu, base) * j0(x * rho))

        with warnings.catch_warnings():  # quad reports reaching rounding on the small pieces
            warnings.simplefilter("ignore", IntegrationWarning)
            ref = sum(quad(integrand, a, b, epsabs=1e-16, epsrel=1e-14, limit=200)[0]
                      for a, b in zip(pts[:-1], pts[1:], strict=True))
        got = float(layer_correction_kernel(rho * t, t, nu, base)) * t
        assert got == pytest.approx(ref, abs=2e-14)
    # beyond the cut-off the point kernel vanishes: c = -1/r
    r = np.array([1.0, 2.0, 5.0]) * correction_cutoff(nu, base) * t
    np.testing.assert_allclose(layer_point_kernel(r, t, nu, base), 0.0, atol=4e-16 / r.min())


def test_correction_kernel_is_bounded_and_cancels_the_half_space() -> None:
    t = 1.3
    r = np.linspace(0.0, 8.0, 200) * t
    c = layer_correction_kernel(r, t, 0.3)
    assert np.all(np.isfinite(c)) and np.all(c < 0.0)
    total = layer_point_kernel(r[1:], t, 0.3)
    # the layer's kernel decays exponentially: at 8 t it is < 1e-4 of the half-space's 1/r, and 30 times
    # smaller than at 4 t (the nearest poles of F/k have Im(kt) ~ 1)
    assert abs(total[-1]) * r[-1] < 1e-4
    assert abs(total[-1]) < abs(total[100]) / 30


@pytest.mark.parametrize("tau", [0.4, 1.0, 3.0])
def test_cell_correction_against_dblquad(tau: float) -> None:
    """Entries of the elastic correction table = iint_cell c by scipy's dblquad, including h > t."""
    h = 0.5
    t = tau * h
    A = layer_influence_table(ELASTIC, 0.0, h, 3, 3, t) - influence_table(ELASTIC, 0.0, h, 3, 3)
    for m, n in [(0, 0), (1, 0), (2, 1), (3, 3)]:
        def c(eta: float, xi: float, m: int = m, n: int = n) -> float:
            return float(layer_correction_kernel(math.hypot(m * h - xi, n * h - eta), t, 0.3))

        ref, _ = dblquad(c, -h / 2, h / 2, -h / 2, h / 2, epsabs=1e-15, epsrel=1e-12)
        assert A[m + 3, n + 3] == pytest.approx(_pref(ELASTIC) * ref, rel=1e-10, abs=1e-15)


@pytest.mark.parametrize("base", ["bonded", "frictionless"])
@pytest.mark.parametrize("V, t", [(0.7, 1.0), (0.05, 2.0), (3.0, 0.4)])
def test_point_evaluation_equals_the_table(base: str, V: float, t: float) -> None:
    """layer_influence_at (direct path quadrature of the wake, exponential continuation behind the cut-off)
    against the table (lattice recursion with product integration): two algorithms, equal to rounding."""
    h = 0.5
    A = layer_influence_table(VISCO, V, h, 80, 30, t, base)
    rng = np.random.default_rng(1)
    m, n = rng.integers(-80, 81, 20), rng.integers(-30, 31, 20)
    m[:4], n[:4] = [0, -1, -80, 5], [0, 0, 0, 30]  # the wake line far behind and a far row
    B = layer_influence_at(VISCO, V, h, m * h, n * h, t, base)
    np.testing.assert_allclose(B, A[m + 80, n + 30], rtol=0, atol=1e-14 * np.abs(A).max())


def test_point_evaluation_of_a_layer_thinner_than_the_cell() -> None:
    """t = h/4 with a long wake (V lambda = 6 h and 24 h): the wake path crosses many cells on which the
    correction varies on the scale t (analytic in a strip of half-width 2t only), so its panels must be
    at most 2t long; the point evaluation then equals the table (lattice recursion) to rounding, as at
    t >= h (panels several t long leave ~1e-9 of the table's largest entry)."""
    h, V, t = 0.5, 3.0, 0.125
    A = layer_influence_table(VISCO, V, h, 80, 30, t, "frictionless")
    rng = np.random.default_rng(1)
    m, n = rng.integers(-80, 81, 20), rng.integers(-30, 31, 20)
    m[:4], n[:4] = [0, -1, -80, 5], [0, 0, 0, 30]
    B = layer_influence_at(VISCO, V, h, m * h, n * h, t, "frictionless")
    np.testing.assert_allclose(B, A[m + 80, n + 30], rtol=0, atol=1e-14 * np.abs(A).max())


def test_elastic_c1_and_cache() -> None:
    """c = 1 (no creep) is elastic at every speed; tables are cached, read-only, and a smaller extent is the
    centre of a cached larger one."""
    h, t = 0.2, 0.5
    c1 = Material.from_c(E=2.0, nu=0.3, c=1.0, lambdas=[1.0])
    el = layer_influence_table(ELASTIC, 0.0, h, 12, 6, t)
    for V in (0.0, 0.3, np.inf):
        np.testing.assert_array_equal(layer_influence_table(c1, V, h, 12, 6, t), el)
    assert layer_influence_table(ELASTIC, 0.0, h, 12, 6, t) is el and not el.flags.writeable
    np.testing.assert_array_equal(layer_influence_table(ELASTIC, 0.0, h, 5, 2, t), el[7:18, 4:9])
    assert not np.array_equal(layer_influence_table(ELASTIC, 0.0, h, 12, 6, t, "frictionless"), el)


def test_dimensionless_tables_are_shared_by_what_determines_them() -> None:
    """The h = 1 tables depend on t/h, nu, base and the wake V lambda/h only: another modulus, creep
    strength or cell size with the same ratios reuses them (one delayed table built), and the result is
    the same as computed afresh (to rounding: a scaled sum of the same tables)."""
    from bem.layer import kernel

    h, t, V = 0.2, 0.5, 0.4
    a = Material(E=2.0, nu=0.3, terms=(CreepTerm(k=1.5, lam=1.0),))
    b = Material(E=5.0, nu=0.3, terms=(CreepTerm(k=4.0, lam=2.0),))  # wake 2 V lambda / (2 h): the same
    kernel.clear_cache()
    ta = layer_influence_table(a, V, h, 10, 6, t)
    tb = layer_influence_table(b, V, 2.0 * h, 10, 6, 2.0 * t)
    assert sum(key[0] == "delayed" for key in kernel._UNIT.keys()) == 1
    kernel.clear_cache()
    fresh = layer_influence_table(b, V, 2.0 * h, 10, 6, 2.0 * t)
    np.testing.assert_allclose(tb, fresh, rtol=1e-13, atol=1e-16 * float(np.abs(fresh).max()))
    assert not np.allclose(ta, tb)


@pytest.mark.parametrize("mat, V", [(ELASTIC, 0.0), (VISCO, 0.4)])
def test_strided_is_every_nth_entry(mat: Material, V: float) -> None:
    h, t, base = 0.25, 0.6, "frictionless"
    fine = layer_influence_table(mat, V, h, 40, 60, t, base)  # rows beyond the cut-off (42 here) are zero
    assert np.all(fine[:, :10] == 0.0)
    for sx, sy in ((1, 1), (3, 5), (4, 9)):
        mx, my = 40 // sx, 60 // sy
        # the wake recursion starts at the table edge, so a different extent differs in the last bits
        np.testing.assert_allclose(layer_influence_table_strided(mat, V, h, sx, sy, mx, my, t, base),
                                   fine[40 - mx * sx :: sx, 60 - my * sy :: sy], rtol=0,
                                   atol=1e-15 * np.abs(fine).max())


def test_symmetry_and_locality() -> None:
    h, t = 0.25, 0.5
    A = layer_influence_table(ELASTIC, 0.0, h, 40, 40, t, "frictionless")
    np.testing.assert_array_equal(A, A[::-1, :])
    np.testing.assert_array_equal(A, A[:, ::-1])
    np.testing.assert_allclose(A, A.T, rtol=0, atol=1e-15 * A.max())
    M = math.ceil(correction_cutoff(0.3, "frictionless") * t / h + 0.5)
    assert M < 40 and np.all(A[: 40 - M, :] == 0.0)
    V = layer_influence_table(VISCO, 1.0, h, 40, 40, t, "frictionless")
    np.testing.assert_array_equal(V, V[:, ::-1])
    assert np.all(V[41 + M :, :] == 0.0) and np.all(V[:, : 39 - M] == 0.0)
    assert np.all(V[:40, 40] > V[:40, 40 + 2])  # the wake (behind, -x) is largest on its own line


@pytest.mark.parametrize("base", ["bonded", "frictionless"])
def test_sum_rule_is_the_k0_compliance(base: str) -> None:
    """sum_{m,n} A h^0 = the multiplier at k = 0: 2 (1 - nu^2) t F'(0)/E (elastic) times c_eff (viscoelastic:
    the wake is fully relaxed when integrated over it). Exact identity; the table covers the whole kernel."""
    h, t = 0.5, 1.0
    M = math.ceil(correction_cutoff(0.3, base) * t / h + 0.5)
    A = layer_influence_table(ELASTIC, 0.0, h, M, M, t, base)
    k0 = 2.0 * (1.0 - 0.3**2) * t * thin_slope(0.3, base) / ELASTIC.E
    assert A.sum() == pytest.approx(k0, rel=1e-11)
    V = 0.2
    ell = V * VISCO.lam.max()
    mx = M + math.ceil(40.0 * ell / h)
    Av = layer_influence_table(VISCO, V, h, mx, M, t, base)
    assert Av.sum() == pytest.approx(VISCO.c_eff * k0, rel=1e-10)


def test_thick_layer_equals_half_space_to_the_correction() -> None:
    """t -> inf: A_layer - A_half -> pref h^2 C(0)/t (the correction is uniform, c(0) = C(0)/t), with an
    O((R h/t)^2) remainder over the table extent R."""
    h, R = 0.1, 6
    half = influence_table(ELASTIC, 0.0, h, R, R)
    c0 = float(layer_correction_kernel(0.0, 1.0, 0.3))
    errs = []
    for t in (20.0, 40.0, 80.0):
        diff = layer_influence_table(ELASTIC, 0.0, h, R, R, t) - half
        assert np.abs(diff).max() <= 1.01 * _pref(ELASTIC) * h * h * abs(c0) / t
        errs.append(np.abs(diff * t / (_pref(ELASTIC) * h * h) - c0).max())
    # second order: the ratios within 5.7e-4 and 1.4e-4 of 4 (measured)
    assert errs[0] / errs[1] == pytest.approx(4.0, rel=2.8e-3)
    assert errs[1] / errs[2] == pytest.approx(4.0, rel=7e-4)


@pytest.mark.parametrize("base", ["bonded", "frictionless"])
def test_velocity_limits_are_the_elastic_layer(base: str) -> None:
    """Correspondence principle (exact for constant nu): V -> 0 gives the layer with E_long, V -> inf the one
    with E; both approached at first order in V resp. 1/V (the layer's wake integral is finite)."""
    h, t = 0.1, 0.3
    long = layer_influence_table(Material(E=VISCO.E_long, nu=0.3), 0.0, h, 20, 8, t, base)
    inst = layer_influence_table(Material(E=VISCO.E, nu=0.3), 0.0, h, 20, 8, t, base)
    np.testing.assert_allclose(layer_influence_table(VISCO, 0.0, h, 20, 8, t, base), long, rtol=1e-14)
    np.testing.assert_array_equal(layer_influence_table(VISCO, np.inf, h, 20, 8, t, base), inst)
    def table(V: float) -> np.ndarray:
        return layer_influence_table(VISCO, V, h, 20, 8, t, base)

    slow = [np.abs(table(V) - long).max() for V in (1e-4, 1e-5, 1e-6)]
    fast = [np.abs(table(V) - inst).max() for V in (1e3, 1e4, 1e5)]
    for e in (slow, fast):
        # the ratios within 6.4e-3 of 10 (measured, every case)
        assert e[0] / e[1] == pytest.approx(10.0, rel=0.03) and e[1] / e[2] == pytest.approx(10.0, rel=0.03)


def _fft_correction(mat: Material, V: float, h: float, t: float, base: str, N: int, r: int,
                    R: int) -> np.ndarray:
    """Correction of one unit-pressure cell on a periodic grid of N points, spacing h/r, by the inverse
    DFT of ``2 (1 - nu^2)/(E k) (F - 1) S(k_x)`` times the cell's transform (k = 0 term dropped)."""
    g = h / r
    L = N * g
    kx = 2 * np.pi * np.fft.fftfreq(N, d=g)[:, None]
    ky = 2 * np.pi * np.fft.fftfreq(N, d=g)[None, :]
    k = np.hypot(kx, ky)
    with np.errstate(divide="ignore", invalid="ignore"):
        mult = 2 * (1 - mat.nu**2) / (mat.E * k) * compliance_factor_minus_one(k * t, mat.nu, base)
    mult[0, 0] = 0.0
    S = np.ones_like(kx) if mat.is_elastic else mat.sliding_factor(kx, V)
    cell = (h * h / (L * L)) * np.sinc(kx * h / (2 * np.pi)) * np.sinc(ky * h / (2 * np.pi))
    w = np.fft.ifft2(mult * S * cell).real * N * N
    idx = (np.arange(-R, R + 1) * r) % N
    return w[np.ix_(idx, idx)]


@pytest.mark.parametrize("base", ["bonded", "frictionless"])
@pytest.mark.parametrize("mat, V", [(ELASTIC, 0.0), (VISCO, 0.7)])
def test_table_against_zero_padded_fft(base: str, mat: Material, V: float) -> None:
    """The correction table against the DFT of its Fourier multiplier on growing periodic boxes L. Up to a
    constant (the dropped k = 0 term), the periodic images add ``O(x^2/L^3)`` (the -1/r tails of the
    images, a neutralised lattice sum): third order in 1/L. Sampling at h/2 leaves ``e^{-4 pi t/h}``."""
    h, t, R = 1.0, 3.0, 8
    A = layer_influence_table(mat, V, h, R, R, t, base) - influence_table(mat, V, h, R, R)
    A = A - A[R, R]
    errs = []
    for N in (128, 256, 512):
        B = _fft_correction(mat, V, h, t, base, N, 2, R)
        errs.append(np.abs(A - (B - B[R, R])).max() / np.abs(A).max())
    assert errs[-1] < 1e-4
    # third order: the ratios within 1.2e-2 and 2.9e-3 of 8 (measured, every case)
    assert errs[0] / errs[1] == pytest.approx(8.0, rel=0.05)
    assert errs[1] / errs[2] == pytest.approx(8.0, rel=0.014)


def test_periodic_compliance() -> None:
    h, t, n = 0.1, 0.4, 64
    M = layer_periodic_compliance(VISCO, 0.5, h, n, n, t)
    kx = 2 * np.pi * np.fft.fftfreq(n, d=h)
    k = np.hypot(kx[:, None], kx[None, :])
    # the k_x = 0 line is fully relaxed; the mean is the uniaxial-strain compliance times c_eff
    uni = t * (1.3) * (1 - 0.6) / (VISCO.E * 0.7)
    assert M[0, 0] == pytest.approx(uni * VISCO.c_eff, rel=1e-15)
    el = 2 * (1 - 0.09) / (VISCO.E * k[0, 1:]) * compliance_factor(k[0, 1:] * t, 0.3)
    np.testing.assert_allclose(M[0, 1:], el * VISCO.c_eff, rtol=1e-14)
    # velocity limits and the thick-layer limit (half-space multiplier)
    M0 = layer_periodic_compliance(VISCO, 0.0, h, n, n, t)
    Minf = layer_periodic_compliance(VISCO, np.inf, h, n, n, t)
    np.testing.assert_allclose(M0, Minf * VISCO.c_eff, rtol=1e-15)
    np.testing.assert_allclose(layer_periodic_compliance(VISCO, 1e-9, h, n, n, t), M0, rtol=1e-7)
    thick = layer_periodic_compliance(ELASTIC, 0.0, h, n, n, 1e3)
    nz = k > 0
    np.testing.assert_allclose(thick.real[nz], 2 * 0.91 / (2.0 * k[nz]), rtol=1e-15)
    # the periodised cell table has the same low-wavenumber spectrum, to O((k h)^2)
    A = layer_influence_table(ELASTIC, 0.0, h, n // 2, n // 2, t)[:-1, :-1]
    spec = np.fft.fft2(np.fft.ifftshift(A)).real
    Me = layer_periodic_compliance(ELASTIC, 0.0, h, n, n, t).real
    for j in (1, 2, 4):
        # measured 0.035 (k h)^2 at the worst j
        assert spec[j, 0] / Me[j, 0] - 1.0 == pytest.approx(0.0, abs=0.17 * (kx[j] * h) ** 2)


@pytest.mark.parametrize(
    "kwargs, match",
    [({"thickness": 0.0}, "thickness = 0.0"), ({"thickness": np.nan}, "thickness = nan"),
     ({"base": "welded"}, "base = 'welded'"), ({"velocity": -1.0}, "velocity = -1.0"),
     ({"h": 0.0}, "h = 0.0")],
)
def test_bad_input(kwargs: dict, match: str) -> None:
    args = {"material": ELASTIC, "velocity": 0.0, "h": 0.1, "mx": 2, "my": 2, "thickness": 1.0,
            "base": "bonded"} | kwargs
    with pytest.raises(ValueError, match=match):
        layer_influence_table(**args)
