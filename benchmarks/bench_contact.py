"""Contact-solver benchmark: run time against error (docs/performance.md, "Contact solver").

Usage: ``python benchmarks/bench_contact.py [--quick] [--only TABLE ...] [--out FILE.md]``. Prints Markdown
tables:

1. Elastic Hertz, one sphere, square region of side 6a with N x N cells: the fast solver and the
   Polonsky-Keer CG baseline (``method="pk"``) on the same grid in the same run, pressure L2 error vs Hertz.
2. Viscoelastic (c = 5, one term, De = 1) on the same grids: cold (kernel build + solve) and warm (cached
   kernel) against the elastic fast time of the same run.
3. The paper's Fig. 2 scene (three asperities): cold and warm, memory.
4. Cost against the number of asperities n (fixed resolution, spacing 8 a: the long-range regime).
5. A bonded layer of thickness a (the half-space Hertz radius) against the half-space on the same N x N
   lattice (the layer's ``cells`` scaled so that ``h`` is the half-space's), elastic and viscoelastic
   (c = 5, De = 1): cold (every table cache cleared) and warm, process CPU time, the minimum of the
   repeats, and the operator products (target: layer / half-space at most 1.2).

Timings are wall-clock medians of repeated runs on this (shared, noisy) machine; compare ratios.
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
import tracemalloc
from dataclasses import replace

import numpy as np
from report import emit

from bem.material.viscoelastic import Material
from bem.operator import influence
from bem.plan.regions import plan_regions
from bem.reference.hertz import Hertz
from bem.solver.contact import solve_contact

NU = 0.47
LOAD = 0.04
ONE = np.array([[0.0, 0.0]])


def _time(fn, repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times)), out


def _l2(sol, hz: Hertz) -> float:
    p = sol.patches[0]
    X, Y = np.meshgrid(p.x, p.y, indexing="ij")
    exact = hz.pressure(np.hypot(X - sol.asperities[0].x, Y))
    return float(np.sqrt(((p.p - exact) ** 2).sum() / (exact**2).sum()))


def hertz_table(grids: list[int], repeat: int) -> list[str]:
    mat = Material(E=2.0 * (1.0 + NU), nu=NU)
    hz = Hertz(LOAD, 1.0, mat.E_star)
    rows = [
        "| N | cells | solver | time (s) | iterations | pressure L2 error | time / fast |",
        "|---|---|---|---|---|---|---|",
    ]
    for n in grids:
        kw = dict(cells=n / 3.0, half_width=3.0 * hz.a * (1 + 1e-9))
        solve_contact(mat, 1.0, ONE, LOAD, 0.0, **kw)  # kernel build + JIT outside the timing
        t_fast, s_fast = _time(lambda kw=kw: solve_contact(mat, 1.0, ONE, LOAD, 0.0, **kw), repeat)
        t_pk, s_pk = _time(lambda kw=kw: solve_contact(mat, 1.0, ONE, LOAD, 0.0, method="pk", **kw), repeat)
        nx = s_fast.plan.regions[0].nx
        for name, t, s in (("fast", t_fast, s_fast), ("pk (Polonsky-Keer)", t_pk, s_pk)):
            rows.append(
                f"| {n} | {nx}x{nx} | {name} | {t:.3f} | {s.iterations} ({s.linear_iterations}) | "
                f"{_l2(s, hz):.3e} | {t / t_fast:.2f} |"
            )
    return rows


def viscoelastic_table(grids: list[int], repeat: int) -> list[str]:
    el = Material(E=2.0 * (1.0 + NU), nu=NU)
    ve = Material.from_c(E=5.0 * 2.0 * (1.0 + NU), nu=NU, c=5.0, lambdas=[1.0])
    hz = Hertz(LOAD, 1.0, ve.E_star_long)
    velocity = 1.0 * hz.a / ve.lam[0]  # De = 1
    rows = [
        "| N | elastic fast (s) | visco cold (s) | visco warm (s) | cold / elastic | warm / elastic | mu |",
        "|---|---|---|---|---|---|---|",
    ]
    # h is set from the contact radius the plan expects at the engaged modulus (a_ref): rescale cells so
    # that the viscoelastic grid is the same N x N grid over 6 a_long as the elastic one
    a_ref = plan_regions(ve, 1.0, ONE, LOAD, cells=48, velocity=velocity).a_ref
    for n in grids:
        kw = dict(cells=n / 3.0, half_width=3.0 * hz.a * (1 + 1e-9))
        kv = dict(cells=n / 3.0 * a_ref / hz.a, half_width=3.0 * hz.a * (1 + 1e-9))
        solve_contact(el, 1.0, ONE, LOAD, 0.0, **kw)
        t_el, _ = _time(lambda kw=kw: solve_contact(el, 1.0, ONE, LOAD, 0.0, **kw), repeat)
        influence.clear_cache()
        t = time.perf_counter()
        solve_contact(ve, 1.0, ONE, LOAD, velocity, **kv)
        t_cold = time.perf_counter() - t
        t_warm, s = _time(lambda kv=kv: solve_contact(ve, 1.0, ONE, LOAD, velocity, **kv), repeat)
        rows.append(
            f"| {n} | {t_el:.3f} | {t_cold:.3f} | {t_warm:.3f} | {t_cold / t_el:.2f} | {t_warm / t_el:.2f} | "
            f"{s.friction_coefficient:.4f} |"
        )
    return rows


def fig2_table(repeat: int) -> list[str]:
    nu = 0.47
    terms = Material.from_c(1.0, nu, 5.0, [0.001, 0.005, 0.0002]).terms
    mat = Material.from_long_term(2.0 * (1.0 + nu), nu, terms)
    centres = np.array([[-1.0, 0.0], [0.0, 0.0], [1.0, 0.0]])
    influence.clear_cache()
    tracemalloc.start()
    t = time.perf_counter()
    sol = solve_contact(mat, 1.0, centres, 0.12, 1.25, cells=48)
    t_cold = time.perf_counter() - t
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    t_warm, sol = _time(lambda: solve_contact(mat, 1.0, centres, 0.12, 1.25, cells=48), repeat)
    loads = ", ".join(f"{a.load:.5f}" for a in sol.asperities)
    return [
        "| scene | cells | cold (s) | warm (s) | peak traced memory (MB) | loads | mu |",
        "|---|---|---|---|---|---|---|",
        f"| fig2 (3 asperities, c = 5, V' = 1.25) | {sol.plan.cells} | {t_cold:.3f} | {t_warm:.3f} | "
        f"{peak / 2**20:.1f} | {loads} | {sol.friction_coefficient:.5f} |",
    ]


def asperity_table(counts: list[int], repeat: int) -> list[str]:
    mat = Material.from_c(E=5.0 * 2.0 * (1.0 + NU), nu=NU, c=5.0, lambdas=[1e-3])
    a = Hertz(LOAD, 1.0, mat.E_star_long).a
    rows = ["| n | cells | far pairs | time (s) | time / n (s) |", "|---|---|---|---|---|"]
    for n in counts:
        centres = np.column_stack([8.0 * a * (np.arange(n) - (n - 1) / 2), np.zeros(n)])
        solve_contact(mat, 1.0, centres, n * LOAD, 1.0, cells=24)
        t, s = _time(lambda c=centres, n=n: solve_contact(mat, 1.0, c, n * LOAD, 1.0, cells=24), repeat)
        rows.append(f"| {n} | {s.plan.cells} | {s.far_pairs} | {t:.3f} | {t / n:.4f} |")
    return rows


def _cpu(fn, repeat: int, cold: bool) -> tuple[float, object]:
    """Minimum process CPU time (s) of ``fn`` over ``repeat`` runs (cold: every table cache cleared first)."""
    from bem.layer import kernel as layer_kernel

    best, out = np.inf, None
    for _ in range(repeat):
        if cold:
            influence.clear_cache()
            layer_kernel.clear_cache()
        t = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t)
    return best, out


def layer_table(grids: list[int], repeat: int) -> list[str]:
    rows = ["| N | material | half-space cold / warm (s) | layer cold / warm (s) | ratio cold / warm | "
            "products half-space / layer |", "|---|---|---|---|---|---|"]
    for visco in (False, True):
        half = Material.from_c(E=5.0 * 2.0 * (1.0 + NU), nu=NU, c=5.0, lambdas=[1.0]) if visco \
            else Material(E=2.0 * (1.0 + NU), nu=NU)
        hz = Hertz(LOAD, 1.0, half.E_star_long)
        layer = replace(half, thickness=hz.a)
        velocity = hz.a / half.lam[0] if visco else 0.0  # De = 1
        ratio = (plan_regions(layer, 1.0, ONE, LOAD, cells=48, velocity=velocity).a_ref
                 / plan_regions(half, 1.0, ONE, LOAD, cells=48, velocity=velocity).a_ref)
        for n in grids:
            res = {}
            for name, mat, r in (("half", half, 1.0), ("layer", layer, ratio)):
                kw = dict(cells=n / 3.0 * r, half_width=3.0 * hz.a * (1 + 1e-9))

                def run(mat=mat, kw=kw, velocity=velocity):
                    return solve_contact(mat, 1.0, ONE, LOAD, velocity, **kw)

                run()  # JIT outside the timing
                cold, _ = _cpu(run, repeat, True)
                warm, sol = _cpu(run, repeat, False)
                res[name] = (cold, warm, sol)
            (hc, hw, hs), (lc, lw, ls) = res["half"], res["layer"]
            assert abs(ls.h / hs.h - 1.0) < 1e-9 and ls.patches[0].p.shape == hs.patches[0].p.shape
            rows.append(f"| {n} | {'viscoelastic' if visco else 'elastic'} | {hc:.3f} / {hw:.3f} | "
                        f"{lc:.3f} / {lw:.3f} | {lc / hc:.2f}× / {lw / hw:.2f}× | "
                        f"{hs.products} / {ls.products} |")
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small grids only")
    ap.add_argument("--out", help="also write the tables to this Markdown file")
    ap.add_argument("--only", nargs="+", choices=["hertz", "viscoelastic", "fig2", "asperities", "layer"],
                    help="only these tables")
    args = ap.parse_args(argv)
    grids = [64, 128] if args.quick else [128, 256, 512]
    repeat = 1 if args.quick else 3
    sections = [
        ("hertz", "Elastic Hertz, side 6a, N x N cells", hertz_table),
        ("viscoelastic", "Viscoelastic c = 5, De = 1, same grids", viscoelastic_table),
        ("fig2", "Paper's Fig. 2 scene, contact stage", lambda g, r: fig2_table(r)),
        ("asperities", "Cost against n asperities (spacing 8a, 24 cells)",
         lambda g, r: asperity_table([1, 3, 10, 30], r)),
        ("layer", "Layer t = a (bonded) against the half-space, same N x N grid, CPU time", layer_table),
    ]
    sections = [(title, fn(grids, repeat)) for key, title, fn in sections
                if not args.only or key in args.only]
    text = []
    for title, rows in sections:
        text += [f"### {title}", "", *rows, ""]
    usage = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    text.append(f"Peak resident memory of the benchmark process: {usage:.0f} MB")
    emit("\n".join(text), args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
