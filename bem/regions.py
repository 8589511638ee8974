"""Candidate regions: one rectangle of cells per asperity on the global lattice, sized from Hertz.

Frame and lattice: :mod:`bem.conventions` (cell ``(i, j)`` of the lattice is centred at ``(i h, j h)``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from bem.hertz import Hertz
from bem.material import Material

#: Initial half-width of a candidate region, in long-term Hertz radii of the load per asperity.
REGION_HALF_WIDTH = 1.3
#: Factor by which a region side grows when the contact reaches it.
REGION_GROWTH = 1.5
#: A contact closer than this to the midline between two asperities means the asperities' contacts merge.
MIN_GAP_CELLS = 2
#: Largest number of candidate cells a plan may have (memory/time guard, checked before any work).
MAX_CELLS = 4_000_000


@dataclass(frozen=True)
class Region:
    """Lattice cells ``i0 <= i < i0 + nx``, ``j0 <= j < j0 + ny`` around asperity ``index``.

    ``limits`` are the lattice bounds ``(i_lo, i_hi, j_lo, j_hi)`` the region may never cross (midlines to
    neighbouring asperities), so regions never overlap.
    """

    index: int
    centre: tuple[float, float]
    i0: int
    j0: int
    nx: int
    ny: int
    limits: tuple[int, int, int, int]

    @property
    def size(self) -> int:
        return self.nx * self.ny

    def x(self, h: float) -> np.ndarray:
        """Cell-centre x coordinates (length)."""
        return (self.i0 + np.arange(self.nx)) * h

    def y(self, h: float) -> np.ndarray:
        """Cell-centre y coordinates (length)."""
        return (self.j0 + np.arange(self.ny)) * h

    def height(self, h: float, radius: float) -> np.ndarray:
        """Asperity surface height ``f = ((x-cx)^2 + (y-cy)^2)/(2 r)`` at the cell centres, shape (nx, ny)."""
        dx = self.x(h) - self.centre[0]
        dy = self.y(h) - self.centre[1]
        return (dx[:, None] ** 2 + dy[None, :] ** 2) / (2.0 * radius)

    def grown(self, sides: tuple[bool, bool, bool, bool]) -> Region:
        """A copy grown by :data:`REGION_GROWTH` on the flagged sides (-x, +x, -y, +y), within ``limits``."""
        lo_i, hi_i, lo_j, hi_j = self.i0, self.i0 + self.nx, self.j0, self.j0 + self.ny
        gx = max(2, int(np.ceil((REGION_GROWTH - 1.0) * self.nx / 2)))
        gy = max(2, int(np.ceil((REGION_GROWTH - 1.0) * self.ny / 2)))
        if sides[0]:
            lo_i = max(self.limits[0], lo_i - gx)
        if sides[1]:
            hi_i = min(self.limits[1], hi_i + gx)
        if sides[2]:
            lo_j = max(self.limits[2], lo_j - gy)
        if sides[3]:
            hi_j = min(self.limits[3], hi_j + gy)
        return replace(self, i0=lo_i, j0=lo_j, nx=hi_i - lo_i, ny=hi_j - lo_j)

    def at_limit(self, side: int) -> bool:
        """Whether side ``side`` (0: -x, 1: +x, 2: -y, 3: +y) already touches its limit."""
        edge = (self.i0, self.i0 + self.nx, self.j0, self.j0 + self.ny)[side]
        return edge == self.limits[side]


@dataclass(frozen=True)
class Plan:
    """Cell size ``h`` (length), regions, and the Hertz reference used to size them."""

    h: float
    regions: tuple[Region, ...]
    hertz_long: Hertz
    hertz_instantaneous: Hertz

    @property
    def cells(self) -> int:
        return sum(r.size for r in self.regions)


def _align(h: float, centres: np.ndarray) -> float:
    """Shrink ``h`` (by less than one cell in the smallest centre coordinate) so that every asperity
    centre sits on a cell centre when the centres are commensurate (rows at a spacing, centred on 0):
    the discretisation then has the layout's symmetry. Otherwise ``h`` is returned unchanged."""
    coords = np.abs(centres.ravel())
    coords = coords[coords > 1e-12 * max(1.0, coords.max(initial=0.0))]
    if len(coords) == 0:
        return h
    d = float(coords.min())
    h_new = d / np.ceil(d / h)
    ratio = coords / h_new
    return h_new if np.allclose(ratio, np.rint(ratio), rtol=0.0, atol=1e-9) else h


def _cone_min(s: np.ndarray, t: np.ndarray, strict: bool) -> np.ndarray:
    """For each point k, the smallest ``s_q`` over the other points q of its forward cone
    ``s_q - s_k >= |t_q - t_k|`` (``>`` if ``strict``); ``inf`` where the cone is empty.

    In the rotated coordinates ``u = s + t``, ``v = s - t`` the cone is the quadrant ``u_q >= u_k,
    v_q >= v_k`` (strictly, if ``strict``): an offline dominance query, done by a sweep in decreasing
    ``u`` with a Fenwick tree of prefix minima over the ranks of decreasing ``v``: O(n log n).
    """
    n = len(s)
    u, v = s + t, s - t
    v_vals = np.unique(v)
    rank = len(v_vals) - np.searchsorted(v_vals, v)  # 1 = largest v; the cone is a prefix of ranks
    tree = np.full(len(v_vals) + 1, np.inf).tolist()
    best = np.full(n, np.inf)
    order = np.lexsort((-v, -u))  # decreasing u, within equal u decreasing v
    sv, rk, uu = s.tolist(), rank.tolist(), u.tolist()
    size = len(tree) - 1

    def insert(i: int) -> None:
        r, val = rk[i], sv[i]
        while r <= size:
            if val < tree[r]:
                tree[r] = val
            r += r & -r

    def query(r: int) -> float:
        out = np.inf
        while r > 0:
            if tree[r] < out:
                out = tree[r]
            r -= r & -r
        return out

    idx = order.tolist()
    g = 0
    while g < n:
        e = g
        while e < n and uu[idx[e]] == uu[idx[g]]:
            e += 1
        for i in idx[g:e]:
            if strict:  # equal u is outside a strict cone: query the whole group before inserting it
                best[i] = query(rk[i] - 1)
            else:  # equal u and larger v (inserted just before, in this order) is inside
                best[i] = query(rk[i])
                insert(i)
        if strict:
            for i in idx[g:e]:
                insert(i)
        g = e
    return best


