"""Run time against error for the FE Hertz reference (nu = 0.47 and 0.3 by default).

Usage: ``python benchmarks/bench_fem.py [--nu 0.47] [--cells 8 16 24 32 48 64]``. Errors are relative to the
closed-form Hertz solution: max pressure and approach relative, contact radius in cells (h0), max von Mises
in p0, its depth in a. Times are wall-clock seconds of ``solve_indentation`` (the best of ``--repeat``).
"""

from __future__ import annotations

import argparse
import time

from fem_check import HertzReference, solve_indentation


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--nu", type=float, nargs="+", default=[0.47, 0.3])
    ap.add_argument("--cells", type=int, nargs="+", default=[8, 16, 24, 32, 48, 64])
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    E, R, P = 1.0, 1.0, 0.05
    for nu in args.nu:
        hz = HertzReference(E, nu, R, P)
        vm_ref, z_ref = hz.max_von_mises()
        print(
            f"\nnu = {nu}: Hertz p0 = {hz.p0:.6g}, a = {hz.a:.6g}, max von Mises {vm_ref / hz.p0:.4f} p0 at "
            f"{z_ref / hz.a:.4f} a; mesh sized for 0.93 a (edge between vertices)"
        )
        print(
            f"{'cells/a':>7} {'dofs':>7} {'time s':>7} {'factor s':>8} {'err p0':>9} {'err D':>9} "
            f"{'err a/h0':>8} {'err vm/p0':>9} {'err z/a':>9} {'iters':>5}"
        )
        for n in args.cells:
            best, res = float("inf"), None
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                res = solve_indentation(E, nu, R, P, cells_per_radius=n, mesh_radius=0.93 * hz.a)
                best = min(best, time.perf_counter() - t0)
            print(
                f"{n:7d} {res.dofs:7d} {best:7.2f} {res.timing['factorise']:8.2f} "
                f"{res.max_pressure / hz.p0 - 1:+9.1e} {res.approach / hz.approach - 1:+9.1e} "
                f"{(res.contact_radius - hz.a) / res.params['h0']:+8.3f} "
                f"{(res.max_reduced_stress - vm_ref) / hz.p0:+9.1e} "
                f"{(res.depth_of_max - z_ref) / hz.a:+9.1e} "
                f"{res.iterations:5d}"
            )


if __name__ == "__main__":
    main()
