"""Where the time of a 1024² height-map solve goes: the measurements behind the design of the solvers in
:mod:`bem.surface` (docs/performance.md, "Height maps").

    python benchmarks/bench_surface_parts.py [--n 1024] [--repeat 20] [--only TABLE ...] [--out FILE.json]

On benchmarks/bench_surface.py's map and materials (c = 5, De = 1 for the viscoelastic one), from the
repository root:

* ``transforms``: one product with a multiplier, ``irfft2(mult * rfft2(x))`` at n², by
  :func:`bem._runtime.fft.spectral_multiply` (pocketfft into kept buffers), scipy.fft's public functions and
  numpy.fft with ``out=``, float32 and float64, on one and on all threads (milliseconds, best of
  ``--repeat``);
* ``iteration parts``: the pieces of one GMRES iteration of the viscoelastic active set on a set of 45.6 % of
  the pixels (the benchmark contact's fraction): the restricted product, the preconditioner, the
  Gram-Schmidt of a new vector against 7 others with a float64 and a float32 basis;
* ``page faults``: the viscoelastic solve's minor page faults (``getrusage``) and wall time with the
  buffered transforms and with scipy.fft's public ones (:data:`bem._runtime.fft.BUFFERED` forced off);
* ``gmres on a fixed set``: GMRES iterations of one bordered solve on the viscoelastic contact set for
  reductions 1e-1, 1e-2, 1e-4, with the viscoelastic operator and with the elastic one;
* ``elastic through the active set``: the elastic map's contact solved by the viscoelastic solver's
  method (active set + GMRES, nested the same way) against the Polonsky-Keer iteration it uses;
* ``stress``: the aliases' sum of one depth (:mod:`bem.surface.alias`) at every mode and interpolated from
  its Chebyshev grid, at depths 0 to 2.5 pixels, and their largest difference (unit pressure mode); the
  five-field inverse transform of one plane in double and single precision;
  :func:`bem.surface.stress.reduced_stress_lines` at bench_surface.py's 64 depths with double- and
  single-precision planes, their difference and that between the stresses of the elastic pressures at
  tolerances 1e-6 and 1e-9 (both relative to the peak).

Prints markdown tables (``--only``: those named, e.g. ``--only stress``); ``--out`` also writes the rows as
JSON.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as bench_surface.py: GMRES's vectors on one thread

import argparse  # noqa: E402
import json  # noqa: E402
import resource  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import scipy.fft as sfft  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_surface import HURST, NU, self_affine  # noqa: E402

from bem._runtime import fft, parallel  # noqa: E402
from bem.material.viscoelastic import Material  # noqa: E402
from bem.solver.gmres import _orthogonalise  # noqa: E402
from bem.surface import alias, solve_map_contact, surface_operator  # noqa: E402
from bem.surface import solver as surface_solver  # noqa: E402
from bem.surface import stress as surface_stress  # noqa: E402
from bem.surface.restricted import RestrictedOperator  # noqa: E402


def best_ms(fn: Callable[[], object], repeat: int) -> float:
    """Shortest wall time of ``repeat`` calls, milliseconds (one call first, not timed)."""
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * min(times)


def _products(x: np.ndarray, mult: np.ndarray, spec: np.ndarray, out: np.ndarray,
              workers: int) -> dict[str, Callable[[], object]]:
    """The three ways to one product with ``mult`` (numpy.fft on one thread only: it has no threads)."""

    def numpy_out() -> None:
        np.fft.rfftn(x, axes=(0, 1), out=spec)
        np.multiply(spec, mult, out=spec)
        np.fft.irfftn(spec, s=x.shape, axes=(0, 1), out=out)

    def public() -> object:
        spectrum = sfft.rfft2(x, workers=workers) * mult
        return sfft.irfft2(spectrum, s=x.shape, workers=workers, overwrite_x=True)

    cases: dict[str, Callable[[], object]] = {
        "buffered (bem._runtime.fft)": lambda: fft.spectral_multiply(x, mult, spec, out, workers),
        "scipy.fft, new arrays": public,
    }
    if workers == 1:
        cases["numpy.fft, out="] = numpy_out
    return cases


def transforms(n: int, repeat: int) -> list[dict]:
    rows = []
    rng = np.random.default_rng(0)
    for dtype, ctype in ((np.float32, np.complex64), (np.float64, np.complex128)):
        x = rng.standard_normal((n, n)).astype(dtype)
        mult = rng.standard_normal((n, n // 2 + 1)).astype(ctype)
        spec, out = np.empty((n, n // 2 + 1), dtype=ctype), np.empty((n, n), dtype=dtype)
        for workers in sorted({1, parallel.THREADS}):
            for name, fn in _products(x, mult, spec, out, workers).items():
                rows.append({"table": "transforms", "ms": best_ms(fn, repeat),
                             "case": f"{name}, {np.dtype(dtype).name}, {workers} thread(s)"})
    return rows


def iteration_parts(n: int, repeat: int) -> list[dict]:
    d = 1.0 / n
    vmat = Material.from_c(1.0, NU, 5.0, [4 * d])
    op = surface_operator(vmat, 1.0, d, (n, n), True)
    rng = np.random.default_rng(1)
    mask = rng.random((n, n)) < 0.456
    rs = RestrictedOperator(op, mask)
    z = rng.standard_normal(rs.size)
    out = np.empty(rs.size)
    rows = [
        {"table": "iteration parts", "case": "restricted product (single precision)",
         "ms": best_ms(lambda: rs.apply(z, 0.0, out), repeat)},
        {"table": "iteration parts", "case": "preconditioner (wake + circulant inverse, single precision)",
         "ms": best_ms(lambda: rs.inverse(z, out), repeat)},
    ]
    for dtype in (np.float64, np.float32):
        basis = rng.standard_normal((9, rs.size + 1)).astype(dtype)
        h = np.zeros(10)
        rows.append({"table": "iteration parts",
                     "case": f"Gram-Schmidt against 7 vectors, {np.dtype(dtype).name} basis",
                     "ms": best_ms(lambda b=basis, hh=h: _orthogonalise(b, 6, hh), repeat)})
    return rows


def _faults_and_time(fn: Callable[[], object]) -> tuple[int, float]:
    f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    t0 = time.perf_counter()
    fn()
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0, time.perf_counter() - t0


def page_faults(h: np.ndarray, d: float, vmat: Material, pressure: float) -> list[dict]:
    op = surface_operator(vmat, 1.0, d, h.shape, True)

    def solve() -> object:
        return solve_map_contact(vmat, h, d, pressure=pressure, velocity=1.0, tol=1e-6, operator=op)

    rows = []
    solve()  # compiled, symbol built
    before = fft.BUFFERED
    for name, buffered in (("buffered transforms", True), ("scipy.fft's public functions", False)):
        fft.BUFFERED = buffered
        try:
            faults, seconds = _faults_and_time(solve)
        finally:
            fft.BUFFERED = before
        rows.append({"table": "page faults", "case": f"viscoelastic solve, {name}", "faults": faults,
                     "seconds": seconds})
    return rows


def gmres_on_a_fixed_set(
    h: np.ndarray, d: float, mat: Material, vmat: Material, pressure: float
) -> list[dict]:
    f = float(h.max()) - h
    sol = solve_map_contact(vmat, h, d, pressure=pressure, velocity=1.0, tol=1e-6)
    mask = sol.pressure > 0
    p0 = np.where(mask, sol.load / (d * d * mask.sum()), 0.0)
    rows = []
    for name, m, v in (("viscoelastic", vmat, 1.0), ("elastic", mat, 0.0)):
        op = surface_operator(m, v, d, h.shape, True)
        for rtol in (1e-1, 1e-2, 1e-4):
            its = surface_solver._solve_set(op, f, mask, p0, float(f.mean()), sol.load, rtol, 0.0)[3]
            case = f"{name} operator on the viscoelastic set ({mask.mean():.3f}), reduction {rtol:g}"
            rows.append({"table": "gmres on a fixed set", "case": case, "iterations": its})
    return rows


def elastic_through_the_active_set(h: np.ndarray, d: float, mat: Material, pressure: float) -> list[dict]:
    f = float(h.max()) - h
    load = pressure * h.size * d * d
    op = surface_operator(mat, 0.0, d, h.shape, True)
    pk = solve_map_contact(mat, h, d, pressure=pressure, tol=1e-6, operator=op)
    p0, d0, _its, _products = surface_solver._coarse_start(mat, 0.0, h, d, True, load, 1e-6, 5000)
    if p0 is None:  # a map too small to nest: full contact, as the periodic active set starts
        p0, d0 = np.full(h.shape, load / (d * d * h.size)), float(f.mean())
    t0 = time.perf_counter()
    _p, _D, _w, steps, lin, resid = surface_solver._active_set(op, f, load, 1e-6, 200, p0, d0)
    return [
        {"table": "elastic through the active set", "case": "Polonsky-Keer (the elastic solver)",
         "iterations": pk.iterations, "residual": pk.residual},
        {"table": "elastic through the active set", "case": "active set + GMRES from the same nested start",
         "iterations": lin, "steps": steps, "residual": resid, "seconds": time.perf_counter() - t0},
    ]


def stress_parts(h: np.ndarray, d: float, mat: Material, pressure: float, repeat: int) -> list[dict]:
    n = h.shape[0]
    rows = []
    for zd in (0.0, 0.3, 1.0, 2.5):
        rings = alias.alias_rings(zd * d, d)
        sums = []
        for name, modes in (("at every mode", 10**12), ("interpolated", 0)):
            def coefficients(m: int = modes, z: float = zd * d, r: int = rings) -> np.ndarray:
                saved, alias.DIRECT_MODES = alias.DIRECT_MODES, m
                try:
                    return alias.alias_coefficients((n, n), d, NU, z, r)
                finally:
                    alias.DIRECT_MODES = saved
            sums.append(coefficients())
            rows.append({"table": "stress", "case": f"aliases' sum at z = {zd} d ({rings} rings), {name}",
                         "ms": best_ms(coefficients, min(repeat, 3) if modes else repeat)})
        rows[-1]["max_difference"] = float(np.abs(sums[1] - sums[0]).max())  # in units of the unit mode
    rng = np.random.default_rng(2)
    workers = parallel.map_fft_workers(n * n)
    for ctype, rtype in ((np.complex128, np.float64), (np.complex64, np.float32)):
        spectra = (rng.standard_normal((5, n, n // 2 + 1)) + 0j).astype(ctype)
        fields = np.empty((5, n, n), dtype=rtype)
        rows.append({"table": "stress", "case": f"five fields' inverse transform, {np.dtype(rtype).name}",
                     "ms": best_ms(lambda s=spectra, f=fields: fft.inverse_into(s.copy(), f, s.shape[2],
                                                                                 workers), repeat)})
    depths = np.geomspace(d, 1.0 / 8, 64)
    coarse = solve_map_contact(mat, h, d, pressure=pressure, tol=1e-6)
    fine = solve_map_contact(mat, h, d, pressure=pressure, tol=1e-9)
    profiles = {}
    for single in (False, True):
        surface_stress.PLANES_SINGLE = single
        profiles[single] = surface_stress.reduced_stress_lines(coarse.pressure, d, NU, depths, True)
        ms = best_ms(lambda: surface_stress.reduced_stress_lines(coarse.pressure, d, NU, depths, True),
                     min(repeat, 3))
        precision = "single" if single else "double"
        rows.append({"table": "stress", "case": f"64 depths, {precision}-precision planes", "ms": ms})
    surface_stress.PLANES_SINGLE = False
    reference = surface_stress.reduced_stress_lines(fine.pressure, d, NU, depths, True)
    surface_stress.PLANES_SINGLE = True
    peak = profiles[False].line_max.max()
    rows.append({"table": "stress", "case": "single against double planes, max difference / peak",
                 "line_max": float(np.abs(profiles[True].line_max - profiles[False].line_max).max() / peak),
                 "line": float(np.abs(profiles[True].line - profiles[False].line).max() / peak)})
    rows.append({"table": "stress", "case": "pressures at tol 1e-6 and 1e-9 (double), max difference / peak",
                 "line_max": float(np.abs(reference.line_max - profiles[False].line_max).max() / peak),
                 "line": float(np.abs(reference.line - profiles[False].line).max() / peak)})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1024)
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--only", action="append", metavar="TABLE", help="this table only (repeatable)")
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    n = args.n
    d = 1.0 / n
    h = self_affine(n, HURST, 0.1, 1)
    mat = Material(E=1.0, nu=NU)
    vmat = Material.from_c(1.0, NU, 5.0, [4 * d])
    pressure = 0.01 * mat.E_star
    tables: dict[str, Callable[[], list[dict]]] = {
        "transforms": lambda: transforms(n, args.repeat),
        "iteration parts": lambda: iteration_parts(n, args.repeat),
        "page faults": lambda: page_faults(h, d, vmat, pressure),
        "gmres on a fixed set": lambda: gmres_on_a_fixed_set(h, d, mat, vmat, pressure),
        "elastic through the active set": lambda: elastic_through_the_active_set(h, d, mat, pressure),
        "stress": lambda: stress_parts(h, d, mat, pressure, args.repeat),
    }
    unknown = sorted(set(args.only or ()) - set(tables))
    if unknown:
        ap.error(f"--only {unknown[0]!r}: allowed: {', '.join(map(repr, tables))}")
    rows = [r for name, make in tables.items() if not args.only or name in args.only for r in make()]
    print(f"map {n} x {n}, {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}, "
          f"buffered transforms: {fft.BUFFERED}")
    table = None
    for r in rows:
        if r["table"] != table:
            table = r["table"]
            print(f"\n### {table}\n\n| case | value |\n|---|---|")
        value = ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                          for k, v in r.items() if k not in ("table", "case"))
        print(f"| {r['case']} | {value} |")
    if args.out:
        Path(args.out).write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
