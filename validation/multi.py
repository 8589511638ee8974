"""Several asperities: load sharing, dense against fast solver, the long-range approximation's error, and
the stress field of a group (physics.md §4, §5).

Tolerances: symmetry and force balance at 100 x the solver tolerance; dense vs fast within 1e3 x the
solve tolerance 1e-10 on the pressures (relative to the peak: the active-set systems have a condition
number below about 1e3 at these sizes); the long-range (Chebyshev far-pair) approximation within 1e-6
of the peak pressure (the documented bound 4^-CHEB_NODES ~ 1e-6 of the far contribution, which is itself
smaller than the total); FFT and direct stress evaluation within 1e-9 p_max (rounding of the corner sums);
the surface traction sigma_zz(z -> 0) = -p at cell centres within 1e-5 p_max (the evaluation depth is
1e-6 h, the first correction is O(z/h)).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bem.operator.contact_operator import CHEB_NODES
from bem.reference.hertz import Hertz
from bem.solver.contact import solve_contact
from bem.stress import stress_at_points, stress_on_xz_plane, von_mises
from validation import cases
from validation.checks import Check, Figure, holds
from validation.plotting import save, subplots

SECTION = "Several asperities"
ROW = np.array([[-0.6, 0.0], [0.0, 0.0], [0.6, 0.0]])
C = 5.0
TOL = 1e-8


def loads(mode: cases.Mode, out: Path) -> list[Figure]:
    """Load shares of a symmetric elastic row and of the same row sliding at De = 1; dense vs fast."""
    cells = 16 if mode.quick else 32
    el = solve_contact(cases.elastic(cases.NU), cases.RADIUS, ROW, 3 * cases.LOAD, 0.0, cells=cells, tol=TOL)
    mat = cases.one_term(C)
    V = cases.deborah_velocity(mat, 1.0)
    ve = solve_contact(mat, cases.RADIUS, ROW, 3 * cases.LOAD, V, cells=cells, tol=TOL)
    le, lv = [a.load for a in el.asperities], [a.load for a in ve.asperities]
    checks = [
        Check(
            "elastic row: load symmetry |P1 - P3| / P1",
            le[0],
            le[2],
            abs(le[0] - le[2]) / le[0],
            100 * TOL,
            "100 x solver tolerance",
        ),
        holds(
            "elastic row: outer asperities carry more than the middle one",
            le[0] > le[1] and le[2] > le[1],
            f"loads {', '.join(f'{x:.5f}' for x in le)}",
            "physics: the middle one sits in both neighbours' depressions",
        ),
        Check(
            "force balance, viscoelastic row",
            sum(lv),
            3 * cases.LOAD,
            abs(sum(lv) / (3 * cases.LOAD) - 1),
            100 * TOL,
            "100 x solver tolerance",
        ),
        holds(
            "viscoelastic row (De = 1): the leading asperity carries the most",
            lv[2] == max(lv),
            f"loads {', '.join(f'{x:.5f}' for x in lv)}",
            "physics.md §4",
        ),
    ]
    kw = dict(cells=10, tol=1e-10)
    d = solve_contact(mat, cases.RADIUS, ROW, 3 * cases.LOAD, V, method="dense", **kw)
    f = solve_contact(mat, cases.RADIUS, ROW, 3 * cases.LOAD, V, method="fast", **kw)
    dp = max(float(np.abs(pd.p - pf.p).max()) for pd, pf in zip(d.patches, f.patches, strict=True))
    checks.append(
        Check(
            "dense (paper's method) vs fast solver, viscoelastic row, pressures",
            dp,
            0.0,
            dp / d.max_pressure,
            1e3 * 1e-10,
            "1e3 x solve tolerance 1e-10 (module docstring)",
            unit="p_max",
        )
    )
    checks.append(
        Check(
            "dense vs fast solver, approach",
            f.approach,
            d.approach,
            abs(f.approach / d.approach - 1),
            1e3 * 1e-10,
            "1e3 x solve tolerance 1e-10",
        )
    )
    fig, ax = subplots(1, 1, 5, 3.5)
    w = 0.35
    ax[0, 0].bar(np.arange(3) - w / 2, le, w, label="elastic, V = 0")
    ax[0, 0].bar(np.arange(3) + w / 2, lv, w, label=f"c = {C:g}, De = 1")
    ax[0, 0].set(
        xticks=range(3),
        xticklabels=["trailing (-x)", "middle", "leading (+x)"],
        ylabel="load",
        title=f"load shares, spacing 0.6, {cells} cells",
    )
    ax[0, 0].legend()
    png = save(fig, out, "multi_loads.png")
    table = [
        {"asperity": i, "x": float(ROW[i, 0]), "elastic load": le[i], "viscoelastic load": lv[i]}
        for i in range(3)
    ]
    return [
        Figure(
            "multi_loads",
            "Load sharing in a row of three asperities; dense vs fast",
            SECTION,
            png,
            checks,
            "Loads of a row of three spheres at spacing 0.6 (total load 3 x 0.04).",
            table,
        )
    ]


def long_range(mode: cases.Mode, out: Path) -> list[Figure]:
    """Error of the far-pair (long-range) approximation against exact coupling, for several spacings."""
    mat = cases.one_term(C)
    V = cases.deborah_velocity(mat, 1e-3)
    spacings = (2.0, 4.0) if mode.quick else (1.5, 2.0, 3.0, 4.0, 8.0)
    rows, checks = [], []
    for s in spacings:
        cen = np.array([[-s, 0.0], [0.0, 0.0], [s, 0.25 * s]])
        kw = dict(cells=12, tol=1e-11)
        ap = solve_contact(mat, cases.RADIUS, cen, 3 * cases.LOAD, V, **kw)
        ex = solve_contact(mat, cases.RADIUS, cen, 3 * cases.LOAD, V, long_range=False, **kw)
        err = max(float(np.abs(pa.p - pe.p).max()) for pa, pe in zip(ap.patches, ex.patches, strict=True))
        rows.append(
            {
                "spacing": s,
                "far pairs": ap.far_pairs,
                "max pressure error / p_max": err / ex.max_pressure,
                "approach error": abs(ap.approach / ex.approach - 1),
            }
        )
        if ap.far_pairs:
            checks.append(
                Check(
                    f"long-range error, spacing {s:g} ({ap.far_pairs} far pairs)",
                    err,
                    0.0,
                    err / ex.max_pressure,
                    4.0**-CHEB_NODES,
                    f"documented bound 4^-{CHEB_NODES} (bem.operator.contact_operator)",
                    unit="p_max",
                )
            )
    # Real Deborah numbers: B ahead of A (A in B's wake: coupled exactly by the wake rule although far by
    # distance) and C offset in y, far from both (tests/bem/test_operators.py).
    a = Hertz(cases.LOAD, cases.RADIUS, mat.E_star_long).a
    cen = np.array([[0.0, 0.0], [10.0, 0.0], [5.0, 10.0]]) * a
    for de in (1.0, 10.0):
        Vd = cases.deborah_velocity(mat, de)
        kw = dict(cells=12, tol=1e-11)
        ap = solve_contact(mat, cases.RADIUS, cen, 3 * cases.LOAD, Vd, **kw)
        ex = solve_contact(mat, cases.RADIUS, cen, 3 * cases.LOAD, Vd, long_range=False, **kw)
        err = max(float(np.abs(pa.p - pe.p).max()) for pa, pe in zip(ap.patches, ex.patches, strict=True))
        rows.append({"spacing": f"wake pair + offset, De = {de:g}", "far pairs": ap.far_pairs,
                     "max pressure error / p_max": err / ex.max_pressure,
                     "approach error": abs(ap.approach / ex.approach - 1)})
        checks.append(
            Check(
                f"long-range error at De = {de:g}, wake pair exact ({ap.far_pairs} far pairs)",
                err,
                0.0,
                err / ex.max_pressure if ap.far_pairs else float("inf"),
                4.0**-CHEB_NODES,
                f"documented bound 4^-{CHEB_NODES} (bem.operator.contact_operator); far pairs must exist",
                unit="p_max",
            )
        )
    checks.append(
        holds(
            "the long-range treatment is used at the larger spacings",
            rows[len(spacings) - 1]["far pairs"] > 0,
            f"far pairs {[r['far pairs'] for r in rows[: len(spacings)]]}",
            "switch-over FAR_RATIO (bem.operator.contact_operator)",
        )
    )
    fig, ax = subplots(1, 1, 5, 3.5)
    far = [r for r in rows[: len(spacings)] if r["far pairs"]]
    ax[0, 0].semilogy(
        [r["spacing"] for r in far],
        [max(r["max pressure error / p_max"], 1e-17) for r in far],
        "o-",
        label="max |p_approx - p_exact| / p_max",
    )
    ax[0, 0].axhline(4.0**-CHEB_NODES, color="k", ls=":", label="bound")
    ax[0, 0].set(xlabel="spacing L / r", ylabel="error", title="long-range approximation, c = 5, De = 1e-3")
    ax[0, 0].legend()
    png = save(fig, out, "long_range.png")
    return [
        Figure(
            "long_range",
            "Long-range approximation error",
            SECTION,
            png,
            checks,
            "Three spheres (one offset in y) with exact coupling and with the far-pair approximation; "
            "pairs closer than the switch-over are coupled exactly (no far pairs, zero error). At De = 1 "
            "and 10: one sphere 10 a ahead of another (in its wake, so coupled exactly by the wake rule) and "
            "a third offset by 10 a in y (far from both).",
            rows,
        )
    ]


def stress(mode: cases.Mode, out: Path) -> list[Figure]:
    """Stress field of a viscoelastic row: FFT vs direct, the surface traction, the group against one
    sphere carrying the same load."""
    mat = cases.one_term(C)
    V = cases.deborah_velocity(mat, 1.0)
    cells = 16 if mode.quick else 32
    sol = solve_contact(mat, cases.RADIUS, ROW, 3 * cases.LOAD, V, cells=cells)
    one = solve_contact(mat, cases.RADIUS, cases.ONE, cases.LOAD, V, cells=cells)
    pmax = sol.max_pressure
    a = sol.plan.hertz_long.a
    z = cases.graded_depths(a, 3 * a, 40)
    x = sol.h * np.arange(int(np.floor(-1.0 / sol.h)), int(np.ceil(1.0 / sol.h)) + 1)
    fft = stress_on_xz_plane(sol.patches, cases.NU, x, z)
    X, Z = np.meshgrid(x[::7], z[::5], indexing="ij")
    direct = stress_at_points(
        sol.patches, cases.NU, np.column_stack([X.ravel(), np.zeros(X.size), Z.ravel()])
    ).reshape(*X.shape, 6)
    d_err = float(np.abs(fft[::7, ::5] - direct).max()) / pmax
    patch = sol.patches[1]
    j = int(np.argmin(np.abs(patch.y)))
    xs = patch.x[patch.p[:, j] > 0]
    surf = stress_at_points(
        sol.patches, cases.NU, np.column_stack([xs, np.zeros_like(xs), np.full_like(xs, 1e-6 * sol.h)])
    )
    t_err = float(np.abs(surf[:, 2] + patch.p[patch.p[:, j] > 0, j]).max()) / pmax
    vm = von_mises(fft)
    prof_g, prof_1 = vm.max(axis=0), cases.reduced_profile(one, cases.NU, z)[0]
    checks = [
        Check(
            "FFT line engine vs direct summation",
            d_err,
            0.0,
            d_err,
            1e-9,
            "rounding of the corner sums",
            unit="p_max",
        ),
        Check(
            "surface traction sigma_zz(z -> 0) = -p on the middle contact",
            t_err,
            0.0,
            t_err,
            1e-5,
            "O(z/h) at z = 1e-6 h",
            unit="p_max",
        ),
        holds(
            "the group's reduced stress is asymmetric in x (viscoelastic)",
            float(np.abs(vm - vm[::-1]).max()) > 1e-3 * vm.max(),
            "max |vm(x) - vm(-x)| > 1e-3 max",
            "physics.md §7",
        ),
    ]
    fig, ax = subplots(2, 1, 5.5, 3.8)
    im = ax[0, 0].pcolormesh(x, z, vm.T / mat.E_long, shading="auto")
    fig.colorbar(im, ax=ax[0, 0], label="sigma_p / E_long")
    ax[0, 0].set(ylim=(z[-1], 0), xlabel="x", ylabel="z", title="row of three, c = 5, De = 1")
    ax[0, 1].plot(prof_g / mat.E_long, z, label="row of three (max over x)")
    ax[0, 1].plot(prof_1 / mat.E_long, z, label="one sphere, same load per asperity")
    ax[0, 1].set(ylim=(z[-1], 0), xlabel="sigma~_p", ylabel="z", title="reduced-stress profile")
    ax[0, 1].legend()
    png = save(fig, out, "multi_stress.png")
    text = (
        f"Interaction raises the peak reduced stress of the group to {prof_g.max() / mat.E_long:.4g} E_long "
        f"against {prof_1.max() / mat.E_long:.4g} for one sphere with the same load per asperity."
    )
    return [Figure("multi_stress", "Stress field of a group of asperities", SECTION, png, checks, text)]
