"""Uniform random centres in a square with a minimum distance (hard-core point process), in O(n log n).

Two regimes, chosen by the area fraction ``phi = n pi d^2 / (4 side^2)`` the disks of diameter ``d`` ask
for:

* **sparse** (``phi <= SPARSE_FRACTION``): random sequential addition in vectorised batches. Each batch of
  uniform candidates is tested against the accepted centres (:class:`scipy.spatial.cKDTree`) and against
  each other (a candidate closer than ``d`` to an earlier candidate of its batch that passed is dropped),
  until ``n`` are accepted; acceptance stays above ~1/2 here, so a few batches suffice.
* **dense**: maximal Poisson-disk sampling by cell darts (a background grid of cells of side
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

#: Area fraction up to which random sequential addition in batches is used.
SPARSE_FRACTION = 0.2
#: Largest area fraction of disks of diameter ``d`` in the square (of side ``side + d``, the centres'
#: square grown by the disks' radius) accepted up front: below the saturation of the dense sampler
#: for squares of side >= 10 d (measured >= 0.454), so every count it allows there is reached.
DENSE_FRACTION = 0.44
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
                         f"square of side {side:g} + {d:g}; allowed: count <= {limit}")
    phi = n * math.pi * d * d / 4.0 / (side + d) ** 2
    if phi <= SPARSE_FRACTION:
        return _sparse(n, side, d, rng)
    pts = _dense(side, d, rng, n)
    if len(pts) < n:
        raise ValueError(f"the sampling saturated at {len(pts)} centres at min_distance {d:g} in a square of "
                         f"side {side:g}; allowed: count <= {len(pts)}")
    return pts[np.sort(rng.choice(len(pts), size=n, replace=False))]


def _sparse(n: int, side: float, d: float, rng: np.random.Generator) -> np.ndarray:
    from scipy.spatial import cKDTree

    pts = np.empty((0, 2))
    rounds = 0
    while len(pts) < n:
        rounds += 1
        if rounds > 200:  # acceptance stays above ~1/2 below SPARSE_FRACTION: never reached
            raise ValueError(f"only {len(pts)} centres placed at min_distance {d:g}")
        need = n - len(pts)
        cand = rng.uniform(-side / 2, side / 2, size=(max(64, 2 * need), 2))
        if len(pts):
            dist, _ = cKDTree(pts).query(cand, k=1, distance_upper_bound=d)
            cand = cand[~(dist < d)]
        if len(cand) > 1:
            pairs = cKDTree(cand).query_pairs(d, output_type="ndarray")
            if len(pairs):
                # the later candidate of each close pair goes (both passed the test above): conservative
                drop = np.zeros(len(cand), dtype=bool)
                drop[np.max(pairs, axis=1)] = True
                cand = cand[~drop]
        pts = np.vstack([pts, cand[:need]])
    return pts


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
