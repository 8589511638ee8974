"""Hostile inputs: each is refused with exit status 2 and one stderr line naming the key
(or runs), before any work, leaving nothing on disk; never a traceback, a hang or a late failure.

Cheap scenes throughout (small ``mesh.cells``, few stages), in-process ``cli.main`` calls; subprocesses
only for signals.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import tomli_w

import bem.solver.contact
from elastowear import cli
from elastowear.scene import SceneError, check_input_file, load_scene
from elastowear.scene.dma import MasterCurveError, read_master_curve, write_master_curve
from elastowear.scene.input_files import MAX_DMA_BYTES, MAX_SCENE_BYTES

CHEAP = ["--set", 'output.want=["contact"]', "--set", "mesh.cells=8"]


def run_main(capsys, *argv: str) -> tuple[int, str, str]:
    rc = cli.main(list(argv))
    out = capsys.readouterr()
    return rc, out.out, out.err


def one_line(err: str) -> str:
    """The single stderr line of a failure (asserting there is exactly one and no traceback)."""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("elastowear: "), err
    return lines[0]


@pytest.fixture
def no_work(monkeypatch):
    """Fail the test if the contact solver is reached (the check must come before any work)."""
    def solve(*args, **kwargs):
        raise AssertionError("the contact solver ran: the check did not come before the work")

    monkeypatch.setattr(bem.solver.contact, "solve_contact", solve)


def dma_scene(tmp_path: Path, dma: str) -> str:
    path = tmp_path / "scene.toml"
    path.write_text(tomli_w.dumps({"material": {"dma": dma}, "asperities": {"count": 1},
                                   "sliding": {"load": 0.04, "velocity": 0.5}, "mesh": {"cells": 8},
                                   "output": {"want": ["contact"]}}))
    return str(path)


# -- 1. input files: regular, bounded, never opened otherwise ---------------------------------------------
@pytest.mark.parametrize("kind", ["fifo", "device", "directory"])
def test_scene_that_is_not_a_regular_file_exits_2_at_once(tmp_path, capsys, no_work, kind):
    path = {"fifo": tmp_path / "scene.toml", "device": Path("/dev/zero"), "directory": tmp_path}[kind]
    if kind == "fifo":
        os.mkfifo(path)  # opening it would block until a writer appears
    t0 = time.perf_counter()
    rc, _, err = run_main(capsys, "run", str(path), "--out", str(tmp_path / "out"))
    line = one_line(err)
    what = {"fifo": "is a FIFO", "device": "is a character device", "directory": "is a directory"}[kind]
    assert rc == 2 and "scene file" in line and str(path) in line and what in line, line
    assert time.perf_counter() - t0 < 5.0
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("kind", ["fifo", "device"])
def test_dma_file_that_is_not_a_regular_file_exits_2_at_once(tmp_path, capsys, no_work, kind):
    path = tmp_path / "curve.csv" if kind == "fifo" else Path("/dev/zero")
    if kind == "fifo":
        os.mkfifo(path)
    t0 = time.perf_counter()
    rc, _, err = run_main(capsys, "run", dma_scene(tmp_path, str(path)), "--out", str(tmp_path / "out"))
    line = one_line(err)
    assert rc == 2 and "material.dma" in line and str(path) in line and "allowed: a regular file" in line
    assert time.perf_counter() - t0 < 5.0
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(("key", "limit"), [("scene file", MAX_SCENE_BYTES), ("DMA file", MAX_DMA_BYTES)])
def test_oversized_input_is_refused_before_reading(tmp_path, key, limit):
    big = tmp_path / "big"
    with open(big, "wb") as fh:  # sparse: the size is there, the bytes are not written
        fh.truncate(limit + 1)
    with pytest.raises(SceneError, match=f"^{key} '.*big': {limit + 1} bytes, more than {limit} bytes"):
        check_input_file(big, key, limit)
    assert check_input_file(big, key, limit + 1) == big  # the limit itself is allowed
    if key == "scene file":
        with pytest.raises(SceneError, match="^scene file .* more than"):
            load_scene(big)


def test_oversized_dma_is_named_by_its_key(tmp_path, capsys, no_work):
    big = tmp_path / "big.csv"
    with open(big, "wb") as fh:
        fh.truncate(MAX_DMA_BYTES + 1)
    rc, _, err = run_main(capsys, "run", dma_scene(tmp_path, str(big)), "--out", str(tmp_path / "out"))
    line = one_line(err)
    assert rc == 2 and "material.dma" in line and f"more than {MAX_DMA_BYTES} bytes" in line


def test_dma_row_with_more_values_than_the_header_names_file_and_line(tmp_path):
    path = tmp_path / "four.csv"
    f = np.logspace(-2, 2, 6)
    write_master_curve(path, f, 1.0 + f, 0.5 * f)
    lines = path.read_text().splitlines()
    lines[3] += ",7.0"  # the third data row, line 4 of the file
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(MasterCurveError, match=r"four\.csv'.*line 4: 4 columns, the header \(line 1\) has 3"):
        read_master_curve(path)


# -- 3. valid materials convert: negligible terms, extreme times, many terms, the DMA unit ----------------
def test_negligible_relaxation_term_runs_and_is_reported(tmp_path, capsys):
    rc, _, err = run_main(capsys, "run", "single", *CHEAP, "--no-progress", "--out", str(tmp_path / "o"),
                          "--set", "material={nu=0.47, relaxation={E_inf=1.0, terms=[{E=1.0, tau=1e-3}, "
                                   "{E=1e-20, tau=1e-2}]}}")
    assert rc == 0, err
    conv = json.loads((tmp_path / "o" / "summary.json").read_text())["derived"]["conversion"]
    assert conv["dropped_terms"] == [{"E": 1e-20, "tau": 1e-2}] and "left out" in conv["notice"]
    assert conv["max_rel_diff"] < 1e-14


def test_modulus_ratio_beyond_double_precision_is_refused_naming_the_key(tmp_path, capsys, no_work):
    rc, _, err = run_main(capsys, "run", "single", *CHEAP, "--out", str(tmp_path / "o"),
                          "--set", "material={nu=0.47, relaxation={E_inf=1e-90, terms=[{E=1e90, tau=1e-3}]}}")
    line = one_line(err)
    assert rc == 2 and "material.relaxation" in line and "E(0)/E_inf = 1e+180" in line
    assert not (tmp_path / "o").exists()


def test_creep_form_beyond_the_modulus_ratio_is_refused(capsys, no_work):
    rc, _, err = run_main(capsys, "run", "single", *CHEAP, "--set", "material.c=1e13",
                          "--set", "material.lambdas=[1.0]")
    line = one_line(err)
    assert rc == 2 and "material.c = 10000000000000.0" in line and "c_eff = E/E_long = 1e+13" in line


@pytest.mark.parametrize("tau", [1e-90, 1e90])
def test_extreme_relaxation_times_run(tmp_path, capsys, tau):
    rc, _, err = run_main(capsys, "run", "single", *CHEAP, "--no-progress", "--out", str(tmp_path / "o"),
                          "--set", "material={nu=0.47, relaxation={E_inf=1.0, terms=["
                                   f"{{E=1.0, tau={tau}}}, {{E=2.0, tau=1.0}}]}}}}")
    assert rc == 0, err
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["derived"]["conversion"][
        "max_rel_diff"] < 1e-13


def test_fifty_terms_over_thirty_decades_run(tmp_path, capsys):
    terms = ", ".join(f"{{E=0.2, tau={t!r}}}" for t in np.logspace(-15, 15, 50).tolist())
    rc, _, err = run_main(capsys, "run", "single", *CHEAP, "--no-progress", "--out", str(tmp_path / "o"),
                          "--set", f"material={{nu=0.47, relaxation={{E_inf=1.0, terms=[{terms}]}}}}")
    assert rc == 0, err
    d = json.loads((tmp_path / "o" / "summary.json").read_text())["derived"]
    assert len(d["creep"]) == 50 and d["conversion"]["max_rel_diff"] < 1e-13
    assert d["c_eff"] == pytest.approx(11.0, rel=1e-14)


def test_dma_frequency_unit_is_honoured(tmp_path):
    """The same numbers labelled Hz and rad/s: the rad/s reading is the Hz one slowed by 2 pi. Both fit
    and convert; their moduli agree under t -> 2 pi t to within the two fits' errors, and the
    modulus-weighted mean ln tau differs by ln 2 pi to within half a grid step (ln 10 / (2 per_decade))."""
    from bem.material.prony import RelaxationSeries, RelaxationTerm

    truth = RelaxationSeries(1.0, tuple(RelaxationTerm(0.3, float(t)) for t in np.logspace(-5, 1, 25)))
    f = np.logspace(-2, 4, 61)  # six decades
    e = truth.complex_modulus(2 * np.pi * f)
    per = 3
    fits = {}
    for unit in ("Hz", "rad/s"):
        path = tmp_path / f"{unit[0]}.csv"
        write_master_curve(path, f, e.real, e.imag, unit=unit)
        res = load_scene({"material": {"dma": str(path), "dma_terms_per_decade": per},
                          "output": {"want": []}}).material._resolved
        fits[unit] = res
    hz, rad = fits["Hz"].relaxation, fits["rad/s"].relaxation
    bound = sum(r.fit.storage_max_rel_error + r.fit.loss_max_rel_error for r in fits.values())
    w = 2 * np.pi * f
    # the bound is the two fits' own errors (an estimate): measured 0.17 x it
    assert np.max(np.abs(rad.complex_modulus(w / (2 * np.pi)) / hz.complex_modulus(w) - 1.0)) < bound

    def mean_log_tau(s):
        return float(np.sum(s.E * np.log(s.tau)) / np.sum(s.E))

    # half the tau grid's log spacing (a location on the grid): measured 0.020 x it
    assert abs(mean_log_tau(rad) - mean_log_tau(hz) - math.log(2 * np.pi)) < math.log(10) / (2 * per)
    for r in fits.values():
        assert r.check.max_rel_diff < 1e-13


# -- 5. refused at validation, naming their own key ------------------------------------------------------
STAGES = ["--set", 'output.want=["contact","stress_profile","wear"]', "--set", "mesh.cells=8"]


@pytest.mark.parametrize(("setting", "key", "why"), [
    ("stress.track=1e20", "stress.track = 1e+20", "from the nearest asperity centre"),
    ("stress.depth=1e-300", "stress.depth = 1e-300", "shallower than one contact-grid cell"),
    ("wear.initial_damage=0.999999999", "wear.initial_damage = 0.999999999", "1/(1 - initial_damage)"),
    ("wear.path=1e9", "wear.path = 1000000000.0", "material nodes"),
])
def test_late_failures_are_refused_at_validation_naming_their_key(tmp_path, capsys, no_work, setting, key,
                                                                   why):
    rc, _, err = run_main(capsys, "run", "single", *STAGES, "--set", setting, "--out", str(tmp_path / "o"))
    line = one_line(err)
    assert rc == 2 and key in line and why in line, line
    assert not (tmp_path / "o").exists()


def test_wear_estimate_is_not_stricter_than_the_kinetics(tmp_path, capsys):
    """Just inside the validation estimate's limit (initial_damage <= ~0.9998 at path 10, from the
    long-term Hertz profile) the kinetics on the solved profile run: the estimate refuses only what the
    run would refuse too."""
    rc, _, err = run_main(capsys, "run", "single", *STAGES, "--set", "wear.initial_damage=0.9997",
                          "--no-progress", "--out", str(tmp_path / "o"))
    assert rc == 0, err


@pytest.mark.parametrize("track", [0.0, 3.0, -3.0])
def test_tracks_within_reach_are_accepted(track):
    scene = load_scene(None, ["asperities.count=1", f"stress.track={track}"])
    assert scene.stress.track == track


# -- 7. the Python API: what numpy users pass is accepted, the rest refused naming the argument ---------
def test_api_accepts_numpy_values_and_path_like(tmp_path):
    import elastowear as ew

    scene = ew.load_scene("single", set={"sliding.velocity": np.float64(2.0), "mesh.cells": np.int64(8),
                                         "asperities.positions": np.array([[0.0, 0.0]]),
                                         "material.nu": np.float32(0.25)})
    assert scene.sliding.velocity == 2.0 and scene.mesh.cells == 8 and scene.material.nu == 0.25
    assert scene.asperities.positions == [[0.0, 0.0]]
    path = tmp_path / "s.toml"
    path.write_text('[output]\nwant = ["contact"]\n[mesh]\ncells = 8\n')

    class Where:  # any os.PathLike, not only pathlib
        def __init__(self, target: Path) -> None:
            self.target = target

        def __fspath__(self) -> str:
            return str(self.target)

    assert ew.load_scene(Where(path)).mesh.cells == 8
    res = ew.run(Where(path), out=Where(tmp_path / "o"), progress=False, want="contact")
    assert res.out == tmp_path / "o" and (tmp_path / "o" / "summary.json").is_file()
    assert res.scene.output.want == ["contact"]  # a single string is one name, not its characters


@pytest.mark.parametrize(("call", "argument"), [
    (lambda ew: ew.load_scene(42), "source = 42"),
    (lambda ew: ew.run(42, progress=False), "scene = 42"),
    (lambda ew: ew.run("single", out=5, progress=False), "out = 5"),
    (lambda ew: ew.run("single", out="", progress=False), "out = ''"),
    (lambda ew: ew.run("single", want=5, progress=False), "want = 5"),
    (lambda ew: ew.load_scene("single", set=5), "set = 5"),
    (lambda ew: ew.load_scene("single", set={3: 1.0}), "set key 3"),
])
def test_api_refuses_other_types_naming_the_argument(call, argument, no_work):
    import elastowear as ew

    with pytest.raises(ew.SceneError) as info:
        call(ew)
    assert str(info.value).startswith(argument), str(info.value)


def test_table_override_merges_key_by_key():
    import elastowear as ew

    base = ew.load_scene("single")
    merged = ew.load_scene("single", ["material={nu=0.3}"])
    assert merged.material.nu == 0.3
    assert merged.material.build().E_long == base.material.build().E_long  # E_long kept, not reset
    assert merged.material.build().terms == base.material.build().terms
    # one side of an exclusive pair inside the table still replaces the other side from the preset
    other = ew.load_scene("single", ["material={E=2.0}"])
    assert other.material.E == 2.0 and other.material.E_long is None


def test_empty_out_option_is_refused(tmp_path, capsys, no_work, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc, _, err = run_main(capsys, "run", "single", *CHEAP, "--out", "")
    assert rc == 2 and "--out = ''" in one_line(err)
    assert list(tmp_path.iterdir()) == []  # not runs/<scene>


# -- 4. random fields: O(n log n) placement, deterministic, uniform, hard-core --------------------------
def _field(count: int, side: float, d: float, seed: int = 1):
    from elastowear.scene import RandomFieldSpec, random_field

    return random_field(RandomFieldSpec(count=count, side=side, min_distance=d, seed=seed), 1.0)[0]


@pytest.mark.parametrize(("count", "side"), [(100_000, 600.0), (100_000, 2000.0)], ids=["dense", "sparse"])
def test_hundred_thousand_asperities_are_placed_fast(count, side):
    from scipy.spatial import cKDTree

    t0 = time.perf_counter()
    c = _field(count, side, 1.0)
    assert time.perf_counter() - t0 < 10.0
    assert c.shape == (count, 2) and np.all(np.abs(c) <= side / 2)
    assert cKDTree(c).query(c, k=2)[0][:, 1].min() >= 1.0


@pytest.mark.parametrize(("count", "side"), [(20000, 230.0), (3000, 100.0)], ids=["dense", "sparse"])
def test_random_field_is_uniform_and_deterministic(count, side):
    """Kolmogorov-Smirnov on each coordinate and chi-square on a 5 x 5 grid of the square, at a fixed seed
    (each at the 1 % level; the seed is fixed, so the test is deterministic)."""
    from scipy import stats

    c = _field(count, side, 1.0, seed=3)
    for k in (0, 1):
        assert stats.kstest(c[:, k] / side + 0.5, "uniform").pvalue > 0.01
    counts, _, _ = np.histogram2d(c[:, 0], c[:, 1], bins=5, range=[[-side / 2, side / 2]] * 2)
    assert stats.chisquare(counts.ravel()).pvalue > 0.01
    assert np.array_equal(c, _field(count, side, 1.0, seed=3))
    assert not np.array_equal(c, _field(count, side, 1.0, seed=4))


def test_validator_limit_is_what_the_placer_reaches(capsys, no_work):
    from elastowear.scene.disk_sampling import max_count

    side, d = 60.0, 1.0
    limit = max_count(side, d)
    assert len(_field(limit, side, d)) == limit  # the largest count allowed is placed
    t0 = time.perf_counter()
    rc, _, err = run_main(capsys, "run", *CHEAP, "--set",
                          f"asperities.random={{count={limit + 1}, side={side}, min_distance={d}, seed=1}}")
    line = one_line(err)
    assert rc == 2 and "asperities.random.count" in line and f"count <= {limit}" in line
    assert time.perf_counter() - t0 < 2.0  # refused up front, before any placement


# -- 6. signals and odd outputs ------------------------------------------------------------------------
#: The 100-asperity field's contact (about two minutes): a signal sent once its partial directory exists
#: lands mid-run.
LONG_RUN = ["run", "field", "--out", "run", "--no-progress", "--set", 'output.want=["contact"]']


def _partial(parent: Path) -> list[str]:
    return [p for p in os.listdir(parent) if ".partial-" in p or ".old-" in p]


@pytest.mark.parametrize("sig", [signal.SIGHUP, signal.SIGQUIT, signal.SIGTERM, signal.SIGINT],
                         ids=["HUP", "QUIT", "TERM", "INT"])
def test_every_ending_signal_leaves_nothing_and_exits_128_plus_signal(tmp_path, sig):
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))
    proc = subprocess.Popen([sys.executable, "-m", "elastowear", *LONG_RUN], cwd=tmp_path, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    t0 = time.monotonic()
    while not _partial(tmp_path):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < 60.0
        time.sleep(0.05)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 128 + sig and "Traceback" not in err, err
    assert os.listdir(tmp_path) == []


def test_title_with_control_characters_is_refused(capsys, no_work):
    rc, _, err = run_main(capsys, "run", "single", *CHEAP, "--set", 'title="a\\u0000b"')
    line = one_line(err)
    assert rc == 2 and line.startswith("elastowear: bad input: title = ") and "control character" in line


def test_coincident_centres_are_refused_naming_positions(capsys, no_work):
    rc, _, err = run_main(capsys, "run", "single", *CHEAP,
                          "--set", "asperities.positions=[[0,0],[1,0],[0,0]]")
    line = one_line(err)
    assert rc == 2 and "asperities.positions = [0] and [2] both [0.0, 0.0]" in line


def test_validation_profile_constants_agree_with_the_stress_package():
    """The scene check restates two constants of bem.stress (it must not import it: numba) and the
    kinetics' planner that the kinetics use."""
    import wear.kinetics
    from bem.stress.derived import DEFAULT_DEPTH_RADII, default_depths
    from elastowear.scene import stage_limits

    assert stage_limits.DEFAULT_DEPTH_RADII == DEFAULT_DEPTH_RADII
    a, depth = 0.3, 2.0
    g = 0.25 * a
    z = g * np.sinh(np.linspace(0, 1, 200) * np.arcsinh(depth / g))
    np.testing.assert_allclose(z, default_depths(a, depth=depth, points=200), rtol=1e-12, atol=1e-15)
    assert wear.kinetics.MAX_NODES == stage_limits.MAX_NODES


