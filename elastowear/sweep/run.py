"""``elastowear sweep SWEEP.toml [--scheduler ADDRESS] [--out DIR]``: parameter studies on Dask.

A sweep file names a base scene and varies any scene keys over lists or ranges::

    title = "Fig. 6 family"              # optional (default: the file name)
    base = "fig6_v3_c5"                  # a preset name, a scene TOML path (relative to this file) or a table
    mode = "grid"                        # "grid": every combination (last key fastest) | "zip": in lockstep

    [set]                                # optional: overrides applied to every case (dotted or nested keys)
    "mesh.cells" = 32

    [vary]                               # scene key -> list of values, or a range table
    "sliding.velocity" = [3.0, 10.0]
    "material.c" = [1.0, 5.0, 20.0, 50.0]
    # "wear.m" = { start = 0.3, stop = 3.0, num = 4, log = true }   (both ends included)

Keys and values follow ``--set`` (docs/scene-format.md): giving one side of an exclusive pair (e.g.
``material.c`` on a base with ``material.creep``) replaces the base's other side. Every case is resolved
and validated before anything is computed: any invalid case gives exit status 2 and a message naming
the case and the key (:mod:`elastowear.sweep.spec`). A case's title is "<sweep title>: <varied values>" unless
``title`` is set or varied.

Running. Each case has a stable id (a hash of its resolved scene, title excluded) and its own run
directory ``OUT/cases/<id>/`` written by :func:`elastowear.pipeline.run_scene`, which is all-or-nothing:
a case is finished iff its ``summary.json`` exists. Finished cases are skipped, so running the same command
again after an interruption (Ctrl-C, a killed job) resumes; stale partial directories of interrupted cases are
removed first. A case that raises records ``OUT/cases/<id>/error.json`` (type, message, traceback) and
the others go on; failed cases are tried again on the next run. The cases run on Dask ``distributed``. By
default (POSIX) on a ``LocalCluster`` of ``--workers`` (2) worker processes, one case at a time each, its
kernels and FFTs on ``--threads-per-worker`` (1) threads (:func:`bem._runtime.parallel.set_threads`). The
workers
come from multiprocessing's fork server, which the command line starts first, before its own imports
(:func:`elastowear.sweep.start.prestart`): a fresh interpreter that imports what a case needs and computes
one small case, loading the compiled kernels (:mod:`elastowear.sweep.warm`), once and in parallel with the
command, then forks each worker with all that done. The workers ignore SIGINT: Ctrl-C stops the command,
which closes the cluster (:func:`dask_setup`).
``--in-process`` runs the cluster's ``--workers`` task threads inside this process instead: nothing is
loaded twice, but the solver's Python parts (GMRES, active set) and the plots hold the GIL, so threads gain
less (``python benchmarks/bench_sweep.py``). ``--scheduler ADDRESS`` (tcp:// or tls://) or
``--scheduler-file PATH`` uses an existing cluster (:mod:`elastowear.sweep.cluster`; docs/sweeps.md).
On every Dask cluster each case is one task that returns its files' bytes, and this process writes them
under OUT as they arrive (:mod:`elastowear.sweep.transfer`), so the workers need no access to OUT; a task
that raises is run again (:data:`RETRIES`), and a case on a worker that dies is rescheduled by Dask.
``--shared-out`` lets the tasks write into OUT themselves instead (cases grouped by kernel, as below; OUT
must then be on a file system the workers share, under the same absolute path). A scheduler that does not
answer within :data:`elastowear.sweep.cluster.CONNECT_TIMEOUT` seconds or is lost mid-sweep ends the
command with exit status 1; the finished cases are kept. ``--serial`` runs in this process.

Kernels are reused across cases that share them: cases whose contact kernel key
(:func:`elastowear.sweep.spec.kernel_key`: lattice cell size, material, velocity) agrees are submitted one
after another (with ``--shared-out`` and ``--serial`` they form one task), so the in-process cache of
:mod:`bem.operator.influence` on each worker builds that kernel once for all of them; with ``--shared-out``,
when there are fewer tasks than worker slots the largest is split; tasks start longest first by an estimated
cost (:func:`elastowear.sweep.spec.plan_tasks`). The table and the family plots are written by this process
after the cluster is closed; while the cases run on worker processes (local or ``--scheduler``), a background
thread here warms pyarrow and matplotlib up (:func:`elastowear.sweep.table.warm_outputs`), so the outputs do
not pay their start-up, and the family plots are then shared with forked copies of this process, one per CPU
(:mod:`elastowear.runtime.forked`; ``--serial`` draws them here, one after another). A plot that fails is
reported (``sweep.json``: ``run.plot_errors``; stderr; exit status 1) and the other outputs are still written.

Outputs in OUT: ``sweep.csv`` (+ ``sweep.parquet`` if pyarrow is importable) and the family plots
(:mod:`elastowear.sweep.table`), ``sweep.json`` (the sweep; every case's id, values, status and run time; this
run's counts, time and failed plots), and ``cases/<id>/``. Exit status 0 when every case finished and every
plot was drawn, 1 when any case or plot failed (the table is still written), 2 on bad input, 130 on
interruption.
"""

