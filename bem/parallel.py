"""The one place for thread counts: FFT worker threads of :mod:`scipy.fft` used by the operators and the
stress evaluation. ``ELASTOWEAR_THREADS`` (environment) sets them, e.g. to 1 in each worker process of a
Dask sweep so that processes do not oversubscribe the cores; default: all CPUs. Numba's threads follow
``NUMBA_NUM_THREADS`` as usual."""

from __future__ import annotations

import os

FFT_WORKERS: int = int(os.environ.get("ELASTOWEAR_THREADS", "0") or 0) or (os.cpu_count() or 1)
