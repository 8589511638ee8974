"""Height-map contact, subsurface stress and their peers on one self-affine periodic map.

    python benchmarks/bench_surface.py [--n 1024] [--tol 1e-6] [--depths 64] [--elastic-only] [--repeat K]
                                       [--per-iteration K] [--compare-unnested] [--out bench_surface.json]

The map: Fourier synthesis of a periodic self-affine surface (Hurst exponent 0.8, power spectrum
``C(q) ~ q^(-2 - 2H)`` from the longest wavelength L/4 (flat below) to the shortest 4 pixels, random phases,
seed 1), rms slope 0.1, cell side 1, nominal pressure 0.01 E*. Rows:

* the elastic solve (preconditioned, nested Polonsky-Keer, :func:`bem.surface.solve_map_contact`) to
  ``--tol``: ``iterations`` on the map itself, ``coarse_iterations`` on its coarsened maps together;
* the viscoelastic steady-sliding solve (c = 5, one retardation time, De = V lambda / (shortest wavelength)
  = 1) to ``--tol``;
* the reduced-stress lines (every line's maximum over x and the worst line) at ``--depths`` depths from
  1 pixel to L/8, :func:`bem.surface.stress.reduced_stress_lines`;
* when importable, ContactMechanics (``PeriodicFFTElasticHalfSpace`` + its constrained conjugate gradients;
  continuous multiplier, not the pixel-integrated one, so the contact differs by the discretisation),
  tamaas (``PolonskyKeerRey``) and aspher (``solve_nested(backend="periodic")``: nested, preconditioned
  CG, also the continuous multiplier), on the same map, load and tolerance (their own stopping tests); for
  each, ``our_residual`` is this solver's stopping quantity (the complementarity residual) evaluated on the
  peer's pressure and displacement under its own operator, so the tolerances can be compared.

``--elastic-only`` runs the elastic solve alone (the large-map case). ``--repeat K`` runs our rows K times
in turn (elastic, viscoelastic, stress; the peers once): each row then reports the median of its K times as
``seconds``, all of them (``seconds_all``) and, for the viscoelastic and stress rows, the ratio to the
elastic time of the same round (``ratio_to_elastic``, and its median ``median_ratio``), which a noisy
machine changes less than the times themselves. ``--per-iteration K`` instead times K
iterations of the plain and the preconditioned Polonsky-Keer loop (:func:`bem.surface.cg.polonsky_keer`
from the uniform pressure, unconverged) on one thread and on all (:mod:`bem._runtime.parallel`): seconds
per iteration, wall and process CPU. ``--compare-plain`` adds the plain Polonsky-Keer iteration on the same
operator and tolerance and the difference of the two contacts (largest pressure difference over the largest
pressure, contact pixels that differ); ``--compare-unnested`` the viscoelastic solve with and without its
nested start, their difference the same way (alone, no peers). Times are wall-clock seconds of one
call (numba compiled before); ours is compared to the fastest peer as set-up (the operator) plus solve.
``peak_rss_mb`` is the process's peak resident memory after our rows (``resource.getrusage``). The load
average is printed before and after. The table goes to stdout (markdown) and, with ``--out``, to a JSON
file.
"""

from __future__ import annotations

import os

# One BLAS thread: GMRES's vector operations are short, and a multi-threaded OpenBLAS on a shared machine
# spends its time waiting (measured on the viscoelastic 256^2 solve, load 11 on 2 cores: 28.5 s against 1.5 s
# with one thread). Set before numpy loads its BLAS.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import resource  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from bem._runtime import parallel  # noqa: E402
from bem.material.viscoelastic import Material  # noqa: E402
from bem.surface import MapContactError, solve_map_contact, surface_operator  # noqa: E402
from bem.surface import solver as surface_solver  # noqa: E402
from bem.surface.cg import polonsky_keer  # noqa: E402
from bem.surface.stress import reduced_stress_lines  # noqa: E402

NU = 0.47
HURST = 0.8


