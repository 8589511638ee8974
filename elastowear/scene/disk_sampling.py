"""Uniform random centres in a square with a minimum distance (hard-core point process), in O(n log n).

Two regimes, chosen by the area fraction ``phi = n pi d^2 / (4 (side + d)^2)`` the disks of diameter ``d``
ask for and their count:

* **sparse** (``phi <= SPARSE_FRACTION`` or ``n <= RSA_MAX_COUNT``): random sequential addition (each
  uniform candidate accepted unless closer than ``d`` to an accepted centre), vectorised by chunks
  (:class:`scipy.spatial.cKDTree` against the accepted centres, then the chunk's own close pairs in
  candidate order): the same centres as one candidate at a time.
* **dense** (otherwise): maximal Poisson-disk sampling by cell darts (a background grid of cells of side
  ``d/sqrt(2)``, so a cell holds at most one centre). In each sweep every still-open cell receives one
  uniform dart, in 25 phases by ``(i mod 5, j mod 5)`` (in random order; darts of one phase lie at least
  four cells apart, ``> d``, so they cannot conflict), each tested against the accepted centres of its
  5 x 5 neighbourhood; a cell is closed once it holds a centre or has missed ``CELL_MISSES`` darts in a
  row. It stops after the first complete sweep holding ``n`` centres (each sweep treats the whole square
  alike) or at saturation, an area fraction of about 0.49 of the square of side ``side + d`` for large
  squares (measured 0.48-0.495 over seeds, sides 40-500; 0.29-0.45 for sides of 2-10 d, where the
  edges weigh); then a seeded uniform choice of ``n`` of its centres is returned. ``DENSE_FRACTION`` is
  the largest fraction accepted up front; a sampling that still falls short (small squares) is reported
  with the count it reached.

Both are deterministic in the generator passed, uniform in the square, and never place two centres closer
than ``d``.
"""

from __future__ import annotations

import math

import numpy as np

#: Random sequential addition is used up to this area fraction, and for any fraction (up to
#: ``DENSE_FRACTION``) up to ``RSA_MAX_COUNT`` centres (measured: 4000 centres at 0.44 in 0.8 s; 1e5 at 0.1
#: in ~3 s, at 0.3 in 10 s, where the dense sampler takes 1 s).
SPARSE_FRACTION = 0.1
RSA_MAX_COUNT = 10_000
#: Largest area fraction of disks of diameter ``d`` in the square (of side ``side + d``, the centres'
#: square grown by the disks' radius) accepted up front: below the saturation of the dense sampler
#: for squares of side >= 10 d (measured >= 0.454), so every count it allows there is reached.
DENSE_FRACTION = 0.44
#: Candidates per batch of random sequential addition, and batches at most per asperity asked for.
SPARSE_BATCH = 4096
SPARSE_ATTEMPTS = 1000
#: Consecutive missed darts after which a cell of the dense sampler is closed.
CELL_MISSES = 12
#: Sweeps of the dense sampler at most (each closes most open cells; it saturates in about 40).
MAX_SWEEPS = 400


def max_count(side: float, d: float) -> int:
    """The largest count :func:`place_disks` accepts for centres in a square of side ``side`` at minimum
    distance ``d`` (both length): ``DENSE_FRACTION (side + d)^2 / (pi d^2 / 4)``."""
    if d <= 0.0:
        return 2**62
    return int(DENSE_FRACTION * (side + d) ** 2 / (math.pi * d * d / 4.0))


def place_disks(n: int, side: float, d: float, rng: np.random.Generator) -> np.ndarray:
    """``n`` centres (n, 2) (length) uniform in ``[-side/2, side/2]^2``, no two closer than ``d`` (length;
    0 = independent uniform points). Raises ``ValueError`` (with the count reached) when ``n`` exceeds
    :func:`max_count` or the dense sampler saturates below ``n``."""
    if d <= 0.0:
        return rng.uniform(-side / 2, side / 2, size=(n, 2))
    limit = max_count(side, d)
    if n > limit:
        raise ValueError(f"{n} disks of diameter {d:g} need an area fraction above {DENSE_FRACTION} of the "
                         f"square of side {side:g} + {d:g} (random addition jams at 0.547 and this sampler "
                         f"saturates near 0.49); allowed: count <= {limit}")
    phi = n * math.pi * d * d / 4.0 / (side + d) ** 2
    if phi <= SPARSE_FRACTION or n <= RSA_MAX_COUNT:
        return _sparse(n, side, d, rng)
    pts = _dense(side, d, rng, n)
    if len(pts) < n:
        raise ValueError(f"the sampling saturated at {len(pts)} centres at min_distance {d:g} in a square of "
                         f"side {side:g}; allowed: count <= {len(pts)}")
    return pts[np.sort(rng.choice(len(pts), size=n, replace=False))]


