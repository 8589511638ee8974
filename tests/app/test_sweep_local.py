"""Local sweep executors: the default cluster of worker processes forked from the command and
``--in-process`` (cases in threads, kernels on the shared thread pool) give the same table as
``--serial``; the thread pool of :mod:`bem._runtime.parallel` covers every index once and reports a block's
error;
the workers' fork server is started first and warmed up once (:mod:`elastowear.sweep.warm`)."""

from __future__ import annotations

import csv
import io
import json
import os
import subprocess
import sys
import threading
import time

import numba as nb
import numpy as np
import pytest
from test_sweep import TINY_TOML as SCENE

from bem._runtime import parallel
from elastowear.runtime.forked import usable_cpus
from elastowear.sweep import run as sweep_mod
from elastowear.sweep import start as sweep_start
from elastowear.sweep import table as sweep_table
from elastowear.sweep.warm import WARM_ENV


def _table(tmp_path, options: list[str]) -> str:
    (tmp_path / "tiny.toml").write_text(SCENE)
    path = tmp_path / "sweep.toml"
    path.write_text('title = "t"\nbase = "tiny.toml"\n[vary]\n"material.c" = [1.0, 5.0, 20.0]\n')
    out = tmp_path / f"out{'_'.join(options)}"
    assert sweep_mod.main([str(path), "--out", str(out), "--no-progress", *options]) == 0
    return (out / "sweep.csv").read_text()


def _numbers(table: str) -> tuple[list[list[str]], np.ndarray]:
    rows = list(csv.reader(io.StringIO(table)))
    head, body = rows[0], rows[1:]
    num = [j for j, h in enumerate(head) if h not in ("id", "status", "error")]
    text = [[r[j] for j in range(len(head)) if j not in num] for r in body]
    return text, np.array([[float(r[j]) for j in num] for r in body])


def test_thread_and_process_clusters_match_serial(tmp_path, capsys):
    threads = parallel.THREADS
    text_s, values_s = _numbers(_table(tmp_path, ["--serial"]))
    # with kernel threads as in the serial run: the same operations in the same order, the same bits
    assert _numbers(_table(tmp_path, ["--in-process", "--threads-per-worker", str(parallel.THREADS)]))[1] \
        .tobytes() == values_s.tobytes()
    capsys.readouterr()
    # one kernel thread per case: FFT and block sums in another order, so equal up to rounding (a few
    # ulps, amplified by the iterative solves that stop at 1e-8: far below 1e-9 relative)
    forked = "2 worker processes x 1 kernel thread(s), from a fork server"
    threaded = "local cluster in this process, 2 task threads x 1 kernel thread(s)"
    for options, name in ((["--in-process"], threaded),
                          ([], forked), (["--processes"], forked)):
        text, values = _numbers(_table(tmp_path, options))
        assert text == text_s
        np.testing.assert_allclose(values, values_s, rtol=1e-9, atol=1e-12)
        assert name in capsys.readouterr().out
    assert parallel.THREADS == parallel.FFT_WORKERS == threads  # restored after the in-process cluster


def _outputs(out) -> dict[str, bytes]:
    """Every file a sweep wrote in ``out`` (not in ``cases/``) but its manifest: name -> content."""
    return {p.name: p.read_bytes() for p in out.iterdir() if p.is_file() and p.name != "sweep.json"}


def _nap(seconds: float) -> float:
    time.sleep(seconds)
    return seconds


def test_a_local_worker_holds_no_more_tasks_than_threads():
    """The local clusters' worker saturation 1.0: the scheduler hands a worker a task only for a free
    thread, so the tasks start in submission order (longest first) on whichever thread is free; Dask's
    default 1.1 gives a two-thread worker a third task to hold while it is busy (and a one-thread worker a
    second). Watched from the client while eight tasks run on the in-process cluster's two threads."""
    most = 0
    with sweep_mod.dask_runner(None, workers=2, threads=1) as runner:
        pending = runner.client.map(_nap, [0.15] * 8, pure=False)
        while not all(f.done() for f in pending):
            most = max(most, *(len(keys) for keys in runner.client.processing().values()))
            time.sleep(0.005)
        assert sum(f.result() for f in pending) == pytest.approx(1.2, rel=1e-12)
    assert most == 2


