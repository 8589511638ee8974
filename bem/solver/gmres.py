"""Restarted, preconditioned GMRES for the contact solver's bordered systems (:mod:`bem.solver.contact`).

The iteration is that of :func:`scipy.sparse.linalg.gmres` (modified Gram-Schmidt Arnoldi on ``M A``,
Givens rotations; a cycle stops when the preconditioned residual ``|M (b - A x)|`` drops to ``rtol |M b|``,
then the true residual ``|b - A x| <= rtol |b|`` is checked, and the inner target is adapted as scipy does
when it is not met), with two differences that save operator products, which are what a contact solve
costs:

* the residual ``b - A x0`` of the start may be given (``r0``): the active-set iteration often has it from
  the product it computes anyway to check complementarity (:func:`bem.solver.active_set.active_set_solve`);
* the true residual that ends a solve may come from the caller's product (``check``): the active-set
  iteration multiplies the solution on all candidate cells to check complementarity, and its active part
  is ``A x``;
* the phases (a short restart, then a long one) continue one iteration: the residual and the adapted
  inner target carry over, where a second scipy call forms ``b - A x`` and resets the target;
* ``right``: right preconditioning (Arnoldi on ``A M``, the iterate ``x0 + M (V y)``), where the residual
  GMRES minimises is the true one, ``|b - A x|``, and its stopping test is on it. The contact solver uses
  it: a preconditioner that damps smooth residuals (the coupling of :class:`bem.solver.precondition.Coupling`)
  then no longer stops a cycle whose true residual has not converged (measured, left-preconditioned
  with the coupling: n = 100 field 23 -> 36 GMRES iterations, most cycles failing their true-residual
  check).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numba as nb
import numpy as np
from scipy.linalg import get_lapack_funcs

_LARTG = get_lapack_funcs("lartg", dtype=np.float64)


@nb.njit(cache=True, nogil=True, fastmath=True)
def _norm_dot(w: np.ndarray, v: np.ndarray) -> tuple[float, float]:
    """``(w . w, v . w)`` in one pass."""
    ww = 0.0
    vw = 0.0
    for i in range(w.size):
        ww += w[i] * w[i]
        vw += v[i] * w[i]
    return ww, vw


@nb.njit(cache=True, nogil=True, fastmath=True)
def _remove_then_dot(w: np.ndarray, v: np.ndarray, h: float, u: np.ndarray) -> float:
    """``w -= h v`` in place, returning ``u . w`` of the result (``u`` may be ``w``: its squared norm)."""
    d = 0.0
    for i in range(w.size):
        wi = w[i] - h * v[i]
        w[i] = wi
        d += u[i] * wi
    return d


def _orthogonalise(basis: np.ndarray, col: int, h: np.ndarray) -> tuple[float, float]:
    """Modified Gram-Schmidt of the new vector ``basis[col + 1]`` against ``basis[0..col]``, in place:
    ``h[k]`` = its projection on row ``k``, each projection's dot product formed in the pass that removes the
    previous one (one compiled pass per basis vector, where numpy takes three; the rows are passed one by
    one, as contiguous vectors, so that the passes vectorise). Returns the norms before and after."""
    w = basis[col + 1]
    before, d = _norm_dot(w, basis[0])
    for k in range(col + 1):
        h[k] = d
        d = _remove_then_dot(w, basis[k], d, basis[k + 1])
    # the last pass's dot product was with w itself: its squared norm
    return math.sqrt(before), math.sqrt(max(d, 0.0))


@nb.njit(cache=True, nogil=True, fastmath=True)
def _add_scaled(u: np.ndarray, v: np.ndarray, a: float) -> None:
    """``u += a v`` in place, without a temporary."""
    for i in range(u.size):
        u[i] += a * v[i]


def _combine(basis: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``sum_k y[k] basis[k]`` over the rows ``k < y.size`` (float64), one compiled pass per row, the rows
    passed as contiguous vectors as in :func:`_orthogonalise`."""
    u = np.zeros(basis.shape[1])
    for k in range(y.size):
        _add_scaled(u, basis[k], float(y[k]))
    return u


