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
contribution is below about ``4^-CHEB_NODES`` (tested in ``tests/test_operators.py``).

Dense fields. The far node matrix grows like the square of the number of asperities; when it would have
more entries than the padded FFT box of the whole system, every region goes into one cluster instead:
one zero-padded FFT over the bounding box (products restricted to the active cells' box), memory O(box),
the viscoelastic wake exact (:meth:`ContactOperator._dense_field`).
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from bem import parallel
from bem.conventions import EXP_TAIL
from bem.influence import influence_at, influence_table
from bem.material import Material
from bem.precondition import CreepFilter
from bem.regions import Plan, Region

#: Far pairs: centre distance >= FAR_RATIO * (half-diagonal_a + half-diagonal_b).
FAR_RATIO = 2.0
#: A target closer than WAKE_REACH * V * lambda_max behind a source is in its wake (coupled exactly).
WAKE_REACH = EXP_TAIL
#: Chebyshev nodes per direction for far-pair coupling.
CHEB_NODES = 10
#: One FFT over the whole system replaces the far pairs when their node matrix has more entries than this
#: many times the padded FFT box (:meth:`ContactOperator._dense_field`).
DENSE_FIELD_RATIO = 1.0
#: ... and more than this many entries (below it both are cheap; the far pairs are then kept). A delayed
#: (viscoelastic) far entry costs an adaptive quadrature, a table entry of the FFT kernel a recursion step,
#: so the delayed kernel switches earlier.
DENSE_FIELD_MIN_ENTRIES = 1_000_000
DENSE_FIELD_MIN_ENTRIES_DELAYED = 100_000
#: Kernel FFTs kept (keyed by kernel table and box shape; the table is held so its id stays unique).
KERNEL_HAT_CACHE = 64
_KERNEL_HAT: OrderedDict[tuple[int, int, int], tuple[np.ndarray, np.ndarray]] = OrderedDict()
_KERNEL_HAT_LOCK = threading.Lock()  # cases may run in threads (elastowear sweep)


def _fft_shape(bx: int, by: int) -> tuple[int, int]:
    return sfft.next_fast_len(2 * bx - 1, real=True), sfft.next_fast_len(2 * by - 1, real=True)


def _kernel_hat(table: np.ndarray, bx: int, by: int) -> np.ndarray:
    """FFT of the circulant embedding of a kernel ``table`` (offsets centred) for a (bx, by) box acting on
    itself. Cached per table (tables are themselves cached by :mod:`bem.influence`), so a warm rerun of
    the same problem transforms no kernel again."""
    key = (id(table), bx, by)
    with _KERNEL_HAT_LOCK:
        hit = _KERNEL_HAT.get(key)
        if hit is not None and hit[0] is table:
            _KERNEL_HAT.move_to_end(key)
            return hit[1]
    cx, cy = (table.shape[0] - 1) // 2, (table.shape[1] - 1) // 2
    sub = table[cx - (bx - 1) : cx + bx, cy - (by - 1) : cy + by]
    mx, my = _fft_shape(bx, by)
    emb = np.zeros((mx, my))
    emb[: 2 * bx - 1, : 2 * by - 1] = sub
    emb = np.roll(emb, (-(bx - 1), -(by - 1)), axis=(0, 1))
    khat = sfft.rfft2(emb, workers=parallel.FFT_WORKERS)
    with _KERNEL_HAT_LOCK:
        _KERNEL_HAT[key] = (table, khat)
        while len(_KERNEL_HAT) > KERNEL_HAT_CACHE:
            _KERNEL_HAT.popitem(last=False)
    return khat


@dataclass
class Cluster:
    """Regions coupled exactly, embedded in their lattice bounding box ``[I0, I0+Bx) x [J0, J0+By)``."""

    members: list[int]
    I0: int
    J0: int
    Bx: int
    By: int
    table: np.ndarray
    prec_table: np.ndarray

    def convolve(self, p: np.ndarray) -> np.ndarray:
        """``w = A p`` for a box array ``p`` of any shape (bx, by) <= (Bx, By) acting on itself."""
        bx, by = p.shape
        khat = _kernel_hat(self.table, bx, by)
        mx, my = _fft_shape(bx, by)
        ph = sfft.rfft2(p, s=(mx, my), workers=parallel.FFT_WORKERS)
        w = sfft.irfft2(ph * khat, s=(mx, my), workers=parallel.FFT_WORKERS)
        return w[:bx, :by]

    def deconvolve(self, r: np.ndarray) -> np.ndarray:
        """Circulant inverse of the preconditioner kernel on the same box (the operator's own kernel, or the
        instantaneous elastic one when a creep filter completes the preconditioner)."""
        bx, by = r.shape
        khat = _kernel_hat(self.prec_table, bx, by)
        mx, my = _fft_shape(bx, by)
        rh = sfft.rfft2(r, s=(mx, my), workers=parallel.FFT_WORKERS)
        z = sfft.irfft2(rh / khat, s=(mx, my), workers=parallel.FFT_WORKERS)
        return z[:bx, :by]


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
    """``w = A p`` over all candidate regions of a :class:`~bem.regions.Plan`.

    ``long_range=False`` puts every region into one exact cluster (the reference for the long-range error).
    """

    def __init__(self, material: Material, velocity: float, plan: Plan, long_range: bool = True) -> None:
        self.material = material
        self.velocity = float(velocity)
        self.plan = plan
        self.h = plan.h
        self.creep_filter = CreepFilter.inverse_of(material, self.velocity, plan.h)
        regions = plan.regions
        n = len(regions)
        if long_range and n > 1:
            _, label = connected_components(coo_matrix(self._near_matrix(regions)), directed=False)
            if self._dense_field(regions, label):
                label = np.zeros(n, dtype=int)
        else:
            label = np.zeros(n, dtype=int)
        self.clusters = self._build_clusters(regions, label)
        self.cluster_of = np.empty(n, dtype=int)
        for c, cl in enumerate(self.clusters):
            self.cluster_of[cl.members] = c
        fa, fb = np.nonzero(self.cluster_of[:, None] != self.cluster_of[None, :])
        self.far_pairs = list(zip(fa.tolist(), fb.tolist(), strict=True))
        self._far: dict[int, FarField] = {}
        self._far_slot: dict[int, tuple[int, int]] = {}
        self._far_matrix = np.zeros((0, 0))
        if self.far_pairs:
            self._build_far_field()

    # -- classification ------------------------------------------------------------------------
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
        if not (self.material.is_elastic or self.velocity == 0.0 or not np.isfinite(self.velocity)):
            reach = WAKE_REACH * self.velocity * float(self.material.lam.max())
            # target t behind source s (within the wake reach) and overlapping its y-range
            behind = (x0[:, None] < x1[None, :]) & (x0[None, :] - x1[:, None] < reach)
            overlap_y = (y0[:, None] < y1[None, :]) & (y0[None, :] < y1[:, None])
            near |= behind & overlap_y
        return near | near.T

    def _dense_field(self, regions: tuple[Region, ...], label: np.ndarray) -> bool:
        """Whether one zero-padded FFT over the bounding box of all regions is cheaper than the far-pair
        coupling: the far node-to-node matrix (entries ``(sum nodes)^2 - sum_clusters (nodes)^2``, built
        once with kernel evaluations, then one dense product per matvec) against the padded FFT box of
        the whole system (its cells times :data:`DENSE_FIELD_RATIO`, and at least
        :data:`DENSE_FIELD_MIN_ENTRIES`, or ``..._DELAYED`` for a viscoelastic kernel). A dense field of
        many asperities takes the FFT (memory O(cells), the wake exact); a few far-apart ones keep the far
        pairs."""
        nodes = np.array([min(CHEB_NODES, r.nx) * min(CHEB_NODES, r.ny) for r in regions], dtype=float)
        per_cluster = np.bincount(label, weights=nodes)
        far_entries = nodes.sum() ** 2 - float((per_cluster**2).sum())
        bx = max(r.i0 + r.nx for r in regions) - min(r.i0 for r in regions)
        by = max(r.j0 + r.ny for r in regions) - min(r.j0 for r in regions)
        mx, my = _fft_shape(bx, by)
        delayed = not (self.material.is_elastic or self.velocity == 0.0 or not np.isfinite(self.velocity))
        floor = DENSE_FIELD_MIN_ENTRIES_DELAYED if delayed else DENSE_FIELD_MIN_ENTRIES
        return far_entries > max(floor, DENSE_FIELD_RATIO * mx * my)

    def _build_clusters(self, regions: tuple[Region, ...], label: np.ndarray) -> list[Cluster]:
        clusters = []
        for c in range(int(label.max()) + 1):
            members = [int(m) for m in np.flatnonzero(label == c)]
            I0 = min(regions[m].i0 for m in members)
            J0 = min(regions[m].j0 for m in members)
            Bx = max(regions[m].i0 + regions[m].nx for m in members) - I0
            By = max(regions[m].j0 + regions[m].ny for m in members) - J0
            table = influence_table(self.material, self.velocity, self.h, Bx - 1, By - 1)
            prec = table
            if self.creep_filter is not None:
                elastic = Material(E=self.material.E, nu=self.material.nu)
                prec = influence_table(elastic, 0.0, self.h, Bx - 1, By - 1)
            clusters.append(Cluster(members, I0, J0, Bx, By, table, prec))
        return clusters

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
        w = [np.empty_like(q) for q in p]
        for cl in self.clusters:
            box = np.zeros((cl.Bx, cl.By))
            for m in cl.members:
                r = regions[m]
                box[r.i0 - cl.I0 : r.i0 - cl.I0 + r.nx, r.j0 - cl.J0 : r.j0 - cl.J0 + r.ny] = p[m]
            wb = cl.convolve(box)
            for m in cl.members:
                r = regions[m]
                w[m] = wb[r.i0 - cl.I0 : r.i0 - cl.I0 + r.nx, r.j0 - cl.J0 : r.j0 - cl.J0 + r.ny].copy()
        if self.far_pairs:
            self._far_apply(p, w)
        return w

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
    much smaller than its candidate region costs accordingly. :meth:`precondition` applies the circulant
    inverse of the same convolution (far-field coupling is left out of the preconditioner).
    """

    def __init__(self, op: ContactOperator, masks: list[np.ndarray]) -> None:
        self.op = op
        self.masks = masks
        regions = op.plan.regions
        counts = [int(m.sum()) for m in masks]
        self.offsets = np.concatenate([[0], np.cumsum(counts)])
        self.n = int(self.offsets[-1])
        self._parts = []
        for cl in op.clusters:
            gi, ii, jj = [], [], []
            for m in cl.members:
                r = regions[m]
                ai, aj = np.nonzero(masks[m])
                gi.append(self.offsets[m] + np.arange(len(ai)))
                ii.append(ai + r.i0 - cl.I0)
                jj.append(aj + r.j0 - cl.J0)
            gi_, ii_, jj_ = np.concatenate(gi), np.concatenate(ii), np.concatenate(jj)
            if len(gi_) == 0:
                continue
            i_lo, j_lo = ii_.min(), jj_.min()
            shape = (int(ii_.max() - i_lo + 1), int(jj_.max() - j_lo + 1))
            self._parts.append((cl, gi_, ii_ - i_lo, jj_ - j_lo, shape))

    def _scatter_regions(self, x: np.ndarray) -> list[np.ndarray]:
        out = []
        for m, mask in enumerate(self.masks):
            a = np.zeros(mask.shape)
            a[mask] = x[self.offsets[m] : self.offsets[m + 1]]
            out.append(a)
        return out

    def matvec(self, x: np.ndarray) -> np.ndarray:
        """``A_SS x`` (length per unit pressure times x)."""
        y = np.empty(self.n)
        for cl, gi, si, sj, shape in self._parts:
            sub = np.zeros(shape)
            sub[si, sj] = x[gi]
            y[gi] = cl.convolve(sub)[si, sj]
        if self.op.far_pairs:
            w = [np.zeros(m.shape) for m in self.masks]
            self.op._far_apply(self._scatter_regions(x), w)
            y += np.concatenate([w[m][mask] for m, mask in enumerate(self.masks)])
        return y

    def precondition(self, r: np.ndarray) -> np.ndarray:
        """Approximate ``A_SS^{-1} r`` on each cluster's active box: the circulant inverse of the operator,
        or, for a viscoelastic operator, the elastic circulant inverse followed by the inverse creep filter
        (:mod:`bem.precondition`), which does not wrap the wake around the box."""
        z = np.empty(self.n)
        for cl, gi, si, sj, shape in self._parts:
            sub = np.zeros(shape)
            sub[si, sj] = r[gi]
            q = cl.deconvolve(sub)
            if self.op.creep_filter is not None:
                q = self.op.creep_filter.apply(q)
            z[gi] = q[si, sj]
        return z