def test_outputs_are_drawn_by_the_command_after_the_workers_with_matplotlib_warm(tmp_path, monkeypatch):
    """On worker processes the command writes the table and the plots itself, after the cases (before, they
    were tasks on the workers), having warmed matplotlib up in a background thread meanwhile, and shares
    the plots with a forked copy of itself when it has two CPUs (:mod:`elastowear.runtime.forked`): the same
    files, byte for byte, as a serial run with the same kernel threads (so the same arithmetic), and the
    same manifest file list; the serial run warms nothing up (its process computes the cases) and draws
    every plot itself."""
    pytest.importorskip("multiprocessing.forkserver")
    if not sweep_start.FORK_WORKERS:
        pytest.skip("no fork server on this platform")
    log = tmp_path / "saved.txt"  # a file: a forked child's records reach it too
    warmed: list[str] = []
    real_save, real_warm = sweep_table._save, sweep_mod.warm_outputs

    def save(fig, path):
        with log.open("a") as fh:
            fh.write(f"{os.getpid()} {path.name}\n")
        real_save(fig, path)

    def warm():
        warmed.append(threading.current_thread().name)
        real_warm()

    monkeypatch.setattr(sweep_table, "_save", save)
    monkeypatch.setattr(sweep_mod, "warm_outputs", warm)
    (tmp_path / "tiny.toml").write_text(SCENE)
    path = tmp_path / "sweep.toml"
    path.write_text('title = "t"\nbase = "tiny.toml"\n[vary]\n"material.c" = [1.0, 5.0]\n'
                    '"sliding.velocity" = [1.0, 2.0]\n')
    runs, saved = {}, {}
    for name, options in (("serial", ["--serial"]),
                          ("processes", ["--processes", "--threads-per-worker", str(parallel.THREADS)])):
        out = tmp_path / name
        log.unlink(missing_ok=True)
        assert sweep_mod.main([str(path), "--out", str(out), "--no-progress", *options]) == 0
        runs[name] = (_outputs(out), json.loads((out / "sweep.json").read_text()))
        saved[name] = [line.split() for line in log.read_text().splitlines()]
        if name == "serial":
            assert warmed == []
    plots = [f"{k}_by_{f}.png" for k, f in sweep_table.FAMILY_PLOTS]
    assert saved["serial"] == [[str(os.getpid()), p] for p in plots]
    assert sorted(p for _, p in saved["processes"]) == sorted(plots)
    pids = {pid for pid, _ in saved["processes"]}
    assert str(os.getpid()) in pids and len(pids) == min(2, usable_cpus())
    assert warmed == ["elastowear-warm-outputs"]
    (files_s, manifest_s), (files_p, manifest_p) = runs["serial"], runs["processes"]
    assert "worker processes" in manifest_p["run"]["executor"]
    assert manifest_p["files"] == manifest_s["files"] == ["sweep.csv", "sweep.parquet", *plots, "sweep.json"]
    assert files_p == files_s


def test_the_command_does_not_fork_while_it_warms_matplotlib(tmp_path):
    """The warm-up thread runs in the command's process while the local workers start: they must come from
    the fork server (a separate, single-threaded process), never from a fork of the command, whose child
    would inherit a thread's locks held mid-import. The command forks only to share the plots
    (:mod:`elastowear.runtime.forked`), after the cluster has closed and the warm-up thread has ended.
    Records every
    ``os.fork`` of the command with the threads alive then."""
    if not sweep_start.FORK_WORKERS:
        pytest.skip("no fork server on this platform")
    (tmp_path / "tiny.toml").write_text(SCENE)
    path = tmp_path / "sweep.toml"
    path.write_text('title = "t"\nbase = "tiny.toml"\n[vary]\n"material.c" = [1.0, 5.0]\n')
    code = ("import json, os, threading\nforks = []\n"
            "os.register_at_fork(before=lambda: forks.append([t.name for t in threading.enumerate()]))\n"
            "from elastowear.sweep import run as sweep\n"
            f"rc = sweep.main([{str(path)!r}, '--out', {str(tmp_path / 'out')!r}, '--no-progress'])\n"
            "print(json.dumps([rc, forks]))")
    rc, forks = json.loads(_python(code))
    assert rc == 0 and len(forks) <= 1  # two plots: at most one child
    assert all("elastowear-warm-outputs" not in threads for threads in forks)
    assert len(list((tmp_path / "out").glob("*.png"))) == 2


@nb.njit(nogil=True)
def _mark(lo, hi, out):
    for i in range(lo, hi):
        out[i] += i + 1


@nb.njit(nogil=True)
def _fail_at(lo, hi, bad):
    for i in range(lo, hi):
        if i == bad:
            raise ValueError("bad index")


@pytest.mark.parametrize("n", [0, 1, 3, 1001])
def test_run_blocks_covers_each_index_once(n):
    out = np.zeros(n)
    parallel.run_blocks(_mark, n, out)
    assert np.array_equal(out, np.arange(1, n + 1))


