"""Reference table of a rigid sphere on an elastic layer on a rigid base, printed as JSON.

A fixed sphere (``R = 1``, ``E = 1``) under the load that gives the Hertz half-space contact radius
``a_H = 0.1 R``; for each thickness ``t / a_H``, Poisson's ratio and base condition the FE indentation is
solved on meshes of increasing ``cells_per_radius`` (each halving ``h0``). The finest mesh gives the values,
normalised by Hertz's (``p_max / p0_H``, ``a / a_H``, ``approach / D_H``, ``max_vm / p0_H``,
``depth_of_max / a_H``); ``convergence`` holds, per quantity, the relative change between the two finest
meshes and the observed order from the last three.

Run ``python -m fem_check.layer_table [--meshes 8 16 32] [--ratios ...] [--nus ...] [--bases ...]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from .hertz_reference import HertzReference
from .layer_model import expected_contact_radius
from .layer_reference import BASES, thick_layer_contact
from .solver import FemResult, solve_indentation

E, R = 1.0, 1.0
#: Hertz contact radius of the table's load, in units of R.
A_HERTZ = 0.1
RATIOS = (0.5, 1.0, 2.0, 5.0, 10.0)
NUS = (0.3, 0.47, 0.4999)
#: cells_per_radius of the meshes (at 8 the contact edge is still pre-asymptotic).
MESHES = (16, 32, 64)
#: The mesh is sized for this fraction of the expected contact radius, so that the edge falls between
#: surface vertices rather than on one.
MESH_FRACTION = 0.93
QUANTITIES = ("max_pressure", "contact_radius", "approach", "max_reduced_stress", "depth_of_max")


def hertz_load(nu: float) -> float:
    """Load (force) giving the Hertz contact radius ``A_HERTZ * R`` for Poisson's ratio ``nu``."""
    return 4.0 * E / (1.0 - nu**2) * (A_HERTZ * R) ** 3 / (3.0 * R)


def _normalised(res: FemResult, hz: HertzReference) -> dict[str, float]:
    return {
        "max_pressure": res.max_pressure / hz.p0,
        "contact_radius": res.contact_radius / hz.a,
        "approach": res.approach / hz.approach,
        "max_reduced_stress": res.max_reduced_stress / hz.p0,
        "depth_of_max": res.depth_of_max / hz.a,
    }


def table_row(t_over_a: float, nu: float, base: str, meshes: tuple[int, ...] = MESHES) -> dict:
    """One configuration: values on the finest mesh (Hertz-normalised), mesh data and convergence.

    Seconds per mesh are wall-clock times of :func:`fem_check.solver.solve_indentation`.

    ``t_over_a`` is the thickness in Hertz radii (-), ``nu`` Poisson's ratio, ``base`` "bonded" or
    "frictionless", ``meshes`` increasing ``cells_per_radius`` (at least two, each the double of the last).
    """
    if len(meshes) < 2 or any(b != 2 * a for a, b in zip(meshes[:-1], meshes[1:], strict=True)):
        raise ValueError(f"meshes must be at least two cells_per_radius, each double the last, got {meshes}")
    P = hertz_load(nu)
    hz = HertzReference(E, nu, R, P)
    t = t_over_a * hz.a
    mesh_radius = MESH_FRACTION * expected_contact_radius(E, nu, R, P, t, base)
    values, runs, seconds = [], [], []
    for n in meshes:
        t0 = time.perf_counter()
        # cells across the thickness grow with the mesh, so h0 halves with each mesh for thin layers too
        res = solve_indentation(
            E, nu, R, P, n, thickness=t, base=base, mesh_radius=mesh_radius, cells_across=max(4, n // 2)
        )
        seconds.append(time.perf_counter() - t0)
        values.append(_normalised(res, hz))
        runs.append(res)
    fine = runs[-1]
    convergence = {}
    for key in QUANTITIES:
        q = np.array([v[key] for v in values])
        entry = {"relative_change": float(abs(q[-1] - q[-2]) / abs(q[-1]))}
        if len(q) >= 3 and q[-1] != q[-2] and q[-2] != q[-3]:
            entry["observed_order"] = float(np.log2(abs(q[-2] - q[-3]) / abs(q[-1] - q[-2])))
        convergence[key] = entry
    row = {
        "t_over_a": t_over_a,
        "nu": nu,
        "base": base,
        "load": P,
        "hertz": {"a": hz.a, "p0": hz.p0, "approach": hz.approach},
        **values[-1],
        "convergence": convergence,
        "mesh": {
            "cells_per_radius": list(meshes),
            "h0_over_a": [float(r.params["h0"]) / hz.a for r in runs],
            "outer_radius_over_a": float(fine.params["domain_size"]) / hz.a,
            "elements": fine.params["elements"],
            "dofs": fine.dofs,
            "mixed": fine.params["mixed"],
        },
        "seconds": seconds,
    }
    if t_over_a >= 5.0:
        thick = thick_layer_contact(E, nu, R, P, t_over_a * hz.a, base)
        row["thick_layer_expansion"] = {
            "max_pressure": thick.p0 / hz.p0,
            "contact_radius": thick.a / hz.a,
            "approach": thick.approach / hz.approach,
        }
    return row


def main(argv: list[str] | None = None) -> int:
    """Print the table (a JSON list of :func:`table_row` dicts) to standard output."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--meshes", type=int, nargs="+", default=list(MESHES))
    parser.add_argument("--ratios", type=float, nargs="+", default=list(RATIOS))
    parser.add_argument("--nus", type=float, nargs="+", default=list(NUS))
    parser.add_argument("--bases", nargs="+", choices=BASES, default=list(BASES))
    args = parser.parse_args(argv)
    rows = []
    for nu in args.nus:
        for base in args.bases:
            for ratio in args.ratios:
                rows.append(table_row(ratio, nu, base, tuple(args.meshes)))
                print(
                    f"nu={nu} {base} t/a={ratio}: {sum(rows[-1]['seconds']):.1f} s",
                    file=sys.stderr,
                    flush=True,
                )
    json.dump(rows, sys.stdout, indent=1)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
