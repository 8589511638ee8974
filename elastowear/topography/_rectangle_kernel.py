"""Compiled kernel of :func:`elastowear.topography.missing.largest_valid_rectangle`.

Row by row, ``hist[j]`` counts the consecutive valid pixels ending at row ``i`` in column ``j``; the
largest rectangle under that histogram is found with a stack of columns of increasing height (each
column pushed and popped once), so the whole map costs ``O(nx ny)``. Returns ``(area, i0, i1, j0, j1)``,
the first rectangle of maximal area in row order, half-open index ranges.
"""

from __future__ import annotations

import numba as nb
import numpy as np

import bem  # noqa: F401  -- configures numba's cache directory before the kernel below is compiled


@nb.njit(cache=True, nogil=True)
def max_rectangle(valid: np.ndarray) -> tuple[int, int, int, int, int]:  # pragma: no cover - compiled
    nx, ny = valid.shape
    hist = np.zeros(ny + 1, dtype=np.int64)  # hist[ny] = 0: a sentinel that empties the stack
    stack = np.empty(ny + 1, dtype=np.int64)
    best, bi0, bi1, bj0, bj1 = 0, 0, 0, 0, 0
    for i in range(nx):
        for j in range(ny):
            hist[j] = hist[j] + 1 if valid[i, j] else 0
        top = 0
        for j in range(ny + 1):
            while top > 0 and hist[stack[top - 1]] >= hist[j]:
                h = hist[stack[top - 1]]
                top -= 1
                left = stack[top - 1] + 1 if top > 0 else 0
                area = h * (j - left)
                if area > best:
                    best, bi0, bi1, bj0, bj1 = area, i - h + 1, i + 1, left, j
            stack[top] = j
            top += 1
    return best, bi0, bi1, bj0, bj1
