"""The height-map operators: the periodic pixel symbol against a direct alias sum and against the continuous
multiplier of physics.md §3 (they agree to O((k d)^2)), the free operator against a direct convolution with
the lattice table, and the transpose identity."""

import numpy as np
import pytest

from bem.material.viscoelastic import Material
from bem.operator.influence import influence_table
from bem.surface.operator import (
    _alias_sum,
    continuous_multiplier,
    periodic_symbol,
    sliding_factors,
    surface_operator,
)

VISCO = Material.from_c(1.0, 0.4, 5.0, [0.3, 0.02])


def _direct_alias_sum(mat, velocity, a, b, rings):
    """sum over |m|, |n| <= rings of sinc sinc F / sqrt(A^2 + B^2), half weights on the last ring."""
    m = np.arange(-rings, rings + 1)
    A = a + np.pi * m
    B = b + np.pi * m
    sx = np.sinc(A / np.pi)
    sy = np.sinc(B / np.pi)
    w = np.ones(m.size)
    w[[0, -1]] = 0.5
    F = sliding_factors(mat, velocity, 2.0 * A)
    return np.sum((w * sx * F)[:, None] * (w * sy)[None, :] / np.hypot(A[:, None], B[None, :]))


@pytest.mark.parametrize("velocity", [0.0, 1.0])
def test_alias_sum_matches_a_direct_sum(velocity):
    a = np.array([0.0, 0.1, 1.0, np.pi / 2])
    b = np.array([0.2, 1.5, np.pi / 2])
    fac = sliding_factors(VISCO, velocity, 2.0 * (a[:, None] + np.pi * np.arange(-32, 33)[None, :]))
    fast = _alias_sum(a, b, np.ascontiguousarray(fac), 32)
    direct = np.array([[_direct_alias_sum(VISCO, velocity, ai, bj, 400) for bj in b] for ai in a])
    # the direct sum's own truncation error is ~1e-11 of |S| (400 against 800 rings); the extrapolated
    # 32-ring sum: 1.3e-9 of |S| elastic, 1.6e-7 with the creep factor (its imaginary part converges slower)
    bound = 5e-9 if velocity == 0.0 else 3e-7
    assert np.max(np.abs(fast - direct) / np.abs(direct)) < bound


@pytest.mark.parametrize("mat,velocity", [(Material(E=2.0, nu=0.3), 0.0), (VISCO, 1.0)])
def test_symbol_converges_to_the_continuous_multiplier_at_order_two(mat, velocity):
    # fixed physical wavevector (3, 2) * 2 pi / L on grids of 64, 128, 256 pixels per period
    errs = []
    for n in (64, 128, 256):
        S = periodic_symbol(mat, velocity, 1.0 / n, (n, n))
        M = continuous_multiplier(mat, velocity, 2 * np.pi * 3.0, 2 * np.pi * 2.0)
        errs.append(abs(S[3, 2] / M - 1.0))
        # conjugate symmetry of a real operator: S(-kx, ky) = conj S(kx, ky)
        np.testing.assert_allclose(S[n - 3, 2], np.conj(S[3, 2]), rtol=1e-14)
    # e = c2 (k d)^2 + c3 (k d)^3 + ...: observed orders rise toward 2 (measured 1.90, 1.95 elastic)
    order = np.log2(errs[0] / errs[1]), np.log2(errs[1] / errs[2])
    assert 1.85 < order[0] < order[1] < 2.05, (errs, order)


def test_free_operator_is_the_lattice_convolution():
    mat = VISCO
    nx, ny, d = 7, 5, 0.1
    op = surface_operator(mat, 1.0, d, (nx, ny), periodic=False)
    p = np.random.default_rng(3).random((nx, ny))
    tab = influence_table(mat, 1.0, d, nx - 1, ny - 1)
    I, J = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    direct = np.zeros((nx, ny))
    for i in range(nx):
        for j in range(ny):
            direct[i, j] = np.sum(tab[i - I + nx - 1, j - J + ny - 1] * p)
    np.testing.assert_allclose(op.apply(p), direct, rtol=1e-12, atol=1e-14 * np.abs(direct).max())


@pytest.mark.parametrize("periodic", [True, False])
def test_transpose_identity(periodic):
    op = surface_operator(VISCO, 1.0, 0.05, (12, 10), periodic)
    rng = np.random.default_rng(5)
    p, q = rng.random((12, 10)), rng.random((12, 10))
    lhs = np.sum(op.apply(p) * q)
    rhs = np.sum(p * op.apply_transpose(q))
    assert abs(lhs - rhs) <= 1e-13 * abs(lhs)
    sym = op.symmetric_part()
    np.testing.assert_allclose(sym.apply(p), 0.5 * (op.apply(p) + op.apply_transpose(p)), rtol=1e-12,
                               atol=1e-15)
    # a viscoelastic operator is not symmetric: the wake makes A p . q differ from p . A q
    assert abs(np.sum(op.apply(p) * q) - np.sum(p * op.apply(q))) > 1e-6 * abs(lhs)


def test_bad_arguments_name_the_parameter():
    with pytest.raises(ValueError, match="pixel"):
        surface_operator(VISCO, 1.0, -1.0, (4, 4), True)
    with pytest.raises(ValueError, match="velocity"):
        surface_operator(VISCO, -1.0, 1.0, (4, 4), True)
    with pytest.raises(ValueError, match="shape"):
        surface_operator(VISCO, 1.0, 1.0, (1, 4), True)
