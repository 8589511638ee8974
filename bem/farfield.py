"""Precorrected-FFT far field (Phillips & White's pFFT, the particle-mesh idea) for fields of many regions.

Units: pressures in force/length², displacements in length; frame :mod:`bem.conventions`.

The fine lattice (cell side ``h``, fine index ``(I, J)``, cell centre ``(I h, J h)``) is covered by a coarse
lattice of spacing ``(m_x h, m_y h)`` whose node ``(K, L)`` sits on fine index ``(K m_x, L m_y)``. A cell's
load is *spread* to the ``q_x x q_y`` nearest coarse nodes with tensor Lagrange weights of its position, the
node loads are convolved with the kernel sampled at the coarse node offsets (``G(K, L) = A(K m_x h,
L m_y h)``, :func:`bem.influence.influence_table_strided`: the very coefficients of the fine table, wake
included) by one zero-padded FFT of the coarse box, and *gathered* back with the same weights. The
grid-mediated kernel is the fine kernel interpolated in source and target position; its relative error
falls like ``(H / d)^(q+1)`` with the separation ``d``. Measured on the lattice (cell integrals, random
directions, separations d..1.3 d, 300 pairs each; ``python -m bem.farfield``): q = 6: 2e-5 at 8 H,
1.6e-6 at 12 H; q = 8: 8e-6 at 8 H, 2.0e-7 at 12 H, 2.3e-8 at 16 H.

Precorrection. Regions whose boxes come closer than ``NEAR_RADIUS`` coarse x-spacings form clusters
(connected components). Within a cluster the exact fine-lattice FFT (the caller's) replaces the grid: the
grid-mediated interaction of the cluster with itself (spread -> convolution on the cluster's own coarse
footprint with the same ``G`` -> gather) is subtracted, so only pairs in different clusters, at least
``NEAR_RADIUS H`` apart, go through the grid. With ``q = 8`` and ``NEAR_RADIUS = 12`` the grid's relative
error on every such pair is below :data:`FAR_TOL` (2e-7 measured at the closest separation, 5x margin).

Wake. The delayed kernel ``D = int_0^inf exp(-s/ell) I(x + s, y) ds`` keeps the log singularity of ``I``
on the source's wake line (its row, behind it) with weight ``exp(-|x|/ell)``: across the line (in y) it
is not smooth, along it (in x, beyond the source) it is ``exp(x/ell)`` times a smooth function. An
isotropic grid interpolates across the line: measured (source and target off the coarse rows, c = 5,
ell = 4 H) relative errors on the line 3e-1 at 2 ell, 5e-3 at 8 ell, 6e-7 at 18 ell behind, so the wake
would have to be coupled exactly for ``ln(1/tol)`` + ``ln ln(1/tol)`` ~ 18 wake lengths within ~8 H of the
source's rows, and in a dense field those wake pairs chain into one cluster over the whole field (measured:
1000 asperities at De = 1, all in one cluster). The grid of a delayed kernel therefore samples every fine
row (``m_y = q_y = 1``: exact in y, :func:`grid_shape`) and interpolates in x only, where the kernel is
smooth beyond the precorrection radius; the same measurement then gives <= 2e-7 everywhere on and off
the line (from 2 wake lengths on). No wake rule is needed; the cost is an ``m_y`` times larger coarse box.

Cost per product O(active cells q_x q_y + coarse box log coarse box); memory O(coarse box).
"""

from __future__ import annotations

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
    """Weights ``W[r, a]`` of coarse node ``floor(I/m) - (q - 1)//2 + a`` for a fine cell with
    ``I mod m = r`` (1-d Lagrange basis on the ``q`` nodes around the cell), shape ``(m, q)``."""
    nodes = np.arange(q, dtype=float) - (q - 1) // 2
    t = np.arange(m) / m
    w = np.ones((m, q))
    for a in range(q):
        for b in range(q):
            if b != a:
                w[:, a] *= (t - nodes[b]) / (nodes[a] - nodes[b])
    return w


def grid_shape(material: Material, velocity: float) -> tuple[tuple[int, int], tuple[int, int]]:
    """Coarse spacing ``(m_x, m_y)`` (fine cells) and orders ``(q_x, q_y)``: isotropic for an elastic
    kernel; every fine row (``m_y = q_y = 1``, interpolation in x only) when the kernel has a wake."""
    if material.is_elastic or not (0.0 < velocity < np.inf):
        return (GRID_SPACING, GRID_SPACING), (GRID_ORDER, GRID_ORDER)
    return (GRID_SPACING, 1), (GRID_ORDER, 1)


@nb.njit(cache=True, nogil=True)
def _spread(I: np.ndarray, J: np.ndarray, val: np.ndarray, cell_base: np.ndarray, cell_stride: np.ndarray,
            k0x: np.ndarray, k0y: np.ndarray, mx: int, my: int, wx: np.ndarray, wy: np.ndarray,
            out: np.ndarray) -> None:
    """``out[base + (kx - k0x) stride + (ky - k0y)] += W val`` over each cell's q_x x q_y stencil."""
    qx, qy = wx.shape[1], wy.shape[1]
    ox, oy = (qx - 1) // 2, (qy - 1) // 2
    for c in range(I.size):
        ix = I[c] // mx
        iy = J[c] // my
        rx = I[c] - ix * mx
        ry = J[c] - iy * my
        row0 = cell_base[c] + (ix - ox - k0x[c]) * cell_stride[c] + (iy - oy - k0y[c])
        v = val[c]
        for a in range(qx):
            wa = wx[rx, a] * v
            row = row0 + a * cell_stride[c]
            for b in range(qy):
                out[row + b] += wa * wy[ry, b]


