"""Sweep benchmark: the 8-case Fig. 6 example and a 32-case extension, run serially, on a fresh local
cluster (worker processes from a fork server, the default, and threads in the command's process) and on
an already-running cluster.

Usage: ``python benchmarks/bench_sweep.py [--sweep FILE.toml] [--repeat N] [--cases 8 32 overhead]
[--out FILE.md]``
(default sweep: ``examples/sweep_fig6.toml``, V' in {3, 10} x c in {1, 5, 20, 50}, computing contact,
stress profile and wear; the 32-case sweep takes its base and ``[set]`` with V' in {3, 5, 7, 10} x c in
{1, 2, 5, 10, 15, 20, 35, 50}). Target (docs/performance.md, "Sweeps"): a fresh cluster, start-up
included, <= 0.7 x the serial wall time on 2 cores for the 8-case example.

Every mode is the user's command, timed from the outside in a fresh process and a fresh output directory
(so every case is computed; imports, numba cache loads and kernel builds included):

* serial: ``elastowear sweep FILE --serial`` (one process, kernels on all CPUs);
* fresh cluster, processes: ``elastowear sweep FILE`` (the default: 2 worker processes forked by a fork
  server that the command starts first and that imports what a case needs and loads its compiled
  kernels while the command imports and validates the sweep, 1 kernel thread each; start-up and
  shut-down included);
* fresh cluster, threads: ``elastowear sweep FILE --in-process`` (a LocalCluster inside the command's
  process, 2 task threads, each case's kernels and FFTs on 1 thread; start-up and shut-down included);
* serial, 1 kernel thread: ``ELASTOWEAR_THREADS=1 elastowear sweep FILE --serial`` (a reference: how much
  the serial command's second kernel thread gains on these small cases);
* running cluster: ``elastowear sweep FILE --scheduler ADDR`` on a 2-process LocalCluster the benchmark
  started and warmed with two cases at another resolution (imports and numba loads done, none of the timed
  kernels cached; a fresh cluster per run): what a kept-up cluster costs per sweep.

The client's overhead per case (``--cases overhead``; :func:`_client_overhead`): a 2000-case sweep of
8-cell contact-only cases on the default local cluster (2 worker processes), run in this process through
:func:`elastowear.sweep.run.run_sweep`, with each case's client-side steps timed: its submission
(``Client.submit``), the transfer of its result (``Future.result`` of a finished task), the atomic write of
its files (:func:`elastowear.sweep.transfer.write_case`), and its share of the table and manifest (reading
every case back and writing ``sweep.csv``/``sweep.parquet``, divided by the cases). Target: median <=
30 ms per case, and the client's resident memory flat in the finished cases (its growth per 1000 cases
by a least-squares fit over samples every 100 cases, after the first 200). The 2000-case row substitutes a
trivial case function for :func:`elastowear.sweep.transfer.compute_case` (it returns the files of one real
case, computed once) through the same submission and result path, so that 2000 solves on two busy cores
do not dominate; the 100-case row runs the real solves.

The benchmark pins itself (and so the commands) to 2 CPUs when more are available. A warm-up run of two
cases first fills the numba cache (after a source edit numba recompiles on first use). Medians are
reported, with the CPU time of each command. The machine may be shared: compare ratios, and look at the
load. The commands run in the temporary directory, so ``PYTHONPATH=SNAPSHOT`` (a copy of the packages)
benchmarks that copy, with its own numba cache, while the working tree is being edited.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import tomllib
from pathlib import Path

import tomli_w
from report import emit

ROOT = Path(__file__).resolve().parents[1]
TARGET = 0.7
#: Resolution of the warm-up cases on the existing cluster (other kernels than the timed cases).
WARM_CELLS = 40
#: Seconds between two samples of the other processes' CPU time (:func:`_others_cpu`).
SAMPLE = 0.5
#: One run: wall (s), CPU (s), 1-minute load average at the start, cores used by other processes.
Run = tuple[float, float, float, float]


def _pin_two_cpus() -> str:
    """Restrict this process (and its children) to two CPUs if possible; describe the result."""
    if not hasattr(os, "sched_setaffinity"):
        return f"{os.cpu_count()} CPUs (affinity not settable)"
    cpus = sorted(os.sched_getaffinity(0))
    if len(cpus) > 2:
        os.sched_setaffinity(0, cpus[:2])
    return f"CPUs {sorted(os.sched_getaffinity(0))} of {os.cpu_count()}"


#: The 32-case sweep: the example's base and [set], varied over 4 velocities x 8 values of c (the
#: example's range: at V' = 1, c = 100 the contact iteration does not settle).
VARY_32 = {"sliding.velocity": [3.0, 5.0, 7.0, 10.0],
           "material.c": [1.0, 2.0, 5.0, 10.0, 15.0, 20.0, 35.0, 50.0]}


def _variants(sweep: Path, tmp: Path) -> dict[str, Path]:
    """``8 cases``: the file as given; ``32 cases``: the same base and ``[set]`` with :data:`VARY_32`."""
    data = tomllib.loads(sweep.read_text(encoding="utf-8"))
    if isinstance(data.get("base"), str) and (sweep.parent / data["base"]).is_file():
        data["base"] = str((sweep.parent / data["base"]).resolve())  # the copy lives elsewhere
    data["mode"] = "grid"
    data["vary"] = VARY_32
    big = tmp / f"{sweep.stem}_32.toml"
    big.write_text(tomli_w.dumps(data), encoding="utf-8")
    return {"8 cases": sweep, "32 cases": big}


def _warm_up(sweep: Path, tmp: Path) -> float:
    """Run the first and the last case of the sweep once, untimed in the table: numba compiles (and caches)
    any function whose cache a source edit invalidated, so no timed run pays for compilation."""
    data = tomllib.loads(sweep.read_text(encoding="utf-8"))
    if isinstance(data.get("base"), str) and (sweep.parent / data["base"]).is_file():
        data["base"] = str((sweep.parent / data["base"]).resolve())
    data["mode"] = "zip"
    data["vary"] = {k: [v[0], v[-1]] for k, v in _flat_vary(data.get("vary", {})).items()}
    warm = tmp / "warm_up.toml"
    warm.write_text(tomli_w.dumps(data), encoding="utf-8")
    data.setdefault("set", {})["mesh.cells"] = WARM_CELLS
    (tmp / "warm_cluster.toml").write_text(tomli_w.dumps(data), encoding="utf-8")
    return _run(warm, tmp / "warm-up", ["--serial"])[0]


def _on_warm_cluster(sweep: Path, out: Path) -> Run:
    """Time the sweep on an existing cluster (``--scheduler``) whose 2 workers have already run the warm-up
    cases at another resolution (imports and numba loads done; none of the timed kernels cached). CPU: the
    client command only."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                      env={"NUMBA_NUM_THREADS": "1", "ELASTOWEAR_THREADS": "1"}) as cluster:
        extra = ["--scheduler", cluster.scheduler_address]
        _run(out.parent / "warm_cluster.toml", out.with_name(out.name + "-warm-up"), extra=extra)
        return _run(sweep, out, extra=extra)


