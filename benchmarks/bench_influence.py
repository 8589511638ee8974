"""Build time and accuracy of the influence tables (bem.operator.influence).

Run: ``python benchmarks/bench_influence.py [--cold] [--sizes 64 256 512]``. ``--cold`` points numba's
cache at a fresh directory, so the first-call line is the full JIT compile time.

For every N (table of (2N - 1)^2 offsets, mx = my = N - 1) and wake length ell/h the table prints the
build time of one delayed table (one Prony term; best of two), its max error relative to max |D| against
a finer-parameter build (more Chebyshev nodes, larger near box, deeper grading), and against the
independent adaptive Gauss quadrature of ``influence_at`` at a sample of offsets (near box + random).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path


def main() -> None:
    """Print the benchmark table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cold", action="store_true", help="fresh numba cache: report the full JIT compile")
    ap.add_argument("--sizes", type=int, nargs="+", default=[64, 256, 512])
    ap.add_argument("--ells", type=float, nargs="+", default=[1e-8, 1e-6, 1e-2, 1.0, 1e2, 1e4, 1e6])
    args = ap.parse_args()
    if args.cold:
        os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="numba-cache-")
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

    t0 = time.perf_counter()
    import numba
    import numpy as np

    from bem.material.viscoelastic import Material
    from bem.operator import influence as inf

    t_import = time.perf_counter() - t0
    t0 = time.perf_counter()
    inf.elastic_table(1.0, 2, 2)
    inf.delayed_table(1.0, 1.0, 2, 2)
    mat = Material.from_c(1.0, 0.47, 5.0, [1.0])
    inf.influence_at(mat, 1.0, 1.0, np.array([3.0]), np.array([0.0]))
    t_first = time.perf_counter() - t0
    print(
        f"numba threads: {numba.get_num_threads()}; import {t_import:.2f} s; first calls "
        f"({'JIT compile' if args.cold else 'JIT compile or cache load'}) {t_first:.2f} s"
    )

    def best_of(f, n=2):
        times = []
        for _ in range(n):
            t = time.perf_counter()
            out = f()
            times.append(time.perf_counter() - t)
        return min(times), out

    rng = np.random.default_rng(0)
    print(f"\n{'N':>5} {'ell/h':>8} {'build [s]':>10} {'err vs finer':>13} {'err vs adaptive':>16}")
    for N in args.sizes:
        M = N - 1
        t_el, _ = best_of(lambda M=M: inf.elastic_table(1.0, M, M))
        near = [(m, n) for m in range(-8, 9) for n in range(-8, 9) if abs(m) <= M and abs(n) <= M]
        far = rng.integers(-M, M + 1, size=(400, 2))
        sample = np.array(near + [tuple(o) for o in far], dtype=int)
        for ell in args.ells:
            t_b, D = best_of(lambda ell=ell, M=M: inf.delayed_table(1.0, ell, M, M))
            fine = inf._delayed_table1(ell, M, M, p_far=12, p_near=24, R=10, levels=30)
            scale = np.abs(fine).max()
            err_fine = np.abs(D - fine).max() / scale
            ref = inf._delayed_flat(sample[:, 0] * 1.0, sample[:, 1] * 1.0, ell)
            err_ad = np.abs(D[sample[:, 0] + M, sample[:, 1] + M] - ref).max() / scale
            print(f"{N:5d} {ell:8.0e} {t_b:10.3f} {err_fine:13.1e} {err_ad:16.1e}")
        print(f"{N:5d} {'elastic':>8} {t_el:10.3f}")

    X = rng.uniform(-300.0, 300.0, 10_000)
    Y = rng.uniform(-5.0, 5.0, 10_000)
    t_at, _ = best_of(lambda: inf.influence_at(mat, 1.0, 1.0, X, Y))
    print(f"\ninfluence_at: 10000 random offsets |X| <= 300 h, |Y| <= 5 h, one term, ell = h: {t_at:.3f} s")


if __name__ == "__main__":
    main()
