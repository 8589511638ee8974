"""The structure of the quick validation report that its readers rely on: each item's key, title, section,
PNG, table columns and reproducing command, each check's name, unit and kind, a tolerance basis for every
check, and the size of the tolerances and tabulated errors. ``report.json`` (docs/validation.md) is read by
item key and check name: a renamed item, check or column breaks its readers."""

from __future__ import annotations

import json
import math
import re

import pytest

import validation.report as report

#: Each item of the quick report: key -> (title, section, its --only item, its PNG, its table's columns).
FIGURES = {
    'hertz_pressure': (
        'Elastic sphere: pressure, contact radius and approach (BEM, FEM, Hertz)',
        'BEM vs Hertz vs FEM, elastic single sphere', 'hertz', 'hertz_pressure.png',
        [
            'method', 'grid', 'h/a', 'err p0', 'err approach', 'err radius', 'err vm_max', 'err z_max',
            'pressure L2', 'time (s)',
        ],
    ),
    'hertz_stress': (
        'Elastic sphere: von Mises stress on the axis and its maximum',
        'BEM vs Hertz vs FEM, elastic single sphere', 'hertz', 'hertz_stress.png',
        [

        ],
    ),
    'convergence': (
        'Error against cell size with fitted orders',
        'Convergence under mesh refinement', 'convergence', 'convergence.png',
        [
            'cells', 'h/a', 'max pressure', 'approach', 'pressure L2', 'contact radius',
            'max axis von Mises', 'low-speed friction',
        ],
    ),
    'limits': (
        'Slow and fast limits equal elastic contact with E_long and E',
        'Viscoelastic limits and friction', 'limits', None,
        [
            'limit', 'De', 'approach', 'elastic approach', 'Hertz approach', 'max pressure', 'Hertz p0',
            'mu',
        ],
    ),
    'friction_asymptotes': (
        'Friction asymptotes approached under refinement',
        'Viscoelastic limits and friction', 'friction_asymptotes', 'friction_asymptotes.png',
        [
            'regime', 'cells', 'mu', 'asymptote', 'relative error',
        ],
    ),
    'mu_deborah': (
        'Friction against Deborah number, c = 3, 5, 10',
        'Viscoelastic limits and friction', 'mu_deborah', 'mu_deborah.png',
        [
            'c', 'max mu', 'De at max', 'mu at De min', 'mu at De max',
        ],
    ),
    'multi_loads': (
        'Load sharing in a row of three asperities; dense vs fast',
        'Several asperities', 'multi_loads', 'multi_loads.png',
        [
            'asperity', 'x', 'elastic load', 'viscoelastic load',
        ],
    ),
    'long_range': (
        'Long-range approximation error',
        'Several asperities', 'long_range', 'long_range.png',
        [
            'spacing', 'far pairs', 'max pressure error / p_max', 'approach error',
        ],
    ),
    'multi_stress': (
        'Stress field of a group of asperities',
        'Several asperities', 'multi_stress', 'multi_stress.png',
        [

        ],
    ),
    'merged_elastic': (
        'Merged contacts under refinement: elastic, along x',
        'Merged contacts', 'merged_contacts', None,
        [
            'k (h = s/k)', 'h', 'approach D', 'dD', 'order D', 'p_max', 'dp_max', 'order p_max', 'area',
            'ridge p', 'open strip', '|P1/P2 - 1|', 'load error', 'residual', 'GMRES its',
        ],
    ),
    'wear_kinetics': (
        'Wear kinetics: exact checks and the damage window',
        'Wear kinetics', 'wear_kinetics', 'wear_kinetics.png',
        [
            'window W', 'steady rate estimate', 'log slope',
        ],
    ),
    'wear_laws': (
        'Paper, windowed and threshold laws',
        'Wear laws: paper, windowed, threshold', 'wear_laws', 'wear_laws.png',
        [
            'law', "S'*", 'first layer', 'delaminations', 'h at the end', 'late rate', 'window integral',
            'late / integral - 1', 'quarter rates', 'dwell at W/2, W, 3W/2, 2W',
        ],
    ),
    'wear_laws_windows': (
        'W-sensitivity of each law',
        'Wear laws: paper, windowed, threshold', 'wear_laws', None,
        [
            'window W', 'rate, no threshold', 'log slope, no threshold', 'rate, threshold',
            'log slope, threshold',
        ],
    ),
    'paper_fig2': (
        'Fig. 2: reduced stress in the XZ plane',
        "The paper's Figs. 2-6", 'paper_fig2', 'paper_fig2.png',
        [
            'variant', 'mu', 'loads', 'max sigma_p/E_long', 'x of max', 'depth of max', 'Deborah numbers',
        ],
    ),
    'paper_fig3_4': (
        'Figs. 3-4: reduced-stress profiles by velocity and by c',
        "The paper's Figs. 2-6", 'paper_fig3_4', 'paper_fig3_4.png',
        [
            'variant', 'preset', 'c', "V'", 'mu', 'max Deborah', 'max sigma~_p', 'depth of max',
            "S'* (m = 0.3)",
        ],
    ),
    'summits_vs_full': (
        'The summit model against the full height map',
        'Rough surfaces', 'summits_vs_full', 'summits_vs_full.png',
        [
            'surface', 'aimed contact', 'pressure', 'full area_fraction', 'summits/full area_fraction',
            'full friction_coefficient', 'summits/full friction_coefficient', 'full max_sigma',
            'summits/full max_sigma', 'full depth_of_max', 'summits/full depth_of_max',
            'full incubation_distance', 'summits/full incubation_distance', 'full wear_per_distance',
            'summits/full wear_per_distance', 'note',
        ],
    ),
    'layers_bem_fem': (
        'Layers: BEM against FEM where the half-space ends',
        'Layers of finite thickness', 'layers_bem_fem', 'layers_bem_fem.png',
        [
            't/a', 'nu', 'base', 'max_pressure BEM', 'max_pressure FEM', 'max_pressure diff',
            'max_pressure est', 'contact_radius BEM', 'contact_radius FEM', 'contact_radius diff',
            'contact_radius est', 'contact_radius BEM coarse', 'contact_radius FEM coarse',
            'approach BEM', 'approach FEM', 'approach diff', 'approach est',
            'max_reduced_stress BEM', 'max_reduced_stress FEM', 'max_reduced_stress diff',
            'max_reduced_stress est', 'depth_of_max BEM', 'depth_of_max FEM', 'depth_of_max diff',
            'depth_of_max est',
        ],
    ),
    'stress_test_quick': (
        'Numerical stress test over the parameter edges',
        'Numerical stress test', 'stress_test_quick', None,
        [
            'case', 'c', 'deborah', 'nu', 'cells', 'status', 'time (s)', 'detail', 'approach', 'mu',
            'max pressure', 'penetration/D', '|p g|/(p_mean D)', 'force imbalance', 'min pressure', 'direct',
            'spacing_a', 'n', 'm', 'incubation', 'final wear', 'events', 'centres_a', 'regions', 'touching',
            'heights_d', 'radii', 'count', 'height_std', 'load',
        ],
    ),
}
#: The checks of each item: (name, unit, kind).
CHECKS = {
    'hertz_pressure': [
        ('BEM max pressure p0 vs Hertz (48 cells)', 'relative', 'max'),
        ('FEM max pressure p0 vs Hertz (32/a)', 'relative', 'max'),
        ('BEM max pressure p0 vs FEM', 'relative', 'max'),
        ('BEM approach D vs Hertz (48 cells)', 'relative', 'max'),
        ('FEM approach D vs Hertz (32/a)', 'relative', 'max'),
        ('BEM approach D vs FEM', 'relative', 'max'),
        ('BEM contact radius a vs Hertz (48 cells)', 'relative', 'max'),
    ],
    'hertz_stress': [
        ('BEM max axis von Mises vs Hertz (48 cells)', 'p0', 'max'),
        ('FEM max axis von Mises vs Hertz (32/a)', 'p0', 'max'),
        ('BEM max axis von Mises vs FEM', 'p0', 'max'),
        ('BEM depth of the max von Mises vs Hertz (48 cells)', 'a', 'max'),
        ('FEM depth of the max von Mises vs Hertz (32/a)', 'a', 'max'),
        ('BEM depth of the max von Mises vs FEM', 'a', 'max'),
        ('closed-form Hertz max axis von Mises vs physics.md', 'p0', 'max'),
        ('closed-form Hertz depth of the max vs physics.md', 'a', 'max'),
    ],
    'convergence': [
        ('order of the max pressure error', 'order', 'min'),
        ('order of the approach error', 'order', 'min'),
        ('order of the pressure L2 error', 'order', 'min'),
        ('order of the contact radius error', 'order', 'min'),
        ('order of the max axis von Mises error', 'order', 'min'),
        ('order of the low-speed friction error', 'order', 'min'),
    ],
    'limits': [
        ('slow limit (De = 1e-06) approach vs elastic, long-term modulus', 'relative', 'max'),
        ('slow limit (De = 1e-06) max pressure vs elastic, long-term modulus', 'relative', 'max'),
        ('slow limit friction coefficient', 'absolute', 'max'),
        ('fast limit (De = 1e+06) approach vs elastic, instantaneous modulus', 'relative', 'max'),
        ('fast limit (De = 1e+06) max pressure vs elastic, instantaneous modulus', 'relative', 'max'),
        ('fast limit friction coefficient', 'absolute', 'max'),
    ],
    'friction_asymptotes': [
        ('low speed friction (De = 0.001, 48 cells) vs first-order asymptote', 'relative', 'max'),
        ('low speed friction error falls under refinement', 'property', 'max'),
        ('high speed friction (De = 2000, 48 cells) vs first-order asymptote', 'relative', 'max'),
        ('high speed friction error falls under refinement', 'property', 'max'),
    ],
    'mu_deborah': [
        ('c = 3: mu has one maximum', 'property', 'max'),
        ('c = 3: the maximum lies at 0.1 < De < 10', 'property', 'max'),
        ('c = 3: mu vanishes at both ends', 'property', 'max'),
        ('c = 3: approach falls monotonically with De', 'property', 'max'),
        ('c = 3: pressure peak on the leading side (+x) at the maximum', 'property', 'max'),
        ('c = 5: mu has one maximum', 'property', 'max'),
        ('c = 5: the maximum lies at 0.1 < De < 10', 'property', 'max'),
        ('c = 5: mu vanishes at both ends', 'property', 'max'),
        ('c = 5: approach falls monotonically with De', 'property', 'max'),
        ('c = 5: pressure peak on the leading side (+x) at the maximum', 'property', 'max'),
        ('c = 10: mu has one maximum', 'property', 'max'),
        ('c = 10: the maximum lies at 0.1 < De < 10', 'property', 'max'),
        ('c = 10: mu vanishes at both ends', 'property', 'max'),
        ('c = 10: approach falls monotonically with De', 'property', 'max'),
        ('c = 10: pressure peak on the leading side (+x) at the maximum', 'property', 'max'),
    ],
    'multi_loads': [
        ('elastic row: load symmetry |P1 - P3| / P1', 'relative', 'max'),
        ('elastic row: outer asperities carry more than the middle one', 'property', 'max'),
        ('force balance, viscoelastic row', 'relative', 'max'),
        ('viscoelastic row (De = 1): the leading asperity carries the most', 'property', 'max'),
        ("dense (paper's method) vs fast solver, viscoelastic row, pressures", 'p_max', 'max'),
        ('dense vs fast solver, approach', 'relative', 'max'),
    ],
    'long_range': [
        ('long-range error, spacing 2 (6 far pairs)', 'p_max', 'max'),
        ('long-range error, spacing 4 (6 far pairs)', 'p_max', 'max'),
        ('long-range error at De = 1, wake pair exact (4 far pairs)', 'p_max', 'max'),
        ('long-range error at De = 10, wake pair exact (4 far pairs)', 'p_max', 'max'),
        ('the long-range treatment is used at the larger spacings', 'property', 'max'),
    ],
    'multi_stress': [
        ('FFT line engine vs direct summation', 'p_max', 'max'),
        ('surface traction sigma_zz(z -> 0) = -p on the middle contact', 'p_max', 'max'),
        ("the group's reduced stress is asymmetric in x (viscoelastic)", 'property', 'max'),
    ],
    'merged_elastic': [
        ('elastic, along x: load symmetry max |P1/P2 - 1|', 'relative', 'max'),
        ('elastic, along x: force balance max |sum P_i / P - 1|', 'relative', 'max'),
        ('elastic, along x: the contact is open along the ridge on every resolved grid', 'property', 'max'),
        ('elastic, along x: order of approach (k >= 16, against the extrapolation)', 'order', 'min'),
        ('elastic, along x: order of max pressure (k >= 16, against the extrapolation)', 'order', 'min'),
        ('elastic, along x: approach on k = 32: error against the finest grid', 'absolute', 'max'),
        ('elastic, along x: max pressure on k = 32: error against the finest grid', 'absolute', 'max'),
    ],
    'wear_kinetics': [
        ("incubation path S'* = L'(1 - Q0)/max sigma~^m", 'relative', 'max'),
        ('first layer thickness = depth of the maximum', 'relative', 'max'),
        ('residual damage Q*(z) = Q0 + N* g dt sigma~(z)^m', 'absolute', 'max'),
        ('order of the late-rate error against the window integral', 'order', 'min'),
        ('late rate vs window integral (finest material grid)', 'relative', 'max'),
        ('m = 1, W = inf: only surface wear after the first delamination', 'property', 'max'),
        ('m = 2, W = inf: only surface wear after the first delamination', 'property', 'max'),
        ('m = 3, W = inf: repeated delaminations', 'property', 'max'),
        ('m = 5, W = inf: repeated delaminations', 'property', 'max'),
        ('surface maximum: surface wear from the start', 'property', 'max'),
        (
            'm = 0.3: the window rate keeps growing with W, no steady state without a window',
            'property', 'max',
        ),
        ('m = 0.3: d ln rate / d ln W falls toward 1 - 2m = 0.4 from above', 'property', 'max'),
    ],
    'wear_laws': [
        ('windowed W = 1: the curve stalls at h = W (plateau)', 'property', 'max'),
        ('windowed W = 2: the curve stalls at h = W (plateau)', 'property', 'max'),
        ('windowed W = 4: the curve stalls at h = W (plateau)', 'property', 'max'),
        ("threshold law: S'* = L'(1 - Q0)/(max sigma~ - sigma~_th)^m", 'relative', 'max'),
        ('threshold law: curve with W = 2 zeta_th vs W = inf', 'absolute', 'max'),
        ('threshold law, m = 0.3: a steady state (last two quarter rates within 1 %)', 'property', 'max'),
        (
            'paper law, m = 0.3, W = inf: no steady state (each quarter rate > 1.2 x the previous)',
            'property', 'max',
        ),
    ],
    'wear_laws_windows': [],
    'paper_fig2': [
        ('Deborah-scaled Fig. 2: the leading asperity carries the most load', 'property', 'max'),
    ],
    'paper_fig3_4': [
        ("literal: velocity effect on max sigma~_p (spread over V' = 0.5..3.5)", 'relative', 'max'),
    ],
    'summits_vs_full': [
        ('synthetic self-affine (H = 0.8, periodic), 1%: the full map balances its load', 'relative', 'max'),
        (
            'synthetic self-affine (H = 0.8, periodic), 1%: the summit model solved or its refusal named',
            'property', 'max',
        ),
    ],
    'layers_bem_fem': [
        ('t/a = 1, nu = 0.3, bonded: max_pressure BEM vs FEM', 'relative', 'max'),
        ('t/a = 1, nu = 0.3, bonded: contact_radius BEM vs FEM', 'relative', 'max'),
        ('t/a = 1, nu = 0.3, bonded: approach BEM vs FEM', 'relative', 'max'),
        ('t/a = 1, nu = 0.3, bonded: max_reduced_stress BEM vs FEM', 'relative', 'max'),
        ('t/a = 1, nu = 0.3, bonded: depth_of_max BEM vs FEM', 'relative', 'max'),
    ],
    'stress_test_quick': [
        ('elastic, nu = 0: converged', 'property', 'max'),
        ('elastic, nu = 0.4999: converged', 'property', 'max'),
        ('c = 1000, De = 1e-4: converged', 'property', 'max'),
        ('c = 1000, De = 1e4 (contact of a few cells): converged', 'property', 'max'),
        ('c = 5, De = 1e4: converged', 'property', 'max'),
        ('coarsest mesh (4 cells across): converged', 'property', 'max'),
        ('nearly touching asperities (spacing 2.2 a): converged', 'property', 'max'),
        ('contacts filling their regions (spacing 2.6 a): converged', 'property', 'max'),
        ("below the coarsest mesh (3 cells across): ValueError matching 'cells = 3'", 'property', 'max'),
        ('wear m = 0.1: converged', 'property', 'max'),
        ('wear m = 10: converged', 'property', 'max'),
        ('two contacts nearly touching (spacing 2.05 a, elastic): converged', 'property', 'max'),
        ('merging contacts (spacing 1.2 a, c = 5, De = 1): converged', 'property', 'max'),
        ('merging side by side in y (spacing 1.2 a, c = 5): converged', 'property', 'max'),
        ('unequal heights (middle 0.5 D low, spacing 3 a, c = 5): converged', 'property', 'max'),
        ('recessed far below (middle 5 D low): converged', 'property', 'max'),
        ('unequal radii (0.5, 1, 2), spacing 4 a: converged', 'property', 'max'),
        ('random field, 8 asperities, c = 5: converged', 'property', 'max'),
        (
            "contact beyond the sphere radius (clear error): ValueError matching 'sphere radius'",
            'property', 'max',
        ),
        ('approach grows with load (c = 1000, De = 1)', 'property', 'max'),
        ('approach grows with load (c = 5, De = 10000)', 'property', 'max'),
        ('mu vanishes at both velocity ends (c = 1000)', 'property', 'max'),
    ],
}