from __future__ import annotations

import functools
import gc
import importlib
import itertools
import math
import os
import signal
import sys
import tempfile
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tqdm import tqdm

from bem._runtime import parallel
from elastowear.output.files import OutputError, OutputExistsError, remove_stale, write_json
from elastowear.pipeline import run_scene
from elastowear.runtime.forked import usable_cpus
from elastowear.scene import SceneError, load_scene
from elastowear.sweep import cluster, guard, transfer
from elastowear.sweep.cluster import SchedulerError
from elastowear.sweep.spec import Case, Sweep, describe, load_sweep, plan_tasks
from elastowear.sweep.start import (
    FORK_WORKERS,
    WORKER_START_METHOD,
    build_parser,
    count_error,
    start_worker_server,
    uses_worker_server,
)
from elastowear.sweep.table import CaseResult, read_result, warm_outputs, write_outputs
from elastowear.sweep.warm import SOLVER_MODULES

#: Times Dask runs a task again after it raised (a worker lost mid-task is rescheduled by Dask anyway,
#: up to ``distributed.scheduler.allowed-failures`` times).
RETRIES = 2


@dataclass
class SweepReport:
    """The outcome of :func:`run_sweep`: every case's result (sweep order), the ids computed by this run,
    the ids found finished, the output files, the plots that failed (``"<file>: <Type>: <message>"``),
    the run time and where the cases ran."""

    out: Path
    results: list[CaseResult]
    computed: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    files: list[str] = field(default_factory=list)
    plot_errors: list[str] = field(default_factory=list)
    seconds: float = 0.0
    executor: str = ""

    @property
    def failed(self) -> list[CaseResult]:
        """The cases that have no summary after this run."""
        return [r for r in self.results if r.status != "ok"]


# -- the worker side ------------------------------------------------------------------------------------
def _record_error(target: Path, case_id: str, exc: BaseException) -> str:
    """Write ``target/error.json`` for a failed case; returns ``"Type: message"``."""
    target.mkdir(parents=True, exist_ok=True)
    write_json(target / "error.json", {
        "id": case_id, "type": type(exc).__name__, "message": str(exc),
        "traceback": "".join(traceback.format_exception(exc)),
    }, "error")
    return f"{type(exc).__name__}: {exc}"


