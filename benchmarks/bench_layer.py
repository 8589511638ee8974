"""A sphere on a layer against the same sphere on the half-space, at the same grid and in the same run.

Usage: ``python benchmarks/bench_layer.py [--cells 24 48] [--repeat 3] [--out FILE.md]``. One sphere
(R = 1, E_long = 1, nu = 0.45, the load of the half-space Hertz radius 0.1) on a bonded layer of thickness
a and on the half-space, elastic and viscoelastic (c = 3, one retardation time, De = 1): the cold solve
(influence tables built, every table cache cleared first) and the warm one (tables cached), process CPU
time, the minimum over the repeats, and the layer / half-space ratios (target: at most 1.2). The operator
products come from the solves and do not depend on the machine.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from report import emit

from bem.layer import kernel as layer_kernel
from bem.material.viscoelastic import CreepTerm, Material
from bem.operator import influence
from bem.solver.contact import solve_contact

A, NU = 0.1, 0.45
LOAD = 4.0 * (1.0 / (1.0 - NU**2)) * A**3 / 3.0


def _material(viscoelastic: bool, thickness: float | None) -> Material:
    terms = (CreepTerm(k=2.0 / 1.0, lam=1.0),) if viscoelastic else ()  # c = 3 with lambda = 1
    base = Material.from_long_term(1.0, NU, terms)
    return Material(E=base.E, nu=NU, terms=base.terms, thickness=thickness)


def _solve(mat: Material, velocity: float, cells: int, cold: bool) -> tuple[float, int]:
    if cold:
        influence.clear_cache()
        layer_kernel.clear_cache()
    t0 = time.process_time()
    sol = solve_contact(mat, 1.0, np.zeros((1, 2)), LOAD, velocity, cells=cells)
    return time.process_time() - t0, sol.products


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", type=int, nargs="+", default=[24, 48])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out")
    args = ap.parse_args(argv)
    rows = ["| cells | material | half-space cold / warm (s) | layer cold / warm (s) | ratio cold / warm | "
            "products half-space / layer |", "|---|---|---|---|---|---|"]
    _solve(_material(True, A), A / 1.0, 8, True)  # compile every kernel first
    for cells in args.cells:
        for visco in (False, True):
            v = A / 1.0 if visco else 0.0  # De = V lambda / a = 1
            res = {}
            for name, t in (("half", None), ("layer", A)):
                mat = _material(visco, t)
                cold = min(_solve(mat, v, cells, True)[0] for _ in range(args.repeat))
                warm, prods = min(_solve(mat, v, cells, False) for _ in range(args.repeat))
                res[name] = (cold, warm, prods)
            h, lay = res["half"], res["layer"]
            rows.append(f"| {cells} | {'viscoelastic' if visco else 'elastic'} | {h[0]:.3f} / {h[1]:.3f} | "
                        f"{lay[0]:.3f} / {lay[1]:.3f} | {lay[0] / h[0]:.2f}× / {lay[1] / h[1]:.2f}× | "
                        f"{h[2]} / {lay[2]} |")
    emit("\n".join(rows), args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
