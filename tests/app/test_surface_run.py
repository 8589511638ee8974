"""``elastowear run`` on height maps: the three measured files (units, detrending, the missing-data rule)
and a synthetic surface give contact, stress and wear outputs, VTK and plots; every figure of the summary
is recomputed from the written files; damaged files are refused naming the key."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import scipy.ndimage as ndi

import elastowear as ew
from elastowear.scene import SceneError, load_scene

MATERIAL = {"E_long": 1.0, "nu": 0.45, "c": 3.0, "lambdas": [0.05]}
ALL = ["contact", "stress_profile", "stress_xz", "wear", "vtk", "plots"]
#: (file, scene length unit, mesh.coarsen, nominal pressure / E_long, needs SurfaceTopography); the
#: instrument files run with the slow tests (the full `elastowear validate` runs those)
FILES = [
    ("matrix-3.txt", "um", 2, 0.004, False),
    pytest.param("mi-1.mi", "um", 2, 0.0005, True, marks=pytest.mark.slow),
    pytest.param("sur-2.sur", "mm", 4, 0.00002, True, marks=pytest.mark.slow),
]


def _scene(path: Path, unit: str, coarsen: int, pressure: float, want=ALL, **surface) -> dict:
    return {"title": path.name, "material": MATERIAL,
            "surface": {"file": str(path), "length_unit": unit, "detrend": "plane", "missing": "fill",
                        "periodic": False, **surface},
            "sliding": {"pressure": pressure, "velocity": 0.2}, "mesh": {"coarsen": coarsen},
            "stress": {"points": 40}, "wear": {"path": 2.0}, "output": {"want": want}}


@pytest.mark.parametrize("name, unit, coarsen, pressure, extra", FILES)
def test_each_measured_file_runs_every_stage(topography_dir, tmp_path, name, unit, coarsen, pressure, extra):
    if extra:
        pytest.importorskip("SurfaceTopography")
    out = tmp_path / "run"
    res = ew.run(_scene(topography_dir / name, unit, coarsen, pressure), out=out, progress=False)
    s = json.loads((out / "summary.json").read_text())
    assert sorted(s["files"]) == sorted(p.name for p in out.iterdir())
    for f in ("pressure.npz", "pressure.vti", "stress_xz.vti", "contact_spots.png", "wear_curve.csv"):
        assert f in s["files"]
    c = s["contact"]
    assert 0.0 < c["area_fraction"] < 0.5 and c["patches"] >= 1 and c["residual"] <= 1e-6
    read = s["scene"]["surface"]["read"]
    assert read["detrend"] == "plane" and read["length_unit"] in (unit, unit.replace("u", "µ"))
    _recompute(out, s)
    assert res.summary["contact"]["max_pressure"] == pytest.approx(c["max_pressure"], rel=0, abs=0)


def _recompute(out: Path, s: dict) -> None:
    """Every figure of the summary rebuilt from pressure.npz, stress_profile.csv and wear_curve.csv."""
    with np.load(out / "pressure.npz") as z:
        p, gap, h, labels, x, y = (z[k] for k in ("pressure", "gap", "heights", "labels", "x", "y"))
    d = float(x[1] - x[0])
    assert np.allclose(np.diff(x), d, rtol=1e-12, atol=0) and np.allclose(np.diff(y), d, rtol=1e-12, atol=0)
    c = s["contact"]
    P = p.sum() * d * d
    # solver-tolerance bound (docs/testing.md): measured 1.2e-9
    assert P == pytest.approx(c["load"], rel=1e-6)
    assert p.max() == pytest.approx(c["max_pressure"], rel=1e-12)
    assert np.mean(p > 0) == pytest.approx(c["area_fraction"], rel=1e-12)
    assert np.all(gap[p > 0] == 0) and np.all(gap >= -1e-6 * np.ptp(h))
    assert gap.mean() == pytest.approx(c["mean_gap"], rel=1e-9)
    periodic = bool(c["periodic"])
    n_spots = ndi.label(p > 0)[1]
    assert c["patches"] <= n_spots and (periodic or c["patches"] == n_spots)
    assert labels.max() == c["patches"]
    # mu = T / P, T = -sum p dh/dx d^2 (physics.md §8), central differences
    dhdx = (np.roll(h, -1, 0) - np.roll(h, 1, 0)) / (2 * d) if periodic else np.gradient(h, d, axis=0,
                                                                                        edge_order=2)
    # solver-tolerance bound (docs/testing.md): measured 1.2e-9
    assert -(p * dhdx).sum() * d * d / P == pytest.approx(c["friction_coefficient"], rel=1e-6, abs=1e-12)
    prof = np.genfromtxt(out / "stress_profile.csv", delimiter=",", names=True)
    k = int(np.argmax(prof["sigma_p"]))
    st = s["stress"]
    assert prof["sigma_p"][k] == pytest.approx(st["max_reduced_stress"], rel=1e-9)
    E_long = s["derived"]["E_long"]
    assert prof["sigma_p"][k] / E_long == pytest.approx(st["max_reduced_stress_over_E_long"], rel=1e-9)
    assert prof["depth"][k] == pytest.approx(st["depth_of_max"], rel=1e-9)
    assert st["track"] == pytest.approx(y[st["track_line"]], rel=1e-12)
    wear = np.genfromtxt(out / "wear_curve.csv", delimiter=",", names=True)
    assert wear["path"][-1] == pytest.approx(s["scene"]["wear"]["path"], rel=1e-9)
    assert np.all(np.diff(wear["wear"]) >= 0) and np.all(np.diff(wear["path"]) >= 0)  # jumps at events


def test_a_synthetic_periodic_surface_in_every_stage(tmp_path):
    synth = {"size": [1.0, 1.0], "pixels": [64, 64], "hurst": 0.8, "rms_slope": 0.05, "short_cutoff": 0.0625,
             "long_cutoff": 0.25, "seed": 3}
    scene = {"material": MATERIAL, "output": {"want": ALL}, "stress": {"points": 40}, "wear": {"path": 2.0},
             "surface": {"synthetic": synth},
             "sliding": {"pressure": 0.002, "velocity": 0.5}}
    out = tmp_path / "r"
    ew.run(scene, out=out, progress=False)
    s = json.loads((out / "summary.json").read_text())
    assert s["contact"]["periodic"] is True and s["wear"]["cycle_rule"] == "rainflow"
    assert s["wear"]["load_history_length"] == pytest.approx(1.0, rel=1e-12)
    _recompute(out, s)
    # the resolved scene reruns to the same numbers
    again = ew.run(s["scene"], progress=False).summary
    assert again["contact"]["max_pressure"] == pytest.approx(s["contact"]["max_pressure"], rel=1e-9)


def test_translation_by_whole_pixels_rolls_a_periodic_solution(tmp_path):
    """A periodic map rolled by (3, 5) pixels: pressure rolled, every scalar unchanged."""
    from elastowear.topography import SyntheticSpec, synthesise
    spec = SyntheticSpec(size=(1.0, 1.0), pixels=(32, 32), hurst=0.8, short_cutoff=0.125, long_cutoff=0.5,
                         seed=2, rms_height=None, rms_slope=0.05)
    h = synthesise(spec)
    base = {"material": MATERIAL, "sliding": {"pressure": 0.002, "velocity": 0.5},
            "output": {"want": ["contact"]}}
    runs = []
    for shift in ((0, 0), (3, 5)):
        f = tmp_path / f"h{shift[0]}.npy"
        np.save(f, np.roll(h, shift, axis=(0, 1)))
        runs.append(ew.run({**base, "surface": {"file": str(f), "pixel_size": 1.0 / 32, "periodic": True,
                                                "detrend": "none"}}, progress=False))
    a, b = runs
    assert np.array_equal(a.pressure_x, np.arange(32) / 32)
    assert np.array_equal(a.pressure_y, np.arange(32) / 32)
    # solver-tolerance bound (docs/testing.md): measured 1.0e-8 x it
    assert np.allclose(np.roll(a.pressure, (3, 5), axis=(0, 1)), b.pressure, rtol=0,
                       atol=1e-7 * a.pressure.max())
    for key in ("approach", "max_pressure", "area_fraction", "patches", "friction_coefficient"):
        # solver-tolerance bound (docs/testing.md): measured 7.4e-16
        assert b.summary["contact"][key] == pytest.approx(a.summary["contact"][key], rel=1e-6, abs=1e-12)


@pytest.fixture()
def matrix(topography_dir, tmp_path) -> Path:
    dst = tmp_path / "m.txt"
    shutil.copy(topography_dir / "matrix-3.txt", dst)
    return dst


def test_damaged_copies_are_refused_naming_the_key(matrix, tmp_path):
    lines = matrix.read_text().splitlines()
    # a NaN patch, with missing = "refuse"
    nan = tmp_path / "nan.txt"
    body = [ln.split("\t") for ln in lines if not ln.startswith("#")]
    for r in range(10, 14):
        body[r][20:24] = ["nan"] * 4
    nan.write_text("\n".join([ln for ln in lines if ln.startswith("#")] + ["\t".join(r) for r in body]))
    with pytest.raises(SceneError, match=r"surface\.missing"):
        load_scene(_scene(nan, "um", 2, 0.004, missing="refuse"))
    # truncated: the last row cut in half
    cut = tmp_path / "cut.txt"
    text = matrix.read_text()
    cut.write_text(text[: len(text) - len(lines[-1]) // 2])
    with pytest.raises(SceneError, match=r"surface\.file"):
        load_scene(_scene(cut, "um", 2, 0.004))
    # a wrong extension: a text matrix named as a numpy file
    wrong = tmp_path / "m.npy"
    shutil.copy(matrix, wrong)
    with pytest.raises(SceneError, match=r"surface\.file"):
        load_scene(_scene(wrong, "um", 2, 0.004))
    # a file with units but no length_unit
    s = _scene(matrix, "um", 2, 0.004)
    del s["surface"]["length_unit"]
    with pytest.raises(SceneError, match=r"surface\.length_unit"):
        load_scene(s)


def test_surface_keys_are_checked_against_the_scene():
    synth = {"synthetic": {"size": [1.0, 1.0], "pixels": [32, 32], "hurst": 0.8, "rms_slope": 0.05,
                           "short_cutoff": 0.125, "long_cutoff": 0.5, "seed": 1}}
    with pytest.raises(SceneError, match="asperities"):
        load_scene({"surface": synth, "asperities": {"count": 1}})
    with pytest.raises(SceneError, match="sliding.pressure"):
        load_scene({"surface": synth, "sliding": {"pressure": 0.01, "load": 0.1}})
    with pytest.raises(SceneError, match="sliding.pressure"):
        load_scene({"sliding": {"pressure": 0.01}})
    with pytest.raises(SceneError, match="mesh.refine"):
        load_scene({"mesh": {"refine": 2}})
    sc = load_scene({"surface": synth, "sliding": {"pressure": 0.01}})
    assert sc.sliding.load == pytest.approx(0.01, rel=1e-12)  # the map's area is 1
    assert sc.is_map and sc.to_dict()["sliding"].get("pressure") == 0.01


def test_layer_keys_are_checked():
    base = {"asperities": {"count": 1}, "mesh": {"cells": 16}, "sliding": {"velocity": 0.0}}
    with pytest.raises(SceneError, match=r"material\.thickness"):
        load_scene({**base, "material": {"E_long": 1.0, "nu": 0.45, "thickness": 0.005}})  # < 4 cells
    with pytest.raises(SceneError, match=r"material\.thickness"):
        load_scene({**base, "material": {"E_long": 1.0, "nu": 0.45, "thickness": -1.0}})
    with pytest.raises(SceneError, match=r"material\.base"):
        load_scene({**base, "material": {"E_long": 1.0, "nu": 0.45, "base": "bonded"}})
    with pytest.raises(SceneError, match=r"material\.base"):
        load_scene({**base, "material": {"E_long": 1.0, "nu": 0.45, "thickness": 1.0, "base": "glued"}})
    mat = load_scene({**base, "material": {"E_long": 1.0, "nu": 0.45, "thickness": 1.0}}).material.build()
    assert (mat.thickness, mat.base) == (1.0, "bonded")
