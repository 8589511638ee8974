"""Friction coefficient against sliding speed at three temperatures: the rubber-friction family mu(V, T).

One rigid sphere (radius r = 1) slides over a rubber given as the relaxation Prony series an FE code would
use (``[material] relaxation``), with WLF shift constants referred to 20 °C (``[material.wlf]``). For each
temperature T the speed is swept over five decades; every case is a validated scene (so it could be run
with ``elastowear run`` as well) solved by the contact solver.

Output (``--out``, default ``runs/mu_v_t``): ``mu_v_t.csv`` (T, a_T, V, a_T V, mu) and ``mu_v_t.png``:
left, mu against log10 V, one curve per temperature (hotter = faster relaxation = the curve moves to
higher speeds); right, the same points against log10(a_T V), where they fall on one master curve
(time-temperature superposition: the contact depends on V and the times only through V a_T tau_i).

Units: the presets' (r = 1, G_long = 1, so E_inf = 2(1 + nu)); times in s, V in r/s, T in °C.

    python examples/mu_v_t.py [--quick] [--out DIR]

``--quick`` (used by the test suite) takes one speed per decade instead of four and a coarser mesh.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

from bem.contact import solve_contact
from elastowear.scene import derived, load_scene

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
            "mesh": {"cells": cells}, "output": {"want": ["contact"]}}


def sweep(quick: bool) -> list[dict[str, float]]:
    """mu for every (T, V); returns one row per case."""
    per_decade, cells = (1, 12) if quick else (4, 20)
    decades = np.log10(V_RANGE[1] / V_RANGE[0])
    speeds = np.geomspace(*V_RANGE, int(round(decades * per_decade)) + 1)
    rows = []
    for T in TEMPERATURES:
        for v in speeds:
            scene = load_scene(scene_for(T, float(v), cells))
            a_T = derived(scene)["a_T"]
            sol = solve_contact(scene.material.build(), scene.asperities.radius, scene.asperities.centres(),
                                scene.sliding.load, scene.sliding.velocity, cells=scene.mesh.cells)
            rows.append({"T": T, "a_T": a_T, "V": float(v), "a_T_V": a_T * float(v),
                         "mu": sol.friction_coefficient})
    return rows


def plot(rows: list[dict[str, float]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4), sharey=True, constrained_layout=True)
    for T, colour in zip(TEMPERATURES, ("tab:blue", "tab:green", "tab:red"), strict=True):
        sel = [r for r in rows if r["T"] == T]
        v = np.log10([r["V"] for r in sel])
        va = np.log10([r["a_T_V"] for r in sel])
        mu = [r["mu"] for r in sel]
        label = f"T = {T:g} °C (a_T = {sel[0]['a_T']:.3g})"
        left.plot(v, mu, "o-", color=colour, label=label)
        right.plot(va, mu, "o", color=colour, label=label)
    left.set_xlabel("log10 V  (V in r/s)")
    left.set_ylabel("friction coefficient μ")
    left.set_title("μ(V) at three temperatures")
    right.set_xlabel(f"log10 (a_T V)  (reduced to T_ref = {WLF['T_ref']:g} °C)")
    right.set_title("master curve")
    left.legend()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer speeds and a coarser mesh")
    parser.add_argument("--out", default="runs/mu_v_t", help="output directory")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = sweep(args.quick)
    with open(out / "mu_v_t.csv", "w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    plot(rows, out / "mu_v_t.png")
    print(f"wrote {out / 'mu_v_t.csv'} and {out / 'mu_v_t.png'} ({len(rows)} cases)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
