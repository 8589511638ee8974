"""The creep wake of steady sliding as a recursive filter along ``x``: a factor of the viscoelastic
height-map operator whose restriction to a contact set can be inverted exactly, for the preconditioner of
the non-symmetric solve (:mod:`bem.surface.solver`).

The sliding operator's symbol is an elastic-like one times ``F(q_x) = 1 + sum_j kappa_j/(1 - i q_x tau_j)``,
``tau_j = V lambda_j`` (physics.md §3): a convolution along ``x`` with ``delta`` plus, per creep term, the
memory ``kappa_j/tau_j exp(-s/tau_j)`` of the pressure at ``x + s``, ``s > 0``. On the pixel grid
(pixel ``d``, pressure constant per pixel, collocated at centres) the memory has the weights
``kappa_j (1 - sqrt(a_j))`` on the pixel itself and ``kappa_j (1 - a_j) sqrt(a_j) a_j^(l - 1)`` on the
pixel ``l >= 1`` ahead, ``a_j = exp(-d/tau_j)`` (the exponential integrated over each pixel): the filter

    ``y_i = w_0 p_i + sum_j c_j m_ji``, ``m_ji = p_(i+1) + a_j m_j(i+1)``,

``w_0 = 1 + sum_j kappa_j (1 - sqrt(a_j))``, ``c_j = kappa_j (1 - a_j) sqrt(a_j)``, whose symbol
``F_d(k) = w_0 + sum_j c_j z/(1 - a_j z)``, ``z = exp(i k d)``, equals ``F`` at ``k = 0`` and to
``O((k d)^2)``. Restricted to a set ``S`` (``P F_d P^T``, lower triangular in the order of decreasing ``x``)
it is inverted by the same recursion, which solves for ``p_i`` on ``S`` and keeps the memory running over
the pixels outside it.

Why it helps (measured by ``tests/bem/test_surface_wake.py``'s GMRES counts): the inverse of ``F`` has the
memory ``(1 + kappa) tau``, and the circulant inverse of the whole operator restricted to the set loses it
where the set ends; splitting ``A ~ (P F_d P^T)(P S_d P^T)`` with ``S_d = A / F_d`` keeps the wake exact on
the set and leaves only the elastic-like factor to the circulant inverse.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from bem.material.viscoelastic import Material

#: The first pass of a periodic line's inverse runs over this many decay lengths ``-1/ln a`` (pixels) up to
#: the line's start, wrapping around a line shorter than that: on the set the memory decays by
#: ``a - c/w_0``, of modulus at most ``sqrt(a)``, so its error entering the second pass is below
#: ``exp(-WRAP_DECAYS/2)`` = 1e-7, the single precision the preconditioner is applied in.
WRAP_DECAYS = 32.0


@dataclass(frozen=True)
class WakeFilter:
    """The recursive wake filter of a sliding viscoelastic material on a grid of ``pixel`` (length):
    ``own`` = ``w_0``, ``weights`` = ``c_j``, ``decay`` = ``a_j`` (dimensionless, module docstring);
    ``periodic``: the lines wrap around (a periodic cell), else the memory starts at zero at the map's
    edge."""

    own: float
    weights: np.ndarray
    decay: np.ndarray
    periodic: bool

    def symbol(self, n: int, pixel: float) -> np.ndarray:
        """``F_d(k)`` (complex, dimensionless) at the ``n`` frequencies ``k = 2 pi fftfreq(n, pixel)``."""
        z = np.exp(2j * np.pi * np.fft.fftfreq(n))  # exp(i k d)
        memory = self.weights[:, None] * z[None, :] / (1.0 - self.decay[:, None] * z[None, :])
        return self.own + memory.sum(axis=0)

    def restricted_inverse(self, t: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """``p`` (same dtype and shape as ``t``, 0 outside ``mask``) with ``F_d p = t`` on ``mask`` (axis 0 =
        ``x``): the exact inverse of ``P F_d P^T`` (to ``exp(-WRAP_DECAYS/2)`` on a periodic line)."""
        mask = np.ascontiguousarray(mask, dtype=np.bool_)
        values = np.ascontiguousarray(t[mask], dtype=float)
        return self.solve_on_set(values, mask, row_offsets(mask), np.empty_like(t))

    def solve_on_set(
        self, values: np.ndarray, mask: np.ndarray, rows: np.ndarray, out: np.ndarray
    ) -> np.ndarray:
        """:meth:`restricted_inverse` of the field that is ``values`` (the set's pixels in C order) on
        ``mask`` and 0 elsewhere, ``rows`` its :func:`row_offsets`, into ``out`` (a real 2-D array of
        ``mask``'s shape, any precision, possibly a block of a larger grid): the set's vectors go in as
        they are, without a grid of their own."""
        if values.size == 0:  # an empty set: nothing to solve (and no value to read)
            out[...] = 0.0
            return out
        if self.periodic:
            longest = float(np.max(-1.0 / np.log(self.decay)))  # decay length in pixels
            lead = int(np.ceil(WRAP_DECAYS * longest))
        else:
            lead = 0
        _restricted_inverse(values, rows, mask, self.own, self.weights, self.decay, lead, out)
        return out


def row_offsets(mask: np.ndarray) -> np.ndarray:
    """Index of each row's first pixel of ``mask`` among its pixels in C order (``(nx,)``, int64)."""
    counts = np.count_nonzero(mask, axis=1)
    return np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)


@nb.njit(cache=True, nogil=True, fastmath=True)
def _restricted_inverse(
    values: np.ndarray, rows: np.ndarray, mask: np.ndarray, own: float, weights: np.ndarray,
    decay: np.ndarray, lead: int, out: np.ndarray,
) -> None:
    """Rows from the last to the first (the memory comes from larger ``x``), all columns at once; first
    ``lead`` rows ending at row 0 from zero memory, cyclically (the memory that wraps around), then every
    row. The right-hand side of row ``i`` is read from ``values`` at ``rows[i]`` on (the set's pixels in C
    order); after it, branch free over the columns (the mask as a factor), so that the row loops
    vectorise."""
    nx, ny = mask.shape
    nk = decay.size
    memory = np.zeros((nk, ny))
    p = np.empty(ny)
    inv_own = 1.0 / own
    last = max(values.size - 1, 0)
    for sweep in range(2):
        count = lead if sweep == 0 else nx
        for step in range(count):
            i = (count - 1 - step) % nx
            k = rows[i]
            for c in range(ny):
                # branch free (a contact set's edges make a branch unpredictable): a pixel off the set reads
                # its successor's value (or the last one's) and multiplies it by 0
                on = mask[i, c]
                p[c] = values[min(k, last)] * on
                k += on
            for j in range(nk):
                wj = weights[j]
                for c in range(ny):
                    p[c] -= wj * memory[j, c]
            for c in range(ny):
                p[c] *= inv_own * mask[i, c]
            if sweep == 1:
                for c in range(ny):
                    out[i, c] = p[c]
            for j in range(nk):
                aj = decay[j]
                for c in range(ny):
                    memory[j, c] = p[c] + aj * memory[j, c]


def wake_filter(material: Material, velocity: float, pixel: float, periodic: bool) -> WakeFilter | None:
    """The wake filter of ``material`` sliding at ``velocity`` (length/time) on pixels of ``pixel``
    (length); None when the operator has no wake (elastic material, ``velocity`` 0 or inf)."""
    if material.is_elastic or velocity == 0.0 or np.isinf(velocity):
        return None
    kappa = material.kappa
    decay = np.exp(-pixel / (velocity * material.lam))
    root = np.sqrt(decay)
    own = 1.0 + float(np.sum(kappa * (1.0 - root)))
    return WakeFilter(own, kappa * (1.0 - decay) * root, decay, bool(periodic))
