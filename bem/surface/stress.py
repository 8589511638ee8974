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
``q = k + 2 pi (m, n)/d`` onto ``k`` (as :mod:`bem.surface.operator`); alias ``|G|`` is damped by
``exp(-|k + G| z)``, so rings are added until the first omitted one is below ``exp(-ALIAS_DECAY)`` = 1e-10
for every ``k`` (``|k + G| >= 2 pi (R + 1/2)/d`` on ring ``R + 1``), and per ``k`` only aliases with
``|k + G| z <= ALIAS_DECAY`` are summed; at most ``MAX_RINGS`` rings (shallower than
``ALIAS_DECAY/(2 pi (MAX_RINGS + 1/2))`` pixels, 0.22 d, truncated there, with half weights on the last
ring; at ``z = 0`` that leaves 1.6e-5 of max p in ``s_zz = -p``, measured). Cost per depth
``O(rings^2 N)`` (numba) plus six inverse FFTs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np
import scipy.fft as sfft

from bem._runtime import parallel
from bem.grid import PressurePatch
from bem.stress import stress_on_plane, stress_on_xz_plane, von_mises

#: Aliases are summed until the first omitted ring is damped by exp(-ALIAS_DECAY) ...
ALIAS_DECAY = 23.0
#: ... or at most this many rings.
MAX_RINGS = 16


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


def alias_rings(z: float, pixel: float) -> int:
    """Alias rings summed at depth ``z`` (module docstring)."""
    if z <= 0.0:
        return MAX_RINGS
    # ring R + 1 comes closest to the origin at |q| = 2 pi (R + 1/2)/d (k up to the Nyquist pi/d)
    return int(min(MAX_RINGS, max(0, np.ceil(ALIAS_DECAY * pixel / (2.0 * np.pi * z) - 0.5))))


@nb.njit(cache=True, parallel=True)
def _alias_kernels(
    kx: np.ndarray,
    ky: np.ndarray,
    z: float,
    nu: float,
    pixel: float,
    rings: int,
    decay: float,
    out: np.ndarray,
) -> None:
    """``out[c, i, j]``: the stress component ``c`` at depth ``z`` per unit pressure mode ``(kx_i, ky_j)``,
    summed over the aliases ``|m|, |n| <= rings`` with ``|q| z <= decay`` (half weights on the last ring)."""
    g = 2.0 * math.pi / pixel
    lateral = -nu / (1.0 - nu) if nu < 1.0 else 0.0
    for i in nb.prange(kx.size):
        for j in range(ky.size):
            a0 = a1 = a2 = a3 = 0.0 + 0.0j
            a4 = a5 = 0.0 + 0.0j
            for m in range(-rings, rings + 1):
                qx = kx[i] + g * m
                tx = 0.5 * qx * pixel
                sx = 1.0 if tx == 0.0 else math.sin(tx) / tx
                if sx == 0.0:
                    continue
                wm = 0.5 if rings > 0 and abs(m) == rings else 1.0
                for n in range(-rings, rings + 1):
                    qy = ky[j] + g * n
                    Q = math.sqrt(qx * qx + qy * qy)
                    if Q * z > decay:
                        continue
                    ty = 0.5 * qy * pixel
                    sy = 1.0 if ty == 0.0 else math.sin(ty) / ty
                    w = wm * (0.5 if rings > 0 and abs(n) == rings else 1.0) * sx * sy
                    if w == 0.0:
                        continue
                    if Q == 0.0:  # the mean: laterally periodic half-space (no mean in-plane strain)
                        a0 += w * lateral
                        a1 += w * lateral
                        a2 += -w
                        continue
                    cx = qx / Q
                    cy = qy / Q
                    e = math.exp(-Q * z)
                    sxp = -w * (1.0 - Q * z) * e
                    syp = -2.0 * nu * w * e
                    tau = 1j * w * Q * z * e
                    a0 += sxp * cx * cx + syp * cy * cy
                    a1 += sxp * cy * cy + syp * cx * cx
                    a2 += -w * (1.0 + Q * z) * e
                    a3 += (sxp - syp) * cx * cy
                    a4 += tau * cy
                    a5 += tau * cx
            out[0, i, j] = a0
            out[1, i, j] = a1
            out[2, i, j] = a2
            out[3, i, j] = a3
            out[4, i, j] = a4
            out[5, i, j] = a5


def _periodic_spectra(
    ph: np.ndarray, shape: tuple[int, int], pixel: float, nu: float, z: float
) -> np.ndarray:
    """The six stress spectra ``(6, nx, ny // 2 + 1)`` at depth ``z`` of the pressure spectrum ``ph``
    (``rfft2`` of the pixel pressures), aliases folded."""
    nx, ny = shape
    kx = 2.0 * np.pi * sfft.fftfreq(nx, d=pixel)
    ky = 2.0 * np.pi * sfft.rfftfreq(ny, d=pixel)
    out = np.empty((6,) + ph.shape, dtype=complex)
    _alias_kernels(kx, ky, float(z), float(nu), float(pixel), alias_rings(z, pixel), ALIAS_DECAY, out)
    out *= ph[None]
    return out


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


def _line_from_spectra(spec: np.ndarray, shape: tuple[int, int], j: int) -> np.ndarray:
    """Values ``(6, nx)`` on the row ``y = j d`` of the fields whose ``rfft2`` spectra are ``spec``."""
    nx, ny = shape
    ky = np.arange(spec.shape[2])
    wgt = np.full(ky.size, 2.0)
    wgt[0] = 1.0
    if ny % 2 == 0:
        wgt[-1] = 1.0
    # irfft along y at one point is Re-weighted only after the x transform; sum the halves explicitly:
    # f(x, y_j) = (1/ny) sum_l w_l Re[ IFFT_x(spec[:, :, l]) e^{2 pi i l j / ny} ]
    phase = np.exp(2j * np.pi * ky * j / ny) * wgt / ny
    cols = sfft.ifft(spec, axis=1)  # (6, nx, nl)
    return np.real(np.einsum("cxl,l->cx", cols, phase))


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
    field."""
    p = _check(pressure, pixel, nu)
    z = _check_depths(depths)
    nx, ny = p.shape
    if track is not None and not (int(track) == track and 0 <= track < ny):
        raise ValueError(f"track = {track!r}: must be a row index in [0, {ny - 1}]")
    workers = parallel.fft_workers(p.size)
    ph = sfft.rfft2(p, workers=workers) if periodic else None
    line_max = np.empty((z.size, ny))
    keep = np.empty((nx, z.size)) if track is not None else None
    row = -1 if track is None else int(track)
    for k, zk in enumerate(z):
        if periodic:
            assert ph is not None
            spec = _periodic_spectra(ph, p.shape, pixel, nu, float(zk))
            s = np.moveaxis(sfft.irfft2(spec, s=p.shape, axes=(1, 2), workers=workers), 0, -1)
        else:
            s = stress_on_plane(PressurePatch(0.0, 0.0, float(pixel), p), float(nu), float(zk))[2]
        vm = von_mises(s)
        line_max[k] = vm.max(axis=0)
        if keep is not None:
            keep[:, k] = vm[:, row]
    if track is None:
        track = int(np.argmax(line_max.max(axis=0)))
        keep = stress_line(p, pixel, nu, z, track, periodic, _spectrum=ph)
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
        out[:, k, :] = _line_from_spectra(
            _periodic_spectra(ph, p.shape, pixel, nu, float(zk)), p.shape, int(track)
        ).T
    return out
