"""Invariants of what users see (summary, API arrays) under rigid motions and relabelling of a scene.

* Translation by any (dx, dy) (the cell lattice is anchored at the mean of the centres,
  :func:`bem.plan.regions.lattice_origin`, so it moves with the scene): every coordinate output (asperity
  centres and extents, x of the maxima, the track, the pressure cells, the XZ plane's x) moves by exactly
  that, every other number (loads, areas, pressures, approach, mu, stresses, depths, wear) is unchanged
  to the solver tolerance.
* Mirror y -> -y: the same numbers, y coordinates negated, the shear stresses tau_xy and tau_yz on the
  mirrored plane negated (they are odd in y).
* Permutation of the asperity order: per-asperity results permuted, everything else unchanged.

Scenes: unequal radii with apex heights and a fatigue threshold (c-shorthand creep); a merged contact of
two unequal spheres (relaxation series shifted by WLF) with an explicit track; the resolved centres of
a generated random field; and two unequal spheres on a bonded layer.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import pytest

import elastowear as ew

WANT = ["contact", "stress_profile", "stress_xz", "wear"]
#: The contact solve converges the complementarity residual to 1e-8 (pipeline tol) relative to the load:
#: transformed scenes may stop at another iterate within it (measured: 1e-15 for rows and merged contacts,
#: 1.6e-9 x the maximum pressure for the field of five asperities).
REL = 1e-8
#: Coordinates move by exact multiples of h: differences are rounding of sums of O(1) lengths.
COORD = 1e-9

ROW = {
    "title": "row",
    "material": {"nu": 0.47, "E_long": 2.94, "c": 5.0, "lambdas": [0.3, 1.5, 0.06]},
    "asperities": {"radii": [1.0, 0.6, 1.4], "positions": [[-1.0, 0.0], [0.0, 0.0], [1.1, 0.05]],
                   "heights": [0.0, 0.002, -0.001]},
    "sliding": {"load": 0.12, "velocity": 1.25},
    "mesh": {"cells": 14},
    "stress": {"points": 30},
    "wear": {"path": 4.0, "threshold": 0.02},
    "output": {"want": WANT},
}
MERGED = {
    "title": "merged",
    "material": {"nu": 0.45,
                 "relaxation": {"E_inf": 2.9, "terms": [{"E": 6.0, "tau": 0.2}, {"E": 4.0, "tau": 1.0}]},
                 "temperature": 25.0, "wlf": {"C1": 17.44, "C2": 51.6, "T_ref": 20.0}},
    "asperities": {"radii": [1.0, 0.7], "positions": [[-0.12, 0.02], [0.1, -0.03]]},
    "sliding": {"load": 0.08, "velocity": 0.05},
    "mesh": {"cells": 14},
    "stress": {"points": 30, "track": 0.01},
    "wear": {"path": 3.0},
    "output": {"want": WANT},
}

#: two unequal spheres on a bonded layer with a fatigue threshold
LAYER = {
    "title": "layer",
    "material": {"nu": 0.45, "E_long": 1.3, "c": 4.0, "lambdas": [0.4], "thickness": 0.4},
    "asperities": {"radii": [1.0, 0.8], "positions": [[-0.5, 0.05], [0.6, -0.1]]},
    "sliding": {"load": 0.05, "velocity": 0.8},
    "mesh": {"cells": 14},
    "stress": {"points": 30},
    "wear": {"path": 3.0, "threshold": 0.02},
    "output": {"want": WANT},
}


def _field() -> dict[str, Any]:
    spec = {"title": "field", "material": {"nu": 0.47, "E_long": 2.94, "c": 3.0, "lambdas": [0.2]},
            "asperities": {"radius": 1.0, "random": {"count": 5, "side": 5.0, "min_distance": 1.5,
                                                     "height_std": 0.003, "radius_std": 0.2, "seed": 4}},
            "sliding": {"load": 0.15, "velocity": 1.0}, "mesh": {"cells": 12}, "stress": {"points": 30},
            "wear": {"path": 3.0}, "output": {"want": WANT}}
    asp = ew.load_scene(spec).asperities.resolved()
    spec["asperities"] = asp
    return spec


SCENES = {"row": lambda: copy.deepcopy(ROW), "merged": lambda: copy.deepcopy(MERGED), "field": _field,
          "layer": lambda: copy.deepcopy(LAYER)}


def _run(scene: dict[str, Any]) -> ew.Result:
    return ew.run(scene, progress=False)


def _run_h(scene: dict[str, Any]) -> float:
    from elastowear.scene import contact_plan

    return float(contact_plan(ew.load_scene(scene)).h)


def _moved(scene: dict[str, Any], dx: float, dy: float) -> dict[str, Any]:
    s = copy.deepcopy(scene)
    s["asperities"]["positions"] = [[x + dx, y + dy] for x, y in s["asperities"]["positions"]]
    if s["stress"].get("track") is not None:
        s["stress"]["track"] += dy
    return s


def _close(a: float, b: float, what: str) -> None:
    assert a == pytest.approx(b, rel=REL, abs=REL * 1e-3), what


def _same_numbers(base: ew.Result, other: ew.Result, perm: list[int], dx: float = 0.0, dy: float = 0.0,
                  sy: float = 1.0) -> None:
    """``other`` is ``base`` with asperity ``perm[i]`` of ``other`` = asperity ``i`` of ``base``, the scene
    moved by (dx, dy) after the mirror y -> sy y."""
    b, o = base.summary, other.summary
    for k in ("approach", "max_pressure", "contact_area", "friction_coefficient"):
        _close(o["contact"][k], b["contact"][k], f"contact.{k}")
    for i, j in enumerate(perm):
        ab, ao = b["contact"]["asperities"][i], o["contact"]["asperities"][j]
        for k in ("load", "contact_area", "max_pressure"):
            _close(ao[k], ab[k], f"asperity {i}: {k}")
        for k in ("x", "x_min", "x_max"):
            assert ao[k] == pytest.approx(ab[k] + dx, abs=COORD), f"asperity {i}: {k}"
        assert ao["y"] == pytest.approx(sy * ab["y"] + dy, abs=COORD)
    for sec in ("stress", "stress_xz"):
        for k in ("max_reduced_stress", "max_reduced_stress_over_E_long", "depth_of_max"):
            _close(o[sec][k], b[sec][k], f"{sec}.{k}")
        assert o[sec]["x_of_max"] == pytest.approx(b[sec]["x_of_max"] + dx, abs=COORD), f"{sec}.x_of_max"
        assert o[sec]["track"] == pytest.approx(sy * b[sec]["track"] + dy, abs=COORD), f"{sec}.track"
    for k in ("incubation_path", "first_layer_thickness", "steady_rate", "steady_rate_estimate"):
        _close(o["wear"][k], b["wear"][k], f"wear.{k}")
    assert len(o["wear"]["events"]) == len(b["wear"]["events"])
    # arrays
    pb, po = base.profile, other.profile
    np.testing.assert_allclose(po["depth"], pb["depth"], rtol=REL)
    np.testing.assert_allclose(po["sigma_p"], pb["sigma_p"], rtol=REL, atol=REL * pb["sigma_p"].max())
    np.testing.assert_allclose(po["x_of_max"], pb["x_of_max"] + dx, atol=COORD, rtol=0)
    xb, xo = base.stress_xz, other.stress_xz
    np.testing.assert_allclose(xo["x"], xb["x"] + dx, atol=COORD, rtol=0)
    np.testing.assert_allclose(xo["z"], xb["z"], rtol=REL)
    parity = np.array([1.0, 1.0, 1.0, sy, sy, 1.0])  # xx yy zz xy yz zx: xy, yz odd in y
    scale = REL * np.abs(xb["stress"]).max()
    np.testing.assert_allclose(xo["stress"], xb["stress"] * parity, rtol=REL, atol=scale)
    np.testing.assert_allclose(other.wear_curve["wear"], base.wear_curve["wear"], rtol=REL, atol=1e-9)
    # the pressure image: same cells at the moved (mirrored) positions
    h = b["contact"]["cell_size"]
    Pb, Po = base.pressure, other.pressure
    xr, yr = base.pressure_x[0], sy * base.pressure_y[0]  # lattice indices counted from one base cell
    ib = np.rint((base.pressure_x - xr) / h).astype(int), np.rint((sy * base.pressure_y - yr) / h).astype(int)
    io = (np.rint((other.pressure_x - dx - xr) / h).astype(int),
          np.rint((other.pressure_y - dy - yr) / h).astype(int))
    mb = {(i, j): Pb[a, c] for a, i in enumerate(ib[0]) for c, j in enumerate(ib[1]) if Pb[a, c] > 0}
    mo = {(i, j): Po[a, c] for a, i in enumerate(io[0]) for c, j in enumerate(io[1]) if Po[a, c] > 0}
    assert mb.keys() == mo.keys()
    pmax = max(mb.values())
    for key, v in mb.items():
        assert mo[key] == pytest.approx(v, rel=REL, abs=REL * pmax)


@pytest.fixture(scope="module")
def bases():
    return {name: _run(make()) for name, make in SCENES.items()}


@pytest.mark.parametrize("name", list(SCENES))
def test_translation_moves_coordinates_only(bases, name):
    scene = SCENES[name]()
    h = _run_h(scene)
    dx, dy = 7.3 * h + 0.0123, -3.6 * h - 0.0071  # no multiple of h: the lattice moves with the scene
    moved = _moved(scene, dx, dy)
    # the cell size depends on loads and radii, not on where they are (to rounding: the mean-field plan
    # sums the neighbours' point-load couplings in another order once the centres move)
    assert _run_h(moved) == pytest.approx(h, rel=1e-12)
    _same_numbers(bases[name], _run(moved), list(range(len(scene["asperities"]["positions"]))), dx, dy)


@pytest.mark.parametrize("name", ["row", "merged", "layer"])
def test_mirror_in_y(bases, name):
    scene = SCENES[name]()
    mirrored = copy.deepcopy(scene)
    mirrored["asperities"]["positions"] = [[x, -y] for x, y in scene["asperities"]["positions"]]
    if scene["stress"].get("track") is not None:
        mirrored["stress"]["track"] = -scene["stress"]["track"]
    _same_numbers(bases[name], _run(mirrored), list(range(len(scene["asperities"]["positions"]))), sy=-1.0)


@pytest.mark.parametrize("name", ["row", "field", "layer"])
def test_permuted_asperities(bases, name):
    scene = SCENES[name]()
    n = len(scene["asperities"]["positions"])
    order = list(np.random.default_rng(7).permutation(n))
    if order == list(range(n)):
        order = order[::-1]
    permuted = copy.deepcopy(scene)
    for key in ("positions", "radii", "heights"):
        if key in scene["asperities"]:
            permuted["asperities"][key] = [scene["asperities"][key][k] for k in order]
    # asperity i of the base is asperity order.index(i) of the permuted scene
    _same_numbers(bases[name], _run(permuted), [order.index(i) for i in range(n)])
