"""Hostile input and environments: every failure is one clear line on stderr naming the key or
option, the value and the reason, with exit status 2 (input, options, paths) or 1 (numerical), checked
before the work where it can be known; never a traceback (except with --debug); ``--force`` never
deletes what elastowear did not write; killed runs leave nothing behind that the next run does not clean.

Cheap scenes throughout (``output.want = ["contact"]``, small ``mesh.cells``), in-process ``cli.main``
calls; subprocesses only for the signals.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import bem.solver.contact
from elastowear import cli
from elastowear.output import files as output
from elastowear.scene import load_scene
from elastowear.sweep import cluster as sweep_cluster
from elastowear.sweep import run as sweep_mod

ROOT = Path(__file__).resolve().parents[2]
CHEAP = ["--set", 'output.want=["contact"]', "--set", "mesh.cells=8"]
NOTHING = ["--set", "output.want=[]"]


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


def leftovers(*dirs: Path) -> list[str]:
    """Hidden partial / old / temporary entries left in ``dirs``."""
    return [p for d in dirs if d.is_dir() for p in os.listdir(d)
            if ".partial-" in p or ".old-" in p or p.endswith(".tmp")]


@pytest.fixture
def no_work(monkeypatch):
    """Fail the test if the contact solver is reached (the check must come before any work)."""
    def solve(*args, **kwargs):
        raise AssertionError("the contact solver ran: the check did not come before the work")

    monkeypatch.setattr(bem.solver.contact, "solve_contact", solve)


# -- 1. output paths -----------------------------------------------------------------------------------------
def test_out_under_a_file_exits_2_before_work(tmp_path, capsys, no_work):
    (tmp_path / "some_file").write_text("mine")
    rc, _, err = run_main(capsys, "run", *CHEAP, "--out", str(tmp_path / "some_file" / "sub"))
    line = one_line(err)
    assert rc == 2 and "--out" in line and "some_file" in line and "is not a directory" in line
    assert (tmp_path / "some_file").read_text() == "mine"


def test_out_read_only_parent_exits_2_before_work(tmp_path, capsys, no_work, monkeypatch):
    parent = tmp_path / "ro"
    parent.mkdir()
    real_access = os.access
    # root ignores permission bits, so the read-only file system is simulated where the check looks
    monkeypatch.setattr(output.os, "access",
                        lambda p, mode: False if Path(p) == parent else real_access(p, mode))
    rc, _, err = run_main(capsys, "run", *CHEAP, "--out", str(parent / "run"))
    line = one_line(err)
    assert rc == 2 and "--out" in line and "cannot create it in" in line and "read-only" in line
    assert os.listdir(parent) == []


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only directories")
def test_out_read_only_parent_really(tmp_path, capsys, no_work):
    parent = tmp_path / "ro"
    parent.mkdir()
    parent.chmod(0o555)
    try:
        rc, _, err = run_main(capsys, "run", *CHEAP, "--out", str(parent / "run"))
    finally:
        parent.chmod(0o755)
    assert rc == 2 and "--out" in one_line(err)


def test_mkdir_failure_is_one_line(tmp_path, capsys, no_work, monkeypatch):
    def refuse(*args, **kwargs):
        raise OSError(errno.EROFS, "Read-only file system", str(tmp_path))

    monkeypatch.setattr(output.tempfile, "mkdtemp", refuse)
    rc, _, err = run_main(capsys, "run", *CHEAP, "--out", str(tmp_path / "run"))
    line = one_line(err)
    assert rc == 2 and "--out" in line and "Read-only file system" in line


def test_out_symlink_to_empty_dir_is_written_through(tmp_path, capsys):
    real = tmp_path / "real"
    real.mkdir()
    link = tmp_path / "link"
    link.symlink_to(real)
    rc, out, err = run_main(capsys, "run", *NOTHING, "--out", str(link))
    assert rc == 0, err
    assert link.is_symlink() and (real / "summary.json").is_file()
    # --force onto the symlink: replaced through the link, no dangling .link.old-* or .real.old-*
    rc, _, err = run_main(capsys, "run", *NOTHING, "--out", str(link), "--force")
    assert rc == 0, err
    assert link.is_symlink() and (real / "summary.json").is_file()
    assert leftovers(tmp_path) == []


def test_name_too_long_for_the_hidden_partial_exits_2(tmp_path, capsys, no_work):
    name = "r" * 245  # legal, but ".NAME.partial-XXXXXXXX" is 263 characters
    rc, _, err = run_main(capsys, "run", *CHEAP, "--out", str(tmp_path / name))
    line = one_line(err)
    assert rc == 2 and "--out" in line and "245 characters" in line and "at most 237" in line
    assert os.listdir(tmp_path) == []


def test_full_disk_is_one_line_naming_out(tmp_path, capsys, monkeypatch):
    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(output.os, "fsync", full)  # every atomic write fsyncs
    rc, _, err = run_main(capsys, "run", *CHEAP, "--out", str(tmp_path / "run"))
    line = one_line(err)
    assert rc == 2 and "--out" in line and "No space left on device" in line
    assert os.listdir(tmp_path) == []  # neither the run nor its partial directory


def _in_own_mount(tmp_path: Path, options: str, argv: list[str]) -> subprocess.CompletedProcess:
    """Run ``elastowear argv`` in a private mount namespace with a tmpfs (``options``) on ``tmp_path/m``
    (a real read-only or full file system, without touching the machine's mounts); stdout ends with
    ``LEFT`` and the entries left on that file system."""
    if subprocess.run(["unshare", "-m", "true"], capture_output=True).returncode != 0:
        pytest.skip("no private mount namespaces here (unshare -m)")
    mnt = tmp_path / "m"
    mnt.mkdir()
    cmd = (f"mount -t tmpfs -o {options} tmpfs {mnt} && cd {tmp_path} && {sys.executable} -m elastowear "
           + " ".join(f"'{a}'" for a in argv) + f"; rc=$?; echo LEFT; ls -A {mnt}; exit $rc")
    return subprocess.run(["unshare", "-m", "sh", "-c", cmd], capture_output=True, text=True, timeout=120,
                          env=dict(os.environ, PYTHONPATH=str(ROOT)))


def test_read_only_file_system_really(tmp_path):
    res = _in_own_mount(tmp_path, "ro,size=1m", ["run", *CHEAP, "--out", str(tmp_path / "m" / "run")])
    line = one_line(res.stderr)
    assert res.returncode == 2 and "--out" in line and "read-only" in line, res.stderr
    assert res.stdout.split("LEFT")[-1].split() == []


def test_full_disk_really(tmp_path):
    """A 4 KiB file system: the partial directory and its marker fit, the first result file does not."""
    res = _in_own_mount(tmp_path, "size=4k", ["run", *CHEAP, "--out", str(tmp_path / "m" / "run")])
    line = one_line(res.stderr)
    assert res.returncode == 2 and "--out" in line and "No space left on device" in line, res.stderr
    assert res.stdout.split("LEFT")[-1].split() == []  # the partial directory was removed


def test_sweep_out_on_a_read_only_file_system_really(tmp_path):
    sweep = tmp_path / "s.toml"
    sweep.write_text('title = "t"\nbase = "single"\n[set]\n"output.want" = ["contact"]\n[vary]\n'
                     '"wear.m" = [0.3]\n')
    res = _in_own_mount(tmp_path, "ro,size=1m", ["sweep", str(sweep), "--out", str(tmp_path / "m" / "out"),
                                                 "--serial", "--no-progress"])
    assert res.returncode == 2 and "--out" in res.stderr and "Read-only file system" in res.stderr
    assert "Traceback" not in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_validate_out_on_a_read_only_file_system_really(tmp_path):
    res = _in_own_mount(tmp_path, "ro,size=1m", ["validate", "--only", "limits", "--out",
                                                 str(tmp_path / "m" / "report")])
    assert res.returncode == 2 and "--out" in res.stderr and "read-only" in res.stderr, res.stderr
    assert "Traceback" not in res.stderr


def test_sweep_out_unwritable_exits_2(tmp_path, capsys, monkeypatch):
    sweep = tmp_path / "s.toml"
    sweep.write_text('title = "t"\nbase = "single"\n[set]\n"output.want" = ["contact"]\n"mesh.cells" = 8\n'
                     '[vary]\n"wear.m" = [0.3]\n')
    (tmp_path / "f").write_text("")
    rc = sweep_mod.main([str(sweep), "--out", str(tmp_path / "f" / "sub"), "--serial", "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2 and "--out" in err and "Not a directory" in err and "Traceback" not in err

    def refuse(path, *args, **kwargs):
        raise PermissionError(errno.EACCES, "Permission denied", str(path))

    monkeypatch.setattr(Path, "mkdir", refuse)
    rc = sweep_mod.main([str(sweep), "--out", str(tmp_path / "ro" / "out"), "--serial", "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2 and "--out" in err and "Permission denied" in err and "Traceback" not in err


@pytest.mark.parametrize("opt", ["--workers", "--threads-per-worker"])
def test_sweep_worker_counts_are_bounded(tmp_path, capsys, opt):
    sweep = tmp_path / "s.toml"
    sweep.write_text('title = "t"\nbase = "single"\n[vary]\n"wear.m" = [0.3]\n')
    rc = sweep_mod.main([str(sweep), "--out", str(tmp_path / "o"), opt, "100000", "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2 and f"{opt} = 100000: allowed: an integer in [1, " in err and not (tmp_path / "o").exists()


def test_unreachable_scheduler_leaves_no_empty_cases(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(sweep_cluster, "CONNECT_TIMEOUT", 1)
    sweep = tmp_path / "s.toml"
    sweep.write_text('title = "t"\nbase = "single"\n[set]\n"output.want" = ["contact"]\n[vary]\n'
                     '"wear.m" = [0.3]\n')
    out = tmp_path / "out"
    rc = sweep_mod.main([str(sweep), "--out", str(out), "--scheduler", "tcp://127.0.0.1:9", "--no-progress"])
    assert rc == 1 and "no scheduler answered within 1 s" in capsys.readouterr().err
    assert not out.exists()


# -- 2. valid-looking scenes that would die late -------------------------------------------------------------
@pytest.mark.parametrize("sets, key, text", [
    (["wear.path=1e5", 'output.want=["wear"]', "mesh.cells=12"], "wear.path = 100000.0", "material nodes"),
    (["asperities.positions=[[0,0],[1e5,0]]", 'output.want=["stress_profile"]'], "asperities.positions",
     "4194304 cells from the origin"),
    (["asperities.positions=[[0,0],[1e5,0]]", 'output.want=["vtk"]'], "asperities.positions",
     "4194304 cells from the origin"),
    (["asperities.positions=[[0,0],[1e7,0]]", 'output.want=["stress_xz"]'], "asperities.positions",
     "4194304 cells from the origin"),
    (["asperities.count=500", "asperities.spacing=90", "sliding.load=20", "stress.depth=10",
      'output.want=["stress_profile"]'], "asperities.spacing",
     "the stress stages (output.want has stress_profile) work on the dense lattice box"),
    (["asperities.positions=[[0,0],[1e308,0]]"], "asperities.positions[1][0] = 1e+308", "|value| > 1e+100"),
    (["asperities.count=1000000"], "asperities.count = 1000000", "at most 1810 asperities"),
    (["material.E=1e300"], "material.E = 1e+300", "|value| > 1e+100"),
    (["asperities.radius=1e200"], "asperities.radius = 1e+200", "|value| > 1e+100"),
    (["stress.depth=1e300"], "stress.depth = 1e+300", "|value| > 1e+100"),
    (["stress.depth=1e5", 'output.want=["stress_profile"]'], "stress.depth = 100000.0",
     "the stress grids hold at most 4194304 cells"),
    (["sliding.load=1e-300"], "asperities.spacing", "cells of the lattice"),
])
def test_late_deaths_exit_2_naming_the_key(tmp_path, capsys, sets, key, text):
    t0 = time.perf_counter()
    rc, _, err = run_main(capsys, "run", *[a for s in sets for a in ("--set", s)], "--out",
                          str(tmp_path / "run"))
    line = one_line(err)
    assert rc == 2 and key in line and text in line, line
    assert not (tmp_path / "run").exists() and leftovers(tmp_path) == []
    # scene checks are instantaneous; wear.path needs the contact and the profile first (~seconds)
    assert time.perf_counter() - t0 < (20.0 if "wear" in key else 2.0)


def test_many_asperities_validate_sub_quadratically():
    """4000 asperities at mesh.cells = 4 took 24-28 s to validate (an O(n^2) Python loop over pairs in
    bem.plan.regions.plan_regions); the closed-form plan with vectorised region merging makes it about a
    second
    (loose bound: 5 s)."""
    t0 = time.perf_counter()
    s = load_scene(None, ["asperities.count=4000", "mesh.cells=4", "asperities.spacing=3.0",
                          "sliding.load=1.0"])
    assert s.asperities.n == 4000 and time.perf_counter() - t0 < 5.0


def test_far_apart_vtk_is_coarsened_not_dense(tmp_path, capsys):
    """Two asperities 3e4 apart: the pressure image is averaged in k x k blocks while it is assembled."""
    import pyvista as pv

    rc, _, err = run_main(capsys, "run", "single", "--set", "asperities.positions=[[0,0],[3e4,0]]",
                          "--set", "mesh.cells=8", "--set", 'output.want=["vtk"]',
                          "--out", str(tmp_path / "v"))
    assert rc == 0, err
    img = pv.read(tmp_path / "v" / "pressure.vti")
    k = int(img.field_data["coarsening"][0])
    assert k >= 2 and img.n_cells <= 4_000_000
    assert float(img.cell_data["pressure"].max()) > 0.0


def test_endless_device_as_scene_exits_2(capsys):
    t0 = time.perf_counter()
    rc, _, err = run_main(capsys, "run", "/dev/zero")
    line = one_line(err)
    assert rc == 2 and "/dev/zero" in line and "is a character device" in line
    assert time.perf_counter() - t0 < 5.0


def test_utf8_bom_is_accepted(tmp_path, capsys):
    scene = tmp_path / "bom.toml"
    scene.write_bytes(b'\xef\xbb\xbftitle = "with a BOM"\n[output]\nwant = []\n')
    rc, _, err = run_main(capsys, "run", str(scene), "--out", str(tmp_path / "o"))
    assert rc == 0, err
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["scene"]["title"] == "with a BOM"


@pytest.mark.parametrize("value, ok", [("'Infinity'", False), ("'infinity'", False), ("'INF'", False),
                                       ("'inf'", True), ("inf", True)])
def test_window_only_the_documented_inf_spelling(tmp_path, capsys, value, ok):
    rc, _, err = run_main(capsys, "run", *NOTHING, "--set", f"wear.window={value}",
                          "--out", str(tmp_path / "o"))
    if ok:
        assert rc == 0, err
    else:
        assert rc == 2 and "wear.window" in one_line(err)


# -- 3. free text --------------------------------------------------------------------------------------------
def test_title_is_drawn_literally(tmp_path, capsys):
    title = r"a $\frac{ b$ c ^_ {x} $$ \\"
    rc, _, err = run_main(capsys, "run", "single", "--set", f"title={title}", "--set", "mesh.cells=8",
                          "--set", 'output.want=["plots"]', "--out", str(tmp_path / "p"))
    assert rc == 0, err
    assert (tmp_path / "p" / "pressure_map.png").stat().st_size > 1000
    assert json.loads((tmp_path / "p" / "summary.json").read_text())["scene"]["title"] == title


def test_huge_title_is_cut_in_the_plots(tmp_path, capsys):
    title = "word " * 20000
    rc, _, err = run_main(capsys, "run", "single", "--set", f"title='{title}'", "--set", "mesh.cells=8",
                          "--set", 'output.want=["plots"]', "--out", str(tmp_path / "p"))
    assert rc == 0, err
    assert (tmp_path / "p" / "pressure_map.png").stat().st_size < 500_000


# -- 4. fem options ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("n", ["0", "-3", "1", "100000"])
def test_fem_cells_per_radius_out_of_range(tmp_path, capsys, n):
    rc, _, err = run_main(capsys, "fem", "--cells-per-radius", n, "--out", str(tmp_path / "f"))
    line = one_line(err)
    assert rc == 2 and f"--cells-per-radius = {n}" in line and "[2, 128]" in line
    assert not (tmp_path / "f").exists()


# -- 5. data safety ------------------------------------------------------------------------------------------
def test_force_refuses_a_directory_of_user_files(tmp_path, capsys):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("precious")
    rc, _, err = run_main(capsys, "run", *NOTHING, "--out", str(mine), "--force")
    line = one_line(err)
    assert rc == 2 and str(mine) in line and "only a directory elastowear wrote" in line
    assert os.listdir(mine) == ["thesis.tex"] and (mine / "thesis.tex").read_text() == "precious"


def test_force_replaces_its_own_run_but_not_one_with_user_files_added(tmp_path, capsys):
    out = tmp_path / "run"
    assert run_main(capsys, "run", *NOTHING, "--out", str(out))[0] == 0
    assert run_main(capsys, "run", *NOTHING, "--out", str(out), "--force")[0] == 0
    (out / "notes.txt").write_text("mine")
    rc, _, err = run_main(capsys, "run", *NOTHING, "--out", str(out), "--force")
    line = one_line(err)
    assert rc == 2 and "'notes.txt'" in line and "does not list" in line
    assert (out / "notes.txt").read_text() == "mine" and (out / "summary.json").is_file()


def test_python_api_follows_the_same_output_rules(tmp_path):
    import elastowear as ew
    from elastowear.scene import SceneError

    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "data.csv").write_text("1,2\n")
    with pytest.raises(SceneError, match="only a directory elastowear wrote"):
        ew.run(ew.load_scene("single"), want=[], out=mine, force=True)
    assert os.listdir(mine) == ["data.csv"]
    res = ew.run(ew.load_scene("single"), want=[], out=tmp_path / "run")
    assert res.summary["files"] == ["summary.json"] and leftovers(tmp_path) == []


def test_force_onto_the_current_directory_is_refused(tmp_path, capsys, monkeypatch):
    (tmp_path / "keep.txt").write_text("mine")
    monkeypatch.chdir(tmp_path)
    for target in (".", str(tmp_path), ".."):
        rc, _, err = run_main(capsys, "run", *NOTHING, "--out", target, "--force")
        line = one_line(err)
        assert rc == 2 and "current directory" in line
    assert os.listdir(tmp_path) == ["keep.txt"]


#: A run whose work outlasts any signal latency (the 100-asperity field's contact: about two minutes), so a
#: signal sent once its partial directory exists always lands mid-run.
LONG_RUN = ["run", "field", "--out", "run", "--no-progress", "--set", 'output.want=["contact"]']


#: Seconds a signalled run may take to stop. Numba cannot be interrupted while it compiles, and in a fresh
#: checkout this run is the first to compile the field's grid kernels (tens of seconds on a loaded machine).
SIGNAL_LATENCY = 300


def _spawn(args: list[str], cwd: Path) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    # SIGINT at its default disposition, as under a terminal: a shell without job control starts
    # background jobs (e.g. a CI step sent to the background) with SIGINT ignored, which Python keeps.
    return subprocess.Popen([sys.executable, "-m", "elastowear", *args], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _claimed(parent: Path) -> bool:
    """A partial directory exists and its owner marker is complete: before the marker is written the
    directory is not provably elastowear's, and a kill in that instant leaves it for the user."""
    for name in leftovers(parent):
        try:
            json.loads((parent / name / output.PARTIAL_MARKER).read_text(encoding="utf-8"))
            return True
        except (OSError, ValueError):
            pass
    return False


def _wait_for_partial(parent: Path, proc: subprocess.Popen, timeout: float = 60.0) -> None:
    t0 = time.monotonic()
    while not _claimed(parent):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < timeout
        time.sleep(0.05)


@pytest.mark.parametrize("sig, rc_expected, text", [(signal.SIGTERM, 143, "terminated by SIGTERM"),
                                                    (signal.SIGINT, 130, "interrupted")])
def test_sigterm_like_sigint_leaves_nothing(tmp_path, sig, rc_expected, text):
    proc = _spawn(LONG_RUN, tmp_path)
    _wait_for_partial(tmp_path, proc)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=SIGNAL_LATENCY)
    assert proc.returncode == rc_expected and text in err and "Traceback" not in err
    assert os.listdir(tmp_path) == []


