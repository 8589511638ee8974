"""Compliance operators ``w = A p`` on the candidate regions: exact FFT convolution within clusters of
near asperities, low-rank Chebyshev coupling between far clusters, and a dense matrix for small reference
problems.

Units: ``p`` in force/length², ``w`` in length (positive into the body); frame in :mod:`bem.conventions`.

Short / long range (the paper's idea, made precise). Two regions are *near* when their centre distance
is below :data:`FAR_RATIO` times the sum of their half-diagonals, or when the target lies in the source's
viscoelastic wake (behind it, overlapping its y-range, closer than :data:`WAKE_REACH` wake lengths
``V lambda_max``: there the delayed kernel varies on the cell scale across the wake line and is not
smooth). Near regions are grouped into clusters (connected components); each cluster is embedded in its
lattice bounding box and its operator is a zero-padded FFT convolution, exact for the discretisation.
Far pairs use tensor-product Chebyshev interpolation of the kernel with :data:`CHEB_NODES` nodes per
direction on both the source and the target box; for ``FAR_RATIO = 2`` the relative error of the far
contribution is below about ``4^-CHEB_NODES`` (tested in ``tests/bem/test_operators.py``).

Dense fields. The far node matrix grows like the square of the number of asperities; when it would have
more entries than the padded coarse FFT box (:meth:`ContactOperator._many_far_pairs`), the far pairs give
way to the precorrected-FFT grid of :mod:`bem.operator.farfield`: every region pair nearer than
``NEAR_RADIUS``
coarse spacings (and, for the isotropic grid of a delayed kernel, every wake pair) is coupled exactly, pair
by pair in small FFT blocks on the bounding boxes of the active cells (:mod:`bem.operator.nearfield`: near
pairs
may chain through a dense field, their cost does not), the grid couples the rest (relative error below
:data:`bem.operator.farfield.FAR_TOL` per pair), memory O(active cells + coarse box + near pairs).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from bem.conventions import EXP_TAIL
from bem.material.viscoelastic import Material
from bem.operator.boxfft import BoxBatch
from bem.operator.creep_filter import CreepFilter
from bem.operator.farfield import (
    GRID_SPACING,
    GRID_WAKE_PAIRS,
    GRID_WAKE_REACH,
    NEAR_RADIUS,
    CoarseGrid,
    GridPlan,
    grid_shape,
)
from bem.operator.influence import influence_at, influence_table
from bem.operator.nearfield import BlockSet, NearField, block_shape
from bem.plan.regions import Plan, Region, _overlapping_pairs, index_bounds

#: Far pairs: centre distance >= FAR_RATIO * (half-diagonal_a + half-diagonal_b).
FAR_RATIO = 2.0
#: A target closer than WAKE_REACH * V * lambda_max behind a source is in its wake (coupled exactly).
WAKE_REACH = EXP_TAIL
#: Chebyshev nodes per direction for far-pair coupling.
CHEB_NODES = 10
#: The precorrected-FFT far field (:mod:`bem.operator.farfield`) replaces the far pairs when their node
#: matrix has
#: more entries than this many times the padded coarse FFT box (:meth:`ContactOperator._many_far_pairs`)
DENSE_FIELD_RATIO = 1.0
#: ... and more than this many entries (below it both are cheap; the far pairs are then kept). Measured on
#: the 10-asperity field of benchmarks/bench_field.py (0.9 M far entries): far pairs 0.8 s, grid 0.4 s
#: elastic; no preset scene changes path at this floor (their far matrices are smaller).
DENSE_FIELD_MIN_ENTRIES = 100_000


@dataclass
class Cluster:
    """Regions coupled exactly, embedded in their lattice bounding box ``[I0, I0+Bx) x [J0, J0+By)``."""

    members: list[int]
    I0: int
    J0: int
    Bx: int
    By: int


def _cheb_nodes(lo: float, hi: float, n: int) -> np.ndarray:
    k = np.arange(n)
    return 0.5 * (lo + hi) + 0.5 * (hi - lo) * np.cos((2 * k + 1) * np.pi / (2 * n))


def _lagrange(nodes: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Lagrange basis of ``nodes`` evaluated at ``x``: shape (len(x), len(nodes)) (barycentric form)."""
    n = len(nodes)
    w = np.array([1.0 / np.prod(nodes[j] - np.delete(nodes, j)) for j in range(n)])
    d = x[:, None] - nodes[None, :]
    exact = np.isclose(d, 0.0, rtol=0.0, atol=1e-14 * max(1.0, np.abs(nodes).max()))
    d[exact] = 1.0
    t = w[None, :] / d
    out = t / t.sum(axis=1, keepdims=True)
    rows = exact.any(axis=1)
    out[rows] = exact[rows].astype(float)
    return out


