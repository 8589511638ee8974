"""bem.solver.gmres against scipy's GMRES, whose iteration it repeats, and the operator products it saves.

The iteration is the same arithmetic as scipy.sparse.linalg.gmres (left preconditioning, modified
Gram-Schmidt, Givens rotations, the same inner target), so on one system the iterates agree to rounding
(1e-12 relative: a few hundred operations of eps each) and the iteration counts are equal.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from bem.solver.gmres import gmres


def _system(n: int = 200, seed: int = 0):
    """A non-normal, diagonally dominated system and a Jacobi-like preconditioner (a convection-diffusion
    stencil plus a random perturbation, like the viscoelastic operator's lower-triangular wake part)."""
    rng = np.random.default_rng(seed)
    A = 4.0 * np.eye(n) - 1.7 * np.eye(n, k=-1) - 0.3 * np.eye(n, k=1) + 0.05 * rng.standard_normal((n, n))
    d = 1.0 / np.diag(A)
    return A, (lambda r: d * r), rng.standard_normal(n)


class _Counted:
    def __init__(self, A):
        self.A, self.calls = A, 0

    def __call__(self, x):
        self.calls += 1
        return self.A @ x


@pytest.mark.parametrize("restart", [5, 50])
def test_same_iterates_and_iterations_as_scipy(restart):
    A, M, b = _system()
    its = [0]
    x_ref, info_ref = spla.gmres(spla.aslinearoperator(A), b, rtol=1e-10, atol=0.0, restart=restart,
                                 maxiter=100, M=spla.LinearOperator(A.shape, matvec=M),
                                 callback=lambda _: its.__setitem__(0, its[0] + 1), callback_type="pr_norm")
    x, info, n_its = gmres(lambda v: A @ v, M, b, 1e-10, [(restart, 100)], maxiter=10**6)
    assert info == info_ref == 0
    assert n_its == its[0]
    assert np.linalg.norm(x - x_ref) <= 1e-12 * np.linalg.norm(x_ref)
    assert np.linalg.norm(b - A @ x) <= 1e-10 * np.linalg.norm(b)


def test_a_given_start_residual_saves_its_product_and_changes_nothing():
    A, M, b = _system(seed=1)
    x0 = np.random.default_rng(2).standard_normal(len(b))
    plain, given = _Counted(A), _Counted(A)
    x1, _, its1 = gmres(plain, M, b, 1e-9, [(30, 10)], maxiter=300, x0=x0)
    x2, _, its2 = gmres(given, M, b, 1e-9, [(30, 10)], maxiter=300, x0=x0, r0=b - A @ x0)
    assert its1 == its2 and given.calls == plain.calls - 1
    assert np.array_equal(x1, x2)


def test_a_start_that_already_meets_the_tolerance_takes_no_iteration():
    A, M, b = _system(seed=5)
    x0 = np.linalg.solve(A, b)
    counted = _Counted(A)
    x, info, its = gmres(counted, M, b, 1e-8, [(30, 10)], maxiter=300, x0=x0, r0=b - A @ x0)
    assert (info, its, counted.calls) == (0, 0, 0)
    assert np.array_equal(x, x0)


@pytest.mark.parametrize("basis_dtype", [np.float64, np.float32])
def test_a_float32_basis_meets_a_loose_tolerance_in_about_the_same_iterations(basis_dtype):
    A, M, b = _system(seed=6)
    x, info, its = gmres(lambda v: A @ v, M, b, 1e-5, [(30, 10)], maxiter=300, basis_dtype=basis_dtype)
    _, _, its64 = gmres(lambda v: A @ v, M, b, 1e-5, [(30, 10)], maxiter=300)
    assert info == 0 and abs(its - its64) <= 1
    assert np.linalg.norm(b - A @ x) <= 1e-5 * np.linalg.norm(b)  # the true residual, in double precision


def test_the_final_true_residual_comes_from_check():
    """The product that verifies a converged cycle is the caller's ``check`` (its own product of the
    iterate, kept for other use), and the iterations use ``matvec`` only."""
    A, M, b = _system(seed=3)
    mv, ck = _Counted(A), _Counted(A)
    x, info, its = gmres(mv, M, b, 1e-9, [(100, 3)], maxiter=300, check=ck)
    assert info == 0 and ck.calls == 1 and mv.calls == its
    assert np.linalg.norm(b - A @ x) <= 1e-9 * np.linalg.norm(b)


def test_the_iteration_cap_is_honoured_and_reported():
    A, M, b = _system(seed=4)
    x, info, its = gmres(lambda v: A @ v, M, b, 1e-14, [(30, 4), (200, 10)], maxiter=7)
    assert its == 7 and info != 0
    assert np.linalg.norm(b - A @ x) > 1e-14 * np.linalg.norm(b)


def test_right_preconditioning_meets_the_true_tolerance_and_an_exact_inverse_takes_one_iteration():
    """``right``: GMRES on ``A M``; the stopping test is on the true residual, which the solution meets; the
    solution is the left-preconditioned one to the tolerance; with ``M = A^-1`` one iteration solves."""
    A, M, b = _system()
    x, info, its = gmres(lambda v: A @ v, M, b, 1e-10, [(50, 10)], 500, right=True)
    assert info == 0 and np.linalg.norm(b - A @ x) <= 1e-10 * np.linalg.norm(b)
    x_left, _, _ = gmres(lambda v: A @ v, M, b, 1e-10, [(50, 10)], 500)
    # solver-tolerance bound (docs/testing.md): measured 1.1e-4 x it
    np.testing.assert_allclose(x, x_left, rtol=0, atol=1e-8 * np.abs(x_left).max())
    Ainv = np.linalg.inv(A)
    x1, info1, its1 = gmres(lambda v: A @ v, lambda r: Ainv @ r, b, 1e-10, [(50, 10)], 500, right=True)
    assert (info1, its1) == (0, 1)
    np.testing.assert_allclose(A @ x1, b, rtol=0, atol=1e-10 * np.abs(b).max())


def test_fused_gram_schmidt_is_modified_gram_schmidt():
    from bem.solver.gmres import _orthogonalise

    rng = np.random.default_rng(7)
    n, col = 300, 4
    basis = np.empty((col + 2, n))
    q, _ = np.linalg.qr(rng.standard_normal((n, col + 1)))
    basis[: col + 1] = q.T
    w = rng.standard_normal(n)
    basis[col + 1] = w
    h = np.zeros(col + 2)
    before, after = _orthogonalise(basis, col, h)
    # the numpy iteration: project out one row after the other
    ref = w.copy()
    href = []
    for k in range(col + 1):
        href.append(float(q[:, k] @ ref))
        ref -= href[-1] * q[:, k]
    np.testing.assert_allclose(h[: col + 1], href, rtol=1e-12, atol=1e-12)
    assert h[col + 1] == 0.0  # rows beyond the new vector's projections are not touched
    np.testing.assert_allclose(basis[col + 1], ref, rtol=0, atol=1e-12)
    assert before == pytest.approx(np.linalg.norm(w), rel=1e-13)
    assert after == pytest.approx(np.linalg.norm(ref), rel=1e-12)
    assert np.abs(basis[: col + 1] @ basis[col + 1]).max() < 1e-12


@pytest.mark.parametrize("right", [False, True])
def test_a_breakdown_in_an_exact_krylov_space_returns_the_exact_solution(right):
    # A = I: the first Arnoldi vector spans the Krylov space, the next one vanishes (a lucky breakdown),
    # and the one step solves the system exactly
    b = np.random.default_rng(9).standard_normal(50)
    same = np.array  # A = M = I, each product a new array
    x, info, its = gmres(same, same, b, 1e-12, [(30, 3)], maxiter=100, right=right)
    assert info == 0 and its == 1
    np.testing.assert_allclose(x, b, rtol=0, atol=1e-14 * np.abs(b).max())