def test_stale_partial_of_a_killed_run_is_removed_by_the_next_run(tmp_path, capsys):
    proc = _spawn(LONG_RUN, tmp_path)
    _wait_for_partial(tmp_path, proc)
    proc.kill()  # SIGKILL: no chance to clean up
    proc.communicate(timeout=60)
    stale = leftovers(tmp_path)
    assert len(stale) == 1 and stale[0].startswith(".run.partial-")
    foreign = tmp_path / ".run.partial-byhand"  # not elastowear's: no marker
    foreign.mkdir()
    (foreign / "x").write_text("mine")
    other = tmp_path / ".other.partial-zzz"  # another output's partial directory
    other.mkdir()
    rc, _, err = run_main(capsys, "run", *NOTHING, "--out", str(tmp_path / "run"))
    assert rc == 0
    assert f"removed {str(tmp_path / stale[0])!r}, left by a killed elastowear run (pid {proc.pid})" in err
    assert sorted(leftovers(tmp_path)) == [".other.partial-zzz", ".run.partial-byhand"]
    assert (foreign / "x").read_text() == "mine"


def test_partial_of_a_live_run_is_left_alone(tmp_path):
    with output.RunDirectory(tmp_path / "run") as live:  # this process is alive
        with output.RunDirectory(tmp_path / "run") as second:
            assert live.path.is_dir() and second.path.is_dir()
            second.commit()
        assert live.path.is_dir()


