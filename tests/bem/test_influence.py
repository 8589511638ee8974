"""Influence coefficients (bem.operator.influence) against brute-force quadrature, limits, symmetry and
caching."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from scipy.integrate import dblquad, quad

from bem.conventions import EXP_TAIL
from bem.material.viscoelastic import CreepTerm, Material
from bem.operator.influence import (
    cell_integral,
    clear_cache,
    delayed_table,
    elastic_table,
    influence_at,
    influence_table,
)

H = 0.7  # a non-unit cell side, so that the h-scaling is exercised too


def _brute_cell(X: float, Y: float, h: float) -> float:
    """``iint 1/rho`` by dblquad, split at the field point so the singularity sits at sub-domain corners."""
    xs = sorted({-h / 2, h / 2, *([X] if abs(X) < h / 2 else [])})
    ys = sorted({-h / 2, h / 2, *([Y] if abs(Y) < h / 2 else [])})
    total = 0.0
    for x0, x1 in zip(xs[:-1], xs[1:], strict=True):
        for y0, y1 in zip(ys[:-1], ys[1:], strict=True):
            val, _ = dblquad(
                lambda eta, xi: 1.0 / math.hypot(X - xi, Y - eta), x0, x1, y0, y1, epsabs=0, epsrel=1e-12
            )
            total += val
    return total


@pytest.mark.parametrize(
    "X, Y",
    [
        (0.0, 0.0),
        (H / 2, 0.0),
        (H / 2, H / 2),
        (0.0, H / 2),
        (0.2 * H, -0.3 * H),
        (-1.3 * H, 0.4 * H),
        (3 * H, H),
        (-45.0 * H, 12.0 * H),
        (0.0, 100.0 * H),
    ],
)
def test_cell_integral_vs_dblquad(X: float, Y: float) -> None:
    ref = _brute_cell(X, Y, H)
    assert float(cell_integral(X, Y, H)) == pytest.approx(ref, rel=1e-10)


def test_cell_integral_self_value_and_vectorisation() -> None:
    assert float(cell_integral(0.0, 0.0, H)) == pytest.approx(4 * H * math.log(1 + math.sqrt(2)), rel=1e-14)
    X, Y = np.meshgrid(np.linspace(-3, 3, 7), np.linspace(-2, 2, 5), indexing="ij")
    vec = cell_integral(X, Y, 1.0)
    assert vec.shape == X.shape
    assert vec[4, 1] == float(cell_integral(X[4, 1], Y[4, 1], 1.0))


def test_cell_integral_far_field_continuity() -> None:
    # Love's formula and the multipole expansion meet at rho = 20 h: no visible jump.
    eps = 1e-9
    r = np.array([20.0 - eps, 20.0 + eps])
    slope = 1.0 / 20.0**2 + 1.0 / (8 * 20.0**4)  # -dI/drho of h^2/rho + h^4/(24 rho^3), h = 1
    for ang in (0.0, 0.4, math.pi / 4):
        vals = cell_integral(r * math.cos(ang), r * math.sin(ang), 1.0)
        assert abs(vals[0] - vals[1] - 2 * eps * slope) / vals[0] < 1e-12


def test_elastic_table_indexing() -> None:
    T = elastic_table(H, 5, 3)
    assert T.shape == (11, 7)
    assert T[5 + 2, 3 - 1] == pytest.approx(float(cell_integral(2 * H, -H, H)), rel=1e-15)
    np.testing.assert_array_equal(T, T[::-1, :])
    np.testing.assert_array_equal(T, T[:, ::-1])


def _brute_delayed(m: int, n: int, h: float, ell: float) -> float:
    """``int_0^inf exp(-s/ell) I(m h + s, n h) ds`` by scipy quad, broken at the cell-edge singularities."""
    smax = EXP_TAIL * ell
    pts = [s for s in ((-m - 0.5) * h, -m * h, (-m + 0.5) * h) if 0.0 < s < smax]
    pts += [ell * 2.0**k for k in range(-2, 6)]
    edges = sorted({0.0, smax, *(p for p in pts if p < smax)})

    def f(s: float) -> float:
        return math.exp(-s / ell) * float(cell_integral(m * h + s, n * h, h))

    return sum(
        quad(f, a, b, limit=200, epsabs=0, epsrel=1e-12)[0]
        for a, b in zip(edges[:-1], edges[1:], strict=True)
    )


OFFSETS = [(0, 0), (-1, 0), (1, 0), (-3, 0), (2, 0), (0, 1), (-1, -1), (2, 1), (-9, 0), (-8, 0), (11, -5)]


@pytest.mark.parametrize("ell_h", [1e-4, 0.1, 1.0, 10.0, 1e3])
def test_delayed_table_vs_quad(ell_h: float) -> None:
    ell = ell_h * H
    M = 12
    D = delayed_table(H, ell, M, M)
    assert D.shape == (2 * M + 1, 2 * M + 1)
    scale = np.abs(D).max()
    for m, n in OFFSETS:
        ref = _brute_delayed(m, n, H, ell)
        assert abs(D[m + M, n + M] - ref) <= 5e-13 * scale, (m, n)  # measured 1.1e-13
        assert D[m + M, n + M] == pytest.approx(ref, rel=1.5e-11), (m, n)  # measured 3.1e-12


def test_delayed_limits() -> None:
    M = 10
    I = elastic_table(H, M, M)
    # Short wake (h/ell = 1e6): (k/V) D = (kappa/ell) D -> kappa I, the relaxed response; not the
    # instantaneous one (D -> 0), which is what a rule blind to exp(-s/ell) would return.
    ell = 1e-6 * H
    np.testing.assert_allclose(delayed_table(H, ell, M, M) / ell, I, rtol=5e-6)  # measured 1.07e-6
    # Long wake at fixed k (V -> inf): (k/V) D = k lam D/ell -> 0 like log(ell)/ell.
    k, lam = 2.0, 1.0
    for ell_h in (1e4, 1e6):
        ell = ell_h * H
        delayed = (k * lam / ell) * delayed_table(H, ell, M, M)
        assert np.abs(delayed).max() < 30.0 / ell_h * np.abs(I).max()


def test_delayed_symmetry_and_wake() -> None:
    M = 8
    D = delayed_table(H, 2.0 * H, M, M)
    np.testing.assert_array_equal(D, D[:, ::-1])
    for m in range(1, M + 1):
        for n in range(M + 1):
            assert D[M - m, M + n] > D[M + m, M + n]  # behind (m < 0) more than ahead


MAT = Material(E=3.0, nu=0.47, terms=(CreepTerm(k=4.0, lam=0.5), CreepTerm(k=0.3, lam=20.0)))


def test_influence_velocity_limits() -> None:
    M = 6
    el = (1 - MAT.nu**2) / (math.pi * MAT.E) * elastic_table(H, M, M)
    np.testing.assert_allclose(influence_table(MAT, 0.0, H, M, M), MAT.c_eff * el, rtol=1e-15)
    np.testing.assert_allclose(influence_table(MAT, math.inf, H, M, M), el, rtol=1e-15)
    np.testing.assert_allclose(influence_table(MAT, 1e-7 * H, H, M, M), MAT.c_eff * el, rtol=7e-6)  # 1.43e-6
    np.testing.assert_allclose(influence_table(MAT, 1e9 * H, H, M, M), el, rtol=3.5e-6)  # ~ log(V)/V: 7.1e-7
    elastic = Material(E=3.0, nu=0.47)
    np.testing.assert_allclose(influence_table(elastic, 1.0, H, M, M), el, rtol=1e-15)


def test_influence_at_matches_table_far() -> None:
    M = 60
    V = 0.9 * H
    T = influence_table(MAT, V, H, M, M)
    ms = np.array([-60, -55, -41, 45, 60, 0, -50, 20, -30])
    ns = np.array([0, 0, 1, 0, -3, 58, 40, -60, 0])
    pt = influence_at(MAT, V, H, ms * H, ns * H)
    np.testing.assert_allclose(pt, T[ms + M, ns + M], rtol=1e-9)


def test_influence_at_wake_far_behind_vs_quad() -> None:
    # Long-range coupling along the wake line, at a non-lattice offset.
    X, Y, V = -137.3 * H, 0.2 * H, 30.0 * H
    A = float(influence_at(MAT, V, H, np.array(X), np.array(Y)))
    ref = float(cell_integral(X, Y, H))
    for k, lam in zip(MAT.k, MAT.lam, strict=True):
        ell = V * lam
        smax = EXP_TAIL * ell
        edges = sorted({0.0, -X - H / 2, -X, -X + H / 2, smax, *(ell * 2.0**j for j in range(-2, 5))})
        edges = [e for e in edges if e <= smax]

        def f(s: float, ell: float = ell) -> float:
            return math.exp(-s / ell) * float(cell_integral(X + s, Y, H))

        D = sum(
            quad(f, a, b, limit=200, epsabs=0, epsrel=1e-12)[0]
            for a, b in zip(edges[:-1], edges[1:], strict=True)
        )
        ref += (k / V) * D
    ref *= (1 - MAT.nu**2) / (math.pi * MAT.E)
    assert A == pytest.approx(ref, rel=1e-9)


def test_influence_cache() -> None:
    clear_cache()
    big = influence_table(MAT, 1.3, H, 20, 15)
    assert influence_table(MAT, 1.3, H, 20, 15) is big
    assert not big.flags.writeable
    small = influence_table(MAT, 1.3, H, 7, 9)
    assert influence_table(MAT, 1.3, H, 7, 9) is small
    assert not small.flags.writeable
    np.testing.assert_array_equal(small, big[13:28, 6:25])
    assert influence_table(MAT, 1.4, H, 7, 9) is not small
    with pytest.raises(ValueError):
        influence_table(MAT, -1.0, H, 7, 9)


@pytest.mark.parametrize("h", [0.0, -0.5, float("nan"), float("inf")])
def test_cell_size_must_be_positive_and_finite(h: float) -> None:
    """A zero, negative or non-finite cell side is refused by every table builder, the message naming
    the value and the allowed range (a zero side would otherwise give an all-zero table or 0/0)."""
    msg = rf"h = {re.escape(repr(h))}: must be finite and > 0"
    for build in (
        lambda: cell_integral(1.0, 0.0, h),
        lambda: elastic_table(h, 2, 2),
        lambda: influence_table(MAT, 1.3, h, 2, 2),
        lambda: influence_at(MAT, 1.3, h, [1.0], [0.0]),
        lambda: delayed_table(h, 1.0, 2, 2),
    ):
        with pytest.raises(ValueError, match=msg):
            build()
