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
    regions = []
    for k, (cx, cy) in enumerate(centres):
        lim = [-big, big, -big, big]
        for q, (qx, qy) in enumerate(centres):
            if q == k:
                continue
            # Separate along the axis of larger separation at the midline (regions stay rectangles).
            dx, dy = qx - cx, qy - cy
            if abs(dx) >= abs(dy):
                mid = 0.5 * (cx + qx) / h
                if dx > 0:
                    lim[1] = min(lim[1], int(np.floor(mid + 0.5)))
                else:
                    lim[0] = max(lim[0], int(np.floor(mid + 0.5)))
            else:
                mid = 0.5 * (cy + qy) / h
                if dy > 0:
                    lim[3] = min(lim[3], int(np.floor(mid + 0.5)))
                else:
                    lim[2] = max(lim[2], int(np.floor(mid + 0.5)))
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
