"""``elastowear bench [--quick] [--out DIR] [--force]``: run time against error for every production path.

Tables (Markdown, printed and written to ``DIR/bench.md``, with ``DIR/bench.json`` and the Pareto plot
``DIR/pareto.png``): contact -- fast, Polonsky-Keer and dense (the paper's method, small grids only)
on the elastic Hertz problem (side 6a, N x N cells), viscoelastic (c = 5, De = 1) cold and warm; stress --
the reduced-stress profile by FFT and by direct summation; FEM -- several meshes; wear -- the kinetics of a
500-depth profile to S' = 100. Peers (tamaas, ContactMechanics), where importable, on the same Hertz
problem in the same run, with the time ratio. Timings are medians on a shared machine: compare ratios.
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
import resource
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from bem.material.viscoelastic import Material
from bem.operator import influence
from bem.reference.hertz import Hertz
from bem.solver.contact import solve_contact
from bem.stress import stress_at_points, stress_on_xz_plane, von_mises
from elastowear.options import OptionParser
from elastowear.output.files import OutputError, OutputExistsError, RunDirectory, write_text_atomic
from validation import cases
from validation.checks import _json_tree
from validation.measure import hertz_grid, pressure_l2, timed
from validation.plotting import save, subplots

NU = cases.NU
LOAD = cases.LOAD
#: Largest grid for the assembled dense solver (N^2 x N^2 matrix: 134 MB at N = 64).
DENSE_MAX = 64
PEERS = ("tamaas", "ContactMechanics")


def contact_rows(grids: list[int], repeat: int) -> list[dict[str, Any]]:
    """Elastic Hertz (fast, pk, dense) and viscoelastic (fast cold/warm, dense) on N x N grids."""
    el = Material(E=2.0 * (1.0 + NU), nu=NU)
    hz = Hertz(LOAD, 1.0, el.E_star)
    ve = cases.one_term(5.0)
    hzl = Hertz(LOAD, 1.0, ve.E_star_long)
    V = cases.deborah_velocity(ve, 1.0)
    rows = []
    for n in grids:
        kw = hertz_grid(n, hz)
        solve_contact(el, 1.0, cases.ONE, LOAD, 0.0, **kw)  # kernel build and JIT outside the timing
        methods = ["fast", "pk"] + (["dense"] if n <= DENSE_MAX else [])
        t_fast = None
        for m in methods:
            t, mem, s = timed(
                lambda m=m, kw=kw: solve_contact(el, 1.0, cases.ONE, LOAD, 0.0, method=m, **kw), repeat
            )
            t_fast = t if m == "fast" else t_fast
            rows.append(
                {
                    "problem": "elastic Hertz",
                    "N": n,
                    "solver": m,
                    "time (s)": t,
                    "peak MB": mem,
                    "error": pressure_l2(s.patches[0], hz),
                    "error kind": "pressure L2 vs Hertz",
                    "time / fast": t / t_fast,
                }
            )
        kwv = hertz_grid(n, hzl)
        influence.clear_cache()
        t_cold, mem, _ = timed(lambda kwv=kwv: solve_contact(ve, 1.0, cases.ONE, LOAD, V, **kwv), 1)
        t_warm, _, s = timed(lambda kwv=kwv: solve_contact(ve, 1.0, cases.ONE, LOAD, V, **kwv), repeat, False)
        ref = cases.viscoelastic_one(5.0, 1.0, 96)
        mu_err = abs(s.friction_coefficient / ref.friction_coefficient - 1)
        rows.append(
            {
                "problem": "viscoelastic c = 5, De = 1",
                "N": n,
                "solver": "fast (cold)",
                "time (s)": t_cold,
                "peak MB": mem,
                "error": mu_err,
                "error kind": "mu vs 96-cell solve",
                "time / fast": t_cold / t_fast,
            }
        )
        rows.append(
            {
                "problem": "viscoelastic c = 5, De = 1",
                "N": n,
                "solver": "fast (warm)",
                "time (s)": t_warm,
                "peak MB": float("nan"),
                "error": mu_err,
                "error kind": "mu vs 96-cell solve",
                "time / fast": t_warm / t_fast,
            }
        )
        if n <= DENSE_MAX:
            t, mem, s = timed(
                lambda kwv=kwv: solve_contact(ve, 1.0, cases.ONE, LOAD, V, method="dense", **kwv), 1
            )
            rows.append(
                {
                    "problem": "viscoelastic c = 5, De = 1",
                    "N": n,
                    "solver": "dense",
                    "time (s)": t,
                    "peak MB": mem,
                    "error": abs(s.friction_coefficient / ref.friction_coefficient - 1),
                    "error kind": "mu vs 96-cell solve",
                    "time / fast": t / t_fast,
                }
            )
    return rows


def _tamaas_hertz(n: int, hz: Hertz, nu: float, E: float) -> tuple[float, float]:
    """tamaas' Polonsky-Keer-Rey solver (basic_2d: periodic Westergaard operator) on the side-6a, N x N
    grid; returns (median time of the solve (s), pressure L2 error vs Hertz)."""
    import tamaas as tm

    tm.set_log_level(tm.LogLevel.error)
    side = 6.0 * hz.a
    x = (np.arange(n) + 0.5) * side / n - side / 2
    X, Y = np.meshgrid(x, x, indexing="ij")
    surface = -(X**2 + Y**2) / (2.0 * hz.R)

    def solve() -> np.ndarray:
        model = tm.ModelFactory.createModel(tm.model_type.basic_2d, [side, side], [n, n])
        model.E, model.nu = E, nu
        tm.PolonskyKeerRey(model, surface, 1e-10).solve(hz.P / side**2)
        return np.array(model.traction)

    t, _, p = timed(solve, 3, memory=False)
    exact = hz.pressure(np.hypot(X, Y))
    return t, float(np.sqrt(((p - exact) ** 2).sum() / (exact**2).sum()))


def peer_rows(grids: list[int], ours: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Peers on the same Hertz problem and grids (time ratio to our fast solver of the same run), or one
    row per peer saying it is not installed."""
    el = Material(E=2.0 * (1.0 + NU), nu=NU)
    hz = Hertz(LOAD, 1.0, el.E_star)
    fast = {r["N"]: r["time (s)"] for r in ours if r["problem"] == "elastic Hertz" and r["solver"] == "fast"}
    rows = []
    for name in PEERS:
        if importlib.util.find_spec(name) is None:
            rows.append(
                {
                    "problem": "elastic Hertz",
                    "N": None,
                    "solver": name,
                    "time (s)": None,
                    "error": None,
                    "error kind": "not installed (pip install 'elastowear[peers]')",
                }
            )
        elif name == "tamaas":
            for n in grids:
                t, err = _tamaas_hertz(n, hz, NU, el.E)
                rows.append(
                    {
                        "problem": "elastic Hertz",
                        "N": n,
                        "solver": "tamaas PKR (periodic)",
                        "time (s)": t,
                        "peak MB": float("nan"),
                        "error": err,
                        "error kind": "pressure L2 vs Hertz",
                        "time / fast": t / fast[n],
                    }
                )
        else:
            rows.append(
                {
                    "problem": "elastic Hertz",
                    "N": None,
                    "solver": name,
                    "time (s)": None,
                    "error": None,
                    "error kind": "installed; no adapter for its API in this version",
                }
            )
    return rows


