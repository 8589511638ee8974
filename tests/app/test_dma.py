"""``[material] dma = "file.csv"``: file format, path rule, derived output, bad files -> exit 2."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bem.material.prony import RelaxationSeries, RelaxationTerm
from elastowear import cli
from elastowear.scene import SceneError, derived, load_scene
from elastowear.scene.dma import MasterCurveError, read_master_curve, write_master_curve

SERIES = RelaxationSeries(2.94, tuple(RelaxationTerm(e, t) for e, t in
                                      [(1.0, 3e-4), (2.0, 3e-3), (3.0, 3e-2), (2.0, 0.3), (1.0, 3.0)]))
FREQ_HZ = np.logspace(-3, 4, 36)


def good_curve(path, unit: str = "Hz") -> None:
    omega = 2 * np.pi * FREQ_HZ
    e = SERIES.complex_modulus(omega)
    write_master_curve(path, FREQ_HZ if unit == "Hz" else omega, e.real, e.imag, unit=unit,
                       modulus_unit="MPa")


def scene_file(tmp_path, dma: str, **material) -> str:
    path = tmp_path / "scene.toml"
    path.write_text(tomli_w.dumps({"material": {"dma": dma, **material}, "asperities": {"count": 1},
                                   "sliding": {"load": 0.04, "velocity": 0.5}, "mesh": {"cells": 12},
                                   "output": {"want": ["contact"]}}))
    return str(path)


def test_dma_scene_runs_with_path_relative_to_the_scene_file(tmp_path, capsys, monkeypatch):
    (tmp_path / "data").mkdir()
    good_curve(tmp_path / "data" / "master.csv")
    scene = scene_file(tmp_path, "data/master.csv")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # the path is taken from the scene file's directory, not the cwd
    rc = cli.main(["run", scene, "--out", str(tmp_path / "out"), "--no-progress"])
    assert rc == 0, capsys.readouterr().err
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    d = summary["derived"]
    assert summary["scene"]["material"]["dma"] == str(tmp_path / "data" / "master.csv")
    fit = d["dma_fit"]
    assert fit["points"] == 36 and fit["frequency_unit"] == "Hz" and fit["modulus_unit"] == "MPa"
    assert fit["per_decade"] == 2 and fit["storage_max_rel_error"] < 0.02 and fit["loss_max_rel_error"] < 0.02
    assert d["conversion"]["max_rel_diff"] < 1e-12 and d["conversion"]["decades"] >= 12
    assert len(d["creep"]) == len(d["relaxation"]["terms"]) == fit["terms_kept"]
    # the fitted plateau E_inf: measured 4e-4 off the true one (the fit's error at the rubbery end)
    assert d["E_long"] == pytest.approx(2.94, rel=2e-3) and d["a_T"] == 1.0
    assert summary["contact"]["friction_coefficient"] > 0


def test_hz_and_rad_per_s_give_the_same_material(tmp_path):
    good_curve(tmp_path / "hz.csv", "Hz")
    good_curve(tmp_path / "rad.csv", "rad/s")
    a = load_scene({"material": {"dma": str(tmp_path / "hz.csv")}}).material.build()
    b = load_scene({"material": {"dma": str(tmp_path / "rad.csv")}}).material.build()
    assert np.allclose(a.lam, b.lam, rtol=1e-9) and np.allclose(a.k, b.k, rtol=1e-9)  # measured 0.0


def test_header_variants_comments_and_descending_order(tmp_path):
    e = SERIES.complex_modulus(2 * np.pi * FREQ_HZ)
    cols = (FREQ_HZ[::-1].tolist(), e.real[::-1].tolist(), e.imag[::-1].tolist())
    rows = "\n".join(f"{s!r}, {f!r}, 7, {lo!r}" for f, s, lo in zip(*cols, strict=True))
    path = tmp_path / "c.csv"
    path.write_text(f"# master curve at 20 C\n\nE_STORAGE, Frequency (rad/s), extra, e_loss\n{rows}\n")
    curve = read_master_curve(path)
    assert curve.frequency_unit == "rad/s" and curve.modulus_unit is None
    assert np.all(np.diff(curve.omega) > 0) and np.allclose(curve.omega, FREQ_HZ, rtol=1e-12, atol=0)
    path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())  # spreadsheet export with a UTF-8 BOM
    assert np.array_equal(read_master_curve(path).storage, curve.storage)


def test_dma_per_decade_key_and_exclusions(tmp_path):
    good_curve(tmp_path / "m.csv")
    s = load_scene({"material": {"dma": str(tmp_path / "m.csv"), "dma_terms_per_decade": 3}})
    assert derived(s)["dma_fit"]["per_decade"] == 3
    with pytest.raises(SceneError, match="material.E_long = 2.0: E and E_long follow from material.dma"):
        load_scene({"material": {"dma": str(tmp_path / "m.csv"), "E_long": 2.0}})
    with pytest.raises(SceneError, match="material.relaxation = given together with material.dma"):
        load_scene({"material": {"dma": str(tmp_path / "m.csv"), "relaxation": {"E_inf": 1.0}}})
    # --set material.dma on a preset (E_long + c + lambdas) drops them
    s = load_scene({"material": {"E_long": 2.94, "c": 5.0, "lambdas": [1.0]}},
                   [f"material.dma={json.dumps(str(tmp_path / 'm.csv'))}"])
    assert s.material.c is None and s.material.E_long is None


def _lines(header: str, rows: list[str]) -> str:
    return "\n".join([header, *rows]) + "\n"


GOOD_ROWS = [f"{f}, {3.0 + f}, 0.5" for f in (0.01, 0.1, 1.0, 10.0, 100.0, 1000.0)]
BAD_FILES = [
    ("missing column", _lines("frequency [Hz], E_storage", GOOD_ROWS), "missing column(s) e_loss"),
    ("no frequency unit", _lines("frequency, E_storage, E_loss", GOOD_ROWS), "frequency unit ''"),
    ("unknown unit", _lines("frequency [kHz], E_storage, E_loss", GOOD_ROWS), "frequency unit 'kHz'"),
    ("negative modulus", _lines("frequency [Hz], E_storage, E_loss", [*GOOD_ROWS, "5e3, -2.0, 0.5"]),
     "line 8: E_storage = -2.0 is negative"),
    ("zero loss", _lines("frequency [Hz], E_storage, E_loss", [*GOOD_ROWS, "1e4, 9.0, 0.0"]),
     "E_loss = 0.0 is zero"),
    ("repeated frequency", _lines("frequency [Hz], E_storage, E_loss", [*GOOD_ROWS[:3], "1000.0, 4.0, 0.5",
                                                                       *GOOD_ROWS[3:]]),
     "line 8: frequency 1000.0 repeats line 5"),
    ("too few points", _lines("frequency [Hz], E_storage, E_loss", GOOD_ROWS[:4]), "too few points: 4"),
    ("not a number", _lines("frequency [Hz], E_storage, E_loss", [*GOOD_ROWS, "2e4, abc, 0.5"]),
     "line 8: expected numbers"),
    ("nan", _lines("frequency [Hz], E_storage, E_loss", [*GOOD_ROWS, "2e4, nan, 0.5"]), "non-finite"),
    ("empty", "# nothing here\n", "empty"),
    ("fewer points than unknowns", _lines("frequency [Hz], E_storage, E_loss",
                                          [f"{10.0**k}, {10 + k}, 0.5" for k in range(-3, 5)]),
     "cannot be fitted: 8 data points"),
]


@pytest.mark.parametrize(("kind", "text", "problem"), BAD_FILES, ids=[b[0] for b in BAD_FILES])
def test_bad_dma_file_exits_2_naming_file_and_problem(tmp_path, capsys, kind, text, problem):
    (tmp_path / "bad.csv").write_text(text)
    rc = cli.main(["run", scene_file(tmp_path, "bad.csv"), "--out", str(tmp_path / "out"), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2
    assert f"material.dma = {tmp_path / 'bad.csv'}" in err and "bad.csv" in err and problem in err, err
    assert not (tmp_path / "out").exists()


def test_missing_and_unreadable_files_exit_2(tmp_path, capsys):
    rc = cli.main(["run", scene_file(tmp_path, "nowhere.csv"), "--out", str(tmp_path / "out")])
    assert rc == 2 and "nowhere.csv': not found" in capsys.readouterr().err
    (tmp_path / "binary.csv").write_bytes(b"\xff\xfe\x00frequency")
    rc = cli.main(["run", scene_file(tmp_path, "binary.csv"), "--out", str(tmp_path / "out")])
    assert rc == 2 and "binary.csv': cannot be read" in capsys.readouterr().err
    os.mkdir(tmp_path / "adir.csv")
    rc = cli.main(["run", scene_file(tmp_path, "adir.csv"), "--out", str(tmp_path / "out")])
    assert rc == 2 and "adir.csv': is a directory" in capsys.readouterr().err


def test_example_dma_scene(monkeypatch, tmp_path):
    # examples/rubber_dma.toml: the master curve of the mu_v_t rubber written to 6 digits; terms on the grid,
    # so the fit recovers the series to the file's rounding (~1e-6).
    monkeypatch.chdir(tmp_path)
    examples = Path(__file__).resolve().parents[2] / "examples"
    d = derived(load_scene(examples / "rubber_dma.toml"))
    assert d["dma_fit"]["storage_max_rel_error"] < 1e-5 and d["dma_fit"]["loss_max_rel_error"] < 1e-5
    big = sorted((t["tau"], t["E"]) for t in d["relaxation"]["terms"] if t["E"] > 1e-3)
    a_T = d["a_T"]
    # the fit recovers the synthetic series: times exactly (measured 0.0), moduli to 2.2e-6
    assert np.allclose([tau / a_T for tau, _ in big], [1e-3, 1e-2, 1e-1, 1.0], rtol=1e-12)
    assert np.allclose([e for _, e in big], [6.0, 5.0, 4.0, 3.0], rtol=1e-5)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.one_of(st.binary(max_size=300),
                 st.lists(st.lists(st.sampled_from(["1", "-2", "0", "nan", "1e3", "x", "", "frequency [Hz]",
                                                    "E_storage", "E_loss", "#"]), max_size=4), max_size=10)
                 .map(lambda rows: "\n".join(",".join(r) for r in rows).encode())))
def test_property_any_file_gives_a_curve_or_a_clear_error(tmp_path, content):
    # Whatever the bytes: a checked curve, or MasterCurveError naming the file (never another exception).
    path = tmp_path / "fuzz.csv"
    path.write_bytes(content)
    try:
        curve = read_master_curve(path)
    except MasterCurveError as exc:
        assert str(exc).startswith(f"DMA file {str(path)!r}: ")
    else:
        assert len(curve.omega) >= 5 and np.all(np.diff(curve.omega) > 0)
        assert np.all(curve.storage > 0) and np.all(curve.loss > 0)