def run_case(case_id: str, scene_data: dict[str, Any], cases_dir: str | Path) -> dict[str, Any]:
    """Run one case into ``cases_dir/case_id`` unless it is finished; record any error.

    Returns ``{"id", "status": "computed" | "skipped" | "failed", "error", "seconds"}``.
    """
    target = Path(cases_dir) / case_id
    if (target / "summary.json").is_file():
        return {"id": case_id, "status": "skipped", "error": None, "seconds": 0.0}
    t0 = time.perf_counter()
    try:
        run_scene(load_scene(scene_data), target, force=True, progress=False)
    except Exception as exc:  # any failure of one case is recorded, the sweep goes on
        return {"id": case_id, "status": "failed", "error": _record_error(target, case_id, exc),
                "seconds": time.perf_counter() - t0}
    return {"id": case_id, "status": "computed", "error": None, "seconds": time.perf_counter() - t0}


def run_cases(cases: Sequence[tuple[str, dict[str, Any]]], cases_dir: str, threads: int | None = None
              ) -> list[dict[str, Any]]:
    """One task: run the cases in order in this process (they share a contact kernel, which
    :mod:`bem.operator.influence` then builds once), with ``threads`` kernel threads if given (a worker
    forked from
    the command inherits its thread count: :func:`dask_runner`). Returns the :func:`run_case` records."""
    guard.install()
    if threads is not None and threads != parallel.THREADS:
        parallel.set_threads(threads)
    records = [run_case(cid, data, cases_dir) for cid, data in cases]
    guard.check()
    return records


def _payload(task: Sequence[Case]) -> list[tuple[str, dict[str, Any]]]:
    return [(c.id, c.scene.to_dict(json_safe=True)) for c in task]


# -- runners: where the work runs ----------------------------------------------------------------------
Call = Callable[[], Any]


class SerialRunner:
    """Runs every call in this process, in order."""

    name = "serial"
    slots = 1
    threads = None

    def as_completed(self, fn: Callable[..., Any], calls: Sequence[tuple[Any, ...]]
                     ) -> Iterator[tuple[int, Call]]:
        """``(index, get)`` per call; ``get()`` runs it (and raises what it raises)."""
        for i, args in enumerate(calls):
            yield i, functools.partial(fn, *args)


class DaskRunner:
    """Runs calls as tasks on a Dask ``distributed`` client (``address``: the scheduler's, for messages)."""

    def __init__(self, client: Any, name: str, threads: int | None = None, address: str | None = None
                 ) -> None:
        self.client = client
        self.name = name
        self.threads = threads
        self.address = address or name

    @property
    def slots(self) -> int:
        """Worker threads of the cluster now (at least 1)."""
        return max(1, sum(self.client.nthreads().values()))

    def as_completed(self, fn: Callable[..., Any], calls: Sequence[tuple[Any, ...]]
                     ) -> Iterator[tuple[int, Call]]:
        """``(index, get)`` in order of completion; ``get()`` returns the result or raises the task's
        error (after :data:`RETRIES` retries), or :class:`SchedulerError` if the scheduler was lost.

        At most :meth:`window` tasks are submitted and not yet taken (a new one is submitted for each
        taken, in the order of ``calls``), and their results are fetched in the background as they finish
        (``as_completed(with_results=True)``): this process then never waits on a round trip for a
        result that is ready, and holds at most a window of results (a taken result's future is released,
        so its data leaves the cluster)."""
        from distributed import as_completed

        pending = iter(enumerate(calls))
        index: dict[str, int] = {}
        completed = as_completed(loop=self.client.loop, with_results=True, raise_errors=False)

        def submit(n: int) -> None:
            for i, args in itertools.islice(pending, n):
                try:
                    fut = self.client.submit(fn, *args, pure=False, retries=RETRIES)
                except Exception as exc:
                    self._raise_if_lost(exc)
                    raise
                index[fut.key] = i
                completed.add(fut)

        window = self.window()
        submit(window)
        for taken, (fut, value) in enumerate(completed, 1):
            finished = fut.status == "finished"
            got = _constant(value) if finished else functools.partial(self._result, fut)
            i = index.pop(fut.key)
            del fut, value
            if taken % WINDOW_REFRESH == 0:
                window = self.window()
            if finished:
                submit(window - len(index))
            yield i, got  # a failed task's get() raises SchedulerError if the scheduler was lost
            if not finished:
                submit(window - len(index))
            del got

    def window(self) -> int:
        """Tasks in flight at most: :data:`WINDOW_PER_SLOT` per worker thread of the cluster now, and at
        least :data:`WINDOW_MIN` (a cluster that is still starting its workers)."""
        return max(WINDOW_MIN, WINDOW_PER_SLOT * self.slots)

    def _result(self, fut: Any) -> Any:
        try:
            return fut.result()
        except Exception as exc:
            self._raise_if_lost(exc)
            raise

    def _raise_if_lost(self, exc: BaseException) -> None:
        if cluster.lost(self.client, exc):
            raise SchedulerError(f"--scheduler {self.address!r}: lost the connection to the scheduler "
                                 f"({type(exc).__name__}); the finished cases are kept: run the same command "
                                 "again, with a scheduler, to resume") from None


