"""Groups of axis-aligned boxes by single linkage (contacts far apart are computed group by group:
:mod:`bem.stress.groups`; the scene's resource check plans with the same rule)."""

from __future__ import annotations

import numpy as np

#: Separation between groups in units of max(deepest depth, largest patch side) (:mod:`bem.stress.groups`).
SEPARATION_FACTOR = 10.0


def group_boxes(lo: np.ndarray, hi: np.ndarray, gap: float) -> np.ndarray:
    """Group labels (0, 1, ...) of axis-aligned boxes ``[lo_k, hi_k]`` ((K, 2) arrays, length) by single
    linkage: boxes closer than ``gap`` (Chebyshev distance between the boxes, length) share a group.
    O(K log K) candidate search (:class:`scipy.spatial.cKDTree` on the centres)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    lo, hi = np.atleast_2d(lo), np.atleast_2d(hi)
    k = lo.shape[0]
    if k == 1:
        return np.zeros(1, dtype=np.int64)
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    reach = float(gap + 2.0 * half.max())
    pairs = cKDTree(centre).query_pairs(reach, p=np.inf, output_type="ndarray")
    if pairs.size:
        i, j = pairs[:, 0], pairs[:, 1]
        dist = np.max(np.abs(centre[i] - centre[j]) - half[i] - half[j], axis=1)
        pairs = pairs[dist < gap]
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(k, k))
    return connected_components(graph, directed=False)[1].astype(np.int64)
