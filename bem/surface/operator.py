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

    Evaluation: with ``a = k_x d/2``, ``b = k_y d/2`` in ``[-pi/2, pi/2]`` the sum is
    ``F_0 T_00 + sum_m F_m D_m(a, b)``: the singular ``(0, 0)`` term ``T_00`` (the ``1/|k|`` one) exactly,
    and per alias column ``m`` a factor ``D_m`` that holds no material and is analytic on the square (its
    nearest singularities lie ``pi/2`` outside). Each ``D_m`` is interpolated from ``SYMBOL_NODES``² = 32²
    Chebyshev points (equal to the direct sum to 1e-14 relative, tests/bem/test_surface_fast_paths.py), so a
    symbol costs ``O(nx ny)`` instead of ``O(nx ny ALIASES^2)``: 0.05 s for 1024², 1 s for 4096²
    (``PYTHONPATH=. python benchmarks/bench_surface.py --n 4096 --elastic-only``, ``setup_s``).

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
import threading
from dataclasses import dataclass, field
from functools import lru_cache

import numba as nb
import numpy as np
import scipy.fft as sfft

from bem._runtime import parallel
from bem._runtime.fft import spectral_multiply
from bem.material.viscoelastic import Material
from bem.operator.boxfft import fft_shape, kernel_hat
from bem.operator.influence import influence_table
from bem.surface.wake import WakeFilter, wake_filter

#: Alias rings of the periodic symbol (Richardson from ALIASES // 2 and ALIASES rings).
ALIASES = 32
#: Chebyshev points per axis of the interpolated alias sum (:func:`_interpolated_alias_sum`).
SYMBOL_NODES = 32
#: Periodic symbols kept (:func:`periodic_symbol`; a 4096² one is 134 MB).
_SYMBOL_KEYS = 4
_SYMBOLS: dict[tuple, np.ndarray] = {}
_SYMBOL_LOCK = threading.Lock()  # cases may run in threads (elastowear sweep)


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


@nb.njit(cache=True, nogil=True)
def _alias_parts(a: np.ndarray, b: np.ndarray, rings: int) -> np.ndarray:
    """The material-free factors ``D_m(a_i, b_j)`` of :func:`_alias_sum`, ``sum_m F_m D_m`` = the sum less
    its ``(m, n) = (0, 0)`` term:
    ``D_m = sx_m sum_n (16 w_m w_n - w'_m w'_n) sy_n / (15 sqrt(A_m^2 + B_n^2))``
    (``w`` the ``N``-ring weights, ``w'`` the ``N/2``-ring ones, 0 beyond). Shape ``(2 rings + 1, a, b)``;
    ``(a, b)`` must avoid ``(0, 0)`` and the lines ``a = 0``, ``b = 0`` (the interpolation nodes do)."""
    half = rings // 2
    nm = 2 * rings + 1
    out = np.zeros((nm, a.size, b.size))
    for i in range(a.size):
        for j in range(b.size):
            for m in range(-rings, rings + 1):
                am = abs(m)
                A = a[i] + math.pi * m
                sx = math.sin(A) / A
                wm = 0.5 if am == rings else 1.0
                wmc = 0.0 if am > half else (0.5 if am == half else 1.0)
                acc = 0.0
                for n in range(-rings, rings + 1):
                    if m == 0 and n == 0:
                        continue
                    an = abs(n)
                    B = b[j] + math.pi * n
                    wn = 0.5 if an == rings else 1.0
                    wnc = 0.0 if an > half else (0.5 if an == half else 1.0)
                    acc += (16.0 * wm * wn - wmc * wnc) * (math.sin(B) / B) / math.sqrt(A * A + B * B)
                out[m + rings, i, j] = sx * acc / 15.0
    return out


