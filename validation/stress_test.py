"""Numerical stress test: the edges of the parameter space, each case with its expected end.

Every case has an expected outcome (:data:`EXPECT`, default "converged"): either converged -- finite
outputs, complementarity and force balance verified here independently of the solver -- or a *named*
error (exception class and a message pattern); any other end, including a different error, is a failure.
Never a hang (each case runs under a wall-clock alarm of :data:`TIMEOUT` s) and never NaN/inf. Monotone
physics per family: the approach grows with the load; mu vanishes at both velocity ends (below 1/10 of
its value at De = 1).

Independent re-check (:func:`verify`): the gaps are recomputed by direct summation over the lattice offsets
of the pointwise kernel :func:`bem.operator.influence.influence_at` (adaptive quadrature, not the cached
influence
table, no FFT, no Chebyshev far field) whenever targets x loaded cells <= :data:`DIRECT_LIMIT`; larger
cases fall back to a freshly built operator.

Tolerances: p >= 0 exactly; penetration and |p g| within 1e-6 (relative to D and p_mean D: 100 x the solver
tolerance 1e-8, the solver's own acceptance level); force balance 1e-6 relative (likewise). The solver's
operator and the direct sum differ by the kernel quadratures (~1e-10 relative) and the far-field
approximation (4^-10 of the far part), both far below that.
"""

from __future__ import annotations

import math
import re
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bem.material.viscoelastic import Material
from bem.operator.contact_operator import ContactOperator
from bem.operator.influence import influence_at
from bem.reference.hertz import Hertz
from bem.solver.contact import ACCEPTANCE, ContactError, ContactSolution, solve_contact
from validation import cases
from validation.checks import Check, Figure, holds, trend_check
from wear.kinetics import WearParameters, run_kinetics

SECTION = "Numerical stress test"
#: Wall-clock limit per case (s): a case that runs longer counts as a hang.
TIMEOUT = 120.0
#: Solver tolerance and the verification tolerance derived from it.
TOL = 1e-8
VERIFY = ACCEPTANCE * TOL
#: Largest (candidate cells x loaded cells) for which :func:`verify` sums the pointwise kernel directly.
DIRECT_LIMIT = 40_000_000


class CaseTimeout(Exception):
    """A case exceeded :data:`TIMEOUT`."""


@dataclass
class Outcome:
    """Result of one case: ``status`` is "converged", "clear error" or "FAIL"; ``error`` names the exception
    class of a "clear error"."""

    name: str
    params: dict[str, Any]
    status: str
    seconds: float
    message: str = ""
    figures: dict[str, float] = field(default_factory=dict)
    error: str = ""

    def row(self) -> dict[str, Any]:
        return {
            "case": self.name,
            **{k: v for k, v in self.params.items()},
            "status": self.status + (f" ({self.error})" if self.error else ""),
            "time (s)": self.seconds,
            "detail": self.message[:160],
            **{k: v for k, v in self.figures.items()},
        }


def _alarm(_signum: int, _frame: object) -> None:
    raise CaseTimeout(f"no result within {TIMEOUT:g} s")


def run_case(name: str, params: dict[str, Any], fn: Callable[[], dict[str, float]]) -> Outcome:
    """Run ``fn`` under the alarm; classify its end."""
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, TIMEOUT)
    t0 = time.perf_counter()
    error = ""
    try:
        figs = fn()
        bad = [k for k, v in figs.items() if not math.isfinite(v)]
        status, msg = ("FAIL", f"non-finite output {bad}") if bad else ("converged", "")
    except CaseTimeout as exc:
        status, msg, figs = "FAIL", f"hang: {exc}", {}
    except (ContactError, ValueError) as exc:
        text = str(exc)
        status, msg, figs = ("clear error", text, {}) if text else ("FAIL", "error without a message", {})
        error = type(exc).__name__
    except Exception as exc:  # noqa: BLE001 -- any other exception is a failure of the stress test
        status, msg, figs = "FAIL", f"{type(exc).__name__}: {exc}", {}
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, old)
    return Outcome(name, params, status, time.perf_counter() - t0, msg, figs, error)


@dataclass(frozen=True)
class Expect:
    """Expected end of a case: ``error`` ``None`` = converged (verified), else the exception class name and
    a regular expression its message must match (a different error, or a converged run, is a failure)."""

    error: str | None = None
    pattern: str = ""

    def met(self, o: Outcome) -> bool:
        if self.error is None:
            return o.status == "converged"
        named = o.status == "clear error" and o.error == self.error
        return named and re.search(self.pattern, o.message) is not None

    def describe(self) -> str:
        return "converged" if self.error is None else f"{self.error} matching {self.pattern!r}"


