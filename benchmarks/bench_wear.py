"""Benchmark of the wear kinetics: a 500-depth profile run to S' = 100 must take <= 0.5 s for
every law at the default resolution.

Laws (m = 0.3): ``windowed`` (the paper's law with the default window W = 2), ``threshold`` (sigma~_th =
half the maximum, unbounded window) and ``paper`` (the paper's law with an unbounded window: the wear
accelerates, the surface crosses tens of thousands of cells and each new node sums the whole history).

Run: ``python benchmarks/bench_wear.py`` from the repository root. Prints one row per case: law, window W,
resolution, grid spacing dz, material cells crossed, grouped events, first call and best-of-5 times, the
relative difference between the late-time rate and the window integral, and the time of the
double-resolution check (:func:`wear.kinetics.resolution_check`, what the pipeline adds). Exit status 1 if a
default-resolution case exceeds the limit.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np

from wear.kinetics import WearParameters, resolution_check, run_kinetics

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
    laws = {"windowed": (2.0, 0.0), "threshold": (math.inf, 0.5 * PEAK), "paper": (math.inf, 0.0)}
    print(f"wear kinetics, {depth.size} depths, m = 0.3, S' = 100 (limit {LIMIT_S} s per law at the default"
          f" resolution {default_resolution})")
    print(f"{'law':>9} {'W':>5} {'res':>4} {'dz':>9} {'cells':>7} {'events':>6} {'first s':>8} {'best s':>8} "
          f"{'rate/est-1':>11} {'check s':>8}")
    slow = []
    for law, (window, threshold) in laws.items():
        for resolution in (20, default_resolution, 80):
            params = WearParameters(m=0.3, window=window, threshold=threshold, path=100.0,
                                    resolution=resolution)
            times = []
            for _ in range(1 if law == "paper" else 5):
                t0 = time.perf_counter()
                r = run_kinetics(depth, sigma, params)
                times.append(time.perf_counter() - t0)
            check = math.nan
            if resolution == default_resolution:
                t0 = time.perf_counter()
                resolution_check(depth, sigma, params, r)
                check = time.perf_counter() - t0
            cells = int(round(r.wear[-1] / r.grid_spacing))
            dev = r.steady_rate / r.steady_rate_estimate - 1.0
            print(f"{law:>9} {window:5.1f} {resolution:4d} {r.grid_spacing:9.3g} {cells:7d} "
                  f"{len(r.events):6d} {times[0]:8.3f} {min(times):8.3f} {dev:11.2e} {check:8.3f}")
            if resolution == default_resolution and min(times) > LIMIT_S:
                slow.append(law)
    print("PASS" if not slow else f"FAIL: slower than {LIMIT_S} s: {', '.join(slow)}")
    return 0 if not slow else 1


if __name__ == "__main__":
    sys.exit(main())