def gmres(matvec: Callable[[np.ndarray], np.ndarray], psolve: Callable[[np.ndarray], np.ndarray],
          b: np.ndarray, rtol: float, phases: Sequence[tuple[int, int]], maxiter: int,
          x0: np.ndarray | None = None, r0: np.ndarray | None = None,
          check: Callable[[np.ndarray], np.ndarray] | None = None, right: bool = False,
          basis_dtype: type = np.float64) -> tuple[np.ndarray, int, int]:
    """Solve ``A x = b`` (``matvec`` = ``A``, ``psolve`` = the preconditioner ``M ~ A^-1``) to
    ``|b - A x| <= rtol |b|``, left-preconditioned (scipy's iteration) or, ``right``, right-preconditioned.

    ``phases``: ``(restart, cycles)`` pairs run in order (GMRES(30) for a few cycles, then a longer
    restart), at most ``maxiter`` iterations in all; ``x0`` the start (default 0) and ``r0`` its residual
    ``b - A x0`` if known (else one product forms it); ``check``: ``A x`` computed another way for the
    true residual of a cycle that met its preconditioned target (the caller's own product, whose result it
    keeps; default ``matvec``). ``matvec`` and ``psolve`` may return a buffer they reuse: each result is
    copied or consumed before the next call. ``basis_dtype``: the Krylov basis's storage (``np.float32``
    halves the memory traffic of the orthogonalisation, the inner solves' cost besides the products, for a
    solve whose true residual is checked in double precision; the projections and the iterate stay
    float64). Returns ``(x, info, iterations)``: ``info`` 0
    when converged, else the number of cycles run (the true residual then did not meet the tolerance).
    """
    n = len(b)
    x = np.zeros(n) if x0 is None else np.array(x0, dtype=float)
    bnrm = float(np.linalg.norm(b))
    if bnrm == 0.0:
        return np.zeros(n), 0, 0
    atol = rtol * bnrm
    if r0 is None:
        r = b - matvec(x) if x.any() else b.copy()
    else:
        r = np.array(r0, dtype=float)
    if np.linalg.norm(r) < atol:
        return x, 0, 0
    eps = np.finfo(float).eps
    ptol_factor = 1.0
    ptol = (bnrm if right else float(np.linalg.norm(psolve(b)))) * min(1.0, rtol)
    its = cycles = 0
    for restart, count in phases:
        restart = min(restart, n)
        basis: np.ndarray = np.empty((restart + 1, n), dtype=basis_dtype)  # one row per vector, in order
        for _ in range(count):
            cycles += 1
            v0 = r if right else psolve(r)
            beta = float(np.linalg.norm(v0))
            np.divide(v0, beta, out=basis[0])
            h = np.zeros((restart, restart + 1))
            givens = np.zeros((restart, 2))
            s = np.zeros(restart + 1)
            s[0] = beta
            breakdown = False
            presid = beta
            for col in range(restart):
                w = basis[col + 1]
                w[...] = matvec(psolve(basis[col])) if right else psolve(matvec(basis[col]))
                h0, h1 = _orthogonalise(basis, col, h[col])
                h[col, col + 1] = h1
                if h1 <= eps * h0:
                    h[col, col + 1] = 0.0
                    breakdown = True
                else:
                    w /= h1
                for k in range(col):
                    c, sn = givens[k]
                    n0, n1 = h[col, k], h[col, k + 1]
                    h[col, k], h[col, k + 1] = c * n0 + sn * n1, -sn * n0 + c * n1
                c, sn, mag = _LARTG(h[col, col], h[col, col + 1])
                givens[col] = c, sn
                h[col, col], h[col, col + 1] = mag, 0.0
                s[col], s[col + 1] = c * s[col], -sn * s[col]
                presid = abs(s[col + 1])
                its += 1
                if presid <= ptol or breakdown or its >= maxiter:
                    break
            y = s[: col + 1].copy()
            if h[col, col] == 0.0:
                y[col] = 0.0
            for k in range(col, -1, -1):
                if y[k] != 0.0:
                    y[k] /= h[k, k]
                    y[:k] -= y[k] * h[k, :k]
            u = _combine(basis, y)
            x += psolve(u) if right else u
            r = b - (check if check is not None and presid <= ptol else matvec)(x)
            rnorm = float(np.linalg.norm(r))
            if rnorm <= atol:
                return x, 0, its
            if breakdown or its >= maxiter:
                return x, cycles, its
            ptol_factor = max(eps, 0.25 * ptol_factor) if presid <= ptol else min(1.0, 1.5 * ptol_factor)
            ptol = presid * min(ptol_factor, atol / rnorm)
    return x, cycles, its