def _flat_vary(vary: dict, prefix: str = "") -> dict[str, list]:
    """``[vary]`` with nested tables flattened to dotted keys (lists only: ranges are not expected here)."""
    out: dict[str, list] = {}
    for k, v in vary.items():
        if isinstance(v, dict):
            out.update(_flat_vary(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _others_cpu(stop: threading.Event, total: list[float]) -> None:
    """Until ``stop``: add to ``total[0]`` the CPU seconds (user + system) that processes outside this
    benchmark's process tree use, sampled every :data:`SAMPLE` s (other users of the shared cores)."""
    import psutil

    me, last = psutil.Process(), {}
    while True:
        ours = {me.pid, *(c.pid for c in me.children(recursive=True))}
        for p in psutil.process_iter(["cpu_times"]):
            times = p.info["cpu_times"]
            if p.pid in ours or times is None:
                continue
            used = times.user + times.system
            total[0] += max(0.0, used - last.get(p.pid, used))
            last[p.pid] = used
        if stop.wait(SAMPLE):
            return


def _run(sweep: Path, out: Path, extra: list[str], env: dict[str, str] | None = None) -> Run:
    """Wall time, CPU time (user + system, all descendant processes), the 1-minute load average at the
    start and the CPU cores other processes used meanwhile (:func:`_others_cpu`, averaged over the run) of
    one ``elastowear sweep`` command with options ``extra`` and environment variables ``env`` (it must
    succeed)."""
    cmd = [sys.executable, "-m", "elastowear", "sweep", str(sweep), "--out", str(out), "--no-progress",
           *extra]
    load = os.getloadavg()[0]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    stop, others = threading.Event(), [0.0]
    sampler = threading.Thread(target=_others_cpu, args=(stop, others), daemon=True)
    sampler.start()
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=out.parent,
                          env={**os.environ, **(env or {})})
    wall = time.perf_counter() - t0
    stop.set()
    sampler.join()
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr}")
    return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime), load, others[0] / wall


