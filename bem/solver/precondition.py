"""Preconditioners of the active-set operator; the creep filter they apply is
:mod:`bem.operator.creep_filter`.

The preconditioner of an active set (:class:`ComponentPreconditioner`) inverts each contact component on its
own box; for a symmetric operator it then adds the components' coupling as point loads
(:class:`Coupling`), the mean-field model of a field of contacts. For a viscoelastic field the small
components' boxes are inverted exactly instead (:class:`ExactBlocks`, the LU factors of each box's own block
of the operator), whose filtered circulant inverses differ too much from contact to contact.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg as sla
from scipy.linalg import lapack
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from bem.operator.boxfft import BoxBatch
from bem.operator.influence import influence_table
from bem.plan.regions import _overlapping_pairs, index_bounds, point_compliance

if TYPE_CHECKING:
    from bem.operator.contact_operator import ContactOperator


#: Components of the active set within this many wake lengths of each other along x, with overlapping
#: y ranges, share one preconditioner box (their wake coupling, exp(-gap / wake length), is >= 5 %).
WAKE_REACH = 3.0


#: Most components for which :class:`Coupling` is formed (a dense matrix and its LU factors per active set:
#: 2000 components, 32 MB and about 0.3 s).
COUPLING_MAX_COMPONENTS = 2000


class Coupling:
    """The coupling between the components of a :class:`ComponentPreconditioner`, added to its local
    inverse ``M`` (Woodbury): component ``b`` (cells ``S_b``, centre ``c_b``) of total load
    ``L_b = h^2 sum_{S_b} p`` raises the surface under component ``a`` uniformly by ``C_ab L_b``,
    ``C_ab = F(r_ab) / (pi E* r_ab)`` (a point load; ``F`` the engaged compliance of
    :func:`bem.plan.regions.engaged_compliance`, constant for the symmetric operators this is used for;
    ``C_aa =
    0``, the local inverse holds a component's own response). With ``A ~ M^-1 + E C L^T`` (``E`` spreads a
    value uniformly over a component) the inverse is ``M - V (I + C S)^-1 C L^T M``, ``V = M E`` (the local
    response to a uniform unit displacement: one application of ``M`` to ones gives it for all components,
    their boxes being disjoint) and ``S = L^T V`` (each component's stiffness). Cost per application:
    O(cells) and one solve with the LU factors of ``I + C S``.

    Used with right-preconditioned GMRES (:func:`bem.solver.gmres.gmres`) for symmetric operators only: the
    isotropic point load is no model of the viscoelastic operator's directional wake coupling (measured on
    benchmarks/bench_field.py: docs/performance.md, design decisions).
    """

    def __init__(self, op: ContactOperator, local: ComponentPreconditioner, box: np.ndarray, I: np.ndarray,
                 J: np.ndarray) -> None:
        nb = int(box.max()) + 1
        h = op.h
        self.box, self.h2 = box, h * h
        self.response = local.local(np.ones(local.n))  # V on each component's cells
        stiffness = self.h2 * np.bincount(box, weights=self.response, minlength=nb)
        count = np.bincount(box, minlength=nb)
        x = np.bincount(box, weights=I, minlength=nb) * h / count
        y = np.bincount(box, weights=J, minlength=nb) * h / count
        r = np.hypot(x[:, None] - x[None, :], y[:, None] - y[None, :])
        np.fill_diagonal(r, np.inf)
        self.C = point_compliance(op.material, op.velocity, r)
        np.fill_diagonal(self.C, 0.0)
        K = self.C * stiffness[None, :]
        K[np.diag_indices(nb)] += 1.0
        self.lu = sla.lu_factor(K)

    def correct(self, z: np.ndarray) -> np.ndarray:
        """``z - V (I + C S)^-1 C L^T z`` for the local inverse ``z = M r``."""
        loads = self.h2 * np.bincount(self.box, weights=z, minlength=len(self.C))
        y = sla.lu_solve(self.lu, self.C @ loads)
        return z - self.response * y[self.box]


#: Preconditioner boxes of a delayed (viscoelastic) operator with at most this many active cells are
#: inverted exactly (:class:`ExactBlocks`) when the active set has two or more boxes, smallest first while
#: their factors fit in EXACT_BLOCK_MEMORY bytes (double precision). An LU of 1024 cells is 0.7 GFlop; the
#: 1000-asperity field of benchmarks/bench_field.py holds 370 MB of factors (docs/performance.md, design
#: decisions).
EXACT_BLOCK_CELLS = 1024
EXACT_BLOCK_MEMORY = 2**29


class ExactBlocks:
    """The exact inverse of a delayed operator's own block ``A_bb`` on each of several small preconditioner
    boxes ``b``: the LU factors of the block, its entries taken from the operator's kernel table
    (:func:`bem.operator.influence.influence_table`, the same discretisation as the operator), in double
    precision
    (right-preconditioned GMRES forms its iterate through the preconditioner, so a rounded one would cap the
    attainable residual).

    Why: each component's circulant inverse followed by the inverse creep filter is a good inverse of
    that component alone (a single viscoelastic contact at c = 5, De = 1: 9 GMRES iterations to 1e-6),
    but its error depends on the contact's size and shape relative to the wake length, so the preconditioned
    spectra of many unequal contacts differ and GMRES has to resolve all of them at once. On the solved
    active sets of benchmarks/bench_field.py's viscoelastic fields it took 19 / 27 / 87 iterations to 1e-6
    at n = 10 / 100 / 1000 (elastic 11 / 12 / 17). With each component's exact block inverse: 5 (n = 10) and
    7 (n = 100). The components' coupling does not account for the difference: an exact coarse space of
    1, 3 or 6 modes per component (uniform, tilts, curvatures) left n = 100 at 27-29 iterations.

    ``cells``: for each box the indices of its cells in the active-set vector, at lattice positions
    ``I``, ``J``; ``previous``: the blocks of the last active set, whose factors are reused for boxes of the
    same shape if they are of the same kernel (material, velocity and cell size; the block depends only on
    the cells' relative positions; late active sets change few contacts, and a grown plan keeps most).
    """

    def __init__(self, op: ContactOperator, cells: list[np.ndarray], I: np.ndarray, J: np.ndarray,
                 previous: ExactBlocks | None = None) -> None:
        ex = max(int(np.ptp(I[c])) for c in cells)
        ey = max(int(np.ptp(J[c])) for c in cells)
        # offset (di, dj) is entry di * width + dj + centre of the flat table, so a block is one difference
        # of the cells' keys i * width + j
        width = 2 * ey + 1
        table = influence_table(op.material, op.velocity, op.h, ex, ey).ravel()
        centre = ex * width + ey
        self.kernel = (op.material, float(op.velocity), float(op.h))
        same = previous is not None and previous.kernel[0] is op.material and previous.kernel[1:] == \
            self.kernel[1:]
        known = previous.factors if same and previous is not None else {}
        self.cells = cells
        self.factors: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}  # by the shape of a box's cells
        self.lu: list[tuple[np.ndarray, np.ndarray]] = []
        for c in cells:
            name = np.stack([I[c] - I[c[0]], J[c] - J[c[0]]]).astype(np.int64).tobytes()
            lu = known.get(name)
            if lu is None:
                key = I[c].astype(np.int64) * width + J[c]
                factors, piv, info = lapack.dgetrf(table.take(key[:, None] - key[None, :] + centre),
                                                   overwrite_a=1)
                if info != 0:
                    raise np.linalg.LinAlgError(f"a singular block of the operator ({len(c)} cells)")
                lu = (factors, piv)
            self.factors[name] = lu
            self.lu.append(lu)

    def solve(self, r: np.ndarray, out: np.ndarray) -> None:
        """``out[c] = A_bb^-1 r[c]`` (pressure, force/length^2, for displacements ``r``, length) on every
        box's cells ``c``."""
        for c, (factors, piv) in zip(self.cells, self.lu, strict=True):
            out[c] = lapack.dgetrs(factors, piv, r[c])[0]


class ComponentPreconditioner:
    """Approximate ``A_SS^{-1}`` for active cells ``S`` (one boolean mask per region of ``op.plan``): the
    circulant inverse of the preconditioner kernel (``op.preconditioner_table``) on the bounding box of each
    *connected component* of the active cells (8-connected, within a region), followed by the inverse
    creep filter for a viscoelastic operator (on each box, not its FFT padding); all boxes transformed in
    stacks (:class:`bem.operator.boxfft.BoxBatch`).

    One box around all active cells of a cluster
    (:meth:`bem.operator.contact_operator.ActiveSetOperator.precondition`)
    is a poor inverse when the box is mostly inactive: separate contacts in one merged region, or two
    lobes divided by the open strip along an envelope ridge. GMRES needed 1722 iterations in 7 solves for
    two contacts 0.55 apart at 96 cells (the cap is 1200 per solve); a box per component needs 32. A
    viscoelastic operator couples contacts along the sliding direction through the wake, which a shared
    box's creep filter partly captures: components of one cluster whose y ranges overlap and whose x gap
    is within :data:`WAKE_REACH` wake lengths share one box (a row of three contacts 0.24 apart with a
    wake length 0.18: 144 GMRES iterations with the shared box, 312 with one box each; the paper's Fig. 2
    row, wake lengths <= 0.006 at spacing 1: 30 with one box each, 57 with one box for the row). Vectors
    are ordered as in :class:`bem.operator.contact_operator.ActiveSetOperator` (regions in order, each in C
    order of its
    active cells).

    ``coupled``: add the components' coupling (:class:`Coupling`; for symmetric operators, and only with
    2 to :data:`COUPLING_MAX_COMPONENTS` components): :attr:`coupling` is then set. The boxes chosen by
    :func:`_exact_boxes` (viscoelastic fields) are inverted exactly instead: :attr:`exact`
    (:class:`ExactBlocks`; ``previous``, the preconditioner of the last active set, lends its factors).
    """

    def __init__(self, op: ContactOperator, masks: list[np.ndarray], coupled: bool = False,
                 previous: ComponentPreconditioner | None = None) -> None:
        from scipy.ndimage import label  # here, not at import: 47 ms of start-up for the CLI

        regions = op.plan.regions
        counts = np.array([int(m.sum()) for m in masks], dtype=np.int64)
        self.n = int(counts.sum())
        self.creep_filter = op.creep_filter
        self.coupling: Coupling | None = None
        self.exact: ExactBlocks | None = None
        self.batch, self.flat, self.box_shape = None, np.zeros(0, dtype=np.int64), np.zeros((0, 2))
        self.fft_cells = np.zeros(0, dtype=np.int64)
        if self.n == 0:
            return
        # one labelling for all regions: their masks stacked along x, an empty row between two
        starts = np.concatenate([[0], np.cumsum([m.shape[0] + 1 for m in masks])[:-1]])
        strip = np.zeros((int(starts[-1]) + masks[-1].shape[0], max(m.shape[1] for m in masks)), dtype=bool)
        for s0, mask in zip(starts, masks, strict=True):
            strip[s0 : s0 + mask.shape[0], : mask.shape[1]] = mask
        lab, count = label(strip, structure=np.ones((3, 3), dtype=bool))
        cells = [np.nonzero(mask) for mask in masks]
        comp = np.concatenate([lab[s0 + ai, aj] for s0, (ai, aj) in zip(starts, cells, strict=True)]) - 1
        I = np.concatenate([ai + r.i0 for (ai, _), r in zip(cells, regions, strict=True)])
        J = np.concatenate([aj + r.j0 for (_, aj), r in zip(cells, regions, strict=True)])
        if self.creep_filter is not None and count > 1:
            reach = WAKE_REACH * float(op.material.wake_lengths(op.velocity).max()) / op.h
            cluster = np.zeros(count, dtype=np.int64)
            cluster[comp] = np.repeat(op.cluster_of, counts)
            comp = _wake_groups(comp, I, J, count, reach, cluster)[comp]
        _, box = np.unique(comp, return_inverse=True)
        box = box.ravel()
        nb = int(box.max()) + 1
        sizes = np.bincount(box, minlength=nb)
        exact = _exact_boxes(op, sizes)
        if exact.any():
            split = np.split(np.argsort(box, kind="stable"), np.cumsum(sizes)[:-1])
            self.exact = ExactBlocks(op, [split[b] for b in np.flatnonzero(exact)], I, J,
                                     None if previous is None else previous.exact)
        self.fft_cells = np.flatnonzero(~exact[box])
        if len(self.fft_cells):
            fft_box = (np.cumsum(~exact) - 1)[box[self.fft_cells]]
            fi, fj = I[self.fft_cells], J[self.fft_cells]
            nf = int(fft_box.max()) + 1
            i_lo, j_lo, i_hi, j_hi = index_bounds(fft_box, nf, fi, fj)
            self.box_shape = np.stack([i_hi - i_lo + 1, j_hi - j_lo + 1], axis=1)
            self.table = op.preconditioner_table(*self.box_shape.max(axis=0))
            self.batch = BoxBatch(self.box_shape)
            self.flat = self.batch.flat_index(fft_box, fi - i_lo[fft_box], fj - j_lo[fft_box])
        if coupled and 1 < nb <= COUPLING_MAX_COMPONENTS:
            self.coupling = Coupling(op, self, box, I, J)

    def __call__(self, r: np.ndarray) -> np.ndarray:
        """``M r`` (pressure per unit length for a displacement vector ``r``), the coupling included."""
        z = self.local(r)
        return z if self.coupling is None else self.coupling.correct(z)

    def local(self, r: np.ndarray) -> np.ndarray:
        """Each component's own inverse applied to ``r`` (no coupling)."""
        z = np.zeros(self.n)
        if self.exact is not None:
            self.exact.solve(r, z)
        if self.batch is not None:
            buf = np.zeros(self.batch.size)
            buf[self.flat] = r[self.fft_cells]
            q = self.batch.convolve(buf, self.table, inverse=True)
            if self.creep_filter is not None:
                for stack, members in self.batch.views(q):  # members share one box shape
                    bx, by = self.box_shape[members[0]]
                    stack[:, :bx, :by] = self.creep_filter.apply(stack[:, :bx, :by])
            z[self.fft_cells] = q[self.flat]
        return z


def _exact_boxes(op: ContactOperator, cells: np.ndarray) -> np.ndarray:
    """Which preconditioner boxes (``cells`` active cells each) get :class:`ExactBlocks`: for a delayed
    operator whose longest wake spans at least one cell, with two or more boxes, those with at most
    :data:`EXACT_BLOCK_CELLS` cells, smallest first while their factors fit in :data:`EXACT_BLOCK_MEMORY`.

    A single box keeps the circulant inverse and creep filter, which converge well alone (with exact
    blocks on every active set the sphere at c = 1000, De = 1 of tests/bem/test_contact_viscoelastic.py does
    not settle within 200 active-set iterations). A wake shorter than a cell leaves the filter nearly a
    scalar, the circulant inverse then as good as an elastic one (docs/performance.md, design decisions).
    """
    exact = np.zeros(len(cells), dtype=bool)
    if op.symmetric or len(cells) < 2 or float(op.material.wake_lengths(op.velocity).max()) < op.h:
        return exact
    small = np.flatnonzero(cells <= EXACT_BLOCK_CELLS)
    small = small[np.argsort(cells[small], kind="stable")]
    fits = np.cumsum(8.0 * cells[small].astype(float) ** 2) <= EXACT_BLOCK_MEMORY
    exact[small[fits]] = True
    return exact


def _wake_groups(comp: np.ndarray, i: np.ndarray, j: np.ndarray, count: int, reach: float,
                 cluster: np.ndarray) -> np.ndarray:
    """Group label per component (labels ``comp`` of the cells ``(i, j)``, ``cluster`` per component):
    components of one cluster whose row ranges overlap and whose column ranges are within ``reach`` cells
    (one in the other's wake), directly or through others, form one group. The pairs come from the
    planner's x sweep (no count x count array)."""
    xlo, ylo, xhi, yhi = index_bounds(comp, count, i, j)
    boxes = np.column_stack([xlo, xhi + 1 + int(np.ceil(reach)), ylo, yhi + 1])
    a, b = _overlapping_pairs(boxes)
    keep = cluster[a] == cluster[b]
    a, b = a[keep], b[keep]
    _, group = connected_components(coo_matrix((np.ones(len(a)), (a, b)), shape=(count, count)),
                                    directed=False)
    return group