@dataclass
class FarField:
    """Chebyshev interpolation data of one region: nodes and the cell-to-node interpolation matrices."""

    xn: np.ndarray
    yn: np.ndarray
    Lx: np.ndarray
    Ly: np.ndarray


class ContactOperator:
    """``w = A p`` over all candidate regions of a :class:`~bem.plan.regions.Plan`.

    ``long_range=False`` puts every region into one exact cluster (the reference for the long-range error).
    ``far``: ``"auto"`` (far pairs, or the grid when the far pairs would be many:
    :meth:`_many_far_pairs`), ``"pairs"`` (Chebyshev far pairs) or ``"grid"`` (precorrected FFT).
    ``wake`` (grid of a delayed kernel): ``"auto"`` (an isotropic grid with the wake pairs coupled exactly
    while they are at most :data:`bem.operator.farfield.GRID_WAKE_PAIRS` per region, else the row-sampled
    grid),
    ``"pairs"`` or ``"rows"`` (force one).
    """

    def __init__(self, material: Material, velocity: float, plan: Plan, long_range: bool = True,
                 far: str = "auto", wake: str = "auto") -> None:
        if far not in ("auto", "pairs", "grid"):
            raise ValueError(f"far = {far!r}: allowed 'auto', 'pairs' or 'grid'")
        if wake not in ("auto", "pairs", "rows"):
            raise ValueError(f"wake = {wake!r}: allowed 'auto', 'pairs' or 'rows'")
        self.material = material
        self.velocity = float(velocity)
        self.plan = plan
        self.h = plan.h
        self.creep_filter = CreepFilter.inverse_of(material, self.velocity, plan.h)
        regions = plan.regions
        n = len(regions)
        self.grid: CoarseGrid | None = None
        #: grid path: the near pairs ((m, 2) target, source) and the kernel table covering them
        self.near_pairs: np.ndarray | None = None
        self.near_table: np.ndarray | None = None
        pairs = None
        if long_range and n > 1:
            _, label = connected_components(coo_matrix(self._near_matrix(regions)), directed=False)
            if far == "grid" or (far == "auto" and self._many_far_pairs(regions, label)):
                pairs = self._grid_near_pairs(regions, wake=False)
                with_wake = not self.symmetric and wake != "rows"
                if with_wake:
                    both = self._grid_near_pairs(regions, wake=True)
                    with_wake = wake == "pairs" or len(both) - len(pairs) <= GRID_WAKE_PAIRS * n
                    pairs = both if with_wake else pairs
                graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
                _, label = connected_components(graph, directed=False)
                box = (min(r.i0 for r in regions), max(r.i0 + r.nx for r in regions),
                       min(r.j0 for r in regions), max(r.j0 + r.ny for r in regions))
                spacing, order = grid_shape(material, self.velocity, wake_pairs=with_wake)
                self.grid = CoarseGrid(material, self.velocity, self.h, box, spacing, order)
        else:
            label = np.zeros(n, dtype=int)
        self.clusters = self._build_clusters(regions, label)
        if self.grid is not None:
            assert pairs is not None  # the grid path lists its near pairs
            self._build_near_field(regions, pairs)
        self.cluster_of = np.empty(n, dtype=int)
        for c, cl in enumerate(self.clusters):
            self.cluster_of[cl.members] = c
        self.far_pairs: list[tuple[int, int]] = []
        if self.grid is None:
            fa, fb = np.nonzero(self.cluster_of[:, None] != self.cluster_of[None, :])
            self.far_pairs = list(zip(fa.tolist(), fb.tolist(), strict=True))
        self._far: dict[int, FarField] = {}
        self._far_slot: dict[int, tuple[int, int]] = {}
        self._far_matrix = np.zeros((0, 0))
        if self.far_pairs:
            self._build_far_field()
        self._full: ActiveSetOperator | None = None
        #: operator products so far (:meth:`ActiveSetOperator.matvec`, on the active cells or all candidates)
        self.products = 0

    @property
    def far_pair_count(self) -> int:
        """Ordered region pairs coupled by the far field (Chebyshev pairs or the precorrected grid)."""
        sizes = np.bincount(self.cluster_of)
        return int(len(self.cluster_of) ** 2 - (sizes**2).sum())

    # -- classification ------------------------------------------------------------------------
    @property
    def symmetric(self) -> bool:
        """Whether the operator is symmetric: elastic, fully relaxed (velocity 0) or instantaneous (velocity
        inf); otherwise it has a delayed (wake) part."""
        return self.material.is_elastic or self.velocity == 0.0 or not np.isfinite(self.velocity)

    def _near_matrix(self, regions: tuple[Region, ...]) -> np.ndarray:
        """Whether target ``a`` and source ``b`` must be coupled exactly (module docstring), symmetric,
        vectorised over all pairs."""
        h = self.h
        b = np.array([(r.i0, r.i0 + r.nx, r.j0, r.j0 + r.ny) for r in regions], dtype=float)
        x0, x1, y0, y1 = ((b[:, k] - 0.5) * h for k in range(4))
        cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
        half = 0.5 * np.hypot(x1 - x0, y1 - y0)
        dist = np.hypot(cx[:, None] - cx[None, :], cy[:, None] - cy[None, :])
        near = dist < FAR_RATIO * (half[:, None] + half[None, :])
        if not self.symmetric:
            reach = WAKE_REACH * self.velocity * float(self.material.lam.max())
            # target t behind source s (within the wake reach) and overlapping its y-range
            behind = (x0[:, None] < x1[None, :]) & (x0[None, :] - x1[:, None] < reach)
            overlap_y = (y0[:, None] < y1[None, :]) & (y0[None, :] < y1[:, None])
            near |= behind & overlap_y
        return near | near.T

    def _grid_near_pairs(self, regions: tuple[Region, ...], wake: bool) -> np.ndarray:
        """The pairs the precorrected grid must not couple (:mod:`bem.operator.farfield`), ``(target,
        source)``,
        (m, 2), each once: every ``(r, r)``, both orders of every pair whose box gap is below ``NEAR_RADIUS``
        coarse x-spacings, and with ``wake`` the *wake pairs* of an isotropic grid (target behind the source
        within ``GRID_WAKE_REACH`` wake lengths, y gap below ``NEAR_RADIUS`` spacings). Candidates from the
        planner's sweep over widened boxes (no n x n array), then the exact gaps."""
        reach = NEAR_RADIUS * GRID_SPACING
        b = np.array([(r.i0, r.i0 + r.nx, r.j0, r.j0 + r.ny) for r in regions], dtype=np.int64)
        n = len(b)
        wide = b + np.array([-1, 1, -1, 1]) * int(np.ceil(reach / 2 + 1))
        a, c = _overlapping_pairs(wide)
        gx = np.maximum(0, np.maximum(b[a, 0], b[c, 0]) - np.minimum(b[a, 1], b[c, 1]))
        gy = np.maximum(0, np.maximum(b[a, 2], b[c, 2]) - np.minimum(b[a, 3], b[c, 3]))
        keep = np.hypot(gx, gy) < reach
        a, c = a[keep], c[keep]
        own = np.arange(n)
        tgt, src = [own, a, c], [own, c, a]
        if wake:
            back = int(np.ceil(GRID_WAKE_REACH * self.velocity * float(self.material.lam.max()) / self.h))
            y = int(np.ceil(reach))
            # sources widened behind (-x) and in y, against the targets as they are
            both = np.concatenate([b + np.array([-back, 0, -y, y]), b])
            u, v = _overlapping_pairs(both)
            s_, t_ = np.minimum(u, v), np.maximum(u, v)
            cross = (s_ < n) & (t_ >= n)
            s_, t_ = s_[cross], t_[cross] - n
            behind = (b[t_, 0] < b[s_, 1]) & (b[s_, 0] - b[t_, 1] < back)
            close = np.maximum(b[t_, 2], b[s_, 2]) - np.minimum(b[t_, 3], b[s_, 3]) < y
            keep = behind & close & (s_ != t_)
            tgt.append(t_[keep])
            src.append(s_[keep])
        pairs = np.column_stack([np.concatenate(tgt), np.concatenate(src)])
        return np.unique(pairs, axis=0)

    def _build_near_field(self, regions: tuple[Region, ...], pairs: np.ndarray) -> None:
        """The near pairs of the grid path and the kernel table covering every offset between their cells
        (each active set couples them exactly: :class:`bem.operator.nearfield.NearField`)."""
        b = np.array([(r.i0, r.j0, r.nx, r.ny) for r in regions], dtype=np.int64)
        t, s_ = b[pairs[:, 0]], b[pairs[:, 1]]
        ex = int(np.max(np.maximum(t[:, 0] + t[:, 2] - s_[:, 0], s_[:, 0] + s_[:, 2] - t[:, 0]))) - 1
        ey = int(np.max(np.maximum(t[:, 1] + t[:, 3] - s_[:, 1], s_[:, 1] + s_[:, 3] - t[:, 1]))) - 1
        self.near_table = influence_table(self.material, self.velocity, self.h, ex, ey)
        self.near_pairs = pairs

    def _many_far_pairs(self, regions: tuple[Region, ...], label: np.ndarray) -> bool:
        """Whether the precorrected-FFT grid (:mod:`bem.operator.farfield`) is cheaper than the far-pair
        coupling:
        the far node-to-node matrix (entries ``(sum nodes)^2 - sum_clusters (nodes)^2``, built once with
        kernel evaluations, then one dense product per matvec) against the padded coarse FFT box (its
        nodes times :data:`DENSE_FIELD_RATIO`, and at least :data:`DENSE_FIELD_MIN_ENTRIES`). A dense
        field of many asperities takes the grid (memory O(cells)); a few far-apart ones keep the far
        pairs."""
        nodes = np.array([min(CHEB_NODES, r.nx) * min(CHEB_NODES, r.ny) for r in regions], dtype=float)
        per_cluster = np.bincount(label, weights=nodes)
        far_entries = nodes.sum() ** 2 - float((per_cluster**2).sum())
        bx = max(r.i0 + r.nx for r in regions) - min(r.i0 for r in regions)
        by = max(r.j0 + r.ny for r in regions) - min(r.j0 for r in regions)
        coarse = (2 * bx / GRID_SPACING) * (2 * by / GRID_SPACING)
        return far_entries > max(DENSE_FIELD_MIN_ENTRIES, DENSE_FIELD_RATIO * coarse)

    def _build_clusters(self, regions: tuple[Region, ...], label: np.ndarray) -> list[Cluster]:
        """Clusters (bounding boxes) and, without the grid, the kernel table they share: one table of the
        largest cluster's extent (each cluster's FFT uses its centre). The grid path couples near pairs
        only (:attr:`near_table`), so its clusters, which may chain over the whole field, need no table."""
        clusters = []
        for c in range(int(label.max()) + 1):
            members = [int(m) for m in np.flatnonzero(label == c)]
            I0 = min(regions[m].i0 for m in members)
            J0 = min(regions[m].j0 for m in members)
            Bx = max(regions[m].i0 + regions[m].nx for m in members) - I0
            By = max(regions[m].j0 + regions[m].ny for m in members) - J0
            clusters.append(Cluster(members, I0, J0, Bx, By))
        self.table: np.ndarray | None = None
        if self.grid is None:
            mx = max(cl.Bx for cl in clusters) - 1
            my = max(cl.By for cl in clusters) - 1
            self.table = influence_table(self.material, self.velocity, self.h, mx, my)
        return clusters

    def preconditioner_table(self, bx: int, by: int) -> np.ndarray:
        """Kernel table (length per unit pressure, offsets centred, extent ``(bx - 1, by - 1)``) of the
        circulant preconditioner on boxes up to ``(bx, by)`` cells: the operator's own kernel, or for a
        viscoelastic one with a creep filter the instantaneous elastic kernel (the filter does the rest,
        :mod:`bem.solver.precondition`). Cached upstream (:func:`bem.operator.influence.influence_table`)."""
        ex, ey = max(int(bx) - 1, 0), max(int(by) - 1, 0)
        if self.creep_filter is not None:
            return influence_table(replace(self.material, terms=()), 0.0, self.h, ex, ey)
        return influence_table(self.material, self.velocity, self.h, ex, ey)

    def _build_far_field(self) -> None:
        """Chebyshev data per region and one block matrix of node-to-node kernels for all far pairs.

        A block depends only on the two region shapes and their lattice shift, so repeated geometries
        (a regular row) share blocks; all distinct blocks are evaluated in one vectorised call.
        """
        h = self.h
        regions = self.plan.regions
        far_regions = sorted({p for pair in self.far_pairs for p in pair})
        for a in far_regions:
            r = regions[a]
            x, y = r.x(h), r.y(h)
            nx_, ny_ = min(CHEB_NODES, r.nx), min(CHEB_NODES, r.ny)
            xn = _cheb_nodes(x[0], x[-1], nx_) if nx_ < r.nx else x.copy()
            yn = _cheb_nodes(y[0], y[-1], ny_) if ny_ < r.ny else y.copy()
            self._far[a] = FarField(xn, yn, _lagrange(xn, x), _lagrange(yn, y))
        sizes = [len(self._far[a].xn) * len(self._far[a].yn) for a in far_regions]
        start = dict(zip(far_regions, np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(int), strict=True))
        self._far_slot = {a: (start[a], start[a] + n) for a, n in zip(far_regions, sizes, strict=True)}
        keys: dict[tuple[int, ...], tuple[int, int]] = {}
        for a, b in self.far_pairs:
            ra, rb = regions[a], regions[b]
            keys.setdefault((ra.nx, ra.ny, rb.nx, rb.ny, ra.i0 - rb.i0, ra.j0 - rb.j0), (a, b))
        xs, ys, shapes = [], [], []
        for a, b in keys.values():
            fa, fb = self._far[a], self._far[b]
            X = fa.xn[:, None, None, None] - fb.xn[None, None, :, None]
            Y = fa.yn[None, :, None, None] - fb.yn[None, None, None, :]
            X, Y = np.broadcast_arrays(X, Y)
            shapes.append(X.shape)
            xs.append(X.ravel())
            ys.append(Y.ravel())
        values = influence_at(self.material, self.velocity, h, np.concatenate(xs), np.concatenate(ys))
        blocks, k = {}, 0
        for key, shape in zip(keys, shapes, strict=True):
            n = int(np.prod(shape))
            blocks[key] = values[k : k + n].reshape(shape[0] * shape[1], shape[2] * shape[3])
            k += n
        total = int(sum(sizes))
        self._far_matrix = np.zeros((total, total))
        for a, b in self.far_pairs:
            ra, rb = regions[a], regions[b]
            blk = blocks[(ra.nx, ra.ny, rb.nx, rb.ny, ra.i0 - rb.i0, ra.j0 - rb.j0)]
            (a0, a1), (b0, b1) = self._far_slot[a], self._far_slot[b]
            self._far_matrix[a0:a1, b0:b1] = blk

    def _far_apply(self, p: list[np.ndarray], w: list[np.ndarray]) -> None:
        """Add the far-pair displacements to ``w`` (interpolate, couple node to node, interpolate back)."""
        moments = np.empty(self._far_matrix.shape[0])
        for a, (a0, a1) in self._far_slot.items():
            fa = self._far[a]
            moments[a0:a1] = (fa.Lx.T @ p[a] @ fa.Ly).ravel()
        nodal = self._far_matrix @ moments
        for a, (a0, a1) in self._far_slot.items():
            fa = self._far[a]
            w[a] += fa.Lx @ nodal[a0:a1].reshape(len(fa.xn), len(fa.yn)) @ fa.Ly.T

    def apply(self, p: list[np.ndarray]) -> list[np.ndarray]:
        """Displacements ``w`` (length) of all regions from their pressures ``p`` (list of (nx, ny))."""
        regions = self.plan.regions
        if self._full is None:
            self._full = ActiveSetOperator(self, [np.ones((r.nx, r.ny), dtype=bool) for r in regions])
        y = self._full.matvec(np.concatenate([q.ravel() for q in p]))
        off = self._full.offsets
        return [y[off[k] : off[k + 1]].reshape(r.nx, r.ny) for k, r in enumerate(regions)]

    def dense(self) -> np.ndarray:
        """The assembled matrix over all candidate cells (regions in order, each raveled C-order).

        Exact coupling for every pair (one cluster); for small reference problems only.
        """
        regions = self.plan.regions
        I0 = min(r.i0 for r in regions)
        J0 = min(r.j0 for r in regions)
        Bx = max(r.i0 + r.nx for r in regions) - I0
        By = max(r.j0 + r.ny for r in regions) - J0
        table = influence_table(self.material, self.velocity, self.h, Bx - 1, By - 1)
        ii = np.concatenate([np.repeat(r.i0 + np.arange(r.nx), r.ny) for r in regions])
        jj = np.concatenate([np.tile(r.j0 + np.arange(r.ny), r.nx) for r in regions])
        return table[ii[:, None] - ii[None, :] + Bx - 1, jj[:, None] - jj[None, :] + By - 1]


