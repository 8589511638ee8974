"""The light part of ``elastowear sweep``: its options and the fork server of its local worker processes.

This module imports only the standard library and :mod:`elastowear.options`, so that the command line
can start the fork server first (:func:`prestart`, from :func:`elastowear.cli.main`), before it imports
numpy, pydantic or Dask itself. The server's imports and warm-up (:mod:`elastowear.sweep.warm`) then run
on another core while the command imports, validates the sweep and starts the scheduler. The sweep itself
runs in :mod:`elastowear.sweep.run`.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import multiprocessing
import os
from collections.abc import Sequence

from elastowear.options import OptionParser

#: Most local workers (and numba threads per worker) per core: beyond, a LocalCluster only thrashes.
MAX_PER_CORE = 4
#: How local worker processes start: forked by a fork server (:mod:`multiprocessing.forkserver`), a fresh
#: single-threaded interpreter that imports :data:`WORKER_PRELOAD` once, in parallel with the command's own
#: start-up (:func:`start_worker_server`); every worker then begins with those imports done. (Forking the
#: command itself is not safe: its Dask and progress threads may hold locks at the fork.)
WORKER_START_METHOD = "forkserver"
#: What the fork server imports before it forks a worker: :mod:`elastowear.sweep.warm` (with its
#: :data:`~elastowear.sweep.warm.WARM_ENV` set) imports what a case needs and loads its compiled kernels.
WORKER_PRELOAD = ("elastowear.sweep.warm",)
#: Environment of the fork server: one BLAS/OpenMP thread per worker, as Dask's nanny sets for the workers
#: it spawns (``distributed.nanny.pre-spawn-environ``; a forked worker's numpy is already loaded, so the
#: setting must precede the server's imports). Without it each worker's OpenBLAS runs (and spins) a thread
#: per core: measured 2.5x slower cases with two workers on 2 cores.
WORKER_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
#: The default local cluster: worker processes where the fork server exists (POSIX), else threads in
#: this process (spawned workers would each pay the whole start-up). ``python benchmarks/bench_sweep.py``.
FORK_WORKERS = WORKER_START_METHOD in multiprocessing.get_all_start_methods()


def build_parser() -> argparse.ArgumentParser:
    """Options of ``elastowear sweep``."""
    p = OptionParser(prog="elastowear sweep", description="Run a parameter study on Dask "
                                "(resumable: finished cases are not recomputed).")
    p.add_argument("sweep", metavar="SWEEP.toml", help="the sweep file")
    p.add_argument("--out", metavar="DIR", help="output directory (default: runs/<sweep file name>)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="use this Dask scheduler: tcp://HOST:PORT or tls://HOST:PORT")
    p.add_argument("--scheduler-file", metavar="PATH",
                   help="use the Dask scheduler that `dask scheduler --scheduler-file PATH` announced")
    p.add_argument("--shared-out", action="store_true",
                   help="the workers write the cases into --out themselves (a file system they share with "
                   "this machine); by default the results travel to this process, which writes them")
    p.add_argument("--workers", type=int, default=2, metavar="N",
                   help="cases at a time on the local cluster: worker processes, or threads with "
                   "--in-process (default 2)")
    local = p.add_mutually_exclusive_group()
    local.add_argument("--processes", dest="processes", action="store_true", default=FORK_WORKERS,
                       help="local cluster of worker processes started by a fork server (the default on "
                       "POSIX)")
    local.add_argument("--in-process", dest="processes", action="store_false",
                       help="local cluster of threads in this process (the default where there is no fork "
                       "server)")
    p.add_argument("--threads-per-worker", type=int, default=1, metavar="N",
                   help="kernel threads per case on the local cluster (default 1)")
    p.add_argument("--serial", action="store_true", help="run the cases in this process, without Dask")
    p.add_argument("--dry-run", action="store_true", help="validate and list the cases; compute nothing")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def count_error(args: argparse.Namespace) -> str | None:
    """The message for a ``--workers`` or ``--threads-per-worker`` outside [1, :data:`MAX_PER_CORE` x
    cores], or None."""
    most = MAX_PER_CORE * (os.cpu_count() or 1)
    for opt in ("workers", "threads_per_worker"):
        if not 1 <= getattr(args, opt) <= most:
            return (f"--{opt.replace('_', '-')} = {getattr(args, opt)}: allowed: an integer in [1, {most}] "
                    f"(at most {MAX_PER_CORE} per core of this machine)")
    return None


def uses_worker_server(args: argparse.Namespace) -> bool:
    """Whether these options run the cases on local worker processes (a fork server's)."""
    return FORK_WORKERS and args.processes and not (args.serial or args.scheduler or args.scheduler_file
                                                     or args.dry_run)


def start_worker_server(threads: int) -> None:
    """Start the fork server of local worker processes now (it imports and warms up,
    :data:`WORKER_PRELOAD`, in the background while this process goes on), with the environment of a
    worker of ``threads`` kernel threads (:data:`WORKER_ENV`: its numpy is imported there, before any
    worker exists); no-op where there is none or it runs already."""
    if not FORK_WORKERS:
        return
    from multiprocessing import forkserver

    from elastowear.sweep.warm import WARM_ENV

    env = {**WORKER_ENV, "ELASTOWEAR_THREADS": str(threads), "NUMBA_NUM_THREADS": str(threads), WARM_ENV: "1"}
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        forkserver.set_forkserver_preload(list(WORKER_PRELOAD))
        forkserver.ensure_running()
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def prestart(argv: Sequence[str]) -> None:
    """Start the fork server for ``elastowear sweep argv`` if these options will use one (valid options,
    local worker processes); otherwise do nothing (:func:`elastowear.sweep.run.main` reports bad options)."""
    try:  # silently: bad options and --help are main's to print
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            args = build_parser().parse_args(list(argv))
    except SystemExit:
        return
    if uses_worker_server(args) and count_error(args) is None:
        start_worker_server(args.threads_per_worker)
