"""elastowear.runtime.forked: jobs shared with forked copies of the process, and a sweep's plots drawn that
way."""

from __future__ import annotations

import os
import time

import pytest

import elastowear.runtime.forked as forked
import elastowear.sweep.table as sweep_table
from elastowear.sweep.spec import load_sweep

pytestmark = pytest.mark.skipif(not forked.can_fork(), reason="no os.fork on this platform")


def test_shares_balance_the_weights():
    assert forked.shares([4, 2, 4, 2], 2) == [[0, 1], [2, 3]]  # 6 and 6
    assert forked.shares([5, 1, 1, 3], 2) == [[0], [1, 2, 3]]
    assert forked.shares([1, 1, 1], 5) == [[0], [1], [2]]  # no empty groups
    assert forked.shares([3, 1], 1) == [[0, 1]]


def test_children_compute_their_share_in_other_processes():
    parent = os.getpid()
    got = forked.map_forked(lambda x: [x * x, os.getpid()], [1, 2, 3, 4], 2)
    assert [v for v, _ in got] == [1, 4, 9, 16]
    pids = {pid for _, pid in got}
    assert parent in pids and len(pids) == 2


def test_a_failing_child_has_its_share_done_here():
    """A child whose job raises (or crashes) reports nothing: this process computes that share itself."""
    parent = os.getpid()

    def job(x):
        if os.getpid() != parent:
            raise RuntimeError("only in the child")
        return x + 1

    assert forked.map_forked(job, [10, 20, 30], 3) == [11, 21, 31]


def test_a_hanging_child_is_killed_after_the_timeout(monkeypatch):
    parent = os.getpid()
    monkeypatch.setattr(forked, "CHILD_TIMEOUT", 0.5)
    lost = []

    def job(x):
        if os.getpid() != parent:
            time.sleep(60)
        return -x

    t = time.perf_counter()
    assert forked.map_forked(job, [1, 2], 2, lost=lost.append) == [-1, -2]
    assert time.perf_counter() - t < 10
    assert len(lost) == 1 and lost[0] != parent
    with pytest.raises(ChildProcessError):  # reaped: no zombie left
        os.waitpid(lost[0], os.WNOHANG)


def test_serial_when_asked_or_when_there_is_one_job():
    parent = os.getpid()
    assert forked.map_forked(lambda x: os.getpid(), [1, 2], 1) == [parent, parent]
    assert forked.map_forked(lambda x: os.getpid(), [1], 4) == [parent]


def test_plots_drawn_in_two_processes_equal_the_serial_ones(tmp_path):
    """The family plots of a finished sweep, drawn by this process and a forked child, are byte for byte
    the serial ones, the file list is in the same order and no temporary file is left."""
    import elastowear.sweep.run as sweep_mod

    path = tmp_path / "s.toml"
    path.write_text('base = "single_viscoelastic"\n[set]\n"mesh.cells" = 8\n"stress.points" = 16\n'
                    '"wear.path" = 4.0\n"output.want" = ["contact", "stress_profile", "wear"]\n[vary]\n'
                    '"sliding.velocity" = [1.0, 2.0]\n"material.c" = [2.0, 5.0]\n', encoding="utf-8")
    sweep = load_sweep(path)
    serial = sweep_mod.run_sweep(sweep, tmp_path / "a", serial=True, progress=False)
    results = [sweep_table.read_result(c, tmp_path / "a" / "cases") for c in sweep.cases]
    out = tmp_path / "b"
    out.mkdir()
    files, errors = sweep_table.write_outputs(out, results, list(sweep.vary), sweep.title, processes=2)
    assert errors == [] and files == [f for f in serial.files if f != "sweep.json"]
    assert sum(f.endswith(".png") for f in files) == 4
    for name in files:
        if name.endswith(".png"):
            assert (out / name).read_bytes() == (tmp_path / "a" / name).read_bytes(), name
    assert sorted(p.name for p in out.iterdir()) == sorted(files)