def stress_rows(grids: list[int], repeat: int) -> list[dict[str, Any]]:
    """The reduced-stress profile (100 depths, y = 0) by FFT and by direct summation; error in p0 of the
    maximum against the closed-form Hertz 0.5452 p0 (the BEM pressure of the side-6a problem)."""
    el = Material(E=2.0 * (1.0 + NU), nu=NU)
    hz = Hertz(LOAD, 1.0, el.E_star)
    vm_ref, _ = cases.hertz_axis_max(hz, NU)
    rows = []
    for n in grids:
        sol = solve_contact(el, 1.0, cases.ONE, LOAD, 0.0, **hertz_grid(n, hz))
        z = np.linspace(0.01, 3.0, 100) * hz.a
        x = sol.patches[0].x
        stress_on_xz_plane(sol.patches, NU, x[:4], z[:2])
        t, mem, s = timed(lambda sol=sol, x=x, z=z: stress_on_xz_plane(sol.patches, NU, x, z), repeat)
        vm = von_mises(s).max(axis=0)
        rows.append(
            {
                "path": "profile, FFT line engine",
                "N": n,
                "points": x.size * z.size,
                "time (s)": t,
                "peak MB": mem,
                "error (p0)": abs(vm.max() - vm_ref) / hz.p0,
            }
        )
        X, Z = np.meshgrid(x, z, indexing="ij")
        pts = np.column_stack([X.ravel(), np.zeros(X.size), Z.ravel()])
        t, mem, s = timed(lambda sol=sol, pts=pts: stress_at_points(sol.patches, NU, pts), 1)
        vm = von_mises(s).reshape(X.shape).max(axis=0)
        rows.append(
            {
                "path": "profile, direct summation",
                "N": n,
                "points": x.size * z.size,
                "time (s)": t,
                "peak MB": mem,
                "error (p0)": abs(vm.max() - vm_ref) / hz.p0,
            }
        )
    return rows


def fem_rows(meshes: list[int]) -> list[dict[str, Any]]:
    """FEM (P2, axisymmetric) against Hertz: time, dofs, errors of p0 (relative) and max von Mises (p0)."""
    import fem_check

    rows = []
    for n in meshes:
        hz = fem_check.HertzReference(1.0, NU, 1.0, 0.05)
        vm_ref, _ = hz.max_von_mises()
        t, mem, r = timed(lambda n=n: fem_check.solve_indentation(1.0, NU, 1.0, 0.05, cells_per_radius=n), 1)
        rows.append(
            {
                "elements per radius": n,
                "dofs": r.dofs,
                "time (s)": t,
                "peak MB": mem,
                "p0 error": abs(r.max_pressure / hz.p0 - 1),
                "max von Mises error (p0)": abs(r.max_reduced_stress - vm_ref) / hz.p0,
            }
        )
    return rows


