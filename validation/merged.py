"""Merged contacts under refinement: two equal spheres whose Hertz contacts overlap, solved as
one region, on grids that keep the geometry aligned.

**Geometry and alignment.** Spheres of radius ``R`` at ``(+-s, 0)`` (elastic) or ``(0, +-s)`` (viscoelastic,
side by side across the sliding direction, so that the loads are mirror-symmetric), total load ``P``.
The rigid surface is the envelope of the spheres, ``f = ((|x| - s)^2 + y^2) / (2R)``: a crease along the
ridge ``x = 0`` where the slope jumps by ``2s/R``. The grids are ``h = s/k`` (``k`` = :data:`LEVELS`), so the
sphere centres and the ridge line sit on cell centres on every grid (the ridge cells are split half and
half between the spheres, :meth:`bem.plan.regions.Plan.surface`) and successive grids halve ``h`` exactly.

**What the analysis predicts.** Seen from the half-space the crease is a notch of the indenter. A contact
closed across it would need ``p ~ p_s - (E* s / (pi R)) ln(L / |x|)`` near the ridge (the pressure of a
slope jump ``2s/R`` in the surface displacement; the opposite sign of a wedge indenter's logarithmic peak),
which is negative near ``x = 0``: the exact contact is **open along the ridge**, in a strip of half-width
``delta ~ L exp(-pi p_s R / (E* s))``, and consists of two lobes with straight edges facing each other. The
kink of ``f`` lies inside the open strip, where only ``g >= 0`` is required, so it costs no accuracy once
the strip is resolved (a few cells wide). Before that the grid opens only the ridge column (width ``h``
instead of ``2 delta``) or none, an O(h) error of the geometry: the pre-asymptotic regime in which the
earlier study (s = 0.15, ``2 delta`` = 0.011, one open column up to h = 0.0047) saw changes of 2e-5 without
a clean order. Resolved, the strip's edges are straight and parallel to the lattice: the edge's position
inside its cell does not average out along the edge as it does on a circular Hertz edge, so the edge term of
the approach, ``O(h^1.5)`` (``validation.convergence``: square-root edge), keeps an oscillating coefficient;
the isolated contact's observed 2.08 is the averaged case. Expected orders: approach 1.5
(successive-difference orders scattering about it), maximum pressure 2 (in the lobes' interior, as for the
isolated contact), contact area 1 with a coefficient of either sign (edge cells); loads symmetric to the
solver tolerance on every grid (the discretisation has the mirror symmetry).

``python -m validation.merged`` prints the tables (the numbers of docs/validation.md and of the report).
"""

from __future__ import annotations

import functools
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bem.material.viscoelastic import Material
from bem.plan.regions import plan_regions
from bem.solver.contact import ContactSolution, solve_contact
from validation import cases
from validation.checks import SAFETY, Check, Figure, fitted_order, holds, order_check, richardson_estimate

SECTION = "Merged contacts"
NU = 0.47
#: Shear modulus 1 (E* = 2 / (1 - nu)).
ELASTIC = Material(E=2.0 * (1.0 + NU), nu=NU)
#: c = 5, one retardation time 0.2 (long-term modulus = ELASTIC's); at V = 1, De = V lambda / a ~ 0.9.
VISCOELASTIC = Material.from_long_term(2.0 * (1.0 + NU), NU, Material.from_c(1.0, NU, 5.0, [0.2]).terms)
RADIUS = 1.0
#: Half the centre distance (the contacts' isolated Hertz radius is 0.27: they overlap by a third).
HALF_SPACING = 0.2
LOAD = 0.2
#: Grids h = s / k.
LEVELS = (8, 16, 32, 64, 128)
QUICK_LEVELS = (8, 16, 32, 64)
TOL = 1e-10
#: Theoretical orders (module docstring). The contact area (a count of cells) is tabulated, not fitted: its
#: error is the strip edges' cell quantisation, O(h) with a coefficient of either sign (no usable order).
ORDERS = {"approach": 1.5, "max_pressure": 2.0}


@dataclass(frozen=True)
class Level:
    """One grid of the study: ``k`` (h = s/k), the solution's figures and its residual."""

    k: int
    h: float
    approach: float
    max_pressure: float
    contact_area: float
    load_error: float
    split: float
    ridge_pressure: float
    strip: float
    residual: float
    linear_iterations: int


