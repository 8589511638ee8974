"""Viscoelastic single sphere: the two elastic limits, the two friction asymptotes, mu against the Deborah
number for c = 3, 5, 10 (one retardation time, G_long = 1, physics.md §4).

Tolerances:

* limits: the solve at De = 1e-6 (1e6) is compared with the elastic solve on the same lattice with the
  long-term (instantaneous) modulus; they differ by the first viscoelastic term, of relative size at most
  ``sum kappa_j De`` (slow) and ``sum kappa_j ln(De)/De`` (fast), plus the solver tolerance 1e-8;
* asymptotes: the finest-grid friction against the first-order formula, within SAFETY x the Richardson
  estimate (order 1, edge-dominated) of the friction itself plus the first neglected term of the expansion,
  ``sum kappa_j De`` (low speed) or ``sum kappa_j / De`` (high speed) relative;
* mu(De): one maximum, at 0.1 < De < 10 (physics.md §4), the approach falling monotonically, and both ends
  no larger than twice their first-order asymptotes (which are themselves below 1/20 of the maximum): the
  factor 2 covers the coarse-grid friction error measured in the asymptote figure (< 30% at 12 cells).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bem.material.viscoelastic import Material
from bem.reference.hertz import Hertz
from bem.solver.contact import ACCEPTANCE, solve_contact
from validation import cases
from validation.checks import SAFETY, Check, Figure, holds, richardson_estimate, trend_check, turning_points
from validation.plotting import save, subplots

SECTION = "Viscoelastic limits and friction"
C_LIMITS = 5.0
SLOW, FAST = 1e-6, 1e6
LOW_DE, HIGH_DE = 1e-3, 2e3
SOLVER_TOL = 1e-8


def limits(mode: cases.Mode, out: Path) -> list[Figure]:
    """Slow and fast limits against elastic solves on the same lattice and against Hertz."""
    mat = cases.one_term(C_LIMITS)
    cells = mode.bem_cells[-1]
    kappa = float(mat.kappa.sum())
    checks, table = [], []
    for de, E, name, modulus, bound in (
        (SLOW, mat.E_long, "slow", "long-term", kappa * SLOW),
        (FAST, mat.E, "fast", "instantaneous", kappa * np.log(FAST) / FAST),
    ):
        sol = cases.viscoelastic_one(C_LIMITS, de, cells)
        el = Material(E=E, nu=cases.NU)
        # same lattice: h is set from the radius the plan expected (a_ref), so rescale cells by a_E / a_ref
        hz = Hertz(cases.LOAD, cases.RADIUS, el.E_star)
        ref = solve_contact(
            el, cases.RADIUS, cases.ONE, cases.LOAD, 0.0, cells=cells * hz.a / sol.plan.a_ref
        )
        tol = bound + 10 * SOLVER_TOL
        basis = (
            f"first viscoelastic term {'sum kappa De' if name == 'slow' else 'sum kappa ln(De)/De'} "
            f"= {bound:.1e} plus 10 x solver tolerance"
        )
        for q, v, r in (
            ("approach", sol.approach, ref.approach),
            ("max pressure", sol.max_pressure, ref.max_pressure),
        ):
            checks.append(
                Check(
                    f"{name} limit (De = {de:g}) {q} vs elastic, {modulus} modulus",
                    v,
                    r,
                    abs(v / r - 1),
                    tol,
                    basis,
                )
            )
        checks.append(
            Check(
                f"{name} limit friction coefficient",
                sol.friction_coefficient,
                0.0,
                abs(sol.friction_coefficient),
                tol,
                basis,
                unit="absolute",
            )
        )
        table.append(
            {
                "limit": name,
                "De": de,
                "approach": sol.approach,
                "elastic approach": ref.approach,
                "Hertz approach": hz.approach,
                "max pressure": sol.max_pressure,
                "Hertz p0": hz.p0,
                "mu": sol.friction_coefficient,
            }
        )
    text = (
        f"c = {C_LIMITS:g}, one retardation time, {cells} cells across the long-term contact. The "
        "slow limit is the elastic contact with the long-term modulus and the fast limit the one with the "
        "instantaneous modulus, both to the size of the first viscoelastic correction; the elastic solves "
        "themselves are validated against Hertz in the first section."
    )
    return [
        Figure(
            "limits",
            "Slow and fast limits equal elastic contact with E_long and E",
            SECTION,
            None,
            checks,
            text,
            table,
        )
    ]


def asymptotes(mode: cases.Mode, out: Path) -> list[Figure]:
    """Low- and high-speed friction against the first-order formulas, under refinement."""
    mat = cases.one_term(C_LIMITS)
    kappa = float(mat.kappa.sum())
    cells = list(mode.bem_cells)
    fig, ax = subplots(1, 1, 6, 4)
    checks, table = [], []
    for de, fn, label, expansion in (
        (LOW_DE, cases.low_speed_mu, "low speed", kappa * LOW_DE),
        (HIGH_DE, cases.high_speed_mu, "high speed", kappa / HIGH_DE),
    ):
        asym = fn(mat, cases.deborah_velocity(mat, de))
        mu = [cases.viscoelastic_one(C_LIMITS, de, c).friction_coefficient for c in cells]
        est = SAFETY * richardson_estimate(mu, 1.0) / asym + expansion
        checks.append(
            Check(
                f"{label} friction (De = {de:g}, {cells[-1]} cells) vs first-order asymptote",
                mu[-1],
                asym,
                abs(mu[-1] / asym - 1),
                est,
                f"{SAFETY:g} x Richardson estimate of mu (order 1, {cells[0]}..{cells[-1]} cells) + "
                f"first neglected term {expansion:.1e}",
            )
        )
        checks.append(
            trend_check(
                f"{label} friction error falls under refinement",
                np.abs(np.array(mu) / asym - 1),
                -1,
                expansion + ACCEPTANCE * 1e-8,
                "errors " + ", ".join(f"{abs(m / asym - 1):.3g}" for m in mu),
                "monotone convergence toward the asymptote; noise: the first neglected term of the "
                "asymptote plus the solve's acceptance (100 x its tolerance 1e-8)",
            )
        )
        ax[0, 0].loglog(
            [2.0 / c for c in cells], [abs(m / asym - 1) for m in mu], "o-", label=f"{label}, De = {de:g}"
        )
        table += [
            {"regime": label, "cells": c, "mu": m, "asymptote": asym, "relative error": m / asym - 1}
            for c, m in zip(cells, mu, strict=True)
        ]
    ax[0, 0].set(
        xlabel="h / a_long",
        ylabel="|mu / asymptote - 1|",
        title=f"friction asymptotes, c = {C_LIMITS:g}, one term",
    )
    ax[0, 0].legend()
    png = save(fig, out, "friction_asymptotes.png")
    text = (
        "Low speed: mu ~ (V/(c_eff R)) sum k_j lambda_j^2, high speed: mu ~ (4/5) a0^2 sum k_j/(R V) "
        "(physics.md §4). The low-speed value comes from the contact edge and converges about O(h)."
    )
    return [
        Figure(
            "friction_asymptotes",
            "Friction asymptotes approached under refinement",
            SECTION,
            png,
            checks,
            text,
            table,
        )
    ]


def mu_deborah(mode: cases.Mode, out: Path) -> list[Figure]:
    """mu against De for c = 3, 5, 10: one maximum, vanishing at both ends."""
    deb = np.logspace(-3, 3, 13 if mode.quick else 25)
    cells = 16 if mode.quick else 32
    fig, ax = subplots(2, 1, 5.5, 4)
    checks, table = [], []
    for c in (3.0, 5.0, 10.0):
        mat = cases.one_term(c)
        sols = [cases.viscoelastic_one(c, d, cells) for d in deb]
        mu = np.array([s.friction_coefficient for s in sols])
        D = np.array([s.approach for s in sols])
        k = int(np.argmax(mu))
        # Noise: the solve's acceptance, 100 tol relative (solve_contact), of the largest value.
        accept = ACCEPTANCE * max(s.tol for s in sols)
        turns = turning_points(mu, accept * float(np.max(np.abs(mu))))
        checks.append(
            holds(
                f"c = {c:g}: mu has one maximum",
                turns == 1 and 0 < k < len(mu) - 1,
                f"{turns} change(s) of direction, max {mu[k]:.4g} at De = {deb[k]:.3g}",
                f"physics.md §4: a single maximum; steps within the solve's acceptance {accept:.0e} x max mu "
                "count as flat",
            )
        )
        checks.append(
            holds(
                f"c = {c:g}: the maximum lies at 0.1 < De < 10",
                0.1 < deb[k] < 10.0,
                f"De = {deb[k]:.3g}",
                "physics.md §4: near De = 1 for one term",
            )
        )
        lo = cases.low_speed_mu(mat, cases.deborah_velocity(mat, deb[0]))
        hi = cases.high_speed_mu(mat, cases.deborah_velocity(mat, deb[-1]))
        checks.append(
            holds(
                f"c = {c:g}: mu vanishes at both ends",
                mu[0] <= 2 * lo and mu[-1] <= 2 * hi,
                f"mu(De={deb[0]:g}) = {mu[0]:.3g} (asymptote {lo:.3g}), mu(De={deb[-1]:g}) = "
                f"{mu[-1]:.3g} (asymptote {hi:.3g}), max {mu[k]:.3g}",
                "each end within 2 x its first-order asymptote (module docstring)",
            )
        )
        checks.append(
            trend_check(
                f"c = {c:g}: approach falls monotonically with De",
                D,
                -1,
                accept * float(np.max(D)),
                f"D from {D[0]:.5g} to {D[-1]:.5g}",
                f"physics.md §4; noise: the solve's acceptance {accept:.0e} x D (flat on the long-term and "
                "instantaneous plateaus)",
            )
        )
        s = sols[k]
        i, _ = np.unravel_index(np.argmax(s.patches[0].p), s.patches[0].p.shape)
        checks.append(
            holds(
                f"c = {c:g}: pressure peak on the leading side (+x) at the maximum",
                s.patches[0].x[i] > 0,
                f"peak at x = {s.patches[0].x[i]:.4g}",
                "physics.md §4",
            )
        )
        ax[0, 0].semilogx(deb, mu, "o-", ms=3, label=f"c = {c:g}")
        ax[0, 1].semilogx(deb, D, "o-", ms=3, label=f"c = {c:g}")
        table.append(
            {"c": c, "max mu": mu[k], "De at max": deb[k], "mu at De min": mu[0], "mu at De max": mu[-1]}
        )
    ax[0, 0].set(xlabel="De = V lambda / a_long", ylabel="mu", title=f"friction, {cells} cells")
    ax[0, 1].set(xlabel="De", ylabel="approach D", title="approach: long-term -> instantaneous")
    for a in ax[0]:
        a.legend()
    png = save(fig, out, "mu_deborah.png")
    text = (
        "One retardation time (lambda = 1), G_long = 1, the single-sphere load. mu rises from 0, has one "
        "maximum near De = 1 and falls back; the maximum grows with c."
    )
    return [
        Figure(
            "mu_deborah",
            "Friction against Deborah number, c = 3, 5, 10",
            SECTION,
            png,
            checks,
            text,
            table,
            {"deborah": deb},
        )
    ]