def wear_rows(repeat: int) -> list[dict[str, Any]]:
    """Kinetics of a 500-depth profile to S' = 100 (m = 0.3, W = 2) and m = 1 (steady surface wear)."""
    from validation.wearcheck import hertz_profile
    from wear.kinetics import WearParameters, run_kinetics

    z, s = hertz_profile(500)
    rows = []
    for m in (0.3, 1.0):
        p = WearParameters(m=m, window=2.0 if m < 1 else 0.5, path=100.0)
        t, mem, r = timed(lambda p=p: run_kinetics(z, s, p), repeat)
        rows.append(
            {
                "m": m,
                "window": p.window,
                "depths": z.size,
                "path": p.path,
                "time (s)": t,
                "peak MB": mem,
                "events": len(r.events),
                "late rate / window integral - 1": r.steady_rate / r.steady_rate_estimate - 1,
            }
        )
    return rows


def _md(rows: list[dict[str, Any]]) -> list[str]:
    keys = list(dict.fromkeys(k for r in rows for k in r))

    def f(v: Any) -> str:
        if v is None:
            return "-"
        if isinstance(v, float):
            return "-" if math.isnan(v) else f"{v:.3g}"
        return str(v)

    return (
        ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
        + ["| " + " | ".join(f(r.get(k)) for k in keys) + " |" for r in rows]
        + [""]
    )


def pareto(path_rows: dict[str, list[dict[str, Any]]], out: Path) -> str:
    """Time against error, one series per production path."""
    fig, ax = subplots(1, 1, 6.5, 4.5)
    series: dict[str, list[tuple[float, float]]] = {}
    for r in path_rows["contact"]:
        series.setdefault(f"contact {r['problem']}: {r['solver']}", []).append((r["time (s)"], r["error"]))
    for r in path_rows["stress"]:
        series.setdefault(f"stress {r['path']}", []).append((r["time (s)"], r["error (p0)"]))
    for r in path_rows["fem"]:
        series.setdefault("FEM max von Mises", []).append((r["time (s)"], r["max von Mises error (p0)"]))
    for label, pts in series.items():
        pts = [(t, e) for t, e in pts if t and e and e > 0]
        if pts:
            t, e = zip(*sorted(pts), strict=True)
            ax[0, 0].loglog(t, e, "o-", ms=3, label=label)
    ax[0, 0].set(xlabel="time (s)", ylabel="error", title="run time against error")
    ax[0, 0].legend(fontsize=6)
    return save(fig, out, "pareto.png")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``elastowear bench``; returns the exit status."""
    ap = OptionParser(prog="elastowear bench", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small grids, one repetition")
    ap.add_argument("--out", default="bench-report", metavar="DIR")
    ap.add_argument("--force", action="store_true", help="replace a non-empty output directory")
    try:
        args = ap.parse_args(list(sys.argv[1:] if argv is None else argv))
    except SystemExit as exc:
        return 0 if exc.code in (0, None) else 2
    grids = [32, 64, 128] if args.quick else [64, 128, 256, 512]
    repeat = 1 if args.quick else 3
    try:
        with RunDirectory(args.out, args.force) as rd:
            contact = contact_rows(grids, repeat)
            tables = {
                "contact": contact + peer_rows(grids, contact),
                "stress": stress_rows(grids[:3], repeat),
                "fem": fem_rows([8, 16] if args.quick else [8, 16, 32, 48]),
                "wear": wear_rows(repeat),
            }
            png = pareto(tables, rd.path)
            titles = {
                "contact": "Contact (side 6a, N x N cells)",
                "stress": "Stress profile (100 depths)",
                "fem": "FEM (axisymmetric P2)",
                "wear": "Wear kinetics",
            }
            text = ["# elastowear bench", ""]
            for k, rows in tables.items():
                text += [f"## {titles[k]}", "", *_md(rows)]
            text += [
                f"![pareto]({png})",
                "",
                f"Peak resident memory: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB",
            ]
            md = "\n".join(text) + "\n"
            write_text_atomic(rd.path / "bench.md", md)
            files = sorted({*os.listdir(rd.path), "bench.md", "bench.json"})  # the manifest (see --force)
            write_text_atomic(rd.path / "bench.json", json.dumps({**_json_tree(tables), "files": files},
                                                                 indent=1) + "\n")
            rd.commit()
    except (OutputExistsError, OutputError) as exc:
        print(f"elastowear bench: {exc}", file=sys.stderr)
        return 2
    print(md)
    return 0