def _chattr(flag: str, path: Path) -> bool:
    """Set or clear the immutable flag (root with CAP_LINUX_IMMUTABLE on a file system that has it)."""
    return subprocess.run(["chattr", flag, str(path)], capture_output=True).returncode == 0


def _tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in root.rglob("*") if p.is_file()}


def test_force_over_an_undeletable_old_file_fails_and_keeps_it(tmp_path, capsys, no_work, monkeypatch):
    monkeypatch.chdir(tmp_path)
    old = tmp_path / "o"
    old.mkdir()
    (old / "summary.json").write_text("{}")  # a run directory elastowear wrote
    (old / "pressure.csv").write_text("x\n")
    from elastowear.output import files

    ours = files.is_elastowear_dir(old)
    if not ours[0]:
        monkeypatch.setattr(files, "is_elastowear_dir", lambda p: (True, ""))
    before = _tree(old)
    if not _chattr("+i", old / "pressure.csv"):
        pytest.skip("chattr +i not available here")
    try:
        rc, _, err = run_main(capsys, "run", "single", *CHEAP, "--out", "o", "--force")
    finally:
        _chattr("-i", old / "pressure.csv")
    line = one_line(err)
    assert rc == 2 and "--out 'o'" in line and "pressure.csv" in line and "immutable" in line
    assert _tree(old) == before and sorted(os.listdir(tmp_path)) == ["o"]


