"""Wear kinetics: the exact results of physics.md §6 on the closed-form Hertz reduced-stress profile of the
elastic single sphere (max over x, divided by E_long), and the regimes in m on it and on the BEM profile.

Tolerances: the incubation path, the first-layer thickness and the residual damage are exact in the
event-driven scheme (the depth of the maximum is a grid node), so they are checked to 1e-10 relative
(rounding in the sums of the history); the late-time rate converges to the window integral at second
order in the material cell dz (midpoint rule), checked by its fitted order and by SAFETY x the Richardson
estimate; the regime statements (surface wear only for m <= 2, repeated delaminations for m >= 3, surface
wear from the start for a surface maximum, no steady state without a window for m = 0.3) are properties.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from bem.hertz_stress import hertz_cylindrical
from validation import cases
from validation.checks import Check, Figure, holds, order_check, richardson_check
from validation.plotting import save, subplots
from wear.damage import window_sensitivity
from wear.kinetics import WearParameters, run_kinetics
from wear.profile import DepthProfile

SECTION = "Wear kinetics"
EXACT = 1e-10


def hertz_profile(points: int = 501) -> tuple[np.ndarray, np.ndarray]:
    """Depths (length, uniform to 5a like the kinetics' material grid) and the closed-form Hertz
    sigma~_p = max over x of von Mises / E_long of the single elastic sphere (nu = 0.47)."""
    hz = cases.elastic_bem(cases.NU, 12).hertz
    z = np.linspace(0.0, 5.0 * hz.a, points)
    r = np.linspace(0.0, 3.0 * hz.a, 601)
    R, Z = np.meshgrid(r, z, indexing="ij")
    sr, st, sz, t = np.moveaxis(hertz_cylindrical(R, Z, hz.a, hz.p0, cases.NU), -1, 0)
    vm = np.sqrt(0.5 * ((sr - st) ** 2 + (st - sz) ** 2 + (sz - sr) ** 2) + 3.0 * t**2)
    return z, vm.max(axis=0) / (2.0 * (1.0 + cases.NU))


def bem_profile(mode: cases.Mode, z: np.ndarray) -> np.ndarray:
    """The BEM sigma~_p of the same sphere at the figure resolution, on the depths ``z`` (length)."""
    r = cases.elastic_bem(cases.NU, mode.figure_cells)
    return cases.reduced_profile(r.solution, cases.NU, z)[0] / (2.0 * (1.0 + cases.NU))


def kinetics(mode: cases.Mode, out: Path) -> list[Figure]:
    """Exact incubation, first layer and residual damage; late-rate convergence; the regimes in m."""
    z, s = hertz_profile()
    prof = DepthProfile(z, s)
    zmax, smax = prof.peak()
    checks = []
    q0, m = 0.1, 0.3
    p = WearParameters(m=m, initial_damage=q0, window=2.0, path=2.0 / smax**m, spacing_ratio=1.0)
    res = run_kinetics(z, s, p)
    inc = (1 - q0) / smax**m
    checks.append(
        Check(
            "incubation path S'* = L'(1 - Q0)/max sigma~^m",
            res.incubation_path,
            inc,
            abs(res.incubation_path / inc - 1),
            EXACT,
            "exact in the event-driven scheme",
        )
    )
    checks.append(
        Check(
            "first layer thickness = depth of the maximum",
            res.first_layer_thickness,
            zmax,
            abs(res.first_layer_thickness / zmax - 1),
            EXACT,
            "exact: the maximum is a grid node",
        )
    )
    qstar = q0 + res.incubation_path * prof(res.residual_depth) ** m
    below = res.residual_depth > zmax
    qerr = float(np.abs(res.residual_damage[below] - qstar[below]).max())
    checks.append(
        Check(
            "residual damage Q*(z) = Q0 + N* g dt sigma~(z)^m",
            qerr,
            0.0,
            qerr,
            EXACT,
            "exact history sum",
            unit="absolute",
        )
    )
    # late rate against the window integral under refinement of the material grid: steady surface wear
    # needs a surface maximum (a subsurface one delaminates periodically inside a finite window and the
    # late rate is then an average), here 0.2/(1 + z^2) on 0..5 with W = 1.5, m = 1 (length unit: the
    # decay depth of the profile)
    zs = np.linspace(0.0, 5.0, 501)
    ss = 0.2 / (1.0 + zs**2)
    resolutions = (10, 20, 40) if mode.quick else (10, 20, 40, 80)
    rates, est = [], None
    for n in resolutions:
        r = run_kinetics(zs, ss, WearParameters(m=1.0, window=1.5, path=20.0 / 0.2, resolution=n))
        rates.append(r.steady_rate)
        est = r.steady_rate_estimate
    sizes = [1.0 / n for n in resolutions]
    checks.append(
        order_check(
            "order of the late-rate error against the window integral",
            sizes,
            [abs(x / est - 1) for x in rates],
            2.0,
            "midpoint rule in dz",
        )
    )
    checks.append(
        richardson_check(
            "late rate vs window integral (finest material grid)",
            rates,
            est,
            2.0,
            est,
            "relative",
            f"resolutions {resolutions}",
        )
    )
    # regimes
    runs = {}
    for mm in (1.0, 2.0, 3.0, 5.0):
        runs[mm] = run_kinetics(z, s, WearParameters(m=mm, window=math.inf, path=20.0 / smax**mm))
    for mm in (1.0, 2.0):
        kinds = [e["kind"] for e in runs[mm].events]
        checks.append(
            holds(
                f"m = {mm:g}, W = inf: only surface wear after the first delamination",
                kinds[0] == "delamination" and all(k == "surface" for k in kinds[1:]),
                f"events {kinds[:6]}",
                "physics.md §6 (m <= 2)",
            )
        )
    w2 = run_kinetics(z, s, WearParameters(m=1.0, window=2.0, path=20.0 / smax))
    n_w2 = sum(e["kind"] == "delamination" for e in w2.events)
    sb = bem_profile(mode, z)
    bem_run = run_kinetics(z, sb, WearParameters(m=1.0, window=math.inf, path=20.0 / sb.max()))
    n_bem = sum(e["kind"] == "delamination" for e in bem_run.events)
    for mm in (3.0, 5.0):
        n_del = sum(e["kind"] == "delamination" for e in runs[mm].events)
        checks.append(
            holds(
                f"m = {mm:g}, W = inf: repeated delaminations",
                n_del >= 2,
                f"{n_del} delaminations",
                "physics.md §6 (m >= 3)",
            )
        )
    surf = run_kinetics(zs, ss, WearParameters(m=0.3, path=5.0))
    checks.append(
        holds(
            "surface maximum: surface wear from the start",
            surf.events[0]["kind"] == "surface" and surf.first_layer_thickness == 0.0,
            f"first event {surf.events[0]['kind']}",
            "physics.md §6",
        )
    )
    windows = [0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, math.inf]
    sens = window_sensitivity(z, s, 0.3, 1.0, 1.0, 0.0, windows, 1.0)
    rate_w = [row["steady_rate_estimate"] for row in sens]
    slopes = [row["log_slope"] for row in sens if row["log_slope"] is not None]
    checks.append(
        holds(
            "m = 0.3: the window rate keeps growing with W, no steady state without a window",
            bool(np.all(np.diff(rate_w[:-1]) > 0)) and math.isinf(rate_w[-1]),
            f"rates {', '.join(f'{r:.3g}' for r in rate_w)}",
            "physics.md §6 (m < 1/2)",
        )
    )
    checks.append(
        holds(
            "m = 0.3: d ln rate / d ln W falls toward 1 - 2m = 0.4 from above",
            bool(np.all(np.diff(slopes) < 0)) and slopes[-1] >= 0.4,
            f"slopes {', '.join(f'{x:.3f}' for x in slopes)}",
            "the 1/z^2 tail (physics.md §6)",
        )
    )
    fig, ax = subplots(2, 1, 5.5, 4)
    for mm, r in runs.items():
        ax[0, 0].plot(r.path * smax**mm, r.wear, "-", label=f"m = {mm:g}")
    ax[0, 0].set(xlabel="S' max(sigma~)^m", ylabel="wear h", title="wear curves, Hertz profile, W = inf")
    ax[0, 0].legend()
    fin = [(w, r) for w, r in zip(windows, rate_w, strict=True) if math.isfinite(w)]
    ax[0, 1].loglog([w for w, _ in fin], [r for _, r in fin], "o-", label="m = 0.3 window integral")
    ww = np.array([fin[-3][0], fin[-1][0]])
    ax[0, 1].loglog(ww, fin[-1][1] * (ww / ww[-1]) ** 0.4, "k:", label="slope 1 - 2m = 0.4")
    ax[0, 1].set(xlabel="damage window W", ylabel="steady rate dh/dS'", title="rate depends on the window")
    ax[0, 1].legend()
    png = save(fig, out, "wear_kinetics.png")
    table = [
        {"window W": w, "steady rate estimate": r, "log slope": row["log_slope"]}
        for w, r, row in zip(windows, rate_w, sens, strict=True)
    ]
    text = (
        f"Profile: max sigma~_p = {smax:.4g} at depth {zmax:.4g}. For m < 1/2 the steady rate grows like "
        "W^(1 - 2m) and diverges without a window: the reported steady rate is a function of the scene's "
        f"damage window. With the unbounded window, m = 1 and 2 give one delamination and then surface "
        f"wear only (physics.md §6); with the finite window W = 2, m = 1 gives {n_w2} delaminations over the "
        "same path: the regime statement of physics.md §6 holds for an unbounded window. On the BEM "
        f"profile of the same sphere ({mode.figure_cells} cells) m = 1, W = inf gives {n_bem} "
        "delamination(s): the regime depends on the near-surface part of the profile (depths below one "
        "cell, where the piecewise-constant pressure is not resolved)."
    )
    return [
        Figure(
            "wear_kinetics",
            "Wear kinetics: exact checks and the damage window",
            SECTION,
            png,
            checks,
            text,
            table,
        )
    ]