def self_affine(n: int, hurst: float, rms_slope: float, seed: int) -> np.ndarray:
    """Periodic self-affine map on an n x n unit cell (pixel 1/n): amplitude ``q^(-1 - H)`` for
    ``q_r <= q <= q_s`` (``q_r`` = 4 per cell, ``q_s`` = n/4 per cell), flat below ``q_r``, random phases,
    scaled to the rms slope (central differences)."""
    rng = np.random.default_rng(seed)
    q = np.fft.fftfreq(n) * n
    Q = np.hypot(q[:, None], q[None, :])
    qr, qs = 4.0, n / 4.0
    amp = np.where(Q <= qs, np.maximum(Q, qr) ** (-1.0 - hurst), 0.0)
    amp[0, 0] = 0.0
    h = np.fft.ifft2(amp * np.exp(2j * np.pi * rng.random((n, n)))).real
    d = 1.0 / n
    sx = (np.roll(h, -1, 0) - np.roll(h, 1, 0)) / (2 * d)
    sy = (np.roll(h, -1, 1) - np.roll(h, 1, 1)) / (2 * d)
    return h * rms_slope / np.sqrt(np.mean(sx**2 + sy**2))


CPU: dict[str, float] = {}


def _timed(fn, *args, **kw):
    """``(fn(...), wall seconds)``; the process CPU seconds of the call (all threads) go to ``CPU[name]``."""
    t, c = time.perf_counter(), time.process_time()
    out = fn(*args, **kw)
    dt = time.perf_counter() - t
    name = getattr(fn, "__name__", str(fn))
    CPU[name] = time.process_time() - c
    print(f"  {name}: {dt:.2f} s wall, {CPU[name]:.2f} s CPU", file=sys.stderr, flush=True)
    return out, dt