def test_force_over_a_directory_without_write_permission_fails_before_work(tmp_path, capsys, no_work,
                                                                          monkeypatch):
    """Root ignores permission bits, so the missing permission is simulated where the check looks."""
    monkeypatch.chdir(tmp_path)
    old = tmp_path / "o"
    old.mkdir()
    (old / "summary.json").write_text("{}")
    from elastowear.output import files

    monkeypatch.setattr(files, "is_elastowear_dir", lambda p: (True, ""))
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, mode, **kw: False if Path(p) == old.resolve()
                        else real_access(p, mode, **kw))
    rc, _, err = run_main(capsys, "run", "single", *CHEAP, "--out", "o", "--force")
    line = one_line(err)
    assert rc == 2 and "is not writable" in line and (old / "summary.json").read_text() == "{}"
    assert sorted(os.listdir(tmp_path)) == ["o"]


def test_immutable_out_directory_is_found_before_work(tmp_path, capsys, no_work):
    out = tmp_path / "e"
    out.mkdir()
    if not _chattr("+i", out):
        pytest.skip("chattr +i not available here")
    try:
        rc, _, err = run_main(capsys, "run", "single", *CHEAP, "--out", str(out))
    finally:
        _chattr("-i", out)
    line = one_line(err)
    assert rc == 2 and "cannot be replaced" in line and "immutable" in line
    assert sorted(os.listdir(tmp_path)) == ["e"]


