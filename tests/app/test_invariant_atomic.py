"""Atomic outputs for every command: a failure in the middle of writing leaves the old output or none.

Per command (run, fem, validate, bench, sweep) the test makes an old output, then repeats the command
with a failure injected while the last file is written: ``os.replace`` first cuts the finished temporary
file to half its length (what a crash mid-write leaves) and then raises. The old output must be there,
byte for byte, and no partial file or directory may be visible; without an old output, nothing. The FE
reference's own writer (:func:`fem_check.write_outputs`, which fem_check uses without elastowear) is
checked the same way with the JSON dump itself failing half-way.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from elastowear import cli
from fem_check import output as fem_output

REAL_REPLACE = os.replace


class Injected(OSError):
    """The failure the tests inject."""


def _fail_on(monkeypatch, name: str) -> None:
    """``os.replace(src, dst)`` onto a file called ``name``: truncate ``src`` to half, then raise."""

    def replace(src, dst, *args, **kwargs):
        if Path(dst).name == name:
            data = Path(src).read_bytes()
            Path(src).write_bytes(data[: len(data) // 2])
            raise Injected(28, "injected failure while writing", str(dst))
        return REAL_REPLACE(src, dst, *args, **kwargs)

    monkeypatch.setattr(os, "replace", replace)


def _snapshot(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def _no_leftovers(parent: Path, keep: set[str]) -> None:
    assert {p.name for p in parent.iterdir()} == keep, sorted(p.name for p in parent.iterdir())


RUN = ["--no-progress", "--set", "mesh.cells=8", "--set", 'output.want=["contact"]']


def test_run(tmp_path, monkeypatch, capsys):
    out = tmp_path / "run"
    assert cli.main(["run", "single", "--out", str(out), *RUN]) == 0
    old = _snapshot(out)
    _fail_on(monkeypatch, "summary.json")
    assert cli.main(["run", "single", "--out", str(out), "--force", *RUN, "--set", "sliding.load=0.05"]) != 0
    assert _snapshot(out) == old
    _no_leftovers(tmp_path, {"run"})
    fresh = tmp_path / "fresh"
    assert cli.main(["run", "single", "--out", str(fresh), *RUN]) != 0
    _no_leftovers(tmp_path, {"run"})
    assert "injected failure" in capsys.readouterr().err


def test_fem(tmp_path, monkeypatch, capsys):
    out = tmp_path / "fem"
    args = ["fem", "single", "--cells-per-radius", "3", "--out", str(out)]
    assert cli.main(args) == 0
    old = _snapshot(out)
    assert set(json.loads(old["fem_summary.json"])["files"]) == set(old)
    _fail_on(monkeypatch, "fem_summary.json")
    assert cli.main([*args, "--force"]) != 0
    assert _snapshot(out) == old
    _no_leftovers(tmp_path, {"fem"})


def test_fem_check_writer_on_its_own(tmp_path, monkeypatch):
    """fem_check's writer into an existing directory: a JSON dump failing half-way leaves the old summary
    and no temporary file."""
    import fem_check

    result = fem_check.solve_indentation(2.94, 0.47, 1.0, 0.04, cells_per_radius=3)
    out = tmp_path / "direct"
    fem_output.write_outputs(result, out)
    old = _snapshot(out)
    real_dump = json.dump

    def dump(obj, fh, **kw):
        text = json.dumps(obj, **kw)
        fh.write(text[: len(text) // 2])
        raise Injected(28, "injected failure in the JSON dump")

    monkeypatch.setattr(json, "dump", dump)
    with pytest.raises(Injected):
        fem_output.write_outputs(result, out)
    monkeypatch.setattr(json, "dump", real_dump)
    now = _snapshot(out)
    assert now["fem_summary.json"] == old["fem_summary.json"]
    assert set(now) == set(old)  # no temporary file left


def test_validate(tmp_path, monkeypatch, capsys):
    from validation import report

    monkeypatch.setattr(report, "build", lambda *a, **k: [])  # the report's figures are not the point here
    out = tmp_path / "val"
    assert report.main(["--quick", "--out", str(out)]) == 0
    old = _snapshot(out)
    _fail_on(monkeypatch, "report.json")
    assert report.main(["--quick", "--out", str(out), "--force"]) != 0  # exit 2 naming --out and the OS error
    assert _snapshot(out) == old
    _no_leftovers(tmp_path, {"val"})


def test_bench(tmp_path, monkeypatch, capsys):
    from validation import bench

    row = [{"problem": "p", "solver": "s", "time (s)": 1.0, "error": 1e-3}]
    for name in ("contact_rows", "stress_rows", "wear_rows"):
        monkeypatch.setattr(bench, name, lambda *a, **k: list(row))
    monkeypatch.setattr(bench, "peer_rows", lambda *a, **k: [])
    monkeypatch.setattr(bench, "fem_rows", lambda *a, **k: [])
    monkeypatch.setattr(bench, "pareto", lambda tables, out: (Path(out) / "pareto.png").write_bytes(b"png")
                        and "pareto.png")
    out = tmp_path / "bench"
    assert bench.main(["--quick", "--out", str(out)]) == 0
    old = _snapshot(out)
    _fail_on(monkeypatch, "bench.json")
    assert bench.main(["--quick", "--out", str(out), "--force"]) != 0  # exit 2 naming --out and the OS error
    assert _snapshot(out) == old
    _no_leftovers(tmp_path, {"bench"})


@pytest.mark.parametrize("last", ["sweep.csv", "sweep.json"])
def test_sweep(tmp_path, monkeypatch, capsys, last):
    from test_sweep import TINY_TOML

    from elastowear.sweep import run as sweep_mod

    (tmp_path / "tiny.toml").write_text(TINY_TOML)
    spec = tmp_path / "sweep.toml"
    spec.write_text('title = "t"\nbase = "tiny.toml"\n[vary]\n"material.c" = [1.0, 5.0]\n')
    out = tmp_path / "sweep"
    assert sweep_mod.main([str(spec), "--out", str(out), "--no-progress", "--serial"]) == 0
    old = _snapshot(out)
    # a resumed sweep that adds a case: its table and manifest change, so a partial write would show
    spec.write_text('title = "t"\nbase = "tiny.toml"\n[vary]\n"material.c" = [1.0, 5.0, 9.0]\n')
    _fail_on(monkeypatch, last)
    try:
        rc = sweep_mod.main([str(spec), "--out", str(out), "--no-progress", "--serial"])
    except OSError:
        rc = 1
    assert rc != 0
    now = _snapshot(out)
    assert now[last] == old[last]
    # the table is written before the manifest: then it is the complete new one (three cases)
    table = now["sweep.csv"].decode().splitlines()
    assert table == old["sweep.csv"].decode().splitlines() or len(table) == 1 + 3
    assert not [n for n in now if Path(n).name.startswith(".") and "tmp" in n]


def test_run_directory_gets_the_permissions_mkdir_would_give(tmp_path, monkeypatch):
    """The hidden partial directory (mkdtemp: 0o700) is opened up to 0o777 minus the umask before it
    becomes the output, as a directory made by mkdir would be."""
    from elastowear.output.files import RunDirectory

    old = os.umask(0o027)
    try:
        with RunDirectory(tmp_path / "out") as rd:
            (rd.path / "summary.json").write_text('{"files": ["summary.json"]}')
            rd.commit()
    finally:
        os.umask(old)
    assert (tmp_path / "out").stat().st_mode & 0o777 == 0o750


def test_a_case_directory_without_summary_or_error_is_missing(tmp_path):
    """A sweep case interrupted before it wrote anything (no summary.json, no error.json) reads as
    "missing": it is run again, never reported as finished."""
    from test_sweep import TINY_TOML

    from elastowear.sweep.spec import load_sweep
    from elastowear.sweep.table import read_result

    (tmp_path / "tiny.toml").write_text(TINY_TOML)
    spec = tmp_path / "sweep.toml"
    spec.write_text('title = "t"\nbase = "tiny.toml"\n[vary]\n"material.c" = [1.0, 5.0]\n')
    sweep = load_sweep(spec)
    case = sweep.cases[0]
    (tmp_path / "cases" / case.id).mkdir(parents=True)
    r = read_result(case, tmp_path / "cases")
    assert (r.case, r.status, r.summary, r.error) == (case, "missing", None, None)
