"""The numba cache works where the installed package is read-only: ``bem._runtime.numba_cache`` sends it
to the user cache directory, and a second process loads the kernels from there instead of compiling."""

from __future__ import annotations

import ctypes
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from bem._runtime import numba_cache

ROOT = Path(__file__).resolve().parents[2]
CHILD = """
import json, os
import numpy as np
from bem.operator import influence
influence.cell_integral(np.array([0.5, 3.0]), np.array([0.25, 1.0]), 1.0)
st = influence._cell1_points.stats
print(json.dumps({"dir": os.environ.get("NUMBA_CACHE_DIR"), "hits": sum(st.cache_hits.values()),
                  "misses": sum(st.cache_misses.values())}))
"""
#: Linux capabilities that let root write regardless of permissions (CAP_DAC_OVERRIDE,
#: CAP_DAC_READ_SEARCH, CAP_FOWNER): dropped in the child so that a read-only tree is read-only for it.
_CAPS = (1, 2, 3)
_PR_CAPBSET_DROP = 24


def _drop_root_write_caps() -> None:
    libc = ctypes.CDLL(None, use_errno=True)
    for cap in _CAPS:
        if libc.prctl(_PR_CAPBSET_DROP, cap, 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP)")


def _make_read_only(tree: Path) -> None:
    for p in [tree, *tree.rglob("*")]:
        p.chmod(0o555 if p.is_dir() else 0o444)


def _run(site: Path, home: Path, preexec) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "PYTHONPATH")}
    env.update(PYTHONPATH=str(site), HOME=str(home), XDG_CACHE_HOME=str(home / "xdg"))
    proc = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, env=env,
                          cwd=home, preexec_fn=preexec, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(sys.platform != "linux", reason="read-only install simulated with Linux permissions")
def test_read_only_install_caches_in_the_user_directory(tmp_path):
    site, home = tmp_path / "site", tmp_path / "home"
    shutil.copytree(ROOT / "bem", site / "bem", ignore=shutil.ignore_patterns("__pycache__"))
    home.mkdir()
    _make_read_only(site)
    preexec = _drop_root_write_caps if os.geteuid() == 0 else None
    probe = subprocess.run([sys.executable, "-c", f"open({str(site / 'x')!r}, 'w')"], preexec_fn=preexec,
                           capture_output=True)
    if probe.returncode == 0:
        pytest.skip("cannot make a directory read-only for a child process here")
    try:
        first = _run(site, home, preexec)
        second = _run(site, home, preexec)
    finally:
        for p in [site, *site.rglob("*")]:
            p.chmod(0o755 if p.is_dir() else 0o644)
    expected = home / "xdg" / "elastowear" / "numba"
    assert first["dir"] == second["dir"] == str(expected)
    assert first["misses"] >= 1 and first["hits"] == 0  # compiled, and written to the user directory
    assert second["hits"] >= 1 and second["misses"] == 0  # loaded from there, nothing compiled
    assert list(expected.rglob("*.nbi")) and not list(site.rglob("*.nbi"))


def test_cache_dir_rule(tmp_path, monkeypatch):
    """Writable package: numba's default; read-only: the XDG user directory; neither: the temp directory;
    NUMBA_CACHE_DIR given: left alone."""
    pkg = tmp_path / "pkg"
    writable: set[Path] = set()
    monkeypatch.setattr(numba_cache, "_writable", lambda d: any(d.is_relative_to(w) for w in writable))
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.setattr(numba_cache.tempfile, "gettempdir", lambda: str(tmp_path / "tmp"))
    writable.add(pkg)
    assert numba_cache.choose_cache_dir(pkg) is None
    writable.clear()
    writable.update({tmp_path / "xdg", tmp_path / "tmp"})
    assert numba_cache.choose_cache_dir(pkg) == tmp_path / "xdg" / "elastowear" / "numba"
    writable.discard(tmp_path / "xdg")
    assert numba_cache.choose_cache_dir(pkg).parent == tmp_path / "tmp"
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))
    assert numba_cache.choose_cache_dir(pkg) is None
