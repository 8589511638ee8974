"""The one place for thread counts: the worker threads of :mod:`scipy.fft` (operators, stress evaluation)
and the threads that run the compiled kernels (:func:`run_blocks`). ``ELASTOWEAR_THREADS`` (environment)
sets both, e.g. to 1 in each worker process of a Dask sweep so that processes do not oversubscribe the
cores; default: all CPUs. :func:`set_threads` changes them at run time (read them as ``parallel.THREADS``,
not by value).

The kernels are serial numba functions compiled with ``nogil=True``; :func:`run_blocks` runs their blocks on
a pool of Python threads. This replaces numba's ``parallel=True``/``prange``, whose parfor lowering costs
about a second of compilation per kernel (paid on every cold start) for at most the core count in speed."""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor, wait

THREADS: int = int(os.environ.get("ELASTOWEAR_THREADS", "0") or 0) or (os.cpu_count() or 1)
#: ``workers=`` of the scipy.fft calls (large transforms only: :func:`fft_workers`).
FFT_WORKERS: int = THREADS
#: Transforms with fewer elements than this run on one thread: pocketfft starts its worker threads per
#: call (about 0.5 ms) and splits a stack of small boxes no faster than one thread does (measured:
#: docs/performance.md, design decisions).
FFT_PARALLEL_MIN = 2**21
#: One two-dimensional transform of a height map (not a stack of boxes) runs on :data:`FFT_WORKERS` threads
#: from this many elements on (benchmarks/bench_surface_parts.py, transforms: at 1024^2 a product 1.6-1.7x
#: faster on two threads in either precision; at 512^2 double precision 1.7x faster, single the same).
MAP_FFT_PARALLEL_MIN = 2**18
#: Blocks per thread in :func:`run_blocks` (load balance between blocks of unequal cost).
BLOCKS_PER_THREAD = 4
#: Kernel calls of fewer element operations than this (the caller's ``cost``) run inline: handing blocks to
#: the pool and waiting for them costs about as much as 3e5 operations (measured: docs/performance.md,
#: design decisions).
PARALLEL_MIN_COST = 500_000

_pool: ThreadPoolExecutor | None = None
_pool_lock = threading.Lock()


def _executor() -> ThreadPoolExecutor:
    """The process's kernel thread pool (created on first use, shared by all callers: cases run in threads
    by a sweep share it, so kernel work never exceeds :data:`THREADS` threads)."""
    global _pool
    with _pool_lock:
        if _pool is None:
            _pool = ThreadPoolExecutor(max_workers=THREADS, thread_name_prefix="bem-kernel")
        return _pool


def _forget_pool() -> None:
    """In a forked child the parent's pool threads do not exist: start a new pool on first use."""
    global _pool, _pool_lock
    _pool, _pool_lock = None, threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_pool)


def set_threads(n: int) -> int:
    """Set :data:`THREADS` and :data:`FFT_WORKERS` of this process to ``n >= 1`` (e.g. 1 while a sweep runs
    cases in several threads, each then running its kernels inline); returns the previous value."""
    global THREADS, FFT_WORKERS, _pool
    if int(n) < 1:
        raise ValueError(f"threads = {n!r}: must be an integer >= 1")
    old = THREADS
    with _pool_lock:
        THREADS = FFT_WORKERS = int(n)
        if _pool is not None and _pool._max_workers < THREADS:
            _pool.shutdown(wait=False)
            _pool = None
    return old


def fft_workers(size: int) -> int:
    """``workers=`` for a scipy.fft transform of ``size`` elements: :data:`FFT_WORKERS` from
    :data:`FFT_PARALLEL_MIN` on, else 1."""
    return FFT_WORKERS if size >= FFT_PARALLEL_MIN else 1


def map_fft_workers(size: int) -> int:
    """``workers=`` for one two-dimensional transform of a map of ``size`` elements: :data:`FFT_WORKERS`
    from :data:`MAP_FFT_PARALLEL_MIN` on, else 1."""
    return FFT_WORKERS if size >= MAP_FFT_PARALLEL_MIN else 1


def run_blocks(kernel: Callable[..., None], n: int, *args: object, cost: int | None = None) -> None:
    """Call ``kernel(lo, hi, *args)`` on consecutive ranges ``[lo, hi)`` covering ``range(n)``, on
    :data:`THREADS` threads. ``kernel`` must release the GIL (numba ``nogil=True``) and write disjoint parts
    of its outputs for disjoint ranges. Serial (one call) with one thread, ``n <= 1`` or an estimated
    ``cost`` (element operations of the whole call) below :data:`PARALLEL_MIN_COST`; exceptions of any
    block are raised here. An exception here (Ctrl-C, SIGTERM) waits for the running blocks before it
    propagates: they write into ``args``, which must outlive them."""
    if THREADS == 1 or n <= 1 or (cost is not None and cost < PARALLEL_MIN_COST):
        kernel(0, n, *args)
        return
    nblk = min(n, THREADS * BLOCKS_PER_THREAD)
    edges = [n * k // nblk for k in range(nblk + 1)]
    futures = [_executor().submit(kernel, edges[k], edges[k + 1], *args) for k in range(nblk)]
    try:
        for f in futures:
            f.result()
    except BaseException:
        for f in futures:
            f.cancel()
        wait(futures)
        raise
