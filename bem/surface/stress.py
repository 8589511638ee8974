"""Subsurface stress under a height map's contact pressure (physics.md §5, §8): the Boussinesq field of the
piecewise-constant pixel pressure, per depth by FFT, and the reduced (von Mises) stress along lines ``y``.

Frame and signs: :mod:`bem.conventions` (array axis 0 = ``x``, pixel ``(i, j)`` centred at ``(i d, j d)``,
depth ``z >= 0``, tension positive); components ``(xx, yy, zz, xy, yz, zx)`` as :mod:`bem.stress`; stresses in
the unit of the pressure, independent of ``E`` (constant ``nu``: the elastic field of the current pressure
is exact for the viscoelastic body).

Free map: :func:`bem.stress.stress_on_plane` and :func:`bem.stress.stress_on_xz_plane` (zero-padded FFT with
the exact cell-corner kernels), the sphere solver's stress evaluation.

Periodic map: each Fourier mode ``p^ exp(i q.x)`` of the surface pressure, in the frame ``x'`` along ``q``
(``|q| = Q``), is the plane-strain solution (Johnson, Contact Mechanics §2.9, for ``p = cos(Q x')``)

    ``s_x'x' = -p^ (1 - Q z) e^{-Q z}``, ``s_zz = -p^ (1 + Q z) e^{-Q z}``, ``t_x'z = i p^ Q z e^{-Q z}``,
    ``s_y'y' = nu (s_x'x' + s_zz) = -2 nu p^ e^{-Q z}``,

rotated back to ``(x, y)``. The mean pressure ``p_mean`` carries the state of a laterally periodic half-space,
``s_zz = -p_mean``, ``s_xx = s_yy = -nu/(1 - nu) p_mean`` (no mean in-plane strain). The pixel pressure's
transform carries ``sinc(q_x d/2) sinc(q_y d/2)`` and sampling at pixel centres folds the aliases
``q = k + 2 pi (m, n)/d`` onto ``k`` (as :mod:`bem.surface.operator`): the mode ``k`` itself is summed here,
dropped where ``|k| z > ALIAS_DECAY`` (``exp(-23)`` = 1e-10; this cuts the ``ky`` columns at depth), and the
aliases' sum, smooth in ``k``, comes from :mod:`bem.surface.alias` (rings while they matter, interpolated
from a Chebyshev grid of the quarter zone). Cost per depth ``O(N / 2)`` (numba; ``kx`` and ``-kx`` share one
evaluation) plus, for the reduced stress, the inverse FFTs of the five fields ``(xx - yy, yy - zz, xy, yz,
zx)`` that fix it, the pass along ``x`` only on the ``ky`` columns not cut off by the decay.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np
import scipy.fft as sfft

from bem._runtime import parallel
from bem._runtime.fft import inverse_into
from bem.grid import PressurePatch
from bem.stress import stress_on_plane, stress_on_xz_plane, von_mises
from bem.surface.alias import ALIAS_DECAY, Six, alias_coefficients, alias_rings, mode_stress, sinc_table

#: Lines per depth (the largest maxima over the depths so far) whose reduced stress is kept while the planes
#: are formed; the worst line's depths not among them are evaluated afterwards (:func:`stress_line`).
CANDIDATES = 32
#: Whether the planes of :func:`reduced_stress_lines` are transformed in single precision: the spectra's
#: coefficients are formed in double, the spectra, the transforms and the fields are float32, and the reduced
#: stress is formed in double again: 1.9e-7 of the peak on the 1024^2 benchmark map, against 1.9e-6 between
#: the stresses of its pressures at tolerances 1e-6 and 1e-9 (benchmarks/bench_surface_parts.py --only
#: stress). Lines re-evaluated by :func:`stress_line` stay double.
PLANES_SINGLE = True


def _check(pressure: np.ndarray, pixel: float, nu: float) -> np.ndarray:
    p = np.asarray(pressure, dtype=float)
    if p.ndim != 2 or min(p.shape) < 2 or not np.all(np.isfinite(p)):
        raise ValueError(f"pressure: shape {p.shape} — a finite 2-D map of at least 2 x 2 pixels is required")
    if not (np.isfinite(pixel) and pixel > 0.0):
        raise ValueError(f"pixel = {pixel!r}: must be finite and > 0 (length per pixel)")
    if not (np.isfinite(nu) and 0.0 <= nu <= 0.5):
        raise ValueError(f"nu = {nu!r}: must be in [0, 0.5]")
    return p


def _check_depths(depths: np.ndarray | float) -> np.ndarray:
    z = np.atleast_1d(np.asarray(depths, dtype=float))
    if z.ndim != 1 or not np.all(np.isfinite(z)) or np.any(z < 0.0):
        raise ValueError("depths: must be a 1-D array of finite depths >= 0 (length)")
    return z


@nb.njit(cache=True)
def _coefficients(
    qx: float, ky: float, z: float, nu: float, w: float, decay: float, aliases: np.ndarray, i: int, j: int
) -> Six:
    """The six stress coefficients at depth ``z`` of the unit pressure mode ``(qx >= 0, ky)`` of pixel weight
    ``w`` (its sincs), dropped when ``|q| z > decay``, plus the aliases' sum ``aliases[:, i, j]`` when
    ``aliases`` has rows (:func:`bem.surface.alias.alias_coefficients`). ``(xx, yy, zz, xy)`` real; ``yz``,
    ``zx`` are ``i`` times the returned values."""
    a0 = a1 = a2 = a3 = a4 = a5 = 0.0
    Q = math.sqrt(qx * qx + ky * ky)
    if Q == 0.0:  # the mean: laterally periodic half-space (no mean in-plane strain)
        lateral = -nu / (1.0 - nu) if nu < 1.0 else 0.0
        a0 = a1 = w * lateral
        a2 = -w
    elif Q * z <= decay:
        a0, a1, a2, a3, a4, a5 = mode_stress(qx, ky, z, nu, w)
    if aliases.shape[1] > 0:
        a0 += aliases[0, i, j]
        a1 += aliases[1, i, j]
        a2 += aliases[2, i, j]
        a3 += aliases[3, i, j]
        a4 += aliases[4, i, j]
        a5 += aliases[5, i, j]
    return a0, a1, a2, a3, a4, a5


@nb.njit(cache=True)
def _put(
    out: np.ndarray, r: int, j: int, s: float, a0: float, a1: float, a2: float, a3: float, a4: float,
    a5: float, p: complex, deviatoric: bool,
) -> None:
    """Store the spectra of mode ``(r, j)``: coefficients ``a`` (:func:`_coefficients` at ``|kx|``; ``s = -1``
    for ``kx < 0``) times the pressure mode ``p``."""
    if deviatoric:
        out[0, r, j] = (a0 - a1) * p
        out[1, r, j] = (a1 - a2) * p
        out[2, r, j] = s * a3 * p
        out[3, r, j] = 1j * a4 * p
        out[4, r, j] = s * 1j * a5 * p
    else:
        out[0, r, j] = a0 * p
        out[1, r, j] = a1 * p
        out[2, r, j] = a2 * p
        out[3, r, j] = s * a3 * p
        out[4, r, j] = 1j * a4 * p
        out[5, r, j] = s * 1j * a5 * p


@nb.njit(cache=True, parallel=True)
def _spectra_kernel(
    kx: np.ndarray, ky: np.ndarray, z: float, nu: float, wx: np.ndarray, wy: np.ndarray, decay: float,
    aliases: np.ndarray, ph: np.ndarray, deviatoric: bool, out: np.ndarray,
) -> None:
    """``out[c, i, j]`` (``j < out.shape[2]``): the stress spectra of the pressure spectrum ``ph`` at depth
    ``z``, the six components, or with ``deviatoric`` the five ``(xx - yy, yy - zz, xy, yz, zx)``; ``wx``,
    ``wy`` the pixel's sincs. Rows ``i`` and ``nx - i`` (``kx`` and ``-kx``) share one evaluation at
    ``|kx|`` (``xy``, ``zx`` change sign)."""
    nx = kx.size
    rows = nx // 2 + 1
    for t in nb.prange(rows):
        i = t // 2 if t % 2 == 0 else rows - 1 - t // 2  # rows of long and short work interleaved
        mirror = nx - i if 0 < i < nx - i else -1
        s = 1.0 if kx[i] >= 0.0 else -1.0  # the Nyquist row of an even nx is kx = -pi/d
        qx = abs(kx[i])
        for j in range(out.shape[2]):
            a0, a1, a2, a3, a4, a5 = _coefficients(qx, ky[j], z, nu, wx[i] * wy[j], decay, aliases, i, j)
            _put(out, i, j, s, a0, a1, a2, a3, a4, a5, ph[i, j], deviatoric)
            if mirror >= 0:
                _put(out, mirror, j, -1.0, a0, a1, a2, a3, a4, a5, ph[mirror, j], deviatoric)


@nb.njit(cache=True, parallel=True)
def _line_kernel(
    kx: np.ndarray, ky: np.ndarray, z: float, nu: float, wx: np.ndarray, wy: np.ndarray, decay: float,
    aliases: np.ndarray, ph: np.ndarray, phase: np.ndarray, columns: int, out: np.ndarray,
) -> None:
    """``out[c, i] = sum_j phase[j] S_c(kx_i, ky_j)`` over the first ``columns`` (the others vanish): the
    six stress spectra at depth ``z`` (as :func:`_spectra_kernel`) contracted along ``ky`` with ``phase``
    (one line ``y``), never stored."""
    nx = kx.size
    for i in nb.prange(nx // 2 + 1):
        mirror = nx - i if 0 < i < nx - i else -1
        s = 1.0 if kx[i] >= 0.0 else -1.0
        qx = abs(kx[i])
        b = np.zeros((2, 6), dtype=np.complex128)
        for j in range(columns):
            a0, a1, a2, a3, a4, a5 = _coefficients(qx, ky[j], z, nu, wx[i] * wy[j], decay, aliases, i, j)
            p = ph[i, j] * phase[j]
            b[0, 0] += a0 * p
            b[0, 1] += a1 * p
            b[0, 2] += a2 * p
            b[0, 3] += s * a3 * p
            b[0, 4] += 1j * a4 * p
            b[0, 5] += s * 1j * a5 * p
            if mirror >= 0:
                p = ph[mirror, j] * phase[j]
                b[1, 0] += a0 * p
                b[1, 1] += a1 * p
                b[1, 2] += a2 * p
                b[1, 3] -= a3 * p
                b[1, 4] += 1j * a4 * p
                b[1, 5] -= 1j * a5 * p
        for c in range(6):
            out[c, i] = b[0, c]
            if mirror >= 0:
                out[c, mirror] = b[1, c]


@nb.njit(cache=True, parallel=True)
def _von_mises_deviatoric(f: np.ndarray, out: np.ndarray) -> None:
    """``out (nx, ny)``: the von Mises stress of the fields ``f (5, nx, ny)`` = ``(xx - yy, yy - zz, xy, yz,
    zx)`` (:func:`bem.stress.von_mises`; same unit)."""
    for i in nb.prange(f.shape[1]):
        for j in range(f.shape[2]):
            d1 = float(f[0, i, j])
            d2 = float(f[1, i, j])
            d3 = d1 + d2
            shear = float(f[2, i, j]) ** 2 + float(f[3, i, j]) ** 2 + float(f[4, i, j]) ** 2
            out[i, j] = math.sqrt(0.5 * (d1 * d1 + d2 * d2 + d3 * d3) + 3.0 * shear)


@dataclass(frozen=True)
class _Depth:
    """The spectra's set-up at one depth ``z`` (length): wave numbers (1/length), the pixel's sincs, the
    aliases' sum (:func:`bem.surface.alias.alias_coefficients`; no rows at depths without alias rings) and
    the number of ``ky`` columns that can be non-zero (``|ky| z <= ALIAS_DECAY`` without aliases)."""

    kx: np.ndarray
    ky: np.ndarray
    z: float
    wx: np.ndarray
    wy: np.ndarray
    aliases: np.ndarray
    columns: int

    @classmethod
    def at(cls, shape: tuple[int, int], pixel: float, nu: float, z: float) -> _Depth:
        nx, ny = shape
        kx = 2.0 * np.pi * sfft.fftfreq(nx, d=pixel)
        ky = 2.0 * np.pi * sfft.rfftfreq(ny, d=pixel)
        rings = alias_rings(z, pixel)
        if rings > 0:
            aliases = alias_coefficients(shape, pixel, nu, z, rings)
            columns = ky.size
        else:
            aliases = np.zeros((6, 0, 0))
            columns = max(1, int(np.count_nonzero(ky * z <= ALIAS_DECAY)))
        return cls(kx, ky, float(z), sinc_table(kx, pixel, 0)[:, 0], sinc_table(ky, pixel, 0)[:, 0], aliases,
                   columns)


def _periodic_spectra(
    ph: np.ndarray, shape: tuple[int, int], pixel: float, nu: float, z: float, deviatoric: bool = False,
    buffer: np.ndarray | None = None,
) -> np.ndarray:
    """The six stress spectra ``(6, nx, ny // 2 + 1)`` at depth ``z`` of the pressure spectrum ``ph``
    (``rfft2`` of the pixel pressures), aliases folded; with ``deviatoric`` the five
    ``(xx - yy, yy - zz, xy, yz, zx)`` on the columns that can be non-zero only (:class:`_Depth`).
    ``buffer``: written into its leading block (a view of it is returned) instead of a new array."""
    dz = _Depth.at(shape, pixel, nu, z)
    ncol = dz.columns if deviatoric else dz.ky.size
    size = (5 if deviatoric else 6, shape[0], ncol)
    out = np.empty(size, dtype=complex) if buffer is None else buffer[: size[0], :, :ncol]
    _spectra_kernel(dz.kx, dz.ky, dz.z, float(nu), dz.wx, dz.wy, ALIAS_DECAY, dz.aliases, ph, deviatoric, out)
    return out


class _PlaneWork:
    """The buffers of :func:`_deviatoric_fields`, reused over the depths: the five spectra (complex) and
    fields (real) of a plane, in single precision with ``single``; new arrays of that size per depth cost
    their page faults every time. The spectra's columns from ``dirty`` on are 0 (the inverse transform needs
    the columns a depth cuts off zero)."""

    def __init__(self, shape: tuple[int, int], single: bool) -> None:
        nx, ny = shape
        self.spectra = np.zeros((5, nx, ny // 2 + 1), dtype=np.complex64 if single else np.complex128)
        self.fields = np.empty((5, nx, ny), dtype=np.float32 if single else np.float64)
        self.dirty = 0


def _deviatoric_fields(
    ph: np.ndarray, shape: tuple[int, int], pixel: float, nu: float, z: float, work: _PlaneWork
) -> np.ndarray:
    """The five fields ``(5, nx, ny)`` ``(xx - yy, yy - zz, xy, yz, zx)`` at depth ``z`` below every pixel
    centre (unit of the pressure), in ``work.fields``: the inverse along ``x`` on the non-zero ``ky``
    columns only, then along ``y`` (:func:`bem._runtime.fft.inverse_into`)."""
    spec = _periodic_spectra(ph, shape, pixel, nu, z, deviatoric=True, buffer=work.spectra)
    ncol = spec.shape[2]
    if work.dirty > ncol:  # columns a shallower depth wrote and this one cuts off
        work.spectra[:, :, ncol : work.dirty] = 0.0
    work.dirty = ncol
    inverse_into(work.spectra, work.fields, ncol, parallel.map_fft_workers(shape[0] * shape[1]))
    return work.fields


def stress_plane(pressure: np.ndarray, pixel: float, nu: float, z: float, periodic: bool) -> np.ndarray:
    """Stress ``(nx, ny, 6)`` (unit of the pressure) at depth ``z >= 0`` (length) below every pixel centre of
    the pixel pressure ``pressure`` ((nx, ny), force/length^2) of side ``pixel`` (length); periodic cell or
    free map (module docstring)."""
    p = _check(pressure, pixel, nu)
    z = float(_check_depths(z)[0])
    if not periodic:
        return stress_on_plane(PressurePatch(0.0, 0.0, float(pixel), p), float(nu), z)[2]
    ph = sfft.rfft2(p, workers=parallel.fft_workers(p.size))
    spec = _periodic_spectra(ph, p.shape, pixel, nu, z)
    s = sfft.irfft2(spec, s=p.shape, axes=(1, 2), workers=parallel.fft_workers(p.size))
    return np.ascontiguousarray(np.moveaxis(s, 0, -1))


def _line_components(
    ph: np.ndarray, shape: tuple[int, int], pixel: float, nu: float, z: float, j: int
) -> np.ndarray:
    """Values ``(6, nx)`` at depth ``z`` on the row ``y = j d`` of the six stress fields of the pressure
    spectrum ``ph``: the ``ky`` sum first (one point ``y``), then one inverse transform along ``x``."""
    nx, ny = shape
    dz = _Depth.at(shape, pixel, nu, z)
    wgt = np.full(dz.ky.size, 2.0)
    wgt[0] = 1.0
    if ny % 2 == 0:
        wgt[-1] = 1.0
    # f(x, y_j) = Re IFFT_x[ (1/ny) sum_l w_l S(., l) e^{2 pi i l j / ny} ] (the Hermitian half of ky)
    phase = np.exp(2j * np.pi * np.arange(dz.ky.size) * j / ny) * wgt / ny
    b = np.empty((6, nx), dtype=complex)
    _line_kernel(
        dz.kx, dz.ky, dz.z, float(nu), dz.wx, dz.wy, ALIAS_DECAY, dz.aliases, ph, phase, dz.columns, b
    )
    return np.real(sfft.ifft(b, axis=1))


@dataclass(frozen=True)
class MapStressProfile:
    """Reduced stress under a map. ``depth`` (nz,) (length); ``line_max`` (nz, ny): ``max_x sigma_p`` on
    every line ``y = j d`` at each depth; ``track`` (the line index) with ``line`` (nx, nz) = ``sigma_p``
    along ``x`` on it, ``sigma_max`` (nz,) and ``x_of_max`` (nz,) (length) its maximum over ``x``; the
    track is the worst line (largest ``sigma_p`` anywhere) unless one was given. Stresses in the unit of the
    pressure (divide by ``E_long`` for physics.md's ``sigma~_p``)."""

    depth: np.ndarray
    line_max: np.ndarray
    track: int
    track_y: float
    line: np.ndarray
    sigma_max: np.ndarray
    x_of_max: np.ndarray

    @property
    def worst_line(self) -> int:
        """Index ``j`` of the line ``y = j d`` holding the largest reduced stress at any depth."""
        return int(np.argmax(self.line_max.max(axis=0)))

    @property
    def peak_stress(self) -> float:
        return float(self.sigma_max.max())

    @property
    def peak_depth(self) -> float:
        return float(self.depth[int(np.argmax(self.sigma_max))])


def reduced_stress_lines(
    pressure: np.ndarray,
    pixel: float,
    nu: float,
    depths: np.ndarray,
    periodic: bool,
    track: int | None = None,
) -> MapStressProfile:
    """Von Mises stress ``sigma_p`` (physics.md §5, :func:`bem.stress.von_mises`) below the pixel pressure
    ``pressure`` ((nx, ny), force/length^2; pixel side ``pixel``, length) at ``depths`` (length): the
    maximum over ``x`` on every line ``y`` per depth, and the whole line ``sigma_p(x, z)`` on ``track``
    (a row index ``j``, ``y = j d``; default: the worst line). One stress plane per depth, never the 3-D
    field; the default track's line is kept from the planes at the depths where it is among the
    :data:`CANDIDATES` lines of largest maximum so far, and evaluated by :func:`stress_line` at the others. A
    periodic map's planes are transformed in single precision (:data:`PLANES_SINGLE`)."""
    p = _check(pressure, pixel, nu)
    z = _check_depths(depths)
    nx, ny = p.shape
    if track is not None and not (int(track) == track and 0 <= track < ny):
        raise ValueError(f"track = {track!r}: must be a row index in [0, {ny - 1}]")
    workers = parallel.fft_workers(p.size)
    ph = sfft.rfft2(p, workers=workers) if periodic else None
    line_max = np.empty((z.size, ny))
    row = -1 if track is None else int(track)
    keep = np.empty((nx, z.size))
    nc = min(CANDIDATES, ny)
    cand = np.empty((z.size, nc), dtype=np.intp)
    cand_rows = np.empty((z.size, nc, nx))
    running = np.full(ny, -np.inf)
    work = _PlaneWork(p.shape, PLANES_SINGLE) if periodic else None
    vm = np.empty(p.shape)
    for k, zk in enumerate(z):
        if periodic:
            assert ph is not None and work is not None
            _von_mises_deviatoric(_deviatoric_fields(ph, p.shape, pixel, nu, float(zk), work), vm)
        else:
            vm = von_mises(stress_on_plane(PressurePatch(0.0, 0.0, float(pixel), p), float(nu), float(zk))[2])
        line_max[k] = vm.max(axis=0)
        if track is not None:
            keep[:, k] = vm[:, row]
        else:
            running = np.maximum(running, line_max[k])
            cand[k] = np.argpartition(running, ny - nc)[ny - nc:]
            cand_rows[k] = vm[:, cand[k]].T
    if track is None:
        track = int(np.argmax(line_max.max(axis=0)))
        hit = cand == track
        found = hit.any(axis=1)
        keep[:, found] = cand_rows[hit].T
        if not found.all():
            keep[:, ~found] = stress_line(p, pixel, nu, z[~found], track, periodic, _spectrum=ph)
    assert keep is not None
    imax = np.argmax(keep, axis=0)
    return MapStressProfile(
        depth=z,
        line_max=line_max,
        track=int(track),
        track_y=float(track * pixel),
        line=keep,
        sigma_max=keep[imax, np.arange(z.size)],
        x_of_max=imax * float(pixel),
    )


def stress_line(
    pressure: np.ndarray,
    pixel: float,
    nu: float,
    depths: np.ndarray,
    track: int,
    periodic: bool,
    _spectrum: np.ndarray | None = None,
) -> np.ndarray:
    """Von Mises stress ``(nx, nz)`` (unit of the pressure) along ``x`` on the line ``y = track d`` at
    ``depths`` (length), without forming the planes (:func:`stress_line_components`)."""
    return np.asarray(
        von_mises(stress_line_components(pressure, pixel, nu, depths, track, periodic, _spectrum))
    )


def stress_line_components(
    pressure: np.ndarray,
    pixel: float,
    nu: float,
    depths: np.ndarray,
    track: int,
    periodic: bool,
    _spectrum: np.ndarray | None = None,
) -> np.ndarray:
    """All six stress components ``(nx, nz, 6)`` (xx, yy, zz, xy, yz, zx; unit of the pressure, tension
    positive) along ``x`` on the line ``y = track d`` at ``depths`` (length): the periodic cell's partial
    inverse transform, or the free map's line engine (:func:`bem.stress.stress_on_xz_plane`)."""
    p = _check(pressure, pixel, nu)
    z = _check_depths(depths)
    nx, ny = p.shape
    if not (int(track) == track and 0 <= track < ny):
        raise ValueError(f"track = {track!r}: must be a row index in [0, {ny - 1}]")
    if not periodic:
        return np.asarray(
            stress_on_xz_plane(
                PressurePatch(0.0, 0.0, float(pixel), p),
                float(nu),
                pixel * np.arange(nx),
                z,
                y=float(track * pixel),
            ),
            dtype=float,
        )
    ph = sfft.rfft2(p) if _spectrum is None else _spectrum
    out = np.empty((nx, z.size, 6))
    for k, zk in enumerate(z):
        out[:, k, :] = _line_components(ph, p.shape, pixel, nu, float(zk), int(track)).T
    return out