def peak_rss_mb() -> float:
    """Peak resident memory of this process so far (MB; Linux reports kB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def our_residual(p, u, h):
    """The complementarity residual (bem.surface.complementarity_residual's gap and penetration terms) of a
    peer's pressure ``p`` and displacement ``u`` on the heights ``h``: gap ``u - h`` less its mean on the
    contact set, over the displacement range."""
    p, u = np.asarray(p, float), np.asarray(u, float)
    g = u - h
    act = p > 0
    g = g - g[act].mean()
    span = float(np.ptp(u))
    return max(float(np.abs(g[act]).max()), float(np.clip(-g[~act], 0, None).max(initial=0.0))) / span


def run_ours(h, d, mat, vmat, velocity, tol, depths, elastic_only=False):
    rows = []
    op, t_op = _timed(surface_operator, mat, 0.0, d, h.shape, True)
    cpu_op = CPU["surface_operator"]
    sol, t = _timed(solve_map_contact, mat, h, d, pressure=0.01 * mat.E_star, tol=tol, operator=op)
    rows.append({"case": "elastic (pk)", "seconds": t, "setup_s": t_op, "cpu_s": CPU["solve_map_contact"],
                 "setup_cpu_s": cpu_op, "iterations": sol.iterations,
                 "coarse_iterations": sol.start_iterations, "products": sol.products,
                 "area_fraction": sol.area_fraction, "patches": sol.patches,
                 "mu": sol.friction_coefficient, "residual": sol.residual, "peak_rss_mb": peak_rss_mb()})
    if elastic_only:
        return rows, sol
    vop, t_vop = _timed(surface_operator, vmat, velocity, d, h.shape, True)
    try:
        vs, t = _timed(solve_map_contact, vmat, h, d, pressure=0.01 * mat.E_star, velocity=velocity,
                       tol=tol, operator=vop)
    except MapContactError as exc:
        rows.append({"case": "viscoelastic (active set + GMRES)", "status": f"failed: {exc}"})
        vs = None
    if vs is not None:
        rows.append({"case": "viscoelastic (active set + GMRES)", "seconds": t, "setup_s": t_vop,
                     "cpu_s": CPU["solve_map_contact"], "iterations": vs.iterations,
                     "products": vs.products, "gmres": vs.linear_iterations,
                     "coarse_iterations": vs.start_iterations,
                     "area_fraction": vs.area_fraction, "patches": vs.patches,
                     "mu": vs.friction_coefficient, "residual": vs.residual})
    prof, t = _timed(reduced_stress_lines, sol.pressure, d, NU, depths, True)
    rows.append({"case": f"stress lines, {depths.size} depths", "seconds": t,
                 "cpu_s": CPU["reduced_stress_lines"], "worst_line": prof.worst_line,
                 "peak_stress": prof.peak_stress, "peak_depth": prof.peak_depth})
    return rows, sol


def run_contactmechanics(h, d, mat, tol, load):
    try:
        from ContactMechanics import PeriodicFFTElasticHalfSpace
        from ContactMechanics.Factory import make_system
        from SurfaceTopography import Topography
    except ImportError as exc:
        return {"case": "ContactMechanics", "status": f"not importable ({exc})"}
    n = h.shape
    L = (n[0] * d, n[1] * d)
    sub = PeriodicFFTElasticHalfSpace(n, young=mat.E_star, physical_sizes=L)
    topo = Topography(h, physical_sizes=L, periodic=True)
    system = make_system(substrate=sub, surface=topo)
    res, t = _timed(system.minimize_proxy, external_force=load, pentol=tol * float(np.ptp(h)), maxiter=100000)
    forces = system.force
    return {"case": "ContactMechanics (CCG, continuous multiplier)", "seconds": t,
            "cpu_s": CPU["minimize_proxy"], "iterations": int(res.nit),
            "area_fraction": float(np.mean(forces > 0)), "success": bool(res.success),
            "pentol": tol * float(np.ptp(h)), "our_residual": our_residual(forces, system.disp, h)}


def run_tamaas(h, d, mat, tol, pressure):
    try:
        import tamaas as tm
    except ImportError as exc:
        return {"case": "tamaas", "status": f"not importable ({exc})"}
    n = h.shape
    model = tm.ModelFactory.createModel(tm.model_type.basic_2d, [n[0] * d, n[1] * d], list(n))
    model.E, model.nu = mat.E, mat.nu
    solver = tm.PolonskyKeerRey(model, h, tol)
    _, t = _timed(solver.solve, pressure)
    return {"case": "tamaas (PolonskyKeerRey)", "seconds": t, "cpu_s": CPU["solve"],
            "area_fraction": float(np.mean(model.traction > 0)),
            "our_residual": our_residual(model.traction, model.displacement, h)}


def run_aspher(h, d, mat, tol, pressure, precision="double"):
    """aspher's periodic nested solve (``solve_nested(backend="periodic")``: its preconditioned CG,
    warm-started from coarser grids; the continuous multiplier ``2/(E* |q|)``) at its own stopping test to
    ``tol``; ``precision`` its ``precision`` (``"float_then_double"``: the contact found in single
    precision, then polished in double)."""
    try:
        import aspher
    except ImportError as exc:
        return {"case": "aspher", "status": f"not importable ({exc})"}
    n = h.shape[0]
    if h.shape[1] != n or n < 64 or n & (n - 1):
        return {"case": "aspher", "status": f"needs a square map of 64 x 2^k pixels, not {h.shape}"}
    res, t = _timed(aspher.solve_nested, grid_size=n, gap=np.ascontiguousarray(-h).ravel(),
                    p_nominal=pressure, domain_size=n * d, E_star=mat.E_star, backend="periodic", tol=tol,
                    precision=precision)
    p = np.asarray(res.pressure).reshape(h.shape)
    u = np.asarray(res.displacement).reshape(h.shape)
    return {"case": f"aspher (nested PCG, periodic, {precision.replace('_', ' ')})", "seconds": t,
            "cpu_s": CPU["solve_nested"],
            "iterations": int(res.iterations), "area_fraction": float(np.mean(p > 0)),
            "success": res.status, "mean_pressure": float(res.mean_pressure),
            "our_residual": our_residual(p, u, h)}


def per_iteration(h, d, mat, k):
    """Seconds per iteration (wall, CPU) of ``k`` plain and ``k`` preconditioned iterations, on one thread
    and on :data:`bem._runtime.parallel.THREADS`."""
    op = surface_operator(mat, 0.0, d, h.shape, True)
    f = h.max() - h
    rows = []
    threads = parallel.THREADS
    for n_threads in sorted({1, threads}):
        old = parallel.set_threads(n_threads)
        try:
            for pre in (False, True):
                t, c = time.perf_counter(), time.process_time()
                polonsky_keer(op, f, 0.01 * mat.E_star, 1e-300, k, precondition=pre)
                name = f"{'preconditioned' if pre else 'plain'} iteration, {n_threads} thread(s)"
                wall, cpu = (time.perf_counter() - t) / k, (time.process_time() - c) / k
                rows.append({"case": name, "seconds": wall, "cpu_s": cpu, "iterations": k})
                print(f"  {name}: {wall:.3f} s wall, {cpu:.3f} s CPU", file=sys.stderr, flush=True)
        finally:
            parallel.set_threads(old)
    return rows


def merge_rounds(rounds):
    """Our rows of several rounds (lists of row dicts, the same cases in the same order) as one list: the
    last round's row with ``seconds`` the median over the rounds, ``seconds_all`` every round's, and for the
    rows after the elastic one ``ratio_to_elastic`` (per round) and ``median_ratio``."""
    merged = []
    elastic = [r[0]["seconds"] for r in rounds]
    for k, row in enumerate(rounds[-1]):
        if "seconds" not in row:
            merged.append(row)
            continue
        times = [r[k]["seconds"] for r in rounds]
        out = dict(row, seconds=float(np.median(times)), seconds_all=times)
        if k > 0:
            ratios = [t / e for t, e in zip(times, elastic, strict=True)]
            out.update(ratio_to_elastic=ratios, median_ratio=float(np.median(ratios)))
        merged.append(out)
    return merged


def compare_plain(h, d, mat, tol, sol):
    """The plain Polonsky-Keer iteration (:func:`bem.surface.cg.polonsky_keer`, not preconditioned, not
    nested) on the same operator and tolerance, and its difference from the solver's contact ``sol``."""
    op = surface_operator(mat, 0.0, d, h.shape, True)
    t, c = time.perf_counter(), time.process_time()
    p, D, w, its, resid = polonsky_keer(op, h.max() - h, sol.load, tol, 100000)
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    return {"case": "elastic, plain Polonsky-Keer", "seconds": wall, "cpu_s": cpu, "iterations": its,
            "area_fraction": float(np.mean(p > 0)), "residual": resid,
            "max_dp_over_max_p": float(np.abs(sol.pressure - p).max() / p.max()),
            "contact_pixels_differing": int(np.count_nonzero((sol.pressure > 0) != (p > 0))),
            "approach_difference_over_ptp_w": float((sol.approach - D) / np.ptp(w))}


