"""Real two-dimensional transforms into buffers the caller keeps: the product of a field with a Fourier
multiplier, ``out = irfft2(mult * rfft2(x))`` (:func:`spectral_multiply`), and the inverse of a stack of
spectra (:func:`inverse_into`), by pocketfft, the transform library of :mod:`scipy.fft`, through its binding's
``out=`` (``scipy.fft._pocketfft.pypocketfft``), which the public :mod:`scipy.fft` functions do not expose.

Why buffers: every public ``scipy.fft`` call returns a new array, and a solve that multiplies a 1024² map a
few hundred times makes the allocator hand back fresh pages each time (benchmarks/bench_surface_parts.py,
``page faults``: the viscoelastic solve 31 000 page faults and 3.98 s with the public functions, 17 700 and
3.10 s with the buffers); ``numpy.fft`` takes ``out=`` but runs single precision about twice as slow as
pocketfft (``transforms``).
The binding is the library's own (the same transforms, bit for bit, as ``scipy.fft.rfft2``/``irfft2``),
but not public: it is checked against the public functions on first use, and if it is missing or differs
the public functions are used instead (:data:`BUFFERED` says which), with the same results and the
allocations.
"""

from __future__ import annotations

import numpy as np
import scipy.fft as sfft

try:  # the binding of scipy's pocketfft; its absence is handled (module docstring)
    from scipy.fft._pocketfft import pypocketfft as _pocketfft
except ImportError:  # pragma: no cover - depends on the scipy build
    _pocketfft = None

#: Whether the transforms write through pocketfft's ``out=`` (decided on first use).
BUFFERED: bool | None = None


def _buffered(x: np.ndarray, mult: np.ndarray, spec: np.ndarray, out: np.ndarray, workers: int) -> None:
    ny = x.shape[1]
    _pocketfft.r2c(x, axes=(0, 1), forward=True, inorm=0, out=spec, nthreads=workers)
    np.multiply(spec, mult, out=spec)
    # the inverse in two passes, in place along x, then the real one along y into out; 1/(nx ny) as
    # irfft2's default normalisation
    _pocketfft.c2c(spec, axes=(0,), forward=False, inorm=2, out=spec, nthreads=workers)
    _pocketfft.c2r(spec, axes=(1,), lastsize=ny, forward=False, inorm=2, out=out, nthreads=workers)


def _public(x: np.ndarray, mult: np.ndarray, spec: np.ndarray, out: np.ndarray, workers: int) -> None:
    spec[...] = sfft.rfft2(x, workers=workers)
    spec *= mult
    out[...] = sfft.irfft2(spec, s=x.shape, workers=workers)


def _binding_works() -> bool:
    """The binding exists, takes these arguments and gives the public functions' result."""
    if _pocketfft is None:
        return False
    rng = np.random.default_rng(0)
    for dtype, ctype in ((np.float32, np.complex64), (np.float64, np.complex128)):
        x = rng.standard_normal((6, 5)).astype(dtype)
        mult = (rng.standard_normal((6, 3)) + 1j * rng.standard_normal((6, 3))).astype(ctype)
        ref = sfft.irfft2(sfft.rfft2(x) * mult, s=x.shape)
        out = np.empty_like(x)
        try:
            _buffered(x, mult, np.empty((6, 3), dtype=ctype), out, 1)
        except Exception:  # noqa: BLE001 - any failure of a private binding means: do not use it
            return False
        if not np.allclose(out, ref, rtol=0, atol=10 * np.finfo(dtype).eps * np.abs(ref).max()):
            return False
    return True


def _use_binding() -> bool:
    global BUFFERED
    if BUFFERED is None:
        BUFFERED = _binding_works()
    return BUFFERED


def inverse_into(spec: np.ndarray, out: np.ndarray, columns: int, workers: int = 1) -> None:
    """``out = irfft2(spec)`` over the last two axes (``irfft2``'s normalisation) of a stack of spectra
    ``spec`` (``(..., nx, ny // 2 + 1)``, complex, overwritten) whose columns from ``columns`` on are 0 (the
    pass along ``x`` skips them); ``out`` ``(..., nx, ny)`` real of the same precision, C-contiguous."""
    ny = out.shape[-1]
    ax = spec.ndim - 2
    if _use_binding():
        head = spec[..., :columns]
        _pocketfft.c2c(head, axes=(ax,), forward=False, inorm=2, out=head, nthreads=workers)
        _pocketfft.c2r(spec, axes=(ax + 1,), lastsize=ny, forward=False, inorm=2, out=out, nthreads=workers)
    else:
        out[...] = sfft.irfft2(spec, s=out.shape[-2:], axes=(ax, ax + 1), workers=workers)


def spectral_multiply(
    x: np.ndarray, mult: np.ndarray, spec: np.ndarray, out: np.ndarray, workers: int = 1
) -> None:
    """``out = irfft2(mult * rfft2(x))`` (any units: the multiplier's times ``x``'s) on ``workers`` threads.
    ``x`` and ``out`` real, C-contiguous, of one shape ``(nx, ny)`` and precision (float32 or float64);
    ``spec`` complex of that precision, ``(nx, ny // 2 + 1)``, overwritten; ``mult`` broadcast to
    ``spec``'s shape. ``x`` is left unchanged."""
    (_buffered if _use_binding() else _public)(x, mult, spec, out, workers)
