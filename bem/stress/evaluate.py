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
  Corner rows are evaluated by a vectorised loop (:func:`bem.stress.influence.corner_row`, branch-free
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

from bem import parallel
from bem.grid import PressurePatch
from bem.parallel import run_blocks
from bem.stress.influence import EVEN_Y, corner6, corner_row, corner_table

#: Parity of each stress corner function under ``X -> -X`` and ``Y -> -Y`` (order xx, yy, zz, xy, yz, zx).
_PARITY_X = np.array([-1.0, -1.0, -1.0, 1.0, -1.0, 1.0])
_PARITY_Y = np.array([-1.0, -1.0, -1.0, 1.0, 1.0, -1.0])
#: Byte budget of the cache of plane-kernel FFTs (keyed by h, nu, z, shape, margin).
KERNEL_CACHE_BYTES = 256 * 2**20
#: Memory bound of one batch of depths in the line engine (kernels and their FFTs).
LINE_BATCH_BYTES = 64 * 2**20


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
def _direct(lo, hi, px, py, pz, cx, cy, w, nu, xc, yc, out):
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
    f = _mirror(_mirror(f, 1, _PARITY_X), 2, _PARITY_Y)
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


# ---------------------------------------------------------------------------------------------------------
# FFT along x on a line y = const (the XZ plane, the reduced-stress profile)
# ---------------------------------------------------------------------------------------------------------
@nb.njit(cache=True, nogil=True, error_model="numpy")
def _line_kernels(lo, hi, X, Y, zs, nu, symx, six, parx, nchunk, out):
    """Cell kernels into ``out (len(zs), ncomp, rows, L)`` (zero-padded to the FFT length ``L``) at the
    depths ``zs``: all six components with ``six``, else the ``EVEN_Y`` ones (``parx`` their X parities).

    Corner offsets: ``X`` (all, or ``X > 0`` only with ``symx``: ``F(-X) = parx F(X)``), ``Y`` the row
    edges (``rows + 1``). Entry ``t`` of a kernel row is the cell offset whose corners are ``X[t + 1]``
    (upper) and ``X[t]`` (lower) of the full corner list, differenced over the row's two edges.
    Work items ``lo .. hi - 1`` of depths x ``nchunk`` blocks of rows (:func:`bem.parallel.run_blocks`);
    each corner row is evaluated once per block (plus the block's first edge) and differenced while in
    cache."""
    nyc = Y.shape[0]
    nr = nyc - 1
    nxh = X.shape[0]
    nq = 2 * nxh if symx else nxh
    nc = out.shape[1]
    L = out.shape[3]
    big = 0.0
    for v in X:
        big = max(big, abs(v))
    for v in Y:
        big = max(big, abs(v))
    step = (nr + nchunk - 1) // nchunk
    F = np.empty((2, 6, nxh))  # corner rows r and r + 1 (alternating slots)
    g = np.empty(nq)
    for m in range(lo, hi):
        b = m // nchunk
        r0 = (m % nchunk) * step
        r1 = min(nr, r0 + step)
        if r0 >= r1:
            continue
        z = zs[b]
        lnref = math.log(math.sqrt(2.0 * big * big + z * z) + z + 1e-300)
        corner_row(X, Y[r0], z, nu, lnref, six, F[0])
        for r in range(r0, r1):
            cu = (r - r0 + 1) % 2
            pv = 1 - cu
            corner_row(X, Y[r + 1], z, nu, lnref, six, F[cu])
            for c in range(nc):
                o = out[b, c, r]
                if symx:
                    pc = parx[c]
                    for q in range(nxh):
                        d = F[pv, c, q] - F[cu, c, q]
                        g[nxh + q] = d
                        g[nxh - 1 - q] = pc * d
                else:
                    for q in range(nq):
                        g[q] = F[pv, c, q] - F[cu, c, q]
                for t in range(nq - 1):
                    o[t] = g[t + 1] - g[t]
                for t in range(nq - 1, L):
                    o[t] = 0.0


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _line_kernels_sym(lo, hi, X, Y, zs, nu, six, parx, nchunk, cosT, sinT, out, c1):
    """Symmetric-columns variant of :func:`_line_kernels` for the half-length transforms (see
    :class:`LineEngine`): each kernel row ``k(o)``, ``|o| < len(X)``, even or odd in ``o`` (corner parity
    ``parx = -1`` or ``+1``), is placed circularly with period ``2N`` (``N = out.shape[3]``) and
    written as the length-``N`` sequence whose real FFT gives its DCT-I (even) or DST-I (odd) of
    length ``N + 1`` (Numerical Recipes ``cosft1`` / ``sinft``); for even rows ``c1`` receives the first
    odd DCT coefficient, the start of the recurrence of the odd ones. ``cosT``, ``sinT``: ``cos, sin(pi
    t / N)``, ``t < N``. Work items ``lo .. hi - 1`` as :func:`_line_kernels`."""
    nyc = Y.shape[0]
    nr = nyc - 1
    nxh = X.shape[0]
    nc = out.shape[1]
    N = out.shape[3]
    big = 0.0
    for v in X:
        big = max(big, abs(v))
    for v in Y:
        big = max(big, abs(v))
    step = (nr + nchunk - 1) // nchunk
    F = np.empty((2, 6, nxh))
    x = np.zeros(N + 1)  # the kernel row k(0..N): entries from nxh on are never written, stay zero
    for m in range(lo, hi):
        b = m // nchunk
        r0 = (m % nchunk) * step
        r1 = min(nr, r0 + step)
        if r0 >= r1:
            continue
        z = zs[b]
        lnref = math.log(math.sqrt(2.0 * big * big + z * z) + z + 1e-300)
        corner_row(X, Y[r0], z, nu, lnref, six, F[0])
        for r in range(r0, r1):
            cu = (r - r0 + 1) % 2
            pv = 1 - cu
            corner_row(X, Y[r + 1], z, nu, lnref, six, F[cu])
            for c in range(nc):
                pc = parx[c]
                dprev = F[pv, c, 0] - F[cu, c, 0]
                x[0] = (1.0 - pc) * dprev
                for q in range(1, nxh):
                    d = F[pv, c, q] - F[cu, c, q]
                    x[q] = d - dprev
                    dprev = d
                o = out[b, c, r]
                if pc < 0.0:  # even kernel: cosft1 pre-processing
                    acc = 0.5 * (x[0] - x[N])
                    o[0] = 0.5 * (x[0] + x[N])
                    for t in range(1, N):
                        a = x[t]
                        e = x[N - t]
                        o[t] = 0.5 * (a + e) - sinT[t] * (a - e)
                        acc += a * cosT[t]
                    c1[b, c, r] = acc
                else:  # odd kernel: sinft pre-processing
                    o[0] = 0.0
                    for t in range(1, N):
                        a = x[t]
                        e = x[N - t]
                        o[t] = sinT[t] * (a + e) + 0.5 * (a - e)


def _row_sum_sym(yh, c1, pre, pim, odd, parx, nblk):
    """``out[b, c, f] = sum_j K_j[f] P[j, f]``, ``f = 0..N``, with the kernel spectra ``K = 2 C`` (even
    rows) or ``-2i S`` (odd rows) recovered from the half-length FFTs ``yh`` (``cosft1`` / ``sinft``
    post-processing: even-index coefficients directly, odd-index ones by recurrence). ``pre``, ``pim``
    ``(2, rows, N + 1)``: real and imaginary parts of the even [0] and odd [1] pressure-row spectra.
    Parallel over ``nblk`` blocks of rows (each pressure row is read once per call), summed here."""
    nz, nc = yh.shape[0], yh.shape[1]
    acc = np.zeros((nblk, 2, nz, nc, yh.shape[3] * 2 - 1))
    run_blocks(_row_sum_sym_blocks, nblk, yh, c1, pre, pim, odd, parx, acc)
    return acc[:, 0].sum(axis=0) + 1j * acc[:, 1].sum(axis=0)


@nb.njit(cache=True, nogil=True)
def _row_sum_sym_blocks(lo, hi, yh, c1, pre, pim, odd, parx, acc):
    """Blocks ``q = lo .. hi - 1`` of the rows of :func:`_row_sum_sym` (block ``q``: rows ``q step ..
    (q + 1) step - 1``, ``step = ceil(rows / nblk)``), block ``q`` added into ``acc[q]``."""
    nz = yh.shape[0]
    nc = yh.shape[1]
    nr = yh.shape[2]
    h = yh.shape[3] - 1  # N / 2
    nf = 2 * h + 1
    step = (nr + acc.shape[0] - 1) // acc.shape[0]
    v = np.empty(nf)  # a kernel row's spectrum: 2 C (real), or 2 S with K = -i (2 S)
    for j in range(lo * step, min(nr, hi * step)):
        ore = acc[j // step, 0]
        oim = acc[j // step, 1]
        for b in range(nz):
            for c in range(nc):
                y = yh[b, c, j]
                even = parx[c] < 0.0
                if even:
                    for k in range(h + 1):
                        v[2 * k] = 2.0 * y[k].real
                    cc = c1[b, c, j]
                    for k in range(h):
                        if k > 0:
                            cc -= y[k].imag
                        v[2 * k + 1] = 2.0 * cc
                else:
                    v[0] = 0.0
                    for k in range(1, h):  # S_2k = -Im y_k (S_0 = S_N = 0)
                        v[2 * k] = -2.0 * y[k].imag
                    v[2 * h] = 0.0
                    ss = 0.5 * y[0].real
                    for k in range(h):
                        if k > 0:
                            ss += y[k].real
                        v[2 * k + 1] = 2.0 * ss
                po = 1 if odd[c] else 0
                pr = pre[po, j]
                pi = pim[po, j]
                orr = ore[b, c]
                oii = oim[b, c]
                if even:
                    for f in range(nf):
                        orr[f] += v[f] * pr[f]
                        oii[f] += v[f] * pi[f]
                else:
                    for f in range(nf):
                        orr[f] += v[f] * pi[f]
                        oii[f] -= v[f] * pr[f]


def _row_sum(kh, pe, po, odd):
    """``out[b, c, k] = sum_j kh[b, c, j, k] P[j, k]``, ``P = po`` for the components flagged ``odd``."""
    out = np.zeros((kh.shape[0], kh.shape[1], kh.shape[3]), dtype=np.complex128)
    run_blocks(_row_sum_items, kh.shape[0] * kh.shape[1], kh, pe, po, odd, out)
    return out


@nb.njit(cache=True, nogil=True)
def _row_sum_items(lo, hi, kh, pe, po, odd, out):
    """Items ``m = b nc + c``, ``lo <= m < hi``, of :func:`_row_sum` into ``out``."""
    nr = kh.shape[2]
    nk = kh.shape[3]
    nc = kh.shape[1]
    for m in range(lo, hi):
        b = m // nc
        c = m % nc
        p = po if odd[c] else pe
        for j in range(nr):
            for k in range(nk):
                out[b, c, k] += kh[b, c, j, k] * p[j, k]


class LineEngine:
    """FFT evaluation on the lattice columns ``x = x0 + (i0 + i) h``, ``i = 0..n-1``, of one line
    ``y = y_line`` at any depth: the pressure rows are transformed once, each depth costs one corner table
    (``(n + nx) x rows``) and ``6 rows`` 1-D FFTs of length ``~n + nx``. When the columns are the bounding
    box, only ``X > 0`` corners are evaluated (parity in ``X``); when the loaded rows are symmetric about
    ``y_line``, only half of the rows are (the cell kernels are even or odd in ``Y``: the pressure rows
    enter as ``p(j) + p(j')`` or ``p(j) - p(j')``, ``j'`` the mirror row). If moreover the pressure is
    symmetric about the line (``max |p(j) - p(j')| <= sym_rtol max |p|``; default exact equality), the
    Y-odd components (xy, yz), which depend on ``p(j) - p(j')`` only, are not computed and returned as 0:
    the even ones stay exact, the odd ones are then at most ``~ sym_rtol max |p|`` (their von Mises
    contribution is quadratic in that)."""

    #: components whose cell kernel is odd in Y (xy, yz): minus the corner parity
    _ODD_Y = _PARITY_Y > 0.0

    def __init__(self, lat: PressurePatch, nu: float, y_line: float, i0: int, n: int,
                 sym_rtol: float = 0.0) -> None:
        self.lat, self.nu, self.i0, self.n = lat, float(nu), int(i0), int(n)
        self.y_line = float(y_line)
        self._rows = None
        nx = lat.p.shape[0]
        rows = np.nonzero(np.any(lat.p != 0.0, axis=0))[0]
        j0, j1 = (int(rows[0]), int(rows[-1]) + 1) if rows.size else (0, 0)
        self.empty = j1 == j0
        nr = j1 - j0
        # corner y offsets y_line - (lower edge of row j), j = j0..j1 (upper edge of the last row)
        ycorn = y_line - (lat.y0 - 0.5 * lat.h + lat.h * np.arange(j0, j1 + 1))
        self.qmin, self.qmax = self.i0 - nx, self.i0 + self.n - 1  # corner X = (q + 1/2) h
        self.symx = self.qmin == -self.qmax - 1
        if self.symx:  # circular kernel of period L = 2 N, N >= qmax + 1, N even with N / 2 a fast length
            self.N = 2 * sfft.next_fast_len(-(-(self.qmax + 1) // 2), real=True)
            self.L = 2 * self.N
        else:
            self.L = sfft.next_fast_len(self.n + nx - 1, real=True)
        ph = sfft.rfft(lat.p[:, j0:j1], n=self.L, axis=0, workers=parallel.FFT_WORKERS).T
        self.ysym = nr > 0 and bool(np.all(np.abs(ycorn + ycorn[::-1]) <= 1e-9 * lat.h))
        if self.ysym:
            r0 = nr // 2  # rows r0..nr-1 and their mirrors nr-1-r; the middle row (odd nr) is its own mirror
            self.ycorn = ycorn[r0:].copy()
            mirror = ph[::-1][r0:]
            own = (np.arange(r0, nr) == nr - 1 - np.arange(r0, nr))[:, None]
            self.pe = np.ascontiguousarray(np.where(own, ph[r0:], ph[r0:] + mirror))
            self.po = np.ascontiguousarray(np.where(own, 0.0, ph[r0:] - mirror))
        else:
            self.ycorn = ycorn
            self.pe = self.po = np.ascontiguousarray(ph)
        # rows symmetric about y_line and a pressure symmetric in them: the Y-odd components (xy, yz)
        # vanish identically on the line and are not computed
        prow = lat.p[:, j0:j1]
        asym = np.abs(prow - prow[:, ::-1]).max() if nr else 0.0
        self.even_only = self.ysym and bool(asym <= sym_rtol * np.abs(prow).max())
        self.comps = EVEN_Y if self.even_only else np.arange(6)
        self.x = lat.x0 + lat.h * (self.i0 + np.arange(self.n))
        self._j0, self._j1 = j0, j1

    def stress(self, z: np.ndarray) -> np.ndarray:
        """Stress ``(len(z), n, 6)`` (unit of the pressure) on the line at the depths ``z >= 0`` (length),
        in batches of depths that keep the kernel arrays below ``LINE_BATCH_BYTES``."""
        z = np.atleast_1d(np.asarray(z, dtype=float))
        out = np.zeros((z.size, self.n, 6))
        if self.empty:
            return out
        h = self.lat.h
        q0 = 0 if self.symx else self.qmin
        xs = (np.arange(q0, self.qmax + 1) + 0.5) * h
        comps = self.comps
        nc = comps.size
        nr = self.ycorn.size - 1
        per_depth = nc * nr * self.L * 8 * 2  # real kernel + its complex FFT
        batch = int(min(z.size, max(1, LINE_BATCH_BYTES // per_depth)))
        nx = self.lat.p.shape[0]
        parx = _PARITY_X[comps].copy()
        odd = self._ODD_Y[comps].copy()
        threads = parallel.THREADS
        if self.symx:
            self._stress_sym(z, xs, batch, parx, odd, threads, out)
            return out
        kbuf = np.empty((batch, nc, nr, self.L))
        for b0 in range(0, z.size, batch):
            zb = z[b0: b0 + batch]
            k = kbuf[: zb.size]
            nchunk = max(1, min(nr, -(-4 * threads // zb.size)))
            run_blocks(_line_kernels, zb.size * nchunk, xs, self.ycorn, zb, self.nu, self.symx,
                       not self.even_only, parx, nchunk, k)
            kh = sfft.rfft(k, axis=3, workers=parallel.FFT_WORKERS)
            sh = _row_sum(kh, self.pe, self.po, odd)
            del kh
            s = sfft.irfft(sh, n=self.L, axis=2, workers=parallel.FFT_WORKERS)
            out[b0: b0 + zb.size, :, comps] = np.moveaxis(s[:, :, nx - 1: nx - 1 + self.n], 1, 2)
        return out

    def _stress_sym(self, z, xs, batch, parx, odd, threads, out):
        """Symmetric columns: every kernel row is even or odd about offset 0; placed circularly (period
        ``L = 2N``) its spectrum is real or imaginary, a DCT-I / DST-I of length ``N + 1``, computed from
        one real FFT of length ``N`` (``cosft1`` / ``sinft``): half the transform work and memory."""
        N, L = self.N, self.L
        comps = self.comps
        nc = comps.size
        nr = self.ycorn.size - 1
        batch = int(min(z.size, 2 * batch))
        t = np.arange(N) * (np.pi / N)
        cosT, sinT = np.cos(t), np.sin(t)
        if not hasattr(self, "_pre"):
            pp = np.stack([self.pe, self.po])
            self._pre, self._pim = np.ascontiguousarray(pp.real), np.ascontiguousarray(pp.imag)
        kbuf = np.empty((batch, nc, nr, N))
        c1buf = np.empty((batch, nc, nr))
        cols = (self.i0 + np.arange(self.n)) % L
        for b0 in range(0, z.size, batch):
            zb = z[b0: b0 + batch]
            k = kbuf[: zb.size]
            nchunk = max(1, min(nr, -(-4 * threads // zb.size)))
            run_blocks(_line_kernels_sym, zb.size * nchunk, xs, self.ycorn, zb, self.nu, not self.even_only,
                       parx, nchunk, cosT, sinT, k, c1buf)
            yh = sfft.rfft(k, axis=3, workers=parallel.FFT_WORKERS)
            sh = _row_sum_sym(yh, c1buf, self._pre, self._pim, odd, parx, min(nr, threads))
            del yh
            s = sfft.irfft(sh, n=L, axis=2, workers=parallel.FFT_WORKERS)
            out[b0: b0 + zb.size, :, comps] = np.moveaxis(s[:, :, cols], 1, 2)


    def _folded_rows(self):
        """Corner rows for :meth:`at`: corner x (nx + 1), per corner row its y offset from the line, the
        weights ``D`` (second difference of the pressure) and the span of non-zero weights. With
        ``even_only`` the mirror rows are folded onto one (weight doubled)."""
        if self._rows is None:
            lat = self.lat
            j0, j1 = self._j0, self._j1
            nr = j1 - j0
            pp = np.pad(lat.p[:, j0:j1], 1)
            d = pp[1:, 1:] - pp[:-1, 1:] - pp[1:, :-1] + pp[:-1, :-1]  # (nx + 1, nr + 1)
            yoff = self.y_line - (lat.y0 - 0.5 * lat.h + lat.h * np.arange(j0, j1 + 1))
            if self.even_only:
                # the corner functions of the Y-even kernels are odd in Y: F(X, -Y) = -F(X, Y), so a row
                # and its mirror combine with the difference of their weights
                e = np.arange((nr + 1) // 2, nr + 1)
                d = np.where(e > nr - e, d[:, e] - d[:, nr - e], d[:, e])
                yoff = yoff[e]
            nzc = d != 0.0
            keep = np.any(nzc, axis=0)
            d, yoff, nzc = d[:, keep], yoff[keep], nzc[:, keep]
            lo = np.argmax(nzc, axis=0)
            hi = d.shape[0] - np.argmax(nzc[::-1], axis=0)
            xc = lat.x0 - 0.5 * lat.h + lat.h * np.arange(d.shape[0])
            self._rows = (xc, yoff.copy(), np.ascontiguousarray(d.T), lo.astype(np.int64),
                          hi.astype(np.int64))
        return self._rows

    def at(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Stress ``(m, 6)`` at the points ``(x[k], y_line, z[k])`` (any ``x``, length) by direct summation
        over the lattice corners (exact; with ``even_only`` over half of the corner rows, and the Y-odd
        components, zero there, are not computed)."""
        x = np.ascontiguousarray(x, dtype=float)
        z = np.ascontiguousarray(z, dtype=float)
        out = np.zeros((x.size, 6))
        if self.empty or x.size == 0:
            return out
        xc, yoff, w, lo, hi = self._folded_rows()
        lat = self.lat
        xm = lat.x0 + 0.5 * lat.h * (lat.p.shape[0] - 1)
        r = np.empty((x.size, self.comps.size))
        run_blocks(_direct_rows, x.size, x, z, xc, yoff, w, lo, hi, self.nu, not self.even_only, xm, r)
        out[:, self.comps] = r
        return out


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _direct_rows(k0, k1, px, pz, xc, yoff, w, lo, hi, nu, six, xm, out):
    """``sum_rows sum_i w[row, i] F(px - xc[i], yoff[row], pz)`` for the points ``k0 .. k1 - 1`` into
    ``out``, components as :func:`corner_row` (6 with ``six``, else 4)."""
    nc = 6 if six else 4
    ncx = xc.shape[0]
    ymax = 0.0
    for v in yoff:
        ymax = max(ymax, abs(v))
    X = np.empty(ncx)
    buf = np.empty((6, ncx))
    acc = np.empty(6)
    for k in range(k0, k1):
        z = pz[k]
        lnref = math.log(math.sqrt((px[k] - xm) ** 2 + ymax * ymax + z * z) + z + 1e-300)
        acc[:] = 0.0
        for r in range(yoff.shape[0]):
            a, b = lo[r], hi[r]
            for i in range(a, b):
                X[i - a] = px[k] - xc[i]
            corner_row(X[: b - a], yoff[r], z, nu, lnref, six, buf)
            for c in range(nc):
                s = 0.0
                for i in range(a, b):
                    s += w[r, i] * buf[c, i - a]
                acc[c] += s
        for c in range(nc):
            out[k, c] = acc[c]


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
