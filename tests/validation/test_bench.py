"""`elastowear bench --quick`: the tables a user reads (columns, the problem / solver / error-kind labels,
the peers' rows), their errors, and the files written. The builders run on a 16-cell grid (the cost of a
test); the grids --quick asks for are recorded and compared with the documented ones."""

from __future__ import annotations

import importlib.util
import json
import math
import os

import pytest

import validation.bench as bench

CONTACT = ["problem", "N", "solver", "time (s)", "peak MB", "error", "error kind", "time / fast"]
STRESS = ["path", "N", "points", "time (s)", "peak MB", "error (p0)"]
FEM = ["elements per radius", "dofs", "time (s)", "peak MB", "p0 error", "max von Mises error (p0)"]
WEAR = ["m", "window", "depths", "path", "time (s)", "peak MB", "events", "late rate / window integral - 1"]
L2 = "pressure L2 vs Hertz"
MU = "mu vs 96-cell solve"
VE = "viscoelastic c = 5, De = 1"


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """``bench.main(["--quick", ...])`` with every table built on the grid 16 (and the first FEM mesh);
    returns (output directory, the grids main asked for, the exit status)."""
    mp = pytest.MonkeyPatch()
    asked: dict[str, object] = {}
    names = ("contact_rows", "peer_rows", "stress_rows", "fem_rows", "wear_rows")
    real = {k: getattr(bench, k) for k in names}

    def contact(grids, repeat):
        asked["contact"] = (list(grids), repeat)
        return real["contact_rows"]([16], repeat)

    def peers(grids, ours):
        asked["peers"] = list(grids)
        return real["peer_rows"]([16], ours)

    def stress(grids, repeat):
        asked["stress"] = (list(grids), repeat)
        return real["stress_rows"]([16], repeat)

    def fem(meshes):
        asked["fem"] = list(meshes)
        return real["fem_rows"](list(meshes)[:1])

    def wear(repeat):
        asked["wear"] = repeat
        return real["wear_rows"](repeat)

    for name, f in (("contact_rows", contact), ("peer_rows", peers), ("stress_rows", stress),
                    ("fem_rows", fem), ("wear_rows", wear)):
        mp.setattr(bench, name, f)
    out = tmp_path_factory.mktemp("bench") / "b"
    try:
        status = bench.main(["--quick", "--out", str(out)])
    finally:
        mp.undo()
    return out, asked, status


def test_quick_bench_grids_files_and_exit_status(quick):
    """--quick: the grids 32, 64, 128 (docs/performance.md quotes its N = 64 and 128 rows), one repetition,
    FEM meshes 8 and 16; bench.md, bench.json (its manifest lists the files) and the Pareto plot; an
    existing output is not replaced without --force (exit 2)."""
    out, asked, status = quick
    assert status == 0
    assert asked == {"contact": ([32, 64, 128], 1), "peers": [32, 64, 128], "stress": ([32, 64, 128], 1),
                     "fem": [8, 16], "wear": 1}
    doc = json.loads((out / "bench.json").read_text())
    assert set(doc) == {"contact", "stress", "fem", "wear", "files"}
    # the manifest lists every file the directory holds (what --force may replace)
    assert set(os.listdir(out)) == {"bench.json", "bench.md", "pareto.png"} <= set(doc["files"])
    assert (out / "pareto.png").stat().st_size > 1000
    md = (out / "bench.md").read_text()
    for title in ("Contact (side 6a, N x N cells)", "Stress profile (100 depths)", "FEM (axisymmetric P2)",
                  "Wear kinetics"):
        assert f"## {title}\n" in md
    for cols in (CONTACT, STRESS, FEM, WEAR):
        assert "| " + " | ".join(cols) + " |" in md
    assert bench.main(["--quick", "--out", str(out)]) == 2


