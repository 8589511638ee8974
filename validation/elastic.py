"""Elastic single sphere (c = 1): BEM against the closed-form Hertz solution and the scikit-fem reference.

Compared: the pressure profile on y = 0, the maximum pressure p0, the contact radius a, the approach D,
the von Mises stress on the axis and its maximum and depth. Tolerances (:mod:`validation.checks`):
BEM vs Hertz and FEM vs Hertz by the Richardson estimate of each method's own refinement at its
theoretical order; BEM vs FEM by the sum of the two estimates (the combined discretisation error).

Theoretical orders (cell size h of the BEM, element size of the FEM): BEM p0 2 (smooth centre), D and the
axis stress 1.5 (integrals of the pressure against smooth kernels, dominated by the O(h^1.5) edge error),
a 1 (edge extrapolation within a cell). FEM: order 1 for every quantity (P2 displacement, P1 multiplier
at a square-root contact edge: a lower bound that makes the estimate conservative).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from validation import cases
from validation.checks import Check, Figure, richardson_check, richardson_estimate
from validation.plotting import save, subplots

SECTION = "BEM vs Hertz vs FEM, elastic single sphere"
#: Theoretical orders of the BEM quantities (module docstring).
BEM_ORDER = {"p0": 2.0, "approach": 1.5, "radius": 1.0, "vm_max": 1.5, "z_max": 1.5}
#: Order assumed for the FEM estimates.
FEM_ORDER = 1.0
#: physics.md §5: maximum axis von Mises stress (p0) and its depth (a) at nu = 0.47, four digits.
HERTZ_VM_047 = (0.5452, 0.5377)


def _bem_values(mode: cases.Mode, nu: float) -> dict[str, list[float]]:
    res = [cases.elastic_bem(nu, c) for c in mode.bem_cells]
    return {k: [getattr(r, k) for r in res] for k in BEM_ORDER}


def _fem_values(mode: cases.Mode, nu: float) -> dict[str, list[float]]:
    res = [cases.fem(nu, n) for n in mode.fem_cells]
    return {
        "p0": [r.max_pressure for r in res],
        "approach": [r.approach for r in res],
        "radius": [r.contact_radius for r in res],
        "vm_max": [r.max_reduced_stress for r in res],
        "z_max": [r.depth_of_max for r in res],
    }


def _exact(nu: float) -> tuple[dict[str, float], dict[str, float]]:
    hz = cases.elastic_bem(nu, 12).hertz
    vm, zm = cases.hertz_axis_max(hz, nu)
    exact = {"p0": hz.p0, "approach": hz.approach, "radius": hz.a, "vm_max": vm, "z_max": zm}
    scale = {"p0": hz.p0, "approach": hz.approach, "radius": hz.a, "vm_max": hz.p0, "z_max": hz.a}
    return exact, scale


UNITS = {"p0": "relative", "approach": "relative", "radius": "relative", "vm_max": "p0", "z_max": "a"}
LABEL = {
    "p0": "max pressure p0",
    "approach": "approach D",
    "radius": "contact radius a",
    "vm_max": "max axis von Mises",
    "z_max": "depth of the max von Mises",
}


def comparison(mode: cases.Mode, out: Path, nu: float = cases.NU) -> list[Figure]:
    """The two overlay figures (pressure, axis stress) with the error table and their checks."""
    bem, fem = _bem_values(mode, nu), _fem_values(mode, nu)
    exact, scale = _exact(nu)
    nb, nf = mode.bem_cells[-1], mode.fem_cells[-1]
    checks: dict[str, list[Check]] = {"pressure": [], "stress": []}
    for k in BEM_ORDER:
        group = "stress" if k in ("vm_max", "z_max") else "pressure"
        bem_grids = f"BEM {', '.join(map(str, mode.bem_cells))} cells across the contact"
        fem_grids = f"FEM {', '.join(map(str, mode.fem_cells))} elements per radius"
        checks[group].append(
            richardson_check(
                f"BEM {LABEL[k]} vs Hertz ({nb} cells)",
                bem[k],
                exact[k],
                BEM_ORDER[k],
                scale[k],
                UNITS[k],
                bem_grids,
            )
        )
        if k != "radius":  # the FE mesh puts a vertex at the Hertz radius: its radius is not a measurement
            checks[group].append(
                richardson_check(
                    f"FEM {LABEL[k]} vs Hertz ({nf}/a)",
                    fem[k],
                    exact[k],
                    FEM_ORDER,
                    scale[k],
                    UNITS[k],
                    fem_grids,
                )
            )
            est = richardson_estimate(bem[k], BEM_ORDER[k]) + richardson_estimate(fem[k], FEM_ORDER)
            checks[group].append(
                Check(
                    f"BEM {LABEL[k]} vs FEM",
                    bem[k][-1],
                    fem[k][-1],
                    abs(bem[k][-1] - fem[k][-1]) / scale[k],
                    2.0 * est / scale[k],
                    "2 x (BEM + FEM Richardson estimates): the combined discretisation "
                    f"error ({bem_grids}; {fem_grids})",
                    UNITS[k],
                )
            )
    if abs(nu - 0.47) < 1e-12:
        checks["stress"] += [
            Check(
                "closed-form Hertz max axis von Mises vs physics.md",
                exact["vm_max"] / scale["vm_max"],
                HERTZ_VM_047[0],
                abs(exact["vm_max"] / scale["vm_max"] - HERTZ_VM_047[0]),
                5e-5,
                "half a unit of the fourth digit quoted",
                "p0",
            ),
            Check(
                "closed-form Hertz depth of the max vs physics.md",
                exact["z_max"] / scale["z_max"],
                HERTZ_VM_047[1],
                abs(exact["z_max"] / scale["z_max"] - HERTZ_VM_047[1]),
                5e-5,
                "half a unit of the fourth digit quoted",
                "a",
            ),
        ]
    table = []
    for c in mode.bem_cells:
        r = cases.elastic_bem(nu, c)
        table.append(
            {
                "method": "BEM",
                "grid": f"{c} cells/diameter",
                "h/a": r.h / r.hertz.a,
                **{f"err {k}": (getattr(r, k) - exact[k]) / scale[k] for k in BEM_ORDER},
                "pressure L2": r.profile_l2,
            }
        )
    for n in mode.fem_cells:
        f = cases.fem(nu, n)
        vals = {
            "p0": f.max_pressure,
            "approach": f.approach,
            "radius": f.contact_radius,
            "vm_max": f.max_reduced_stress,
            "z_max": f.depth_of_max,
        }
        table.append(
            {
                "method": "FEM",
                "grid": f"{n} elements/radius ({f.dofs} dofs)",
                "h/a": 1.0 / n,
                **{f"err {k}": (vals[k] - exact[k]) / scale[k] for k in BEM_ORDER},
                "pressure L2": None,
                "time (s)": f.timing["total"],
            }
        )
    rb, rf = cases.elastic_bem(nu, nb), cases.fem(nu, nf)
    hz = rb.hertz

    fig, ax = subplots(2, 1)
    r = np.linspace(0, 1.3, 400) * hz.a
    ax[0, 0].plot(r / hz.a, hz.pressure(r) / hz.p0, "k-", label="Hertz")
    ax[0, 0].plot(rb.x_line / hz.a, rb.p_line / hz.p0, "o", ms=3, label=f"BEM {nb} cells")
    ax[0, 0].plot(rf.r_nodes / hz.a, rf.pressure / hz.p0, "s", ms=2, mfc="none", label=f"FEM {nf}/a")
    ax[0, 0].set(xlim=(-1.3, 1.3), xlabel="x / a", ylabel="p / p0", title="pressure on y = 0")
    ax[0, 0].legend()
    for c in mode.bem_cells:
        e = cases.elastic_bem(nu, c)
        ax[0, 1].plot(
            e.x_line / hz.a,
            (e.p_line - hz.pressure(np.abs(e.x_line))) / hz.p0,
            ".-",
            ms=2,
            label=f"BEM {c} cells",
        )
    ax[0, 1].set(xlim=(-1.3, 1.3), xlabel="x / a", ylabel="(p - p_Hertz) / p0", title="BEM pressure error")
    ax[0, 1].legend()
    png_p = save(fig, out, "hertz_pressure.png")

    fig, ax = subplots(2, 1)
    z = rb.axis_z
    ax[0, 0].plot(cases.hertz_axis_von_mises(hz, nu, z) / hz.p0, z / hz.a, "k-", label="Hertz")
    ax[0, 0].plot(rb.axis_vm / hz.p0, z / hz.a, "o", ms=3, label=f"BEM {nb} cells")
    ax[0, 0].plot(rf.axis_stress / hz.p0, rf.axis_depth / hz.a, "-", lw=1, label=f"FEM {nf}/a")
    ax[0, 0].set(ylim=(3, 0), xlabel="von Mises / p0", ylabel="z / a", title="axis r = 0")
    ax[0, 0].legend()
    for c in mode.bem_cells:
        e = cases.elastic_bem(nu, c)
        ax[0, 1].semilogx(
            np.abs(e.axis_vm - cases.hertz_axis_von_mises(hz, nu, z)) / hz.p0 + 1e-16,
            z / hz.a,
            ".-",
            ms=2,
            label=f"BEM {c} cells",
        )
    ax[0, 1].set(ylim=(3, 0), xlabel="|error| / p0", ylabel="z / a", title="BEM axis von Mises error")
    ax[0, 1].legend()
    png_s = save(fig, out, "hertz_stress.png")

    text_p = (
        f"nu = {nu}, P = {cases.LOAD}, R = {cases.RADIUS}: Hertz a = {hz.a:.5f}, p0 = {hz.p0:.5f}, "
        f"D = {hz.approach:.5f}. The BEM pressure (piecewise constant, collocation at cell centres) "
        "and the FEM multiplier both follow the ellipse; the BEM error concentrates in the edge "
        "cells (square-root edge). Errors in the table: relative for p0, D, a; in p0 and a for the "
        "stress maximum and its depth."
    )
    text_s = (
        "Von Mises stress on the axis from the BEM pressure (direct Boussinesq summation) and from the "
        "FEM (recovered continuous stress), against Huber's closed form; the maximum is refined by a "
        f"parabola through the samples around it ({cases.AXIS_SAMPLES} depths in "
        f"{cases.AXIS_WINDOW[0]}a..{cases.AXIS_WINDOW[1]}a)."
    )
    data = {
        "bem_cells": list(mode.bem_cells),
        "fem_cells": list(mode.fem_cells),
        "bem": bem,
        "fem": fem,
        "exact": exact,
    }
    return [
        Figure(
            "hertz_pressure",
            "Elastic sphere: pressure, contact radius and approach (BEM, FEM, Hertz)",
            SECTION,
            png_p,
            checks["pressure"],
            text_p,
            table,
            data,
        ),
        Figure(
            "hertz_stress",
            "Elastic sphere: von Mises stress on the axis and its maximum",
            SECTION,
            png_s,
            checks["stress"],
            text_s,
            [],
            {"z": z, "bem": rb.axis_vm, "hertz": cases.hertz_axis_von_mises(hz, nu, z)},
        ),
    ]
