"""The paper's Figs. 2-6 reproduced from the presets, literal and Deborah-scaled (lambda x 300), with a
written comparison against each trend the paper states (physics.md §7).

Every case is the preset of that name (``elastowear show-preset NAME``), solved here at
:attr:`validation.cases.Mode.figure_cells` cells across a contact (the presets use 48): contact, the
reduced-stress profile sigma~_p(z) = max over x of sigma_p(x, 0, z) / E_long on depths graded from a/200
to the damage window W, and the wear kinetics with the preset's [wear] parameters.

Checks: physics.md §4's result that with the literal parameters the velocity effect is a few per cent
(at most 5%) on max sigma~_p and on the incubation path, and that in viscoelastic sliding the leading
asperity carries the most. The paper's stated trends are model *results*, not code properties: each is
reported, literal and Deborah-scaled, with the values and whether it holds ("much more" read as more
than 2x), without pass/fail.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bem.solver.contact import solve_contact
from elastowear import catalog as presets
from validation import cases
from validation.checks import Check, Figure, holds
from validation.plotting import save, subplots
from wear.kinetics import WearParameters, WearResult, run_kinetics

SECTION = "The paper's Figs. 2-6"
FIG3 = ("fig3_v0.5", "fig3_v1.25", "fig3_v3.5")
FIG4 = ("fig4_c1", "fig4_c5", "fig4_c20", "fig4_c50")
FIG5 = ("fig5_v0.5", "fig5_v1.25", "fig5_v3")
FIG6 = {
    3.0: ("fig6_v3_c1", "fig6_v3_c5", "fig6_v3_c20", "fig6_v3_c50"),
    10.0: ("fig6_v10_c1", "fig6_v10_c5", "fig6_v10_c20", "fig6_v10_c50"),
}
VARIANTS = {"literal": "", "Deborah-scaled": "_de"}
#: The wear figures add the threshold presets (``..._th``: sigma~_th = 0.5 x the elastic max sigma~_p,
#: W = inf).
WEAR_VARIANTS = {**VARIANTS, "literal, threshold": "_th", "Deborah-scaled, threshold": "_de_th"}
#: "Stabilises": the wear rates over the last two quarters of the path differ by less than this fraction.
STABLE = 0.05
#: "A few per cent": the literal velocity effect on max sigma~_p must stay below this.
FEW_PERCENT = 0.05
#: "Much more": the change c = 1 -> 5 must exceed this multiple of the change 5 -> 50.
MUCH_MORE = 2.0


@dataclass
class Case:
    """One preset solved: its scene, the profile and (if asked) the wear result."""

    name: str
    c: float
    velocity: float
    depth: np.ndarray
    sigma: np.ndarray
    x_of_max: np.ndarray
    mu: float
    deborah: list[float]
    wear: WearResult | None

    @property
    def peak(self) -> tuple[float, float]:
        """(max sigma~_p, its depth)."""
        k = int(np.argmax(self.sigma))
        return float(self.sigma[k]), float(self.depth[k])

    def incubation(self, m: float, spacing_ratio: float) -> float:
        """S'* = L' / max sigma~_p^m (physics.md §6, Q0 = 0)."""
        return spacing_ratio / self.peak[0] ** m


def _name(base: str, variant: str) -> str:
    # c = 1 is elastic: its literal and scaled presets are the same case (with or without the threshold)
    if base.endswith("_c1"):
        return base + ("_th" if variant.endswith("_th") else "")
    return base + variant


def _wear(sc, z: np.ndarray, sig: np.ndarray) -> WearResult:
    """The wear kinetics of scene ``sc`` on the profile ``sig(z)`` (its [wear] keys, resolved window)."""
    p = sc.wear
    return run_kinetics(
        z,
        sig,
        WearParameters(
            g=p.g,
            m=p.m,
            cycle_time=p.cycle_time,
            window=p.window_used(),
            initial_damage=p.initial_damage,
            path=p.path,
            spacing_ratio=sc.asperities.spacing_ratio(),
            resolution=p.resolution,
            threshold=p.threshold,
        ),
    )


@functools.cache
def solve_case(name: str, cells: int, points: int, with_wear: bool, quick_depth: bool) -> Case:
    """Solve preset ``name`` at ``cells`` with ``points`` profile depths down to the damage window (to 5a
    with ``quick_depth``; beyond the last depth the kinetics extend the profile like 1/z^2), and its wear
    kinetics if ``with_wear``. A threshold preset (``..._th``) shares the contact and profile of the preset
    without the suffix (the same mechanical problem; that profile reaches at least 5a, below the damaged
    zone) and runs its own [wear]."""
    sc = presets.load(name)
    if name.endswith("_th"):
        base = solve_case(name[: -len("_th")], cells, points, False, quick_depth)
        wear = _wear(sc, base.depth, base.sigma) if with_wear else None
        return dataclasses.replace(base, name=name, wear=wear)
    mat = sc.material.build()
    sol = solve_contact(
        mat, sc.asperities.radius, sc.asperities.centres(), sc.sliding.load, sc.sliding.velocity, cells=cells
    )
    a = sol.plan.hertz_long.a
    window = sc.wear.window_used()
    deepest = 5 * a if quick_depth or not np.isfinite(window) else max(window, 5 * a)
    z = cases.graded_depths(a, deepest, points)
    sig, xm = cases.reduced_profile(sol, mat.nu, z)
    sig = sig / mat.E_long
    w = _wear(sc, z, sig) if with_wear else None
    return Case(
        name,
        mat.c_eff,
        sc.sliding.velocity,
        z,
        sig,
        xm,
        sol.friction_coefficient,
        mat.deborah(sc.sliding.velocity, a).tolist(),
        w,
    )


def _cases(mode: cases.Mode, names: tuple[str, ...], variant: str, with_wear: bool = False) -> list[Case]:
    points = 40 if mode.quick else 150
    return [solve_case(_name(n, variant), mode.figure_cells, points, with_wear, mode.quick) for n in names]


def _spread(values: list[float]) -> float:
    v = np.asarray(values)
    return float((v.max() - v.min()) / v.mean())


def fig2(mode: cases.Mode, out: Path) -> list[Figure]:
    """Fig. 2: sigma_p / E_long in the XZ plane, literal and Deborah-scaled."""
    from bem.stress import stress_on_xz_plane, von_mises

    fig, ax = subplots(1, 2, 9, 3.2)
    rows = []
    for k, (label, v) in enumerate(VARIANTS.items()):
        sc = presets.load("fig2" + v)
        mat = sc.material.build()
        sol = solve_contact(
            mat, 1.0, sc.asperities.centres(), sc.sliding.load, sc.sliding.velocity, cells=mode.figure_cells
        )
        a = sol.plan.hertz_long.a
        x = sol.h * np.arange(int(np.floor(-1.6 / sol.h)), int(np.ceil(1.6 / sol.h)) + 1, 2)
        z = np.linspace(0.0, 3 * a, 40 if mode.quick else 100)
        vm = von_mises(stress_on_xz_plane(sol.patches, mat.nu, x, z)) / mat.E_long
        im = ax[k, 0].pcolormesh(x, z, vm.T, shading="auto")
        fig.colorbar(im, ax=ax[k, 0], label="sigma_p / E_long")
        for asp in sol.asperities:
            ax[k, 0].plot([asp.x_min, asp.x_max], [0, 0], "w-", lw=3)
        ax[k, 0].set(
            ylim=(z[-1], 0), xlabel="x / r", ylabel="z / r", title=f"Fig. 2 {label}: {sc.title[:48]}"
        )
        i, j = np.unravel_index(int(np.argmax(vm)), vm.shape)
        rows.append(
            {
                "variant": label,
                "mu": sol.friction_coefficient,
                "loads": [a_.load for a_ in sol.asperities],
                "max sigma_p/E_long": float(vm[i, j]),
                "x of max": float(x[i]),
                "depth of max": float(z[j]),
                "Deborah numbers": mat.deborah(sc.sliding.velocity, a).tolist(),
            }
        )
    png = save(fig, out, "paper_fig2.png")
    lit, de = rows
    text = (
        f"Literal: mu = {lit['mu']:.4f}, loads {', '.join(f'{x:.4f}' for x in lit['loads'])} (trailing to "
        f"leading); Deborah-scaled: mu = {de['mu']:.4f}, loads {', '.join(f'{x:.4f}' for x in de['loads'])}. "
        "The paper's figure shows the three stress bulbs under the contacts; with the literal parameters "
        "they are nearly symmetric (Deborah numbers <= 0.25), with the scaled ones the field leans "
        "forward and the leading asperity carries the most."
    )
    checks = [
        holds(
            "Deborah-scaled Fig. 2: the leading asperity carries the most load",
            de["loads"][2] == max(de["loads"]),
            f"loads {de['loads']}",
            "physics.md §4",
        )
    ]
    return [Figure("paper_fig2", "Fig. 2: reduced stress in the XZ plane", SECTION, png, checks, text, rows)]


def fig3_4(mode: cases.Mode, out: Path) -> list[Figure]:
    """Figs. 3-4: sigma~_p(z) by velocity and by c; the stress trends and the literal velocity effect."""
    fig, ax = subplots(2, 2, 4.5, 3.6)
    res: dict[str, dict[str, list[Case]]] = {}
    for k, (label, v) in enumerate(VARIANTS.items()):
        res[label] = {"v": _cases(mode, FIG3, v), "c": _cases(mode, FIG4, v)}
        for cs in res[label]["v"]:
            ax[k, 0].semilogy(cs.sigma, cs.depth, label=f"V' = {cs.velocity:g}")
        for cs in res[label]["c"]:
            ax[k, 1].semilogy(cs.sigma, cs.depth, label=f"c = {cs.c:g}")
        ax[k, 0].set(title=f"Fig. 3 {label} (c = 5)", xlabel="sigma~_p", ylabel="depth z / r")
        ax[k, 1].set(title=f"Fig. 4 {label} (V' = 3)", xlabel="sigma~_p", ylabel="depth z / r")
        for a in ax[k]:
            a.invert_yaxis()
            a.legend(fontsize=7)
    png = save(fig, out, "paper_fig3_4.png")
    table, trends = [], []
    for label in VARIANTS:
        for cs in res[label]["v"] + res[label]["c"]:
            s, d = cs.peak
            table.append(
                {
                    "variant": label,
                    "preset": cs.name,
                    "c": cs.c,
                    "V'": cs.velocity,
                    "mu": cs.mu,
                    "max Deborah": max(cs.deborah) if cs.deborah else 0.0,
                    "max sigma~_p": s,
                    "depth of max": d,
                    "S'* (m = 0.3)": cs.incubation(0.3, 1.0),
                }
            )
        pk_c = [cs.peak for cs in res[label]["c"]]
        pk_v = [cs.peak for cs in res[label]["v"]]
        trends += [
            (
                label,
                "sigma~_p grows with c (V' = 3)",
                bool(np.all(np.diff([p[0] for p in pk_c]) > 0)),
                ", ".join(f"{p[0]:.4g}" for p in pk_c),
            ),
            (
                label,
                "its maximum moves toward the surface with c",
                bool(np.all(np.diff([p[1] for p in pk_c]) < 0)),
                ", ".join(f"{p[1]:.3g}" for p in pk_c),
            ),
            (
                label,
                "higher V gives a shorter incubation (Fig. 3 profiles, m = 0.3)",
                bool(np.all(np.diff([1 / p[0] ** 0.3 for p in pk_v]) < 0)),
                ", ".join(f"{1 / p[0] ** 0.3:.4g}" for p in pk_v),
            ),
            (
                label,
                "lower V gives a thicker first layer (depth of the maximum)",
                bool(np.all(np.diff([p[1] for p in pk_v]) < 0)),
                ", ".join(f"{p[1]:.3g}" for p in pk_v),
            ),
        ]
    lit_v = [cs.peak[0] for cs in res["literal"]["v"]]
    inc = [1 / cs.peak[0] ** 0.3 for cs in res["Deborah-scaled"]["c"]]
    trends += [
        (
            "Deborah-scaled",
            "c = 1 has the longest incubation (Fig. 4 profiles, m = 0.3)",
            inc[0] == max(inc),
            ", ".join(f"{x:.4g}" for x in inc),
        ),
        (
            "Deborah-scaled",
            "c 1 -> 5 changes S'* much more (> 2x) than 5 -> 50",
            abs(inc[0] - inc[1]) > MUCH_MORE * abs(inc[1] - inc[3]),
            f"{abs(inc[0] - inc[1]):.3g} vs {abs(inc[1] - inc[3]):.3g}",
        ),
    ]
    checks = [
        Check(
            "literal: velocity effect on max sigma~_p (spread over V' = 0.5..3.5)",
            _spread(lit_v),
            0.0,
            _spread(lit_v),
            FEW_PERCENT,
            "physics.md §4: 'a few per cent at most'",
        ),
    ]
    text = _trend_text(trends) + (
        f"\n\nResolution: {mode.figure_cells} cells across the long-term contact diameter. At c = 50 "
        "(scaled) the instantaneous contact is about 3.7 times narrower than the long-term one, so its "
        "maximum (near the surface) is resolved by about a quarter of these cells: treat the c = 50 curves "
        "as the least accurate."
    )
    return [
        Figure(
            "paper_fig3_4",
            "Figs. 3-4: reduced-stress profiles by velocity and by c",
            SECTION,
            png,
            checks,
            text,
            table,
        )
    ]


def fig5_6(mode: cases.Mode, out: Path) -> list[Figure]:
    """Figs. 5-6: wear curves by velocity and by c, with the incubation and steady-rate trends, for the
    paper's law with the presets' window (literal and Deborah-scaled) and for the threshold law (``_th``)."""
    fig, ax = subplots(3, len(WEAR_VARIANTS), 4.2, 3.4)
    table, trends, checks = [], [], []
    for k, (label, v) in enumerate(WEAR_VARIANTS.items()):
        f5 = _cases(mode, FIG5, v, with_wear=True)
        stable = [_stabilises(cs.wear) for cs in f5]
        for cs in f5:
            ax[k, 0].plot(cs.wear.path, cs.wear.wear, label=f"V' = {cs.velocity:g}")
        ax[k, 0].set(title=f"Fig. 5 {label} (c = 5)", xlabel="S'", ylabel="wear h / r")
        inc5 = [cs.wear.incubation_path for cs in f5]
        lay5 = [cs.wear.first_layer_thickness for cs in f5]
        trends += [
            (
                label,
                "higher V gives a shorter incubation (Fig. 5)",
                bool(np.all(np.diff(inc5) < 0)),
                ", ".join(f"{x:.4g}" for x in inc5),
            ),
            (
                label,
                "lower V gives a thicker first layer (Fig. 5)",
                bool(np.all(np.diff(lay5) < 0)),
                ", ".join(f"{x:.3g}" for x in lay5),
            ),
        ]
        for j, (vel, names) in enumerate(FIG6.items(), start=1):
            f6 = _cases(mode, names, v, with_wear=True)
            for cs in f6:
                ax[k, j].plot(cs.wear.path, cs.wear.wear, label=f"c = {cs.c:g}")
            ax[k, j].set(title=f"Fig. 6 {label} (V' = {vel:g})", xlabel="S'", ylabel="wear h / r")
            inc = [cs.wear.incubation_path for cs in f6]
            rate = [cs.wear.steady_rate_estimate for cs in f6]
            stable += [_stabilises(cs.wear) for cs in f6]
            longest = inc[0] == max(inc) and rate[0] == min(rate)
            trends += [
                (
                    label,
                    f"c = 1 has the longest incubation and lowest steady rate (V' = {vel:g})",
                    longest,
                    "S'* "
                    + ", ".join(f"{x:.4g}" for x in inc)
                    + "; rate "
                    + ", ".join(f"{x:.3g}" for x in rate),
                ),
                (
                    label,
                    f"c 1 -> 5 changes much more than 5 -> 50 (S'*, V' = {vel:g})",
                    abs(inc[0] - inc[1]) > MUCH_MORE * abs(inc[1] - inc[3]),
                    f"{abs(inc[0] - inc[1]):.3g} vs {abs(inc[1] - inc[3]):.3g}",
                ),
            ]
            table += [
                {
                    "variant": label,
                    "preset": cs.name,
                    "c": cs.c,
                    "V'": cs.velocity,
                    "incubation S'*": cs.wear.incubation_path,
                    "first layer": cs.wear.first_layer_thickness,
                    "late rate": cs.wear.steady_rate,
                    "window rate": cs.wear.steady_rate_estimate,
                    "last two quarter rates": [round(x, 4) for x in _quarters(cs.wear)[-2:]],
                }
                for cs in f6
            ]
        trends.append(
            (
                label,
                f"after incubation the rate stabilises (last two quarter rates within {100 * STABLE:g} %)",
                all(ok for ok, _ in stable),
                f"{sum(ok for ok, _ in stable)} of {len(stable)} cases; worst change "
                f"{max(d for _, d in stable):.3g}",
            )
        )
        if label == "literal":
            checks.append(
                Check(
                    "literal: velocity effect on the incubation path (spread over V' = 0.5..3)",
                    _spread(inc5),
                    0.0,
                    _spread(inc5),
                    FEW_PERCENT,
                    "physics.md §4: 'a few per cent at most'",
                )
            )
        for a in ax[k]:
            a.legend(fontsize=7)
    png = save(fig, out, "paper_fig5_6.png")
    text = _trend_text(trends) + (
        "\n\nWear with the presets' m = 0.3: the paper's law with the damage window W = 2 (literal and "
        "Deborah-scaled rows; for m < 1/2 its steady rate depends on W and its curves stall at h = W and 2W, "
        "the flat steps at h = 2 and 4 above: artefacts of the hard window, see 'Wear laws') and the "
        "threshold law of the `_th` presets (sigma~_th = 0.5 x the elastic case's max "
        "sigma~_p = 0.0447, W = inf). 'Window rate' is the integral estimate of the steady rate, 'late rate' "
        "the measured secant over the last quarter; a trend that does not hold is a finding of the model, "
        "not tuned away."
    )
    return [
        Figure(
            "paper_fig5_6", "Figs. 5-6: wear curves by velocity and by c", SECTION, png, checks, text, table
        )
    ]


def _quarters(w: WearResult) -> list[float]:
    """Mean wear rate over each quarter of the path (phase-matched secants, NaN without two failures)."""
    q = np.linspace(0.0, float(w.path[-1]), 5)
    return [w.rate_between(a, b) for a, b in zip(q[:-1], q[1:], strict=True)]


def _stabilises(w: WearResult) -> tuple[bool, float]:
    """(whether the last two quarter rates differ by less than ``STABLE``, their relative change)."""
    q3, q4 = _quarters(w)[-2:]
    change = abs(q4 - q3) / q4 if np.isfinite(q3) and np.isfinite(q4) and q4 > 0 else np.inf
    return bool(change < STABLE), float(change)


def _trend_text(trends: list[tuple[str, str, bool, str]]) -> str:
    lines = ["| parameters | stated trend | holds? | values |", "|---|---|---|---|"]
    lines += [f"| {p} | {t} | {'yes' if ok else 'no'} | {v} |" for p, t, ok, v in trends]
    return "\n".join(lines)
