"""Evaluation of the Boussinesq stress field of piecewise-constant pressure patches.

Frame and signs: :mod:`bem.conventions` (depth ``z >= 0``, tension positive); components
``(xx, yy, zz, xy, yz, zx)``; stress in the unit of the pressure; independent of ``E``.

All patches must share one lattice (cell side ``h``, cell centres ``x0 + i h``); they are merged into one
bounding-box array. Two strategies, both exact for the discretisation (up to rounding):

* **direct** (:func:`stress_at_points`): for every point the corner sums of all cells are regrouped by
  summation by parts, ``sum_cells p S[f] = sum_corners D f`` with ``D`` the second difference of the
  pressure (zero-padded), so each lattice corner is evaluated once per point and only corners with
  ``D != 0`` are visited. Cost ``points x corners`` (numba, parallel over points). Rounding error about
  ``eps sum |D| |f|``, no far-field cancellation.
* **FFT** (:func:`stress_on_plane`, lines at fixed ``y``): the cell-influence table on the lattice offsets
  (corner table, using the parity of each corner function in ``X`` and ``Y`` to evaluate a half/quarter of
  it) convolved with the pressure by zero-padded FFT (``scipy.fft``, all cores). Cost per depth
  ``O(N log N)`` for a plane; for a line ``y = const`` (the reduced-stress profile) only the ``x``
  direction is transformed: corner table ``2 nx x ny`` plus ``6 ny`` FFTs of length ``~2 nx``. On a
  column window symmetric about the box (the bounding box itself, the profile) each kernel row is even or
  odd in ``x``: only ``X > 0`` corners are evaluated and its spectrum (a DCT-I / DST-I) comes from a real
  FFT of half the length; rows symmetric about the line are folded (``Y`` parity), and when the pressure is
  symmetric too the Y-odd components (xy, yz: zero on the line) are skipped (4 components, no logarithm).
  Corner rows are evaluated by a vectorised loop (:func:`bem.stress.cell_stress.corner_row`, branch-free
  ``atan2``).
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from collections.abc import Sequence

import numba as nb
import numpy as np
import scipy.fft as sfft

from bem._runtime import parallel
from bem._runtime.parallel import run_blocks
from bem.grid import PressurePatch
from bem.stress.cell_stress import corner6, corner_table
from bem.stress.line_engine import PARITY_X, PARITY_Y, LineEngine

#: Byte budget of the cache of plane-kernel FFTs (keyed by h, nu, z, shape, margin).
KERNEL_CACHE_BYTES = 256 * 2**20


def merge_patches(patches: Sequence[PressurePatch] | PressurePatch) -> PressurePatch:
    """Merge patches on one lattice into their bounding box (overlaps add). Raises ``ValueError`` if the
    cell sides differ or the cell centres are not on one lattice (tolerance 1e-9 h)."""
    if isinstance(patches, PressurePatch):
        patches = [patches]
    if len(patches) == 0:
        raise ValueError("no pressure patches")
    h = float(patches[0].h)
    ref_x, ref_y = float(patches[0].x0), float(patches[0].y0)
    offs = []
    for k, pt in enumerate(patches):
        if not math.isclose(pt.h, h, rel_tol=1e-12):
            raise ValueError(f"patch {k}: cell side h = {pt.h!r} differs from {h!r} (one lattice required)")
        fx, fy = (pt.x0 - ref_x) / h, (pt.y0 - ref_y) / h
        ix, iy = round(fx), round(fy)
        if abs(fx - ix) > 1e-9 or abs(fy - iy) > 1e-9:
            raise ValueError(f"patch {k}: origin ({pt.x0!r}, {pt.y0!r}) is not on the lattice of patch 0")
        if np.asarray(pt.p).ndim != 2:
            raise ValueError(f"patch {k}: p must be a 2-D array [ix, iy]")
        offs.append((ix, iy))
    ix0 = min(o[0] for o in offs)
    iy0 = min(o[1] for o in offs)
    nx = max(o[0] + pt.p.shape[0] for o, pt in zip(offs, patches, strict=True)) - ix0
    ny = max(o[1] + pt.p.shape[1] for o, pt in zip(offs, patches, strict=True)) - iy0
    p = np.zeros((nx, ny))
    for (ix, iy), pt in zip(offs, patches, strict=True):
        p[ix - ix0: ix - ix0 + pt.p.shape[0], iy - iy0: iy - iy0 + pt.p.shape[1]] += np.asarray(pt.p, float)
    return PressurePatch(x0=ref_x + ix0 * h, y0=ref_y + iy0 * h, h=h, p=p)


# ---------------------------------------------------------------------------------------------------------
# direct summation
# ---------------------------------------------------------------------------------------------------------
@nb.njit(cache=True, nogil=True, error_model="numpy")
def _direct(lo: int, hi: int, px: np.ndarray, py: np.ndarray, pz: np.ndarray, cx: np.ndarray, cy: np.ndarray,
            w: np.ndarray, nu: float, xc: float, yc: float, out: np.ndarray) -> None:
    """Points ``lo .. hi - 1`` of :func:`_direct_on_lattice` into ``out``."""
    tmp = np.empty(6)
    acc = np.empty(6)
    for k in range(lo, hi):
        acc[:] = 0.0
        z = pz[k]
        lnref = math.log(math.sqrt((px[k] - xc) ** 2 + (py[k] - yc) ** 2 + z * z) + z + 1e-300)
        for q in range(cx.shape[0]):
            corner6(px[k] - cx[q], py[k] - cy[q], z, nu, lnref, tmp)
            wq = w[q]
            for c in range(6):
                acc[c] += wq * tmp[c]
        for c in range(6):
            out[k, c] = acc[c]


def _corner_weights(lat: PressurePatch) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Non-zero corner weights ``D`` (second difference of the zero-padded pressure) and their corner
    coordinates (length)."""
    pp = np.pad(lat.p, 1)
    d = pp[1:, 1:] - pp[:-1, 1:] - pp[1:, :-1] + pp[:-1, :-1]
    ix, iy = np.nonzero(d)
    cx = lat.x0 - 0.5 * lat.h + lat.h * ix
    cy = lat.y0 - 0.5 * lat.h + lat.h * iy
    return cx.astype(float), cy.astype(float), d[ix, iy].astype(float)