class ActiveSetOperator:
    """``A_SS`` restricted to the active cells ``S`` (one boolean mask per region), matrix-free.

    Vectors are the active cells of the regions in order, each region in C order. Within a cluster the
    product is an FFT convolution on the bounding box of the cluster's active cells only, so a contact
    much smaller than its candidate region costs accordingly; all clusters' boxes are transformed in
    stacks of equal padded shape (:class:`bem.operator.boxfft.BoxBatch`); between clusters the far pairs. On
    the
    grid path the near pairs are coupled on the bounding boxes of each region's active cells
    (:class:`bem.operator.nearfield.NearField`) and the rest by the precorrected grid
    (:mod:`bem.operator.farfield`).
    :meth:`precondition` (one circulant inverse per cluster box, far coupling left out) is the reference
    the fault harness swaps in for :class:`bem.solver.precondition.ComponentPreconditioner`.
    """

    def __init__(self, op: ContactOperator, masks: list[np.ndarray]) -> None:
        self.op = op
        self.masks = masks
        regions = op.plan.regions
        counts = [int(m.sum()) for m in masks]
        self.offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        self.n = int(self.offsets[-1])
        I, J = np.empty(self.n, dtype=np.int64), np.empty(self.n, dtype=np.int64)
        for m, (mask, r) in enumerate(zip(masks, regions, strict=True)):
            ai, aj = np.nonzero(mask)
            I[self.offsets[m] : self.offsets[m + 1]] = ai + r.i0
            J[self.offsets[m] : self.offsets[m + 1]] = aj + r.j0
        cl = np.repeat(op.cluster_of, counts)
        nc = len(op.clusters)
        i_lo, j_lo, i_hi, j_hi = index_bounds(cl, nc, I, J)
        empty = np.bincount(cl, minlength=nc) == 0
        i_lo[empty], j_lo[empty], i_hi[empty], j_hi[empty] = 0, 0, 0, 0
        self.box_shape = np.stack([i_hi - i_lo + 1, j_hi - j_lo + 1], axis=1)
        self._box_index = (cl, I - i_lo[cl], J - j_lo[cl])  # for precondition's boxes, built on first use
        self._pbatch: tuple[BoxBatch, np.ndarray] | None = None
        self.grid: GridPlan | None = None
        self.near: NearField | None = None
        if op.grid is None:
            self.batch = BoxBatch(self.box_shape, by_padded=True)
            self.flat = self.batch.flat_index(cl, I - i_lo[cl], J - j_lo[cl])
        elif self.n:
            self._near_field(op, I, J, np.repeat(np.arange(len(regions)), counts))

    def _near_field(self, op: ContactOperator, I: np.ndarray, J: np.ndarray, region: np.ndarray) -> None:
        """Grid path: the near pairs coupled exactly on the bounding boxes of each region's active cells
        (:class:`bem.operator.nearfield.NearField`, blocks sized to the active contacts) and the grid's share
        of the
        same pairs to subtract (:meth:`bem.operator.farfield.CoarseGrid.precorrection`)."""
        assert op.grid is not None and op.near_table is not None  # the grid path builds both
        n_reg = len(op.plan.regions)
        lo_i, lo_j, hi_i, hi_j = index_bounds(region, n_reg, I, J)
        used = np.flatnonzero(np.bincount(region, minlength=n_reg) > 0)
        index = np.full(n_reg, -1)
        index[used] = np.arange(len(used))
        boxes = np.column_stack([lo_i[used], lo_j[used], hi_i[used] - lo_i[used] + 1,
                                 hi_j[used] - lo_j[used] + 1])
        pairs = index[op.near_pairs]
        pairs = pairs[(pairs >= 0).all(axis=1)]
        box = index[region]
        self.near = NearField(BlockSet(boxes, block_shape(boxes[:, 2:])), op.near_table, pairs)
        self.flat = self.near.blocks.locate(box, I - boxes[box, 0], J - boxes[box, 1])
        self.grid = op.grid.plan(I, J, box, op.grid.precorrection(boxes, pairs))

    def _scatter_regions(self, x: np.ndarray) -> list[np.ndarray]:
        out = []
        for m, mask in enumerate(self.masks):
            a = np.zeros(mask.shape)
            a[mask] = x[self.offsets[m] : self.offsets[m + 1]]
            out.append(a)
        return out

    @staticmethod
    def _boxes(batch: BoxBatch, flat: np.ndarray, x: np.ndarray) -> np.ndarray:
        buf = np.zeros(batch.size)
        buf[flat] = x
        return buf

    def matvec(self, x: np.ndarray) -> np.ndarray:
        """``A_SS x`` (length per unit pressure times x)."""
        if self.n == 0:
            return np.zeros(0)
        self.op.products += 1
        if self.near is None:
            assert self.op.table is not None  # without the grid the operator keeps its cluster table
            y = self.batch.convolve(self._boxes(self.batch, self.flat, x), self.op.table)[self.flat]
        else:
            buf = np.zeros(self.near.blocks.size)
            buf[self.flat] = x
            y = self.near.apply(buf)[self.flat]
        if self.op.far_pairs:
            w = [np.zeros(m.shape) for m in self.masks]
            self.op._far_apply(self._scatter_regions(x), w)
            y += np.concatenate([w[m][mask] for m, mask in enumerate(self.masks)])
        if self.grid is not None:
            y += self.grid.far(x)
        return y

    def precondition(self, r: np.ndarray) -> np.ndarray:
        """Approximate ``A_SS^{-1} r`` on each cluster's active box: the circulant inverse of the operator,
        or, for a viscoelastic operator, the elastic circulant inverse followed by the inverse creep filter
        (:mod:`bem.solver.precondition`) on the box (zero beyond it, so the wake does not wrap around). The
        coupling between clusters (far pairs or grid) is left out."""
        if self._pbatch is None:
            pbatch = BoxBatch(self.box_shape)
            self._pbatch = pbatch, pbatch.flat_index(*self._box_index)
        pbatch, pflat = self._pbatch
        table = self.op.preconditioner_table(*self.box_shape.max(axis=0))
        q = pbatch.convolve(self._boxes(pbatch, pflat, r), table, inverse=True)
        if self.op.creep_filter is not None:
            for stack, members in pbatch.views(q):  # members share one box shape
                bx, by = self.box_shape[members[0]]
                stack[:, :bx, :by] = self.op.creep_filter.apply(stack[:, :bx, :by])
        return q[pflat]
