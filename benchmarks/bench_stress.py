"""Run time against error of the subsurface-stress evaluation (docs/performance.md, "Subsurface stress").

    python benchmarks/bench_stress.py [--quick]

Hertz pressure (exact cell averages, :func:`bem.reference.hertz_stress.hertz_patch`) on n x n cells over
[-1.2 a, 1.2 a]^2, a = p0 = 1, nu = 0.47; errors against the closed-form Hertz field. Times are wall-clock
seconds after JIT warm-up (numba threads and scipy.fft workers = all cores), CPU seconds in brackets;
memory is the tracemalloc peak of the call (numpy buffers included).
"""

from __future__ import annotations

import argparse
import os
import time
import tracemalloc

import numba
import numpy as np

from bem.grid import PressurePatch
from bem.reference.hertz_stress import hertz_patch, hertz_stress
from bem.stress import (
    default_depths,
    reduced_stress_profile,
    stress_at_points,
    stress_on_plane,
    stress_on_xz_plane,
    von_mises,
)

NU = 0.47
VM_MAX = 0.5452167010474265  # closed-form Hertz maximum for nu = 0.47 (on the axis)


def measure(fn, *args, **kw):
    """(result, wall s, cpu s, peak MiB) of one call."""
    tracemalloc.start()
    t, c = time.perf_counter(), time.process_time()
    out = fn(*args, **kw)
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    peak = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    return out, wall, cpu, peak


def hertz_profile(depths: np.ndarray) -> np.ndarray:
    """Exact max over x of the Hertz von Mises stress at each depth (fine x line, parabolic vertex)."""
    xs = np.linspace(0.0, 1.6, 8001)
    out = np.empty(depths.size)
    for k, z in enumerate(depths):
        v = von_mises(hertz_stress(np.column_stack([xs, 0 * xs, z + 0 * xs]), 1.0, 1.0, NU))
        i = int(np.argmax(v))
        if 0 < i < xs.size - 1:
            c = v[i - 1] - 2 * v[i] + v[i + 1]
            d = 0.5 * (v[i - 1] - v[i + 1]) / c if c < 0 else 0.0
            xv = xs[i] + d * (xs[1] - xs[0])
            v_ref = von_mises(hertz_stress(np.array([[xv, 0.0, z]]), 1.0, 1.0, NU))[0]
            out[k] = max(v[i], v_ref)
        else:
            out[k] = v[i]
    return out


def direct_profile(patch: PressurePatch, depths: np.ndarray) -> np.ndarray:
    """The same profile by direct summation on the cell-centre line y = 0 (no FFT, no refinement)."""
    X, Z = np.meshgrid(patch.x, depths, indexing="ij")
    s = stress_at_points(patch, NU, np.column_stack([X.ravel(), 0 * X.ravel(), Z.ravel()]))
    return von_mises(s).reshape(X.shape).max(axis=0)


def profile_table(grids: list[int], direct_grids: list[int]) -> None:
    depths = default_depths(1.0)
    exact = hertz_profile(depths)
    deep = depths >= 0.1  # the surface row of a piecewise-constant pressure is resolved only at O(1)
    print(f"\n### sigma_p profile, {depths.size} depths (default_depths(a): 0 .. 10 a, graded)\n")
    print("| cells | strategy | time s (cpu) | peak MiB | max-VM error / p0 | profile error / p0, z >= 0.1 a "
          "| depth of max |")
    print("|---|---|---|---|---|---|---|")
    for n in grids:
        patch = hertz_patch(1.0, 1.0, n)
        reduced_stress_profile(patch, NU, depths[:2])  # warm-up (JIT, FFT plans)
        prof, wall, cpu, peak = measure(reduced_stress_profile, patch, NU, depths)
        err = abs(prof.peak_stress - VM_MAX)
        perr = np.abs(prof.sigma_max - exact)[deep].max()
        print(f"| {n}x{n} | FFT line + refine | {wall:.2f} ({cpu:.2f}) | {peak:.0f} | {err:.1e} | {perr:.1e} "
              f"| {prof.peak_depth:.4f} |")
        if n in direct_grids:
            vm, wall, cpu, peak = measure(direct_profile, patch, depths)
            k = int(np.argmax(vm))
            print(f"| {n}x{n} | direct (cell centres) | {wall:.2f} ({cpu:.2f}) | {peak:.0f} | "
                  f"{abs(vm[k] - VM_MAX):.1e} | {np.abs(vm - exact)[deep].max():.1e} | {depths[k]:.4f} |")