def _direct_on_lattice(lat: PressurePatch, nu: float, points: np.ndarray) -> np.ndarray:
    cx, cy, w = _corner_weights(lat)
    xc = lat.x0 + 0.5 * lat.h * (lat.p.shape[0] - 1)
    yc = lat.y0 + 0.5 * lat.h * (lat.p.shape[1] - 1)
    pts = np.ascontiguousarray(points, dtype=float)
    out = np.empty((pts.shape[0], 6))
    run_blocks(_direct, pts.shape[0], pts[:, 0].copy(), pts[:, 1].copy(), pts[:, 2].copy(), cx, cy, w,
               float(nu), xc, yc, out)
    return out


def _check_nu(nu: float) -> float:
    if not (np.isfinite(nu) and 0.0 <= nu <= 0.5):
        raise ValueError(f"nu = {nu!r}: must be in [0, 0.5]")
    return float(nu)


def stress_at_points(patches: Sequence[PressurePatch] | PressurePatch, nu: float,
                     points: np.ndarray) -> np.ndarray:
    """Stress ``(M, 6)`` (unit of the pressure; order xx, yy, zz, xy, yz, zx) at ``points`` ``(M, 3)`` =
    ``(x, y, z)`` (length, ``z >= 0``) by direct summation over the lattice corners (numba, parallel).

    Exact for the piecewise-constant pressure up to rounding; cost ``M x (non-zero corners)``. Points on a
    loaded cell corner at ``z = 0`` are singular and not supported.
    """
    nu = _check_nu(nu)
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (M, 3), got {pts.shape}")
    if np.any(pts[:, 2] < 0.0):
        raise ValueError("depth z must be >= 0 (z points into the body)")
    return _direct_on_lattice(merge_patches(patches), nu, pts)


