"""The line engine: stresses on many points of lines parallel to x (the profile's and the XZ plane's
sampling), by FFT along x of closed-form cell kernels, with the mirror symmetry in y used where the
pressure has it. Conventions: :mod:`bem.conventions`; used by :mod:`bem.stress.evaluate`."""

from __future__ import annotations

import math

import numba as nb
import numpy as np
import scipy.fft as sfft

from bem._runtime import parallel
from bem._runtime.parallel import run_blocks
from bem.grid import PressurePatch
from bem.stress.cell_stress import EVEN_Y, corner_row

#: Parity of each stress corner function under ``X -> -X`` and ``Y -> -Y`` (order xx, yy, zz, xy, yz, zx).
PARITY_X = np.array([-1.0, -1.0, -1.0, 1.0, -1.0, 1.0])
PARITY_Y = np.array([-1.0, -1.0, -1.0, 1.0, 1.0, -1.0])
#: Memory bound of one batch of depths in the line engine (kernels and their FFTs).
LINE_BATCH_BYTES = 64 * 2**20


# ---------------------------------------------------------------------------------------------------------
# FFT along x on a line y = const (the XZ plane, the reduced-stress profile)
# ---------------------------------------------------------------------------------------------------------
@nb.njit(cache=True, nogil=True, error_model="numpy")
def _line_kernels(lo: int, hi: int, X: np.ndarray, Y: np.ndarray, zs: np.ndarray, nu: float, symx: bool,
                  six: bool, parx: np.ndarray, nchunk: int, out: np.ndarray) -> None:
    """Cell kernels into ``out (len(zs), ncomp, rows, L)`` (zero-padded to the FFT length ``L``) at the
    depths ``zs``: all six components with ``six``, else the ``EVEN_Y`` ones (``parx`` their X parities).

    Corner offsets: ``X`` (all, or ``X > 0`` only with ``symx``: ``F(-X) = parx F(X)``), ``Y`` the row
    edges (``rows + 1``). Entry ``t`` of a kernel row is the cell offset whose corners are ``X[t + 1]``
    (upper) and ``X[t]`` (lower) of the full corner list, differenced over the row's two edges.
    Work items ``lo .. hi - 1`` of depths x ``nchunk`` blocks of rows
    (:func:`bem._runtime.parallel.run_blocks`);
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
def _line_kernels_sym(lo: int, hi: int, X: np.ndarray, Y: np.ndarray, zs: np.ndarray, nu: float, six: bool,
                      parx: np.ndarray, nchunk: int, cosT: np.ndarray, sinT: np.ndarray, out: np.ndarray,
                      c1: np.ndarray) -> None:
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


def _row_sum_sym(yh: np.ndarray, c1: np.ndarray, pre: np.ndarray, pim: np.ndarray, odd: np.ndarray,
                 parx: np.ndarray, nblk: int) -> np.ndarray:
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
def _row_sum_sym_blocks(lo: int, hi: int, yh: np.ndarray, c1: np.ndarray, pre: np.ndarray, pim: np.ndarray,
                        odd: np.ndarray, parx: np.ndarray, acc: np.ndarray) -> None:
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


def _row_sum(kh: np.ndarray, pe: np.ndarray, po: np.ndarray, odd: np.ndarray) -> np.ndarray:
    """``out[b, c, k] = sum_j kh[b, c, j, k] P[j, k]``, ``P = po`` for the components flagged ``odd``."""
    out = np.zeros((kh.shape[0], kh.shape[1], kh.shape[3]), dtype=np.complex128)
    run_blocks(_row_sum_items, kh.shape[0] * kh.shape[1], kh, pe, po, odd, out)
    return out


@nb.njit(cache=True, nogil=True)
def _row_sum_items(lo: int, hi: int, kh: np.ndarray, pe: np.ndarray, po: np.ndarray, odd: np.ndarray,
                   out: np.ndarray) -> None:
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
    _ODD_Y = PARITY_Y > 0.0

    def __init__(self, lat: PressurePatch, nu: float, y_line: float, i0: int, n: int,
                 sym_rtol: float = 0.0) -> None:
        self.lat, self.nu, self.i0, self.n = lat, float(nu), int(i0), int(n)
        self.y_line = float(y_line)
        self._rows: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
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
        parx = PARITY_X[comps].copy()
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

    def _stress_sym(self, z: np.ndarray, xs: np.ndarray, batch: int, parx: np.ndarray, odd: np.ndarray,
                    threads: int, out: np.ndarray) -> None:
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


    def _folded_rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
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
def _direct_rows(k0: int, k1: int, px: np.ndarray, pz: np.ndarray, xc: np.ndarray, yoff: np.ndarray,
                 w: np.ndarray, lo: np.ndarray, hi: np.ndarray, nu: float, six: bool, xm: float,
                 out: np.ndarray) -> None:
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
