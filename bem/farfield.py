"""Precorrected-FFT far field (Phillips & White's pFFT, the particle-mesh idea) for fields of many regions.

Units: pressures in force/length², displacements in length; frame :mod:`bem.conventions`.

The fine lattice (cell side ``h``, fine index ``(I, J)``, cell centre ``(I h, J h)``) is covered by a coarse
lattice of spacing ``H = GRID_SPACING h`` whose node ``(K, L)`` sits on fine index ``(K m, L m)``. A cell's
load is *spread* to the ``q x q`` (``q = GRID_ORDER``) nearest coarse nodes with tensor Lagrange weights of
its position, the node loads are convolved with the kernel sampled at the coarse node offsets
(``G(K, L) = A(K H, L H)``, :func:`bem.influence.influence_table_strided`: the same coefficients as the fine
table, viscoelastic wake included) by one zero-padded FFT of the coarse box, and *gathered* back with the
same weights. The grid-mediated kernel is the fine kernel interpolated in source and target position; its
relative error falls like ``(H / d)^(q+1)`` with the separation ``d``. Measured on the lattice (cell
integrals, random directions, separations d..1.3 d, 300 pairs each; ``python -m bem.farfield``):
q = 6: 2e-5 at 8 H, 1.6e-6 at 12 H; q = 8: 8e-6 at 8 H, 2.0e-7 at 12 H, 2.3e-8 at 16 H.

Precorrection. Regions whose boxes come closer than ``NEAR_RADIUS H`` (or that lie in each other's wake,
below) form clusters (connected components). Within a cluster the exact fine-lattice FFT (the caller's)
replaces the grid: the grid-mediated interaction of the cluster with itself (spread -> convolution on the
cluster's own coarse footprint with the same ``G`` -> gather) is subtracted, so only pairs in different
clusters, separated by at least ``NEAR_RADIUS H``, go through the grid. With ``q = 8`` and
``NEAR_RADIUS = 12`` the grid's relative error on every such pair is below :data:`FAR_TOL` (2e-7 measured
at the closest separation, 5x margin).

Wake. The delayed kernel ``D = int_0^inf exp(-s/ell) I(x + s, y) ds`` of a source is smooth except on its
wake line (``y`` within the source's row, behind it), where it keeps the log singularity of ``I`` with
weight ``exp(-|x|/ell)``: at a distance ``r`` behind, the non-smooth part is ``~ exp(-r/ell) h^2`` against
the kernel's smooth size ``~ h^2 ell / r`` (times ``k lambda``), so interpolating across the wake line is
accurate to ``tol`` once ``exp(-r/ell) (r/ell) max(1, k lambda) <= tol``. :func:`wake_reach` solves this for
the slowest term: about 19 wake lengths at 1e-6 and ``k lambda = 4`` (not :data:`bem.conventions.EXP_TAIL`
= 40). A target within that reach behind a source and within ``NEAR_RADIUS H`` of its y-range joins the
source's cluster. Errors of the coarse table's own near entries travel along the wake with the same
weight, so the same reach covers them.

Cost per product O(active cells q^2 + coarse box log coarse box); memory O(coarse box). Parameters are
chosen from :data:`FAR_TOL`; ``GRID_SPACING`` trades the coarse FFT against the cluster size (``H`` sets
the precorrection radius).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
import scipy.fft as sfft

from bem import parallel
from bem.boxfft import BoxBatch
from bem.influence import influence_table_strided
from bem.material import Material

#: Relative error bound of the grid-mediated kernel on every pair coupled through the grid.
FAR_TOL = 1e-6
#: Coarse spacing H in fine cells, Lagrange order (nodes per direction, even), precorrection radius in H.
GRID_SPACING = 4
GRID_ORDER = 8
NEAR_RADIUS = 12.0


def lagrange_weights(m: int, q: int) -> np.ndarray:
    """Weights ``W[r, a]`` of coarse node ``floor(I/m) - q/2 + 1 + a`` for a fine cell with ``I mod m = r``
    (1-d Lagrange basis on the ``q`` nodes around the cell), shape ``(m, q)``."""
    nodes = np.arange(-(q // 2) + 1, q // 2 + 1, dtype=float)
    t = np.arange(m) / m
    w = np.ones((m, q))
    for a in range(q):
        for b in range(q):
            if b != a:
                w[:, a] *= (t - nodes[b]) / (nodes[a] - nodes[b])
    return w


def wake_reach(material: Material, velocity: float, tol: float = FAR_TOL) -> float:
    """Distance (length) behind a source beyond which the wake line may be interpolated (module
    docstring): the largest over Prony terms of ``r`` with ``exp(-r/ell) (r/ell) max(1, k lambda) = tol``,
    ``ell = V lambda``. 0 for an elastic material or ``V`` in {0, inf}."""
    if material.is_elastic or not (0.0 < velocity < np.inf):
        return 0.0
    reach = 0.0
    for k, lam in zip(np.asarray(material.k, float), np.asarray(material.lam, float), strict=True):
        c = math.log(max(1.0, k * lam) / tol)
        u = c
        for _ in range(50):  # u = c + ln u, a contraction for c > 1
            u = c + math.log(u)
        reach = max(reach, u * velocity * lam)
    return reach


@nb.njit(cache=True, nogil=True)
def _spread(I: np.ndarray, J: np.ndarray, val: np.ndarray, cell_base: np.ndarray, cell_stride: np.ndarray,
            k0x: np.ndarray, k0y: np.ndarray, m: int, w: np.ndarray, out: np.ndarray) -> None:
    """``out[base + (kx - k0x) stride + (ky - k0y)] += W val`` over each cell's q x q stencil."""
    q = w.shape[1]
    off = q // 2 - 1
    for c in range(I.size):
        ix = I[c] // m
        iy = J[c] // m
        rx = I[c] - ix * m
        ry = J[c] - iy * m
        row0 = cell_base[c] + (ix - off - k0x[c]) * cell_stride[c] + (iy - off - k0y[c])
        v = val[c]
        for a in range(q):
            wa = w[rx, a] * v
            row = row0 + a * cell_stride[c]
            for b in range(q):
                out[row + b] += wa * w[ry, b]


