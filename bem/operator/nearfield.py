"""Exact near-field coupling of many boxes on one lattice, pair by pair, in small FFT blocks.

Units: the values convolved are those of the caller (pressure in force/length² on the fine lattice, spread
loads on the coarse one); the kernel table gives length per unit value; frame :mod:`bem.conventions`.

Each box (a candidate region, or a region's coarse footprint) is cut into ``Bx x By`` blocks. A block pair
``(target t, source s)`` with origin offset ``d = o_t - o_s`` (lattice cells) is one circulant product on a
``2Bx x 2By`` padding: ``y_t[i] = sum_k K(d + i - k) x_s[k]`` needs the kernel at offsets ``d + u``,
``|u| <= B - 1``, which the embedding holds at ``u mod 2B`` without aliasing. A block may overhang its
box; its entries there are zero and their results unused, so kernel offsets beyond the span of the two
boxes are never needed (they are embedded as zero). Every block is transformed
once per product; the transformed target of a block is the sum over its listed sources of kernel
transform times source transform, so the cost is O(blocks B² log B + pairs B²), independent of how the
near pairs chain. (One FFT over the bounding box of each connected component of the near pairs, the
alternative, costs the area of those boxes: in a dense random field of 1000 asperities the near pairs
chain into components of up to 73 asperities, boxes of 23 M cells against 0.2 M active ones.)

Kernel transforms are kept per distinct offset (translation invariance: a regular row shares them).
"""

from __future__ import annotations

import numba as nb
import numpy as np
import scipy.fft as sfft

from bem._runtime import parallel

#: Block sides cover this quantile of the box sides (a larger box is cut into several blocks).
BLOCK_QUANTILE = 0.9


