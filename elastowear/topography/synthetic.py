"""Self-affine rough surfaces by Fourier synthesis (``[surface.synthetic]``), periodic by construction.

The height field is a real trigonometric polynomial on the periodic ``nx x ny`` grid of side
``size = (Lx, Ly)``: white Gaussian noise (``numpy.random.Generator`` seeded by ``seed``) filtered in
Fourier space by ``sqrt(C(q))`` with the isotropic power spectrum

    C(q) = 1                               for 0 < q < q_r        (roll-off: flat)
    C(q) = (q / q_r)^(-2 (1 + H))          for q_r <= q <= q_s    (self-affine, Hurst exponent H)
    C(q) = 0                               for q > q_s and q = 0  (band limit; zero mean)

with ``q_s = 2 pi / short_cutoff`` and ``q_r = 2 pi / long_cutoff`` (``q_r = 2 pi / max(Lx, Ly)`` without a
long cut-off: no roll-off). Filtering the transform of real noise keeps its Hermitian symmetry, so the
field is real; ``short_cutoff >= 4`` pixels keeps every mode at or below half the Nyquist wavenumber.

Normalisation is exact for the realised field, not for its expected spectrum: the field is scaled so
that *its own* rms height, or its own rms gradient ``sqrt(<|grad h|^2>)`` (the exact gradient of the
trigonometric polynomial, from its Fourier coefficients by Parseval), equals the value asked for. A
finite difference on the grid sees a smaller slope (its transfer function: at 4 pixels per wavelength,
neighbour differences give ``sin(pi/4)/(pi/4) = 0.90`` of it); the prepared surface reports both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from elastowear.topography import read
from elastowear.topography.errors import SurfaceError

#: Fewest pixels per shortest wavelength.
MIN_CUTOFF_PIXELS = 4.0


@dataclass(frozen=True)
class SyntheticSpec:
    """A checked ``[surface.synthetic]`` table (lengths in scene units).

    ``rms_height`` or ``rms_slope``: exactly one is set. ``long_cutoff`` ``None``: no roll-off.
    """

    size: tuple[float, float]
    pixels: tuple[int, int]
    hurst: float
    short_cutoff: float
    long_cutoff: float | None
    seed: int
    rms_height: float | None = None
    rms_slope: float | None = None

    @property
    def pixel_size(self) -> float:
        """Side of the (square) pixels (length)."""
        return self.size[0] / self.pixels[0]

    def check(self) -> SyntheticSpec:
        """Return ``self`` after checking every value; :class:`SurfaceError` names the key."""
        k = "surface.synthetic"
        if len(self.size) != 2 or not all(math.isfinite(s) and s > 0 for s in self.size):
            raise SurfaceError(f"{k}.size = {list(self.size)}: two positive lengths [Lx, Ly]")
        if len(self.pixels) != 2 or not all(n >= 8 for n in self.pixels):
            raise SurfaceError(f"{k}.pixels = {list(self.pixels)}: two whole numbers >= 8 [nx, ny]")
        if read.map_bytes(self.pixels) > read.MAX_MAP_BYTES:
            raise SurfaceError(
                f"{k}.pixels = {list(self.pixels)}: the map needs about "
                f"{read.map_bytes(self.pixels)} bytes, more than the limit of "
                f"{read.MAX_MAP_BYTES} bytes"
            )
        dx, dy = self.size[0] / self.pixels[0], self.size[1] / self.pixels[1]
        if abs(dx - dy) > 1e-9 * max(dx, dy):
            raise SurfaceError(
                f"{k}.size = {list(self.size)}, pixels = {list(self.pixels)}: pixels must be "
                f"square (here {dx:.6g} x {dy:.6g})"
            )
        if not (math.isfinite(self.hurst) and 0.0 < self.hurst <= 1.0):
            raise SurfaceError(f"{k}.hurst = {self.hurst}: a Hurst exponent in (0, 1]")
        if (self.rms_height is None) == (self.rms_slope is None):
            raise SurfaceError(
                f"{k}: give exactly one of rms_height and rms_slope (got "
                f"rms_height = {self.rms_height}, rms_slope = {self.rms_slope})"
            )
        for name, v in (("rms_height", self.rms_height), ("rms_slope", self.rms_slope)):
            if v is not None and not (math.isfinite(v) and v > 0):
                raise SurfaceError(f"{k}.{name} = {v}: a positive number")
        least = MIN_CUTOFF_PIXELS * dx
        if not (math.isfinite(self.short_cutoff) and self.short_cutoff >= least * (1 - 1e-12)):
            raise SurfaceError(
                f"{k}.short_cutoff = {self.short_cutoff}: at least {MIN_CUTOFF_PIXELS:g} pixels ({least:.6g})"
            )
        if self.short_cutoff > min(self.size) * (1 + 1e-12):
            raise SurfaceError(
                f"{k}.short_cutoff = {self.short_cutoff}: at most the smaller side {min(self.size):.6g}"
            )
        if self.long_cutoff is not None and not (
            math.isfinite(self.long_cutoff) and self.long_cutoff > self.short_cutoff
        ):
            raise SurfaceError(
                f"{k}.long_cutoff = {self.long_cutoff}: longer than short_cutoff = {self.short_cutoff}"
            )
        if self.seed < 0:
            raise SurfaceError(f"{k}.seed = {self.seed}: a whole number >= 0")
        return self


def wavenumbers(size: tuple[float, float], pixels: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Angular wavenumbers ``(qx[:, None], qy[None, :])`` (1/length) of ``numpy.fft.fft2`` on the grid."""
    qx = 2 * np.pi * np.fft.fftfreq(pixels[0], d=size[0] / pixels[0])
    qy = 2 * np.pi * np.fft.fftfreq(pixels[1], d=size[1] / pixels[1])
    return qx[:, None], qy[None, :]