def _doc(quick_report):
    out, status = quick_report
    assert status == 0
    return out, json.loads((out / "report.json").read_text())


def test_items_titles_sections_pngs_tables_and_commands(quick_report):
    out, doc = _doc(quick_report)
    assert doc["title"] == "elastowear validation report (quick)"
    assert doc["command"] == f"elastowear validate --quick --out {out}"
    assert [f["key"] for f in doc["figures"]] == list(FIGURES)
    for f in doc["figures"]:
        title, section, item, png, columns = FIGURES[f["key"]]
        assert (f["title"], f["section"], f["png"]) == (title, section, png)
        assert item in report.QUICK
        assert f["command"] == f"elastowear validate --quick --only {item} --out DIR"
        table = f["table"] or []
        assert list(dict.fromkeys(k for row in table for k in row)) == columns
        assert isinstance(f["text"], str) and f["text"].strip()
    pngs = {f["png"] for f in doc["figures"] if f["png"]}
    # the manifest lists every file of the directory (what --force may replace)
    assert pngs | {"report.md", "report.json"} <= set(doc["files"])
    md = (out / "report.md").read_text()
    for f in doc["figures"]:
        assert f["title"] in md and f["command"] in md


def test_checks_names_units_kinds_and_bases(quick_report):
    _, doc = _doc(quick_report)
    for f in doc["figures"]:
        got = [(c["name"], c["unit"], c["kind"]) for c in f["checks"]]
        assert got == CHECKS[f["key"]], f["key"]
        for c in f["checks"]:
            # a basis says where the tolerance comes from; a property's reads "what was checked; rule"
            assert len(c["basis"]) > 10 and "None" not in c["basis"]
            assert c["unit"] != "property" or "; " in c["basis"]


