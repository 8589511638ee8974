"""validation.layers.edge_radius: the BEM's contact radius below its cell size from the pressure's
square-root edge, on Hertz's pressure sampled at cell centres and on solved contacts (the half-space
against Hertz, a thick layer against Hertz with the layer's curvature correction)."""

from __future__ import annotations

from functools import cache
from types import SimpleNamespace

import numpy as np
import pytest

from bem.grid import PressurePatch
from bem.material.viscoelastic import Material
from bem.solver.contact import solve_contact
from fem_check.layer_reference import thick_layer_contact
from validation.layers import A_HERTZ, RADIUS, E, _load, edge_radius

NU = 0.3


def test_exact_for_hertz_sampled_on_the_lattice():
    """p^2 of Hertz is linear in r^2, so the degree-2 fit returns the radius to rounding from any edge
    guess within the band."""
    h = 2.0 * A_HERTZ / 24
    x = h * np.arange(-16, 17)
    X, Y = np.meshgrid(x, x, indexing="ij")
    p = np.sqrt(np.clip(1.0 - (X**2 + Y**2) / A_HERTZ**2, 0.0, None))
    centre = SimpleNamespace(x=0.0, y=0.0)
    sol = SimpleNamespace(patches=[PressurePatch(x[0], x[0], h, p)], asperities=[centre])
    for guess in (0.97 * A_HERTZ, A_HERTZ, 1.02 * A_HERTZ):
        assert edge_radius(sol, guess) == pytest.approx(A_HERTZ, rel=1e-10)


@cache
def _radius(cells: int, thickness: float | None) -> float:
    sol = solve_contact(Material(E=E, nu=NU, thickness=thickness), RADIUS, np.zeros((1, 2)), _load(NU), 0.0,
                        cells=cells, tol=1e-10)
    a = sol.asperities[0]
    return edge_radius(sol, 0.5 * (a.x_max - a.x_min))


@pytest.mark.parametrize("thickness", [None, 10.0 * A_HERTZ])
def test_solved_edge_radius_converges_to_hertz_and_the_thick_limit(thickness):
    """Measured on the half-space +2.0e-3 / +6.2e-4 / +1.8e-4 at 24 / 48 / 96 cells (order 1.7), the
    layer t = 10 a against the thick-layer expansion (own error 1e-2 of its shift) the same to 3e-6;
    asserted 1.5e-3 at 48 cells and order > 1.2."""
    if thickness is None:
        exact, own = A_HERTZ, 0.0
    else:
        ref = thick_layer_contact(E, NU, RADIUS, _load(NU), thickness, "bonded")
        exact, own = ref.a, 1e-2 * abs(ref.a / A_HERTZ - 1.0)
    e24, e48, e96 = (_radius(c, thickness) / exact - 1.0 for c in (24, 48, 96))
    assert abs(e48) < 1.5e-3 + own
    assert np.log2(abs(e24 - e48) / abs(e48 - e96)) > 1.2


def test_the_layers_item_marks_each_base_as_its_plot_titles_say(monkeypatch, tmp_path):
    """The item's table and plot for both bases, from stand-in figures of the two methods (the logic of
    the item, not the solvers): one row per case, the BEM point drawn with the marker the titles name for
    its base ("o bonded, s frictionless"), the FEM point with "x", and the errors recomputed."""
    import validation.layers as layers
    from validation import cases

    def figures(offset: float):
        def fn(t_over_a, nu, base, cells):
            return {q: (1.0 + k) * (1.0 + offset / cells) for k, q in enumerate(layers.QUANTITIES)}
        return fn

    drawn = []
    monkeypatch.setattr(layers, "QUICK_CASES", [(1.0, 0.3, "bonded"), (2.0, 0.47, "frictionless")])
    monkeypatch.setattr(layers, "bem_case", figures(0.1))
    monkeypatch.setattr(layers, "fem_case", figures(-0.1))
    monkeypatch.setattr(layers, "save", lambda fig, out, name: drawn.append(fig) or name)
    (fig,) = layers.section(cases.Mode(True), tmp_path)
    assert [(r["t/a"], r["base"]) for r in fig.table] == [(1.0, "bonded"), (2.0, "frictionless")]
    for row in fig.table:
        scale = layers.grid_scale(row["t/a"])
        b = 1.0 + 0.1 / round(layers.BEM_CELLS[-1] * scale)
        f = 1.0 - 0.1 / round(layers.FEM_CELLS[-1] * scale)
        assert row["approach BEM"] == pytest.approx(3.0 * b, rel=1e-15)
        assert row["approach diff"] == pytest.approx(abs(b - f) / f, rel=1e-12)
    (plot,) = drawn
    for ax in plot.axes:
        if not ax.lines:
            continue
        assert "o bonded, s frictionless" in ax.get_title()
        markers = [ln.get_marker() for ln in ax.lines]
        assert markers == ["o", "x", "s", "x"]
        assert [ln.get_xdata()[0] for ln in ax.lines] == [1.0, 1.0, 2.0, 2.0]