def _chebyshev_matrix(x: np.ndarray, nodes: int, lo: float, hi: float) -> np.ndarray:
    """``L`` with ``L @ f(t)`` = the degree ``nodes - 1`` Chebyshev interpolant of ``f`` at ``x``, from its
    values at the first-kind Chebyshev points ``t`` of ``[lo, hi]`` (:func:`_chebyshev_points`)."""
    k = np.arange(nodes)
    theta = (2 * k + 1) * np.pi / (2 * nodes)
    u = np.clip((2.0 * x - (lo + hi)) / (hi - lo), -1.0, 1.0)
    vt = np.cos(np.arccos(u)[:, None] * k[None, :])  # T_k(x)
    coef = (2.0 / nodes) * np.cos(np.outer(k, theta))  # c = coef @ f(t), T_k(t_l) = cos(k theta_l)
    coef[0] *= 0.5
    return vt @ coef


def _chebyshev_points(nodes: int, lo: float, hi: float) -> np.ndarray:
    theta = (2 * np.arange(nodes) + 1) * np.pi / (2 * nodes)
    return 0.5 * (lo + hi) + 0.5 * (hi - lo) * np.cos(theta)


@lru_cache(maxsize=4)
def _node_parts(rings: int) -> np.ndarray:
    """:func:`_alias_parts` at the :data:`SYMBOL_NODES`² Chebyshev points of ``[0, pi/2]²`` (read-only)."""
    t = _chebyshev_points(SYMBOL_NODES, 0.0, 0.5 * np.pi)
    parts = _alias_parts(t, t, rings)
    parts.flags.writeable = False
    return parts


def _interpolated_alias_sum(a: np.ndarray, b: np.ndarray, fac: np.ndarray, rings: int) -> np.ndarray:
    """:func:`_alias_sum` for ``|a|, |b| <= pi/2``: its singular ``(0, 0)`` term exactly, the rest
    ``sum_m F_m D_m`` with each material-free ``D_m`` (:func:`_alias_parts`, analytic on the square)
    interpolated from :data:`SYMBOL_NODES`² Chebyshev points of ``[0, pi/2]²``; ``D_m(-a, b) = D_-m(a, b)``
    and ``D_m(a, -b) = D_m(a, b)`` cover the negative half. Entry (0, 0) at ``a = b = 0`` is 0. Agrees with
    the direct sum to 1e-14 relative (tests/bem/test_surface_operator.py)."""
    a = np.asarray(a, dtype=float)
    b = np.abs(np.asarray(b, dtype=float))
    fac = np.where((a < 0.0)[:, None], fac[:, ::-1], fac)
    a = np.abs(a)
    lo, hi = 0.0, 0.5 * np.pi
    if a.max(initial=0.0) > hi or b.max(initial=0.0) > hi:
        raise ValueError("_interpolated_alias_sum: |a| and |b| must not exceed pi/2 (the Nyquist frequency)")
    parts = _node_parts(int(rings))
    la = _chebyshev_matrix(a, SYMBOL_NODES, lo, hi)
    lb = _chebyshev_matrix(b, SYMBOL_NODES, lo, hi)
    rows = parts @ lb.T  # (alias m, node, b)
    if np.all(fac == fac[:, :1]):  # F independent of the alias (elastic, relaxed): one interpolant
        smooth = fac[:, :1] * (la @ rows.sum(axis=0))
    else:
        smooth = np.zeros((a.size, b.size), dtype=complex)
        for m in range(fac.shape[1]):
            smooth += fac[:, m : m + 1] * (la @ rows[m])
    q = np.hypot(a[:, None], b[None, :])
    zero = q == 0.0
    t00 = np.sinc(a / np.pi)[:, None] * np.sinc(b / np.pi)[None, :] / np.where(zero, 1.0, q)
    out = smooth + fac[:, rings : rings + 1] * t00
    out[zero] = 0.0
    return out


