"""The paper's idealisation against the full surface: the summit model (the map's summits as spheres,
physics.md §8) and the contact on the full height map, run on the same surface at several loads, compared
in real contact area, friction coefficient, max sigma~_p and its depth, incubation path and steady wear
rate. This is a finding, whatever it shows: the summit model is a model of the surface, never assumed
equal to the full solution, and where it does not apply (a summit's contact reaching its curvature radius)
that is reported, not hidden.

Surfaces: a synthetic self-affine periodic surface and the three measured files of ``shared/data/topography``
(coarsened so that each run takes seconds; the instrument formats need the ``topography`` extra, without
it their rows say so). Loads: nominal pressures giving about 1 % and 5 % real contact by the
Bush-Gibson-Thomas estimate ``A/A0 = kappa p0 / (E* h')`` (kappa = sqrt(8/pi), h' the map's rms slope).
Material: one retardation time, c = 3, sliding at De ~ 1 on the spot scale; the wear law of the scene
defaults. The summit model is solved on the free half-space (no periodic images).

Checks (pass/fail): every full-map solve converges and balances its load; every row ends either with both
models solved or with the summit model's refusal named. The comparison itself is reported, not judged.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from validation import cases
from validation.checks import Check, Figure, holds
from validation.plotting import save, subplots

SECTION = "Rough surfaces"
#: Real-contact fractions the loads aim at (Bush-Gibson-Thomas estimate).
FRACTIONS = (0.01, 0.05)
KAPPA = math.sqrt(8.0 / math.pi)
MATERIAL = {"E_long": 1.0, "nu": 0.45, "c": 3.0, "lambdas": [0.05]}
SYNTHETIC = {"size": [1.0, 1.0], "pixels": [64, 64], "hurst": 0.8, "rms_slope": 0.05, "short_cutoff": 0.125,
             "long_cutoff": 0.5, "seed": 7}
#: (label, file, its length unit, mesh.coarsen) of the measured surfaces.
MEASURED = (("matrix-3.txt (AFM, text)", "matrix-3.txt", "um", 8), ("mi-1.mi (AFM)", "mi-1.mi", "um", 8),
            ("sur-2.sur (optical)", "sur-2.sur", "mm", 16))
#: End of the wear runs (S' of the full map; the summit model's S' is converted by sliding distance).
WEAR_PATH = 40.0
#: Cells across each summit's expected contact in the summit model (the full map's grid is its pixels).
SUMMIT_CELLS = 16
FIGURES = ("area_fraction", "friction_coefficient", "max_sigma", "depth_of_max", "incubation_distance",
           "wear_per_distance")


def shared_topography() -> Path | None:
    """``shared/data/topography`` beside the checkout (or ``$ELASTOWEAR_SHARED``), if there."""
    import os

    env = os.environ.get("ELASTOWEAR_SHARED")
    roots = ([Path(env)] if env else []) + [p / "shared" for p in Path(__file__).resolve().parents]
    for root in roots:
        if (root / "data" / "topography").is_dir():
            return root / "data" / "topography"
    return None


def _surfaces() -> list[tuple[str, dict[str, Any], int, str | None]]:
    """(label, [surface] table, mesh.coarsen, why it is skipped or None)."""
    out: list[tuple[str, dict[str, Any], int, str | None]] = [
        ("synthetic self-affine (H = 0.8, periodic)", {"synthetic": SYNTHETIC}, 1, None)]
    data = shared_topography()
    try:
        import SurfaceTopography  # noqa: F401
        extra = True
    except ImportError:
        extra = False
    for label, name, unit, coarsen in MEASURED:
        why = None
        if data is None:
            why = "shared/data/topography not found"
        elif not name.endswith(".txt") and not extra:
            why = "the topography extra (SurfaceTopography) is not installed"
        table = {"file": str(data / name) if data else name, "length_unit": unit, "detrend": "plane",
                 "missing": "fill", "periodic": False}
        out.append((label, table, coarsen, why))
    return out


def _figures(summary: dict[str, Any], area: float) -> dict[str, float]:
    """The compared figures. Wear is compared per sliding distance ``x = N L``: each model counts its own
    cycles (one per asperity passage, L the mean spacing along x, L' = L / r; one per map passage, L the
    map's length, L' = L in length units), so its path ``S' = g N dt L'`` is converted with
    ``x = S' r / (g dt)`` (r the mean summit radius; 1 length unit for the map)."""
    c, s, w = summary["contact"], summary["stress"], summary["wear"]
    sw = summary["scene"]["wear"]
    radii = (summary["derived"].get("summits") or {}).get("radii")
    r = float(sum(radii) / len(radii)) if radii else 1.0
    per = r / (float(sw["g"]) * float(sw["cycle_time"]))
    if "area_fraction" in c:
        fraction = float(c["area_fraction"])
    else:
        fraction = sum(a["contact_area"] for a in c["asperities"]) / area

    def num(v: Any) -> float:  # None: no failure (or no steady state) within the path
        return float("nan") if v is None else float(v)

    return {"area_fraction": fraction, "friction_coefficient": float(c["friction_coefficient"]),
            "max_sigma": float(s["max_reduced_stress_over_E_long"]), "depth_of_max": float(s["depth_of_max"]),
            "incubation_distance": num(w["incubation_path"]) * per,
            "wear_per_distance": num(w["steady_rate"]) / per}