def test_tolerances_and_tabulated_errors_are_those_of_converged_methods(quick_report):
    """A tolerance of 10 % or more of its unit would accept a wrong method: every bound of the quick
    report is below 0.1 (the largest, 0.077, is the low-speed friction's first-order asymptote on 48
    cells). Tabulated errors ("err ...", "... error ...", "... diff", "... - 1") are below 0.2 (the
    largest, 0.15, that asymptote's error on the coarsest grid of the refinement)."""
    _, doc = _doc(quick_report)
    for f in doc["figures"]:
        for c in f["checks"]:
            assert math.isfinite(c["tolerance"]) and c["tolerance"] >= 0
            if c["kind"] == "max" and c["unit"] != "property":
                assert c["tolerance"] < 0.1, (f["key"], c["name"])
        for row in f["table"] or []:
            for k, v in row.items():
                if ("err" in k or k.endswith((" diff", "- 1")) or "imbalance" in k) and v is not None:
                    assert math.isfinite(v) and abs(v) < 0.2, (f["key"], k, v)


def test_merged_contacts_text_quotes_its_table_and_checks(quick_report):
    """The merged-contacts item's text quotes the numbers of its table and checks: the open strip widths,
    the successive-difference orders of the approach and the maximum pressure, and the fitted orders (to
    the digits printed)."""
    _, doc = _doc(quick_report)
    (f,) = [f for f in doc["figures"] if f["key"] == "merged_elastic"]
    text, table = f["text"], f["table"]
    strips = re.search(r"open strip widths (.*?)\. Successive", text)
    assert strips is not None
    assert [float(v) for v in strips.group(1).split(", ")] == pytest.approx(
        [r["open strip"] for r in table], rel=5e-4)
    succ = re.search(r"Successive-difference orders: approach: (.*?); max_pressure: (.*?)\. Fitted", text)
    assert succ is not None
    for group, col in ((1, "order D"), (2, "order p_max")):
        quoted = [float(v) for v in succ.group(group).split(", ")]
        tabled = [r[col] for r in table if isinstance(r[col], float)]  # NaN (no coarser pair) is "nan"
        assert quoted == pytest.approx(tabled, abs=0.005)
    fitted = re.search(r"\(k = 16\.\.\d+\): approach ([\d.-]+), max_pressure ([\d.-]+)\. Theory", text)
    assert fitted is not None
    orders = {c["name"].split(": ")[1].split(" (")[0]: c["value"]
              for c in f["checks"] if c["unit"] == "order"}
    assert float(fitted.group(1)) == pytest.approx(orders["order of approach"], abs=0.005)
    assert float(fitted.group(2)) == pytest.approx(orders["order of max pressure"], abs=0.005)