# -- the single error path -----------------------------------------------------------------------------------
def test_internal_error_is_one_line_and_debug_shows_the_traceback(tmp_path, capsys, monkeypatch):
    def broken(*args, **kwargs):
        raise KeyError("unexpected")

    monkeypatch.setattr(bem.solver.contact, "solve_contact", broken)
    rc, _, err = run_main(capsys, "run", *CHEAP, "--out", str(tmp_path / "a"))
    assert rc == 1 and "internal error: KeyError" in one_line(err) and "--debug" in err
    rc, _, err = run_main(capsys, "--debug", "run", *CHEAP, "--out", str(tmp_path / "b"))
    assert rc == 1 and "Traceback" in err and "internal error: KeyError" in err
    assert leftovers(tmp_path) == []


# -- the fuzz table ------------------------------------------------------------------------------------------
KEYS = ["material.nu", "material.E", "material.E_long", "material.c", "material.lambdas", "asperities.radius",
        "asperities.count", "asperities.spacing", "asperities.positions", "sliding.load", "sliding.velocity",
        "mesh.cells", "stress.depth", "stress.points", "wear.window", "wear.path", "wear.m", "title",
        "output.want", "material", "nosuch.key", "wear.window.x", "", "asperities"]
VALUES = ["1e308", "-1e308", "1e-300", "0", "-1", "nan", "inf", "-inf", "'Infinity'", "'inf'", "[]", "{}",
          "[[0,0],[1e5,0]]", "[[0,0],[1e308,0]]", "[[0,0]]", "[1,2,3]", "true", "1000000", "2", "0.3",
          '"$\\frac{"', "'\x00'", "[\"contact\"]", "[\"plots\",\"vtk\"]", "{k=1}", "=", "", "1e5", "4"]
