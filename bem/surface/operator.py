"""Surface-displacement operators ``w = A p`` on the pixel grid of a height map (physics.md §3, §8).

Frame and signs: :mod:`bem.conventions` (``x`` = sliding direction = first array axis, displacement positive
into the body). The pressure is piecewise constant on square pixels of side ``pixel`` (length) and the
displacement is collocated at pixel centres: the discretisation of the sphere solver
(:mod:`bem.solver.contact`).

Periodic map (one period cell of ``nx x ny`` pixels)
    The operator is the free lattice operator summed over all periodic images, diagonal in the discrete
    Fourier basis. Its symbol (``f(x) = int f^(k) exp(i k.x)``, as physics.md §3) is the continuous
    multiplier ``M(q) = 2 (1 - nu^2)/(E |q|) [1 + sum_j kappa_j/(1 - i q_x V lambda_j)]`` applied to the
    Fourier coefficients of the pixel-wise constant pressure (its transform carries
    ``sinc(q_x d/2) sinc(q_y d/2)``, ``sinc(t) = sin(t)/t``, ``d`` = pixel) and sampled at the pixel centres,
    which folds every alias ``q = k + 2 pi (m, n)/d`` onto ``k``:

        ``S(k) = sum_{m, n} M(k + G_mn) sinc(q_x d/2) sinc(q_y d/2)``.

    This is the pixel-integrated (collocated) form: it is the operator the free map and the sphere solver use
    (Love's cell integral, :mod:`bem.operator.influence`), made periodic, so a periodic and a free map differ
    only by
    the images. Sampling the continuous multiplier instead (``M(k)`` alone) treats the pressure as a
    band-limited trigonometric polynomial, a different discretisation that does not converge to the pixel
    model. ``S`` and ``M`` agree to ``O((k d)^2)``; at the Nyquist frequency the aliases change the symbol by
    tens of per cent. The alias sum is alternating (``sin(t + pi m) = (-1)^m sin t``); its partial sums with
    half weights on the last ring converge like ``N^-4`` (measured) and are Richardson-extrapolated from
    ``N = ALIASES/2`` and ``ALIASES`` rings: relative error 1.3e-9 elastic with ``ALIASES = 32`` (8e-8 with
    16) and 1.6e-7 with creep terms, whose imaginary part converges more slowly, measured against a direct
    sum over 400 rings (tests/bem/test_surface_operator.py); far below the ``O((k d)^2)`` discretisation.

    The ``k = 0`` mode is set to zero: the displacement has zero mean over the cell, the mean pressure (the
    load) is carried by the approach, as in every FFT contact code; ``approach`` and ``mean_gap`` follow
    that convention. On the ``k_x = 0`` line the response is the relaxed one (``F = c_eff``): for a
    periodic surface that is physics (material under a ridge along ``x`` is loaded for ever).

Free (isolated) map
    Zero-padded linear convolution with the lattice influence table of the sphere solver,
    :func:`bem.operator.influence.influence_table` (Love's closed form plus the delayed viscoelastic kernel),
    on the
    map's pixels: a free map uses exactly the sphere solver's kernel and is exact for the discretisation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba as nb
import numpy as np
import scipy.fft as sfft

from bem._runtime import parallel
from bem.material.viscoelastic import Material
from bem.operator.boxfft import fft_shape, kernel_hat
from bem.operator.influence import influence_table

#: Alias rings of the periodic symbol (Richardson from ALIASES // 2 and ALIASES rings).
ALIASES = 32


def _check_common(pixel: float, shape: tuple[int, int], velocity: float) -> tuple[int, int]:
    if not (np.isfinite(pixel) and pixel > 0.0):
        raise ValueError(f"pixel = {pixel!r}: must be finite and > 0 (length per pixel)")
    if len(shape) != 2 or min(int(s) for s in shape) < 2:
        raise ValueError(f"shape = {tuple(shape)!r}: a map needs at least 2 x 2 pixels")
    if not (velocity >= 0.0):
        raise ValueError(f"velocity = {velocity!r}: must be >= 0 (0 = relaxed, inf = instantaneous)")
    return int(shape[0]), int(shape[1])


def sliding_factors(material: Material, velocity: float, qx: np.ndarray) -> np.ndarray:
    """``F(q_x) = 1 + sum_j kappa_j/(1 - i q_x V lambda_j)`` (dimensionless, complex) with its limits:
    ``velocity = 0`` gives ``c_eff``, ``velocity = inf`` gives 1, ``q_x = 0`` gives ``c_eff``.

    ``qx`` in rad/length; ``velocity`` in length/time (physics.md §3)."""
    qx = np.asarray(qx, dtype=float)
    if material.is_elastic or np.isinf(velocity):
        out = np.ones(qx.shape, dtype=complex)
        if not material.is_elastic:
            out[qx == 0.0] = material.c_eff
        return out
    if velocity == 0.0:
        return np.full(qx.shape, material.c_eff, dtype=complex)
    return material.sliding_factor(qx, velocity)


@nb.njit(cache=True, parallel=True)
def _alias_sum(a: np.ndarray, b: np.ndarray, fac: np.ndarray, rings: int) -> np.ndarray:
    """``sum_{|m|,|n| <= N} w sx_m sy_n F_m / sqrt(A_m^2 + B_n^2)`` (``A_m = a + pi m``, ``B_n = b + pi n``,
    ``sx = sin(A)/A``, weight 1/2 per index on the last ring), Richardson-combined from ``N = rings/2``
    and ``rings``. ``fac[i, m + rings]`` = ``F`` of row ``i`` and alias ``m``. Entry (0, 0) at a = b = 0
    is left 0 (the mean)."""
    na = a.size
    nbv = b.size
    half = rings // 2
    out = np.zeros((na, nbv), dtype=np.complex128)
    for i in nb.prange(na):
        sa = math.sin(a[i])
        sx = np.empty(2 * rings + 1)
        ax = np.empty(2 * rings + 1)
        for m in range(-rings, rings + 1):
            A = a[i] + math.pi * m
            ax[m + rings] = A
            sx[m + rings] = 1.0 if A == 0.0 else (sa if m % 2 == 0 else -sa) / A
        sy = np.empty(2 * rings + 1)
        by = np.empty(2 * rings + 1)
        for j in range(nbv):
            if a[i] == 0.0 and b[j] == 0.0:
                continue
            sb = math.sin(b[j])
            for n in range(-rings, rings + 1):
                B = b[j] + math.pi * n
                by[n + rings] = B
                sy[n + rings] = 1.0 if B == 0.0 else (sb if n % 2 == 0 else -sb) / B
            full = 0.0 + 0.0j
            coarse = 0.0 + 0.0j
            for m in range(-rings, rings + 1):
                am = abs(m)
                if sx[m + rings] == 0.0:
                    continue
                wm = 0.5 if am == rings else 1.0
                wmc = 0.5 if am == half else 1.0
                A2 = ax[m + rings] ** 2
                accf = 0.0
                accc = 0.0
                for n in range(-rings, rings + 1):
                    s = sy[n + rings]
                    if s == 0.0:
                        continue
                    an = abs(n)
                    term = s / math.sqrt(A2 + by[n + rings] ** 2)
                    accf += (0.5 if an == rings else 1.0) * term
                    if an <= half and am <= half:
                        accc += (0.5 if an == half else 1.0) * term
                fm = fac[i, m + rings] * sx[m + rings]
                full += wm * fm * accf
                if am <= half:
                    coarse += wmc * fm * accc
            out[i, j] = (16.0 * full - coarse) / 15.0
    return out


def periodic_symbol(
    material: Material, velocity: float, pixel: float, shape: tuple[int, int], rings: int = ALIASES
) -> np.ndarray:
    """The symbol ``S(k)`` (length^3/force) of the periodic pixel operator on the ``rfft2`` layout
    ``(nx, ny // 2 + 1)`` (``x`` full, ``y`` half spectrum): ``w = irfft2(S * rfft2(p))``. Module docstring:
    the collocated pixel form with all aliases; ``S[0, 0] = 0`` (zero-mean displacement)."""
    nx, ny = _check_common(pixel, shape, velocity)
    if int(rings) != rings or rings < 2 or rings % 2:
        raise ValueError(f"rings = {rings!r}: must be an even integer >= 2")
    kx = 2.0 * np.pi * sfft.fftfreq(nx, d=pixel)
    ky = 2.0 * np.pi * sfft.rfftfreq(ny, d=pixel)
    rows = np.arange(nx // 2 + 1)  # kx >= 0; kx < 0 by S(-kx, ky) = conj S(kx, ky)
    a = 0.5 * pixel * kx[rows]
    b = 0.5 * pixel * ky
    m = np.arange(-rings, rings + 1)
    fac = sliding_factors(material, velocity, (2.0 / pixel) * (a[:, None] + np.pi * m[None, :]))
    half = _alias_sum(a, b, np.ascontiguousarray(fac), int(rings))
    S = np.empty((nx, ny // 2 + 1), dtype=complex)
    S[rows] = half
    neg = np.arange(nx // 2 + 1, nx)
    S[neg] = np.conj(half[nx - neg])
    return ((1.0 - material.nu**2) * pixel / material.E) * S


def continuous_multiplier(material: Material, velocity: float, kx: np.ndarray, ky: np.ndarray) -> np.ndarray:
    """physics.md §3's multiplier ``2 (1 - nu^2)/(E |k|) F(k_x)`` (length^3/force) at wavevectors
    ``(kx, ky)`` (rad/length, broadcast; ``|k| > 0``)."""
    kx, ky = np.broadcast_arrays(np.asarray(kx, float), np.asarray(ky, float))
    k = np.hypot(kx, ky)
    if np.any(k == 0.0):
        raise ValueError("continuous_multiplier: |k| = 0 has no finite multiplier (the mean is the load's)")
    return 2.0 * (1.0 - material.nu**2) / (material.E * k) * sliding_factors(material, velocity, kx)


@dataclass
class SurfaceOperator:
    """Compliance ``w = A p`` (length per force/length^2) on a ``shape`` pixel grid, ``pixel`` (length).

    ``periodic``: diagonal in Fourier space with symbol :attr:`symbol` (rfft2 layout); otherwise a
    zero-padded convolution with :attr:`table` (:func:`bem.operator.influence.influence_table` layout, extent
    ``shape - 1``). ``symmetric``: the operator equals its transpose (elastic, relaxed, a symmetric part).
    ``products`` counts applications of :meth:`apply` and :meth:`apply_transpose`."""

    shape: tuple[int, int]
    pixel: float
    periodic: bool
    symmetric: bool
    symbol: np.ndarray | None = None
    table: np.ndarray | None = None
    products: int = 0
    _fft_shape: tuple[int, int] = field(default=(0, 0), repr=False)
    _hat: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if self.periodic:
            assert self.symbol is not None
            self._fft_shape = self.shape
            self._hat = self.symbol
        else:
            assert self.table is not None
            self._fft_shape = fft_shape(*self.shape)
            self._hat = kernel_hat(self.table, *self.shape)

    def _convolve(self, p: np.ndarray, hat: np.ndarray) -> np.ndarray:
        p = np.asarray(p, dtype=float)
        if p.shape != self.shape:
            raise ValueError(f"pressure shape {p.shape} differs from the operator's {self.shape}")
        w = parallel.fft_workers(p.size)
        s = self._fft_shape
        out = sfft.irfft2(sfft.rfft2(p, s=s, workers=w) * hat, s=s, workers=w)
        return out[: self.shape[0], : self.shape[1]]

    def apply(self, p: np.ndarray) -> np.ndarray:
        """Displacement (length) at the pixel centres of the pressure ``p`` (force/length^2, ``shape``)."""
        self.products += 1
        assert self._hat is not None
        return self._convolve(p, self._hat)

    def apply_transpose(self, p: np.ndarray) -> np.ndarray:
        """``A^T p``: the response with the sliding direction reversed (same units as :meth:`apply`)."""
        self.products += 1
        assert self._hat is not None
        if self.symmetric:
            return self._convolve(p, self._hat)
        if self.periodic:
            return self._convolve(p, np.conj(self._hat))
        assert self.table is not None
        return self._convolve(p, kernel_hat(np.ascontiguousarray(self.table[::-1, ::-1]), *self.shape))

    def symmetric_part(self) -> SurfaceOperator:
        """``(A + A^T)/2``: symmetric positive, the elastic-like operator of the same grid."""
        if self.symmetric:
            return self
        if self.periodic:
            assert self.symbol is not None
            real = self.symbol.real.astype(complex)
            return SurfaceOperator(self.shape, self.pixel, True, True, symbol=real)
        assert self.table is not None
        tab = 0.5 * (self.table + self.table[::-1, ::-1])
        tab.flags.writeable = False
        return SurfaceOperator(self.shape, self.pixel, False, True, table=tab)

    def circulant_inverse(self, r: np.ndarray) -> np.ndarray:
        """Approximate ``A^-1 r`` by the inverse symbol (exact on a periodic map up to the mean, which it
        drops; the circulant embedding's inverse on a free map): a preconditioner (force/length^2)."""
        assert self._hat is not None
        hat = self._hat
        inv = np.zeros_like(hat)
        nz = hat != 0
        inv[nz] = 1.0 / hat[nz]
        return self._convolve(r, inv)

    @property
    def self_compliance(self) -> float:
        """Displacement of a pixel under its own unit pressure (length^3/force): the diagonal of ``A``."""
        if self.periodic:
            assert self.symbol is not None
            nx, ny = self.shape
            e = np.zeros(self.shape)
            e[0, 0] = 1.0
            return float(sfft.irfft2(self.symbol * sfft.rfft2(e), s=self.shape)[0, 0])
        assert self.table is not None
        return float(self.table[self.shape[0] - 1, self.shape[1] - 1])


def surface_operator(
    material: Material, velocity: float, pixel: float, shape: tuple[int, int], periodic: bool
) -> SurfaceOperator:
    """The compliance operator of a height map's grid: ``shape = (nx, ny)`` pixels of side ``pixel``
    (length), sliding at ``velocity`` (length/time) in ``+x`` (array axis 0); periodic cell or free map
    (module docstring)."""
    nx, ny = _check_common(pixel, shape, velocity)
    symmetric = bool(material.is_elastic or velocity == 0.0 or np.isinf(velocity))
    if periodic:
        return SurfaceOperator(
            (nx, ny),
            float(pixel),
            True,
            symmetric,
            symbol=periodic_symbol(material, velocity, pixel, (nx, ny)),
        )
    return SurfaceOperator(
        (nx, ny),
        float(pixel),
        False,
        symmetric,
        table=influence_table(material, velocity, pixel, nx - 1, ny - 1),
    )
