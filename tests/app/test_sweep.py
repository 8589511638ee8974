"""Sweeps: expansion and validation, case ids, kernel groups, resume after interruption, failed cases,
the table and the family plots."""

from __future__ import annotations

import csv
import json
import socket
import subprocess
import sys

import pytest

import elastowear.sweep.cluster as sweep_cluster
import elastowear.sweep.run as sweep_mod
import elastowear.sweep.table as sweep_table
from elastowear.output.files import PARTIAL_MARKER, NumericalError
from elastowear.scene import SceneError, load_scene
from elastowear.sweep.spec import (
    case_id,
    estimated_cost,
    expand_range,
    kernel_key,
    load_sweep,
    plan_tasks,
    toml_literal,
)

#: A tiny scene: one asperity, 8 cells across the contact, 16 profile depths.
TINY = {
    "title": "tiny",
    "material": {"nu": 0.47, "E_long": 2.94, "c": 5.0, "lambdas": [0.3]},
    "asperities": {"radius": 1.0, "count": 1},
    "sliding": {"load": 0.04, "velocity": 1.0},
    "mesh": {"cells": 8},
    "stress": {"points": 16},
    "wear": {"path": 4.0},
    "output": {"want": ["contact", "stress_profile", "wear"]},
}

TINY_TOML = """title = "tiny"
[material]
nu = 0.47
E_long = 2.94
c = 5.0
lambdas = [0.3]
[asperities]
radius = 1.0
count = 1
[sliding]
load = 0.04
velocity = 1.0
[mesh]
cells = 8
[stress]
points = 16
[wear]
path = 4.0
[output]
want = ["contact", "stress_profile", "wear"]
"""


def write_sweep(tmp_path, vary: str, extra: str = "") -> str:
    """A sweep file over the tiny scene (written beside it); returns its path."""
    (tmp_path / "tiny.toml").write_text(TINY_TOML)
    path = tmp_path / "sweep.toml"
    path.write_text(f'title = "test"\nbase = "tiny.toml"\n{extra}\n[vary]\n{vary}\n')
    return str(path)


def read_table(out) -> list[dict[str, str]]:
    with (out / "sweep.csv").open(newline="") as fh:
        return list(csv.DictReader(fh))


# -- expansion and validation ---------------------------------------------------------------------------
def test_grid_zip_and_ranges():
    g = load_sweep({"base": TINY, "vary": {"sliding": {"velocity": [1.0, 2.0]},
                                            "wear.m": {"start": 0.5, "stop": 2.0, "num": 3}}})
    assert [c.values for c in g.cases] == [
        {"sliding.velocity": v, "wear.m": m} for v in (1.0, 2.0) for m in (0.5, 1.25, 2.0)]
    assert [(c.scene.sliding.velocity, c.scene.wear.m) for c in g.cases] == [
        (v, m) for v in (1.0, 2.0) for m in (0.5, 1.25, 2.0)]
    assert g.cases[4].scene.title == "sweep: sliding.velocity = 2, wear.m = 1.25"
    z = load_sweep({"base": TINY, "mode": "zip", "vary": {"sliding.velocity": [1.0, 2.0],
                                                          "wear.m": [0.3, 3.0]}})
    assert [c.values for c in z.cases] == [{"sliding.velocity": 1.0, "wear.m": 0.3},
                                           {"sliding.velocity": 2.0, "wear.m": 3.0}]
    assert expand_range("k", {"start": 8, "stop": 16, "num": 3}) == [8, 12, 16]
    assert all(isinstance(v, int) for v in expand_range("k", {"start": 8, "stop": 16, "num": 3}))
    assert expand_range("k", {"start": 0.0, "stop": 1.0, "num": 11})[3] == 0.3
    assert expand_range("k", {"start": 1.0, "stop": 100.0, "num": 3, "log": True}) == [1.0, 10.0, 100.0]


def test_set_applies_to_every_case_and_replaces_exclusive_partner():
    s = load_sweep({"base": TINY, "set": {"material": {"creep": [{"k": 10.0, "lambda": 0.2}]}},
                    "vary": {"mesh.cells": [6, 8]}})
    for c in s.cases:
        assert c.scene.material.c is None and c.scene.material.creep[0].k == 10.0
    assert [c.scene.mesh.cells for c in s.cases] == [6, 8]