PATHS = ["new", "nested/deeper/run", "file/sub", "mine", "mine_force", "long", "dot", "link"]


def _strict_json(path: Path) -> None:
    def refuse(token: str) -> None:
        raise ValueError(f"non-strict JSON constant {token}")

    json.loads(path.read_text(), parse_constant=refuse)


def _tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in root.rglob("*") if p.is_file()}


SETS = st.tuples(st.sampled_from(KEYS), st.sampled_from(VALUES)).map(lambda kv: f"{kv[0]}={kv[1]}")
#: Valid but extreme settings (they reach the solver: exit 0, or 1/2 with a clear line).
EDGES = st.sampled_from([
    "sliding.velocity=0", "sliding.velocity=1e4", "material.c=1000", "material.lambdas=[1e-6]",
    "material.c=5", "material.lambdas=[1e3]", "sliding.load=0.9", "sliding.load=1e-9", "material.E=1e-9",
    "material.E=1e9", "material.nu=0.4999", "material.nu=0", "mesh.cells=4", "asperities.radius=1e-3",
    "asperities.radius=1e3", 'title="$\\frac{$ \\\\ {x"', "wear.window=inf", "stress.points=2",
    "asperities.positions=[[0,0],[2e4,0]]", "asperities.positions=[[0,0],[0,3]]", "asperities.count=3",
])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(sets=st.lists(st.one_of(SETS, EDGES, EDGES, st.text(max_size=12)), max_size=3),
       where=st.sampled_from(PATHS))