def compare_unnested(h, d, vmat, velocity, tol, pressure):
    """The viscoelastic solve nested (the solver's default) and unnested (``NESTED_MIN`` above the map):
    fine active-set steps, GMRES iterations, process CPU seconds and the difference of the two contacts."""
    out = {}
    for name, nested_min in (("nested", surface_solver.NESTED_MIN), ("unnested", 2 * max(h.shape))):
        default, surface_solver.NESTED_MIN = surface_solver.NESTED_MIN, nested_min
        c = time.process_time()
        try:
            out[name] = solve_map_contact(vmat, h, d, pressure=pressure, velocity=velocity, tol=tol)
        finally:
            surface_solver.NESTED_MIN = default
        out[name + "_cpu"] = time.process_time() - c
    a, b = out["nested"], out["unnested"]
    return {"case": "viscoelastic, nested against unnested", "cpu_s": out["nested_cpu"],
            "unnested_cpu_s": out["unnested_cpu"], "iterations": a.iterations,
            "unnested_iterations": b.iterations, "gmres": a.linear_iterations,
            "unnested_gmres": b.linear_iterations, "area_fraction": a.area_fraction,
            "unnested_area_fraction": b.area_fraction,
            "max_dp_over_max_p": float(np.abs(a.pressure - b.pressure).max() / b.pressure.max()),
            "contact_pixels_differing": int(np.count_nonzero((a.pressure > 0) != (b.pressure > 0))),
            "approach_difference_over_ptp_w": float((a.approach - b.approach) / np.ptp(b.displacement))}