def periodic_symbol(
    material: Material, velocity: float, pixel: float, shape: tuple[int, int], rings: int = ALIASES
) -> np.ndarray:
    """The symbol ``S(k)`` (length^3/force) of the periodic pixel operator on the ``rfft2`` layout
    ``(nx, ny // 2 + 1)`` (``x`` full, ``y`` half spectrum): ``w = irfft2(S * rfft2(p))``. Module docstring:
    the collocated pixel form with all aliases; ``S[0, 0] = 0`` (zero-mean displacement). Cached by
    ``(E, nu, creep terms, velocity, pixel, shape, rings)``, the parameters that determine it; the result is
    read-only."""
    nx, ny = _check_common(pixel, shape, velocity)
    if int(rings) != rings or rings < 2 or rings % 2:
        raise ValueError(f"rings = {rings!r}: must be an even integer >= 2")
    terms = tuple((float(t.k), float(t.lam)) for t in material.terms)
    key = (float(material.E), float(material.nu), terms, float(velocity), float(pixel), nx, ny, int(rings))
    with _SYMBOL_LOCK:
        hit = _SYMBOLS.get(key)
    if hit is not None:
        return hit
    S = _build_symbol(material, velocity, float(pixel), nx, ny, int(rings))
    S.flags.writeable = False
    with _SYMBOL_LOCK:
        if len(_SYMBOLS) >= _SYMBOL_KEYS:
            del _SYMBOLS[next(iter(_SYMBOLS))]
        _SYMBOLS[key] = S
    return S