#: Tasks in flight (:meth:`DaskRunner.window`): per worker thread, at least, and how often (in taken
#: results) the cluster's worker threads are counted again (a cluster that grows gets a larger window).
WINDOW_PER_SLOT = 4
WINDOW_MIN = 32
WINDOW_REFRESH = 64


def _constant(value: Any) -> Call:
    return lambda: value


#: Dask settings of the local clusters: no statistical profiler (it is for the dashboard, which a local
#: sweep does not start; it samples every task thread's stack every 10 ms holding the GIL: measured about
#: half a core per worker, taken from the cases); a worker is sent a task only when it has a free thread
#: (worker saturation 1.0; Dask's default 1.1 sends a one-thread worker two, and the second then waits
#: there for the first to end while another worker may already be idle), so the tasks start in
#: submission order (longest first, :func:`elastowear.sweep.spec.plan_tasks`) on whichever worker is free;
#: the scheduler, which runs in this process, keeps its debugging logs of recent messages and transitions
#: short (Dask's default of 1000 entries per worker connection holds the last 1000 tasks' specs, each with
#: its scene: measured 9.8 MiB more resident memory after 2000 cases, growing with the finished cases).
LOCAL_CONFIG = {"distributed.worker.profile.enabled": False, "distributed.scheduler.worker-saturation": 1.0,
                "distributed.admin.low-level-log-length": 20}

def dask_setup(worker: Any) -> None:
    """Dask preload hook of local worker processes (:func:`dask_runner`): a worker ignores SIGINT. Ctrl-C
    reaches the terminal's whole process group; the command handles it (exit 130) and closes the cluster,
    which stops the workers, instead of each worker printing its own KeyboardInterrupt."""
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the worker process's main thread: leave it
        pass


@contextmanager
def dask_runner(scheduler: str | None, workers: int, threads: int, processes: bool = False
                ) -> Iterator[DaskRunner]:
    """A client of ``scheduler``, or of a new LocalCluster: with ``processes``, ``workers`` processes (one
    task slot each, ``threads`` kernel threads each) started by the fork server (:data:`FORK_WORKERS`;
    else spawned); else one in-process worker with ``workers`` task threads, this process's kernel threads set
    to ``threads`` meanwhile. Closed on exit."""
    import dask
    from distributed import Client, LocalCluster

    with ExitStack() as stack:
        if scheduler:
            client = stack.enter_context(cluster.connected(scheduler))
            yield DaskRunner(client, scheduler, address=scheduler)
            return
        if processes:
            method = WORKER_START_METHOD if FORK_WORKERS else "spawn"
            if FORK_WORKERS:
                start_worker_server(threads)
            stack.enter_context(dask.config.set({**LOCAL_CONFIG,
                                                 "distributed.worker.multiprocessing-method": method}))
            local = stack.enter_context(LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                preload=[__name__],
                env={"NUMBA_NUM_THREADS": str(threads), "ELASTOWEAR_THREADS": str(threads)}))
            how = "from a fork server" if FORK_WORKERS else "spawned"
            name = f"local cluster, {workers} worker processes x {threads} kernel thread(s), {how}"
            client = stack.enter_context(Client(local))
            yield DaskRunner(client, name, threads)
            return
        for module in SOLVER_MODULES:
            importlib.import_module(module)
        stack.callback(parallel.set_threads, parallel.set_threads(threads))
        stack.enter_context(dask.config.set(LOCAL_CONFIG))
        local = stack.enter_context(LocalCluster(
            n_workers=1, threads_per_worker=workers, processes=False, dashboard_address=None))
        name = f"local cluster in this process, {workers} task threads x {threads} kernel thread(s)"
        client = stack.enter_context(Client(local))
        yield DaskRunner(client, name)


