"""Timing, memory and error measurement shared by ``elastowear bench`` and the scripts in ``benchmarks/``.

* :func:`timed`: median wall-clock time of repeated calls (s) and the peak traced allocation (MB) of one
  call (``tracemalloc``: Python and NumPy allocations; numba/FFT work arrays allocated by NumPy included).
* :func:`hertz_grid`: the elastic Hertz benchmark problem every open solver shares -- one sphere, square
  region of side 6a with N x N cells, piecewise-constant pressure, Love coefficients, zero padding.
* :func:`pressure_l2`: relative L2 error of a pressure patch against the Hertz pressure at the cell centres.
"""

from __future__ import annotations

import time
import tracemalloc
from collections.abc import Callable
from typing import Any

import numpy as np

from bem.grid import PressurePatch
from bem.reference.hertz import Hertz


def timed(fn: Callable[[], Any], repeat: int = 3, memory: bool = True) -> tuple[float, float, Any]:
    """``(median seconds, peak traced MB of the first call or NaN, last result)`` of ``repeat`` calls."""
    times, out, peak = [], None, float("nan")
    for k in range(max(1, repeat)):
        if memory and k == 0:
            tracemalloc.start()
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
        if memory and k == 0:
            peak = tracemalloc.get_traced_memory()[1] / 2**20
            tracemalloc.stop()
    return float(np.median(times)), peak, out


def hertz_grid(n: int, hz: Hertz) -> dict[str, float]:
    """``solve_contact`` keyword arguments for the side-6a, N x N Hertz problem of the load ``hz.P``:
    ``cells`` across the contact diameter (N/3) and the region ``half_width`` 3a."""
    return {"cells": n / 3.0, "half_width": 3.0 * hz.a * (1 + 1e-9)}


def pressure_l2(patch: PressurePatch, hz: Hertz, centre: tuple[float, float] = (0.0, 0.0)) -> float:
    """Relative L2 error ``||p - p_Hertz|| / ||p_Hertz||`` over the patch's cell centres."""
    X, Y = np.meshgrid(patch.x - centre[0], patch.y - centre[1], indexing="ij")
    exact = hz.pressure(np.hypot(X, Y))
    return float(np.sqrt(((patch.p - exact) ** 2).sum() / (exact**2).sum()))
