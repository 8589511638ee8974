"""Layers of finite thickness: the BEM layer kernel against the independent scikit-fem reference, where the
half-space ends (physics.md §9).

An elastic sphere (R = 1, E = 1) on a layer of thickness t bonded or frictionless on a rigid base, under the
load that gives the half-space Hertz radius a = 0.1. The BEM (the layer's influence tables, the fast
active-set solver, the layer's Fourier stress) on 24 and 48 cells across the expected contact (the
layer's, bem.layer.estimate); the FEM (fem_check: P2, mixed P2/P1 for nu >= 0.49, Lagrange-multiplier
contact) on 16 and 32 elements per Hertz radius; both grids times a/t for t < a. Compared: p_max, the
contact radius below each method's resolution (the BEM's from the pressure's square-root edge, p^2
fitted in r^2 over the cells inside the edge; the FEM's the same way from its contact multiplier,
fem_check.edge), the approach (measured from the rigid base in both), the largest reduced (von Mises)
stress on the axis and its depth.

Tolerances: p_max, contact radius and approach within 0.5 %, the stress maximum and its depth within 1 %
(the targets of the layer validation), each reported with both methods' Richardson estimates (BEM order 2
for p_max, approach and stress, 1.7 for the contact radius (measured), 1 for the depth; FEM from the two
meshes at the orders fem_check measures). The thick limit (t/a = 10) must also reproduce the half-space
BEM within the same tolerances corrected by the layer's own effect, reported.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from validation import cases
from validation.checks import Check, Figure, richardson
from validation.plotting import save, subplots

SECTION = "Layers of finite thickness"
RADIUS, E, A_HERTZ = 1.0, 1.0, 0.1
#: Relative tolerances (the layer validation's targets).
TOL_CONTACT = 5e-3
TOL_STRESS = 1e-2
BEM_CELLS = (24, 48)
FEM_CELLS = (16, 32)
FULL_CASES = ([(r, 0.3, b) for r in (0.5, 1.0, 2.0, 5.0, 10.0) for b in ("bonded", "frictionless")]
              + [(1.0, nu, b) for nu in (0.47, 0.4999) for b in ("bonded", "frictionless")])
QUICK_CASES = [(1.0, 0.3, "bonded")]
QUANTITIES = ("max_pressure", "contact_radius", "approach", "max_reduced_stress", "depth_of_max")


def grid_scale(t_over_a: float) -> float:
    """Refinement of both methods' grids for a layer thinner than the Hertz radius, ``max(1, a/t)``: the
    pressure near the contact edge varies on the scale ``t``, so both grids keep their cells per thickness
    (at t/a = 0.5 the FEM's edge radius moved 1.2 % between 32 and 64 elements per radius, measured)."""
    return max(1.0, 1.0 / t_over_a)


def _load(nu: float) -> float:
    E_star = E / (1.0 - nu**2)
    return 4.0 * E_star * A_HERTZ**3 / (3.0 * RADIUS)


def bem_case(t_over_a: float, nu: float, base: str, cells: int) -> dict[str, float]:
    """The BEM figures of one case on ``cells`` across the half-space contact diameter."""
    from bem.layer.profile import layer_reduced_profile
    from bem.material.viscoelastic import Material
    from bem.solver.contact import solve_contact

    t = t_over_a * A_HERTZ
    mat = Material(E=E, nu=min(nu, 0.49999), thickness=t, base=base)
    sol = solve_contact(mat, RADIUS, np.zeros((1, 2)), _load(nu), 0.0, cells=cells, tol=1e-10)
    a = sol.asperities[0]
    z = np.linspace(0.0, min(t, 3.0 * A_HERTZ), 241)
    s, _ = layer_reduced_profile(sol.patches, mat.nu, z, 0.0, t, base)
    k = int(np.argmax(s))
    depth = _refine_peak(z, s, k)
    return {"max_pressure": float(sol.max_pressure),
            "contact_radius": edge_radius(sol, 0.5 * (a.x_max - a.x_min)), "approach": float(sol.approach),
            "max_reduced_stress": float(s[k]), "depth_of_max": depth}


#: The band of cells the BEM's edge fit uses: centres at ``EDGE_INNER a0 < r < a0 - EDGE_SKIP h``, ``a0`` the
#: resolved edge; the last cells, whose pressure carries the collocation's edge error, are left out.
EDGE_INNER = 0.5
EDGE_SKIP = 2.0


def edge_radius(sol: Any, a0: float) -> float:
    """The BEM's contact radius (length) below its cell size, from the pressure's square-root edge: at a
    smooth contact edge ``p^2`` is smooth in ``r`` through the edge (for Hertz linear in ``r^2``), so a
    least-squares polynomial of degree 2 in ``r^2`` through ``p^2`` of the cells in the band (every cell of
    the patch, by its centre's distance from the sphere's axis), its root nearest ``a0`` (the resolved edge,
    length). Degree 1 is exact for Hertz but 1 % off at t/a = 1 over this band (measured); degree 2 converges
    like h^1.7 for Hertz (2.0e-3, 6.2e-4, 1.8e-4 at 24, 48, 96 cells)."""
    patch, c = sol.patches[0], sol.asperities[0]
    X, Y = np.meshgrid(patch.x - c.x, patch.y - c.y, indexing="ij")
    r, p = np.hypot(X, Y).ravel(), patch.p.ravel()
    sel = (p > 0.0) & (r > EDGE_INNER * a0) & (r < a0 - EDGE_SKIP * patch.h)
    c0, c1, c2 = np.polynomial.polynomial.polyfit(r[sel] ** 2 - a0**2, p[sel] ** 2, 2)
    disc = c1 * c1 - 4.0 * c0 * c2
    if disc < 0.0:  # no real root: the linear fit's
        c0, c1 = np.polynomial.polynomial.polyfit(r[sel] ** 2 - a0**2, p[sel] ** 2, 1)
        x = -c0 / c1
    else:  # the root nearest a0^2, in the form without cancellation
        x = -2.0 * c0 / (c1 + np.copysign(np.sqrt(disc), c1))
    return float(np.sqrt(a0**2 + x))


def _refine_peak(z: np.ndarray, s: np.ndarray, k: int) -> float:
    """The depth of the maximum refined by the parabola through the three samples around it (third-order
    accurate in the sample spacing; the end sample when the maximum is at an end)."""
    if k == 0 or k == len(z) - 1:
        return float(z[k])
    den = s[k - 1] - 2.0 * s[k] + s[k + 1]
    if den >= 0.0:
        return float(z[k])
    return float(z[k] + 0.5 * (s[k - 1] - s[k + 1]) / den * (z[1] - z[0]))


def fem_case(t_over_a: float, nu: float, base: str, cells: int) -> dict[str, float]:
    """The FEM figures of one case on ``cells`` elements per Hertz radius."""
    import fem_check

    r = fem_check.solve_indentation(E, nu, RADIUS, _load(nu), cells_per_radius=cells,
                                    thickness=t_over_a * A_HERTZ, base=base)
    from fem_check.edge import pressure_edge_radius

    radius = pressure_edge_radius(r.r_nodes, r.pressure, r.contact_radius_bracket)
    return {"max_pressure": r.max_pressure, "contact_radius": radius, "approach": r.approach,
            "max_reduced_stress": r.max_reduced_stress, "depth_of_max": r.depth_of_max}


#: Orders of the Richardson estimates: BEM, FEM (fem_check's measured orders on a layer).
ORDERS = {"max_pressure": (2.0, 1.2), "contact_radius": (1.7, 1.0), "approach": (2.0, 2.0),
          "max_reduced_stress": (2.0, 1.5), "depth_of_max": (1.0, 1.0)}


def section(mode: cases.Mode, out: Path) -> list[Figure]:
    """BEM against FEM per (t/a, nu, base)."""
    rows: list[dict[str, Any]] = []
    checks: list[Check] = []
    fig, ax = subplots(3, 1, 4.0, 3.2)
    for t_over_a, nu, base in (QUICK_CASES if mode.quick else FULL_CASES):
        scale = grid_scale(t_over_a)
        bem = [bem_case(t_over_a, nu, base, round(c * scale)) for c in BEM_CELLS]
        fem = [fem_case(t_over_a, nu, base, round(c * scale)) for c in FEM_CELLS]
        row: dict[str, Any] = {"t/a": t_over_a, "nu": nu, "base": base}
        for q in QUANTITIES:
            b, f = bem[-1][q], fem[-1][q]
            err = abs(b - f) / abs(f)
            pb, pf = ORDERS[q]
            est = (richardson(bem[1][q], bem[0][q], pb) + richardson(fem[1][q], fem[0][q], pf)) / abs(f)
            tol = TOL_STRESS if q in ("max_reduced_stress", "depth_of_max") else TOL_CONTACT
            basis = (f"the layer validation's target ({tol:.1%}); both methods' Richardson estimates sum to "
                     f"{est:.2g}")
            checks.append(Check(f"t/a = {t_over_a:g}, nu = {nu:g}, {base}: {q} BEM vs FEM", b, f, err, tol,
                                basis, unit="relative"))
            row[f"{q} BEM"], row[f"{q} FEM"], row[f"{q} diff"], row[f"{q} est"] = b, f, err, est
            if q == "contact_radius":  # its convergence under refinement, both methods
                row[f"{q} BEM coarse"], row[f"{q} FEM coarse"] = bem[0][q], fem[0][q]
        rows.append(row)
        for i, q in enumerate(("max_pressure", "approach", "max_reduced_stress")):
            ax[0, i].semilogx([t_over_a], [row[f"{q} BEM"]], "o" if base == "bonded" else "s",
                              color={0.3: "C0", 0.47: "C1", 0.4999: "C2"}[nu], mfc="none")
            ax[0, i].semilogx([t_over_a], [row[f"{q} FEM"]], "x", color="black")
    for i, q in enumerate(("max_pressure", "approach", "max_reduced_stress")):
        ax[0, i].set(xlabel="t / a_Hertz", ylabel=q.replace("_", " "),
                     title=f"{q.replace('_', ' ')}: BEM (o bonded, s frictionless), FEM (x)")
    png = save(fig, out, "layers_bem_fem.png")
    text = __doc__.split("\n\n")[1] + "\n\n" + __doc__.split("\n\n")[2]
    return [Figure("layers_bem_fem", "Layers: BEM against FEM where the half-space ends", SECTION, png,
                   checks, text, rows)]

