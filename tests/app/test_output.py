"""Data safety of run outputs: atomic strict JSON, finiteness checks, the all-or-nothing run directory,
and the pressure/VTK/PNG writers."""

from __future__ import annotations

import errno
import json
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import pyvista as pv

from bem.grid import PressurePatch
from bem.reference.hertz import Hertz
from elastowear.output import plots, vtk
from elastowear.output.files import (
    PARTIAL_MARKER,
    NumericalError,
    OutputError,
    OutputExistsError,
    RunDirectory,
    assemble_pressure,
    check_finite,
    dumps_json,
    write_csv,
    write_json,
    write_npz,
    write_pressure,
    write_text_atomic,
)
from elastowear.scene import SceneError


def hertz_patches(h: float = 0.05) -> tuple[list[PressurePatch], np.ndarray]:
    """Two Hertz pressure patches on one lattice (cell (i, j) centred at (i h, j h))."""
    hz = Hertz(0.05, 1.0, 3.0)
    centres = np.array([[-1.0, 0.0], [1.0, 0.0]])
    patches = []
    for cx, cy in centres:
        i0, j0 = round((cx - 0.4) / h), round((cy - 0.3) / h)
        x = (i0 + np.arange(17)) * h
        y = (j0 + np.arange(13)) * h
        r = np.hypot(x[:, None] - cx, y[None, :] - cy)
        patches.append(PressurePatch(i0 * h, j0 * h, h, hz.pressure(r)))
    return patches, centres


def no_partials(parent) -> bool:
    return not [p for p in os.listdir(parent) if ".partial-" in p or ".old-" in p or p.endswith(".tmp")]


# -- finiteness and JSON ---------------------------------------------------------------------------------
def test_check_finite_names_the_quantity():
    check_finite("ok", {"a": 1.0, "b": [1, 2.0, None, "x", True], "c": np.ones(3)})
    with pytest.raises(NumericalError, match=r"contact\.asperities\[1\]\.load is not finite"):
        check_finite("contact", {"asperities": [{"load": 1.0}, {"load": math.nan}]})
    with pytest.raises(NumericalError, match=r"p is not finite \(inf at index \(1, 0\)\)"):
        check_finite("p", np.array([[0.0, 1.0], [np.inf, 2.0]]))


def test_json_is_strict():
    text = dumps_json({"a": np.float64(1.5), "b": np.arange(3), "c": None})
    assert json.loads(text) == {"a": 1.5, "b": [0, 1, 2], "c": None}
    with pytest.raises(NumericalError, match=r"summary\.x\.y is not finite"):
        dumps_json({"x": {"y": math.inf}})


def test_write_json_is_atomic(tmp_path):
    target = tmp_path / "summary.json"
    write_json(target, {"v": 1})
    with pytest.raises(NumericalError):
        write_json(target, {"v": math.nan})
    assert json.loads(target.read_text()) == {"v": 1}  # old content intact
    assert os.listdir(tmp_path) == ["summary.json"]  # no temporary file left


def test_write_csv_checks_columns(tmp_path):
    write_csv(tmp_path / "a.csv", {"depth": np.array([0.0, 0.5]), "s": [1.0, 2.0]})
    assert (tmp_path / "a.csv").read_text().splitlines() == ["depth,s", "0.0,1.0", "0.5,2.0"]
    with pytest.raises(NumericalError, match="b.csv:s"):
        write_csv(tmp_path / "b.csv", {"depth": [0.0, 1.0], "s": np.array([1.0, np.nan])})
    assert not (tmp_path / "b.csv").exists()


# -- crash safety of single files (guards against: the temporary-file-and-rename write replaced by a plain
# write, which every other test of outputs passes) ------------------------------------------------------
def test_write_that_raises_midway_keeps_the_old_file(tmp_path, monkeypatch):
    target = tmp_path / "pressure.npz"
    write_npz(target, {"p": np.arange(3.0)})
    old = target.read_bytes()

    def half_then_crash(fh, **arrays):
        fh.write(b"PK\x03\x04 half an archive")
        raise OSError("No space left on device")

    monkeypatch.setattr(np, "savez_compressed", half_then_crash)
    with pytest.raises(OSError, match="No space"):
        write_npz(target, {"p": np.arange(5.0)})
    assert target.read_bytes() == old and os.listdir(tmp_path) == ["pressure.npz"]


