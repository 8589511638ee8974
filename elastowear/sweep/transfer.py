"""Sweep cases whose results travel to the client: computed on a worker, written by the client.

A worker needs no access to the client's ``--out``. :func:`compute_case` (a Dask task, one per case)
computes the case with :func:`elastowear.pipeline.run_scene` into a scratch directory of the worker's own
(:func:`tempfile.mkdtemp`, the worker's ``TMPDIR``; removed before the task returns), reads the files back
and returns them as bytes through Dask's result path, or returns the error of a case that raised (type,
message, traceback) to be recorded on the client. The client writes each result as it arrives
(:func:`write_case`): the files into a fresh run directory ``OUT/cases/<id>/``, atomically (the
all-or-nothing :class:`elastowear.output.files.RunDirectory`: a case is finished iff its ``summary.json``
exists), or the error as ``OUT/cases/<id>/error.json``. So the files are those a run on the client would
write, byte for byte (the same writer wrote them), resume works as for any sweep, and the client keeps no
result once it is written: it holds at most a window of results fetched and not yet handed on
(:meth:`elastowear.sweep.run.DaskRunner.as_completed`) and twice :data:`WRITER_THREADS` being written
(:class:`CaseWriter`), whatever the number of cases.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
import traceback
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

from bem._runtime import parallel
from elastowear.output.files import RunDirectory, write_json
from elastowear.pipeline import run_scene
from elastowear.scene import load_scene
from elastowear.sweep import guard
from elastowear.sweep.cluster import SchedulerError
from elastowear.sweep.spec import Case, plan_tasks

#: A case's result as it travels: ``{"id", "status": "computed" | "failed", "files": [(name, bytes)] (in
#: the order written, ``summary.json`` last) or None, "error": {"type", "message", "traceback"} or None,
#: "seconds"}``.
CaseFiles = dict[str, Any]


def compute_case(case_id: str, scene_data: dict[str, Any], threads: int | None = None) -> CaseFiles:
    """Compute one case on this worker and return its files (:data:`CaseFiles`); nothing is written
    outside a scratch directory of this process, which is removed. A case that raises returns its error
    (the sweep goes on); ``threads``: kernel threads, if given (:func:`bem._runtime.parallel.set_threads`).
    Raises :class:`elastowear.sweep.guard.ForbiddenPathError` if the task used a path under the client's
    output directory (:mod:`elastowear.sweep.guard`)."""
    guard.install()
    if threads is not None and threads != parallel.THREADS:
        parallel.set_threads(threads)
    t0 = time.perf_counter()
    scratch = tempfile.mkdtemp(prefix=f"elastowear-case-{case_id}-")
    try:
        target = Path(scratch) / case_id
        summary = run_scene(load_scene(scene_data), target, force=True, progress=False)
        files = [(name, (target / name).read_bytes()) for name in summary["files"]]
        record: CaseFiles = {"id": case_id, "status": "computed", "files": files, "error": None}
    except Exception as exc:  # one case's failure is recorded by the client, the sweep goes on
        record = {"id": case_id, "status": "failed", "files": None,
                  "error": {"type": type(exc).__name__, "message": str(exc),
                            "traceback": "".join(traceback.format_exception(exc))}}
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    guard.check()
    record["seconds"] = time.perf_counter() - t0
    return record


def _write_synced(path: Path, data: bytes) -> None:
    """Write ``data`` to the new file ``path`` and fsync it (its directory is renamed into place later)."""
    with open(path, "xb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())


def _plain_name(case_id: str, name: Any) -> str:
    """``name`` if it is a plain file name (what a run directory holds), else ValueError naming it."""
    if not isinstance(name, str) or not name or name in (".", "..") or os.sep in name or (
            os.altsep and os.altsep in name):
        raise ValueError(f"case {case_id}: a worker returned the file name {name!r}; allowed: a plain file "
                         "name inside the case directory")
    return name


def record_error(target: Path, case_id: str, error: dict[str, str]) -> str:
    """Write ``target/error.json`` (``{id, type, message, traceback}``); returns ``"Type: message"``."""
    target.mkdir(parents=True, exist_ok=True)
    write_json(target / "error.json", {"id": case_id, **error}, "error")
    return f"{error['type']}: {error['message']}"


def error_of(exc: BaseException) -> dict[str, str]:
    """The error record of an exception (for a task that was lost or raised as a whole)."""
    return {"type": type(exc).__name__, "message": str(exc),
            "traceback": "".join(traceback.format_exception(exc))}


def write_case(cases_dir: Path, record: CaseFiles) -> dict[str, Any]:
    """Write one result that came from a worker into ``cases_dir/<id>/``: the files atomically (a run
    directory replaced at once, so an earlier ``error.json`` goes), or ``error.json`` for a failed case.
    Returns the run record ``{"id", "status", "error", "seconds"}`` (as
    :func:`elastowear.sweep.run.run_case`); the bytes are not kept."""
    case_id = record["id"]
    target = cases_dir / case_id
    if record["status"] != "computed":
        return {"id": case_id, "status": "failed", "seconds": record["seconds"],
                "error": record_error(target, case_id, record["error"])}
    files = record["files"]
    if not files or files[-1][0] != "summary.json":
        raise ValueError(f"case {case_id}: a worker returned {[n for n, _ in files or []]}; allowed: the "
                         "files of a run, summary.json last")
    with RunDirectory(target, force=True) as rd:
        for name, data in files:
            _write_synced(rd.path / _plain_name(case_id, name), data)
        rd.commit()
    return {"id": case_id, "status": "computed", "error": None, "seconds": record["seconds"]}


#: Threads that write results (:class:`CaseWriter`). A write waits mostly in ``fsync``, which releases
#: the GIL, and concurrent fsyncs share the file system's journal commits: measured on this project's
#: machine, 4-file cases 28 ms each with one thread, 4.4 ms with 4, 2.8 ms with 8 (and with 16).
WRITER_THREADS = 8


class CaseWriter:
    """Writes the results that arrive from the workers (:func:`write_case`) in :data:`WRITER_THREADS`
    threads, holding at most twice that many results: :meth:`put` waits while more are pending.

    ``with CaseWriter(cases_dir) as w:`` then ``w.put(record)`` (returns the run records of the writes that
    have finished meanwhile) and at the end ``w.drain()`` (the rest). An error of a write is raised by
    the ``put``/``drain`` that collects it; on leaving, the writes under way are finished."""

    def __init__(self, cases_dir: Path, threads: int = WRITER_THREADS) -> None:
        self.cases_dir = cases_dir
        self.threads = threads
        self.pool = ThreadPoolExecutor(threads, thread_name_prefix="elastowear-write")
        self.pending: deque[Future[dict[str, Any]]] = deque()

    def __enter__(self) -> CaseWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.pool.shutdown(wait=True)

    def put(self, record: CaseFiles) -> list[dict[str, Any]]:
        """Queue ``record`` for writing; the records of the writes finished so far (in order)."""
        self.pending.append(self.pool.submit(write_case, self.cases_dir, record))
        finished = []
        while self.pending and (len(self.pending) > 2 * self.threads or self.pending[0].done()):
            finished.append(self.pending.popleft().result())
        return finished

    def drain(self) -> list[dict[str, Any]]:
        """Wait for every queued write; their records."""
        finished = [f.result() for f in self.pending]
        self.pending.clear()
        return finished


def run_transferred(runner: Any, cases: list[Case], cases_dir: Path,
                    done: Callable[[list[dict[str, Any]]], None]) -> None:
    """Run ``cases`` on ``runner`` (a :class:`elastowear.sweep.run.DaskRunner`) as one task each
    (:func:`compute_case`), in the order of :func:`elastowear.sweep.spec.plan_tasks` (cases sharing a kernel
    one after another, so that a worker's kernel cache serves them), and write each result here as it
    arrives (:class:`CaseWriter`); ``done(records)`` as writes finish. A task that raised on every try
    fails its case; :class:`SchedulerError` (a lost scheduler) ends the run."""
    order = [c for t in plan_tasks(cases, runner.slots) for c in t]
    calls = [(c.id, c.scene.to_dict(json_safe=True), runner.threads) for c in order]
    with CaseWriter(cases_dir) as writer:
        for i, get in runner.as_completed(compute_case, calls):
            try:
                record = get()
            except SchedulerError:
                raise
            except Exception as exc:  # the task itself failed (each time): record it on its case
                cid = order[i].id
                done([{"id": cid, "status": "failed", "seconds": 0.0,
                       "error": record_error(cases_dir / cid, cid, error_of(exc))}])
                continue
            finished = writer.put(record)
            del record
            if finished:
                done(finished)
        done(writer.drain())
