"""The inverse creep filter of the viscoelastic operator.

With constant Poisson ratio the moving viscoelastic half-space is the elastic (instantaneous) one acting
on a creep-filtered pressure: ``w = A_el * (I + T) p`` with ``T p(x) = sum_j (k_j/V) int_0^inf
exp(-s/l_j) p(x + s) ds`` (wake lengths ``l_j = V lambda_j``; Fourier symbol ``sum kappa_j/(1 - i k_x l_j)``,
physics.md §3). The inverse of ``I + T`` is again a sum of causal exponential filters,
``(I + T)^{-1} = I + sum_r (beta_r/mu_r) E_{mu_r}``, ``E_mu q(x) = int_0^inf exp(-s/mu) q(x + s) ds``, with
``1/mu_r`` the zeros of ``F(u) = 1 + sum kappa_j/(1 - u l_j)`` and ``beta_r = -mu_r / F'(1/mu_r)``.
Each ``E_mu`` is applied exactly for piecewise-constant cells by a first-order recursion along x, so the
preconditioner ``(I + T)^{-1} C_el^{-1}`` costs one elastic circulant solve plus O(cells) per term.
Frame: :mod:`bem.conventions` (x = sliding direction, wake behind the load at -x).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from bem.material.prony import creep_to_relaxation
from bem.material.viscoelastic import CreepTerm, Material


@nb.njit(cache=True, nogil=True)
def _add_filters(q: np.ndarray, mu: np.ndarray, weight: np.ndarray, h: float, out: np.ndarray) -> None:
    """For each box of the (nb, nx, ny) arrays: ``out += sum_r weight_r (mu_r (1 - e^(-h/2mu_r)) q +
    e^(-h/2mu_r) t_r)`` with ``t_r`` the causal exponential integral from the right edge of each cell
    (first-order recursion towards -x, exact for piecewise-constant cells):
    ``t_i = mu (1 - a) q_{i+1} + a t_{i+1}``, ``a = e^(-h/mu)``, ``t_{nx-1} = 0``.
    """
    nb, nx, ny = q.shape
    for r in range(mu.size):
        a = math.exp(-h / mu[r])
        half = math.exp(-0.5 * h / mu[r])
        gain = mu[r] * (1.0 - a)
        local = weight[r] * mu[r] * (1.0 - half)
        tail = weight[r] * half
        for b in range(nb):
            for j in range(ny):
                t = 0.0
                for i in range(nx - 1, -1, -1):
                    out[b, i, j] += local * q[b, i, j] + tail * t
                    t = gain * q[b, i, j] + a * t


@dataclass(frozen=True)
class CreepFilter:
    """``(I + T)^{-1}`` as exponential filters of lengths ``mu`` (length) and weights ``beta/mu``."""

    h: float
    mu: np.ndarray
    weight: np.ndarray

    @classmethod
    def inverse_of(cls, material: Material, velocity: float, h: float) -> CreepFilter | None:
        """The inverse creep filter for cells of size ``h`` (length) at sliding speed ``velocity``
        (length/time), or None when the operator has no delayed part (elastic, V = 0 or V = inf).

        The zeros ``1/mu_r`` of ``F`` interlace the wake lengths: they are the relaxation times of the
        material's creep series in length units (``l_j = V lambda_j``), ``mu_r = V tau_r``, and the
        weights are ``beta_r/mu_r = -1/F'(1/mu_r) = -E_r/(E mu_r)``
        (:func:`bem.material.prony.creep_to_relaxation`: bracketed roots, residues from a sum; stable for
        any number of terms over hundreds of decades). Negligible amplitudes (``kappa_j <= NEGLIGIBLE``)
        are left out of this preconditioner.
        """
        if material.is_elastic or not (0.0 < velocity < np.inf):
            return None
        ell = material.wake_lengths(velocity)
        kappa = material.kappa
        in_length = Material(E=1.0, nu=material.nu,
                             terms=tuple(CreepTerm(k=float(kj / lj), lam=float(lj))
                                         for kj, lj in zip(kappa, ell, strict=True)))
        series = creep_to_relaxation(in_length)
        if not series.terms:
            return None
        mu = series.tau
        return cls(h=h, mu=mu, weight=-series.E / mu)

    def apply(self, q: np.ndarray) -> np.ndarray:
        """``(I + T)^{-1} q`` for a (..., nx, ny) array of cell values (axis -2 = x; a leading axis stacks
        independent boxes); compiled, releases the GIL."""
        q = np.ascontiguousarray(q, dtype=float)
        out = q.copy()
        _add_filters(q.reshape(-1, *q.shape[-2:]), self.mu, self.weight, float(self.h),
                     out.reshape(-1, *q.shape[-2:]))
        return out