def test_vtk_write_failure_is_one_line_without_vtk_output(tmp_path, capfd):
    """A directory VTK cannot write into: no VTK log lines on the C-level stderr, one OSError."""
    from bem.grid import PressurePatch
    from elastowear.output.vtk import write_pressure_vti

    where = tmp_path / "ro"
    where.mkdir()
    if not _chattr("+i", where):
        pytest.skip("chattr +i not available here")
    try:
        with pytest.raises(OSError, match="VTK writer"):
            write_pressure_vti(where / "pressure.vti", [PressurePatch(0.0, 0.0, 0.1, np.ones((3, 3)))])
    finally:
        _chattr("-i", where)
    captured = capfd.readouterr()
    assert captured.err == "" and captured.out == "", captured.err[:500]
    assert os.listdir(where) == []


# -- 8. fuzz: random keys of the real schema, random values of many types -----------------------------
def _schema_keys() -> list[str]:
    """Every dotted key of the scene model (aliases as in the TOML), tables included."""
    import typing

    from pydantic import BaseModel

    from elastowear.scene import Scene

    def model_in(annotation):
        if isinstance(annotation, type) and issubclass(annotation, BaseModel):
            return annotation
        for arg in typing.get_args(annotation):
            found = model_in(arg)
            if found is not None:
                return found
        return None

    keys: list[str] = []

    def walk(cls, prefix: str) -> None:
        for name, info in cls.model_fields.items():
            key = f"{prefix}{info.alias or name}"
            keys.append(key)
            sub = model_in(info.annotation)
            if sub is not None and len(key.split(".")) < 3:
                walk(sub, key + ".")

    walk(Scene, "")
    return keys