def _run_tasks(runner: SerialRunner | DaskRunner, cases: list[Case], cases_dir: Path,
               done: Callable[[list[dict[str, Any]]], None], shared_out: bool = True) -> None:
    """Run ``cases`` grouped by kernel (:func:`plan_tasks`); ``done(records)`` after each task. Unless
    ``shared_out`` (or serial), the results travel to this process
    (:func:`elastowear.sweep.transfer.run_transferred`); else each
    task writes its cases into ``cases_dir`` itself, and a task that raises (a lost worker) fails its
    unfinished cases."""
    if isinstance(runner, DaskRunner) and not shared_out:
        transfer.run_transferred(runner, cases, cases_dir, done)
        return
    tasks = plan_tasks(cases, runner.slots)
    calls = [(_payload(t), str(cases_dir), runner.threads) for t in tasks]
    for i, get in runner.as_completed(run_cases, calls):
        try:
            records = get()
        except SchedulerError:
            raise
        except Exception as exc:  # the task itself was lost: record it on each unfinished case
            records = []
            for c in tasks[i]:
                if (cases_dir / c.id / "summary.json").is_file():
                    records.append({"id": c.id, "status": "computed", "error": None, "seconds": 0.0})
                else:
                    records.append({"id": c.id, "status": "failed", "seconds": 0.0,
                                    "error": _record_error(cases_dir / c.id, c.id, exc)})
        done(records)


@contextmanager
def _old_objects_frozen() -> Iterator[None]:
    """Within: the objects that exist now are left out of the garbage collector's passes (:func:`gc.freeze`,
    undone on exit). The plots make many short-lived objects, and every full pass also walked the
    ~10^5 objects of the modules and the Dask client: measured 0.21 s -> 0.03 s of collections while the
    Fig. 6 example's outputs were written."""
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()


def _start_warm_outputs() -> threading.Thread:
    """:func:`elastowear.sweep.table.warm_outputs` in a daemon thread, started now (an optimisation only: an
    error there is ignored, the plots are then drawn cold). Not for a process that forks while it runs: the
    local workers come from the fork server, a separate process (:mod:`elastowear.sweep.start`)."""
    def warm() -> None:
        try:
            warm_outputs()
        except Exception:
            pass

    thread = threading.Thread(target=warm, name="elastowear-warm-outputs", daemon=True)
    thread.start()
    return thread


# -- the sweep ------------------------------------------------------------------------------------------
def prepare_out(out: Path) -> tuple[Path, list[Path]]:
    """Create ``OUT/cases`` (refusing a non-empty OUT that is not a sweep output) and remove the partial
    directories that killed runs of cases left behind (:func:`elastowear.output.files.remove_stale`: only
    elastowear's own, of dead processes); returns the cases directory and the directories this call
    created (so that a sweep that fails before any case can remove them again)."""
    if out.exists() and not out.is_dir():
        raise OutputExistsError(f"--out {str(out)!r}: exists and is not a directory")
    ours = (out / "cases").is_dir() or (out / "sweep.json").exists()
    if out.is_dir() and any(out.iterdir()) and not ours:
        raise OutputExistsError(f"--out {str(out)!r}: a non-empty directory that is not a sweep output "
                                "(no cases/ or sweep.json); allowed: a new, empty or earlier sweep directory")
    cases_dir = out / "cases"
    created = [p for p in (cases_dir, *cases_dir.parents) if not p.exists()]
    try:
        cases_dir.mkdir(parents=True, exist_ok=True)
        remove_stale(cases_dir)
        probe = tempfile.mkdtemp(prefix=".write-probe-", dir=cases_dir)
        os.rmdir(probe)
    except OSError as exc:
        _remove_empty(created)
        raise OutputError(f"--out {str(out)!r}: cannot write a sweep there "
                          f"({exc.strerror or type(exc).__name__}: {exc.filename or cases_dir})") from None
    return cases_dir, created


