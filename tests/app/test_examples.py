"""The example scripts run as documented (quick mode) and keep the output contract: all-or-nothing
output, an existing result refused, finite tables. Guards against examples that rot when the API moves."""

from __future__ import annotations

import csv
import importlib.util
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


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
    th = tmp_path / "fig5_th"
    assert ex.main(["--out", str(th), "--quick", "--law", "threshold"]) == 0
    table_th = np.genfromtxt(th / "fig5.csv", delimiter=",", names=True)
    # a threshold can only lengthen the incubation: S'* = L'(1 - Q0)/(max - th)^m > L'(1 - Q0)/max^m
    assert np.all(table_th["incubation_path"] > table["incubation_path"])


def test_mu_v_t_quick(tmp_path):
    ex = load("mu_v_t")
    out = tmp_path / "mu"
    assert ex.main(["--quick", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["mu_v_t.csv", "mu_v_t.png"]
    table = np.genfromtxt(out / "mu_v_t.csv", delimiter=",", names=True)
    assert len(table) == 3 * 6  # three temperatures x five decades at one speed per decade
    assert np.all(np.isfinite(table["mu"])) and np.all(table["mu"] > 0)
    w = ex.WLF
    peaks = {}
    for T in ex.TEMPERATURES:
        sel = table[table["T"] == T]
        log_a = -w["C1"] * (T - w["T_ref"]) / (w["C2"] + T - w["T_ref"])
        assert np.allclose(np.log10(sel["a_T"]), log_a, rtol=0, atol=1e-12)
        assert np.allclose(sel["a_T_V"], sel["a_T"] * sel["V"], rtol=1e-15)
        peaks[T] = sel["V"][np.argmax(sel["mu"])]
    # hotter rubber relaxes faster: the friction maximum moves to higher speeds
    assert peaks[0.0] < peaks[20.0] < peaks[40.0]
    with pytest.raises(Exception, match="not empty"):
        ex.main(["--quick", "--out", str(out)])


def test_coating_wear_marks_the_worn_through_events(tmp_path, capsys, monkeypatch):
    ex = load("coating_wear")
    monkeypatch.setattr(ex, "QUICK", {"mesh.cells": 12, "stress.points": 60, "wear.resolution": 12,
                                      "wear.thinning_tolerance": 0.05})
    out = tmp_path / "coatings"
    assert ex.main(["--out", str(out), "--quick"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["coatings.csv", "coatings.png"]
    with open(out / "coatings.csv", encoding="utf-8", newline="") as f:
        rows = {r["body"]: r for r in csv.DictReader(f)}
    assert set(rows) == set(ex.BODIES)
    for body in ("t = 2 a_long", "t = 10 a_long"):
        # both coatings wear through before the path end, after their incubation, with profiles solved
        assert float(rows[body]["incubation_path"]) < float(rows[body]["worn_through_path"]) < 10.0
        assert int(rows[body]["thinning_solves"]) >= 3
    # the thinner coating is gone first; the half-space never wears through
    through = {body: float(rows[body]["worn_through_path"]) for body in ("t = 2 a_long", "t = 10 a_long")}
    assert through["t = 2 a_long"] < through["t = 10 a_long"]
    assert str(rows["half-space"]["worn_through_path"]) == "none"
    assert "worn through at" in capsys.readouterr().out
