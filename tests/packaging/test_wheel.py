"""The built wheel holds every module and data file of the packages (an editable install
hides a subpackage missing from the wheel, which then installs fine and fails at ``elastowear run``).

The sources are copied to a temporary directory (without caches) and built there with ``pip wheel
--no-deps`` (an isolated build environment from the configured package index), so the check sees exactly
what a user's ``pip install .`` packages, and nothing is written into the checkout.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
#: The distribution's import packages (pyproject ``[tool.setuptools.packages.find]``).
PACKAGES = ("bem", "fem_check", "wear", "validation", "elastowear")
#: Generated files that are not part of the sources (Python and numba caches).
CACHES = ("__pycache__", "*.pyc", "*.nbi", "*.nbc")


def _source_files(root: Path) -> set[str]:
    """Every file under the package directories of ``root`` (posix paths relative to it), caches aside."""
    out = set()
    for pkg in PACKAGES:
        for p in (root / pkg).rglob("*"):
            rel = p.relative_to(root)
            if p.is_file() and "__pycache__" not in rel.parts and p.suffix not in (".pyc", ".nbi", ".nbc"):
                out.add(rel.as_posix())
    return out


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    src = tmp_path_factory.mktemp("src")
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    for pkg in PACKAGES:
        shutil.copytree(ROOT / pkg, src / pkg, ignore=shutil.ignore_patterns(*CACHES))
    dist = tmp_path_factory.mktemp("dist")
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", str(dist),
                           str(src)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"pip wheel failed:\n{proc.stdout}\n{proc.stderr}"
    wheels = list(dist.glob("elastowear-*.whl"))
    assert len(wheels) == 1, wheels
    return wheels[0]


def test_wheel_holds_every_package_file(wheel: Path) -> None:
    with zipfile.ZipFile(wheel) as zf:
        names = {n for n in zf.namelist() if ".dist-info/" not in n}
    expected = _source_files(ROOT)
    assert {"bem/stress/evaluate.py", "elastowear/presets/fig2.toml"} <= expected  # the listing works
    missing, extra = sorted(expected - names), sorted(names - expected)
    assert not missing, f"files of the packages missing from the wheel: {missing}"
    assert not extra, f"files in the wheel that are not package sources: {extra}"


def test_wheel_declares_the_console_script(wheel: Path) -> None:
    with zipfile.ZipFile(wheel) as zf:
        ep = next(n for n in zf.namelist() if n.endswith(".dist-info/entry_points.txt"))
        text = zf.read(ep).decode()
    assert "elastowear = elastowear.cli:console" in text
