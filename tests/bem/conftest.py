"""Fixtures of the boundary-element tests."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest


def _rough(n: int, seed: int, hurst: float = 0.8, rms: float = 0.01) -> np.ndarray:
    """Self-affine periodic map by Fourier synthesis: |h(q)| ~ q^(-1-H) between q = 1 and n/4 (per cell),
    scaled to the rms height ``rms`` (length units of the map)."""
    rng = np.random.default_rng(seed)
    q = np.fft.fftfreq(n) * n
    Q = np.hypot(q[:, None], q[None, :])
    amp = np.where((Q >= 1) & (Q <= n / 4), np.maximum(Q, 1) ** (-1 - hurst), 0.0)
    h = np.fft.ifft2(amp * np.exp(2j * np.pi * rng.random((n, n)))).real
    return rms * h / h.std()


@pytest.fixture(scope="session")
def rough_map() -> Callable[..., np.ndarray]:
    """``rough_map(n, seed, hurst=0.8, rms=0.01)``: an n x n periodic self-affine height map."""
    return _rough


def _direct_periodic_stress(p: np.ndarray, d: float, nu: float, z: float) -> np.ndarray:
    """The periodic stress (nx, ny, 6) at depth z written out directly (module docstring of
    bem.surface.stress): every mode with |k| z <= 23 and all its aliases 0 < max(|m|, |n|) <= R (half weights
    on ring R), all six components, numpy irfft2; the fast path's rings, decay cut, alias sum and deviatoric
    fields must reproduce it."""
    from bem.surface.alias import ALIAS_DECAY, alias_rings

    nx, ny = p.shape
    kx = 2.0 * np.pi * np.fft.fftfreq(nx, d)[:, None]
    ky = 2.0 * np.pi * np.fft.rfftfreq(ny, d)[None, :]
    R, g = alias_rings(z, d), 2.0 * np.pi / d
    acc = np.zeros((6,) + np.broadcast_shapes(kx.shape, ky.shape), dtype=complex)
    for m in range(-R, R + 1):
        for n in range(-R, R + 1):
            qx, qy = kx + g * m, ky + g * n
            Q = np.hypot(qx, qy)
            w = np.sinc(qx * d / (2 * np.pi)) * np.sinc(qy * d / (2 * np.pi))
            w = w * (0.5 if R and abs(m) == R else 1.0) * (0.5 if R and abs(n) == R else 1.0)
            if m == 0 and n == 0:
                w = np.where(Q * z <= ALIAS_DECAY, w, 0.0)
            Qs = np.where(Q == 0.0, 1.0, Q)
            cx, cy, e = qx / Qs, qy / Qs, np.exp(-Q * z)
            sxp, syp, tau = -w * (1 - Q * z) * e, -2 * nu * w * e, 1j * w * Q * z * e
            mode = [sxp * cx**2 + syp * cy**2, sxp * cy**2 + syp * cx**2, -w * (1 + Q * z) * e,
                    (sxp - syp) * cx * cy, tau * cy, tau * cx]
            mean = [-w * nu / (1 - nu), -w * nu / (1 - nu), -w, 0 * w, 0 * w, 0 * w]
            for c in range(6):
                acc[c] += np.where(Q == 0.0, mean[c], mode[c])
    s = np.fft.irfft2(acc * np.fft.rfft2(p)[None], s=p.shape, axes=(1, 2))
    return np.moveaxis(s, 0, -1)


@pytest.fixture(scope="session")
def direct_periodic_stress() -> Callable[..., np.ndarray]:
    """``direct_periodic_stress(p, d, nu, z)``: the periodic stress (nx, ny, 6) of the pixel pressure ``p``
    at depth ``z``, every mode and alias summed in numpy."""
    return _direct_periodic_stress