def _build_symbol(
    material: Material, velocity: float, pixel: float, nx: int, ny: int, rings: int
) -> np.ndarray:
    """:func:`periodic_symbol` without the cache."""
    kx = 2.0 * np.pi * sfft.fftfreq(nx, d=pixel)
    ky = 2.0 * np.pi * sfft.rfftfreq(ny, d=pixel)
    rows = np.arange(nx // 2 + 1)  # kx >= 0; kx < 0 by S(-kx, ky) = conj S(kx, ky)
    a = 0.5 * pixel * kx[rows]
    b = 0.5 * pixel * ky
    m = np.arange(-rings, rings + 1)
    fac = sliding_factors(material, velocity, (2.0 / pixel) * (a[:, None] + np.pi * m[None, :]))
    half = _interpolated_alias_sum(a, b, np.ascontiguousarray(fac), int(rings))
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


def _reciprocal(mult: np.ndarray) -> np.ndarray:
    """``1 / mult`` where ``mult`` is not 0, 0 where it is (the inverse of a multiplier that drops the mean
    or a mode it cannot invert)."""
    inv = np.zeros_like(mult)
    nz = mult != 0
    inv[nz] = 1.0 / mult[nz]
    return inv


@dataclass
class SurfaceOperator:
    """Compliance ``w = A p`` (length per force/length^2) on a ``shape`` pixel grid, ``pixel`` (length).

    ``periodic``: diagonal in Fourier space with symbol :attr:`symbol` (rfft2 layout); otherwise a
    zero-padded convolution with :attr:`table` (:func:`bem.operator.influence.influence_table` layout, extent
    ``shape - 1``). ``symmetric``: the operator equals its transpose (elastic, relaxed, a symmetric part).
    ``products`` counts applications of :meth:`apply`, :meth:`apply_single` and :meth:`apply_transpose`;
    ``wake``: the creep wake of a sliding viscoelastic operator (:mod:`bem.surface.wake`; None without)."""

    shape: tuple[int, int]
    pixel: float
    periodic: bool
    symmetric: bool
    symbol: np.ndarray | None = None
    table: np.ndarray | None = None
    products: int = 0
    wake: WakeFilter | None = None
    _fft_shape: tuple[int, int] = field(default=(0, 0), repr=False)
    _hat: np.ndarray | None = field(default=None, repr=False)
    _mult: np.ndarray | None = field(default=None, repr=False)
    _inv_mult: np.ndarray | None = field(default=None, repr=False)
    _multipliers: dict[str, np.ndarray] = field(default_factory=dict, repr=False)  # derived, built on use

    def __post_init__(self) -> None:
        if self.periodic:
            assert self.symbol is not None
            self._fft_shape = self.shape
            self._hat = self.symbol
            # a symmetric operator's symbol is real (F real): multiply without the imaginary part
            self._mult = np.ascontiguousarray(self.symbol.real) if self.symmetric else self.symbol
        else:
            assert self.table is not None
            self._fft_shape = fft_shape(*self.shape)
            self._hat = self._mult = kernel_hat(self.table, *self.shape)

    @property
    def fft_shape(self) -> tuple[int, int]:
        """The transform grid: ``shape`` on a periodic map, the zero-padded grid on a free one."""
        return self._fft_shape

    def transform(
        self, x: np.ndarray, hat: np.ndarray, spec: np.ndarray | None = None, out: np.ndarray | None = None
    ) -> np.ndarray:
        """``irfft2(hat * rfft2(x))`` on the transform grid (:attr:`fft_shape`; ``x`` of the map's shape is
        zero-padded to it) in ``x``'s precision (float32 with a float32 or complex64 ``hat``), into the
        buffers ``spec`` (complex, ``(fx, fy // 2 + 1)``) and ``out`` (real, :attr:`fft_shape`) when given
        (:func:`bem._runtime.fft.spectral_multiply`); the whole transform grid is returned (the map is its
        leading ``shape`` block). Not counted in :attr:`products`."""
        fx, fy = self._fft_shape
        if x.shape != (fx, fy):
            padded = np.zeros((fx, fy), dtype=x.dtype)
            padded[: x.shape[0], : x.shape[1]] = x
            x = padded
        x = np.ascontiguousarray(x)
        if spec is None:
            spec = np.empty((fx, fy // 2 + 1), dtype=np.complex64 if x.dtype == np.float32 else complex)
        if out is None:
            out = np.empty((fx, fy), dtype=x.dtype)
        spectral_multiply(x, hat, spec, out, parallel.map_fft_workers(x.size))
        return out

    def _convolve(self, p: np.ndarray, hat: np.ndarray) -> np.ndarray:
        """``p`` convolved by the multiplier ``hat`` (zero-padded on a free map)."""
        p = np.asarray(p, dtype=float)
        if p.shape != self.shape:
            raise ValueError(f"pressure shape {p.shape} differs from the operator's {self.shape}")
        return self.transform(p, hat)[: self.shape[0], : self.shape[1]]

    def _inverse_multiplier(self) -> np.ndarray:
        """``1 / mult`` (0 where ``mult`` is), built on first use and kept (real for a symmetric periodic
        operator)."""
        if self._inv_mult is None:
            assert self._mult is not None
            self._inv_mult = _reciprocal(self._mult)
        return self._inv_mult

    def multiplier(self, name: str, single: bool = False) -> np.ndarray:
        """A multiplier of :meth:`transform` on the transform grid, in single precision (float32 when real,
        else complex64) or double, built on first use and kept: ``"apply"`` the operator's (length^3/force),
        ``"inverse"`` its reciprocal (the circulant inverse), ``"wake-inverse"`` ``F_d / A``, the inverse of
        the elastic-like factor ``S_d = A / F_d`` left by the creep wake (:mod:`bem.surface.wake`)."""
        key = f"{name}/{'single' if single else 'double'}"
        if key not in self._multipliers:
            assert self._mult is not None
            if name == "apply":
                mult = self._mult
            elif name == "inverse":
                mult = self._inverse_multiplier()
            elif name == "wake-inverse" and self.wake is not None:
                mult = self._inverse_multiplier() * self.wake.symbol(self._fft_shape[0], self.pixel)[:, None]
            else:
                raise ValueError(
                    f"multiplier {name!r}: one of 'apply', 'inverse', 'wake-inverse' (with a wake)"
                )
            if single:
                mult = mult.astype(np.float32 if mult.dtype.kind == "f" else np.complex64)
            self._multipliers[key] = mult
        return self._multipliers[key]

    def apply_single(self, p: np.ndarray) -> np.ndarray:
        """:meth:`apply` in single precision (float32 result; transforms and multiplier in float32 and
        complex64, relative error about 1e-7 of the result's norm): for the inner iterations of a solve for a
        correction whose residual is formed in double precision by :meth:`apply` (mixed-precision iterative
        refinement). Counted in :attr:`products`."""
        p = np.asarray(p, dtype=float)
        return self.apply_into(p, np.empty(p.shape, dtype=np.float32), self.workspace(single=True))

    def workspace(self, single: bool = False) -> tuple[np.ndarray, ...]:
        """Buffers of :meth:`apply_into` and :meth:`inverse_into`: the spectrum (complex); on a free map also
        the zero-padded input and the transform grid (real); ``single``: for float32 outputs, float32 and
        complex64 buffers, the input grid also on a periodic map (the cast pressure)."""
        fx, fy = self._fft_shape
        spec = np.empty((fx, fy // 2 + 1), dtype=np.complex64 if single else complex)
        if self.periodic and not single:
            return (spec,)
        real = np.float32 if single else np.float64
        return spec, np.zeros((fx, fy), dtype=real), np.empty((fx, fy), dtype=real)

    def apply_into(self, p: np.ndarray, out: np.ndarray, work: tuple[np.ndarray, ...]) -> np.ndarray:
        """:meth:`apply` into ``out`` (``shape``, C-contiguous; length) with the buffers ``work`` of
        :meth:`workspace`: no allocation per product (:func:`bem._runtime.fft.spectral_multiply`); ``p``
        (force/length^2) is left unchanged. A float32 ``out`` (with ``workspace(single=True)``) gives the
        product in single precision, as :meth:`apply_single`. A symmetric periodic operator multiplies by its
        real symbol."""
        self.products += 1
        assert self._mult is not None
        single = out.dtype == np.float32
        return self._multiply_into(p, out, work, self.multiplier("apply", True) if single else self._mult)

    def inverse_into(self, r: np.ndarray, out: np.ndarray, work: tuple[np.ndarray, ...]) -> np.ndarray:
        """:meth:`circulant_inverse` of the displacement ``r`` (length) into ``out`` (force/length^2) with the
        buffers of :meth:`workspace`, like :meth:`apply_into` (a float32 ``out``: single precision); not
        counted in :attr:`products`. The inverse multiplier is built on first use and kept (real for a
        symmetric periodic operator)."""
        single = out.dtype == np.float32
        return self._multiply_into(
            r, out, work, self.multiplier("inverse", True) if single else self._inverse_multiplier()
        )

    def _multiply_into(
        self, p: np.ndarray, out: np.ndarray, work: tuple[np.ndarray, ...], mult: np.ndarray
    ) -> np.ndarray:
        if p.shape != self.shape or out.shape != self.shape:
            raise ValueError(
                f"pressure {p.shape} and output {out.shape} must have the operator's {self.shape}"
            )
        nx, ny = self.shape
        spec = work[0]
        if out.dtype == np.float32:
            x = work[1]
            # the mean has no response on a periodic cell (the symbol is 0 at k = 0): cast off in double
            # precision, so that single precision keeps the rest of a nearly uniform field (a set close to the
            # full cell); the padding stays 0
            np.subtract(p, p.mean() if self.periodic else 0.0, out=x[:nx, :ny], casting="unsafe")
        elif self.periodic:
            x = p
        else:
            x = work[1]
            x[:nx, :ny] = p  # the rest stays 0
        if self.periodic:
            return self.transform(x, mult, spec, out)
        out[...] = self.transform(x, mult, spec, work[2])[:nx, :ny]
        return out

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
        return self._convolve(r, self._inverse_multiplier())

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
    material: Material,
    velocity: float,
    pixel: float,
    shape: tuple[int, int],
    periodic: bool,
    cache: bool = True,
) -> SurfaceOperator:
    """The compliance operator of a height map's grid: ``shape = (nx, ny)`` pixels of side ``pixel``
    (length), sliding at ``velocity`` (length/time) in ``+x`` (array axis 0); periodic cell or free map
    (module docstring). ``cache=False`` builds a periodic symbol without entering it in the symbol cache
    (an operator used once, such as a coarse level of :mod:`bem.surface.solver`, then does not push out a
    map's own)."""
    nx, ny = _check_common(pixel, shape, velocity)
    symmetric = bool(material.is_elastic or velocity == 0.0 or np.isinf(velocity))
    if periodic:
        if cache:
            symbol = periodic_symbol(material, velocity, pixel, (nx, ny))
        else:
            symbol = _build_symbol(material, velocity, float(pixel), nx, ny, ALIASES)
            symbol.flags.writeable = False
        return SurfaceOperator(
            (nx, ny), float(pixel), True, symmetric, symbol=symbol,
            wake=wake_filter(material, velocity, float(pixel), True),
        )
    return SurfaceOperator(
        (nx, ny),
        float(pixel),
        False,
        symmetric,
        table=influence_table(material, velocity, pixel, nx - 1, ny - 1),
        wake=wake_filter(material, velocity, float(pixel), False),
    )