def test_run_blocks_raises_a_block_error():
    with pytest.raises(ValueError, match="bad index"):
        parallel.run_blocks(_fail_at, 100, 77)


# -- the fork server: started first, warmed up once ------------------------------------------------------
def _python(code: str, env: dict[str, str] | None = None) -> str:
    """Run ``code`` in a fresh interpreter (this test process's modules and fork server stay untouched);
    its last stdout line."""
    run_env = {k: v for k, v in os.environ.items() if k != WARM_ENV}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={**run_env, **(env or {})}).stdout
    return out.splitlines()[-1]


#: The dispatchers of the compiled kernels that hold at least one compiled (or cache-loaded) signature.
_LOADED = ("from numba.core.registry import CPUDispatcher\n"
           "def loaded():\n"
           "    return sorted(f'{n}.{k}' for n, m in list(sys.modules.items()) if n.split('.')[0] in "
           "('bem', 'wear') for k, v in vars(m).items() if isinstance(v, CPUDispatcher) and v.overloads)\n")


def test_warm_up_loads_every_kernel_of_the_example_and_leaves_no_thread():
    """The fork server's warm-up (:mod:`elastowear.sweep.warm`) leaves the process with its main thread only
    (it forks the workers: a thread there could hold a lock in every worker) and with every kernel that
    the Fig. 6 example's cases call loaded: computing one of them afterwards loads nothing more (fails if
    the warm-up scene misses a kernel, or if the warm-up did not run); its objects are frozen for the
    collector (the workers' collections and the server's exit skip them)."""
    code = ("import gc, sys, json, threading\nimport elastowear.sweep.warm\n" + _LOADED +
            "warm = loaded(); threads = [t.name for t in threading.enumerate()]\n"
            "frozen = gc.get_freeze_count()\n"
            "from elastowear.sweep.spec import load_sweep\nfrom elastowear.pipeline import compute\n"
            "from elastowear.scene import load_scene\n"
            "sw = load_sweep('examples/sweep_fig6.toml')\n"
            "for c in (sw.cases[0], sw.cases[-1]):\n"
            "    d = c.scene.to_dict(json_safe=True); d['mesh']['cells'] = 16\n"
            "    compute(load_scene(d), progress=False)\n"
            "print(json.dumps([warm, loaded(), threads, frozen]))")
    warm, after, threads, frozen = json.loads(_python(code, {WARM_ENV: "1", "ELASTOWEAR_THREADS": "2"}))
    assert threads == ["MainThread"]
    assert frozen > 10000  # the modules' objects are frozen for the forks (gc.freeze)
    assert len(warm) >= 9 and after == warm, sorted(set(after) - set(warm))


def test_warm_up_module_is_inert_elsewhere():
    """Imported without :data:`WARM_ENV` (anywhere but the fork server) it imports nothing heavy."""
    code = ("import sys, elastowear.sweep.warm\n"
            "print(sorted(m for m in ('numba', 'distributed') if m in sys.modules))")
    assert _python(code) == "[]"


@pytest.mark.parametrize("argv, starts", [
    (["s.toml"], True),
    (["s.toml", "--threads-per-worker", "2"], True),
    (["s.toml", "--serial"], False),
    (["s.toml", "--in-process"], False),
    (["s.toml", "--dry-run"], False),
    (["s.toml", "--scheduler", "tcp://127.0.0.1:9"], False),
    (["s.toml", "--workers", "0"], False),
    (["--help"], False),
    (["--bogus"], False),
])
def test_command_line_starts_the_fork_server_only_for_local_worker_processes(argv, starts):
    """:func:`elastowear.sweep.start.prestart` (called by ``elastowear sweep`` before its imports) starts the
    fork server for the options that use it, silently does nothing otherwise (the sweep's own parser
    reports bad options once), and imports nothing heavy itself."""
    if starts and not sweep_start.FORK_WORKERS:
        pytest.skip("no fork server on this platform")
    code = ("import sys, io, contextlib\nfrom multiprocessing import forkserver\n"
            "from elastowear.sweep.start import prestart\nout = io.StringIO()\n"
            "with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):\n"
            f"    prestart({argv!r})\n"
            "heavy = [m for m in ('numpy', 'pydantic', 'numba', 'distributed') if m in sys.modules]\n"
            "print(repr((forkserver._forkserver._forkserver_pid is not None, out.getvalue(), heavy)))")
    assert _python(code) == repr((starts, "", []))
