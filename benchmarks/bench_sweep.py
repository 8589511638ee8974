"""Sweep benchmark: an 8-case Fig. 6 family on a local Dask cluster against the same cases run serially.

Usage: ``python benchmarks/bench_sweep.py [--sweep FILE.toml] [--repeat N] [--out FILE.md]``
(default sweep: ``examples/sweep_fig6.toml``, V' in {3, 10} x c in {1, 5, 20, 50}). Issue 5's target:
Dask wall time <= 0.7 x the serial time on 2 cores.

Two variants of the sweep are timed:

* ``full``: the sweep without its ``[set] output.want``, i.e. every case with the preset's own outputs
  (contact, stress profile, XZ stress plane, wear, VTK, plots), as ``elastowear run fig6_...`` does;
* ``lean``: the file as given (the example computes only contact, stress profile and wear).

Both sides are the user's command, timed from the outside in fresh processes and fresh output
directories (so every case is computed; imports, numba cache loads and kernel builds included):

* serial: ``elastowear sweep FILE --serial`` (one process, numba with its default thread count);
* Dask, new LocalCluster: ``elastowear sweep FILE`` (2 worker processes, 1 numba thread each; cluster
  start-up and shut-down included): what the command costs from cold;
* Dask, existing warm cluster: ``elastowear sweep FILE --scheduler ADDR`` on a 2-worker LocalCluster the
  benchmark started and warmed with two cases at another resolution (imports and numba loads done, none of
  the timed kernels cached; a fresh cluster per run): what a kept-up cluster costs per sweep.

The benchmark pins itself (and so both commands) to 2 CPUs when more are available. A warm-up run of two
cases first fills the numba cache (after a source edit numba recompiles on first use, and every Dask worker
would compile the same functions). Medians are reported, with the CPU time of each command. The machine may
be shared: compare ratios, and look at the load. The commands run in the temporary directory, so
``PYTHONPATH=SNAPSHOT`` (a copy of the packages) benchmarks that copy, with its own numba cache, while the
working tree is being edited.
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
import time
import tomllib
from pathlib import Path

import tomli_w

ROOT = Path(__file__).resolve().parents[1]
TARGET = 0.7
#: Resolution of the warm-up cases on the existing cluster (other kernels than the timed cases).
WARM_CELLS = 40


def _pin_two_cpus() -> str:
    """Restrict this process (and its children) to two CPUs if possible; describe the result."""
    if not hasattr(os, "sched_setaffinity"):
        return f"{os.cpu_count()} CPUs (affinity not settable)"
    cpus = sorted(os.sched_getaffinity(0))
    if len(cpus) > 2:
        os.sched_setaffinity(0, cpus[:2])
    return f"CPUs {sorted(os.sched_getaffinity(0))} of {os.cpu_count()}"


def _variants(sweep: Path, tmp: Path) -> dict[str, Path]:
    """``full`` (output.want removed from [set]) and ``lean`` (the file as given) sweep files."""
    data = tomllib.loads(sweep.read_text(encoding="utf-8"))
    if isinstance(data.get("base"), str) and (sweep.parent / data["base"]).is_file():
        data["base"] = str((sweep.parent / data["base"]).resolve())  # the copy lives elsewhere
    fixed = dict(data.get("set", {}))
    fixed.pop("output.want", None)
    if isinstance(fixed.get("output"), dict):
        fixed["output"] = {k: v for k, v in fixed["output"].items() if k != "want"}
        if not fixed["output"]:
            del fixed["output"]
    data["set"] = fixed
    if not fixed:
        del data["set"]
    full = tmp / f"{sweep.stem}_full.toml"
    full.write_text(tomli_w.dumps(data), encoding="utf-8")
    return {"full": full, "lean": sweep}


def _warm_up(full: Path, tmp: Path) -> float:
    """Run the first and the last case of the full sweep once, untimed in the table: numba compiles (and
    caches) any function whose cache a source edit invalidated, so no timed run pays for compilation."""
    data = tomllib.loads(full.read_text(encoding="utf-8"))
    data["mode"] = "zip"
    data["vary"] = {k: [v[0], v[-1]] for k, v in _flat_vary(data.get("vary", {})).items()}
    warm = tmp / "warm_up.toml"
    warm.write_text(tomli_w.dumps(data), encoding="utf-8")
    data.setdefault("set", {})["mesh.cells"] = WARM_CELLS
    (tmp / "warm_cluster.toml").write_text(tomli_w.dumps(data), encoding="utf-8")
    return _run(warm, tmp / "warm-up", ["--serial"])[0]


def _on_warm_cluster(sweep: Path, out: Path) -> tuple[float, float]:
    """Time the sweep on an existing cluster (``--scheduler``) whose 2 workers have already run the warm-up
    cases at another resolution (imports and numba loads done; none of the timed kernels cached). CPU: the
    client command only."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                      env={"NUMBA_NUM_THREADS": "1"}) as cluster:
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