def fig2_patches(a: float = 0.2, cells: int = 48, spacing: float = 1.0) -> list[PressurePatch]:
    """Three Hertz contacts of radius a at x = -L, 0, L on one lattice, `cells` across a diameter
    (the paper's Fig. 2 layout with the load per asperity P'/3 = 0.04, a' ~ 0.2)."""
    h = 2 * a / cells
    m = int(round(spacing / h))
    n = int(np.ceil(2.4 * a / h))
    base = hertz_patch(a, 1.0, n, half_width=n * h / (2 * a))
    return [PressurePatch(base.x0 + k * m * h, base.y0, h, base.p) for k in (-1, 0, 1)]


def xz_table() -> None:
    patches = fig2_patches()
    from bem.stress.evaluate import merge_patches

    lat = merge_patches(patches)
    x = lat.x
    z = default_depths(0.2, depth=2.0)
    stress_on_xz_plane(patches, NU, x, z[:2])
    s, wall, cpu, peak = measure(stress_on_xz_plane, patches, NU, x, z)
    print("\n### XZ plane, Fig. 2 layout (3 contacts, a = 0.2, L = 1, 48 cells per diameter)\n")
    print("| lattice | points (x x z) | time s (cpu) | peak MiB |")
    print("|---|---|---|---|")
    print(f"| {lat.p.shape[0]}x{lat.p.shape[1]} | {x.size}x{z.size} | {wall:.2f} ({cpu:.2f}) | {peak:.0f} |")


def volume(patch: PressurePatch, z: np.ndarray) -> np.ndarray:
    """Von Mises on the cell centres of the bounding box at every depth (FFT per depth)."""
    out = np.empty(patch.p.shape + (z.size,))
    for k, zk in enumerate(z):
        out[..., k] = von_mises(stress_on_plane(patch, NU, zk)[2])
    return out


def volume_table(cases: list[tuple[int, int]]) -> None:
    print("\n### von Mises volume on the cell centres (FFT per depth, depths 0.1 a .. 2 a)\n")
    print("| cells | depths | time s (cpu) | peak MiB | max VM error / p0 |")
    print("|---|---|---|---|---|")
    for n, nz in cases:
        patch = hertz_patch(1.0, 1.0, n)
        z = np.linspace(0.1, 2.0, nz)
        volume(patch, z[:1])
        vm, wall, cpu, peak = measure(volume, patch, z)
        X, Y = np.meshgrid(patch.x, patch.y, indexing="ij")
        err = 0.0
        for k in range(0, nz, max(1, nz // 8)):
            ex = von_mises(hertz_stress(np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, z[k])]),
                                        1.0, 1.0, NU)).reshape(X.shape)
            err = max(err, float(np.abs(vm[..., k] - ex).max()))
        print(f"| {n}x{n} | {nz} | {wall:.2f} ({cpu:.2f}) | {peak:.0f} | {err:.1e} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small grids only")
    args = ap.parse_args()
    print(f"cores: {os.cpu_count()}, numba threads: {numba.get_num_threads()}, "
          f"load average: {os.getloadavg()[0]:.1f}")
    if args.quick:
        profile_table([32, 64, 128], [32, 64])
        volume_table([(64, 32)])
        return
    profile_table([32, 64, 128, 256, 512], [32, 64, 128])
    xz_table()
    volume_table([(128, 64), (512, 21)])
    print("\nReference figure for tamaas on one core, 21-level von Mises volume at 512^2: 14.6 s, 8 GB, "
          "max error 3.6e-4 p0.")


if __name__ == "__main__":
    main()
