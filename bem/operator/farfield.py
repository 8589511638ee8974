"""Precorrected-FFT far field (Phillips & White's pFFT, the particle-mesh idea) for fields of many regions.

Units: pressures in force/length², displacements in length; frame :mod:`bem.conventions`.

The fine lattice (cell side ``h``, fine index ``(I, J)``, cell centre ``(I h, J h)``) is covered by a coarse
lattice of spacing ``(m_x h, m_y h)`` whose node ``(K, L)`` sits on fine index ``(K m_x, L m_y)``. A cell's
load is *spread* to the ``q_x x q_y`` nearest coarse nodes with tensor Lagrange weights of its position, the
node loads are convolved with the kernel sampled at the coarse node offsets (``G(K, L) = A(K m_x h,
L m_y h)``, :func:`bem.operator.influence.influence_table_strided`: the very coefficients of the fine table,
wake
included) by one zero-padded FFT of the coarse box, and *gathered* back with the same weights. The
grid-mediated kernel is the fine kernel interpolated in source and target position; its relative error
falls like ``(H / d)^(q+1)`` with the separation ``d``. Measured on the lattice (cell integrals, random
directions, separations d..1.3 d, 300 pairs each; ``python -m bem.operator.farfield``): q = 6: 2e-5 at 8 H,
1.6e-6 at 12 H; q = 8: 8e-6 at 8 H, 2.0e-7 at 12 H, 2.3e-8 at 16 H.

Precorrection. Regions whose boxes come closer than ``NEAR_RADIUS`` coarse x-spacings are *near*; for
every near pair (and every region with itself) the exact fine-lattice coupling (the caller's,
:mod:`bem.operator.nearfield`) replaces the grid: the grid-mediated interaction of the pair (spread ->
convolution
with the same ``G`` between the two regions' coarse footprints -> gather, pair by pair in small blocks) is
subtracted, so only pairs at least ``NEAR_RADIUS H`` apart go through the grid. Pair by pair, the near
pairs never chain: a dense field costs O(near pairs), not the area of connected components. With
``q = 8`` and ``NEAR_RADIUS = 12`` the grid's relative error on every such pair is below :data:`FAR_TOL`
(2e-7 measured at the closest separation, 5x margin).

Wake. The delayed kernel ``D = int_0^inf exp(-s/ell) I(x + s, y) ds`` keeps the log singularity of ``I``
on the source's wake line (its row, behind it) with weight ``exp(-|x|/ell)``: across the line (in y) it
is not smooth, along it (in x, beyond the source) it is ``exp(x/ell)`` times a smooth function. An
isotropic grid interpolates across the line. Measured (``python -m bem.operator.farfield --wake``; q = 8,
H = 4 h, one-term c = 5, ell = 0.5, 2, 4, 16 H; worst of 12 cell pairs each), relative errors on the line
(y offset 0): 2e-1 at 2 ell, 2e-2 at 6 ell, 9e-4 at 10 ell, 2e-5 at 14 ell, 6e-7 at 18 ell behind; 6 H off
the line below 1e-6 from 10 ell on; 10 H off it below 5e-8 at any distance; everywhere, for ell = 0.5 H,
below 2e-7. So an isotropic grid is within :data:`FAR_TOL` when, besides the near pairs, every *wake
pair* (target within :data:`GRID_WAKE_REACH` wake lengths behind the source and closer than
``NEAR_RADIUS H`` in y) is coupled exactly; pair by pair that costs a few pairs per region at De ~ 1 and
about ``18 ell`` times the field density at large De. Beyond :data:`GRID_WAKE_PAIRS` per region the grid
of a delayed kernel samples every fine row instead (``m_y = q_y = 1``: exact in y, :func:`grid_shape`)
and interpolates in x only, where the kernel is smooth beyond the precorrection radius (<= 2e-7
everywhere on and off the line from 2 wake lengths on; no wake pairs), at ``m_y`` times the coarse box.

Cost per product O(active cells q_x q_y + coarse box log coarse box); memory O(coarse box).
"""

from __future__ import annotations

import numba as nb
import numpy as np
import numpy.typing as npt
import scipy.fft as sfft