def _run(sweep: Path, out: Path, extra: list[str]) -> tuple[float, float]:
    """Wall time and CPU time (user + system, all descendant processes) of one ``elastowear sweep``
    command with options ``extra`` (it must succeed)."""
    cmd = [sys.executable, "-m", "elastowear", "sweep", str(sweep), "--out", str(out), "--no-progress",
           *extra]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=out.parent)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr}")
    return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def _runs(runs: list[tuple[float, float]]) -> str:
    return ", ".join(f"{w:.1f} / {c:.1f}" for w, c in runs)


def _case_seconds(out: Path) -> dict[int, tuple[str, float]]:
    """case -> (varied values, run time) from ``sweep.json``."""
    cases = json.loads((out / "sweep.json").read_text())["cases"]
    return {c["case"]: (", ".join(f"{k} = {v:g}" for k, v in c["values"].items()), c["seconds"])
            for c in cases}


def _cell(runs: list[tuple[float, float]], serial: float) -> str:
    """``median (runs) | **ratio** PASS/FAIL`` for one Dask mode."""
    wall = statistics.median(w for w, _ in runs)
    ratio = wall / serial
    return f"{wall:.1f} ({_runs(runs)}) | **{ratio:.2f}** {'PASS' if ratio <= TARGET else 'FAIL'}"


MODES = ("serial", "dask", "warm")
HEADER = ("| variant | serial wall (s) | Dask, new LocalCluster (s) | ratio "
          "| Dask, existing warm cluster (s) | ratio |")
EXPLAIN = (
    "serial: `elastowear sweep FILE --serial` (numba default threads); Dask, new LocalCluster: `elastowear "
    "sweep FILE` (2 workers x 1 thread, start-up and shut-down included); Dask, existing warm cluster: "
    "`elastowear sweep FILE --scheduler ADDR` on 2 workers that have run two warm-up cases at mesh.cells = "
    f"{WARM_CELLS}. Wall times of the whole commands; in brackets wall / CPU per run (CPU = user + system of "
    "the command and its processes; for the warm cluster the client only).")
PER_CASE = ("Per-case run time (s), `{variant}`, first runs (from sweep.json; the first case in a process "
            "pays imports and numba cache loads; a case reusing a cached kernel is cheaper):")


def main() -> None:
    """Run the benchmark and print (and optionally write) a Markdown report."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sweep", type=Path, default=ROOT / "examples" / "sweep_fig6.toml")
    ap.add_argument("--repeat", type=int, default=1, help="runs per variant and mode (default 1)")
    ap.add_argument("--out", type=Path, help="also write the report to this Markdown file")
    args = ap.parse_args()
    cpus = _pin_two_cpus()
    sweep = args.sweep.resolve()
    name = sweep.relative_to(ROOT) if sweep.is_relative_to(ROOT) else sweep
    load0 = os.getloadavg()[0]
    summary = [HEADER, "|---|---|---|---|---|---|"]
    details: list[str] = []
    with tempfile.TemporaryDirectory(prefix="bench_sweep-") as tmp:
        variants = _variants(sweep, Path(tmp))
        warm = _warm_up(variants["full"], Path(tmp))
        for variant, path in variants.items():
            runs: dict[str, list[tuple[float, float]]] = {m: [] for m in MODES}
            for i in range(args.repeat):
                runs["serial"].append(_run(path, Path(tmp) / f"{variant}-serial{i}", ["--serial"]))
                runs["dask"].append(_run(path, Path(tmp) / f"{variant}-dask{i}", []))
                runs["warm"].append(_on_warm_cluster(path, Path(tmp) / f"{variant}-warm{i}"))
            serial = statistics.median(w for w, _ in runs["serial"])
            summary.append(f"| {variant} | {serial:.1f} ({_runs(runs['serial'])}) | "
                           f"{_cell(runs['dask'], serial)} | {_cell(runs['warm'], serial)} |")
            cases = {m: _case_seconds(Path(tmp) / f"{variant}-{m}0") for m in MODES}
            details += ["", PER_CASE.format(variant=variant), "",
                        "| case | values | serial | Dask, new cluster | Dask, warm cluster |",
                        "|---|---|---|---|---|"]
            details += [f"| {c} | {label} | {s:.2f} | {cases['dask'][c][1]:.2f} | {cases['warm'][c][1]:.2f} |"
                        for c, (label, s) in cases["serial"].items()]
    lines = [
        f"# Sweep benchmark: `{name}`", "",
        f"{cpus}; {args.repeat} run(s) per variant and mode, medians; load average (1 min) {load0:.1f} at "
        f"the start, {os.getloadavg()[0]:.1f} at the end. Before timing, a warm-up run of two cases "
        f"({warm:.1f} s) fills the numba cache.", "", EXPLAIN, "", *summary, *details,
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        args.out.write_text(text, encoding="utf-8")


if __name__ == "__main__":
    main()