def power_spectrum_shape(q: np.ndarray, hurst: float, short_cutoff: float, long_cutoff: float) -> np.ndarray:
    """``C(q)`` of the module docstring (dimensionless shape; the overall factor is set by normalising).

    Parameters
    ----------
    q
        Angular wavenumbers (1/length), ``>= 0``.
    hurst
        Hurst exponent ``H``.
    short_cutoff, long_cutoff
        Shortest and roll-off wavelengths (length).
    """
    qs, qr = 2 * np.pi / short_cutoff, 2 * np.pi / long_cutoff
    c = np.where(q < qr, 1.0, (np.maximum(q, qr) / qr) ** (-2.0 * (1.0 + hurst)))
    return np.where((q > qs * (1 + 1e-12)) | (q == 0), 0.0, c)


def rms_gradient_spectral(heights: np.ndarray, size: tuple[float, float]) -> float:
    """Exact rms gradient ``sqrt(<|grad h|^2>)`` of the periodic trigonometric interpolant of ``heights``
    (dimensionless), by Parseval: ``<|grad h|^2> = sum_q |q|^2 |H_q|^2 / N^2`` with ``H = fft2(h)``.
    Valid for fields without power at the Nyquist wavenumber (as synthesised here)."""
    qx, qy = wavenumbers(size, heights.shape)
    spectrum = np.abs(np.fft.fft2(heights)) ** 2
    return float(np.sqrt(np.sum((qx**2 + qy**2) * spectrum)) / heights.size)


def synthesise(spec: SyntheticSpec) -> np.ndarray:
    """A self-affine periodic height field ``[ix, iy]`` (length), real and of zero mean (module docstring).

    Parameters
    ----------
    spec
        The checked ``[surface.synthetic]`` table.
    """
    spec.check()
    rng = np.random.default_rng(spec.seed)
    noise = rng.standard_normal(spec.pixels)
    qx, qy = wavenumbers(spec.size, spec.pixels)
    q = np.sqrt(qx**2 + qy**2)
    long_cutoff = spec.long_cutoff if spec.long_cutoff is not None else max(spec.size)
    filt = np.sqrt(power_spectrum_shape(q, spec.hurst, spec.short_cutoff, long_cutoff))
    h = np.fft.ifft2(np.fft.fft2(noise) * filt).real  # Hermitian filter of a real field: imaginary ~ 1e-17
    if spec.rms_height is not None:
        h *= spec.rms_height / float(np.sqrt(np.mean(h * h)))
    else:
        assert spec.rms_slope is not None
        h *= spec.rms_slope / rms_gradient_spectral(h, spec.size)
    return h
