"""Files written by write_outputs: summary keys, a pyvista-readable triangle6 VTU, PNGs, no temporaries."""

import json

import numpy as np
import pytest

from fem_check import solve_indentation, write_outputs
from fem_check.solver import ContactNotConverged, _active_set

pv = pytest.importorskip("pyvista")


def test_write_outputs(tmp_path):
    res = solve_indentation(1.0, 0.47, 1.0, 0.05, cells_per_radius=4)
    summary = write_outputs(res, tmp_path)
    on_disk = json.loads((tmp_path / "fem_summary.json").read_text())
    for key in (
        "max_pressure",
        "contact_radius",
        "approach",
        "max_reduced_stress",
        "depth_of_max",
        "dofs",
        "timing",
    ):
        assert on_disk[key] == summary[key]
    assert on_disk["max_pressure"] == res.max_pressure and on_disk["dofs"] == res.dofs
    grid = pv.read(tmp_path / "fem.vtu")
    assert grid.n_cells == res.params["elements"]
    assert set(np.unique(grid.celltypes)) == {22}  # VTK_QUADRATIC_TRIANGLE
    assert grid.n_points == res.field.points.shape[1]
    vm = np.asarray(grid.point_data["stress_von_mises"])
    assert np.allclose(vm, res.field.stress["von_mises"], rtol=1e-12, atol=0)  # the same array
    for name in summary["files"]:
        assert (tmp_path / name).stat().st_size > 0
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_unconverged_active_set_raises():
    """Two nodes, the second wrongly assumed open: one iteration is not enough and must raise."""
    S = np.array([[2.0, 1.0], [1.0, 2.0]])
    c = np.array([1.0, 1.0])
    rhs = np.array([0.0, 0.0])
    with pytest.raises(ContactNotConverged, match="iterations"):
        _active_set(S, c, rhs, 1.0, np.array([True, False]), max_iter=1)
    lam, D, G, its, residual = _active_set(S, c, rhs, 1.0, np.array([True, False]))
    assert its == 2 and np.all(lam > 0) and np.allclose(G, 0.0, rtol=0, atol=1e-14)  # measured 0.0


def test_unconverged_error_carries_its_residual_and_iterations():
    """``ContactNotConverged`` keeps the last residual and the iteration count it reports."""
    S = np.array([[2.0, 1.0], [1.0, 2.0]])
    with pytest.raises(ContactNotConverged) as err:
        _active_set(S, np.array([1.0, 1.0]), np.zeros(2), 1.0, np.array([True, False]), max_iter=1)
    assert err.value.iterations == 1
    assert isinstance(err.value.residual, float) and err.value.residual > 0
    assert f"(residual {err.value.residual:.3e} after 1 iterations)" in str(err.value)



def test_plots_are_scaled_by_the_hertz_radius_and_labelled(tmp_path, monkeypatch):
    """The pressure plot shows Hertz's closed form (labelled "Hertz") and the FE multiplier against r / a,
    in units of p0; the von Mises map's triangulation is (r / a, depth / a), depth downward, so the mesh
    spans [0, domain_radii] on both axes; the summary file is indented JSON, one key per line."""
    import matplotlib.pyplot as plt
    from matplotlib.tri import Triangulation

    import fem_check.output as output

    close, figures, grids = plt.close, [], []
    monkeypatch.setattr(plt, "close", figures.append)

    def recording_triangulation(x, y, triangles):
        grids.append((np.asarray(x), np.asarray(y), np.asarray(triangles)))
        return Triangulation(x, y, triangles)

    monkeypatch.setattr(output, "Triangulation", recording_triangulation)
    E, nu, R, P, n = 1.0, 0.47, 1.0, 0.05, 4
    res = solve_indentation(E, nu, R, P, cells_per_radius=n)
    try:
        write_outputs(res, tmp_path)
    finally:
        monkeypatch.undo()
        for fig in figures:
            close(fig)
    pressure_ax = figures[0].axes[0]
    assert [t.get_text() for t in pressure_ax.get_legend().get_texts()] == ["Hertz", "FE multiplier"]
    assert (pressure_ax.get_xlabel(), pressure_ax.get_ylabel()) == ("r / a_Hertz", "p / p0_Hertz")
    hertz, fe = pressure_ax.get_lines()[:2]
    x, y = (np.asarray(v) for v in hertz.get_data())
    assert x[0] == 0.0 and x[-1] == pytest.approx(1.5) and y[0] == pytest.approx(1.0, rel=1e-12)
    assert np.all(y[x > 1.0] == 0.0)
    # the default mesh puts vertices h0 = a / n apart, so the FE points sit at k / n
    assert np.allclose(fe.get_xdata(), np.arange(len(res.r_nodes)) / n, rtol=0, atol=1e-9)
    ((gx, gy, tri),) = grids
    assert gx.min() == 0.0 and gx.max() == pytest.approx(20.0, rel=1e-9)  # domain_radii = 20
    assert gy.min() == 0.0 and gy.max() == pytest.approx(20.0, rel=1e-9)
    corners = np.stack([gx[tri], gy[tri]])
    assert len(tri) > 0 and corners.max() <= 3.0 + 1e-9  # only the window (0..3 a)^2 is drawn
    text = (tmp_path / "fem_summary.json").read_text()
    lines = text.splitlines()
    assert lines[0] == "{" and lines[-1] == "}"
    assert '\n  "max_pressure": ' in text and '\n  "dofs": ' in text
    assert len(lines) > len(json.loads(text))