def test_text_write_failing_before_rename_keeps_the_old_file(tmp_path, monkeypatch):
    """The bytes are written, then the flush to disk fails: nothing of the new text may be visible."""
    target = tmp_path / "report.md"
    write_text_atomic(target, "old report\n")

    def fail(_fd):
        raise OSError("I/O error")

    monkeypatch.setattr(os, "fsync", fail)
    with pytest.raises(OSError, match="I/O error"):
        write_text_atomic(target, "new report, much longer than the old one\n")
    assert target.read_text() == "old report\n" and os.listdir(tmp_path) == ["report.md"]


def test_failing_rename_keeps_the_old_file(tmp_path, monkeypatch):
    target = tmp_path / "summary.json"
    write_json(target, {"v": 1})

    def fail(src, dst, *a, **k):
        raise OSError(errno.EXDEV, "Invalid cross-device link")

    monkeypatch.setattr(os, "replace", fail)
    monkeypatch.setattr(os, "rename", fail)
    with pytest.raises(OSError, match="cross-device"):
        write_json(target, {"v": 2})
    assert json.loads(target.read_text()) == {"v": 1} and os.listdir(tmp_path) == ["summary.json"]


def test_failing_final_rename_of_a_forced_run_keeps_the_old_result(tmp_path, monkeypatch):
    out = tmp_path / "run"
    out.mkdir()
    (out / "summary.json").write_text('{"old": true, "files": ["summary.json"]}')  # an elastowear result
    real_rename, real_replace = os.rename, os.replace

    def into_target_fails(real):
        def rename(src, dst, *a, **k):
            if os.path.abspath(dst) == str(out.absolute()) and ".partial-" in os.fspath(src):
                raise OSError(errno.EXDEV, "Invalid cross-device link")
            return real(src, dst, *a, **k)

        return rename

    monkeypatch.setattr(os, "rename", into_target_fails(real_rename))
    monkeypatch.setattr(os, "replace", into_target_fails(real_replace))
    # the OS error surfaces as is or as OutputError naming --out and the reason
    with pytest.raises((OSError, OutputError), match="cross-device"), RunDirectory(out, force=True) as rd:
        (rd.path / "summary.json").write_text('{"new": true}')
        rd.commit()
    assert os.listdir(out) == ["summary.json"]
    assert json.loads((out / "summary.json").read_text()) == {"old": True, "files": ["summary.json"]}
    assert no_partials(tmp_path) and sorted(os.listdir(tmp_path)) == ["run"]