def test_contact_table_rows_labels_and_errors(quick):
    """Each solver's row with its label and error kind; the solvers of one problem on one grid reach the
    same solution (agreement within the solver tolerance 1e-8 of the pressures; measured 4e-13 elastic,
    6.5e-10 viscoelastic); the errors are a 16-cell grid's discretisation errors (measured 3.2e-2 for the
    pressure, 2.5e-2 for mu: bounds 0.1, about 3x and 4x those)."""
    out, _, _ = quick
    rows = json.loads((out / "bench.json").read_text())["contact"]
    peer = (
        [("elastic Hertz", "tamaas PKR (periodic)", L2)]
        if importlib.util.find_spec("tamaas") is not None
        else [("elastic Hertz", "tamaas", "not installed (pip install 'elastowear[peers]')")]
    )
    peer += [
        ("elastic Hertz", "ContactMechanics",
         "installed; no adapter for its API in this version"
         if importlib.util.find_spec("ContactMechanics") is not None
         else "not installed (pip install 'elastowear[peers]')")
    ]
    assert [(r["problem"], r["solver"], r["error kind"]) for r in rows] == [
        ("elastic Hertz", "fast", L2), ("elastic Hertz", "pk", L2), ("elastic Hertz", "dense", L2),
        (VE, "fast (cold)", MU), (VE, "fast (warm)", MU), (VE, "dense", MU), *peer]
    measured = [r for r in rows if r["N"] is not None]
    for r in measured:
        assert list(r) == CONTACT and r["N"] == 16
        assert math.isfinite(r["error"]) and 0 < r["error"] < 0.1
    by = {(r["problem"], r["solver"]): r for r in measured}
    fast = by[("elastic Hertz", "fast")]
    for r in measured:
        assert r["time / fast"] == pytest.approx(r["time (s)"] / fast["time (s)"], rel=1e-12)
    for s in ("pk", "dense"):
        assert abs(by[("elastic Hertz", s)]["error"] - fast["error"]) < 1e-8
    cold = by[(VE, "fast (cold)")]
    assert by[(VE, "fast (warm)")]["error"] == pytest.approx(cold["error"], rel=1e-12)  # one solve, repeated
    assert abs(by[(VE, "dense")]["error"] - cold["error"]) < 1e-8
    for r in rows[len(measured):]:
        assert r["N"] is None and r["time (s)"] is None and r["error"] is None


def test_stress_fem_and_wear_tables(quick):
    """Stress: the FFT line engine and direct summation give the same profile (to rounding: measured
    1e-16 p0, bound 1e-12), its maximum within 0.02 p0 of Hertz on 16 cells (measured 3.9e-3). FEM at 8
    elements per radius: p0 within 5e-3 (measured 9.5e-4), the von Mises maximum within 0.015 p0
    (measured 2.9e-3). Wear: the late rate within 2.5 % of the window integral (measured 0.46 %, m = 1)."""
    out, _, _ = quick
    doc = json.loads((out / "bench.json").read_text())
    st = doc["stress"]
    assert [r["path"] for r in st] == ["profile, FFT line engine", "profile, direct summation"]
    assert all(list(r) == STRESS and r["points"] % 100 == 0 for r in st)  # 100 depths per column
    assert abs(st[0]["error (p0)"] - st[1]["error (p0)"]) < 1e-12
    assert 0 < st[0]["error (p0)"] < 0.02
    (fe,) = doc["fem"]
    assert list(fe) == FEM and fe["elements per radius"] == 8 and fe["dofs"] > 0
    assert 0 < fe["p0 error"] < 5e-3 and 0 < fe["max von Mises error (p0)"] < 0.015
    we = doc["wear"]
    assert [(r["m"], r["window"], r["depths"], r["path"]) for r in we] == [(0.3, 2.0, 500, 100.0),
                                                                           (1.0, 0.5, 500, 100.0)]
    for r in we:
        assert list(r) == WEAR and r["events"] > 0
        assert abs(r["late rate / window integral - 1"]) < 0.025


def test_hertz_grid_is_the_side_6a_problem():
    """``hertz_grid(n)``: the outermost cell centres at +-3a (the side 6a of the contact table's heading),
    n cells of 6a/n between them (to rounding: 1e-12 a)."""
    from bem.material.viscoelastic import Material
    from bem.reference.hertz import Hertz
    from bem.solver.contact import solve_contact
    from validation import cases
    from validation.measure import hertz_grid

    el = Material(E=2.0 * (1.0 + bench.NU), nu=bench.NU)
    hz = Hertz(bench.LOAD, 1.0, el.E_star)
    for n in (16, 32):
        patch = solve_contact(el, 1.0, cases.ONE, bench.LOAD, 0.0, **hertz_grid(n, hz)).patches[0]
        for x in (patch.x, patch.y):
            assert x.size == n + 1
            assert abs(x[0] + 3 * hz.a) < 1e-12 * hz.a and abs(x[-1] - 3 * hz.a) < 1e-12 * hz.a