def _remove_empty(created: Sequence[Path]) -> None:
    """Remove the directories of ``created`` (innermost first) that are still empty."""
    for p in created:
        try:
            p.rmdir()
        except OSError:
            break


def _json_safe(value: Any) -> Any:
    """Non-finite floats as strings ("inf"), for strict JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    return value


def run_sweep(sweep: Sweep, out_dir: str | Path, *, scheduler: str | None = None, workers: int = 2,
              threads: int = 1, serial: bool = False, processes: bool = FORK_WORKERS,
              progress: bool = True, shared_out: bool = False) -> SweepReport:
    """Run the unfinished cases of ``sweep`` into ``out_dir`` and write the table, plots and manifest.

    ``serial`` runs in this process; otherwise on Dask (``scheduler`` address, checked by
    :func:`elastowear.sweep.cluster.check_address`, or a local cluster, :func:`dask_runner`: with
    ``processes`` (default where fork is available) ``workers`` worker processes of ``threads`` kernel
    threads each, else ``workers`` task threads in this process). On Dask the results travel to this
    process, which writes them (:mod:`elastowear.sweep.transfer`), unless ``shared_out``: the workers then
    write the cases into ``out_dir``, which must be on a file system they share. Progress (cases
    completed) on stderr. Raises :class:`SchedulerError` if the scheduler does not answer or is lost.
    """
    t0 = time.perf_counter()
    guard.mark_client()
    out = Path(out_dir).absolute()
    if scheduler is not None:
        scheduler = cluster.check_address(scheduler)
    cases_dir, created = prepare_out(out)
    try:
        return _run_prepared(sweep, out, cases_dir, t0, scheduler, workers, threads, serial, processes,
                             progress, shared_out)
    except BaseException:
        _remove_empty(created)  # e.g. an unreachable scheduler: no empty cases/ left behind
        raise


def _run_prepared(sweep: Sweep, out: Path, cases_dir: Path, t0: float, scheduler: str | None, workers: int,
                  threads: int, serial: bool, processes: bool, progress: bool, shared_out: bool
                  ) -> SweepReport:
    """The body of :func:`run_sweep` once ``OUT/cases`` exists."""
    unique = {c.id: c for c in sweep.cases}
    pending = [c for c in unique.values() if not (cases_dir / c.id / "summary.json").is_file()]
    report = SweepReport(out=out, results=[])
    report.skipped = sorted(set(unique) - {c.id for c in pending})
    failed = 0

    def done(records: list[dict[str, Any]]) -> None:
        nonlocal failed
        for rec in records:
            if rec["status"] == "computed":
                report.computed.append(rec["id"])
            elif rec["status"] == "skipped":
                report.skipped.append(rec["id"])
            failed += rec["status"] == "failed"
        bar.set_postfix(failed=failed, refresh=False)
        bar.update(len(records))

    warming = None
    with ExitStack() as stack:
        runner: SerialRunner | DaskRunner = SerialRunner()
        if pending and not serial:
            if processes or scheduler:  # this process only waits for the workers: warm the outputs meanwhile
                importlib.import_module("distributed")  # first, so that no two threads import at once
                warming = _start_warm_outputs()
            runner = stack.enter_context(dask_runner(scheduler, workers, threads, processes))
        report.executor = runner.name if pending else "nothing to compute"
        with tqdm(total=len(pending), desc="sweep cases", unit="case", file=sys.stderr,
                  disable=not progress or not pending) as bar:
            _run_tasks(runner, pending, cases_dir, done, shared_out)
    # the cluster is closed (its processes end meanwhile); the outputs are written here, warm
    if warming is not None:
        warming.join()
    report.results = [read_result(c, cases_dir) for c in sweep.cases]
    with _old_objects_frozen():
        report.files, report.plot_errors = write_outputs(out, report.results, list(sweep.vary), sweep.title,
                                                         processes=1 if serial else usable_cpus())
    report.seconds = time.perf_counter() - t0
    manifest = {
        "sweep": _json_safe(sweep.spec()),
        "cases": [{"case": r.case.index, "id": r.case.id, "values": _json_safe(r.case.values),
                   "status": r.status, "error": r.error,
                   "seconds": (r.summary or {}).get("timing", {}).get("total")} for r in report.results],
        "run": {"executor": report.executor, "computed": len(report.computed), "skipped": len(report.skipped),
                "failed": len(report.failed), "seconds": report.seconds, "plot_errors": report.plot_errors},
        "files": [*report.files, "sweep.json"],
    }
    write_json(out / "sweep.json", manifest, "sweep")
    report.files.append("sweep.json")
    return report


# -- command line ---------------------------------------------------------------------------------------
def _err(msg: str) -> None:
    print(f"elastowear sweep: {msg}", file=sys.stderr)


def _dry_run(sweep: Sweep, out: Path) -> int:
    print(f"{sweep.title}: {len(sweep.cases)} cases ({sweep.mode} of {', '.join(sweep.vary) or 'nothing'}), "
          f"base {sweep.base_name}, output {out}/")
    states = {"ok": "finished", "failed": "failed", "missing": "pending"}
    for c in sweep.cases:
        state = states[read_result(c, out / "cases").status]
        print(f"  {c.index:4d}  {c.id}  {state:8s}  {describe(c.values)}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``elastowear sweep``; returns the exit status."""
    try:
        args = build_parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    except SystemExit as exc:
        return 0 if exc.code in (0, None) else 2
    try:
        bad = count_error(args)
        if bad:
            raise SceneError(bad)
        if uses_worker_server(args):  # (started already by the command line: elastowear.cli)
            start_worker_server(args.threads_per_worker)  # its imports overlap the validation below
        scheduler = cluster.scheduler_address(args.scheduler, args.scheduler_file)
        sweep = load_sweep(args.sweep)
        out = Path(args.out) if args.out else Path("runs") / Path(args.sweep).stem
        if args.dry_run:
            return _dry_run(sweep, out)
        report = run_sweep(sweep, out, scheduler=scheduler, workers=args.workers,
                           threads=args.threads_per_worker, serial=args.serial, processes=args.processes,
                           progress=not args.no_progress, shared_out=args.shared_out)
    except SceneError as exc:
        for line in str(exc).splitlines():
            _err(f"bad input: {line}")
        return 2
    except SchedulerError as exc:
        _err(str(exc))
        return 1
    except KeyboardInterrupt:
        _err("interrupted: finished cases are kept; run the same command again to resume")
        return 130
    n = len(sweep.cases)
    print(f"wrote {report.out}/ ({', '.join(report.files)})")
    print(f"  {n} cases: {len(report.computed)} computed, {len(report.skipped)} already finished, "
          f"{len(report.failed)} failed; {report.seconds:.1f} s ({report.executor})")
    for r in report.failed:
        _err(f"{r.case.label} [{r.case.id}] {r.status}: {r.error} (see {r.path}/error.json)")
    for line in report.plot_errors:
        _err(f"plot not written: {line}")
    return 1 if report.failed or report.plot_errors else 0