def pair(k: int, viscoelastic: bool = False, s: float = HALF_SPACING,
         load: float = LOAD) -> tuple[Level, ContactSolution]:
    """Solve the pair (half spacing ``s``, total ``load``) on the grid ``h = s/k``."""
    axis = 1 if viscoelastic else 0
    centres = np.zeros((2, 2))
    centres[:, axis] = [-s, s]
    mat, V = (VISCOELASTIC, 1.0) if viscoelastic else (ELASTIC, 0.0)
    a_ref = plan_regions(mat, RADIUS, centres, load, cells=12, velocity=V).a_ref
    # cells across the mean expected contact so that h = 2 a_ref / cells is just above s / k: the plan
    # shrinks it to exactly s / k (centres on cell centres, bem.plan.regions._align)
    sol = solve_contact(mat, RADIUS, centres, load, V, cells=2.0 * a_ref * k / s * (1 - 1e-9), tol=TOL)
    if not math.isclose(sol.h, s / k, rel_tol=1e-12):
        raise AssertionError(f"grid h = {sol.h} is not s / k = {s / k}")
    pt = sol.patches[0]
    across = pt.x if axis == 0 else pt.y
    i = int(np.argmin(np.abs(across)))
    line = pt.p[:, int(np.argmin(np.abs(pt.y)))] if axis == 0 else pt.p[int(np.argmin(np.abs(pt.x))), :]
    ridge = float(line[i])
    between = np.abs(across) < s
    a, b = sol.asperities
    lvl = Level(
        k=k, h=sol.h, approach=sol.approach, max_pressure=sol.max_pressure, contact_area=sol.contact_area,
        load_error=abs(sum(x.load for x in sol.asperities) / load - 1), split=abs(a.load / b.load - 1),
        ridge_pressure=ridge, strip=float((line[between] <= 0).sum()) * sol.h, residual=sol.residual,
        linear_iterations=sol.linear_iterations,
    )
    return lvl, sol


@functools.lru_cache(maxsize=8)
def study(viscoelastic: bool, levels: tuple[int, ...] = LEVELS) -> tuple[Level, ...]:
    """The refinement sequence (coarsest first); cached, so the report item and the tests of one process
    share it."""
    return tuple(pair(k, viscoelastic)[0] for k in levels)


def successive_orders(values: list[float]) -> list[float]:
    """Observed orders ``log2(|q_{2h} - q_{4h}| / |q_h - q_{2h}|)`` of a halving sequence (len - 2 values)."""
    d = np.abs(np.diff(np.asarray(values, dtype=float)))
    return [float(np.log2(d[i] / d[i + 1])) for i in range(len(d) - 1)]


def extrapolated(values: list[float], order: float) -> float:
    """Richardson extrapolation of the two finest values at ``order`` (grid ratio 2)."""
    return values[-1] + (values[-1] - values[-2]) / (2.0**order - 1.0)


def rows(levels: tuple[Level, ...]) -> list[dict[str, object]]:
    """The table: figures per grid (approach and maximum pressure to 10 digits), differences to the next
    coarser grid, and the successive-difference orders."""
    out = []
    orders = {q: successive_orders([getattr(lv, q) for lv in levels]) for q in ORDERS}
    for n, lv in enumerate(levels):
        prev = levels[n - 1] if n else None
        out.append({
            "k (h = s/k)": lv.k, "h": lv.h, "approach D": f"{lv.approach:.10f}",
            "dD": lv.approach - prev.approach if prev else math.nan,
            "order D": orders["approach"][n - 2] if n >= 2 else math.nan,
            "p_max": f"{lv.max_pressure:.10f}",
            "dp_max": lv.max_pressure - prev.max_pressure if prev else math.nan,
            "order p_max": orders["max_pressure"][n - 2] if n >= 2 else math.nan,
            "area": lv.contact_area, "ridge p": lv.ridge_pressure, "open strip": lv.strip,
            "|P1/P2 - 1|": lv.split, "load error": lv.load_error, "residual": lv.residual,
            "GMRES its": lv.linear_iterations,
        })
    return out


