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

from bem.reference.hertz_stress import hertz_cylindrical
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


LAWS_SECTION = "Wear laws: paper, windowed, threshold"
#: Threshold of the threshold law in the comparison, as a fraction of max sigma~_p.
LAW_THRESHOLD_FRACTION = 0.5
#: Windows of the windowed law (length, the profile's unit r).
LAW_WINDOWS = (1.0, 2.0, 4.0)
#: Half-width of the band around a wear depth used to measure how long the curve dwells there (in W).
DWELL_BAND = 0.05


def _quarter_rates(r, path: float, parts: int = 4) -> list[float]:
    """Mean wear rate over each of ``parts`` equal parts of the path (phase-matched secants)."""
    q = np.linspace(0.0, path, parts + 1)
    return [r.rate_between(a, b) for a, b in zip(q[:-1], q[1:], strict=True)]


def _dwell(r, path: float, level: float, band: float) -> float:
    """Path spent with the wear depth within ``band`` of ``level`` (S' units), from the wear curve."""
    s = np.linspace(0.0, path, 40001)
    return float(np.mean(np.abs(np.interp(s, r.path, r.wear) - level) <= band) * path)


def laws(mode: cases.Mode, out: Path) -> list[Figure]:
    """The paper's law (no threshold, unbounded window), the windowed law (no threshold, W = 1, 2, 4) and the
    threshold law (sigma~_th = LAW_THRESHOLD_FRACTION x max sigma~_p, unbounded window) on the closed-form
    Hertz profile, m = 0.3, Q0 = 0, L' = 1, to 12 incubation paths: curves, rates over the quarters of the
    path, late rates against the window integrals, W-sensitivity, and the windowed law's plateaus."""
    z, s = hertz_profile()
    prof = DepthProfile(z, s)
    zmax, smax = prof.peak()
    m, th = 0.3, LAW_THRESHOLD_FRACTION * smax
    zeta_th = prof.damaged_depth(th)
    path = 12.0 / smax**m
    runs = {"paper (W = inf)": run_kinetics(z, s, WearParameters(m=m, window=math.inf, path=path))}
    for w in LAW_WINDOWS:
        runs[f"windowed W = {w:g}"] = run_kinetics(z, s, WearParameters(m=m, window=w, path=path))
    th_windows = (0.5 * zeta_th, 2.0 * zeta_th, math.inf)
    th_runs = {
        w: run_kinetics(z, s, WearParameters(m=m, window=w, threshold=th, path=path)) for w in th_windows
    }
    runs["threshold (W = inf)"] = th_runs[math.inf]
    checks, table = [], []
    for name, r in runs.items():
        q = _quarter_rates(r, path)
        row = {
            "law": name,
            "S'*": r.incubation_path,
            "first layer": r.first_layer_thickness,
            "delaminations": sum(e["kind"] == "delamination" for e in r.events),
            "h at the end": float(r.wear[-1]),
            "late rate": r.steady_rate,
            "window integral": r.steady_rate_estimate,
            "late / integral - 1": (
                r.steady_rate / r.steady_rate_estimate - 1.0
                if math.isfinite(r.steady_rate_estimate)
                else None
            ),
            "quarter rates": [round(x, 4) for x in q],
        }
        if name.startswith("windowed"):
            w = float(name.split("=")[1])
            dw = [_dwell(r, path, k * w / 2.0, DWELL_BAND * w) for k in (1, 2, 3, 4)]
            row["dwell at W/2, W, 3W/2, 2W"] = [round(x, 3) for x in dw]
            checks.append(
                holds(
                    f"{name}: the curve stalls at h = W (plateau)",
                    dw[1] > max(dw[0], dw[2]),
                    f"path spent within {DWELL_BAND:g} W of W/2, W, 3W/2, 2W: "
                    + ", ".join(f"{x:.3f}" for x in dw),
                    "physics.md §6, 'What a hard window does'",
                )
            )
        table.append(row)
    thr = runs["threshold (W = inf)"]
    n_thr = table[-1]["delaminations"]
    s_star = 1.0 / (smax - th) ** m
    checks.append(
        Check(
            "threshold law: S'* = L'(1 - Q0)/(max sigma~ - sigma~_th)^m",
            thr.incubation_path,
            s_star,
            abs(thr.incubation_path / s_star - 1.0),
            EXACT,
            "exact in the event-driven scheme",
        )
    )
    diff = float(np.abs(th_runs[2.0 * zeta_th].wear - thr.wear).max())
    checks.append(
        Check(
            "threshold law: curve with W = 2 zeta_th vs W = inf",
            diff,
            0.0,
            diff,
            0.0,
            "identical: no damage below the damaged zone, whatever W",
            unit="absolute",
        )
    )
    short = th_runs[0.5 * zeta_th].steady_rate_estimate / thr.steady_rate_estimate
    q_th, q_paper = _quarter_rates(thr, path), _quarter_rates(runs["paper (W = inf)"], path)
    checks.append(
        holds(
            "threshold law, m = 0.3: a steady state (last two quarter rates within 1 %)",
            abs(q_th[-1] - q_th[-2]) < 0.01 * q_th[-1],
            "quarter rates " + ", ".join(f"{x:.4g}" for x in q_th),
            "physics.md §6, 'Fatigue threshold'",
        )
    )
    checks.append(
        holds(
            "paper law, m = 0.3, W = inf: no steady state (each quarter rate > 1.2 x the previous)",
            all(b > 1.2 * a for a, b in zip(q_paper[1:-1], q_paper[2:], strict=True)),
            "quarter rates " + ", ".join(f"{x:.4g}" for x in q_paper),
            "physics.md §6",
        )
    )
    windows = [0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, math.inf]
    sens_paper = window_sensitivity(z, s, m, 1.0, 1.0, 0.0, windows, 1.0)
    sens_th = window_sensitivity(z, s, m, 1.0, 1.0, 0.0, windows, 1.0, th)
    fig, ax = subplots(2, 2, 5.5, 4)
    a0, a1, a2, a3 = ax[0, 0], ax[0, 1], ax[1, 0], ax[1, 1]
    for name in ("paper (W = inf)", "windowed W = 2", "threshold (W = inf)"):
        a0.plot(runs[name].path, runs[name].wear, label=name)
    a0.set(
        xlabel="S'",
        ylabel="wear h / r",
        ylim=(0, 1.3 * runs["windowed W = 2"].wear[-1]),
        title=f"three laws, Hertz profile, m = {m:g}",
    )
    a0.legend(fontsize=7)
    for k, w in enumerate(LAW_WINDOWS):
        r = runs[f"windowed W = {w:g}"]
        a1.plot(r.path, r.wear, color=f"C{k}", label=f"W = {w:g}")
        for j in range(1, int(r.wear[-1] / w) + 1):
            a1.axhline(j * w, color=f"C{k}", lw=0.6, ls=":")
    a1.set(xlabel="S'", ylabel="wear h / r", title="windowed law: plateaus at h = W, 2W (dotted)")
    a1.legend(fontsize=7)
    centres = (np.arange(4) + 0.5) * path / 4
    for name, r in runs.items():
        if name in ("paper (W = inf)", "windowed W = 2", "threshold (W = inf)"):
            a2.semilogy(centres, _quarter_rates(r, path), "o-", label=name)
    a2.set(
        xlabel="S' (centre of the quarter)", ylabel="mean dh/dS' over the quarter", title="rate by quarter"
    )
    a2.legend(fontsize=7)
    fin = [
        (w, p["steady_rate_estimate"], t["steady_rate_estimate"])
        for w, p, t in zip(windows, sens_paper, sens_th, strict=True)
        if math.isfinite(w)
    ]
    a3.loglog([f[0] for f in fin], [f[1] for f in fin], "o-", label="no threshold")
    a3.loglog(
        [f[0] for f in fin], [f[2] for f in fin], "s-", label=f"threshold {LAW_THRESHOLD_FRACTION:g} max"
    )
    a3.axvline(zeta_th, color="k", lw=0.6, ls=":")
    a3.set(xlabel="damage window W", ylabel="window integral dh/dS'", title="W-sensitivity (dotted: zeta_th)")
    a3.legend(fontsize=7)
    png = save(fig, out, "wear_laws.png")
    sens_table = [
        {
            "window W": w,
            "rate, no threshold": p["steady_rate_estimate"],
            "log slope, no threshold": p["log_slope"],
            "rate, threshold": t["steady_rate_estimate"],
            "log slope, threshold": t["log_slope"],
        }
        for w, p, t in zip(windows, sens_paper, sens_th, strict=True)
    ]
    w2 = table[2]
    dw2 = ", ".join(f"{x:.3g}" for x in w2["dwell at W/2, W, 3W/2, 2W"])
    excess = 100 * (thr.steady_rate / thr.steady_rate_estimate - 1)
    text = (
        f"Profile: closed-form Hertz sigma~_p of the single elastic sphere (max {smax:.4g} at depth "
        f"{zmax:.4g}); m = {m:g}; threshold law sigma~_th = {LAW_THRESHOLD_FRACTION:g} x max = {th:.4g}, "
        f"damaged zone to zeta_th = {zeta_th:.4g}; path 12 S'* of the paper's law.\n\n"
        "* **Paper's law, unbounded window**: after the first delamination the wear accelerates "
        f"(quarter rates {', '.join(f'{x:.3g}' for x in q_paper)}); no steady state (physics.md §6).\n"
        "* **Windowed law** (no threshold, hard window W): before the first delamination material deeper "
        "than W received no damage, and with m = 0.3 the damage left above W is nearly critical (sigma~^m "
        "falls slowly), so the front runs fast to the original W and stalls on undamaged material: the "
        f"curves dwell at h = W (for W = 2 the path spent within 5 % of W/2, W, 3W/2, 2W is {dw2}), a "
        "weaker stall at 2W, and then a late rate equal to the window integral, which grows like "
        "W^(1 - 2m): these are artefacts of W, not physics (physics.md §6).\n"
        "* **Threshold law**: the damaged zone is the depth range where sigma~_p > sigma~_th; the rate is "
        "the same for every W that covers it (the W = 2 zeta_th and W = inf curves are identical; a window "
        f"of zeta_th/2 cuts the integral to {short:.3f} of it), and the quarter rates settle "
        f"({', '.join(f'{x:.4g}' for x in q_th)}). With this subsurface maximum the steady regime is a "
        f"train of thin delaminations ({n_thr} over the path), not surface wear, so the late rate exceeds "
        f"the window integral by {excess:.2g} % (the integral is the surface-wear rate; material that "
        "delaminates leaves before it has accumulated the whole integral)."
    )
    sens_text = (
        "Window integral dh/dS' = int_0^W (sigma~_p - sigma~_th)_+^m dzeta / (L'(1 - Q0)) against W, same "
        "profile: without a threshold the log slope falls toward 1 - 2m = 0.4 and the rate diverges for "
        f"W = inf; with the threshold it is constant (slope 0) once W >= zeta_th = {zeta_th:.4g}."
    )
    return [
        Figure("wear_laws", "Paper, windowed and threshold laws", LAWS_SECTION, png, checks, text, table),
        Figure(
            "wear_laws_windows", "W-sensitivity of each law", LAWS_SECTION, None, [], sens_text, sens_table
        ),
    ]