@nb.njit(cache=True, nogil=True)
def _gather(lo: int, hi: int, I: np.ndarray, J: np.ndarray, cell_base: np.ndarray, cell_stride: np.ndarray,
            k0x: np.ndarray, k0y: np.ndarray, mx: int, my: int, wx: np.ndarray, wy: np.ndarray,
            grid: np.ndarray, sign: float, out: np.ndarray) -> None:
    """``out[c] += sign sum W grid[...]`` for cells ``lo .. hi - 1`` (the transpose of :func:`_spread`)."""
    qx, qy = wx.shape[1], wy.shape[1]
    ox, oy = (qx - 1) // 2, (qy - 1) // 2
    for c in range(lo, hi):
        ix = I[c] // mx
        iy = J[c] // my
        rx = I[c] - ix * mx
        ry = J[c] - iy * my
        row0 = cell_base[c] + (ix - ox - k0x[c]) * cell_stride[c] + (iy - oy - k0y[c])
        acc = 0.0
        for a in range(qx):
            row = row0 + a * cell_stride[c]
            t = 0.0
            for b in range(qy):
                t += wy[ry, b] * grid[row + b]
            acc += wx[rx, a] * t
        out[c] += sign * acc


class CoarseGrid:
    """The grid part of the precorrected far field over the fine index box ``[I0, I1) x [J0, J1)``.

    ``spacing`` ``(m_x, m_y)`` fine cells and ``order`` ``(q_x, q_y)`` Lagrange nodes per direction
    (default :func:`grid_shape`). :meth:`plan` prepares a cell set; :meth:`GridPlan.far` returns the
    grid-mediated displacements of all cells minus those within each cluster (the precorrection), i.e.
    the far field between different clusters.
    """

    def __init__(self, material: Material, velocity: float, h: float, box: tuple[int, int, int, int],
                 spacing: tuple[int, int] | None = None, order: tuple[int, int] | None = None) -> None:
        default = grid_shape(material, velocity)
        self.m = tuple(int(v) for v in (spacing or default[0]))
        self.q = tuple(int(v) for v in (order or default[1]))
        if min(self.m) < 1 or min(self.q) < 1:
            raise ValueError(f"spacing {self.m}, order {self.q}: must be >= 1")
        self.wx, self.wy = (lagrange_weights(m, q) for m, q in zip(self.m, self.q, strict=True))
        I0, I1, J0, J1 = box
        self.K0, self.nx, self.L0, self.ny = self.footprint(np.array([I0, I1 - 1]), np.array([J0, J1 - 1]))
        self.table = influence_table_strided(material, velocity, h, self.m[0], self.m[1], self.nx - 1,
                                             self.ny - 1)
        self.shape = (sfft.next_fast_len(2 * self.nx - 1, real=True),
                      sfft.next_fast_len(2 * self.ny - 1, real=True))
        cx, cy = self.nx - 1, self.ny - 1
        emb = np.zeros(self.shape)
        emb[: 2 * cx + 1, : 2 * cy + 1] = self.table
        self.hat = sfft.rfft2(np.roll(emb, (-cx, -cy), axis=(0, 1)), workers=parallel.FFT_WORKERS)

    @property
    def spacing_x(self) -> int:
        """Coarse spacing along x (fine cells): the precorrection radius is ``NEAR_RADIUS`` times it."""
        return self.m[0]

    def footprint(self, I: np.ndarray, J: np.ndarray) -> tuple[int, int, int, int]:
        """Coarse index box ``(K0, nx, L0, ny)`` of the stencils of cells ``(I, J)``."""
        (mx, my), (qx, qy) = self.m, self.q
        ox, oy = (qx - 1) // 2, (qy - 1) // 2
        k0, l0 = int(I.min()) // mx - ox, int(J.min()) // my - oy
        return k0, int(I.max()) // mx - ox + qx - k0, l0, int(J.max()) // my - oy + qy - l0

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
        self.g_base = np.zeros(n, dtype=np.int64)
        self.g_stride = np.full(n, grid.shape[1], dtype=np.int64)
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
        self.batch = BoxBatch(shapes, by_padded=True)
        self.c_base = self.batch.base[cluster]
        self.c_stride = self.batch.stride[cluster]
        self.c_k0 = k0[cluster]
        self.c_l0 = l0[cluster]

    def far(self, x: np.ndarray) -> np.ndarray:
        """Grid-mediated displacements between different clusters (length) of loads ``x`` (pressure)."""
        g = self.grid
        n = self.I.size
        (mx, my) = g.m
        buf = np.zeros(g.shape[0] * g.shape[1])
        glob = (self.I, self.J, self.g_base, self.g_stride, self.g_k0, self.g_l0, mx, my, g.wx, g.wy)
        own = (self.I, self.J, self.c_base, self.c_stride, self.c_k0, self.c_l0, mx, my, g.wx, g.wy)
        _spread(self.I, self.J, x, *glob[2:], buf)
        w = parallel.FFT_WORKERS
        full = sfft.irfft2(sfft.rfft2(buf.reshape(g.shape), workers=w) * g.hat, s=g.shape, workers=w).ravel()
        y = np.zeros(n)
        parallel.run_blocks(_gather, n, *glob, full, 1.0, y)
        local = np.zeros(self.batch.size)
        _spread(self.I, self.J, x, *own[2:], local)
        local = self.batch.convolve(local, g.table)
        parallel.run_blocks(_gather, n, *own, local, -1.0, y)
        return y


def _measure_grid_error() -> None:
    """Print the grid-mediated kernel's largest relative error over random lattice pairs (docstring)."""
    from bem.influence import cell_integral

    rng = np.random.default_rng(0)
    for q in (4, 6, 8):
        m = GRID_SPACING
        w = lagrange_weights(m, q)
        off = np.arange(q) - (q - 1) // 2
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