@pytest.mark.parametrize("value", [1.5, -2, True, "a \"quoted\" é", [1.0, [2, 3]], {"k": 1.0, "lambda": 0.5},
                                   float("inf")])
def test_toml_literal_round_trips(value):
    import tomllib

    assert tomllib.loads(f"v = {toml_literal(value)}")["v"] == value


@pytest.mark.parametrize(("sweep", "names"), [
    ({"base": TINY, "vary": {"sliding.velocity": [1.0]}, "modes": "grid"}, ["modes", "unknown key"]),
    ({"vary": {"sliding.velocity": [1.0]}}, ["base", "required"]),
    ({"base": "no_such_preset"}, ["base", "no_such_preset", "fig2"]),
    ({"base": TINY, "mode": "cross"}, ["mode", "cross"]),
    ({"base": TINY, "mode": "zip", "vary": {"sliding.velocity": [1.0, 2.0], "wear.m": [1.0]}},
     ["sliding.velocity: 2", "wear.m: 1"]),
    ({"base": TINY, "vary": {"wear.m": []}}, ["vary.wear.m", "non-empty"]),
    ({"base": TINY, "vary": {"wear.m": 3.0}}, ["vary.wear.m", "a list of values or a range"]),
    ({"base": TINY, "vary": {"wear.m": {"start": 0.0, "stop": 1.0, "num": 3, "log": True}}},
     ["vary.wear.m", "log range"]),
    ({"base": TINY, "vary": {"wear.m": {"start": 0.1, "stop": 1.0}}},
     ["vary.wear.m", "num", "{start, stop, num[, log = true]}"]),
    ({"base": TINY, "set": {"wear.m": 1.0}, "vary": {"wear.m": [1.0, 2.0]}}, ["wear.m", "both"]),
])
def test_bad_sweep_files_are_rejected(sweep, names):
    with pytest.raises(SceneError) as exc:
        load_sweep(sweep)
    for name in names:
        assert name in str(exc.value)


def test_invalid_cases_are_all_named_before_anything_runs():
    with pytest.raises(SceneError) as exc:
        load_sweep({"base": TINY, "vary": {"material.nu": [0.3, 0.6, 0.7], "sliding.velocity": [1.0]}})
    text = str(exc.value)
    assert "2 invalid case(s)" in text and "nothing was computed" in text
    assert "case 1 (material.nu = 0.6, sliding.velocity = 1)" in text and "material.nu = 0.6" in text
    assert "case 2 (material.nu = 0.7" in text and "case 0" not in text


