"""The examples run (quick mode) and produce what they promise."""

from __future__ import annotations

import csv
import importlib.util
from pathlib import Path

import numpy as np

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _module(name: str):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_mu_v_t_quick(tmp_path):
    mod = _module("mu_v_t")
    assert mod.main(["--quick", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "mu_v_t.png").stat().st_size > 10_000
    with open(tmp_path / "mu_v_t.csv", encoding="utf-8") as fh:
        rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(fh)]
    assert len(rows) == 3 * 6  # three temperatures x five decades at one speed per decade
    mu = np.array([r["mu"] for r in rows])
    assert np.all(np.isfinite(mu)) and np.all(mu > 0)
    w = mod.WLF
    peaks = {}
    for T in mod.TEMPERATURES:
        sel = [r for r in rows if r["T"] == T]
        log_a = -w["C1"] * (T - w["T_ref"]) / (w["C2"] + T - w["T_ref"])
        assert all(abs(np.log10(r["a_T"]) - log_a) < 1e-12 for r in sel)
        assert all(abs(r["a_T_V"] / (r["a_T"] * r["V"]) - 1) < 1e-15 for r in sel)
        peaks[T] = sel[int(np.argmax([r["mu"] for r in sel]))]["V"]
    # hotter rubber relaxes faster: the friction maximum moves to higher speeds
    assert peaks[0.0] < peaks[20.0] < peaks[40.0]