CONVERGED = Expect()
#: Cases whose expected end is a named error (all others must converge). Flip an entry here when the
#: behaviour is meant to change (e.g. a class of scenes the planner refuses becoming solvable).
EXPECT: dict[str, Expect] = {
    # Merged contacts are solved (no planner refusal); a contact beyond its sphere radius is refused (the
    # half-space model does not hold there). Three merging contacts at c = 1000 need the long-restart phase
    # of bem.solver.active_set.FastSystem, where GMRES(30) stagnates.
    "contact beyond the sphere radius (clear error)": Expect("ValueError", "sphere radius"),
    "below the coarsest mesh (3 cells across)": Expect("ValueError", r"cells = 3"),
}


def expected(name: str) -> Expect:
    """The expected outcome of case ``name`` (default: converged)."""
    return EXPECT.get(name, CONVERGED)


def direct_displacements(
    material: Material, velocity: float, sol: ContactSolution
) -> list[np.ndarray] | None:
    """Surface displacements of every candidate region (length) by direct summation of the pointwise
    kernel :func:`bem.operator.influence.influence_at` over the lattice offsets between all candidate cells
    and all
    loaded cells; independent of the cached influence tables, the FFT and the far-field approximation.
    ``None`` when the case exceeds :data:`DIRECT_LIMIT`."""
    h, regions = sol.h, sol.plan.regions
    ti = np.concatenate([np.repeat(r.i0 + np.arange(r.nx), r.ny) for r in regions])
    tj = np.concatenate([np.tile(r.j0 + np.arange(r.ny), r.nx) for r in regions])
    p = np.concatenate([pt.p.ravel() for pt in sol.patches])
    src = np.flatnonzero(p != 0.0)
    if len(ti) * len(src) > DIRECT_LIMIT:
        return None
    si, sj, ps = ti[src], tj[src], p[src]
    mx, my = int(ti.max() - ti.min()), int(tj.max() - tj.min())
    m, n = np.meshgrid(np.arange(-mx, mx + 1), np.arange(-my, my + 1), indexing="ij")
    kernel = influence_at(material, velocity, h, m * h, n * h)  # [di + mx, dj + my]
    w = np.empty(len(ti))
    step = max(1, 4_000_000 // max(1, len(src)))
    for k in range(0, len(ti), step):
        di = ti[k : k + step, None] - si[None, :] + mx
        dj = tj[k : k + step, None] - sj[None, :] + my
        w[k : k + step] = kernel[di, dj] @ ps
    out, k = [], 0
    for r in regions:
        out.append(w[k : k + r.size].reshape(r.nx, r.ny))
        k += r.size
    return out


def verify(sol: ContactSolution, material: Material, velocity: float, load: float) -> dict[str, float]:
    """Independent complementarity and force balance of a converged solution; raises ``AssertionError``
    (reported as FAIL) when violated. Returns the figures of the case (``direct`` = 1 when the gaps came
    from :func:`direct_displacements`, 0 when from a fresh operator)."""
    p = [pt.p for pt in sol.patches]
    w = direct_displacements(material, velocity, sol)
    direct = w is not None
    if w is None:
        w = ContactOperator(material, velocity, sol.plan).apply(p)
    D = sol.approach
    gaps = [wi + sol.plan.surface(r)[0] - D for wi, r in zip(w, sol.plan.regions, strict=True)]
    pmean = load / (sol.h**2 * max(1, sum(int((pi > 0).sum()) for pi in p)))
    pen = max(float(np.clip(-g, 0, None).max()) for g in gaps) / abs(D)
    comp = max(float(np.abs(pi * g).max()) for pi, g in zip(p, gaps, strict=True)) / (pmean * abs(D))
    force = abs(sum(float(pi.sum()) for pi in p) * sol.h**2 / load - 1)
    figs = {
        "approach": D,
        "mu": sol.friction_coefficient,
        "max pressure": sol.max_pressure,
        "penetration/D": pen,
        "|p g|/(p_mean D)": comp,
        "force imbalance": force,
        "min pressure": min(float(pi.min()) for pi in p),
        "direct": float(direct),
    }
    if not all(math.isfinite(v) for v in figs.values()):
        return figs
    if figs["min pressure"] < 0 or pen > VERIFY or comp > VERIFY or force > VERIFY:
        raise AssertionError(f"complementarity/force balance violated: {figs}")
    return figs


def geometry(
    c: float, deborah: float, nu: float, load: float, spacing_a: float | None, n: int
) -> tuple[Material, np.ndarray, float]:
    """Material, centres ((n, 2), length) and velocity of a :func:`contact_case`: ``n`` spheres on the x axis
    at ``spacing_a`` long-term Hertz radii of the load per sphere, at the Deborah number of the first term."""
    mat = cases.one_term(c, nu) if c > 1 else cases.elastic(nu)
    a = Hertz(load, cases.RADIUS, mat.E_star_long).a
    centres = (
        cases.ONE if n == 1 else np.column_stack([spacing_a * a * (np.arange(n) - (n - 1) / 2), np.zeros(n)])
    )
    V = 0.0 if c == 1 else deborah * a / float(mat.lam[0])
    return mat, centres, V


def contact_case(
    c: float,
    deborah: float,
    nu: float = cases.NU,
    load: float = cases.LOAD,
    cells: int = 24,
    spacing_a: float | None = None,
    n: int = 1,
) -> Callable[[], dict[str, float]]:
    """A contact solve: ``n`` spheres at ``spacing_a`` long-term Hertz radii (of the load per sphere)."""

    def fn() -> dict[str, float]:
        mat, centres, V = geometry(c, deborah, nu, load, spacing_a, n)
        sol = solve_contact(mat, cases.RADIUS, centres, n * load, V, cells=cells, tol=TOL)
        return verify(sol, mat, V, n * load)

    return fn


def wear_case(m: float) -> Callable[[], dict[str, float]]:
    """Wear kinetics with exponent ``m`` on the closed-form Hertz profile, to three incubation paths."""

    def fn() -> dict[str, float]:
        from validation.wearcheck import hertz_profile

        z, s = hertz_profile(201)
        r = run_kinetics(z, s, WearParameters(m=m, window=2.0, path=3.0 / s.max() ** m))
        return {
            "incubation": r.incubation_path,
            "final wear": float(r.wear[-1]),
            "events": float(len(r.events)),
        }

    return fn


def fem_case(cells_per_radius: int, nu: float) -> Callable[[], dict[str, float]]:
    def fn() -> dict[str, float]:
        f = cases.fem(nu, cells_per_radius)
        hz = cases.elastic_bem(nu, 12).hertz
        return {"p0 error": f.max_pressure / hz.p0 - 1, "approach error": f.approach / hz.approach - 1}

    return fn


# ---- general asperity systems (merging contacts, unequal radii/heights, random fields) -------------------
def system_case(
    c: float,
    centres_a: list[list[float]],
    radii: list[float] | None = None,
    heights_d: list[float] | None = None,
    load: float = cases.LOAD,
    cells: int = 12,
) -> Callable[[], dict[str, float]]:
    """A contact solve of a general system at De = 1 (c > 1): centres in long-term Hertz radii ``a`` of
    ``load`` per sphere, apex heights in long-term Hertz approaches of that load."""

    def fn() -> dict[str, float]:
        mat = cases.one_term(c, cases.NU) if c > 1 else cases.elastic(cases.NU)
        hz = Hertz(load, cases.RADIUS, mat.E_star_long)
        centres = hz.a * np.asarray(centres_a, dtype=float)
        n = len(centres)
        heights = None if heights_d is None else hz.approach * np.asarray(heights_d, dtype=float)
        V = 0.0 if c == 1 else hz.a / float(mat.lam[0])
        r = cases.RADIUS if radii is None else np.asarray(radii, dtype=float)
        sol = solve_contact(mat, r, centres, n * load, V, cells=cells, tol=TOL, heights=heights)
        return {**verify(sol, mat, V, n * load), "regions": float(len(sol.plan.regions)),
                "touching": float(sum(a.load > 0 for a in sol.asperities))}

    return fn


def field_case(count: int, c: float, height_std: float, cells: int = 10) -> Callable[[], dict[str, float]]:
    """A generated field (elastowear.scene.random_field, seed 1, min_distance 1, side 1.4 sqrt(count)),
    contacts of about 0.15 r, De = 1 for c > 1."""

    def fn() -> dict[str, float]:
        from elastowear.scene import RandomFieldSpec, random_field

        spec = RandomFieldSpec(count=count, side=1.4 * float(np.sqrt(count)), min_distance=1.0,
                               height_std=height_std, seed=1)
        centres, radii, heights = random_field(spec, 1.0)
        mat = cases.one_term(c, cases.NU) if c > 1 else cases.elastic(cases.NU)
        load = count * 4.0 / 3.0 * mat.E_star_long * 0.15**3
        V = 0.0 if c == 1 else 0.15 / float(mat.lam[0])
        sol = solve_contact(mat, radii, centres, load, V, cells=cells, tol=TOL, heights=heights)
        return {**verify(sol, mat, V, load), "touching": float(sum(a.load > 0 for a in sol.asperities))}

    return fn


def system_cases(quick: bool) -> list[tuple[str, dict[str, Any], Callable[[], dict[str, float]]]]:
    """General asperity systems: every case converges (verified) or ends in a clear error."""
    out: list[tuple[str, dict[str, Any], Callable[[], dict[str, float]]]] = []

    def add(name: str, fn_: Callable[..., Callable[[], dict[str, float]]], **kw: Any) -> None:
        out.append((name, kw, fn_(**kw)))

    add("two contacts nearly touching (spacing 2.05 a, elastic)", system_case, c=1.0,
        centres_a=[[-1.025, 0.0], [1.025, 0.0]])
    add("merging contacts (spacing 1.2 a, c = 5, De = 1)", system_case, c=5.0,
        centres_a=[[-0.6, 0.0], [0.6, 0.0]])
    add("merging side by side in y (spacing 1.2 a, c = 5)", system_case, c=5.0,
        centres_a=[[0.0, -0.6], [0.0, 0.6]])
    add("unequal heights (middle 0.5 D low, spacing 3 a, c = 5)", system_case, c=5.0,
        centres_a=[[-3.0, 0.0], [0.0, 0.0], [3.0, 0.0]], heights_d=[0.0, -0.5, 0.0])
    add("recessed far below (middle 5 D low)", system_case, c=5.0,
        centres_a=[[-3.0, 0.0], [0.0, 0.0], [3.0, 0.0]], heights_d=[0.0, -5.0, 0.0])
    add("unequal radii (0.5, 1, 2), spacing 4 a", system_case, c=5.0,
        centres_a=[[-4.0, 0.0], [0.0, 0.0], [4.0, 0.0]], radii=[0.5, 1.0, 2.0])
    add("random field, 8 asperities, c = 5", field_case, count=8, c=5.0, height_std=0.01)
    add("contact beyond the sphere radius (clear error)", system_case, c=1.0, centres_a=[[0.0, 0.0]],
        load=200.0)
    if not quick:
        add("random field, 30 asperities, elastic, height_std 0.03", field_case, count=30, c=1.0,
            height_std=0.03)
        add("random field, 30 asperities, c = 5", field_case, count=30, c=5.0, height_std=0.01)
        add("three merging (spacing 1.5 a, c = 1000, De = 1)", system_case, c=1000.0,
            centres_a=[[-1.5, 0.0], [0.0, 0.0], [1.5, 0.0]], cells=16)
    return out
# ---- end of the general asperity systems -----------------------------------------------------------------


def case_list(quick: bool) -> list[tuple[str, dict[str, Any], Callable[[], dict[str, float]]]]:
    """The cases: (name, parameters, callable)."""
    out: list[tuple[str, dict[str, Any], Callable[[], dict[str, float]]]] = []

    def add(name: str, **kw: Any) -> None:
        out.append((name, kw, contact_case(**kw)))

    add("elastic, nu = 0", c=1.0, deborah=0.0, nu=0.0, cells=16)
    add("elastic, nu = 0.4999", c=1.0, deborah=0.0, nu=0.4999, cells=16)
    add("c = 1000, De = 1e-4", c=1000.0, deborah=1e-4, cells=16)
    add("c = 1000, De = 1e4 (contact of a few cells)", c=1000.0, deborah=1e4, cells=16)
    add("c = 5, De = 1e4", c=5.0, deborah=1e4, cells=16)
    add("coarsest mesh (4 cells across)", c=5.0, deborah=1.0, cells=4)
    # The two hard cases must reach the solver: the planner needs the long-term contact radius plus
    # MIN_GAP_CELLS cells within half the spacing, so their meshes are fine enough for that (at 16 cells
    # across a contact both were refused before any solve).
    add("nearly touching asperities (spacing 2.2 a)", c=5.0, deborah=1.0, cells=40, spacing_a=2.2, n=3)
    add("contacts filling their regions (spacing 2.6 a)", c=5.0, deborah=1.0, cells=20, spacing_a=2.6, n=3)
    add("below the coarsest mesh (3 cells across)", c=5.0, deborah=1.0, cells=3)
    out.append(("wear m = 0.1", {"m": 0.1}, wear_case(0.1)))
    out.append(("wear m = 10", {"m": 10.0}, wear_case(10.0)))
    if not quick:
        add("c = 1000, De = 1", c=1000.0, deborah=1.0, cells=24)
        add("c = 1000, nu = 0.4999, De = 1", c=1000.0, deborah=1.0, nu=0.4999, cells=24)
        add("c = 5, nu = 0, De = 1e-4", c=5.0, deborah=1e-4, nu=0.0, cells=24)
        add(
            "far apart asperities (spacing 50 a, 5 spheres)",
            c=5.0,
            deborah=1.0,
            cells=24,
            spacing_a=50.0,
            n=5,
        )
        add(
            "overlapping contacts (spacing 1.5 a): merged and solved",
            c=5.0,
            deborah=1.0,
            cells=16,
            spacing_a=1.5,
            n=3,
        )
        add("fine mesh (128 cells across)", c=5.0, deborah=1.0, cells=128)
        add("heavy load (100 x)", c=5.0, deborah=1.0, load=100 * cases.LOAD, cells=24)
        add("light load (1e-4 x)", c=5.0, deborah=1.0, load=1e-4 * cases.LOAD, cells=24)
        out.append(("FEM coarse mesh (4 per radius), nu = 0.4999", {"nu": 0.4999}, fem_case(4, 0.4999)))
        out.append(("FEM 32 per radius, nu = 0", {"nu": 0.0}, fem_case(32, 0.0)))
    out += system_cases(quick)
    return out


def monotone(quick: bool) -> list[Check]:
    """Approach grows with load; mu vanishes at both velocity ends."""
    checks = []
    families = (
        [(1000.0, 1.0), (5.0, 1e4)] if quick else [(1000.0, 1.0), (5.0, 1e4), (1.0, 0.0), (1000.0, 1e-4)]
    )
    for c, de in families:
        D = [contact_case(c, de, load=f * cases.LOAD, cells=12)()["approach"] for f in (0.1, 1.0, 10.0)]
        checks.append(
            trend_check(
                f"approach grows with load (c = {c:g}, De = {de:g})",
                D,
                +1,
                VERIFY * max(D),
                "D = " + ", ".join(f"{x:.4g}" for x in D) + " for P x 0.1, 1, 10",
                "monotone physics; noise: the solve's acceptance (100 x its tolerance 1e-8) x D",
            )
        )
    for c in (1000.0,) if quick else (1.5, 5.0, 1000.0):
        mu = [contact_case(c, de, cells=12)()["mu"] for de in (1e-4, 1.0, 1e4)]
        checks.append(
            holds(
                f"mu vanishes at both velocity ends (c = {c:g})",
                mu[0] < 0.1 * mu[1] and mu[2] < 0.1 * mu[1],
                "mu = " + ", ".join(f"{x:.3g}" for x in mu) + " at De = 1e-4, 1, 1e4",
                "ends below 1/10 of the value at De = 1",
            )
        )
    return checks


def stress_test(quick: bool, out: Path) -> list[Figure]:
    """Run the stress test; one figure (a table) with a check per case and the monotone checks."""
    outcomes = [run_case(n, p, f) for n, p, f in case_list(quick)]
    checks = [
        holds(
            f"{o.name}: {expected(o.name).describe()}",
            expected(o.name).met(o),
            o.status + (f" {o.error}" if o.error else "") + (f" ({o.message[:120]})" if o.message else ""),
            "the expected end (validation.stress_test.EXPECT); never a hang, never NaN/inf, complementarity "
            "verified" + (" by direct summation of the pointwise kernel" if o.figures.get("direct") else ""),
        )
        for o in outcomes
    ]
    checks += monotone(quick)
    text = (
        f"{sum(o.status == 'converged' for o in outcomes)} converged, "
        f"{sum(o.status == 'clear error' for o in outcomes)} ended with a clear error, "
        f"{sum(o.status == 'FAIL' for o in outcomes)} failed; "
        f"{sum(not expected(o.name).met(o) for o in outcomes)} did not end as expected. "
        f"Each case ran under a {TIMEOUT:g} s alarm."
    )
    return [
        Figure(
            "stress_test" + ("_quick" if quick else ""),
            "Numerical stress test over the parameter edges",
            SECTION,
            None,
            checks,
            text,
            [o.row() for o in outcomes],
        )
    ]
