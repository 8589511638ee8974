"""The command line: exit statuses, messages on stderr, presets, overrides, overwrite rules, dispatch."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tomllib
import types
from pathlib import Path

import pytest
import tomli_w

from elastowear import catalog as presets
from elastowear import cli
from elastowear.scene import load_scene

INVALID = [
    # (kind, scene dict, text the message must contain)
    ("unknown key", {"material": {"nu": 0.4, "colour": "red"}}, ["material.colour = 'red'", "unknown key"]),
    ("wrong type", {"sliding": {"load": "heavy"}}, ["sliding.load = 'heavy'", "load > 0"]),
    ("out of range", {"material": {"nu": 0.5}}, ["material.nu = 0.5", "0 <= nu < 0.5"]),
    ("exclusive", {"material": {"E": 1.0, "E_long": 1.0}}, ["material.E", "material.E_long", "exactly one"]),
    ("list length", {"asperities": {"count": 2, "heights": [0.0]}},
     ["asperities.heights = [0.0]", "one value per asperity"]),
    ("contact beyond the sphere", {"sliding": {"load": 500.0}}, ["sliding.load = 500.0", "sphere radius"]),
    ("does not fit", {"asperities": {"count": 3}, "mesh": {"cells": 1000}}, ["mesh.cells = 1000", "budget"]),
]


def run_main(capsys, *argv: str) -> tuple[int, str, str]:
    rc = cli.main(list(argv))
    out = capsys.readouterr()
    return rc, out.out, out.err


@pytest.mark.parametrize(("kind", "data", "texts"), INVALID, ids=[k for k, _, _ in INVALID])
def test_invalid_scene_exits_2_before_computing(tmp_path, capsys, kind, data, texts):
    scene = tmp_path / "bad.toml"
    scene.write_text(tomli_w.dumps(data))
    rc, out, err = run_main(capsys, "run", str(scene), "--out", str(tmp_path / "out"))
    assert rc == 2 and out == ""
    for t in texts:
        assert t in err
    assert not (tmp_path / "out").exists()


def test_bad_toml_and_missing_file(tmp_path, capsys):
    (tmp_path / "x.toml").write_text("[material\nnu = 1")
    rc, _, err = run_main(capsys, "run", str(tmp_path / "x.toml"))
    assert rc == 2 and "not valid TOML" in err
    rc, _, err = run_main(capsys, "run", str(tmp_path / "missing.toml"))
    assert rc == 2 and "not found" in err
    rc, _, err = run_main(capsys, "run", "no_such_preset")
    assert rc == 2 and "not a preset name" in err


def test_bad_set_exits_2(tmp_path, capsys):
    rc, _, err = run_main(capsys, "run", "--set", "wear.m=30", "--out", str(tmp_path / "o"))
    assert rc == 2 and "wear.m = 30" in err and "0 < m <= 20" in err
    rc, _, err = run_main(capsys, "run", "--set", "nonsense", "--out", str(tmp_path / "o"))
    assert rc == 2 and "section.key=value" in err


def test_bad_command_line_exits_2(capsys):
    assert run_main(capsys, "frobnicate")[0] == 2
    assert run_main(capsys, "run", "--no-such-option")[0] == 2
    assert run_main(capsys)[0] == 2
    assert run_main(capsys, "--help")[0] == 0


def test_presets_lists_all(capsys):
    rc, out, _ = run_main(capsys, "presets")
    assert rc == 0
    listed = [line.split()[0] for line in out.splitlines()]
    assert listed == presets.names()
    assert "(default)" in out.splitlines()[0]


@pytest.mark.parametrize("name", presets.names())
def test_show_preset_round_trips(capsys, name):
    rc, out, _ = run_main(capsys, "show-preset", name)
    assert rc == 0 and out.startswith("# elastowear preset")
    assert load_scene(tomllib.loads(out)) == presets.load(name)


def test_show_unknown_preset(capsys):
    rc, _, err = run_main(capsys, "show-preset", "fig99")
    assert rc == 2 and "fig99" in err and "fig2" in err


def test_existing_output_refused_without_force(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    old = '{"files": ["summary.json"]}'  # an earlier run's summary: its manifest lists what it wrote
    (out / "summary.json").write_text(old)
    rc, _, err = run_main(capsys, "run", "--set", "output.want=[]", "--out", str(out))
    assert rc == 2 and "--force" in err and "not empty" in err
    assert (out / "summary.json").read_text() == old
    rc, stdout, _ = run_main(capsys, "run", "--set", "output.want=[]", "--out", str(out), "--force")
    assert rc == 0 and "summary.json" in stdout
    assert (out / "summary.json").read_text() != old


def test_fem_needs_one_elastic_asperity(tmp_path, capsys):
    rc, _, err = run_main(capsys, "fem", "fig2", "--out", str(tmp_path / "f"))
    assert rc == 2 and "exactly one elastic asperity" in err
    rc, _, err = run_main(capsys, "fem", "single_viscoelastic", "--out", str(tmp_path / "f"))
    assert rc == 2 and "c_eff = 5" in err
    assert not (tmp_path / "f").exists()


def test_dispatch_passes_argv_and_exit_status(monkeypatch, capsys):
    seen = []
    fake = types.ModuleType("validation.fake_report")
    fake.main = lambda argv: seen.append(argv) or 3
    monkeypatch.setitem(sys.modules, "validation.fake_report", fake)
    monkeypatch.setitem(cli.DISPATCH, "validate", ("validation.fake_report", "main", "test"))
    assert cli.main(["validate", "--quick", "--out", "x"]) == 3
    assert seen == [["--quick", "--out", "x"]]


def test_dispatch_to_missing_module_is_reported(monkeypatch, capsys):
    monkeypatch.setitem(cli.DISPATCH, "bench", ("validation.no_such_module_xyz", "main", "test"))
    rc, _, err = run_main(capsys, "bench")
    assert rc == 1 and "validation.no_such_module_xyz" in err


def test_python_dash_m_and_console_script(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))
    r = subprocess.run([sys.executable, "-m", "elastowear", "presets"], capture_output=True, text=True,
                       env=env)
    assert r.returncode == 0 and "fig2" in r.stdout
    bad = tmp_path / "bad.toml"
    bad.write_text('[wear]\nm = -1.0\n')
    script = Path(sys.executable).with_name("elastowear")
    r = subprocess.run([str(script), "run", str(bad), "--out", str(tmp_path / "o")], capture_output=True,
                       text=True, env=env)
    assert r.returncode == 2 and "wear.m = -1.0" in r.stderr and r.stdout == ""


def test_fem_single_sphere(tmp_path, capsys):
    out = tmp_path / "fem"
    rc, stdout, _ = run_main(capsys, "fem", "single", "--out", str(out), "--cells-per-radius", "6")
    assert rc == 0 and "max pressure" in stdout
    data = json.loads((out / "fem_summary.json").read_text())
    assert {"max_pressure", "contact_radius", "approach", "max_reduced_stress", "depth_of_max", "dofs",
            "timing"} <= set(data)
    assert (out / "fem.vtu").exists()
    rc, _, err = run_main(capsys, "fem", "single", "--out", str(out))
    assert rc == 2 and "--force" in err


def test_console_freezes_the_objects_before_exiting():
    """``elastowear.cli.console`` hands every object to the collector's permanent generation before the
    interpreter exits (its final collections then skip them: the exit after ``run`` 0.6-1.0 s -> 0.06 s)."""
    code = ("import atexit, gc, sys\n"
            "atexit.register(lambda: print('frozen', gc.get_freeze_count()))\n"
            "from elastowear.cli import console\n"
            "sys.argv = ['elastowear', 'presets']\nconsole()\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert int(r.stdout.split()[-1]) > 10000
