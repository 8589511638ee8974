"""Run an elastowear sweep on a SLURM (or PBS) cluster with dask-jobqueue.

Run this on the login node. It starts a Dask scheduler in this process, submits ``--jobs`` batch jobs that
each start ``--cores`` single-threaded Dask workers which connect back to it, and runs
``elastowear sweep SWEEP.toml --scheduler ADDRESS --out DIR``: every case is computed on the compute nodes
and its files travel back here, where they are written under ``--out`` (the nodes need not share this
disk). Jobs that end (wall time, pre-emption) are replaced while the sweep runs, and their cases are run
again; after an interruption, the same command resumes (finished cases are not recomputed).

Needs ``pip install "elastowear[cluster]"`` (dask-jobqueue >= 0.8). Examples::

    python examples/cluster_slurm.py examples/sweep_fig6.toml --out runs/fig6 --jobs 4 --cores 16 \\
        --memory 32GB --walltime 02:00:00 --queue compute --account myproject
    python examples/cluster_slurm.py examples/sweep_fig6.toml --print-job-script
    python examples/cluster_slurm.py examples/sweep_fig6.toml --out runs/fig6 --system pbs --queue workq

Exit status: that of ``elastowear sweep`` (0 all cases finished, 1 a case or the cluster failed, 2 bad
input), 2 also when dask-jobqueue is not installed.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any

#: Environment of every worker: one kernel thread and one BLAS/OpenMP thread per case (each worker
#: process runs one case at a time; the node's cores are used by its worker processes).
WORKER_ENV = {"ELASTOWEAR_THREADS": "1", "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
              "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
#: The batch systems this script knows: name -> dask_jobqueue class name.
SYSTEMS = {"slurm": "SLURMCluster", "pbs": "PBSCluster"}


def build_parser() -> argparse.ArgumentParser:
    """Options of this script (the sweep's own options are those of ``elastowear sweep``)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("sweep", metavar="SWEEP.toml")
    p.add_argument("--out", metavar="DIR", help="output directory on this machine (default: runs/<sweep>)")
    p.add_argument("--system", choices=sorted(SYSTEMS), default="slurm", help="batch system (default slurm)")
    p.add_argument("--jobs", type=int, default=2, help="batch jobs kept running (default 2)")
    p.add_argument("--cores", type=int, default=8,
                   help="cores per job = worker processes per job (default 8)")
    p.add_argument("--memory", default="16GB", help="memory per job (default 16GB)")
    p.add_argument("--walltime", default="01:00:00", help="wall time per job (default 01:00:00)")
    p.add_argument("--queue", help="partition (SLURM) or queue (PBS)")
    p.add_argument("--account", help="account/project to charge")
    p.add_argument("--interface", help="network interface the workers reach the scheduler on (e.g. ib0)")
    p.add_argument("--local-directory", default="$TMPDIR",
                   help="node-local scratch for the workers (default $TMPDIR)")
    p.add_argument("--print-job-script", action="store_true", help="print the batch job script and stop")
    return p


def cluster_options(args: argparse.Namespace) -> dict[str, Any]:
    """Keyword arguments of the dask-jobqueue cluster: ``cores`` worker processes of one thread each per
    job, :data:`WORKER_ENV` exported in the job script before the workers start."""
    if args.jobs < 1 or args.cores < 1:
        raise SystemExit(f"--jobs {args.jobs} / --cores {args.cores}: allowed: integers >= 1")
    options: dict[str, Any] = {
        "cores": args.cores, "processes": args.cores, "memory": args.memory, "walltime": args.walltime,
        "local_directory": args.local_directory,
        "job_script_prologue": [f"export {k}={v}" for k, v in WORKER_ENV.items()],
    }
    for key in ("queue", "account", "interface"):
        if getattr(args, key):
            options[key] = getattr(args, key)
    return options


def main(argv: Sequence[str] | None = None) -> int:
    """Start the cluster, run the sweep on it, close it; returns the exit status."""
    args = build_parser().parse_args(argv)
    options = cluster_options(args)
    try:
        import dask_jobqueue  # type: ignore[import-not-found]
    except ImportError:
        print("cluster_slurm: dask-jobqueue is not installed; allowed: pip install \"elastowear[cluster]\"",
              file=sys.stderr)
        return 2
    from elastowear.sweep.run import main as sweep

    with getattr(dask_jobqueue, SYSTEMS[args.system])(**options) as cluster:
        if args.print_job_script:
            print(cluster.job_script())
            return 0
        cluster.adapt(minimum_jobs=args.jobs, maximum_jobs=args.jobs)  # ended jobs are replaced
        sweep_args = [args.sweep, "--scheduler", cluster.scheduler_address]
        return sweep([*sweep_args, "--out", args.out] if args.out else sweep_args)


if __name__ == "__main__":
    sys.exit(main())
