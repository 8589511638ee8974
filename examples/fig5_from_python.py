"""The paper's Fig. 5 from Python: wear curves h(S') of the Fig. 2 system at three sliding velocities
(c = 5, Deborah-scaled retardation times), with the reduced-stress profiles that drive them.

    python examples/fig5_from_python.py --out runs/fig5            # the presets' mesh (48 cells)
    python examples/fig5_from_python.py --out runs/fig5 --quick    # 16 cells, a few seconds
    python examples/fig5_from_python.py --out runs/fig5_th --law threshold

``--law window`` (default) is the paper's damage law with the presets' damage window W = 2 (its steps at
h = W, 2W are artefacts of W, physics.md §6); ``--law threshold`` the same family with a fatigue
threshold (presets ``fig5_*_de_th``: σ̃_th = 0.0447, half the elastic case's maximum; no window).

Writes ``fig5.png`` and ``fig5.csv`` (one row per velocity: incubation S'*, first-layer thickness, late
rate) into ``--out`` (all-or-nothing; an existing non-empty directory is refused unless ``--force``) and
prints the table. Everything is in the paper's units (r = 1, G_long = 1).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

import elastowear as ew
from elastowear.output.files import RunDirectory, write_csv

PRESETS = {0.5: "fig5_v0.5_de", 1.25: "fig5_v1.25_de", 3.0: "fig5_v3_de"}
SUFFIX = {"window": "", "threshold": "_th"}
QUICK = {"mesh.cells": 16, "stress.points": 100}


def _fmt(value: float | None) -> str:
    return "none" if value is None else f"{value:.4f}"


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="runs/fig5", help="output directory [runs/fig5]")
    ap.add_argument("--quick", action="store_true", help="coarse mesh (16 cells across a contact)")
    ap.add_argument("--law", choices=sorted(SUFFIX), default="window",
                    help="damage law: the paper's with the window W = 2, or with a fatigue threshold")
    ap.add_argument("--force", action="store_true", help="replace an existing output directory")
    args = ap.parse_args(argv)

    with RunDirectory(args.out, args.force) as rd:  # refuses an existing result before any work
        fig = Figure(figsize=(11, 4.2), layout="constrained")
        ax_w, ax_s = fig.subplots(1, 2)
        rows: dict[str, list[float]] = {"velocity": [], "incubation_path": [], "first_layer_thickness": [],
                                        "steady_rate": []}
        for v, name in PRESETS.items():
            res = ew.run(name + SUFFIX[args.law], want=["contact", "stress_profile", "wear"],
                         set=QUICK if args.quick else None)
            w, prof, curve = res.summary["wear"], res.profile, res.wear_curve
            ax_w.plot(curve["path"], curve["wear"], label=f"V' = {v:g}")
            ax_s.plot(prof["sigma_tilde"], prof["depth"], label=f"V' = {v:g}")
            for key, val in (("velocity", v), ("incubation_path", w["incubation_path"]),
                             ("first_layer_thickness", w["first_layer_thickness"]),
                             ("steady_rate", w["steady_rate"])):
                rows[key].append(float("nan") if val is None else float(val))
            print(f"V' = {v:<5g} S'* = {_fmt(w['incubation_path'])}  first layer = "
                  f"{_fmt(w['first_layer_thickness'])}  late rate = {_fmt(w['steady_rate'])}")
        ax_w.set(xlabel="sliding path S' = g N Δt L'", ylabel="wear h / r",
                 title=f"Fig. 5: wear curves by velocity ({args.law} law)")
        ax_s.set(xlabel="σ̃_p = max_x σ_p / E_long", ylabel="depth z / r", ylim=(1.0, 0.0),
                 title="reduced-stress profiles")
        for ax in (ax_w, ax_s):
            ax.grid(alpha=0.3)
            ax.legend()
        FigureCanvasAgg(fig).print_png(str(rd.path / "fig5.png"))
        write_csv(rd.path / "fig5.csv", rows)
        rd.commit()
    print(f"wrote {args.out}/ (fig5.png, fig5.csv)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
