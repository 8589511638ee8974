"""Whole-scene checks before any work: magnitudes, lattice indices, cells and memory of every stage."""

from __future__ import annotations

import math
import os
import typing
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from bem.plan.regions import REGION_HALF_WIDTH
from bem.reference.hertz import Hertz
from elastowear.scene.base import CELL_BUDGET, scene_error
from elastowear.scene.stage_limits import check_stage_inputs, profile_depth

if TYPE_CHECKING:
    from elastowear.scene.model import Scene

#: Largest magnitude of any number in a scene: products and powers of larger numbers (Hertz: a^3 ~ P r / E*)
#: overflow double precision. (Tiny numbers are caught where they matter, by the derived Hertz checks.)
MAGNITUDE = 1e100
#: Largest lattice index (cells of size h from the origin) of any candidate region, profile depth or
#: XZ-plane point: up to 2^22 a cell centre i h is exact in float64 to i * 2^-53 < 5e-10 h, inside the
#: 1e-9 h tolerance the stress engines use to check that patches share one lattice.
MAX_LATTICE_INDEX = 1 << 22
#: Wanted outputs that run the stress engines, which allocate the dense lattice bounding box of each group
#: of nearby asperities (:mod:`bem.stress.groups`).
STRESS_WANTS = ("stress_profile", "stress_xz", "wear")
#: Largest dense bounding box (cells) of one group's candidate regions for the stress stages (about
#: 5 GiB at ``STRESS_BYTES_PER_CELL``; half the physical memory is the other limit).
STRESS_BOX_BUDGET = 100_000_000
#: Peak bytes per bounding-box cell of the stress stages (measured: 23.6 GiB asked for 4.6e8 cells, the
#: positions [[0, 0], [1e5, 0]] computed as one box).
STRESS_BYTES_PER_CELL = 56


def _physical_memory() -> int | None:
    """Bytes of physical memory, or ``None`` where the OS does not say."""
    try:
        return int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def _numbers(value: Any, key: str) -> typing.Iterator[tuple[str, float]]:
    """Every float inside ``value`` (dicts and lists walked) with its dotted key."""
    if isinstance(value, bool) or value is None:
        return
    if isinstance(value, float):
        yield key, value
    elif isinstance(value, Mapping):
        for k, v in value.items():
            yield from _numbers(v, f"{key}.{k}" if key else str(k))
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            yield from _numbers(v, f"{key}[{i}]")


def stress_box_cells(centres: np.ndarray, half_width: float, h: float, depth: float) -> float:
    """Cells (count) of the largest dense lattice box the stress stages build: the candidate regions
    (``centres`` (n, 2) +- ``half_width``, length) grouped as :func:`bem.plan.box_groups.group_boxes` groups
    the solved patches (grouping distance :data:`bem.plan.box_groups.SEPARATION_FACTOR` times the larger
    of ``depth`` and a region's side), each group's box in cells of side ``h``."""
    from bem.plan.box_groups import SEPARATION_FACTOR, group_boxes

    lo, hi = centres - half_width, centres + half_width
    labels = group_boxes(lo, hi, SEPARATION_FACTOR * max(depth, 2.0 * half_width))
    order = np.argsort(labels, kind="stable")
    cuts = np.flatnonzero(np.diff(labels[order])) + 1
    starts = np.concatenate([[0], cuts])
    glo = np.minimum.reduceat(lo[order], starts, axis=0)
    ghi = np.maximum.reduceat(hi[order], starts, axis=0)
    return float(np.max(np.prod((ghi - glo) / h + 1.0, axis=1)))