def _fmt(v) -> str:
    """A table cell: floats to 4 digits, lists of them joined by ' / '."""
    if isinstance(v, list):
        return " / ".join(_fmt(x) for x in v)
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1024)
    ap.add_argument("--tol", type=float, default=1e-6)
    ap.add_argument("--depths", type=int, default=64)
    ap.add_argument("--elastic-only", action="store_true", help="the elastic solve alone (no peers)")
    ap.add_argument("--repeat", type=int, default=1, metavar="K",
                    help="run our rows K times in turn: medians and per-round ratios to the elastic time")
    ap.add_argument("--per-iteration", type=int, default=0, metavar="K",
                    help="time K iterations of the plain and the preconditioned loop instead")
    ap.add_argument("--compare-plain", action="store_true", help="also the plain iteration, compared")
    ap.add_argument("--compare-unnested", action="store_true",
                    help="the viscoelastic solve with and without its nested start, compared (alone)")
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    load_before = os.getloadavg()
    n = args.n
    d = 1.0 / n
    h = self_affine(n, HURST, 0.1, 1)
    mat = Material(E=1.0, nu=NU)
    lam = 4 * d  # De = V lambda / (shortest wavelength 4 pixels) = 1 at V = 1
    vmat = Material.from_c(1.0, NU, 5.0, [lam])
    depths = np.geomspace(d, 1.0 / 8, args.depths)
    # compile the kernels (numba) on a small map first
    small = self_affine(32, HURST, 0.1, 1)
    solve_map_contact(vmat, small, 1 / 32, pressure=0.01 * mat.E_star, velocity=1.0, tol=1e-6)
    reduced_stress_lines(np.ones((8, 8)), 0.1, NU, np.array([0.1]), True)
    if args.repeat < 1:
        ap.error(f"--repeat {args.repeat}: must be >= 1")
    if args.compare_unnested:
        rows = [compare_unnested(h, d, vmat, 1.0, args.tol, 0.01 * mat.E_star)]
    elif args.per_iteration:
        rows = per_iteration(h, d, mat, args.per_iteration)
    else:
        rounds = [run_ours(h, d, mat, vmat, 1.0, args.tol, depths, args.elastic_only)
                  for _ in range(args.repeat)]
        rows, sol = rounds[-1][0], rounds[-1][1]
        if args.repeat > 1:
            rows = merge_rounds([r for r, _ in rounds])
    if args.compare_plain and not args.per_iteration and not args.compare_unnested:
        rows.append(compare_plain(h, d, mat, args.tol, sol))
    if not (args.elastic_only or args.per_iteration or args.compare_unnested):
        rows.append(run_contactmechanics(h, d, mat, args.tol, sol.load))
        rows.append(run_tamaas(h, d, mat, args.tol, 0.01 * mat.E_star))
        rows.append(run_aspher(h, d, mat, args.tol, 0.01 * mat.E_star))
        rows.append(run_aspher(h, d, mat, args.tol, 0.01 * mat.E_star, "float_then_double"))
    load_after = os.getloadavg()
    print(f"map {n} x {n}, H = {HURST}, rms slope 0.1, p_nominal = 0.01 E*, tol {args.tol:g}, "
          f"{os.cpu_count()} cores, load average before {load_before[0]:.2f}, after {load_after[0]:.2f} "
          f"(1 min), {load_after[1]:.2f} (5 min)\n")
    print("| case | seconds | iterations | area fraction | notes |")
    print("|---|---|---|---|---|")
    for r in rows:
        notes = ", ".join(f"{k} {_fmt(v)}" for k, v in r.items()
                          if k not in ("case", "seconds", "iterations", "area_fraction"))
        sec = f"{r['seconds']:.3g}" if "seconds" in r else "-"
        af = f"{r['area_fraction']:.5f}" if "area_fraction" in r else "-"
        print(f"| {r['case']} | {sec} | {r.get('iterations', '-')} | {af} | {notes} |")
    ours_only = ("viscoelastic", "stress", "elastic")
    peers = [r for r in rows[1:] if "seconds" in r and not r["case"].startswith(ours_only)]
    if peers and not args.per_iteration:
        ours = rows[0]["seconds"] + rows[0].get("setup_s", 0.0)
        fast = min(peers, key=lambda r: r["seconds"])
        print(f"\nfastest peer: {fast['case']}, {fast['seconds']:.2f} s; ours (set-up + solve) {ours:.2f} s: "
              f"{fast['seconds'] / ours:.2f}x faster")
    if args.out:
        with open(args.out, "w") as fh:
            json.dump({"n": n, "tol": args.tol, "hurst": HURST, "load_average": [load_before, load_after],
                       "rows": rows}, fh, indent=2)


if __name__ == "__main__":
    main()
