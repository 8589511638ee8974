"""The cold-start child process (:mod:`elastowear.runtime.precompile`): it compiles the
kernels of every stage it prepares into an empty numba cache, a cold run then compiles none of the waited
stages' kernels itself and gives the same result as a run without it, and a child that fails or cannot
start costs nothing but the wait."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from elastowear.runtime import precompile

ROOT = Path(__file__).resolve().parents[2]
ALL = ["contact", "stress_profile", "stress_xz", "wear", "vtk", "plots"]

#: A cold ``elastowear run`` of a small scene in this process, then the compilations (cache misses) of the
#: probe kernels in this process and the summary's figures.
RUN = """
import importlib, json, sys
from elastowear.cli import console
from elastowear.runtime import precompile
out = sys.argv[1]
sys.argv = ["elastowear", "run", "single", "--set", "mesh.cells=8", "--out", out, "--no-progress"]
try:
    console()
except SystemExit as exc:
    assert not exc.code, exc.code
misses = {f"{m}.{f}": sum(getattr(importlib.import_module(m), f).stats.cache_misses.values())
          for probes in precompile.PROBES.values() for m, f in probes}
summary = json.load(open(out + "/summary.json"))
print(json.dumps({"misses": misses, "stress": summary["stress"], "wear": summary["wear"]}))
"""


def _env(cache: Path, **extra: str) -> dict[str, str]:
    return dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(ROOT), **extra)


def test_cold_stages_follow_the_cache(monkeypatch):
    cached: set[str] = set()
    monkeypatch.setattr(precompile, "_cached", lambda m, f: f"{m}.{f}" in cached)
    assert precompile.cold_stages(ALL) == ["stress_profile", "wear", "stress_xz"]
    assert precompile.cold_stages(["contact", "wear"]) == ["wear"]
    assert precompile.cold_stages(["contact", "vtk"]) == []
    cached.update(f"{m}.{f}" for m, f in precompile.PROBES["stress_profile"])
    assert precompile.cold_stages(ALL) == ["wear", "stress_xz"]  # the XZ plane comes along
    cached.update(f"{m}.{f}" for m, f in precompile.PROBES["wear"])
    assert precompile.cold_stages(ALL) == []  # nothing waited for is cold: no work for the XZ plane


def test_offered_stages_are_none_once_this_process_has_the_kernels(monkeypatch):
    loaded: set[str] = set()
    monkeypatch.setattr(precompile, "_loaded", lambda m, f: f"{m}.{f}" in loaded)
    assert precompile.offered_stages(ALL) == ["stress_profile", "wear", "stress_xz"]
    assert precompile.offered_stages(["contact", "vtk"]) == []
    loaded.update(f"{m}.{f}" for m, f in precompile.PROBES["stress_profile"])
    assert precompile.offered_stages(ALL) == ["stress_profile", "wear", "stress_xz"]  # wear is not loaded
    loaded.update(f"{m}.{f}" for m, f in precompile.PROBES["wear"])
    assert precompile.offered_stages(ALL) == []


def _child(args: list[str], cache: Path, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, env=_env(cache), cwd=cwd,
                          timeout=600)


def test_child_fills_an_empty_cache_stage_by_stage(tmp_path):
    cache, child = tmp_path / "cache", ["-m", "elastowear.runtime.precompile"]
    proc = _child([*child, "wear", "stress_xz", "stress_profile"], cache, tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["stress_profile", "wear", "stress_xz"]  # in CHILD_ORDER
    code = f"from elastowear.runtime import precompile; print(precompile.cold_stages({ALL!r}))"
    check = _child(["-c", code], cache, tmp_path)
    assert check.returncode == 0, check.stderr
    assert check.stdout.strip() == "[]"  # every probe kernel is now cached
    again = _child([*child, "stress_profile", "wear"], cache, tmp_path)
    assert again.returncode == 0 and again.stdout.split() == ["stress_profile", "wear"]  # nothing to do


@pytest.mark.skipif(precompile.usable_cpus() < 2, reason="the child is not started on a single CPU")
def test_cold_run_compiles_no_waited_kernel_and_gives_the_same_result(tmp_path):
    runs = {}
    for name, extra in (("with", {}), ("without", {precompile.ENV: "0"})):
        proc = subprocess.run([sys.executable, "-c", RUN, str(tmp_path / f"out_{name}")], capture_output=True,
                              text=True, env=_env(tmp_path / f"cache_{name}", **extra), cwd=tmp_path,
                              timeout=600)
        assert proc.returncode == 0, proc.stderr
        runs[name] = json.loads(proc.stdout.strip().splitlines()[-1])
    assert not any(runs["with"]["misses"].values()), runs["with"]["misses"]
    assert all(runs["without"]["misses"].values()), runs["without"]["misses"]  # the probes are called
    for key in ("stress", "wear"):  # the same kernels: the same numbers
        assert runs["with"][key] == runs["without"][key]


def test_child_that_cannot_start_or_fails_is_not_waited_for(monkeypatch):
    monkeypatch.setattr(precompile, "usable_cpus", lambda: 2)
    monkeypatch.setattr(sys, "executable", "/nonexistent/python")
    with precompile.Precompiler(["stress_profile"]) as pre:
        assert pre.proc is None and not pre.wait("stress_profile")
    monkeypatch.setattr(sys, "executable", "/bin/false")
    t0 = time.perf_counter()
    with precompile.Precompiler(["stress_profile", "wear"]) as pre:
        assert pre.wait("stress_profile") and pre.wait("wear")
    assert time.perf_counter() - t0 < 30.0  # the exit ends the wait, not WAIT_LIMIT
    assert pre.proc.returncode == 1


def test_no_child_when_disabled_on_one_cpu_or_nothing_is_offered(monkeypatch):
    monkeypatch.setenv(precompile.ENV, "0")
    with precompile.Precompiler(["stress_profile"]) as pre:
        assert pre.proc is None
    monkeypatch.delenv(precompile.ENV)
    monkeypatch.setattr(precompile, "usable_cpus", lambda: 1)
    with precompile.Precompiler(["stress_profile"]) as pre:
        assert pre.proc is None
    monkeypatch.setattr(precompile, "usable_cpus", lambda: 2)
    with precompile.Precompiler([]) as pre:
        assert pre.proc is None and not pre.wait("stress_profile")


def test_close_stops_a_running_child(monkeypatch, tmp_path):
    monkeypatch.setattr(precompile, "usable_cpus", lambda: 2)
    slow = tmp_path / "slow"
    slow.write_text("#!/bin/sh\nexec sleep 60\n")
    slow.chmod(0o755)
    monkeypatch.setattr(sys, "executable", str(slow))  # a child that never prints its stage
    t0 = time.perf_counter()
    pre = precompile.Precompiler(["stress_profile"])
    assert pre.proc is not None and pre.proc.poll() is None
    pre.close()
    assert pre.proc.returncode is not None and time.perf_counter() - t0 < 30.0