from bem._runtime import parallel
from bem.material.viscoelastic import Material
from bem.operator.influence import influence_table_strided
from bem.operator.nearfield import BlockSet, NearField, block_shape

#: Relative error bound of the grid-mediated kernel on every pair coupled through the grid.
FAR_TOL = 1e-6
#: Coarse spacing H in fine cells, Lagrange order (nodes per direction, even), precorrection radius in H.
GRID_SPACING = 4
GRID_ORDER = 8
NEAR_RADIUS = 12.0
#: Isotropic grid of a delayed kernel: a target behind a source (-x) within this many wake lengths
#: ``V lambda_max`` and closer than ``NEAR_RADIUS`` H in y is coupled exactly (a *wake pair*; module
#: docstring: <= 6e-7 on the wake line at 18 wake lengths, <= 5e-8 from 10 H off it).
GRID_WAKE_REACH = 18.0
#: ... used while the wake pairs are at most this many per region (long wakes, De >> 1, in a dense field
#: take the row-sampled grid instead, which needs no wake pairs).
GRID_WAKE_PAIRS = 16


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


def grid_shape(material: Material, velocity: float, wake_pairs: bool = False
               ) -> tuple[tuple[int, int], tuple[int, int]]:
    """Coarse spacing ``(m_x, m_y)`` (fine cells) and orders ``(q_x, q_y)``: isotropic for an elastic
    kernel, and for a delayed one whose wake pairs the caller couples exactly (``wake_pairs``, module
    docstring); else every fine row (``m_y = q_y = 1``, interpolation in x only)."""
    if wake_pairs or material.is_elastic or not (0.0 < velocity < np.inf):
        return (GRID_SPACING, GRID_SPACING), (GRID_ORDER, GRID_ORDER)
    return (GRID_SPACING, 1), (GRID_ORDER, 1)


@nb.njit(cache=True, nogil=True)
def _stencil_origin(i: int, j: int, k0: int, l0: int, mx: int, my: int, ox: int, oy: int, Bx: int,
                    By: int) -> tuple[int, int, int, int, int, int]:
    """For fine cell ``(i, j)`` in a footprint at coarse origin ``(k0, l0)``: its offsets ``(rx, ry)`` in
    its coarse cell, and the block and in-block offset of its stencil's first node in x and in y (stepped
    from there without division by :func:`_spread_blocks` and :func:`_gather_blocks`)."""
    ix, iy = i // mx, j // my
    ka0, kb0 = ix - ox - k0, iy - oy - l0
    return i - ix * mx, j - iy * my, ka0 // Bx, ka0 % Bx, kb0 // By, kb0 % By


@nb.njit(cache=True, nogil=True)
def _spread_blocks(lo: int, hi: int, start: np.ndarray, I: np.ndarray, J: np.ndarray, val: np.ndarray,
                   K0: np.ndarray, L0: np.ndarray, first: np.ndarray, nby: np.ndarray, Bx: int, By: int,
                   mx: int, my: int, wx: np.ndarray, wy: np.ndarray, out: np.ndarray) -> None:
    """Spread the loads ``val`` of the cells ``start[r] .. start[r+1]`` of boxes ``r = lo .. hi-1`` to the
    ``q_x x q_y`` nearest coarse nodes with tensor Lagrange weights, into the blocks of each box's own
    footprint (:class:`bem.operator.nearfield.BlockSet` layout: coarse origin ``(K0, L0)``, blocks ``Bx x By``
    padded to double). Boxes write disjoint blocks, so ranges of boxes may run in parallel."""
    qx, qy = wx.shape[1], wy.shape[1]
    ox, oy = (qx - 1) // 2, (qy - 1) // 2
    bsz, sy = 4 * Bx * By, 2 * By
    for r in range(lo, hi):
        for c in range(start[r], start[r + 1]):
            rx, ry, ba, ra, bb0, rb0 = _stencil_origin(I[c], J[c], K0[r], L0[r], mx, my, ox, oy, Bx, By)
            v = val[c]
            for a in range(qx):
                row = (first[r] + ba * nby[r]) * bsz + ra * sy
                wa = wx[rx, a] * v
                bb, rb = bb0, rb0
                for b in range(qy):
                    out[row + bb * bsz + rb] += wa * wy[ry, b]
                    rb += 1
                    if rb == By:
                        rb, bb = 0, bb + 1
                ra += 1
                if ra == Bx:
                    ra, ba = 0, ba + 1