def test_load_sharing_checks_quote_the_tabled_loads(quick_report):
    """The load-sharing properties state the loads they judge: the elastic and the viscoelastic row's
    loads of the table (to the 5 decimals printed)."""
    _, doc = _doc(quick_report)
    (f,) = [f for f in doc["figures"] if f["key"] == "multi_loads"]
    basis = {c["name"]: c["basis"] for c in f["checks"]}
    for name, col in (
        ("elastic row: outer asperities carry more than the middle one", "elastic load"),
        ("viscoelastic row (De = 1): the leading asperity carries the most", "viscoelastic load"),
    ):
        quoted = re.match(r"loads (.*?); ", basis[name])
        assert quoted is not None, basis[name]
        assert [float(v) for v in quoted.group(1).split(", ")] == pytest.approx(
            [r[col] for r in f["table"]], abs=5e-6)


def test_validate_and_bench_help_name_their_command(capsys):
    """``--help`` of the two commands names them as the user types them (exit status 0)."""
    import validation.bench as bench

    assert report.main(["--help"]) == 0
    assert capsys.readouterr().out.startswith("usage: elastowear validate ")
    assert bench.main(["--help"]) == 0
    assert capsys.readouterr().out.startswith("usage: elastowear bench ")


def test_summit_counts_are_those_of_the_summit_scene_of_each_surface(quick_report):
    """The summits item's note counts the summits of the scene it solved: recomputed here by building the
    summit model of the same surface (its own scene, the load of the row)."""
    from elastowear.scene import load_scene
    from validation import summits

    _, doc = _doc(quick_report)
    (item,) = [f for f in doc["figures"] if f["key"] == "summits_vs_full"]
    label, table, coarsen, _ = summits._surfaces()[0]
    rows = [r for r in item["table"] if r["surface"] == label]
    assert rows
    for row in rows:
        scene = load_scene({"material": summits.MATERIAL, "surface": {**table, "model": "summits"},
                            "mesh": {"coarsen": coarsen, "cells": summits.SUMMIT_CELLS},
                            "sliding": {"pressure": row["pressure"]}, "output": {"want": ["contact"]}})
        assert row["note"] == f"{scene.asperities.n} summits"
        assert scene.asperities.n > 1