# ---------------------------------------------------------------------------------------------------------
# FFT on a plane
# ---------------------------------------------------------------------------------------------------------
class _ByteLRU:
    """Least-recently-used cache bounded by the total bytes of its numpy values (thread-safe: cases may run
    in threads, elastowear sweep)."""

    def __init__(self, budget: int) -> None:
        self.budget = budget
        self.data: OrderedDict[tuple, np.ndarray] = OrderedDict()
        self.nbytes = 0
        self._lock = threading.Lock()

    def get(self, key: tuple) -> np.ndarray | None:
        with self._lock:
            val = self.data.get(key)
            if val is not None:
                self.data.move_to_end(key)
            return val

    def put(self, key: tuple, val: np.ndarray) -> None:
        if val.nbytes > self.budget:
            return
        with self._lock:
            old = self.data.pop(key, None)
            if old is not None:
                self.nbytes -= old.nbytes
            self.data[key] = val
            self.nbytes += val.nbytes
            while self.nbytes > self.budget:
                _, old = self.data.popitem(last=False)
                self.nbytes -= old.nbytes


_PLANE_CACHE = _ByteLRU(KERNEL_CACHE_BYTES)


def _symmetric_corners(n: int, h: float) -> np.ndarray:
    """Positive corner offsets ``(q + 1/2) h``, ``q = 0..n-1`` (length)."""
    return (np.arange(n) + 0.5) * h


def _mirror(f: np.ndarray, axis: int, parity: np.ndarray) -> np.ndarray:
    """Extend corner values given at ``+offsets`` to ``-offsets`` (placed first) using ``parity``."""
    neg = np.flip(f, axis=axis) * parity.reshape((6,) + (1,) * (f.ndim - 1))
    return np.concatenate([neg, f], axis=axis)


def _plane_kernel_hat(h: float, nu: float, z: float, nx: int, ny: int, margin: int,
                      shape: tuple[int, int]) -> np.ndarray:
    key = (h, nu, z, nx, ny, margin, shape)
    hit = _PLANE_CACHE.get(key)
    if hit is not None:
        return hit
    ex, ey = nx + margin, ny + margin
    f = corner_table(_symmetric_corners(ex, h), _symmetric_corners(ey, h), z, nu)
    f = _mirror(_mirror(f, 1, PARITY_X), 2, PARITY_Y)
    k = f[:, 1:, 1:] - f[:, :-1, 1:] - f[:, 1:, :-1] + f[:, :-1, :-1]
    kh = sfft.rfft2(k, s=shape, axes=(1, 2), workers=parallel.FFT_WORKERS)
    kh.setflags(write=False)
    _PLANE_CACHE.put(key, kh)
    return kh


