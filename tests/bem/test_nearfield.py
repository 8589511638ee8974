"""bem.operator.nearfield: pair-by-pair block convolution against brute-force summation.

The block product is exact (circulant embedding on a doubled block, no aliasing), so it must equal the
direct sum over the listed pairs to rounding (~1e-15 relative), for boxes smaller and larger than a block
(several blocks per box, overhanging blocks), pairs listed in one order only, and a kernel table that
covers exactly the span of the listed boxes (overhanging block entries would need offsets beyond it).
"""

import numpy as np
import pytest

from bem.operator.nearfield import BlockSet, NearField, block_shape

BOXES = np.array([[0, 0, 10, 12], [15, 3, 9, 9], [30, -5, 25, 14], [2, 20, 7, 30], [-12, -9, 1, 1]])
#: some pairs, not symmetric (3 -> 0 listed, 0 -> 3 not), every box with itself
PAIRS = np.array([(t, s) for t in range(5) for s in range(5) if t == s or (t + 2 * s) % 3 != 1])


def _span(boxes: np.ndarray, pairs: np.ndarray) -> tuple[int, int]:
    t, s = boxes[pairs[:, 0]], boxes[pairs[:, 1]]
    ex = np.max(np.maximum(t[:, 0] + t[:, 2] - s[:, 0], s[:, 0] + s[:, 2] - t[:, 0])) - 1
    ey = np.max(np.maximum(t[:, 1] + t[:, 3] - s[:, 1], s[:, 1] + s[:, 3] - t[:, 1])) - 1
    return int(ex), int(ey)


def _brute(table, boxes, pairs, vals):
    cx, cy = (table.shape[0] - 1) // 2, (table.shape[1] - 1) // 2
    out = [np.zeros((b[2], b[3])) for b in boxes]
    for t, s in pairs:
        bt, bs = boxes[t], boxes[s]
        di = bt[0] + np.arange(bt[2])[:, None, None, None] - bs[0] - np.arange(bs[2])[None, None, :, None]
        dj = bt[1] + np.arange(bt[3])[None, :, None, None] - bs[1] - np.arange(bs[3])[None, None, None, :]
        out[t] += np.einsum("ijkl,kl->ij", table[cx + di, cy + dj], vals[s])
    return out


@pytest.mark.parametrize("block", [None, (4, 5), (10, 13), (32, 32)])
def test_block_product_equals_direct_sum(block):
    rng = np.random.default_rng(0)
    ex, ey = _span(BOXES, PAIRS)
    table = rng.standard_normal((2 * ex + 1, 2 * ey + 1))  # exactly the span: clipping is exercised
    blocks = BlockSet(BOXES, block or block_shape(BOXES[:, 2:]))
    near = NearField(blocks, table, PAIRS)
    vals = [rng.standard_normal((b[2], b[3])) for b in BOXES]
    buf = np.zeros(blocks.size)
    where = []
    for r, b in enumerate(BOXES):
        i, j = np.meshgrid(np.arange(b[2]), np.arange(b[3]), indexing="ij")
        where.append(blocks.locate(np.full(i.size, r), i.ravel(), j.ravel()))
        buf[where[-1]] = vals[r].ravel()
    assert len(np.unique(np.concatenate(where))) == sum(b[2] * b[3] for b in BOXES)  # no two entries collide
    out = near.apply(buf)
    ref = _brute(table, BOXES, PAIRS, vals)
    scale = max(float(np.abs(r).max()) for r in ref)
    for r in range(len(BOXES)):
        np.testing.assert_allclose(out[where[r]].reshape(BOXES[r, 2], BOXES[r, 3]), ref[r], rtol=0,
                                   atol=1e-13 * scale)


def test_unlisted_pairs_are_not_coupled():
    rng = np.random.default_rng(1)
    table = rng.standard_normal((141, 141))
    blocks = BlockSet(BOXES[:2], (8, 8))
    near = NearField(blocks, table, np.array([[0, 0], [1, 1]]))
    buf = np.zeros(blocks.size)
    i, j = np.meshgrid(np.arange(BOXES[1, 2]), np.arange(BOXES[1, 3]), indexing="ij")
    buf[blocks.locate(np.full(i.size, 1), i.ravel(), j.ravel())] = 1.0  # load box 1 only
    i, j = np.meshgrid(np.arange(BOXES[0, 2]), np.arange(BOXES[0, 3]), indexing="ij")
    assert np.abs(near.apply(buf)[blocks.locate(np.zeros(i.size, dtype=int), i.ravel(), j.ravel())]).max() \
        < 1e-13


def _smallest_5_smooth_at_least(n: int) -> int:
    m = n
    while True:
        k = m
        for p in (2, 3, 5):
            while k % p == 0:
                k //= p
        if k == 1:
            return m
        m += 1


def test_block_padding_is_the_next_5_smooth_length():
    """Each block side is half the smallest 5-smooth length (a fast real FFT) of at least twice the
    quantile box side: boxes 11 cells wide get 12-cell blocks (2 x 12 = 24), not 11 (22 = 2 x 11 has the
    slower factor 11); the quantile is over all boxes, per direction."""
    for side in range(1, 41):
        boxes = np.full((5, 2), [side, 7])
        bx, by = block_shape(boxes)
        assert bx == _smallest_5_smooth_at_least(2 * max(2, side)) // 2, side
        assert by == _smallest_5_smooth_at_least(14) // 2
    assert block_shape(np.array([[11, 11]] * 3)) == (12, 12)
    # 90 % quantile of the sides 1..10 per direction: 9.1 -> 10 cells, padded 20 -> blocks of 10
    sides = np.stack([np.arange(1, 11), np.arange(1, 11)[::-1]], axis=1)
    assert block_shape(sides) == (10, 10)
