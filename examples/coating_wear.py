"""Wear of a viscoelastic coating against the half-space: the ``single_viscoelastic`` sphere and load on a
layer of thickness 2 a_long and 10 a_long bonded to a rigid base (presets ``coating_t2``, ``coating_t10``)
and on the half-space, the three wear curves and reduced-stress profiles side by side.

    python examples/coating_wear.py --out runs/coatings            # the presets' mesh (48 cells)
    python examples/coating_wear.py --out runs/coatings --quick    # 16 cells, a few seconds
    python examples/coating_wear.py --convergence [--quick]        # interpolation error vs thicknesses

Writes ``coatings.png`` and ``coatings.csv`` (one row per body: approach, max pressure, max sigma~_p and
its depth, incubation S'*, late rate, the worn-through path, and for a coating the profiles solved as it
wears thin and their measured interpolation error) into ``--out`` (all-or-nothing) and prints the table.
A coating's profile follows its remaining thickness as it wears (each run's ``wear.thinning``: the
thicknesses solved and the interpolation error at their mid-points); its curve ends with the worn-through
event (marked X) when the front reaches the base. Units: the paper's (r = 1, G_long = 1).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

import elastowear as ew
from elastowear.output.files import RunDirectory, write_csv

BODIES = {"t = 2 a_long": "coating_t2", "t = 10 a_long": "coating_t10", "half-space": "single_viscoelastic"}
QUICK = {"mesh.cells": 16, "stress.points": 100}


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="runs/coatings", help="output directory [runs/coatings]")
    ap.add_argument("--quick", action="store_true", help="coarse mesh (16 cells across a contact)")
    ap.add_argument("--force", action="store_true", help="replace an existing output directory")
    ap.add_argument("--convergence", action="store_true",
                    help="print the t = 2 a_long coating's interpolation error for 1, 2, 4, 8, 16 geometric "
                    "intervals of remaining thickness (nothing written)")
    args = ap.parse_args(argv)
    if args.convergence:
        return convergence(QUICK if args.quick else {})
    with RunDirectory(args.out, args.force) as rd:
        fig = Figure(figsize=(11, 4.2), layout="constrained")
        ax_w, ax_s = fig.subplots(1, 2)
        rows: dict[str, list] = {"body": [], "approach": [], "max_pressure": [], "max_sigma_tilde": [],
                                 "depth_of_max": [], "incubation_path": [], "steady_rate": [],
                                 "worn_through_path": [], "thinning_solves": [], "interpolation_error": []}
        for label, name in BODIES.items():
            res = ew.run(name, want=["contact", "stress_profile", "wear"], set=QUICK if args.quick else None)
            s, curve, prof = res.summary, res.wear_curve, res.profile
            line, = ax_w.plot(curve["path"], curve["wear"], label=label)
            for e in s["wear"]["events"]:
                if e["kind"] == "worn_through":  # the front reaches the rigid base: the layer is gone
                    ax_w.plot([e["path"]], [e["depth"]], "X", ms=10, color=line.get_color())
                    ax_w.annotate("worn through", (e["path"], e["depth"]), textcoords="offset points",
                                  xytext=(6, -12), fontsize=8, color=line.get_color())
            ax_s.plot(prof["sigma_tilde"], prof["depth"], label=label)
            w = s["wear"]
            thin = w.get("thinning") or {}
            through = next((e["path"] for e in w["events"] if e["kind"] == "worn_through"), None)
            for key, val in (("body", label), ("approach", s["contact"]["approach"]),
                             ("max_pressure", s["contact"]["max_pressure"]),
                             ("max_sigma_tilde", s["stress"]["max_reduced_stress_over_E_long"]),
                             ("depth_of_max", s["stress"]["depth_of_max"]),
                             ("incubation_path", w["incubation_path"]), ("steady_rate", w["steady_rate"]),
                             ("worn_through_path", through), ("thinning_solves", thin.get("solves")),
                             ("interpolation_error", thin.get("interpolation_error", {}).get("integrand"))):
                rows[key].append("none" if val is None else val)  # none: not reached, or not a coating
            c = s["contact"]
            print(f"{label:<14} approach {c['approach']:.5f}  max p {c['max_pressure']:.4f}  max sigma~ "
                  f"{s['stress']['max_reduced_stress_over_E_long']:.4f}  S'* {w['incubation_path']:.4f}"
                  + ("" if through is None else f"  worn through at S' = {through:.4f}")
                  + ("" if not thin else f"  ({thin['solves']} profiles solved, interpolation error "
                     f"{thin['interpolation_error']['integrand']:.2%})"))
        ax_w.set(xlabel="sliding path S'", ylabel="wear h / r (X: worn through)",
                 title="wear curves: coatings and the half-space")
        ax_s.set(xlabel="σ̃_p = max_x σ_p / E_long", ylabel="depth z / r", ylim=(0.5, 0.0),
                 title="reduced-stress profiles (a layer's ends at its base)")
        for ax in (ax_w, ax_s):
            ax.grid(alpha=0.3)
            ax.legend()
        FigureCanvasAgg(fig).print_png(str(rd.path / "coatings.png"))
        write_csv(rd.path / "coatings.csv", rows)
        rd.commit()
    print(f"wrote {args.out}/ (coatings.png, coatings.csv)")
    return 0


def convergence(overrides: dict) -> int:
    """The largest interpolation errors (sigma~_p, the wear-rate integrand, its window integral) at the
    mid-points of n geometric intervals from the coating's thickness down to the pipeline's smallest, each
    solved directly (:func:`wear.thinning.interpolation_error`, from two lattice cells down, and sigma~_p
    over every depth); the observed order of the integrand's error in the spacing."""
    import math

    import numpy as np

    from elastowear.scene import derived
    from elastowear.thinning_stage import RESOLVED_CELLS, layer_solver, smallest_thickness
    from wear.thinning import ProfileFamily, interpolation_error

    scene = ew.load_scene("coating_t2", set=overrides)
    sol = ew.run(scene, want=["contact"]).contact
    solve = layer_solver(scene, sol.h, 0.0, float(derived(scene)["E_long"]))
    t = float(scene.material.thickness or 0.0)
    t0, w = smallest_thickness(scene, sol.h), scene.wear
    solved: dict[int, tuple] = {}  # by the index k of t0 (t/t0)^(k/32): the mid-points of n are members of 2n

    def at(k: int) -> tuple:
        if k not in solved:
            solved[k] = solve(t0 * (t / t0) ** (k / 32))
        return solved[k]

    prev = None
    print(f"t = {t:.4g}, smallest {t0:.4g}, cells {scene.mesh.cells}")
    for n in (1, 2, 4, 8, 16):
        ks = [32 // n * i for i in range(n + 1)]
        ts = t0 * (t / t0) ** (np.array(ks) / 32)
        fam = ProfileFamily(ts, tuple(at(k)[0] for k in ks), tuple(at(k)[1] for k in ks))
        half = 16 // n
        errs = [interpolation_error(fam, float(t0 * (t / t0) ** ((k + half) / 32)), *at(k + half), m=w.m,
                                    window=w.window_used(), resolved=RESOLVED_CELLS * sol.h) for k in ks[:-1]]
        worst = {k: max(e[k] for e in errs) for k in ("sigma", "sigma_all_depths", "integrand", "rate")}
        order = "" if prev is None else f"  order {math.log2(prev / worst['integrand']):.2f}"
        print(f"n = {n:2d}  sigma {worst['sigma']:.3e} (all depths {worst['sigma_all_depths']:.3e})  "
              f"integrand {worst['integrand']:.3e}  rate {worst['rate']:.3e}{order}")
        prev = worst["integrand"]
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