def check_resources(scene: Scene) -> dict[str, Any]:
    """Range and resource checks of a whole scene, done before any planning or computation; cheap (O(n)
    in the number of asperities, no grid is built).

    Raises the scene validation error naming the key that sets the limit:

    * any number with ``|v| > MAGNITUDE`` (``wear.window = inf`` allowed); a derived Hertz radius, pressure,
      approach or cell size that is not a positive finite number;
    * ``asperities.count`` (or the number of ``positions``): n (mesh.cells - 1)^2 candidate cells, a lower
      bound of the contact plan, above the solver's budget ``CELL_BUDGET``;
    * ``asperities.positions`` / ``spacing``: a centre more than ``MAX_LATTICE_INDEX`` cells from the
      origin; with stress stages wanted, a group's lattice box (:func:`stress_box_cells`) above
      ``STRESS_BOX_BUDGET`` cells or (``STRESS_BYTES_PER_CELL`` each) above half the physical memory;
    * ``stress.depth`` / ``wear.window`` deeper than ``MAX_LATTICE_INDEX`` cells;
    * the stress and wear stages' own inputs (:func:`elastowear.scene.stage_limits.check_stage_inputs`:
      ``stress.depth``, ``stress.track``, ``wear.initial_damage``, ``wear.path``).

    Returns the estimates: ``cell_size``, ``contact_cells_min``, ``stress_box_cells``, ``stress_bytes``,
    ``wear_nodes``.
    """
    for key, v in _numbers(scene.model_dump(by_alias=True, exclude={"title"}), ""):
        if key == "wear.window" and math.isinf(v):
            continue
        if abs(v) > MAGNITUDE:
            raise scene_error(key, v, f"|value| > {MAGNITUDE:g}: beyond what the computation can represent "
                               "(products and powers of such numbers overflow); rescale the units")
    asp, n, cells = scene.asperities, scene.asperities.n, scene.mesh.cells
    count_key = ("asperities.random.count" if asp.random is not None else
                 "asperities.count" if asp.positions is None else "asperities.positions")
    lower = n * (cells - 1) ** 2
    if lower > CELL_BUDGET:
        n_max = CELL_BUDGET // (cells - 1) ** 2
        raise scene_error(count_key, f"a list of {n} centres" if asp.positions is not None else n,
                           f"{n} asperities at mesh.cells = {cells} need at least n (mesh.cells - 1)^2 = "
                           f"{lower:.3g} candidate cells, more than the budget of {CELL_BUDGET:.0e}; allowed "
                           f"at this mesh.cells: at most {n_max} asperities (or lower mesh.cells)")
    load, r = scene.sliding.load, asp.mean_radius()
    try:
        mat = scene.material.build()
        hz = Hertz(load / n, r, mat.E_star_long), Hertz(load / n, r, mat.E_star)
        derived_values = [mat.E_star_long, mat.E_star, *(q for h_ in hz for q in (h_.a, h_.p0, h_.approach))]
    except (ArithmeticError, ValueError) as exc:
        raise scene_error("sliding.load", load, f"the Hertz estimate of the contact fails ({exc}) with "
                           f"asperities.radius = {r:g} and the material's moduli; rescale the units"
                           ) from None
    a = hz[0].a
    h = 2.0 * a / cells
    if not all(math.isfinite(q) and q > 0.0 for q in [*derived_values, h]):  # e.g. an underflow
        raise scene_error("sliding.load", load, f"with asperities.radius = {r:g} and the material's "
                           f"moduli the Hertz contact radius {a:.4g} / pressure {hz[0].p0:.4g} / cell size "
                           f"{h:.4g} is not a positive finite number; rescale the units")
    c = asp.centres()
    hw = REGION_HALF_WIDTH * a
    where_key = ("asperities.random.side" if asp.random is not None else
                 "asperities.positions" if asp.positions is not None else "asperities.spacing")
    where_val = (asp.random.side if asp.random is not None else
                 asp.positions if asp.positions is not None else asp.spacing)
    far = float(np.max(np.abs(c))) + hw
    if far / h > MAX_LATTICE_INDEX:
        raise scene_error(where_key, where_val,
                           f"a candidate region reaches {far:.4g} from the origin = {far / h:.3g} "
                           f"cells of the lattice (cell size h = {h:.4g} at mesh.cells = {cells}); the "
                           f"lattice holds at most {MAX_LATTICE_INDEX} cells from the origin (float64 "
                           f"exactness); allowed: centres within {MAX_LATTICE_INDEX * h - hw:.4g} of the "
                           "origin, or a coarser cell (lower mesh.cells; h follows from the Hertz contact "
                           "radius of sliding.load, asperities.radius and the moduli)")
    stress = any(w in scene.output.want for w in STRESS_WANTS)
    box = stress_box_cells(c, hw, h, profile_depth(scene, a)) if stress else 0.0
    mem = _physical_memory()
    need = box * STRESS_BYTES_PER_CELL
    if stress and (box > STRESS_BOX_BUDGET or (mem is not None and need > 0.5 * mem)):
        wanted = ", ".join(w for w in STRESS_WANTS if w in scene.output.want)
        raise scene_error(where_key, where_val,
                           f"the stress stages (output.want has {wanted}) work on the dense lattice box "
                           f"around each group of nearby asperities: the largest holds {box:.3g} cells "
                           f"(~{need / 2**30:.3g} GiB), at most {STRESS_BOX_BUDGET:.3g} cells"
                           + (f" and half the physical memory ({mem / 2**31:.3g} GiB)" if mem else "")
                           + "; allowed: asperities closer together or farther apart (groups farther than "
                           "the grouping distance are computed separately), a lower mesh.cells, or "
                           "output.want without stress_profile, stress_xz and wear")
    deep = [("stress.depth", scene.stress.depth)]
    if "wear" in scene.output.want and math.isfinite(scene.wear.window_used()):
        deep.append(("wear.window", scene.wear.window_used()))
    for key, depth in deep:
        if depth is not None and (far + depth) / h > MAX_LATTICE_INDEX:
            raise scene_error(key, depth, f"{depth / h:.3g} cells of size h = {h:.4g} deep (mesh.cells = "
                               f"{cells}); the stress grids hold at most {MAX_LATTICE_INDEX} cells from "
                               f"the origin; allowed: at most {max(0.0, MAX_LATTICE_INDEX * h - far):.4g}")
    stages = check_stage_inputs(scene, h, hz[0])
    return {"cell_size": h, "contact_cells_min": lower, "stress_box_cells": box if stress else 0.0,
            "stress_bytes": need if stress else 0.0, **stages}


# -- error formatting ---------------------------------------------------------------------------------