def _midline_limits(centres: np.ndarray, h: float, big: int) -> np.ndarray:
    """Lattice bounds ``(i_lo, i_hi, j_lo, j_hi)`` per asperity: the midlines to the nearest neighbour in
    each direction, a neighbour counting along the axis of larger separation (x on ties), ``+-big`` where
    there is none. Equal to checking every pair, in O(n log n) (:func:`_cone_min`)."""
    x, y = centres[:, 0], centres[:, 1]

    def mid(own: np.ndarray, other: np.ndarray, sign: float, fallback: int) -> np.ndarray:
        out = np.full(len(own), fallback, dtype=np.int64)
        ok = np.isfinite(other)
        out[ok] = np.floor(0.5 * (own[ok] + sign * other[ok]) / h + 0.5).astype(np.int64)
        return out

    hi_x = mid(x, _cone_min(x, y, strict=False), 1.0, big)  # nearest neighbour in +x
    lo_x = mid(x, _cone_min(-x, y, strict=False), -1.0, -big)
    hi_y = mid(y, _cone_min(y, x, strict=True), 1.0, big)
    lo_y = mid(y, _cone_min(-y, x, strict=True), -1.0, -big)
    return np.column_stack([lo_x, hi_x, lo_y, hi_y])


def plan_regions(
    material: Material,
    radius: float,
    centres: np.ndarray,
    load: float,
    cells: float = 48,
    half_width: float | None = None,
) -> Plan:
    """Plan the lattice and one candidate region per asperity.

    ``cells`` is the number of cells across the long-term Hertz contact diameter of one asperity carrying
    ``load / n`` (the cell size is then shrunk slightly so that commensurate centres sit on cell centres);
    ``half_width`` (length) overrides the initial square half-width of every region (default
    :data:`REGION_HALF_WIDTH` long-term Hertz radii). Raises ``ValueError`` naming the parameter
    when the asperities' contacts would merge or the plan exceeds :data:`MAX_CELLS`.
    """
    centres = np.atleast_2d(np.asarray(centres, dtype=float))
    if centres.ndim != 2 or centres.shape[1] != 2 or len(centres) == 0:
        raise ValueError(f"centres: shape {centres.shape} given, (n, 2) with n >= 1 required")
    if not (radius > 0 and np.isfinite(radius)):
        raise ValueError(f"radius = {radius!r}: must be finite and > 0")
    if not (load > 0 and np.isfinite(load)):
        raise ValueError(f"load = {load!r}: must be finite and > 0")
    if not (np.isfinite(cells) and cells >= 4):
        raise ValueError(f"cells = {cells!r}: must be >= 4")
    n = len(centres)
    hl = Hertz(load / n, radius, material.E_star_long)
    hi = Hertz(load / n, radius, material.E_star)
    h = _align(2.0 * hl.a / cells, centres)
    hw = REGION_HALF_WIDTH * hl.a if half_width is None else float(half_width)
    if not (hw > 0 and np.isfinite(hw)):
        raise ValueError(f"half_width = {half_width!r}: must be finite and > 0")
    big = np.iinfo(np.int64).max // 4
    limits = _midline_limits(centres, h, big)
    regions = []
    for k, (cx, cy) in enumerate(centres):
        lim = [int(v) for v in limits[k]]
        i_lo = max(lim[0], int(np.ceil((cx - hw) / h)))
        i_hi = min(lim[1], int(np.floor((cx + hw) / h)) + 1)
        j_lo = max(lim[2], int(np.ceil((cy - hw) / h)))
        j_hi = min(lim[3], int(np.floor((cy + hw) / h)) + 1)
        # The contact of radius ~a must fit between the midlines with a margin.
        need = hl.a / h + MIN_GAP_CELLS
        ci, cj = cx / h, cy / h
        if min(ci - lim[0], lim[1] - ci, cj - lim[2], lim[3] - cj) < need:
            raise ValueError(
                f"asperity {k} at ({cx:g}, {cy:g}) is too close to a neighbour: the long-term Hertz contact "
                f"radius {hl.a:.4g} plus {MIN_GAP_CELLS} cells must fit within half the centre distance"
            )
        regions.append(Region(k, (float(cx), float(cy)), i_lo, j_lo, i_hi - i_lo, j_hi - j_lo, tuple(lim)))
    plan = Plan(h=h, regions=tuple(regions), hertz_long=hl, hertz_instantaneous=hi)
    if plan.cells > MAX_CELLS:
        raise ValueError(f"cells = {cells}: the plan needs {plan.cells} candidate cells, at most {MAX_CELLS}")
    return plan