@nb.njit(cache=True, nogil=True)
def _gather(lo: int, hi: int, I: np.ndarray, J: np.ndarray, cell_base: np.ndarray, cell_stride: np.ndarray,
            k0x: np.ndarray, k0y: np.ndarray, m: int, w: np.ndarray, grid: np.ndarray, sign: float,
            out: np.ndarray) -> None:
    """``out[c] += sign sum W grid[...]`` for cells ``lo .. hi - 1`` (the transpose of :func:`_spread`)."""
    q = w.shape[1]
    off = q // 2 - 1
    for c in range(lo, hi):
        ix = I[c] // m
        iy = J[c] // m
        rx = I[c] - ix * m
        ry = J[c] - iy * m
        row0 = cell_base[c] + (ix - off - k0x[c]) * cell_stride[c] + (iy - off - k0y[c])
        acc = 0.0
        for a in range(q):
            row = row0 + a * cell_stride[c]
            s = 0.0
            for b in range(q):
                s += w[ry, b] * grid[row + b]
            acc += w[rx, a] * s
        out[c] += sign * acc


class CoarseGrid:
    """The grid part of the precorrected far field over the fine index box ``[I0, I1) x [J0, J1)``.

    ``apply(I, J, cluster, x)`` returns, for cells at fine indices ``(I, J)`` with loads ``x`` (pressure)
    belonging to clusters ``cluster``, the grid-mediated displacements of all cells minus those within each
    cluster (the precorrection), i.e. the far field between different clusters.
    """

    def __init__(self, material: Material, velocity: float, h: float, box: tuple[int, int, int, int],
                 spacing: int = GRID_SPACING, order: int = GRID_ORDER) -> None:
        if order % 2 or order < 2:
            raise ValueError(f"order = {order!r}: must be even and >= 2")
        m, q = int(spacing), int(order)
        self.m, self.q = m, q
        self.w = lagrange_weights(m, q)
        I0, I1, J0, J1 = box
        off = q // 2 - 1
        self.K0, self.L0 = I0 // m - off, J0 // m - off
        self.nx = (I1 - 1) // m + q // 2 - self.K0 + 1
        self.ny = (J1 - 1) // m + q // 2 - self.L0 + 1
        self.table = influence_table_strided(material, velocity, h, m, self.nx - 1, self.ny - 1)
        self.shape = (sfft.next_fast_len(2 * self.nx - 1, real=True),
                      sfft.next_fast_len(2 * self.ny - 1, real=True))
        cx, cy = self.nx - 1, self.ny - 1
        emb = np.zeros(self.shape)
        emb[: 2 * cx + 1, : 2 * cy + 1] = self.table
        self.hat = sfft.rfft2(np.roll(emb, (-cx, -cy), axis=(0, 1)), workers=parallel.FFT_WORKERS)

    @property
    def cells(self) -> int:
        """Coarse nodes of the grid box."""
        return self.nx * self.ny

    def footprint(self, I: np.ndarray, J: np.ndarray) -> tuple[int, int, int, int]:
        """Coarse index box ``(K0, nx, L0, ny)`` of the stencils of cells ``(I, J)``."""
        off = self.q // 2 - 1
        k0, l0 = int(I.min()) // self.m - off, int(J.min()) // self.m - off
        top = self.q // 2 + 1
        return k0, int(I.max()) // self.m + top - k0, l0, int(J.max()) // self.m + top - l0

    def plan(self, I: np.ndarray, J: np.ndarray, cluster: np.ndarray, n_clusters: int) -> GridPlan:
        """Stencil bookkeeping of one set of cells (reused for every product on that set)."""
        return GridPlan(self, I, J, cluster, n_clusters)


