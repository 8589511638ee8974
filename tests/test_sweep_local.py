"""Local sweep executors (issue 10): the default cluster of worker processes forked from the command and
``--in-process`` (cases in threads, kernels on the shared thread pool) give the same table as
``--serial``; the thread pool of :mod:`bem.parallel` covers every index once and reports a block's error."""

from __future__ import annotations

import csv
import io

import numba as nb
import numpy as np
import pytest
from test_sweep import TINY_TOML as SCENE

from bem import parallel
from elastowear import sweep as sweep_mod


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
