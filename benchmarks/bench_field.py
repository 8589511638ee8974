"""Random-field benchmark: cost per asperity, memory and error for n = 10, 100, 1000 asperities
(docs/performance.md, "Random fields").

Usage: ``python benchmarks/bench_field.py [--counts 10 100 1000] [--no-fine] [--elastic-only] [--breakdown]
[--repeat N] [--out FILE.md]``.

Fields: ``[asperities.random]`` with min_distance 1, height_std 0.01, r = 1, centres in a square of side
``SIDE_FACTOR sqrt(n)`` (area fraction 0.40 of disks of diameter 1), load ``n P1`` with ``P1`` the Hertz load
of a contact radius 0.15 r at the long-term modulus, ``mesh.cells = 16``; elastic (G = 1) and viscoelastic
(c = 5, one term, De = V lambda / 0.15 = 1). Per case: wall time of the contact solve, the median of
``--repeat`` solves and their range (kernel tables and the plan's expected contacts built, cold cache; the
process itself warmed by an untimed solve of the 10-asperity field of each material, so that no row pays the
one-off loading of the compiled kernels: a 3-asperity field takes no precorrected grid, whose
loading the first timed row would then pay, 0.06 s of n = 10's 0.16-0.22 s; no tracing, which slowed the small
solves up to 2x), the process's peak resident memory so far (``getrusage`` high-water mark: cases run in
increasing n, so a row's value is its own peak unless an earlier, smaller case's was higher), candidate cells,
active-set iterations, GMRES iterations (summed over the active sets), operator products (on the active cells,
or once per active-set iteration on all candidate cells to check complementarity:
``ContactSolution.products``; no coarse predictor runs at ``mesh.cells = 16``, whose quarter is below
``bem.solver.contact.PREDICTOR_MIN_COARSE``; unlike the times, these do not depend on the machine's load),
and the
error against a finer grid (``mesh.cells = 24``): relative change of the approach and the largest change of an
asperity's load relative to the mean load. One Markdown table, and below it the two target ratios from the
rows' times per asperity (the elastic cost per asperity, largest over smallest n, and viscoelastic over
elastic per n); ``--breakdown`` adds a second table: the operator product on each solved active set per active
cell (best of 3), its near-field and grid parts and its set-up, which shows whether the cost per cell of a
product stays flat as the field grows."""

from __future__ import annotations

import argparse
import resource
import sys
import time

import numpy as np
from report import emit

from bem import influence, regions
from bem.operator.contact_operator import ActiveSetOperator, ContactOperator
from bem.solver.contact import ContactSolution, solve_contact
from elastowear.scene import Scene, load_scene

SIDE_FACTOR = 1.4
A_TARGET = 0.15
CELLS, FINE = 16, 24
WARM_UP = 10  # asperities of the untimed warm-up field (module docstring)
E_LONG, NU = 2.94, 0.47


def scene(n: int, viscoelastic: bool):
    p1 = 4.0 / 3.0 * E_LONG / (1 - NU**2) * A_TARGET**3
    mat = {"E_long": E_LONG, "nu": NU}
    if viscoelastic:
        mat.update(c=5.0, lambdas=[A_TARGET])  # V = 1: De = V lambda / a = 1
    return load_scene({
        "material": mat,
        "asperities": {"random": {"count": n, "side": SIDE_FACTOR * np.sqrt(n), "min_distance": 1.0,
                                  "height_std": 0.01, "seed": 1}},
        "sliding": {"load": n * p1, "velocity": 1.0}, "mesh": {"cells": CELLS},
    })


def solve(sc, cells: int):
    asp = sc.asperities
    return solve_contact(sc.material.build(), asp.radii_array(), asp.centres(), sc.sliding.load,
                         sc.sliding.velocity, cells=cells, heights=asp.heights_array())


def case(n: int, viscoelastic: bool, fine: bool, repeat: int = 1) -> tuple[dict, Scene, ContactSolution]:
    """One row of the main table, with the scene and its 16-cell solution: the median wall time of
    ``repeat`` solves (each from a cold kernel cache) and their range."""
    sc = scene(n, viscoelastic)
    walls: list[float] = []
    for _ in range(repeat):
        sol = None  # the last solution's memory is not part of the next solve's peak
        influence.clear_cache()
        regions.clear_cache()  # the plan's expected contacts, which the scene's validation computed
        t = time.perf_counter()
        sol = solve(sc, CELLS)
        walls.append(time.perf_counter() - t)
    wall = float(np.median(walls))
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux: kilobytes
    out = {"n": n, "kind": "viscoelastic" if viscoelastic else "elastic", "time": wall, "per": wall / n,
           "range": f"{min(walls):.2f}-{max(walls):.2f}",
           "peak_mb": peak / 2**20, "cells": sol.plan.cells,
           "touching": sum(a.load > 0 for a in sol.asperities), "lin": sol.linear_iterations,
           "rounds": sol.iterations, "products": sol.products,
           "a_mean": float(np.mean([np.sqrt(a.contact_area / np.pi) for a in sol.asperities if a.load > 0])),
           "err_D": None, "err_P": None}
    if fine:
        ref = solve(sc, FINE)
        loads = np.array([a.load for a in sol.asperities])
        out["err_D"] = abs(sol.approach / ref.approach - 1)
        out["err_P"] = float(np.abs(loads - [a.load for a in ref.asperities]).max() / loads.mean())
    return out, sc, sol


