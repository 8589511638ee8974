"""Preconditioner pieces for the viscoelastic operator.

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

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.signal import lfilter
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from bem.material import Material
from bem.regions import _overlapping_pairs

if TYPE_CHECKING:  # operators imports this module
    from bem.operators import ContactOperator


@dataclass(frozen=True)
class CreepFilter:
    """``(I + T)^{-1}`` as exponential filters of lengths ``mu`` (length) and weights ``beta/mu``."""

    h: float
    mu: np.ndarray
    weight: np.ndarray

    @classmethod
    def inverse_of(cls, material: Material, velocity: float, h: float) -> CreepFilter | None:
        """The inverse creep filter, or None when the operator has no delayed part or the partial fractions
        are not real (then the caller falls back to the full circulant inverse)."""
        if material.is_elastic or not (0.0 < velocity < np.inf):
            return None
        kappa, ell = material.kappa, material.wake_lengths(velocity)
        scale = float(ell.max())
        lt = ell / scale  # u measured in 1/scale
        num = np.poly1d([1.0])
        for lj in lt:
            num = num * np.poly1d([-lj, 1.0])
        poly = num
        for j, kj in enumerate(kappa):
            term = np.poly1d([kj])
            for i, li in enumerate(lt):
                if i != j:
                    term = term * np.poly1d([-li, 1.0])
            poly = poly + term
        roots = np.roots(poly.coeffs)
        if np.any(np.abs(roots.imag) > 1e-10 * np.abs(roots)) or np.any(roots.real <= 0):
            return None
        u = roots.real
        dF = np.sum(kappa[None, :] * lt[None, :] / (1.0 - u[:, None] * lt[None, :]) ** 2, axis=1)
        mu = 1.0 / u
        beta = -mu / dF
        return cls(h=h, mu=mu * scale, weight=beta / (mu * scale))

    def apply(self, q: np.ndarray) -> np.ndarray:
        """``(I + T)^{-1} q`` for a (nx, ny) array of cell values (axis 0 = x)."""
        out = q.copy()
        rev = q[::-1]
        for mu, wgt in zip(self.mu, self.weight, strict=True):
            a = np.exp(-self.h / mu)
            half = np.exp(-0.5 * self.h / mu)
            # t_i = int from the right edge of cell i: t_i = mu (1 - a) q_{i+1} + a t_{i+1}
            t = lfilter([0.0, mu * (1.0 - a)], [1.0, -a], rev, axis=0)[::-1]
            out += wgt * (q * mu * (1.0 - half) + half * t)
        return out


#: Components of the active set within this many wake lengths of each other along x, with overlapping
#: y ranges, share one preconditioner box (their wake coupling, exp(-gap / wake length), is >= 5 %).
WAKE_REACH = 3.0


class ComponentPreconditioner:
    """Approximate ``A_SS^{-1}`` for active cells ``S`` (one boolean mask per region of ``op.plan``): the
    circulant inverse of each cluster's convolution on the bounding box of each *connected component* of
    its active cells (8-connected), followed by the inverse creep filter for a viscoelastic operator.

    One box around all active cells of a cluster (:meth:`bem.operators.ActiveSetOperator.precondition`)
    is a poor inverse when the box is mostly inactive: separate contacts in one merged region, or two
    lobes divided by the open strip along an envelope ridge. GMRES needed 1722 iterations in 7 solves for
    two contacts 0.55 apart at 96 cells (the cap is 1200 per solve); a box per component needs 32. A
    viscoelastic operator couples contacts along the sliding direction through the wake, which a shared
    box's creep filter partly captures: components whose y ranges overlap and whose x gap is within
    :data:`WAKE_REACH` wake lengths share one box (a row of three contacts 0.24 apart with a wake length
    0.18: 144 GMRES iterations with the shared box, 312 with one box each; the paper's Fig. 2 row, wake
    lengths <= 0.006 at spacing 1: 30 with one box each, 57 with one box for the row). Vectors are ordered
    as in :class:`bem.operators.ActiveSetOperator` (regions in order, each in C order of its active cells).
    """

    def __init__(self, op: ContactOperator, masks: list[np.ndarray]) -> None:
        from scipy.ndimage import label  # here, not at import: 47 ms of start-up for the CLI

        regions = op.plan.regions
        offsets = np.concatenate([[0], np.cumsum([int(m.sum()) for m in masks])])
        self.n = int(offsets[-1])
        self.creep_filter = op.creep_filter
        reach = 0.0
        if self.creep_filter is not None:
            reach = WAKE_REACH * float(op.material.wake_lengths(op.velocity).max()) / op.h
        self._parts = []
        for cl in op.clusters:
            gi, ii, jj = [], [], []
            for m in cl.members:
                ai, aj = np.nonzero(masks[m])
                gi.append(offsets[m] + np.arange(len(ai)))
                ii.append(ai + regions[m].i0 - cl.I0)
                jj.append(aj + regions[m].j0 - cl.J0)
            g, i, j = np.concatenate(gi), np.concatenate(ii), np.concatenate(jj)
            if len(g) == 0:
                continue
            i, j = i - i.min(), j - j.min()
            box = np.zeros((int(i.max()) + 1, int(j.max()) + 1), dtype=bool)
            box[i, j] = True
            lab, count = label(box, structure=np.ones((3, 3), dtype=bool))
            comp = lab[i, j] - 1
            if reach > 0 and count > 1:
                comp = _wake_groups(comp, i, j, count, reach)[comp]
            for k in np.unique(comp):
                sel = comp == k
                si, sj = i[sel], j[sel]
                shape = (int(si.max() - si.min()) + 1, int(sj.max() - sj.min()) + 1)
                self._parts.append((cl, g[sel], si - si.min(), sj - sj.min(), shape))

    def __call__(self, r: np.ndarray) -> np.ndarray:
        """``M r`` (pressure per unit length for a displacement vector ``r``)."""
        z = np.empty(self.n)
        for cl, g, si, sj, shape in self._parts:
            sub = np.zeros(shape)
            sub[si, sj] = r[g]
            q = cl.deconvolve(sub)
            if self.creep_filter is not None:
                q = self.creep_filter.apply(q)
            z[g] = q[si, sj]
        return z


def _wake_groups(comp: np.ndarray, i: np.ndarray, j: np.ndarray, count: int, reach: float) -> np.ndarray:
    """Group label per component (labels ``comp`` of the cells ``(i, j)``): components whose row ranges
    overlap and whose column ranges are within ``reach`` cells (one in the other's wake), directly or
    through others, form one group. The pairs come from the planner's x sweep (no count x count array)."""
    ext = []
    for idx in (i, j):
        lo, hi = np.full(count, np.iinfo(np.int64).max), np.full(count, np.iinfo(np.int64).min)
        np.minimum.at(lo, comp, idx)
        np.maximum.at(hi, comp, idx)
        ext.append((lo, hi))
    (xlo, xhi), (ylo, yhi) = ext
    boxes = np.column_stack([xlo, xhi + 1 + int(np.ceil(reach)), ylo, yhi + 1])
    a, b = _overlapping_pairs(boxes)
    _, group = connected_components(coo_matrix((np.ones(len(a)), (a, b)), shape=(count, count)),
                                    directed=False)
    return group