def test_cli_bad_case_key_exits_2_and_computes_nothing(tmp_path, capsys):
    path = write_sweep(tmp_path, '"sliding.velocty" = [1.0, 2.0]')
    out = tmp_path / "out"
    assert sweep_mod.main([path, "--out", str(out), "--serial", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "case 0 (sliding.velocty = 1)" in err and "case 1" in err
    assert "sliding.velocty" in err and "unknown key" in err
    assert not out.exists()


# -- ids and kernel groups ------------------------------------------------------------------------------
def test_case_id_is_stable_and_title_independent():
    a = load_sweep({"base": TINY, "title": "one", "vary": {"sliding.velocity": [1.0, 2.0]}})
    b = load_sweep({"base": TINY, "title": "two", "set": {"mesh": {"cells": 8}},
                    "vary": {"sliding.velocity": [1.0, 2.0]}})
    assert [c.id for c in a.cases] == [c.id for c in b.cases]
    assert a.cases[0].id != a.cases[1].id
    assert a.cases[0].id == case_id(load_scene(TINY))
    again = load_scene(a.cases[1].scene.to_dict(json_safe=True))
    assert case_id(again) == a.cases[1].id


def test_kernel_groups():
    s = load_sweep({"base": TINY, "vary": {"sliding.velocity": [1.0, 2.0], "wear.m": [0.3, 1.0, 3.0]}})
    keys = [kernel_key(c.scene) for c in s.cases]
    assert len(set(keys)) == 2 and keys[0] == keys[1] == keys[2] != keys[3]
    tasks = plan_tasks(s.cases, slots=2)
    assert [[c.index for c in t] for t in tasks] == [[0, 1, 2], [3, 4, 5]]
    # fewer kernels than slots: the largest group is halved
    assert [[c.index for c in t] for t in plan_tasks(s.cases[:3], slots=2)] == [[0, 1], [2]]
    assert [[c.index for c in t] for t in plan_tasks(s.cases, slots=1)] == [[0, 1, 2], [3, 4, 5]]
    # largest task first
    z = load_sweep({"base": TINY, "mode": "zip", "vary": {"sliding.velocity": [1.0, 2.0, 2.0, 2.0],
                                                          "wear.m": [0.3, 0.3, 1.0, 3.0]}})
    assert [[c.index for c in t] for t in plan_tasks(z.cases, slots=2)] == [[1, 2, 3], [0]]
    # the longest expected task first: at equal cells the cost estimate grows with c_eff
    v = load_sweep({"base": TINY, "vary": {"material.c": [1.0, 50.0, 5.0]}})
    costs = [estimated_cost(c.scene) for c in v.cases]
    assert costs[0] < costs[2] < costs[1]
    assert [[c.index for c in t] for t in plan_tasks(v.cases, slots=2)] == [[1], [2], [0]]
    # an elastic material's kernel does not depend on the velocity; the mesh changes it
    el = load_sweep({"base": TINY, "set": {"material.c": 1.0},
                     "vary": {"sliding.velocity": [1.0, 2.0], "mesh.cells": [8, 10]}})
    k = [kernel_key(c.scene) for c in el.cases]
    assert k[0] == k[2] and k[1] == k[3] and k[0] != k[1]


# -- running: resume, interruption, failures ------------------------------------------------------------
def test_interrupted_dask_sweep_resumes_without_recomputing(tmp_path, capsys):
    """The Show item: run on a local Dask cluster, lose one case (as an interruption before it finished
    would), run again: the same table, and the finished case is not recomputed (its files untouched)."""
    path = write_sweep(tmp_path, '"sliding.velocity" = [1.0, 3.0]')
    out = tmp_path / "out"
    assert sweep_mod.main([path, "--out", str(out), "--no-progress"]) == 0
    assert "2 computed, 0 already finished, 0 failed" in capsys.readouterr().out
    table = (out / "sweep.csv").read_text()
    rows = read_table(out)
    assert [r["status"] for r in rows] == ["ok", "ok"]
    assert float(rows[0]["incubation_path"]) > 0 and float(rows[1]["max_pressure"]) > 0
    kept, lost = out / "cases" / rows[0]["id"], out / "cases" / rows[1]["id"]
    stamp = {p.name: p.stat().st_mtime_ns for p in kept.iterdir()}
    for p in lost.iterdir():
        p.unlink()
    lost.rmdir()
    partial = out / "cases" / f".{rows[1]['id']}.partial-xyz"  # what a killed worker leaves behind:
    partial.mkdir()  # a partial directory whose marker names a process that no longer runs
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True, check=True).stdout.strip()
    (partial / PARTIAL_MARKER).write_text(json.dumps({"writer": "elastowear", "pid": int(dead),
                                                      "host": socket.gethostname(), "started": None}))
    (out / "sweep.csv").unlink()

    assert sweep_mod.main([path, "--out", str(out), "--workers", "1", "--no-progress"]) == 0
    assert "1 computed, 1 already finished, 0 failed" in capsys.readouterr().out
    assert (out / "sweep.csv").read_text() == table
    assert {p.name: p.stat().st_mtime_ns for p in kept.iterdir()} == stamp
    assert sorted(p.name for p in (out / "cases").iterdir()) == sorted([rows[0]["id"], rows[1]["id"]])
    manifest = json.loads((out / "sweep.json").read_text())
    assert manifest["run"]["computed"] == 1 and manifest["run"]["skipped"] == 1
    assert [c["id"] for c in manifest["cases"]] == [rows[0]["id"], rows[1]["id"]]


def test_a_task_run_again_skips_the_cases_its_first_try_finished(tmp_path, monkeypatch):
    """A task retried after its first try finished some of its cases (a worker lost mid-task): the worker
    runs only the cases without a summary.json and leaves the finished ones' files as they are."""
    cases = tmp_path / "cases"
    (cases / "done").mkdir(parents=True)
    (cases / "done" / "summary.json").write_text('{"kept": true}')
    ran: list[str] = []

    def record(scene, out_dir, **kw):
        ran.append(out_dir.name)

    monkeypatch.setattr(sweep_mod, "run_scene", record)
    records = sweep_mod.run_cases([("done", TINY), ("todo", TINY)], str(cases))
    assert [(r["id"], r["status"]) for r in records] == [("done", "skipped"), ("todo", "computed")]
    assert records[0]["seconds"] == 0.0 and records[0]["error"] is None
    assert ran == ["todo"]
    assert (cases / "done" / "summary.json").read_text() == '{"kept": true}'


def test_only_a_client_that_stopped_running_means_a_lost_scheduler():
    """A failed task's exception is a lost scheduler only if the client no longer runs (or the future was
    cancelled for that reason); a client that reports no status is taken as running: the task failed."""
    from types import SimpleNamespace

    from distributed.client import FutureCancelledError

    failed = ValueError("the case raised")
    assert not sweep_cluster.lost(SimpleNamespace(), failed)
    assert not sweep_cluster.lost(SimpleNamespace(status="running"), failed)
    assert not sweep_cluster.lost(SimpleNamespace(status="newly-created"), failed)
    assert sweep_cluster.lost(SimpleNamespace(status="closed"), failed)
    gone = FutureCancelledError("k", reason="scheduler-connection-lost")
    assert sweep_cluster.lost(SimpleNamespace(status="running"), gone)


def test_ctrl_c_mid_sweep_then_resume(tmp_path, monkeypatch, capsys):
    """Interrupted (KeyboardInterrupt) after the first case: exit 130, the first case kept; the restart
    runs only the other one and gives the table of an uninterrupted sweep."""
    path = write_sweep(tmp_path, '"sliding.velocity" = [1.0, 3.0]')
    real = sweep_mod.run_scene
    calls: list[float] = []

    def interrupt_second(scene, out_dir, **kw):
        calls.append(scene.sliding.velocity)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(scene, out_dir, **kw)

    out = tmp_path / "out"
    monkeypatch.setattr(sweep_mod, "run_scene", interrupt_second)
    assert sweep_mod.main([path, "--out", str(out), "--serial", "--no-progress"]) == 130
    assert "run the same command again to resume" in capsys.readouterr().err
    finished = [p for p in (out / "cases").iterdir() if (p / "summary.json").exists()]
    assert len(finished) == 1 and not (out / "sweep.csv").exists()

    def count(scene, out_dir, **kw):
        calls.append(scene.sliding.velocity)
        return real(scene, out_dir, **kw)

    calls.clear()
    monkeypatch.setattr(sweep_mod, "run_scene", count)
    assert sweep_mod.main([path, "--out", str(out), "--serial", "--no-progress"]) == 0
    assert calls == [3.0]
    ref = tmp_path / "ref"
    assert sweep_mod.main([path, "--out", str(ref), "--serial", "--no-progress"]) == 0
    assert calls == [3.0, 1.0, 3.0]
    assert (out / "sweep.csv").read_text() == (ref / "sweep.csv").read_text()


def test_failed_case_is_recorded_and_the_others_finish(tmp_path, monkeypatch, capsys):
    path = write_sweep(tmp_path, '"sliding.velocity" = [1.0, 3.0, 5.0]')
    real = sweep_mod.run_scene

    def fail_at_3(scene, out_dir, **kw):
        if scene.sliding.velocity == 3.0:
            raise NumericalError("contact solver: the active-set iteration did not settle")
        return real(scene, out_dir, **kw)

    out = tmp_path / "out"
    monkeypatch.setattr(sweep_mod, "run_scene", fail_at_3)
    assert sweep_mod.main([path, "--out", str(out), "--serial", "--no-progress"]) == 1
    captured = capsys.readouterr()
    assert "2 computed, 0 already finished, 1 failed" in captured.out
    assert "case 1 (sliding.velocity = 3)" in captured.err and "did not settle" in captured.err
    rows = read_table(out)
    assert [r["status"] for r in rows] == ["ok", "failed", "ok"]
    assert rows[1]["error"] == "NumericalError: contact solver: the active-set iteration did not settle"
    assert rows[1]["max_pressure"] == "" and float(rows[2]["max_pressure"]) > 0
    err = json.loads((out / "cases" / rows[1]["id"] / "error.json").read_text())
    assert err["type"] == "NumericalError" and "fail_at_3" in err["traceback"]
    assert not (out / "cases" / rows[1]["id"] / "summary.json").exists()

    monkeypatch.setattr(sweep_mod, "run_scene", real)  # the failed case is tried again
    assert sweep_mod.main([path, "--out", str(out), "--serial", "--no-progress"]) == 0
    assert "1 computed, 2 already finished, 0 failed" in capsys.readouterr().out
    assert [r["status"] for r in read_table(out)] == ["ok", "ok", "ok"]
    assert not (out / "cases" / rows[1]["id"] / "error.json").exists()


def test_existing_scheduler_and_a_lost_task(tmp_path, monkeypatch, capsys):
    """``--scheduler ADDRESS --shared-out`` runs on that cluster (here an in-process one, so the patch below
    reaches its worker), the tasks writing the cases themselves; a task that dies after its first case
    (each of its tries) fails only its unfinished cases."""
    from distributed import LocalCluster

    path = write_sweep(tmp_path, '"wear.m" = [0.3, 3.0]')  # one kernel: one task of two cases
    real = sweep_mod.run_cases

    def die_after_first(cases, cases_dir, threads=None):
        real(cases[:1], cases_dir, threads)
        raise RuntimeError("worker lost")

    monkeypatch.setattr(sweep_mod, "run_cases", die_after_first)
    out = tmp_path / "out"
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        rc = sweep_mod.main([path, "--out", str(out), "--scheduler", cluster.scheduler_address,
                             "--shared-out", "--no-progress"])
    assert rc == 1
    captured = capsys.readouterr()
    assert f"({cluster.scheduler_address})" in captured.out and "1 computed, 0 already finished, 1 failed" \
        in captured.out
    rows = read_table(out)
    assert [r["status"] for r in rows] == ["ok", "failed"] and rows[1]["error"] == "RuntimeError: worker lost"


def test_unreachable_scheduler_is_a_failure(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sweep_cluster, "CONNECT_TIMEOUT", 1)
    path = write_sweep(tmp_path, '"wear.m" = [0.3]')
    assert sweep_mod.main([path, "--out", str(tmp_path / "out"), "--scheduler", "tcp://127.0.0.1:9",
                           "--no-progress"]) == 1
    assert "--scheduler 'tcp://127.0.0.1:9': no scheduler answered within 1 s" in capsys.readouterr().err


def test_refuses_a_foreign_output_directory(tmp_path, capsys):
    path = write_sweep(tmp_path, '"sliding.velocity" = [1.0]')
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    assert sweep_mod.main([path, "--out", str(out), "--serial", "--no-progress"]) == 2
    assert "not a sweep output" in capsys.readouterr().err


# -- table and family plots -----------------------------------------------------------------------------
def test_table_columns_and_family_plots(tmp_path):
    path = write_sweep(tmp_path, '"sliding.velocity" = [1.0, 3.0]\n"material.c" = [2.0, 5.0]')
    out = tmp_path / "out"
    assert sweep_mod.main([path, "--out", str(out), "--serial", "--no-progress"]) == 0
    rows = read_table(out)
    assert list(rows[0])[:6] == ["case", "id", "status", "error", "sliding.velocity", "material.c"]
    for col in ("friction_coefficient", "approach", "max_pressure", "load_share_0",
                "max_reduced_stress_over_E_long", "depth_of_max", "incubation_path",
                "first_layer_thickness", "steady_rate"):
        assert all(r[col] != "" for r in rows), col
    for r in rows:
        summary = json.loads((out / "cases" / r["id"] / "summary.json").read_text())
        assert float(r["incubation_path"]) == summary["wear"]["incubation_path"]
        assert float(r["load_share_0"]) == pytest.approx(1.0, rel=1e-12)
    assert len({r["friction_coefficient"] for r in rows}) == 4  # every case is its own physics
    for name in ("stress_profile_by_velocity", "stress_profile_by_c", "wear_curve_by_velocity",
                 "wear_curve_by_c"):
        assert (out / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name


def test_only_families_with_two_values_are_drawn(tmp_path):
    path = write_sweep(tmp_path, '"wear.m" = [0.3, 3.0]')
    out = tmp_path / "out"
    assert sweep_mod.main([path, "--out", str(out), "--serial", "--no-progress"]) == 0
    assert not list(out.glob("*.png"))
    rows = read_table(out)
    assert rows[0]["max_pressure"] == rows[1]["max_pressure"]  # one kernel, one contact problem
    assert rows[0]["incubation_path"] != rows[1]["incubation_path"]


def test_parquet_matches_csv(tmp_path):
    """pyarrow is in the test extra: imported, not skipped, so the Parquet path always runs here."""
    import pyarrow.parquet as pq

    path = write_sweep(tmp_path, '"sliding.velocity" = [1.0, 3.0]')
    out = tmp_path / "out"
    assert sweep_mod.main([path, "--out", str(out), "--serial", "--no-progress"]) == 0
    table = pq.read_table(out / "sweep.parquet").to_pylist()
    assert [r["id"] for r in table] == [r["id"] for r in read_table(out)]
    assert [r["max_pressure"] for r in table] == [float(r["max_pressure"]) for r in read_table(out)]


def test_a_failing_plot_leaves_the_table_the_other_plots_and_the_manifest(tmp_path, monkeypatch, capsys):
    """A plot that raises is reported (stderr, ``sweep.json`` ``run.plot_errors``, exit status 1); the table,
    the other plots and the manifest are written all the same, and no temporary file is left. The next run
    (nothing to compute) draws it."""
    path = write_sweep(tmp_path, '"sliding.velocity" = [1.0, 3.0]\n"material.c" = [2.0, 5.0]')
    real = sweep_table._figure

    def fail_one(panels, kind, family, title):
        if (kind, family) == ("stress_profile", "c"):
            raise ValueError("no room for the legend")
        return real(panels, kind, family, title)

    out = tmp_path / "out"
    monkeypatch.setattr(sweep_table, "_figure", fail_one)
    assert sweep_mod.main([path, "--out", str(out), "--serial", "--no-progress"]) == 1
    captured = capsys.readouterr()
    problem = "stress_profile_by_c.png: ValueError: no room for the legend"
    assert f"plot not written: {problem}" in captured.err and "4 computed" in captured.out
    assert [r["status"] for r in read_table(out)] == ["ok"] * 4
    manifest = json.loads((out / "sweep.json").read_text())
    assert manifest["run"]["plot_errors"] == [problem]
    drawn = ["stress_profile_by_velocity.png", "wear_curve_by_velocity.png", "wear_curve_by_c.png"]
    assert manifest["files"] == ["sweep.csv", "sweep.parquet", *drawn, "sweep.json"]
    assert sorted(p.name for p in out.iterdir()) == sorted(["cases", *manifest["files"]])

    monkeypatch.setattr(sweep_table, "_figure", real)
    assert sweep_mod.main([path, "--out", str(out), "--serial", "--no-progress"]) == 0
    assert (out / "stress_profile_by_c.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads((out / "sweep.json").read_text())["run"]["plot_errors"] == []


def test_warm_outputs_runs_clean():
    """The warm-up of the outputs (run in a background thread that ignores its errors, so a failure there
    would only show as slower plots) writes its Parquet table and draws its figures without an error."""
    sweep_table.warm_outputs()

