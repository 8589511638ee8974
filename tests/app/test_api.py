"""The Python API (``import elastowear as ew``, docs/scene-format.md "Python API") and the package structure.

Guards against: an API run that differs from ``elastowear run`` (different defaults, overrides lost), an
in-memory run that writes files, a summary that is not exactly what summary.json holds, arrays that do
not match the files, bad input raising something else than the CLI's error, imports that break the
one-way dependencies elastowear -> wear -> bem (fem_check independent), and a package's ``__all__`` naming
what it does not define.
"""

from __future__ import annotations

import ast
import json
from pathlib import Path

import numpy as np
import pytest

import elastowear as ew
from elastowear import cli

ROOT = Path(__file__).resolve().parents[2]
WANT = ["contact", "stress_profile"]
QUICK = {"mesh.cells": 16, "stress.points": 60}


@pytest.fixture(scope="module")
def in_memory(tmp_path_factory):
    cwd = tmp_path_factory.mktemp("cwd")
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(cwd)
        res = ew.run("single", want=WANT, set=QUICK, progress=False)
    assert list(cwd.iterdir()) == []  # nothing written without out=
    return res


def test_same_numbers_as_the_cli(in_memory, tmp_path, capsys):
    out = tmp_path / "cli"
    argv = ["run", "single", "--out", str(out), "--no-progress", "--set", f"output.want={json.dumps(WANT)}"]
    argv += [a for k, v in QUICK.items() for a in ("--set", f"{k}={v}")]
    assert cli.main(argv) == 0
    on_disk = json.loads((out / "summary.json").read_text())
    for key in ("scene", "derived", "contact", "stress", "stress_xz", "wear", "files"):
        assert in_memory.summary[key] == on_disk[key], key  # same solver, same inputs: identical numbers
    assert in_memory.out is None


def test_out_writes_the_run_directory(tmp_path):
    res = ew.run("single", want=WANT, set=QUICK, out=tmp_path / "run", progress=False)
    assert res.out == tmp_path / "run"
    names = sorted(p.name for p in res.out.iterdir())
    assert names == sorted(res.summary["files"])
    assert json.loads((res.out / "summary.json").read_text()) == res.summary  # exactly the file's content
    cols = np.genfromtxt(res.out / "stress_profile.csv", delimiter=",", names=True)
    for k in res.profile.dtype.names:
        np.testing.assert_allclose(cols[k], res.profile[k], rtol=1e-15, atol=0)
    with pytest.raises(ew.SceneError, match="exists and is not empty"):
        ew.run("single", want=["contact"], set=QUICK, out=res.out, progress=False)


def test_arrays(in_memory):
    res = in_memory
    sol, h = res.contact, res.contact.h
    P = res.pressure
    assert P.shape == (len(res.pressure_x), len(res.pressure_y))
    # the pressure image integrates to the load (force balance of the solver, tolerance 1e-8)
    assert float(P.sum()) * h * h == pytest.approx(res.summary["contact"]["asperities"][0]["load"], rel=1e-12)
    assert float(P.sum()) * h * h == pytest.approx(sol.load, rel=1e-8)
    k = int(np.argmax(res.profile["sigma_p"]))
    # the summary's maximum is refined between the samples around the largest one
    z = res.profile["depth"]
    assert z[k - 1] < res.summary["stress"]["depth_of_max"] < z[k + 1]
    assert res.summary["stress"]["max_reduced_stress"] >= res.profile["sigma_p"][k]
    assert res.wear_curve is None and res.stress_xz is None  # not asked for


def test_wear_curve_and_xz():
    res = ew.run("single", want=["wear", "stress_xz"], set={**QUICK, "wear.path": 2.0}, progress=False)
    assert res.wear_curve.dtype.names == ("path", "wear")
    assert res.wear_curve["path"][-1] == pytest.approx(2.0, rel=1e-12)
    xz = res.stress_xz
    assert xz["stress"].shape == (len(xz["x"]), len(xz["z"]), 6)
    assert res.summary["stress_xz"]["max_reduced_stress"] >= float(xz["von_mises"].max())


def test_bad_input_is_the_cli_error(capsys):
    with pytest.raises(ew.SceneError) as api_err:
        ew.run("single", set={"wear.m": 30.0})
    assert cli.main(["run", "single", "--set", "wear.m=30.0"]) == 2
    assert str(api_err.value) in capsys.readouterr().err
    with pytest.raises(ew.SceneError, match="output.want"):
        ew.run("single", want=["contact", "everything"])
    with pytest.raises(ew.SceneError, match="not a preset name"):
        ew.load_scene("no-such-preset")


def test_load_scene_sources(tmp_path):
    assert "fig2" in ew.presets() and "single" in ew.presets()
    a = ew.load_scene("fig2", set={"sliding.velocity": 3.0})
    assert a.sliding.velocity == 3.0
    assert ew.load_scene("fig2", set=["sliding.velocity=3.0"]) == a
    assert ew.load_scene(a.to_dict()) == a and ew.load_scene(a) == a
    f = tmp_path / "s.toml"
    f.write_text("[sliding]\nvelocity = 3.0\n")
    assert ew.load_scene(f).sliding.velocity == 3.0
    # an exclusive key set from Python replaces the preset's other side, as --set does
    assert ew.load_scene("fig2", set={"material.E_long": 1.0}).material.E_long == 1.0


def test_symmetric_friction_is_exactly_zero(in_memory):
    """Elastic sliding dissipates nothing: mu is 0 by symmetry; rounding (|mu| ~ 1e-17) is reported as 0."""
    assert in_memory.summary["contact"]["friction_coefficient"] == 0.0
    visco = ew.run("single_viscoelastic", want=["contact"], set={"mesh.cells": 16}, progress=False)
    assert visco.summary["contact"]["friction_coefficient"] > 1e-3


# -- structure -------------------------------------------------------------------------------------------
def _imported_packages(package: str) -> set[str]:
    tops: set[str] = set()
    for f in (ROOT / package).rglob("*.py"):
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                tops |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                tops.add(node.module.split(".")[0])
    return tops


@pytest.mark.parametrize("package, forbidden", [
    ("bem", {"wear", "elastowear", "fem_check", "validation"}),
    ("wear", {"elastowear", "fem_check", "validation"}),
    ("fem_check", {"bem", "wear", "elastowear", "validation"}),
])
def test_dependencies_flow_one_way(package, forbidden):
    assert not (_imported_packages(package) & forbidden)


def test_far_apart_pressure_image_is_refused_not_built():
    """Guards against building a dense image of the bounding box of far-apart contacts (GBs)."""
    res = ew.run(set={"asperities.positions": [[0.0, 0.0], [3e4, 0.0]], "output.want": ["contact"]},
                 progress=False)  # 48 cells across a contact: a 3.2e6 x 63 bounding box
    with pytest.raises(MemoryError, match="res.contact.patches"):
        _ = res.pressure
    assert len(res.contact.patches) == 2


def test_a_star_import_of_each_package_gives_every_name_it_exports():
    """``from elastowear.X import *`` binds exactly the names of ``X.__all__`` (a name there that the
    package does not define makes the star import fail)."""
    import elastowear.scene
    import elastowear.topography

    for mod in (ew, elastowear.scene, elastowear.topography):
        ns: dict = {}
        exec(f"from {mod.__name__} import *", ns)  # noqa: S102  (the statement under test)
        ns.pop("__builtins__")
        assert set(ns) == set(mod.__all__), mod.__name__
        for name in mod.__all__:
            assert ns[name] is getattr(mod, name)
