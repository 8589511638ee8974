"""Cost of reading and preparing a height map (``[surface] file``): the 4096 x 4096 ``.npy`` case.

Run: ``python benchmarks/bench_topography.py [--out FILE.json] [--pixels 4096] [--repeat 3]`` from the
repository root. Writes a tilted random map (float64, ``pixels x pixels``) to a temporary ``.npy`` and
times, best of ``--repeat``: reading it (file checks, header, data), and
``load_surface`` with ``detrend = "plane"`` (read, units, plane fit over the valid pixels, statistics:
rms height and both rms slopes), no resampling. Also times the optional stages alone on the same map:
harmonic fill of 1 % missing pixels in 64 holes, the largest-rectangle crop, a 30-degree rotation and a
2 x 2 coarsening. Prints a markdown table; ``--out`` also writes it as JSON.
"""

from __future__ import annotations

import argparse
import json
import platform
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from elastowear.topography import (
    coarsen,
    harmonic_fill,
    largest_valid_rectangle,
    load_surface,
    read_height_map,
    rotate,
)


def best_of(fn: Callable[[], Any], repeat: int) -> float:
    """Shortest wall time of ``repeat`` calls (seconds)."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def holes(n: int, count: int, fraction: float, seed: int = 1) -> np.ndarray:
    """``count`` square holes covering about ``fraction`` of an ``n x n`` map (mask, True = missing)."""
    rng = np.random.default_rng(seed)
    side = max(1, int(np.sqrt(fraction * n * n / count)))
    mask = np.zeros((n, n), dtype=bool)
    for i, j in rng.integers(0, n - side, size=(count, 2)):
        mask[i:i + side, j:j + side] = True
    return mask


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None, help="write the table as JSON here")
    ap.add_argument("--pixels", type=int, default=4096)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    n = args.pixels
    rng = np.random.default_rng(0)
    x = np.linspace(-1.0, 1.0, n)
    heights = rng.normal(size=(n, n)) * 1e-3 + 0.05 * x[:, None] - 0.02 * x[None, :]
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "map.npy"
        np.save(path, heights)
        section = {"file": path.name, "pixel_size": 1.0 / n, "detrend": "plane"}
        load_surface(section, Path(tmp))  # warm: imports and the compiled crop kernel's cache
        rows.append({"stage": "read .npy", "seconds": best_of(lambda: read_height_map(path), args.repeat)})
        rows.append({"stage": "read + plane detrend + statistics (load_surface)",
                     "seconds": best_of(lambda: load_surface(section, Path(tmp)), args.repeat)})
    mask = holes(n, 64, 0.01)
    largest_valid_rectangle(mask[:8, :8])
    rows.append({"stage": f"harmonic fill ({int(mask.sum())} pixels, 64 holes)",
                 "seconds": best_of(lambda: harmonic_fill(heights, mask), 1)})
    rows.append({"stage": "largest valid rectangle (crop)",
                 "seconds": best_of(lambda: largest_valid_rectangle(mask), args.repeat)})
    rows.append({"stage": "rotate 30 degrees (cubic spline)",
                 "seconds": best_of(lambda: rotate(heights, (1.0, 1.0), 30.0), 1)})
    rows.append({"stage": "coarsen 2 x 2", "seconds": best_of(lambda: coarsen(heights, 2), args.repeat)})
    print(f"# Height-map reading and preparation, {n} x {n} float64 "
          f"({heights.nbytes / 2**20:.0f} MiB), best of {args.repeat}\n")
    print("| stage | seconds |")
    print("|---|---:|")
    for r in rows:
        print(f"| {r['stage']} | {r['seconds']:.3f} |")
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        table = {"pixels": [n, n], "repeat": args.repeat, "machine": platform.machine(),
                 "python": platform.python_version(), "rows": rows}
        args.out.write_text(json.dumps(table, indent=2))


if __name__ == "__main__":
    main()