def _sparse(n: int, side: float, d: float, rng: np.random.Generator) -> np.ndarray:
    """Random sequential addition: candidates drawn in batches of ``SPARSE_BATCH``, each accepted in order
    unless closer than ``d`` to an accepted one, until ``n``. Vectorised by chunks of a batch (a chunk is
    tested against the accepted centres with a k-d tree, then in order against its own accepted
    candidates along the pairs closer than ``d``): the same centres as testing one candidate at a time."""
    from scipy.spatial import cKDTree

    px = np.empty((0, 2))
    tries, d2 = 0, d * d
    while len(px) < n:
        if tries >= SPARSE_ATTEMPTS * n:  # acceptance stays above ~1/2 below SPARSE_FRACTION
            raise ValueError(f"only {len(px)} centres placed at min_distance {d:g} after {tries} attempts")
        batch = rng.uniform(-side / 2, side / 2, size=(min(SPARSE_BATCH, SPARSE_ATTEMPTS * n - tries), 2))
        tries += len(batch)
        start = 0
        while start < len(batch) and len(px) < n:
            need = n - len(px)
            chunk = batch[start: start + max(64, 2 * need)]
            start += len(chunk)
            ok = np.ones(len(chunk), dtype=bool)
            if len(px):
                _, idx = cKDTree(px).query(chunk, k=1, distance_upper_bound=d * (1.0 + 1e-9))
                near = idx < len(px)
                sq = np.sum((px[idx[near]] - chunk[near]) ** 2, axis=1)
                ok[np.flatnonzero(near)[sq < d2]] = False
            pairs = cKDTree(chunk).query_pairs(d * (1.0 + 1e-9), output_type="ndarray")
            if len(pairs):
                pairs = pairs[np.sum((chunk[pairs[:, 0]] - chunk[pairs[:, 1]]) ** 2, axis=1) < d2]
                pairs = pairs[ok[pairs[:, 0]] & ok[pairs[:, 1]]]
            if len(pairs):
                lo, hi = np.minimum(pairs[:, 0], pairs[:, 1]), np.maximum(pairs[:, 0], pairs[:, 1])
                order = np.argsort(hi, kind="stable")
                lo, hi = lo[order], hi[order]
                for k in range(len(hi)):  # in candidate order: an accepted earlier partner rejects
                    if ok[lo[k]] and ok[hi[k]]:
                        ok[hi[k]] = False
            px = np.vstack([px, chunk[ok][:need]])
    return px


def _dense(side: float, d: float, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
    """The cell-dart sampling, stopped after the first complete sweep that holds ``n`` centres (every sweep
    treats the whole square alike, so the state after it is homogeneous) or at saturation."""
    cell = d / math.sqrt(2.0)
    m = int(math.ceil(side / cell))
    grid = np.full((m + 4, m + 4), -1, dtype=np.int64)  # 2 cells of padding each side
    px = np.empty(m * m)
    py = np.empty(m * m)
    count = 0
    misses = np.zeros((m, m), dtype=np.int64)
    open_ = np.ones((m, m), dtype=bool)
    # cells at the far edge are partial: darts are drawn in the cell, clipped to the square by rejection
    offsets = [(di, dj) for di in range(-2, 3) for dj in range(-2, 3) if (di, dj) != (0, 0)]
    phases = [(a, b) for a in range(5) for b in range(5)]
    d2 = d * d
    for _ in range(MAX_SWEEPS):
        if not open_.any() or (n is not None and count >= n):
            break
        for k in rng.permutation(len(phases)):
            a, b = phases[k]
            sub = open_[a::5, b::5]
            ii, jj = np.nonzero(sub)
            if ii.size == 0:
                continue
            ii, jj = 5 * ii + a, 5 * jj + b
            x = -side / 2 + cell * (ii + rng.random(ii.size))
            y = -side / 2 + cell * (jj + rng.random(ii.size))
            ok = (x <= side / 2) & (y <= side / 2)
            for di, dj in offsets:
                idx = grid[ii + 2 + di, jj + 2 + dj]
                has = idx >= 0
                near = np.zeros(ii.size, dtype=bool)
                near[has] = (px[idx[has]] - x[has]) ** 2 + (py[idx[has]] - y[has]) ** 2 < d2
                ok &= ~near
            acc = np.flatnonzero(ok)
            new = np.arange(count, count + acc.size)
            px[new], py[new] = x[acc], y[acc]
            grid[ii[acc] + 2, jj[acc] + 2] = new
            count += acc.size
            open_[ii[acc], jj[acc]] = False
            miss = np.flatnonzero(~ok)
            misses[ii[miss], jj[miss]] += 1
            open_[ii[miss], jj[miss]] &= misses[ii[miss], jj[miss]] < CELL_MISSES
    return np.column_stack([px[:count], py[:count]])