def _runs(runs: list[Run]) -> str:
    return ", ".join(f"{w:.1f} / {c:.1f} @ {ld:.1f}, {o:.2f}" for w, c, ld, o in runs)


def _case_seconds(out: Path) -> dict[int, tuple[str, float]]:
    """case -> (varied values, run time) from ``sweep.json``."""
    cases = json.loads((out / "sweep.json").read_text())["cases"]
    return {c["case"]: (", ".join(f"{k} = {v:g}" for k, v in c["values"].items()), c["seconds"])
            for c in cases}


def _cell(runs: list[Run], serial: list[Run], target: bool = True) -> str:
    """``median (runs) | **ratio** PASS/FAIL, pairs ...`` for one Dask mode (``target``), else ``median
    (runs) | ratio``: the ratio of the medians to the serial median, then each run's ratio to the serial
    run of the same repeat (measured minutes apart, the pairs share the machine's state)."""
    wall = statistics.median(r[0] for r in runs)
    ratio = wall / statistics.median(r[0] for r in serial)
    pairs = ", ".join(f"{r[0] / s[0]:.2f}" for r, s in zip(runs, serial, strict=True))
    if not target:
        return f"{wall:.1f} ({_runs(runs)}) | {ratio:.2f}"
    verdict = "PASS" if ratio <= TARGET else "FAIL"
    return f"{wall:.1f} ({_runs(runs)}) | **{ratio:.2f}** {verdict}, pairs {pairs}"


MODES = ("serial", "processes", "threads", "warm", "serial1")
OPTIONS = {"serial": ["--serial"], "processes": [], "threads": ["--in-process"], "serial1": ["--serial"]}
#: Environment of a mode: ``serial1`` is the serial command with one kernel thread (a reference: the
#: kernels and FFTs of these small cases gain little from a second thread).
ENV = {"serial1": {"ELASTOWEAR_THREADS": "1"}}
HEADER = ("| sweep | serial wall (s) | fresh cluster, processes (default) (s) | ratio "
          "| fresh cluster, threads (s) | ratio | running cluster (s) | ratio "
          "| serial, 1 kernel thread (s) | ratio |")
EXPLAIN = (
    "serial: `elastowear sweep FILE --serial`; fresh cluster, processes: `elastowear sweep FILE` (the "
    "default, 2 worker processes from a fork server x 1 kernel thread); fresh cluster, threads: "
    "`elastowear sweep FILE --in-process` (2 task threads x 1 kernel thread in the command's process); "
    "both with start-up and shut-down; running cluster: `elastowear sweep FILE --scheduler ADDR` on 2 "
    "worker processes "
    f"that have run two warm-up cases at mesh.cells = {WARM_CELLS}. Wall times of the whole commands; in "
    "brackets wall / CPU @ load, others per run (CPU = user + system of the command and its child "
    "processes: for the running cluster the client only, for fresh processes without the fork server and "
    "its workers, which are not the command's children; load = 1-minute load average when the run "
    "started; others = CPU cores that processes outside the benchmark used during the run, averaged: "
    "a run with others well above 0 was measured on a shared machine). "
    "serial, 1 kernel thread: `ELASTOWEAR_THREADS=1 elastowear sweep FILE --serial`, a reference for the "
    "serial time (ratio to the serial column; no target).")
PER_CASE = ("Per-case run time (s), {variant}, first runs (from sweep.json; the first cases in a process "
            "pay imports and numba cache loads):")


#: Client-overhead rows: (label, cases, trivial case function).
OVERHEAD_ROWS = (("2000 cases, trivial case function", 2000, True),
                 ("100 cases, real 8-cell solves", 100, False))
