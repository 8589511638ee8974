"""Friction coefficient against sliding speed at three temperatures: the rubber-friction family mu(V, T).

One rigid sphere (radius r = 1) slides over a rubber given as the relaxation Prony series an FE code would
use (``[material] relaxation``), with WLF shift constants referred to 20 °C (``[material.wlf]``). For each
temperature T the speed is swept over five decades; every case is a validated scene (so it could be run
with ``elastowear run`` as well) run through the Python API (``ew.run``, contact only).

Output (``--out``, default ``runs/mu_v_t``; all-or-nothing, an existing non-empty directory is refused
unless ``--force``): ``mu_v_t.csv`` (T, a_T, V, a_T V, mu) and ``mu_v_t.png``: left, mu against log10 V,
one curve per temperature (hotter = faster relaxation = the curve moves to higher speeds); right, the same
points against log10(a_T V), where they fall on one master curve (time-temperature superposition: the
contact depends on V and the times only through V a_T tau_i).

Units: the presets' (r = 1, G_long = 1, so E_inf = 2(1 + nu)); times in s, V in r/s, T in °C.

    python examples/mu_v_t.py [--quick] [--out DIR] [--force]

``--quick`` (used by the test suite) takes one speed per decade instead of four and a coarser mesh.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

import elastowear as ew
from elastowear.output.files import RunDirectory, write_csv

NU = 0.47
#: The rubber: relaxation Prony series at T_ref (E in units of G_long, tau in s).
RELAXATION = {"E_inf": 2.0 * (1.0 + NU),
              "terms": [{"E": 6.0, "tau": 1e-3}, {"E": 5.0, "tau": 1e-2}, {"E": 4.0, "tau": 1e-1},
                        {"E": 3.0, "tau": 1.0}]}
#: WLF constants referred to T_ref = 20 °C (C1, C2 of a rubber about 50 K above its glass transition).
WLF = {"C1": 8.86, "C2": 101.6, "T_ref": 20.0}
TEMPERATURES = (0.0, 20.0, 40.0)
#: Speeds (r/s): five decades.
V_RANGE = (1e-3, 1e2)
LOAD = 0.04


def scene_for(temperature: float, velocity: float, cells: int) -> dict:
    """The scene of one case (one sphere, the rubber at ``temperature``, sliding at ``velocity``)."""
    return {"title": f"mu(V, T): T = {temperature:g} C, V = {velocity:.3g}",
            "material": {"nu": NU, "relaxation": RELAXATION, "wlf": WLF, "temperature": temperature},
            "asperities": {"count": 1}, "sliding": {"load": LOAD, "velocity": velocity},
            "mesh": {"cells": cells}}


def sweep(quick: bool) -> dict[str, list[float]]:
    """mu for every (T, V): columns T, a_T, V, a_T_V, mu (one entry per case)."""
    per_decade, cells = (1, 12) if quick else (4, 20)
    decades = np.log10(V_RANGE[1] / V_RANGE[0])
    speeds = np.geomspace(*V_RANGE, int(round(decades * per_decade)) + 1)
    rows: dict[str, list[float]] = {"T": [], "a_T": [], "V": [], "a_T_V": [], "mu": []}
    for T in TEMPERATURES:
        for v in speeds:
            res = ew.run(scene_for(T, float(v), cells), want=["contact"], progress=False)
            a_T = res.summary["derived"]["a_T"]
            for key, val in (("T", T), ("a_T", a_T), ("V", float(v)), ("a_T_V", a_T * float(v)),
                             ("mu", res.summary["contact"]["friction_coefficient"])):
                rows[key].append(val)
    return rows


def plot(rows: dict[str, list[float]]) -> Figure:
    fig = Figure(figsize=(10, 4), layout="constrained")
    left, right = fig.subplots(1, 2, sharey=True)
    T_all = np.array(rows["T"])
    for T, colour in zip(TEMPERATURES, ("tab:blue", "tab:green", "tab:red"), strict=True):
        sel = T_all == T
        mu = np.array(rows["mu"])[sel]
        label = f"T = {T:g} °C (a_T = {np.array(rows['a_T'])[sel][0]:.3g})"
        left.plot(np.log10(np.array(rows["V"])[sel]), mu, "o-", color=colour, label=label)
        right.plot(np.log10(np.array(rows["a_T_V"])[sel]), mu, "o", color=colour, label=label)
    left.set(xlabel="log10 V  (V in r/s)", ylabel="friction coefficient μ",
             title="μ(V) at three temperatures")
    right.set(xlabel=f"log10 (a_T V)  (reduced to T_ref = {WLF['T_ref']:g} °C)", title="master curve")
    for ax in (left, right):
        ax.grid(alpha=0.3)
    left.legend()
    return fig


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="runs/mu_v_t", help="output directory [runs/mu_v_t]")
    ap.add_argument("--quick", action="store_true", help="one speed per decade and a coarser mesh")
    ap.add_argument("--force", action="store_true", help="replace an existing output directory")
    args = ap.parse_args(argv)
    with RunDirectory(args.out, args.force) as rd:  # refuses an existing result before any work
        rows = sweep(args.quick)
        write_csv(rd.path / "mu_v_t.csv", rows)
        FigureCanvasAgg(plot(rows)).print_png(str(rd.path / "mu_v_t.png"))
        rd.commit()
    print(f"wrote {args.out}/ (mu_v_t.csv, mu_v_t.png; {len(rows['mu'])} cases)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