def block_shape(shapes: np.ndarray) -> tuple[int, int]:
    """Block sides ``(Bx, By)`` for boxes of ``shapes`` ((n, 2) cells): the :data:`BLOCK_QUANTILE` of the
    box sides per direction, so that most boxes are one block; ``2B`` is a 5-smooth FFT length."""
    side = np.quantile(np.asarray(shapes, dtype=float).reshape(-1, 2), BLOCK_QUANTILE, axis=0)
    return tuple(sfft.next_fast_len(2 * max(2, int(np.ceil(m))), real=True) // 2 for m in side)


class BlockSet:
    """Boxes ``(i0, j0, nx, ny)`` (lattice cells) cut into ``Bx x By`` blocks, in one zero-padded buffer of
    shape ``(blocks, 2Bx, 2By)``; box ``r``'s entry ``(i, j)`` (box-local) lives at :meth:`locate`."""

    def __init__(self, boxes: np.ndarray, block: tuple[int, int]) -> None:
        self.boxes = np.asarray(boxes, dtype=np.int64).reshape(-1, 4)
        self.Bx, self.By = (int(b) for b in block)
        self.nbx = -(-self.boxes[:, 2] // self.Bx)
        self.nby = -(-self.boxes[:, 3] // self.By)
        counts = self.nbx * self.nby
        self.first = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
        self.count = int(counts.sum())
        box = np.repeat(np.arange(len(self.boxes)), counts)
        k = np.arange(self.count) - self.first[box]
        self.block_box = box
        self.origin = np.stack([self.boxes[box, 0] + (k // self.nby[box]) * self.Bx,
                                self.boxes[box, 1] + (k % self.nby[box]) * self.By], axis=1)

    @property
    def padded(self) -> tuple[int, int]:
        """Padded block shape ``(2Bx, 2By)``."""
        return 2 * self.Bx, 2 * self.By

    @property
    def size(self) -> int:
        """Length of the flat padded buffer."""
        return self.count * 4 * self.Bx * self.By

    def locate(self, box: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """Flat buffer positions of box-local entries ``(i, j)`` of boxes ``box`` (int arrays)."""
        Bx, By = self.Bx, self.By
        blk = self.first[box] + (i // Bx) * self.nby[box] + (j // By)
        return blk * (4 * Bx * By) + (i % Bx) * (2 * By) + (j % By)


@nb.njit(cache=True, nogil=True)
def _accumulate(lo: int, hi: int, X: np.ndarray, H: np.ndarray, ptr: np.ndarray, src: np.ndarray,
                hat: np.ndarray, Y: np.ndarray) -> None:
    """``Y[t] = sum_p H[hat[p]] X[src[p]]`` over pairs ``ptr[t] .. ptr[t+1]``, targets ``lo .. hi-1``."""
    nx, ny = X.shape[1], X.shape[2]
    for t in range(lo, hi):
        for a in range(nx):
            for b in range(ny):
                Y[t, a, b] = 0.0
        for p in range(ptr[t], ptr[t + 1]):
            s = src[p]
            k = hat[p]
            for a in range(nx):
                for b in range(ny):
                    Y[t, a, b] += H[k, a, b] * X[s, a, b]


@nb.njit(cache=True, nogil=True)
def _embed(table: np.ndarray, offsets: np.ndarray, out: np.ndarray) -> None:
    """``out[k]``: the circulant embedding (shape ``(2Bx, 2By)``) of ``table`` around ``offsets[k]``:
    entry ``(u mod 2Bx, v mod 2By)`` = kernel at ``offsets[k] + (u, v)``, ``|u| < Bx``, ``|v| < By``; zero
    where that lies beyond the table and on the unused middle row and column."""
    cx, cy = (table.shape[0] - 1) // 2, (table.shape[1] - 1) // 2
    px, py = out.shape[1], out.shape[2]
    Bx, By = px // 2, py // 2
    for k in range(offsets.shape[0]):
        ox, oy = offsets[k, 0], offsets[k, 1]
        for a in range(px):
            u = a if a < Bx else a - px
            ix = ox + u + cx
            inx = a != Bx and 0 <= ix <= 2 * cx
            for b in range(py):
                v = b if b < By else b - py
                iy = oy + v + cy
                if inx and b != By and 0 <= iy <= 2 * cy:
                    out[k, a, b] = table[ix, iy]
                else:
                    out[k, a, b] = 0.0


class NearField:
    """Exact coupling of the listed box pairs of a :class:`BlockSet` through a kernel ``table`` (offsets
    centred: entry ``[cx + di, cy + dj]`` is the response at lattice offset ``(di, dj)``, target minus
    source; the table must cover the offsets between the entries of every listed pair of boxes).

    ``pairs``: (m, 2) int array of ``(target box, source box)``, each pair once (include ``(r, r)`` for a
    box's own coupling). :meth:`apply` maps a padded buffer of source values to one of target values.
    """

    def __init__(self, blocks: BlockSet, table: np.ndarray, pairs: np.ndarray) -> None:
        self.blocks = blocks
        pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        # block pairs: every block of the target box with every block of the source box (vectorised)
        nt = (blocks.nbx * blocks.nby)[pairs[:, 0]]
        ns = (blocks.nbx * blocks.nby)[pairs[:, 1]]
        per = nt * ns
        pair = np.repeat(np.arange(len(pairs)), per)
        k = np.arange(int(per.sum())) - np.repeat(np.cumsum(per) - per, per)
        tgt = blocks.first[pairs[pair, 0]] + k // ns[pair]
        src = blocks.first[pairs[pair, 1]] + k % ns[pair]
        order = np.lexsort((src, tgt))
        tgt, src = tgt[order], src[order]
        off = blocks.origin[tgt] - blocks.origin[src]
        uniq, hat = np.unique(off, axis=0, return_inverse=True)
        self.ptr = np.searchsorted(tgt, np.arange(blocks.count + 1)).astype(np.int64)
        self.src = src.astype(np.int64)
        self.hat = hat.ravel().astype(np.int64)
        self.pair_count = len(tgt)
        self.hats = self._kernel_hats(table, uniq, blocks.Bx, blocks.By)

    @staticmethod
    def _kernel_hats(table: np.ndarray, offsets: np.ndarray, Bx: int, By: int) -> np.ndarray:
        """rFFTs (offsets, 2Bx, By + 1) of the circulant embeddings of the kernel around each offset
        (offsets beyond the table, which only overhanging block entries would use, embedded as zero)."""
        out = np.empty((len(offsets), 2 * Bx, By + 1), dtype=complex)
        chunk = max(1, 2**22 // (4 * Bx * By))
        emb = np.empty((min(chunk, max(1, len(offsets))), 2 * Bx, 2 * By))
        for k0 in range(0, len(offsets), chunk):
            part = np.ascontiguousarray(offsets[k0 : k0 + chunk], dtype=np.int64)
            e = emb[: len(part)]
            _embed(table, part, e)
            out[k0 : k0 + len(part)] = sfft.rfft2(e, workers=parallel.fft_workers(e.size))
        return out

    @property
    def nbytes(self) -> int:
        """Memory of the kernel transforms (bytes)."""
        return int(self.hats.nbytes)

    def apply(self, buf: np.ndarray) -> np.ndarray:
        """Target values (flat padded buffer, valid at the boxes' entries) of source values ``buf`` (same
        layout, zero outside the boxes' entries)."""
        shape = self.blocks.padded
        w = parallel.fft_workers(buf.size)
        X = sfft.rfft2(buf.reshape(self.blocks.count, *shape), workers=w)
        Y = np.empty_like(X)
        parallel.run_blocks(_accumulate, self.blocks.count, X, self.hats, self.ptr, self.src, self.hat, Y,
                            cost=self.pair_count * X.shape[1] * X.shape[2])
        return sfft.irfft2(Y, s=shape, workers=w).ravel()