#: Target of the client's median overhead per case (ms).
OVERHEAD_TARGET_MS = 30.0
OVERHEAD_EXPLAIN = (
    'Client overhead per case on the default local cluster (2 worker processes, its scheduler in the '
    "client's process), milliseconds: per case, the client's main thread pays its submission "
    '(`Client.submit`), taking its result (fetched in the background as the task finished: '
    "`as_completed(with_results=True)` on the client's I/O thread) and the hand-off of its files to the "
    'writer threads (`CaseWriter.put`, which waits while twice `WRITER_THREADS` writes are pending), plus'
    ' its share of the table (every case read back, `sweep.csv`/`sweep.parquet` written). Then the CPU '
    "time of the client's whole process (all its threads: the I/O thread that fetches the results, the "
    "writer threads, the main thread and the local cluster's scheduler) from the first submission to the "
    "last write, over the cases; with the trivial case function an upper bound of the client's cost per "
    "case, judged against the same target. Then the main thread's median wait for the next result (idle: "
    "the workers, the scheduler and the I/O thread at work), the median latency of one case's atomic "
    'write in a writer thread (fsynced files, the directory renamed into place), and the pace: first '
    "submission to last write over the cases (wall time: on a shared machine mostly the other processes' "
    "load). Last, the client's resident memory while cases finish.")
#: Resident memory of the client is sampled every this many written cases.
RSS_EVERY = 100
#: The cheap case of the overhead rows: one asperity, 8 cells, contact only.
OVERHEAD_BASE = {
    "title": "overhead", "material": {"nu": 0.47, "E_long": 2.94, "c": 5.0, "lambdas": [0.3]},
    "asperities": {"radius": 1.0, "count": 1}, "sliding": {"load": 0.04, "velocity": 1.0},
    "mesh": {"cells": 8}, "output": {"want": ["contact"]},
}
#: The files of one real case, returned by :func:`_trivial_case` (set by :func:`_client_overhead`).
_CANNED: list[tuple[str, bytes]] = []


def _trivial_case(case_id: str, scene_data: dict, threads: int | None = None) -> dict:
    """Stands in for :func:`elastowear.sweep.transfer.compute_case`: the files of one real case (defined
    in the benchmark's ``__main__``, so Dask ships it to the workers by value, with :data:`_CANNED`)."""
    return {"id": case_id, "status": "computed", "files": _CANNED, "error": None, "seconds": 0.0}