def _kill_run_midway(tmp_path, out, *extra):
    """Start ``elastowear run single`` into ``out``, SIGKILL it once its partial directory holds a file but
    before it finished; returns the partial directories left behind."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    cmd = [sys.executable, "-m", "elastowear", "run", "single", "--out", str(out), "--no-progress", *extra]
    before = {d.name for d in tmp_path.iterdir()}
    proc = subprocess.Popen(cmd, cwd=tmp_path, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline:
            partial = [d for d in tmp_path.iterdir()
                       if d.name.startswith(f".{out.name}.partial-") and d.name not in before]
            # a result file, not just the run's own marker
            if partial and any(f.name != PARTIAL_MARKER for f in partial[0].iterdir()):
                break
            assert proc.poll() is None, proc.stderr.read().decode()
            time.sleep(0.01)
        else:
            raise AssertionError("the run wrote nothing within 120 s")
        assert proc.poll() is None, "the run finished before it could be killed"
        os.kill(proc.pid, signal.SIGKILL)
        assert proc.wait(30) == -signal.SIGKILL
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return [d for d in tmp_path.iterdir() if d.name.startswith(f".{out.name}.")]


def test_kill_9_during_run_leaves_no_result_directory(tmp_path):
    """Guards against: results written straight into --out (a killed run then leaves a directory that looks
    like a result). SIGKILL cannot be caught: only the hidden partial sibling may remain, without
    summary.json; with --force the old result stays complete and untouched."""
    out = tmp_path / "out"
    left = _kill_run_midway(tmp_path, out)
    assert not out.exists()
    assert left and not any((d / "summary.json").exists() for d in left)
    out.mkdir()
    (out / "summary.json").write_text('{"old": true, "files": ["summary.json"]}')  # an elastowear result
    _kill_run_midway(tmp_path, out, "--force")
    assert os.listdir(out) == ["summary.json"]
    assert json.loads((out / "summary.json").read_text()) == {"old": True, "files": ["summary.json"]}


# -- run directory ----------------------------------------------------------------------------------------
def test_refuses_non_empty_directory_without_force(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "old.txt").write_text("keep")
    with pytest.raises(OutputExistsError, match="--force") as info:
        RunDirectory(out)
    assert isinstance(info.value, SceneError)  # bad input: exit status 2
    assert (out / "old.txt").read_text() == "keep"


def test_empty_directory_is_used_and_force_replaces(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    with RunDirectory(out) as rd:
        (rd.path / "summary.json").write_text('{"files": ["summary.json"]}')
        rd.commit()
    assert os.listdir(out) == ["summary.json"]
    with RunDirectory(out, force=True) as rd:
        (rd.path / "new.txt").write_text("new")
        assert os.listdir(out) == ["summary.json"]  # old result intact until the final rename
        rd.commit()
    assert os.listdir(out) == ["new.txt"] and no_partials(tmp_path)


@pytest.mark.parametrize("exc", [RuntimeError("crash"), KeyboardInterrupt()])
def test_crash_leaves_nothing_that_looks_complete(tmp_path, exc):
    out = tmp_path / "run"
    with pytest.raises(type(exc)), RunDirectory(out) as rd:
        (rd.path / "pressure.csv").write_text("x")
        raise exc
    assert not out.exists() and no_partials(tmp_path)


def test_crash_with_force_keeps_old_result(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "summary.json").write_text('{"old": true, "files": ["summary.json"]}')
    with pytest.raises(RuntimeError), RunDirectory(out, force=True) as rd:
        (rd.path / "summary.json").write_text("{}")
        raise RuntimeError("crash before commit")
    assert json.loads((out / "summary.json").read_text()) == {"old": True, "files": ["summary.json"]}
    assert no_partials(tmp_path)


def test_file_in_the_way(tmp_path):
    (tmp_path / "f").write_text("")
    with pytest.raises(OutputExistsError, match="not a directory"):
        RunDirectory(tmp_path / "f", force=True)


# -- pressure data, VTK, plots ----------------------------------------------------------------------------
def test_assemble_pressure_places_patches_on_the_lattice():
    patches, _ = hertz_patches()
    x0, y0, h, P = assemble_pressure(patches)
    assert P.sum() * h**2 == pytest.approx(sum(p.load for p in patches), rel=1e-12)
    for p in patches:
        i, j = round((p.x0 - x0) / h), round((p.y0 - y0) / h)
        np.testing.assert_array_equal(P[i : i + p.p.shape[0], j : j + p.p.shape[1]], p.p)


def test_write_pressure(tmp_path):
    patches, centres = hertz_patches()
    assert write_pressure(tmp_path, patches, centres) == ["pressure.npz", "pressure.csv"]
    data = np.load(tmp_path / "pressure.npz")
    np.testing.assert_array_equal(data["p_1"], patches[1].p)
    np.testing.assert_allclose(data["x_0"], patches[0].x, rtol=1e-12)
    np.testing.assert_allclose(data["centres"], centres, rtol=1e-12)
    rows = np.genfromtxt(tmp_path / "pressure.csv", delimiter=",", names=True)
    line = rows[rows["asperity"] == 0]
    np.testing.assert_allclose(line["y"], 0.0, atol=1e-12)
    j = int(np.argmin(np.abs(patches[0].y)))
    np.testing.assert_allclose(line["p"], patches[0].p[:, j], rtol=1e-12)


def test_pressure_vti_round_trip(tmp_path):
    patches, _ = hertz_patches()
    vtk.write_pressure_vti(tmp_path / "pressure.vti", patches)
    img = pv.read(tmp_path / "pressure.vti")
    x0, y0, h, P = assemble_pressure(patches)
    assert img.n_cells == P.size
    np.testing.assert_allclose(img.cell_data["pressure"].reshape(P.shape, order="F"), P, rtol=1e-12)
    centres = img.cell_centers().points.reshape(P.shape + (3,), order="F")
    np.testing.assert_allclose(centres[3, 5, :2], [x0 + 3 * h, y0 + 5 * h], rtol=1e-12)
    region = img.cell_data["region"].reshape(P.shape, order="F")
    assert set(np.unique(region)) == {-1, 0, 1}


def test_stress_xz_vti_round_trip(tmp_path):
    x = np.linspace(-1.0, 1.0, 9)
    z = np.linspace(0.0, 0.8, 5)
    rng = np.random.default_rng(1)
    stress = rng.normal(size=(9, 5, 6))
    vm = np.abs(rng.normal(size=(9, 5)))
    vtk.write_stress_xz_vti(tmp_path / "stress_xz.vti", x, z, stress, vm)
    img = pv.read(tmp_path / "stress_xz.vti")
    pts = img.points
    for i, k in [(0, 0), (8, 4), (3, 2)]:
        # find the point (x_i, 0, -z_k) and compare all arrays there
        n = int(np.argmin(np.linalg.norm(pts - [x[i], 0.0, -z[k]], axis=1)))
        np.testing.assert_allclose(pts[n], [x[i], 0.0, -z[k]], atol=1e-12, rtol=0)
        for c, name in enumerate(vtk.STRESS_COMPONENTS):
            assert img.point_data[name][n] == pytest.approx(stress[i, k, c], rel=1e-12)
        assert img.point_data["von_mises"][n] == pytest.approx(vm[i, k], rel=1e-12)
        assert img.point_data["depth"][n] == pytest.approx(z[k], rel=1e-12)
    with pytest.raises(NumericalError, match="stress_xz"):
        stress[0, 0, 0] = np.nan
        vtk.stress_xz_image(x, z, stress, vm)


def test_plots_write_png(tmp_path):
    patches, centres = hertz_patches()
    asp = [{"x": c[0], "y": c[1], "x_min": c[0] - 0.3, "x_max": c[0] + 0.3} for c in centres]
    x, z = np.linspace(-1.5, 1.5, 31), np.linspace(0.0, 1.0, 11)
    depth = np.linspace(0.0, 1.0, 50)
    sig = depth * np.exp(-3 * depth)
    plots.pressure_map(tmp_path / "p.png", patches, asp)
    plots.stress_xz(tmp_path / "s.png", x, z, np.outer(np.ones(31), sig[:11]), 2.0, asp)
    plots.stress_profile(tmp_path / "prof.png", depth, sig)
    plots.wear_curve(tmp_path / "w.png", np.array([0.0, 1.0, 1.0, 3.0]), np.array([0.0, 0.0, 0.2, 0.3]),
                     [{"kind": "delamination", "path": 1.0, "depth": 0.2}], 2.0)
    for name in ("p.png", "s.png", "prof.png", "w.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(os.listdir(tmp_path)) == ["p.png", "prof.png", "s.png", "w.png"]


def test_pressure_vti_coarsens_huge_boxes(tmp_path, monkeypatch):
    patches, _ = hertz_patches()
    monkeypatch.setattr(vtk, "MAX_IMAGE_CELLS", 200)
    vtk.write_pressure_vti(tmp_path / "p.vti", patches)
    img = pv.read(tmp_path / "p.vti")
    k = int(img.field_data["coarsening"][0])
    assert k > 1 and img.n_cells <= 200
    h = patches[0].h * k
    assert img.cell_data["pressure"].sum() * h**2 == pytest.approx(sum(p.load for p in patches), rel=1e-12)