def stress_on_plane(patches: Sequence[PressurePatch] | PressurePatch, nu: float, z: float,
                    margin: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stress at depth ``z >= 0`` (length) on every cell centre of the lattice bounding box enlarged by
    ``margin`` cells on each side, by zero-padded FFT convolution (exact for the discretisation).

    Returns ``x`` (nx,), ``y`` (ny,) (length) and ``s`` (nx, ny, 6) (unit of the pressure; order xx, yy,
    zz, xy, yz, zx). The kernel FFT is cached by ``(h, nu, z, shape, margin)`` (LRU, ``KERNEL_CACHE_BYTES``).
    """
    nu = _check_nu(nu)
    if not (np.isfinite(z) and z >= 0.0):
        raise ValueError(f"depth z = {z!r}: must be >= 0")
    if margin < 0:
        raise ValueError(f"margin = {margin!r}: must be >= 0")
    lat = merge_patches(patches)
    nx, ny = lat.p.shape
    nox, noy = nx + 2 * margin, ny + 2 * margin
    shape = (sfft.next_fast_len(nox + nx - 1, real=True), sfft.next_fast_len(noy + ny - 1, real=True))
    kh = _plane_kernel_hat(lat.h, nu, float(z), nx, ny, margin, shape)
    ph = sfft.rfft2(lat.p, s=shape, workers=parallel.FFT_WORKERS)
    s = sfft.irfft2(kh * ph[None], s=shape, axes=(1, 2), workers=parallel.FFT_WORKERS)
    s = np.moveaxis(s[:, nx - 1: nx - 1 + nox, ny - 1: ny - 1 + noy], 0, -1)
    x = lat.x0 + lat.h * (np.arange(nox) - margin)
    y = lat.y0 + lat.h * (np.arange(noy) - margin)
    return x, y, np.ascontiguousarray(s)


def _lattice_columns(lat: PressurePatch, x: np.ndarray) -> np.ndarray | None:
    """Integer lattice column of each ``x`` (tolerance 1e-9 h), or ``None`` if some ``x`` is off-lattice."""
    f = (x - lat.x0) / lat.h
    i = np.round(f)
    if np.all(np.abs(f - i) <= 1e-9):
        return i.astype(np.int64)
    return None


def stress_on_xz_plane(patches: Sequence[PressurePatch] | PressurePatch, nu: float, x: np.ndarray,
                       z: np.ndarray, y: float = 0.0) -> np.ndarray:
    """Stress ``(len(x), len(z), 6)`` (unit of the pressure) on the grid ``x`` (length) x depths ``z >= 0``
    (length) in the plane ``y`` (length).

    If every ``x`` is a lattice column the FFT line engine is used when it is cheaper than direct
    summation (estimated in corner evaluations); otherwise direct summation.
    """
    nu = _check_nu(nu)
    x = np.atleast_1d(np.asarray(x, dtype=float))
    z = np.atleast_1d(np.asarray(z, dtype=float))
    if np.any(z < 0.0):
        raise ValueError("depth z must be >= 0")
    lat = merge_patches(patches)
    cols = _lattice_columns(lat, x)
    n_direct = x.size * np.count_nonzero(_corner_weights(lat)[2])
    if cols is not None:
        i0, n = int(cols.min()), int(cols.max() - cols.min() + 1)
        ny = lat.p.shape[1]
        n_fft = (n + lat.p.shape[0]) * (ny + 1) * (0.5 if i0 == 0 and n == lat.p.shape[0] else 1.0)
        # the 6 ny FFTs of length ~2(n + nx) cost about as much as 2 log2(L) corner evaluations per entry
        n_fft *= 1.0 + 0.1 * math.log2(n + lat.p.shape[0])
        if n_fft < n_direct:
            eng = LineEngine(lat, nu, float(y), i0, n)
            return np.moveaxis(eng.stress(z)[:, cols - i0, :], 0, 1).copy()
    X, Z = np.meshgrid(x, z, indexing="ij")
    pts = np.column_stack([X.ravel(), np.full(X.size, float(y)), Z.ravel()])
    return _direct_on_lattice(lat, nu, pts).reshape(x.size, z.size, 6)


def stress_of_cells(centres: np.ndarray, loads: np.ndarray, h: float, nu: float,
                    points: np.ndarray) -> np.ndarray:
    """Stress ``(M, 6)`` (unit of load / length^2; order xx, yy, zz, xy, yz, zx) at ``points`` ``(M, 3)``
    (length, ``z >= 0``) of square cells of side ``h`` (length) centred at ``centres`` ``(K, 2)`` (length),
    cell ``k`` carrying the total force ``loads[k]`` as a uniform pressure; exact (direct summation over
    the 4 corners of each cell), the cells need not share a lattice. Far from a cell this is the
    Boussinesq point load to a relative ``O((h/d)^2)``: the far field of a distant group of contacts,
    placed at its load centroid."""
    nu = _check_nu(nu)
    c = np.atleast_2d(np.asarray(centres, dtype=float))
    q = np.asarray(loads, dtype=float).ravel() / (h * h)
    pts = np.ascontiguousarray(np.atleast_2d(np.asarray(points, dtype=float)))
    if c.shape != (q.size, 2) or pts.ndim != 2 or pts.shape[1] != 3 or np.any(pts[:, 2] < 0.0):
        raise ValueError("centres (K, 2), loads (K,) and points (M, 3) with z >= 0 needed")
    out = np.zeros((pts.shape[0], 6))
    if q.size == 0:
        return out
    half = 0.5 * h
    # second difference of one cell's pressure at its corners: + at (-,-) and (+,+), - at the other two
    sx = np.array([-half, half, -half, half])
    sy = np.array([-half, -half, half, half])
    sw = np.array([1.0, -1.0, -1.0, 1.0])
    cx = (c[:, 0:1] + sx).ravel()
    cy = (c[:, 1:2] + sy).ravel()
    w = (q[:, None] * sw).ravel()
    run_blocks(_direct, pts.shape[0], pts[:, 0].copy(), pts[:, 1].copy(), pts[:, 2].copy(), cx, cy, w,
               float(nu), float(c[0, 0]), float(c[0, 1]), out)
    return out