def _client_overhead(tmp: Path, cases: int, trivial: bool) -> dict[str, float]:
    """One overhead row (see the module doc): the client's milliseconds per case on its main thread
    (median, 90th percentile, max; and the medians of the steps), the write latency in the writer threads,
    the table's share, the pace (run phase / cases), wall time, and the client's RSS at the first and last
    sample and its growth per 1000 cases."""
    import numpy as np
    import psutil
    from distributed import Client

    from elastowear.pipeline import run_scene
    from elastowear.sweep import run as sweep_run
    from elastowear.sweep import transfer
    from elastowear.sweep.spec import load_sweep

    base = tmp / f"overhead_{cases}"
    base.mkdir()
    if not _CANNED:
        summary = run_scene(OVERHEAD_BASE, base / "canned", progress=False)
        _CANNED.extend((n, (base / "canned" / n).read_bytes()) for n in summary["files"])
    sweep = load_sweep({"title": "overhead", "base": OVERHEAD_BASE,
                        "vary": {"sliding.velocity": {"start": 1.0, "stop": 20.0, "num": cases}}})
    times: dict[str, list[float]] = {"submit": [], "wait": [], "get": [], "put": [], "write": [], "table": []}
    marks: dict[str, float] = {}
    cpu: dict[str, float] = {}
    rss: list[tuple[int, int]] = []
    me = psutil.Process()
    real_submit, real_completed = Client.submit, sweep_run.DaskRunner.as_completed
    real_put, real_drain, real_write = transfer.CaseWriter.put, transfer.CaseWriter.drain, transfer.write_case
    real_read, real_outputs = sweep_run.read_result, sweep_run.write_outputs

    def timed(key: str, fn):
        def call(*args, **kwargs):
            t0 = time.perf_counter()
            if f"first {key}" not in marks:
                marks[f"first {key}"], cpu[f"first {key}"] = t0, time.process_time()
            try:
                return fn(*args, **kwargs)
            finally:
                times[key].append(time.perf_counter() - t0)
        return call

    def completed(self, fn, calls):  # the main thread's wait for the next result, and taking it
        results = real_completed(self, fn, calls)
        while True:
            t0 = time.perf_counter()
            try:
                i, get = next(results)
            except StopIteration:
                return
            times["wait"].append(time.perf_counter() - t0)
            yield i, timed("get", get)

    def put(self, record):
        done = timed("put", real_put)(self, record)
        if len(times["put"]) % RSS_EVERY == 0:
            rss.append((len(times["put"]), me.memory_info().rss))
        return done

    def drain(self):
        try:
            return real_drain(self)
        finally:
            marks["drained"], cpu["drained"] = time.perf_counter(), time.process_time()

    patches = [(Client, "submit", timed("submit", real_submit)),
               (sweep_run.DaskRunner, "as_completed", completed),
               (transfer.CaseWriter, "put", put), (transfer.CaseWriter, "drain", drain),
               (transfer, "write_case", timed("write", real_write)),
               (sweep_run, "read_result", timed("table", real_read)),
               (sweep_run, "write_outputs", timed("table", real_outputs))]
    if trivial:
        patches.append((transfer, "compute_case", _trivial_case))
    saved = [(obj, name, getattr(obj, name)) for obj, name, _ in patches]
    for obj, name, value in patches:
        setattr(obj, name, value)
    try:
        t0 = time.perf_counter()
        report = sweep_run.run_sweep(sweep, base / "out", workers=2, threads=1, processes=True,
                                     progress=False)
        wall = time.perf_counter() - t0
    finally:
        for obj, name, value in saved:
            setattr(obj, name, value)
    if len(report.computed) != cases or report.failed:
        raise SystemExit(f"overhead run: {len(report.computed)} of {cases} computed, "
                         f"{len(report.failed)} failed")
    share = sum(times["table"]) / cases
    steps = {k: np.array(times[k][:cases]) for k in ("submit", "get", "put", "wait")}
    per_case = 1e3 * (steps["submit"] + steps["get"] + steps["put"] + share)
    late = [(k, r) for k, r in rss if k > 2 * RSS_EVERY] or rss
    slope = float(np.polyfit([k for k, _ in late], [r for _, r in late], 1)[0]) if len(late) > 1 else 0.0
    return {"median": float(np.median(per_case)), "p90": float(np.percentile(per_case, 90)),
            "max": float(per_case.max()), **{k: 1e3 * float(np.median(v)) for k, v in steps.items()},
            "write": 1e3 * float(np.median(times["write"])), "table": 1e3 * share,
            "pace": 1e3 * (marks["drained"] - marks["first submit"]) / cases, "wall": wall,
            "cpu": 1e3 * (cpu["drained"] - cpu["first submit"]) / cases,
            "rss0": rss[0][1] / 2**20 if rss else float("nan"),
            "rss1": rss[-1][1] / 2**20 if rss else float("nan"), "slope": slope * 1000 / 2**20}


OVERHEAD_HEADER = ("| sweep | client main thread ms per case: median | p90 | max | submit | take result "
                   "| hand-off | table share | verdict | client process CPU ms per case | verdict "
                   "| waiting for a result | write latency (writer threads) | pace: run phase / cases "
                   "| wall (s) | client RSS (MiB): at 100 cases -> end | growth per 1000 cases (MiB) |")


def _verdict(ms: float) -> str:
    return f"{'PASS' if ms <= OVERHEAD_TARGET_MS else 'FAIL'} (<= {OVERHEAD_TARGET_MS:g} ms)"


