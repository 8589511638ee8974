"""Refinement studies: error against cell size (log-log) with fitted orders.

Quantities and theoretical orders (piecewise-constant pressure, centre collocation, square-root edge):
max pressure p0 2; approach D 1.5; the pressure profile's relative L2 error 1 and the contact radius 1
(edge cells dominate); the maximum of the axis von Mises stress 1.5 (an integral of the pressure); the
low-speed friction coefficient against its first-order asymptote 1 (it comes from the contact edge,
physics.md §4). Each fitted order must reach the theoretical one minus :data:`validation.checks.ORDER_SLACK`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from validation import cases
from validation.checks import Figure, fitted_order, order_check
from validation.plotting import save, subplots

SECTION = "Convergence under mesh refinement"
#: Deborah number and c of the low-speed friction study (one retardation time).
LOW_DE = 1e-3
LOW_C = 5.0

EXPECTED = {"p0": 2.0, "approach": 1.5, "profile_l2": 1.0, "radius": 1.0, "vm_max": 1.5, "friction": 1.0}
LABELS = {
    "p0": "max pressure",
    "approach": "approach",
    "profile_l2": "pressure L2",
    "radius": "contact radius",
    "vm_max": "max axis von Mises",
    "friction": "low-speed friction",
}


def study(mode: cases.Mode, out: Path, nu: float = cases.NU) -> list[Figure]:
    """The convergence figure: errors against h/a for the elastic sphere and the low-speed friction."""
    cells = list(mode.bem_cells)
    res = [cases.elastic_bem(nu, c) for c in cells]
    hz = res[0].hertz
    vm, _ = cases.hertz_axis_max(hz, nu)
    sizes = [r.h / hz.a for r in res]
    err = {
        "p0": [abs(r.p0 / hz.p0 - 1) for r in res],
        "approach": [abs(r.approach / hz.approach - 1) for r in res],
        "profile_l2": [r.profile_l2 for r in res],
        "radius": [abs(r.radius / hz.a - 1) for r in res],
        "vm_max": [abs(r.vm_max - vm) / hz.p0 for r in res],
    }
    mat = cases.one_term(LOW_C)
    asym = cases.low_speed_mu(mat, cases.deborah_velocity(mat, LOW_DE))
    vis = [cases.viscoelastic_one(LOW_C, LOW_DE, c) for c in cells]
    a_long = vis[0].plan.hertz_long.a
    vsizes = [s.h / a_long for s in vis]
    err["friction"] = [abs(s.friction_coefficient / asym - 1) for s in vis]
    checks = []
    for k, e in err.items():
        h = vsizes if k == "friction" else sizes
        checks.append(
            order_check(
                f"order of the {LABELS[k]} error",
                h,
                e,
                EXPECTED[k],
                f"{len(h)} grids, {cells[0]}..{cells[-1]} cells across the contact",
            )
        )
    fig, ax = subplots(1, 1, 6.5, 4.5)
    a = ax[0, 0]
    for k, e in err.items():
        h = vsizes if k == "friction" else sizes
        a.loglog(h, e, "o-", label=f"{LABELS[k]} (order {fitted_order(h, e):.2f}, theory {EXPECTED[k]:g})")
    hh = np.array([min(sizes), max(sizes)])
    for p in (1.0, 2.0):
        a.loglog(hh, 0.5 * err["profile_l2"][0] * (hh / hh[1]) ** p, "k:", lw=0.8)
    a.set(
        xlabel="cell size h / a",
        ylabel="error (relative; stress in p0)",
        title=f"elastic sphere nu = {nu} vs Hertz; friction c = {LOW_C:g}, De = {LOW_DE:g} vs asymptote",
    )
    a.legend(fontsize=7)
    png = save(fig, out, "convergence.png")
    table = [
        {"cells": c, "h/a": h, **{LABELS[k]: err[k][i] for k in err}}
        for i, (c, h) in enumerate(zip(cells, sizes, strict=True))
    ]
    text = (
        "Dotted lines: slopes 1 and 2. The friction error is relative to the first-order low-speed "
        f"asymptote (V/(c R)) sum k_j lambda_j^2 at De = {LOW_DE:g}, whose own next-order term is "
        f"O(De) and far below the discretisation error here."
    )
    return [
        Figure(
            "convergence",
            "Error against cell size with fitted orders",
            SECTION,
            png,
            checks,
            text,
            table,
            {"sizes": sizes, "friction_sizes": vsizes, "errors": err},
        )
    ]
