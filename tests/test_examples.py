"""The example scripts run as documented (quick mode) and keep the output contract: all-or-nothing
output, an existing result refused, finite tables. Guards against examples that rot when the API moves."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def load(name: str):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_fig5_from_python(tmp_path, capsys):
    ex = load("fig5_from_python")
    out = tmp_path / "fig5"
    assert ex.main(["--out", str(out), "--quick"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["fig5.csv", "fig5.png"]
    table = np.genfromtxt(out / "fig5.csv", delimiter=",", names=True)
    assert list(table["velocity"]) == sorted(ex.PRESETS)
    assert np.all(np.isfinite(table["incubation_path"]))
    # the paper's Fig. 5 trend that holds on the Deborah-scaled family: higher V, shorter incubation
    assert np.all(np.diff(table["incubation_path"]) < 0)
    with pytest.raises(Exception, match="not empty"):
        ex.main(["--out", str(out), "--quick"])
