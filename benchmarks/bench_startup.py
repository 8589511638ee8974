"""Start-up benchmark: ``elastowear run`` with an empty numba cache (cold) against the same run with the
cache filled (warm), for the default scene and for ``single``, in one run, with the compile time of every
numba function.

Usage: ``python benchmarks/bench_startup.py [--scenes fig2 single] [--repeat N] [--out FILE.md]``.
Target (docs/performance.md, "Start-up"): cold <= 2.5 x warm for the default scene.

Every run is a fresh process, timed from the outside (imports, numba cache loads or compilation, all
stages and files included): ``elastowear run SCENE --out DIR --no-progress`` with ``NUMBA_CACHE_DIR`` set
to a directory of this benchmark (empty for a cold run, filled by the previous cold run for a warm run).
The cold/warm pairs alternate (cold, warm, cold in a new cache, warm, ...), so a change in the machine's
load hits both. The process runs through a small wrapper (``--child``) that records numba's
``numba:compile`` events: the time of each compilation, *inclusive* of the functions it compiles on the
way (a kernel's callees) and *exclusive* (the time only this function's own compilation took), around the
console script's entry point (:func:`elastowear.cli.console`, so the process exits as the command does). The
machine may be shared: compare ratios from one run and look at the load (printed at start and end).

The compile times are those of the command's own process. A cold run also starts the cold-start child
(:mod:`elastowear.runtime.precompile`), which compiles the stress and wear kernels on the other core during
the
contact stage: its time is in the CPU column (the command waits for it), not in the compile column.
``--no-precompile`` runs with ``ELASTOWEAR_PRECOMPILE=0`` (everything compiled in the command's process).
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
from collections import defaultdict
from pathlib import Path

from report import emit

from elastowear.runtime.precompile import ENV

ROOT = Path(__file__).resolve().parents[1]
TARGET = 2.5


# -- the child: one `elastowear run` with numba's compile events recorded ----------------------------------
def _child(stats_file: str, argv: list[str]) -> int:
    """Run the CLI with ``argv`` and write the compile events to ``stats_file`` (JSON)."""
    import threading

    from numba.core import event

    records: list[dict] = []
    local = threading.local()

    class Recorder(event.Listener):
        def on_start(self, ev: event.Event) -> None:
            stack = getattr(local, "stack", None)
            if stack is None:
                stack = local.stack = []
            stack.append([time.perf_counter(), 0.0])

        def on_end(self, ev: event.Event) -> None:
            t0, children = local.stack.pop()
            dt = time.perf_counter() - t0
            if local.stack:
                local.stack[-1][1] += dt
            disp = ev.data["dispatcher"]
            fn = disp.py_func
            records.append({"name": f"{fn.__module__}.{fn.__qualname__}", "inclusive": dt,
                            "exclusive": dt - children, "top": not local.stack})

    from elastowear.cli import console

    t0 = time.perf_counter()
    sys.argv = ["elastowear", *argv]
    try:  # the console script itself, its way out included (it exits with SystemExit)
        with event.install_listener("numba:compile", Recorder()):
            console()
        rc = 0
    except SystemExit as exc:
        rc = exc.code
    Path(stats_file).write_text(json.dumps({"compile": records, "main": time.perf_counter() - t0}))
    return int(rc or 0)


# -- the parent ------------------------------------------------------------------------------------------
def _run(scene: str, cache: Path, out: Path, env_extra: dict[str, str]) -> dict:
    """One ``elastowear run`` in a fresh process with numba's cache in ``cache``: wall and CPU time, the
    compile records."""
    stats = out.with_suffix(".json")
    argv = ["run", *([scene] if scene != "default" else []), "--out", str(out), "--no-progress"]
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), **env_extra)
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", str(stats), "--", *argv]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=out.parent, env=env)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr}")
    data = json.loads(stats.read_text())
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return {"wall": wall, "cpu": cpu, **data}


def _per_function(records: list[dict]) -> dict[str, tuple[int, float, float]]:
    """name -> (compilations, inclusive s of its top-level compilations, exclusive s)."""
    out: dict[str, list[float]] = defaultdict(lambda: [0, 0.0, 0.0])
    for r in records:
        row = out[r["name"]]
        row[0] += 1
        row[1] += r["inclusive"] if r["top"] else 0.0
        row[2] += r["exclusive"]
    return {k: (int(v[0]), v[1], v[2]) for k, v in out.items()}


def _walls(runs: list[dict]) -> str:
    return ", ".join(f"{r['wall']:.2f}" for r in runs)


def main() -> None:
    """Run the benchmark and print (and optionally write) a Markdown report."""
    if len(sys.argv) > 2 and sys.argv[1] == "--child":
        sep = sys.argv.index("--")
        raise SystemExit(_child(sys.argv[2], sys.argv[sep + 1:]))
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="+", default=["default", "single"],
                    help="scenes (preset names; 'default' = no scene argument)")
    ap.add_argument("--repeat", type=int, default=2, help="cold/warm pairs per scene (default 2)")
    ap.add_argument("--out", type=Path, help="also write the report to this Markdown file")
    ap.add_argument("--no-precompile", action="store_true",
                    help="ELASTOWEAR_PRECOMPILE=0: no cold-start child, all compilation in the command")
    args = ap.parse_args()
    env_extra = {ENV: "0"} if args.no_precompile else {}
    load0 = os.getloadavg()
    table = ["| scene | cold wall (s) | warm wall (s) | cold / warm | cold CPU (s) | warm CPU (s) "
             "| numba compile, cold (s) |", "|---|---|---|---|---|---|---|"]
    details: list[str] = []
    with tempfile.TemporaryDirectory(prefix="bench_startup-") as tmp:
        for scene in args.scenes:
            cold, warm = [], []
            for i in range(args.repeat):
                cache = Path(tmp) / f"{scene}-cache{i}"
                cold.append(_run(scene, cache, Path(tmp) / f"{scene}-cold{i}", env_extra))
                warm.append(_run(scene, cache, Path(tmp) / f"{scene}-warm{i}", env_extra))
            cw = statistics.median(r["wall"] for r in cold)
            ww = statistics.median(r["wall"] for r in warm)
            ratio = cw / ww
            comp = statistics.median(sum(r["inclusive"] for r in c["compile"] if r["top"]) for c in cold)
            recompiled = max(len(r["compile"]) for r in warm)
            mark = (" PASS" if ratio <= TARGET else " FAIL") if scene == "default" else ""
            table.append(
                f"| {scene} | {cw:.2f} ({_walls(cold)}) | {ww:.2f} ({_walls(warm)}) | **{ratio:.2f}**{mark} "
                f"| {statistics.median(r['cpu'] for r in cold):.1f} "
                f"| {statistics.median(r['cpu'] for r in warm):.1f} | {comp:.2f} |")
            if recompiled:
                details.append(f"\nWARNING: a warm run of `{scene}` compiled {recompiled} function(s): the "
                               "cache was not used.")
            per = _per_function(cold[0]["compile"])
            details += ["", f"Numba compilations of the first cold run of `{scene}` (seconds; inclusive = "
                        "with the callees compiled on the way, top-level compilations only; exclusive = "
                        "this function alone):", "",
                        "| function | compilations | inclusive | exclusive |", "|---|---|---|---|"]
            for name, (n, inc, exc) in sorted(per.items(), key=lambda kv: -kv[1][2]):
                details.append(f"| `{name}` | {n} | {inc:.2f} | {exc:.2f} |")
    lines = ["# Start-up benchmark: `elastowear run`, empty vs filled numba cache", "",
             f"{os.cpu_count()} CPUs; load average (1, 5, 15 min) {load0[0]:.1f}, {load0[1]:.1f}, "
             f"{load0[2]:.1f} at the start, {os.getloadavg()[0]:.1f} at the end; {args.repeat} cold/warm "
             "pair(s) per scene, medians (runs in brackets); CPU = user + system of the process and its "
             "children; compile = the command's own process"
             f"{f' ({ENV}=0)' if args.no_precompile else ' (the cold-start child compiles the rest)'}. "
             "Target "
             f"(docs/performance.md): cold <= {TARGET} x warm for the default scene.", "", *table, *details]
    emit("\n".join(lines), args.out)


if __name__ == "__main__":
    main()