def checks_for(levels: tuple[Level, ...], label: str) -> list[Check]:
    """Symmetry and force balance on every grid, the open ridge, and the orders of module docstring."""
    fine = levels[1:]  # the strip is resolved from k = 16 on (3 cells or more)
    out = [
        Check(f"{label}: load symmetry max |P1/P2 - 1|", max(lv.split for lv in levels), 0.0,
              max(lv.split for lv in levels), 100 * TOL, "100 x solver tolerance (mirror-symmetric grid)"),
        Check(f"{label}: force balance max |sum P_i / P - 1|", max(lv.load_error for lv in levels), 0.0,
              max(lv.load_error for lv in levels), 100 * TOL, "100 x solver tolerance"),
        holds(f"{label}: the contact is open along the ridge on every resolved grid",
              all(lv.ridge_pressure == 0.0 and lv.strip >= 3 * lv.h for lv in fine),
              "strip widths " + ", ".join(f"{lv.strip:.4g}" for lv in fine),
              "the notch's logarithmic pressure dip (module docstring)"),
    ]
    h = [lv.h for lv in levels]
    for q, p in ORDERS.items():
        vals = [getattr(lv, q) for lv in levels]
        ref = extrapolated(vals, p)
        err = [abs(v - ref) for v in vals[1:-1]]
        name = f"{label}: order of {q.replace('_', ' ')} (k >= 16, against the extrapolation)"
        out.append(order_check(name, h[1:-1], err, p, "straight lattice-parallel strip edges"))
    for q in ("approach", "max_pressure"):
        vals = [getattr(lv, q) for lv in levels]
        est = richardson_estimate(vals[:-1], ORDERS[q])
        out.append(Check(
            f"{label}: {q.replace('_', ' ')} on k = {levels[-2].k}: error against the finest grid",
            vals[-2], vals[-1], abs(vals[-2] - vals[-1]), SAFETY * est,
            f"{SAFETY:g} x Richardson estimate at p = {ORDERS[q]:g} from the coarser grids", "absolute"))
    return out


def section(mode: cases.Mode, out: Path) -> list[Figure]:
    """The report items: the elastic and the viscoelastic table with their checks (``mode.quick``: the
    elastic one, k up to 64)."""
    levels = QUICK_LEVELS if mode.quick else LEVELS
    kinds = ((False, "merged_elastic", "elastic, along x"),
             (True, "merged_viscoelastic", "viscoelastic, side by side"))
    figs = []
    for visc, key, label in kinds[:1] if mode.quick else kinds:
        lv = study(visc, levels)
        text = _text(lv, label)
        figs.append(Figure(key, f"Merged contacts under refinement: {label}", SECTION, None,
                           checks_for(lv, label), text, rows(lv)))
    return figs


def _text(levels: tuple[Level, ...], label: str, s: float = HALF_SPACING) -> str:
    orders = {q: successive_orders([getattr(lv, q) for lv in levels]) for q in ORDERS}
    fit = {q: fitted_order([lv.h for lv in levels[1:-1]],
                           [abs(getattr(lv, q) - extrapolated([getattr(x, q) for x in levels], p))
                            for lv in levels[1:-1]]) for q, p in ORDERS.items()}
    succ = "; ".join(f"{q}: " + ", ".join(f"{o:.2f}" for o in v) for q, v in orders.items())
    fits = ", ".join(f"{q} {v:.2f}" for q, v in fit.items())
    a_lobe = math.sqrt(levels[-1].contact_area / (2.0 * math.pi))
    de = f", De = V lambda / a = {1.0 * float(VISCOELASTIC.lam[0]) / a_lobe:.2f} with a = sqrt(area / 2 pi)" \
        if "viscoelastic" in label else ""
    return (f"Two spheres R = {RADIUS:g} at +-{s:g} ({label}{de}), load {LOAD:g}, grids "
            "h = s/k with the centres and the ridge on cell centres. The contact opens along the "
            "envelope's ridge (the crease is a notch: a closed contact would need a logarithmically "
            "negative pressure there); open strip widths " + ", ".join(f"{lv.strip:.4g}" for lv in levels) +
            ". Successive-difference orders: " + succ +
            f". Fitted orders against the Richardson extrapolation (k = 16..{levels[-2].k}): {fits}. "
            "Theory (validation/merged.py): approach 1.5 with an oscillating coefficient (straight strip "
            "edges parallel to the lattice), maximum pressure 2, area O(h) of either sign (not fitted).")


def main(argv: list[str] | None = None) -> int:
    """Print the tables: ``--quick`` k up to 64; ``--s S`` the elastic pair at half spacing ``S`` only."""
    argv = sys.argv[1:] if argv is None else argv
    levels = QUICK_LEVELS if "--quick" in argv else LEVELS
    s = float(argv[argv.index("--s") + 1]) if "--s" in argv else HALF_SPACING
    for visc in (False,) if "--s" in argv else (False, True):
        lv = tuple(pair(k, visc, s=s)[0] for k in levels)
        print(_text(lv, "viscoelastic, side by side" if visc else "elastic, along x", s))
        keys = list(rows(lv)[0])
        print("| " + " | ".join(keys) + " |")
        for r in rows(lv):
            cells = (f"{v:.4g}" if isinstance(v, float) else str(v) for v in r.values())
            print("| " + " | ".join(cells) + " |")
        print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