def _overhead_rows(tmp: Path, trivial_cases: int) -> list[str]:
    lines = [OVERHEAD_HEADER, "|" + "---|" * 17]
    for label, cases, trivial in OVERHEAD_ROWS:
        if trivial and trivial_cases != cases:
            label, cases = label.replace(str(cases), str(trivial_cases)), trivial_cases
        r = _client_overhead(tmp, cases, trivial)
        lines.append(f"| {label} | **{r['median']:.2f}** | {r['p90']:.2f} | {r['max']:.1f} "
                     f"| {r['submit']:.2f} | {r['get']:.3f} | {r['put']:.2f} | {r['table']:.2f} "
                     f"| {_verdict(r['median'])} | **{r['cpu']:.2f}** "
                     f"| {_verdict(r['cpu']) if trivial else '(solves: not judged)'} | {r['wait']:.2f} "
                     f"| {r['write']:.2f} | {r['pace']:.2f} | {r['wall']:.1f} "
                     f"| {r['rss0']:.0f} -> {r['rss1']:.0f} | {r['slope']:.2f} |")
    return lines


def main() -> None:
    """Run the benchmark and print (and optionally write) a Markdown report."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sweep", type=Path, default=ROOT / "examples" / "sweep_fig6.toml")
    ap.add_argument("--repeat", type=int, default=1, help="runs per sweep and mode (default 1)")
    ap.add_argument("--out", type=Path, help="also write the report to this Markdown file")
    ap.add_argument("--cases", nargs="+", default=["8", "32", "overhead"],
                    choices=["8", "32", "overhead"],
                    help="which sweeps (default: all): the 8- and 32-case sweeps, the client-overhead rows")
    ap.add_argument("--overhead-cases", type=int, default=OVERHEAD_ROWS[0][1], metavar="N",
                    help=f"cases of the trivial-function overhead row (default {OVERHEAD_ROWS[0][1]})")
    args = ap.parse_args()
    cpus = _pin_two_cpus()
    sweep = args.sweep.resolve()
    name = sweep.relative_to(ROOT) if sweep.is_relative_to(ROOT) else sweep
    load0 = os.getloadavg()
    summary = [HEADER, "|---|---|---|---|---|---|---|---|---|---|"]
    details: list[str] = []
    overhead: list[str] = []
    with tempfile.TemporaryDirectory(prefix="bench_sweep-") as tmp:
        variants = _variants(sweep, Path(tmp))
        warm = _warm_up(sweep, Path(tmp))
        if "overhead" in args.cases:
            overhead = ["", OVERHEAD_EXPLAIN, "", *_overhead_rows(Path(tmp), args.overhead_cases)]
        for variant, path in variants.items():
            tag = variant.split()[0]
            if tag not in args.cases:
                continue
            runs: dict[str, list[Run]] = {m: [] for m in MODES}
            for i in range(args.repeat):
                for mode, extra in OPTIONS.items():
                    if mode == "serial1":
                        runs["warm"].append(_on_warm_cluster(path, Path(tmp) / f"{tag}-warm{i}"))
                    runs[mode].append(_run(path, Path(tmp) / f"{tag}-{mode}{i}", extra, ENV.get(mode)))
            serial = statistics.median(r[0] for r in runs["serial"])
            summary.append(f"| {variant} | {serial:.1f} ({_runs(runs['serial'])}) | "
                           + " | ".join(_cell(runs[m], runs["serial"], m != "serial1") for m in MODES[1:])
                           + " |")
            if tag == "8":
                cases = {m: _case_seconds(Path(tmp) / f"{tag}-{m}0") for m in MODES}
                details += ["", PER_CASE.format(variant=variant), "",
                            "| case | values | serial | processes | threads | running cluster "
                            "| serial, 1 kernel thread |", "|---|---|---|---|---|---|---|"]
                details += [f"| {c} | {label} | {s:.2f} | " + " | ".join(f"{cases[m][c][1]:.2f}"
                                                                         for m in MODES[1:]) + " |"
                            for c, (label, s) in cases["serial"].items()]
    lines = [
        f"# Sweep benchmark: `{name}` and its 32-case extension", "",
        f"{cpus}; {args.repeat} run(s) per sweep and mode, medians; load average (1, 5, 15 min) "
        f"{load0[0]:.1f}, {load0[1]:.1f}, {load0[2]:.1f} at the start, {os.getloadavg()[0]:.1f} at the end. "
        f"Before timing, a warm-up run of two cases ({warm:.1f} s) fills the numba cache.", "", EXPLAIN, "",
        *(summary if {"8", "32"} & set(args.cases) else []), *details, *overhead,
    ]
    emit("\n".join(lines), args.out)


if __name__ == "__main__":
    main()
