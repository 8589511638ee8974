"""Import-time structure (the start-up of every command and of each sweep worker): the heavy modules
are imported by the stage that needs them, not by the command line or the scene.

Each check runs in a fresh interpreter (``sys.modules`` of this test process is shared by every test)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

#: Imported by no command before a stage needs it: scipy.signal (rare paths only), scipy.optimize (DMA
#: fits and the refinement of the stress maximum), numba (the compiled stages), matplotlib (plots), Dask
#: (sweeps that run a cluster), pyvista (vtk).
HEAVY = ("scipy.signal", "scipy.optimize", "numba", "matplotlib", "dask", "distributed", "pyvista")


def _loaded(code: str) -> dict[str, bool]:
    prog = f"import sys, json\n{code}\nprint(json.dumps({{m: m in sys.modules for m in {HEAVY!r}}}))"
    out = subprocess.run([sys.executable, "-c", prog], capture_output=True, text=True, check=True).stdout
    return json.loads(out.splitlines()[-1])


def test_command_line_and_scenes_import_nothing_heavy():
    loaded = _loaded("import elastowear, elastowear.cli, elastowear.sweep.run\n"
                     "elastowear.load_scene('fig2'); elastowear.presets()\n"
                     "from elastowear.sweep.spec import load_sweep; load_sweep('examples/sweep_fig6.toml')")
    assert not any(loaded.values()), [m for m, v in loaded.items() if v]


@pytest.mark.parametrize("want, needed", [
    (["contact", "stress_profile", "wear"], {"numba", "scipy.optimize"}),
    (["contact", "plots"], {"numba", "matplotlib"}),
])
def test_a_run_imports_what_its_stages_need(tmp_path, want, needed):
    loaded = _loaded(f"import elastowear as ew\new.run('fig2', want={want!r}, out={str(tmp_path / 'r')!r},"
                     " progress=False, set={'mesh.cells': 12})")
    assert {m for m, v in loaded.items() if v} == needed
