"""Benchmark of the wear kinetics (issue 5): a 500-depth profile run to S' = 100 must take <= 0.5 s.

Run: ``python benchmarks/bench_wear.py`` from the repository root. Prints one row per case: window W,
resolution, grid spacing dz, material cells crossed, grouped events, first call and best-of-5 times, and
the relative difference between the late-time rate and the window integral. Exit status 1 if the
default case (W = 2, resolution = the default) exceeds the limit.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from wear.kinetics import WearParameters, run_kinetics

LIMIT_S = 0.5
A = 0.2878  # Hertz radius of the paper's single-asperity case (physics.md §4), in r
PEAK = 0.128  # max sigma_p / E_long of that case (0.5452 p0 with p0/E_long = 0.6915 / (2 (1 + 0.47)))


def profile(points: int = 500) -> tuple[np.ndarray, np.ndarray]:
    """Hertz-axis von Mises stress (nu = 0.47) scaled to ``PEAK``, sampled at ``points`` depths to 10 a."""
    z = np.linspace(0.0, 10.0 * A, points)
    s = z / A
    sr = -((1.47) * (1.0 - s * np.arctan2(1.0, s)) - 0.5 / (1.0 + s**2))
    sz = -1.0 / (1.0 + s**2)
    vm = np.abs(sr - sz)
    return z, PEAK * vm / vm.max()


def main() -> int:
    depth, sigma = profile()
    default_resolution = WearParameters().resolution
    print(f"wear kinetics, {depth.size} depths, m = 0.3, S' = 100 (limit {LIMIT_S} s for W = 2 at the default"
          f" resolution {default_resolution})")
    print(f"{'W':>5} {'res':>4} {'dz':>9} {'cells':>7} {'events':>6} {'first s':>8} {'best s':>8} "
          f"{'rate/est-1':>11}")
    ok = True
    for window in (2.0, 5.0):
        for resolution in (20, default_resolution, 80):
            params = WearParameters(m=0.3, window=window, path=100.0, resolution=resolution)
            times = []
            for _ in range(5):
                t0 = time.perf_counter()
                r = run_kinetics(depth, sigma, params)
                times.append(time.perf_counter() - t0)
            cells = int(round(r.wear[-1] / r.grid_spacing))
            dev = r.steady_rate / r.steady_rate_estimate - 1.0
            print(f"{window:5.1f} {resolution:4d} {r.grid_spacing:9.3g} {cells:7d} {len(r.events):6d} "
                  f"{times[0]:8.3f} {min(times):8.3f} {dev:11.2e}")
            if window == 2.0 and resolution == default_resolution:
                ok = max(times) <= LIMIT_S
    print("PASS" if ok else f"FAIL: default case slower than {LIMIT_S} s")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