@nb.njit(cache=True, nogil=True)
def _gather_blocks(lo: int, hi: int, start: np.ndarray, I: np.ndarray, J: np.ndarray, K0: np.ndarray,
                   L0: np.ndarray, first: np.ndarray, nby: np.ndarray, Bx: int, By: int, mx: int, my: int,
                   wx: np.ndarray, wy: np.ndarray, grid: np.ndarray, out: np.ndarray) -> None:
    """``out[c] = sum W grid[...]`` for the cells of boxes ``lo .. hi-1`` (the transpose of
    :func:`_spread_blocks`)."""
    qx, qy = wx.shape[1], wy.shape[1]
    ox, oy = (qx - 1) // 2, (qy - 1) // 2
    bsz, sy = 4 * Bx * By, 2 * By
    for r in range(lo, hi):
        for c in range(start[r], start[r + 1]):
            rx, ry, ba, ra, bb0, rb0 = _stencil_origin(I[c], J[c], K0[r], L0[r], mx, my, ox, oy, Bx, By)
            acc = 0.0
            for a in range(qx):
                row = (first[r] + ba * nby[r]) * bsz + ra * sy
                t = 0.0
                bb, rb = bb0, rb0
                for b in range(qy):
                    t += wy[ry, b] * grid[row + bb * bsz + rb]
                    rb += 1
                    if rb == By:
                        rb, bb = 0, bb + 1
                acc += wx[rx, a] * t
                ra += 1
                if ra == Bx:
                    ra, ba = 0, ba + 1
            out[c] = acc


