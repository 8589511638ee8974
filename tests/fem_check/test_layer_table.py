"""``python -m fem_check.layer_table``: the reference table of a sphere on a layer (its load, its rows'
fields, the mesh sequence, the convergence entries and the thick-layer expansion), on coarse meshes."""

from __future__ import annotations

import json
import time

import pytest

from fem_check import HertzReference
from fem_check import layer_table as lt


def test_the_table_load_gives_the_hertz_radius_and_its_grid_is_increasing():
    for nu in lt.NUS:
        # Hertz: a^3 = 3 P R / (4 E*), to rounding
        assert HertzReference(lt.E, nu, lt.R, lt.hertz_load(nu)).a == pytest.approx(lt.A_HERTZ * lt.R,
                                                                                      rel=1e-12)
    for grid in (lt.RATIOS, lt.NUS, lt.MESHES):
        assert all(b > a for a, b in zip(grid[:-1], grid[1:], strict=True))  # one row per value
    with pytest.raises(ValueError, match="each double the last"):
        lt.table_row(5.0, 0.3, "bonded", (4, 6))


def test_a_row_on_three_meshes():
    """t/a = 5, bonded, nu = 0.3 on cells_per_radius 4, 8, 16: the fields of a row, h0 halving with each
    mesh, per-mesh seconds within the call's own time, an observed order from the three meshes, and the
    thick-layer expansion close to the FE values (the expansion's neglected terms and the coarse meshes'
    error: measured 1.1e-3 at most, bound 5e-3)."""
    t0 = time.perf_counter()
    row = lt.table_row(5.0, 0.3, "bonded", (4, 8, 16))
    elapsed = time.perf_counter() - t0
    assert list(row) == ["t_over_a", "nu", "base", "load", "hertz", *lt.QUANTITIES, "convergence", "mesh",
                         "seconds", "thick_layer_expansion"]
    assert row["base"] == "bonded" and row["load"] == pytest.approx(lt.hertz_load(0.3), rel=1e-15)
    mesh = row["mesh"]
    assert list(mesh) == ["cells_per_radius", "h0_over_a", "outer_radius_over_a", "elements", "dofs", "mixed"]
    assert mesh["cells_per_radius"] == [4, 8, 16]
    h0 = mesh["h0_over_a"]
    assert h0[1] == pytest.approx(h0[0] / 2, rel=1e-12) and h0[2] == pytest.approx(h0[1] / 2, rel=1e-12)
    assert mesh["outer_radius_over_a"] > 5.0  # beyond the layer's thickness
    assert len(row["seconds"]) == 3 and all(s > 0 for s in row["seconds"]) and sum(row["seconds"]) <= elapsed
    for q in lt.QUANTITIES:
        entry = row["convergence"][q]
        assert set(entry) == {"relative_change", "observed_order"} and entry["relative_change"] >= 0
    thick = row["thick_layer_expansion"]
    assert list(thick) == ["max_pressure", "contact_radius", "approach"]
    for q in thick:
        assert thick[q] == pytest.approx(row[q], rel=5e-3)


def test_main_prints_the_rows_as_json(capsys):
    assert lt.main(["--meshes", "4", "8", "--ratios", "5", "--nus", "0.3", "--bases", "frictionless"]) == 0
    captured = capsys.readouterr()
    (row,) = json.loads(captured.out)
    assert row["base"] == "frictionless"
    assert [row["t_over_a"], row["nu"]] == pytest.approx([5.0, 0.3], rel=1e-15)
    assert row["mesh"]["cells_per_radius"] == [4, 8]
    # two meshes: a relative change, no observed order
    assert all(set(e) == {"relative_change"} for e in row["convergence"].values())
    assert "nu=0.3 frictionless t/a=5.0:" in captured.err


def test_layer_solve_reports_each_stage_time():
    """``FemResult.timing`` of a layer solve: seconds of each stage, positive and within the call's own
    time (written to fem_summary.json)."""
    from fem_check import solve_indentation

    P = lt.hertz_load(0.3)
    t0 = time.perf_counter()
    res = solve_indentation(1.0, 0.3, 1.0, P, 4, thickness=0.5, base="bonded")
    elapsed = time.perf_counter() - t0
    assert {"mesh", "assemble", "factorise"} <= set(res.timing)
    assert all(isinstance(v, float) and 0 < v <= elapsed for v in res.timing.values())


def test_thick_layer_expansion_is_similar_under_scaling():
    """Lengths x 2 and the load x 4 (stresses unchanged, linear elasticity): the expansion's contact
    radius and approach double and its p0 is the same (to rounding, 1e-12 relative)."""
    from fem_check.layer_reference import thick_layer_contact

    for base in ("bonded", "frictionless"):
        one = thick_layer_contact(1.0, 0.3, 1.0, 0.01, 0.5, base)
        two = thick_layer_contact(1.0, 0.3, 2.0, 0.04, 1.0, base)
        assert two.a == pytest.approx(2 * one.a, rel=1e-12)
        assert two.approach == pytest.approx(2 * one.approach, rel=1e-12)
        assert two.p0 == pytest.approx(one.p0, rel=1e-12)


def test_every_public_name_of_fem_check_exists():
    """Each module's ``__all__`` names only what it defines (``from fem_check.X import *`` works)."""
    import importlib
    import pkgutil

    import fem_check

    for info in pkgutil.iter_modules(fem_check.__path__):
        mod = importlib.import_module(f"fem_check.{info.name}")
        for name in getattr(mod, "__all__", ()):
            assert hasattr(mod, name), (info.name, name)
