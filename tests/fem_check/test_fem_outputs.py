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