@nb.njit(cache=True, nogil=True)
def _blocks_to_grid(foot: np.ndarray, first: np.ndarray, nby: np.ndarray, Bx: int, By: int,
                    blocks: np.ndarray, K0: int, L0: int, stride: int, grid: np.ndarray) -> None:
    """Add every footprint ``foot[r] = (K0_r, L0_r, nx_r, ny_r)`` (block layout) into the global coarse
    grid (origin ``(K0, L0)``, row stride ``stride``). Serial: footprints of near boxes overlap."""
    bsz, sy = 4 * Bx * By, 2 * By
    for r in range(foot.shape[0]):
        for a in range(foot[r, 2]):
            ba, ra = a // Bx, a % Bx
            src = (first[r] + ba * nby[r]) * bsz + ra * sy
            dst = (foot[r, 0] + a - K0) * stride + foot[r, 1] - L0
            for b in range(foot[r, 3]):
                grid[dst + b] += blocks[src + (b // By) * bsz + b % By]


@nb.njit(cache=True, nogil=True)
def _grid_minus_blocks(lo: int, hi: int, foot: np.ndarray, first: np.ndarray, nby: np.ndarray, Bx: int,
                       By: int, grid: np.ndarray, K0: int, L0: int, stride: int, blocks: np.ndarray) -> None:
    """``blocks = grid - blocks`` on the footprints of boxes ``lo .. hi-1`` (block layout; the global grid
    at origin ``(K0, L0)`` with row stride ``stride``)."""
    bsz, sy = 4 * Bx * By, 2 * By
    for r in range(lo, hi):
        for a in range(foot[r, 2]):
            ba, ra = a // Bx, a % Bx
            dst = (first[r] + ba * nby[r]) * bsz + ra * sy
            src = (foot[r, 0] + a - K0) * stride + foot[r, 1] - L0
            for b in range(foot[r, 3]):
                k = dst + (b // By) * bsz + b % By
                blocks[k] = grid[src + b] - blocks[k]


class CoarseGrid:
    """The grid part of the precorrected far field over the fine index box ``[I0, I1) x [J0, J1)``.

    ``spacing`` ``(m_x, m_y)`` fine cells and ``order`` ``(q_x, q_y)`` Lagrange nodes per direction
    (default :func:`grid_shape`). :meth:`precorrection` prepares the near pairs of a set of boxes (the
    candidate regions), :meth:`plan` a cell set in those boxes; :meth:`GridPlan.far` returns the
    grid-mediated displacements of all cells minus the grid's share of the near pairs, i.e. the far field
    between boxes that are not near.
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
        self.K0, self.L0, self.nx, self.ny = (int(v) for v in self.footprint([I0, J0, I1 - I0, J1 - J0])[0])
        self.table = influence_table_strided(material, velocity, h, self.m[0], self.m[1], self.nx - 1,
                                             self.ny - 1)
        self.shape = (sfft.next_fast_len(2 * self.nx - 1, real=True),
                      sfft.next_fast_len(2 * self.ny - 1, real=True))
        cx, cy = self.nx - 1, self.ny - 1
        emb = np.zeros(self.shape)
        emb[: 2 * cx + 1, : 2 * cy + 1] = self.table
        self.hat = sfft.rfft2(np.roll(emb, (-cx, -cy), axis=(0, 1)), workers=parallel.fft_workers(emb.size))

    def footprint(self, boxes: npt.ArrayLike) -> np.ndarray:
        """Coarse index boxes ``(K0, L0, nx, ny)`` ((n, 4)) of the stencils of all cells of the fine boxes
        ``boxes`` ((n, 4) ``(i0, j0, nx, ny)``)."""
        b = np.asarray(boxes, dtype=np.int64).reshape(-1, 4)
        (mx, my), (qx, qy) = self.m, self.q
        ox, oy = (qx - 1) // 2, (qy - 1) // 2
        K0, L0 = b[:, 0] // mx - ox, b[:, 1] // my - oy
        nx = (b[:, 0] + b[:, 2] - 1) // mx - ox + qx - K0
        ny = (b[:, 1] + b[:, 3] - 1) // my - oy + qy - L0
        return np.ascontiguousarray(np.column_stack([K0, L0, nx, ny]))

    def precorrection(self, boxes: np.ndarray, pairs: np.ndarray) -> Precorrection:
        """The grid's share of the near pairs ``pairs`` ((m, 2) ``(target, source)`` indices, each once,
        including every ``(r, r)``) of the fine boxes ``boxes`` ((n, 4) ``(i0, j0, nx, ny)``), to subtract."""
        return Precorrection(self, boxes, pairs)

    def plan(self, I: np.ndarray, J: np.ndarray, box: np.ndarray, pre: Precorrection) -> GridPlan:
        """Stencil bookkeeping of one set of cells ``(I, J)`` lying in boxes ``box`` of ``pre`` (reused for
        every product on that set)."""
        return GridPlan(self, I, J, box, pre)


class Precorrection:
    """Coarse footprints of the boxes of a :class:`CoarseGrid` (the stencils of all their cells), in blocks,
    and the grid kernel coupling the near pairs between them (:class:`bem.operator.nearfield.NearField` on the
    coarse lattice: spread -> convolution with the grid kernel -> gather, restricted to the near pairs,
    is exactly what the grid adds for them)."""

    def __init__(self, grid: CoarseGrid, boxes: np.ndarray, pairs: np.ndarray) -> None:
        #: (boxes, 4) footprints (K0, L0, nx, ny), coarse indices
        self.foot = grid.footprint(boxes)
        self.blocks = BlockSet(self.foot, block_shape(self.foot[:, 2:]))
        self.near = NearField(self.blocks, grid.table, pairs)


class GridPlan:
    """Spread/gather data of one cell set on a :class:`CoarseGrid`: cells ``(I, J)`` ordered by their box
    of the :class:`Precorrection` (``box`` non-decreasing)."""

    def __init__(self, grid: CoarseGrid, I: np.ndarray, J: np.ndarray, box: np.ndarray,
                 pre: Precorrection) -> None:
        box = np.asarray(box, dtype=np.int64)
        if np.any(np.diff(box) < 0):
            raise ValueError("GridPlan: cells must be ordered by box")
        self.grid = grid
        self.pre = pre
        self.I = np.ascontiguousarray(I, dtype=np.int64)
        self.J = np.ascontiguousarray(J, dtype=np.int64)
        self.start = np.searchsorted(box, np.arange(len(pre.foot) + 1)).astype(np.int64)

    def far(self, x: np.ndarray) -> np.ndarray:
        """Grid-mediated displacements between boxes that are not near (length) of loads ``x`` (pressure):
        spread to the footprints, add them into the global grid, convolve it, subtract the near pairs'
        share (:class:`Precorrection`) on the footprints, gather."""
        g, pre = self.grid, self.pre
        bl, nb_ = pre.blocks, len(pre.foot)
        (mx, my) = g.m
        cells = (self.start, self.I, self.J)
        lay = (pre.foot[:, 0], pre.foot[:, 1], bl.first, bl.nby, bl.Bx, bl.By)
        local = np.zeros(bl.size)
        stencil = x.size * g.wx.shape[1] * g.wy.shape[1]  # operations of a spread or a gather
        parallel.run_blocks(_spread_blocks, nb_, *cells, x, *lay, mx, my, g.wx, g.wy, local, cost=stencil)
        buf = np.zeros(g.shape[0] * g.shape[1])
        _blocks_to_grid(pre.foot, bl.first, bl.nby, bl.Bx, bl.By, local, g.K0, g.L0, g.shape[1], buf)
        w = parallel.fft_workers(buf.size)
        full = sfft.irfft2(sfft.rfft2(buf.reshape(g.shape), workers=w) * g.hat, s=g.shape, workers=w).ravel()
        vals = pre.near.apply(local)
        parallel.run_blocks(_grid_minus_blocks, nb_, pre.foot, bl.first, bl.nby, bl.Bx, bl.By, full, g.K0,
                            g.L0, g.shape[1], vals, cost=bl.size)
        y = np.empty(self.I.size)
        parallel.run_blocks(_gather_blocks, nb_, *cells, *lay, mx, my, g.wx, g.wy, vals, y, cost=stencil)
        return y


def _measure_grid_error() -> None:
    """Print the grid-mediated kernel's largest relative error over random lattice pairs (docstring)."""
    from bem.operator.influence import cell_integral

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


def _measure_wake_error() -> None:
    """Print the isotropic grid's relative error for a delayed kernel behind a source, by distance behind
    (wake lengths) and offset from the wake line (H) (module docstring, "Wake")."""
    from bem.operator.influence import influence_at

    nu = 0.47
    material = Material.from_long_term(2.0 * (1.0 + nu), nu, Material.from_c(1.0, nu, 5.0, [1.0]).terms)
    m, q = GRID_SPACING, GRID_ORDER
    rng = np.random.default_rng(5)
    for ell_h in (0.5, 2.0, 4.0, 16.0):
        velocity = ell_h * m  # h = 1, lambda = 1: wake length ell = ell_h H
        grid = CoarseGrid(material, velocity, 1.0, (0, 3000, 0, 600), spacing=(m, m), order=(q, q))
        row = []
        for behind in (2, 6, 10, 14, 18):
            for dy in (0, 6, 10):
                worst = 0.0
                for _ in range(12):
                    s = np.array([2900 - rng.integers(0, 8), 300 + rng.integers(0, 8)])
                    back = int(round(behind * ell_h * m))
                    t = s + np.array([-back - (NEAR_RADIUS * m if back < NEAR_RADIUS * m else 0),
                                      dy * m + rng.integers(-2, 3)]).astype(int)
                    boxes = np.array([[s[0], s[1], 1, 1], [t[0], t[1], 1, 1]])
                    pre = grid.precorrection(boxes, np.array([[0, 0], [1, 1]]))
                    plan = grid.plan(np.array([s[0], t[0]]), np.array([s[1], t[1]]), np.array([0, 1]), pre)
                    got = plan.far(np.array([1.0, 0.0]))[1]
                    ref = influence_at(material, velocity, 1.0, float(t[0] - s[0]), float(t[1] - s[1]))
                    worst = max(worst, abs(got / ref - 1.0))
                row.append(f"{behind} ell/{dy} H: {worst:.0e}")
        print(f"ell = {ell_h} H: " + ", ".join(row))


if __name__ == "__main__":
    import sys

    _measure_wake_error() if "--wake" in sys.argv[1:] else _measure_grid_error()