def compare(table: dict[str, Any], coarsen: int, fraction: float) -> dict[str, Any]:
    """Both models on one surface at the load aiming at ``fraction``; the row of the report's table."""
    from elastowear.errors import NumericalError, SceneError
    from elastowear.pipeline import compute
    from elastowear.scene import load_scene

    base = {"material": MATERIAL, "output": {"want": ["contact", "stress_profile", "wear"]},
            "wear": {"path": WEAR_PATH},
            "stress": {"points": 60}, "mesh": {"coarsen": coarsen, "cells": SUMMIT_CELLS},
            "sliding": {"pressure": 1.0}}
    probe = load_scene({**base, "surface": table}).prepared_surface
    assert probe is not None
    nx, ny = probe.pixels
    area = nx * ny * probe.pixel_size**2
    slope = float(probe.report["rms_slope"])
    E_star = MATERIAL["E_long"] / (1.0 - MATERIAL["nu"] ** 2)
    pressure = fraction * E_star * slope / KAPPA
    spot = 0.5 * math.sqrt(area / max(1.0, fraction * nx * ny))  # a spot-scale length for De ~ 1
    velocity = spot / MATERIAL["lambdas"][0]
    scene = {**base, "surface": table, "sliding": {"pressure": pressure, "velocity": velocity}}
    row: dict[str, Any] = {"pressure": pressure, "pixels": nx * ny}
    full = compute(load_scene(scene), progress=False).summary
    row["full"] = _figures(full, area)
    row["full_load_error"] = abs(full["contact"]["load"] - pressure * area) / (pressure * area)
    row["full_residual"] = float(full["contact"]["residual"])
    try:
        probe_summits = load_scene({**scene, "surface": {**table, "model": "summits"},
                                    "output": {"want": ["contact"]}})
        row["summits_count"] = probe_summits.asperities.n
        # the same sliding distance as the full map's run: S' = x g dt / r (see _figures)
        r_mean = probe_summits.asperities.mean_radius()
        summ_scene = load_scene({**scene, "surface": {**table, "model": "summits"},
                                 "wear": {"path": WEAR_PATH / r_mean}})
        row["summits"] = _figures(compute(summ_scene, progress=False).summary, area)
    except (SceneError, NumericalError) as exc:
        row["summits"] = None
        row["summits_refused"] = str(exc).split(";")[0][:160]
    return row


def section(mode: cases.Mode, out: Path) -> list[Figure]:
    """The summit model against the full map, per surface and load."""
    table_rows: list[dict[str, Any]] = []
    checks: list[Check] = []
    fractions = FRACTIONS[:1] if mode.quick else FRACTIONS
    surfaces = _surfaces()[:1] if mode.quick else _surfaces()
    fig, ax = subplots(len(FIGURES), 1, 3.0, 3.0)
    for label, table, coarsen, why in surfaces:
        if why is not None:
            table_rows.append({"surface": label, "note": why})
            continue
        for fr in fractions:
            r = compare(table, coarsen, fr)
            checks.append(Check(f"{label}, {fr:.0%}: the full map balances its load", r["full_load_error"],
                                0.0, r["full_load_error"], 1e-6,
                                "the solver's force balance (100 x its tolerance)"))
            checks.append(holds(f"{label}, {fr:.0%}: the summit model solved or its refusal named",
                                r["summits"] is not None or bool(r.get("summits_refused")),
                                r.get("summits_refused", f"{r.get('summits_count')} summits"),
                                "physics.md §8: a model, to be compared with the full-map solution"))
            entry: dict[str, Any] = {"surface": label, "aimed contact": fr, "pressure": r["pressure"]}
            for k in FIGURES:
                entry[f"full {k}"] = r["full"][k]
                if r["summits"] is not None:
                    entry[f"summits/full {k}"] = _ratio(r["summits"][k], r["full"][k])
            entry["note"] = (f"{r['summits_count']} summits" if r["summits"] is not None
                             else f"summit model refused: {r['summits_refused']}")
            table_rows.append(entry)
            if r["summits"] is not None:
                for i, k in enumerate(FIGURES):
                    ax[0, i].semilogy([fr], [_ratio(r["summits"][k], r["full"][k])], "o",
                                      label=label if i == 0 else None)
    for i, k in enumerate(FIGURES):
        ax[0, i].axhline(1.0, color="black", lw=0.6)
        ax[0, i].set(title=k.replace("_", " "), xlabel="aimed real-contact fraction",
                     ylabel="summit model / full map")
    ax[0, 0].legend(fontsize=6)
    png = save(fig, out, "summits_vs_full.png")
    text = (__doc__.split("\n\n")[1] + "\n\n" + __doc__.split("\n\n")[2] +
            "\n\nRatios above 1: the summit model gives more. A refusal means the paraboloid summits cannot "
            "carry the load within the sphere model's validity (a contact radius reaching the summit's "
            "curvature radius), itself a limit of the idealisation.")
    return [Figure("summits_vs_full", "The summit model against the full height map", SECTION, png, checks,
                   text, table_rows)]


def _ratio(a: float, b: float) -> float:
    return float(a / b) if b not in (0.0,) and math.isfinite(a) and math.isfinite(b) else float("nan")


def measured_row_count() -> int:
    """Rows of the full report's table (surfaces x loads), for the tests."""
    return len(_surfaces()) * len(FRACTIONS)

