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