SCHEMA_KEYS = _schema_keys()


def _values():
    from hypothesis import strategies as st

    scalars = st.one_of(
        st.booleans(), st.integers(-10**6, 10**6), st.sampled_from([0, 1, 2, 3, 8, 12, 1000, 10**9]),
        st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, 0.3, 1.0, 1e-300, 1e300, -1.0]),
        st.text(max_size=8), st.sampled_from(["contact", "auto", "inf", "bonded", "", "\x00"]),
        st.builds(np.float64, st.floats(-1e3, 1e3)), st.builds(np.int64, st.integers(-100, 100)))
    return st.recursive(scalars, lambda inner: st.one_of(
        st.lists(inner, max_size=3), st.dictionaries(st.sampled_from(["k", "lambda", "E", "tau", "count",
                                                                      "side", "E_inf", "x"]), inner,
                                                     max_size=3)), max_leaves=6)


def _defaults() -> dict[str, object]:
    """The default value of every dotted key (the schema's defaults), for plausible draws."""
    from elastowear.scene import Scene

    flat: dict[str, object] = {}

    def walk(node: object, prefix: str) -> None:
        if isinstance(node, dict):
            for k, v in node.items():
                walk(v, f"{prefix}{k}.")
        flat[prefix.rstrip(".")] = node

    walk(Scene().model_dump(by_alias=True, exclude_none=True), "")
    return flat


