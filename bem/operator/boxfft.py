"""Zero-padded FFT convolution of many small boxes with one kernel table, batched.

A box of shape ``(bx, by)`` convolved with a kernel table (offsets centred, :func:`bem.operator.influence.
influence_table` layout) is exact by zero padding to at least ``(2 bx - 1, 2 by - 1)``. Boxes whose padded
shapes agree are stacked and transformed by one ``scipy.fft`` call over the stack, so a thousand clusters
cost a few calls per product, not a thousand. Boxes are stacked by their exact shape, so every box is
transformed exactly as it would be alone (padded to the next fast length; the circulant inverse of a box
is the same in a stack as unbatched).

Data live in one flat buffer: box ``b`` occupies ``base[b] + i * stride[b] + j`` for ``0 <= i < bx``,
``0 <= j < by``, the rest of its padded block is zero on input.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Iterator

import numpy as np
import scipy.fft as sfft

from bem._runtime import parallel

#: Bytes of kernel FFTs kept across batches (keyed by kernel table, embedded extent and padded shape; the
#: table is held so its id stays unique). A dense field has a few hundred stack shapes per product (active
#: boxes, grid footprints, preconditioner boxes): a count limit of 64 made every product re-transform them.
KERNEL_HAT_BYTES = 256 * 2**20
_KERNEL_HAT: OrderedDict[tuple[int, int, int, int, int], tuple[np.ndarray, np.ndarray]] = OrderedDict()
_KERNEL_HAT_SIZE = 0
_KERNEL_HAT_LOCK = threading.Lock()  # cases may run in threads (elastowear sweep)


def fft_shape(bx: int, by: int) -> tuple[int, int]:
    """Padded shape for exact linear convolution of a ``(bx, by)`` box with itself."""
    return sfft.next_fast_len(2 * bx - 1, real=True), sfft.next_fast_len(2 * by - 1, real=True)


def kernel_hat(table: np.ndarray, bx: int, by: int) -> np.ndarray:
    """rFFT of the circulant embedding of ``table`` (offsets centred, extent at least ``(bx - 1, by - 1)``)
    for a ``(bx, by)`` box acting on itself: offsets up to ``(bx - 1, by - 1)`` on :func:`fft_shape`.
    Cached per table (tables are themselves cached upstream), so a warm rerun transforms no kernel."""
    cx, cy = (table.shape[0] - 1) // 2, (table.shape[1] - 1) // 2
    ex, ey = bx - 1, by - 1
    shape = fft_shape(bx, by)
    key = (id(table), ex, ey, shape[0], shape[1])
    with _KERNEL_HAT_LOCK:
        hit = _KERNEL_HAT.get(key)
        if hit is not None and hit[0] is table:
            _KERNEL_HAT.move_to_end(key)
            return hit[1]
    emb = np.zeros(shape)
    emb[: 2 * ex + 1, : 2 * ey + 1] = table[cx - ex : cx + ex + 1, cy - ey : cy + ey + 1]
    emb = np.roll(emb, (-ex, -ey), axis=(0, 1))
    khat = sfft.rfft2(emb, workers=parallel.fft_workers(emb.size))
    with _KERNEL_HAT_LOCK:
        global _KERNEL_HAT_SIZE
        _KERNEL_HAT[key] = (table, khat)
        _KERNEL_HAT_SIZE += khat.nbytes
        while _KERNEL_HAT_SIZE > KERNEL_HAT_BYTES and len(_KERNEL_HAT) > 1:
            _KERNEL_HAT_SIZE -= _KERNEL_HAT.popitem(last=False)[1][1].nbytes
    return khat


class BoxBatch:
    """Many boxes, grouped into stacks that share one flat buffer.

    ``shapes``: (n, 2) box shapes. Attributes ``base`` and ``stride`` (per box) locate box ``b``'s entry
    ``(i, j)`` at ``base[b] + i * stride[b] + j`` in a buffer of length ``size``. ``by_padded``: stack
    boxes of equal padded shape (fewest stacks; every box's convolution is exact, embedded to the largest
    member's extent); else boxes of equal shape (each box transformed exactly as alone, which the
    circulant inverse of :meth:`convolve` ``inverse=True`` needs to stay the per-box preconditioner:
    measured, padding boxes to longer periods turned c = 1000 at De = 1 from 17 into 103 active-set
    iterations, and embedding the kernel over the whole longer period a viscoelastic 30-asperity field
    from 220 into 1038 GMRES iterations).
    """

    def __init__(self, shapes: np.ndarray, by_padded: bool = False) -> None:
        shapes = np.asarray(shapes, dtype=np.int64).reshape(-1, 2)
        self.shapes = shapes
        self.base = np.zeros(len(shapes), dtype=np.int64)
        self.stride = np.zeros(len(shapes), dtype=np.int64)
        #: (start, count, embedded box shape, padded shape, member boxes) per stack
        self.stacks: list[tuple[int, int, tuple[int, int], tuple[int, int], np.ndarray]] = []
        start = 0
        if by_padded:
            padded = np.array([fft_shape(int(bx), int(by)) for bx, by in shapes], dtype=np.int64)
            keys, inverse = np.unique(padded.reshape(-1, 2), axis=0, return_inverse=True)
        else:
            keys, inverse = np.unique(shapes, axis=0, return_inverse=True)
        for k in range(len(keys)):
            members = np.flatnonzero(inverse.ravel() == k)
            bx, by = shapes[members].max(axis=0)
            mx, my = fft_shape(int(bx), int(by))
            self.base[members] = start + np.arange(len(members)) * (mx * my)
            self.stride[members] = my
            self.stacks.append((start, len(members), (int(bx), int(by)), (mx, my), members))
            start += len(members) * mx * my
        self.size = start
        self._hats: dict[int, tuple[np.ndarray, list[np.ndarray]]] = {}

    def flat_index(self, box: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """Buffer positions of entries ``(i, j)`` of boxes ``box`` (arrays of equal length)."""
        return self.base[box] + i * self.stride[box] + j

    def views(self, buf: np.ndarray) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """``(stack array (count, mx, my), member boxes)`` views of ``buf`` per stack."""
        for start, count, _box, (mx, my), members in self.stacks:
            yield buf[start : start + count * mx * my].reshape(count, mx, my), members

    def convolve(self, buf: np.ndarray, table: np.ndarray, inverse: bool = False) -> np.ndarray:
        """Every box convolved with ``table`` (or, ``inverse``, deconvolved by its circulant symbol on the
        padded shape), as a new buffer; each box's result is valid on its own ``(bx, by)`` part."""
        out = np.empty_like(buf)
        memo = self._hats.get(id(table))
        if memo is None or memo[0] is not table:
            memo = (table, [kernel_hat(table, bx, by) for _s, _c, (bx, by), _p, _m in self.stacks])
            self._hats[id(table)] = memo
        for (stack, _), (start, count, _b, shape, _m), khat in zip(self.views(buf), self.stacks, memo[1],
                                                                   strict=True):
            w = parallel.fft_workers(stack.size)
            sh = sfft.rfft2(stack, workers=w)
            sh = sh / khat if inverse else sh * khat
            out[start : start + count * shape[0] * shape[1]] = sfft.irfft2(sh, s=shape, workers=w).ravel()
        return out