def _best(fn, repeat: int = 3) -> float:
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def breakdown(n: int, viscoelastic: bool, sc: Scene, sol: ContactSolution) -> str:
    """One row of the operator-product table: the active set of the solution ``sol`` of scene ``sc``, its
    product and its parts (best of 3, after the solve; kernels built), per active cell."""
    op = ContactOperator(sc.material.build(), sc.sliding.velocity, sol.plan)
    aso = ActiveSetOperator(op, [pt.p > 0 for pt in sol.patches])
    x = np.random.default_rng(0).random(aso.n)
    ns = 1e9 / aso.n
    t_mv = _best(lambda: aso.matvec(x))
    parts = "- | - | -"
    if aso.near is not None:
        buf = np.zeros(aso.near.blocks.size)
        buf[aso.flat] = x
        t_near = _best(lambda: aso.near.apply(buf))
        t_far = _best(lambda: aso.grid.far(x))
        parts = f"{aso.near.pair_count / n:.1f} | {t_near * ns:.0f} | {t_far * ns:.0f}"
    kind = "viscoelastic" if viscoelastic else "elastic"
    setup = _best(lambda: ActiveSetOperator(op, aso.masks)) * ns
    return f"| {n} | {kind} | {aso.n} | {t_mv * ns:.0f} | {parts} | {setup:.0f} |"


def _targets(per: dict[tuple[int, str], float]) -> str:
    """The issue's two ratios from the rows' times per asperity: the spread of the elastic cost per
    asperity over n (largest / smallest) and viscoelastic / elastic per n."""
    el = {n: v for (n, kind), v in per.items() if kind == "elastic"}
    spread = max(el.values()) / min(el.values())
    text = f"Cost per asperity (elastic), largest / smallest over n: {spread:.2f}x"
    ratios = [f"n = {n}: {per[n, 'viscoelastic'] / v:.2f}x" for n, v in el.items()
              if (n, "viscoelastic") in per]
    return text + ("; viscoelastic / elastic " + ", ".join(ratios) if ratios else "") + "."


def fmt(v: float | None) -> str:
    return "-" if v is None else f"{v:.2e}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--counts", type=int, nargs="+", default=[10, 100, 1000])
    ap.add_argument("--no-fine", action="store_true", help="skip the finer-grid error estimate")
    ap.add_argument("--elastic-only", action="store_true")
    ap.add_argument("--breakdown", action="store_true",
                    help="also time the operator product on each solved field per active cell, and its parts")
    ap.add_argument("--repeat", type=int, default=1, help="solves per row (the time is their median)")
    ap.add_argument("--out", help="also write the table to this Markdown file")
    args = ap.parse_args(argv)
    if args.repeat < 1:
        ap.error(f"--repeat {args.repeat}: must be >= 1")
    for ve in (False,) if args.elastic_only else (False, True):
        solve(scene(WARM_UP, ve), CELLS)  # untimed: load the compiled kernels once per process
    rows = ["| n | material | time (s) | range (s) | time / n (s) | peak RSS so far (MB) | candidate cells | "
            "touching | mean a | active-set iterations | GMRES iterations | operator products | "
            "approach error | load error / mean load |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    per: dict[tuple[int, str], float] = {}
    parts = ["", "Operator product on the solved active set (ns per active cell; near-field block pairs "
             "per asperity):", "",
             "| n | material | active cells | product | near block pairs / n | near field | grid far field "
             "| set-up of the product |", "|---|---|---|---|---|---|---|---|"]
    for n in args.counts:
        for ve in (False,) if args.elastic_only else (False, True):
            r, sc, sol = case(n, ve, not args.no_fine, args.repeat)
            per[n, r["kind"]] = r["per"]
            rows.append(f"| {r['n']} | {r['kind']} | {r['time']:.2f} | {r['range']} | {r['per']:.4f} | "
                        f"{r['peak_mb']:.0f} | "
                        f"{r['cells']} | {r['touching']} | {r['a_mean']:.4f} | {r['rounds']} | {r['lin']} | "
                        f"{r['products']} | {fmt(r['err_D'])} | {fmt(r['err_P'])} |")
            print(rows[-1], flush=True)
            if args.breakdown:
                parts.append(breakdown(n, ve, sc, sol))
                print(parts[-1], flush=True)
    rows += ["", _targets(per)]
    if args.breakdown:
        rows += parts
    emit("\n".join(rows), args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