DEFAULTS = _defaults()


def _plausible(key: str):
    """Values near the key's default (same type, scaled within a decade), else small positive numbers."""
    from hypothesis import strategies as st

    d = DEFAULTS.get(key)
    if isinstance(d, bool):
        return st.booleans()
    if isinstance(d, int):
        return st.integers(max(0, d // 2), d * 2 + 2)
    if isinstance(d, float):
        return st.floats(-1.0, 1.0).map(lambda u: d * 10.0 ** u if d else u)
    if d is not None and not isinstance(d, dict):
        return st.just(d)
    return st.one_of(st.floats(0.01, 10.0), st.integers(1, 20))


def _names_a_key(message: str) -> bool:
    sections = {k.split(".")[0] for k in SCHEMA_KEYS}
    return any(k in message for k in SCHEMA_KEYS) or any(f"{s}." in message or f"[{s}]" in message
                                                         for s in sections) or message.startswith("set ")


def test_fuzz_overrides_end_in_a_run_or_a_scene_error(tmp_path_factory, fuzz_examples):
    """Random keys of the real schema (and a few unknown ones) with random values of many types, as Python
    values (the API's set=) and as TOML text (the CLI's --set): each example validates and runs (want=[],
    strict JSON written) or raises SceneError naming a key; no other exception. Seeded (derandomize) with a
    bounded budget, printed below."""
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    import elastowear as ew

    print(f"fuzz: hypothesis derandomize=True (seed fixed by the test), max_examples={fuzz_examples}, "
          f"{len(SCHEMA_KEYS)} schema keys")
    keys = st.sampled_from([*SCHEMA_KEYS, "nosuch.key", "material.nosuch", "wear.window.x"])
    pair = keys.flatmap(lambda k: st.tuples(st.just(k), st.one_of(_plausible(k), _values())))
    overrides = st.lists(pair, min_size=1, max_size=3)
    as_text = st.booleans()
    counter = iter(range(10**6))

    @settings(derandomize=True, max_examples=fuzz_examples, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(overrides, as_text)
    def check(items, text):
        if text:
            import tomli_w

            sets = []
            for k, v in items:
                try:
                    literal = tomli_w.dumps({"v": v}).partition("=")[2].strip()
                except (TypeError, ValueError):
                    literal = repr(v)
                sets.append(f"{k}={literal}")
            chosen: object = sets
        else:
            chosen = dict(items)
        try:
            scene = ew.load_scene("single", set=[*((chosen,) if isinstance(chosen, str) else ()),
                                                 *(chosen if isinstance(chosen, list) else
                                                   list(chosen.items()))] + [("mesh.cells", 8)])
        except ew.SceneError as exc:
            assert _names_a_key(str(exc)), str(exc)
            return
        out = tmp_path_factory.mktemp("fuzz") / f"r{next(counter)}"
        try:
            res = ew.run(scene, want=[], out=out, progress=False)
        except ew.SceneError as exc:
            assert _names_a_key(str(exc)) or "--out" in str(exc), str(exc)
            return
        json.loads((out / "summary.json").read_text(),
                   parse_constant=lambda c: (_ for _ in ()).throw(ValueError(f"non-strict JSON {c}")))
        assert res.summary["scene"]["mesh"]["cells"] == 8

    t0 = time.perf_counter()
    check()
    assert time.perf_counter() - t0 < 60.0


@pytest.mark.slow  # about two minutes of active-set iterations before the plan outgrows the budget
def test_plan_growing_past_the_budget_during_the_solve_names_mesh_cells(tmp_path, capsys):
    """c_eff = 1e6 at a Deborah number of order one: the wake spreads the contact past the cell budget
    while it is solved (not knowable from the closed-form plan): refused naming mesh.cells, nothing
    written."""
    rc, _, err = run_main(capsys, "run", "single", *CHEAP, "--no-progress", "--out", str(tmp_path / "o"),
                          "--set", "material={nu=0.47, E=1.0, c=1e6, lambdas=[1.0]}",
                          "--set", "sliding.velocity=1.25", "--set", "sliding.load=1e-14")
    line = one_line(err)
    assert rc == 2 and "mesh.cells = 8" in line and "candidate cells" in line
    assert not (tmp_path / "o").exists()


def test_vectorised_sequential_addition_is_one_candidate_at_a_time():
    """The chunked random sequential addition accepts exactly the centres a plain loop over the same
    candidates accepts (each tested against every centre accepted before it)."""
    from elastowear.scene.disk_sampling import SPARSE_ATTEMPTS, SPARSE_BATCH, place_disks

    n, side, d = 300, 30.0, 1.0
    got = place_disks(n, side, d, np.random.default_rng(11))
    rng = np.random.default_rng(11)
    acc: list[np.ndarray] = []
    tries = 0
    while len(acc) < n:
        batch = rng.uniform(-side / 2, side / 2, size=(min(SPARSE_BATCH, SPARSE_ATTEMPTS * n - tries), 2))
        tries += len(batch)
        for c in batch:
            if all(np.sum((a - c) ** 2) >= d * d for a in acc):
                acc.append(c)
                if len(acc) == n:
                    break
    np.testing.assert_array_equal(got, np.array(acc))


# -- 2. far-apart spheres cost what isolated ones cost --------------------------------------------------
def test_far_apart_spheres_run_like_one(tmp_path):
    """Two spheres 1e5 apart (the box around both: 1.4e6 x 30 cells) run the contact and the stress
    profile in seconds and give the single sphere's profile (half the load each): the solves agree to
    their tolerance and the depth grids (scaled by the solved contact radius) to ~1e-6 relative; the far
    field is ~(a/d)^2 ~ 1e-11. Bound: 1e-5 of the maximum."""
    import resource

    import elastowear as ew

    t0 = time.perf_counter()
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    two = ew.run("single", want=["contact", "stress_profile", "stress_xz"], progress=False,
                 set={"mesh.cells": 12, "asperities.positions": [[0, 0], [1e5, 0]], "sliding.load": 0.08})
    assert time.perf_counter() - t0 < 60.0  # including first compilation of the stress kernels
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0 < 1_000_000  # kB: < 1 GB more
    one = ew.run("single", want=["contact", "stress_profile"], progress=False,
                 set={"mesh.cells": 12, "sliding.load": 0.04})
    a, b = two.profile["sigma_p"], one.profile["sigma_p"]
    assert np.max(np.abs(a - b)) < 1.1e-6 * b.max()  # measured 2.3e-7
    assert two.stress_xz["x"].max() - two.stress_xz["x"].min() < 100.0  # the plane of one group