class GridPlan:
    """Spread/gather data of one cell set on a :class:`CoarseGrid` (global box and per-cluster footprints)."""

    def __init__(self, grid: CoarseGrid, I: np.ndarray, J: np.ndarray, cluster: np.ndarray,
                 n_clusters: int) -> None:
        self.grid = grid
        self.I = np.ascontiguousarray(I, dtype=np.int64)
        self.J = np.ascontiguousarray(J, dtype=np.int64)
        n = self.I.size
        shape = grid.shape
        self.g_base = np.zeros(n, dtype=np.int64)
        self.g_stride = np.full(n, shape[1], dtype=np.int64)
        self.g_k0 = np.full(n, grid.K0, dtype=np.int64)
        self.g_l0 = np.full(n, grid.L0, dtype=np.int64)
        # per-cluster coarse footprints, batched
        order = np.argsort(cluster, kind="stable")
        bounds = np.searchsorted(cluster[order], np.arange(n_clusters + 1))
        k0 = np.zeros(n_clusters, dtype=np.int64)
        l0 = np.zeros(n_clusters, dtype=np.int64)
        shapes = np.ones((n_clusters, 2), dtype=np.int64)
        for c in range(n_clusters):
            sel = order[bounds[c] : bounds[c + 1]]
            if len(sel):
                k0[c], shapes[c, 0], l0[c], shapes[c, 1] = grid.footprint(self.I[sel], self.J[sel])
        self.batch = BoxBatch(shapes)
        self.c_base = self.batch.base[cluster]
        self.c_stride = self.batch.stride[cluster]
        self.c_k0 = k0[cluster]
        self.c_l0 = l0[cluster]

    def far(self, x: np.ndarray) -> np.ndarray:
        """Grid-mediated displacements between different clusters (length) of loads ``x`` (pressure)."""
        g = self.grid
        n = self.I.size
        buf = np.zeros(g.shape[0] * g.shape[1])
        _spread(self.I, self.J, x, self.g_base, self.g_stride, self.g_k0, self.g_l0, g.m, g.w, buf)
        w = parallel.FFT_WORKERS
        full = sfft.irfft2(sfft.rfft2(buf.reshape(g.shape), workers=w) * g.hat, s=g.shape, workers=w).ravel()
        y = np.zeros(n)
        parallel.run_blocks(_gather, n, self.I, self.J, self.g_base, self.g_stride, self.g_k0, self.g_l0, g.m,
                            g.w, full, 1.0, y)
        local = np.zeros(self.batch.size)
        _spread(self.I, self.J, x, self.c_base, self.c_stride, self.c_k0, self.c_l0, g.m, g.w, local)
        local = self.batch.convolve(local, g.table)
        parallel.run_blocks(_gather, n, self.I, self.J, self.c_base, self.c_stride, self.c_k0, self.c_l0, g.m,
                            g.w, local, -1.0, y)
        return y


def _measure_grid_error() -> None:
    """Print the grid-mediated kernel's largest relative error over random lattice pairs (docstring)."""
    from bem.influence import cell_integral

    rng = np.random.default_rng(0)
    for q in (4, 6, 8):
        m = GRID_SPACING
        w = lagrange_weights(m, q)
        off = np.arange(-(q // 2) + 1, q // 2 + 1)
        row = []
        for R in (6, 8, 12, 16):
            worst = 0.0
            for _ in range(300):
                s = rng.integers(0, 1000, 2)
                ang = rng.uniform(0.0, 2.0 * np.pi)
                d = R * m * (1.0 + 0.3 * rng.random())
                t = s + np.rint(d * np.array([np.cos(ang), np.sin(ang)])).astype(int)
                sx, sy, tx, ty = s[0] // m + off, s[1] // m + off, t[0] // m + off, t[1] // m + off
                X = ((tx[:, None, None, None] - sx[None, None, :, None]) * m).astype(float)
                Y = ((ty[None, :, None, None] - sy[None, None, None, :]) * m).astype(float)
                g = np.einsum("ab,abcd,cd->", np.outer(w[t[0] % m], w[t[1] % m]), cell_integral(X, Y, 1.0),
                              np.outer(w[s[0] % m], w[s[1] % m]))
                worst = max(worst, abs(g / cell_integral(float(t[0] - s[0]), float(t[1] - s[1]), 1.0) - 1.0))
            row.append(f"{R} H: {worst:.1e}")
        print(f"q = {q}: " + ", ".join(row))


if __name__ == "__main__":
    _measure_grid_error()