def test_fuzz_scene_values_sets_and_paths(capsys, monkeypatch, sets, where):
    """Whatever the --set strings and output path: exit status 0, 1 or 2, no traceback, every stderr line
    an ``elastowear:`` line, no partial/old/temporary directory left, the user's files untouched, and a
    successful run's summary.json strict JSON."""
    root = Path(tempfile.mkdtemp(prefix="fuzz-"))
    try:
        (root / "file").write_text("user file")
        (root / "mine").mkdir()
        (root / "mine" / "data.csv").write_text("1,2\n")
        (root / "mine_force").mkdir()
        (root / "mine_force" / "notes.txt").write_text("keep")
        (root / "empty").mkdir()
        (root / "link").symlink_to(root / "empty")
        before = _tree(root)
        monkeypatch.chdir(root)
        target = {"long": "x" * 250, "dot": "."}.get(where, where)
        argv = ["run", "single", "--set", 'output.want=["contact"]', "--set", "mesh.cells=6"]
        argv += [a for s in sets for a in ("--set", s)]
        argv += ["--out", target] + (["--force"] if where in ("mine_force", "dot") else [])
        rc = cli.main(argv)
        err = capsys.readouterr().err
        assert rc in (0, 1, 2), (argv, rc, err)
        assert "Traceback" not in err, err
        assert all(ln.startswith("elastowear: ") for ln in err.splitlines() if ln.strip()), err
        assert [p for p in root.rglob("*") if ".partial-" in p.name or ".old-" in p.name] == []
        after = _tree(root)
        assert {k: v for k, v in after.items() if k in before} == before  # nothing of the user's changed
        if rc == 0:
            out = root / target
            _strict_json(out / "summary.json")
            new = set(after) - set(before)
            assert new and all(Path(f).parts[0] in (target.split("/")[0], "empty") for f in new)
    finally:
        shutil.rmtree(root, ignore_errors=True)

