"""Load-controlled frictionless contact of rigid spherical asperities sliding over a viscoelastic
half-space (steady state in the asperities' frame; conventions in :mod:`bem.conventions`).

Unknowns: the cell pressures ``p >= 0`` of all candidate regions and the common approach ``D``; given:
the total load ``P``. Conditions: gap ``g = A p + f - D >= 0``, ``p g = 0``, ``h^2 sum p = P``.

The dense and fast solvers share one active-set iteration (cells with negative pressure leave the
contact set, cells that penetrate join it; on each set the linear system ``A_SS p_S - D = -f_S``,
``h^2 sum p_S = P`` is solved to the tolerance):

* ``method="dense"``: the paper's method, the assembled matrix and an LU factorisation per active set
  (reference; small problems).
* ``method="pk"``: Polonsky & Keer's projected conjugate gradients (symmetric operators only), the
  standard elastic baseline for benchmarks.
* ``method="fast"``: the active-set iteration matrix-free: FFT products on the active cells' bounding box,
  GMRES preconditioned by the circulant inverse of the operator (suits the non-symmetric viscoelastic
  operator as well as the symmetric elastic one), warm-started across active sets.

A large fast solve starts from a solve on a 4x coarser lattice (nested iteration), which cuts the
active-set iterations of viscoelastic problems, whose contact is far from the Hertz initial guess.

All end by checking complementarity on the full candidate set; a solve that does not converge raises
:class:`ContactError` with the residual and the iteration count.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from bem.grid import PressurePatch
from bem.material.viscoelastic import Material
from bem.operator.contact_operator import ContactOperator
from bem.plan.regions import Plan, lattice_origin, plan_regions, small_region
from bem.solver.active_set import (
    LOOSE_RTOL,
    LOOSE_RTOL_DELAYED,
    DenseSystem,
    FastSystem,
    Iterate,
    active_set_solve,
    edges_touched,
    transfer_pressure,
)
from bem.solver.polonsky_keer import polonsky_keer_solve
from bem.solver.solution import AsperityResult, ContactError, ContactModelError, ContactSolution

#: Most region enlargements after a converged active-set iteration before giving up (an iterate that
#: reaches a region side grows it at once; those growths are bounded by MAX_ACTIVE_SET_ITERATIONS).
MAX_GROWTH = 8
#: Nested iteration: a fast solve with at least this many candidate cells first solves the same problem
#: with PREDICTOR_COARSENING times coarser cells and starts from that active set and pressure. The Hertz
#: initial guess is good for symmetric (elastic) operators, so there the predictor pays only on grids
#: PREDICTOR_SYMMETRIC_FACTOR times larger (measured with benchmarks/bench_contact.py).
PREDICTOR_MIN_CELLS = 10_000
PREDICTOR_SYMMETRIC_FACTOR = 10
PREDICTOR_COARSENING = 4
PREDICTOR_MIN_COARSE = 8
#: An expected contact radius above this fraction of its sphere radius is first solved on the coarse grid
#: (a contact reaching the sphere radius is refused there, cheaply).
CHECK_RADIUS_RATIO = 0.7
#: The final complementarity residual a solve accepts, in units of its tolerance ``tol``.
ACCEPTANCE = 100.0


def _prolong(patches: list[PressurePatch], plan: Plan) -> list[np.ndarray]:
    """Coarse-grid pressures sampled at the fine regions' cell centres (nearest coarse cell): the
    predicted active set and warm start of a fine solve."""
    out = []
    for r in plan.regions:
        x, y = r.x(plan.h), r.y(plan.h)
        p = np.zeros((r.nx, r.ny))
        for patch in patches:
            ix = np.rint((x - patch.x0) / patch.h).astype(int)
            iy = np.rint((y - patch.y0) / patch.h).astype(int)
            okx = (ix >= 0) & (ix < patch.p.shape[0])
            oky = (iy >= 0) & (iy < patch.p.shape[1])
            if okx.any() and oky.any():
                p[np.ix_(okx, oky)] += patch.p[np.ix_(ix[okx], iy[oky])]
        out.append(p)
    return out


def _asperity_results(plan: Plan, p: list[np.ndarray], owners: list[tuple[np.ndarray, np.ndarray]]
                      ) -> list[AsperityResult]:
    """Per-asperity figures, a cell counting for the asperity whose surface is lowest there, half for each
    of two equally low ones (vectorised over cells with bincount; the centre-line extent per asperity from
    the region holding its centre)."""
    s, h = plan.system, plan.h
    n = s.n
    load, area, fric = np.zeros(n), np.zeros(n), np.zeros(n)
    pmax = np.zeros(n)
    for r, pr, (ow, tie) in zip(plan.regions, p, owners, strict=True):
        pv = pr.ravel()
        X = np.repeat(r.x(h), r.ny)
        t = tie.ravel()
        shared = t >= 0
        for o, wgt in ((ow.ravel(), np.where(shared, 0.5, 1.0)), (t[shared], 0.5)):
            pw = pv if o.size == pv.size else pv[shared]
            xw = X if o.size == X.size else X[shared]
            load += np.bincount(o, weights=pw * wgt, minlength=n)
            area += np.bincount(o, weights=(pw > 0) * wgt, minlength=n)
            fric += np.bincount(o, weights=pw * wgt * (xw - s.centres[o, 0]) / s.radii[o], minlength=n)
            np.maximum.at(pmax, o, pw)
    out = []
    where = {}
    for index, r in enumerate(plan.regions):
        for m in r.members:
            where[m] = index
    for k in range(n):
        cx, cy = s.centres[k]
        x_min = x_max = cx
        q = where.get(k)
        if q is not None and load[k] > 0:
            r = plan.regions[q]
            row = int(np.clip(np.rint(cy / h) - r.j0, 0, r.ny - 1))
            mine = (owners[q][0][:, row] == k) | (owners[q][1][:, row] == k)
            line = np.where(mine, p[q][:, row], 0.0)
            on = np.flatnonzero(line > 0)
            if len(on):
                x = r.x(h)
                x_min, x_max = _edge(x, line, on[0], -1), _edge(x, line, on[-1], +1)
        out.append(AsperityResult(
            x=float(cx), y=float(cy), load=float(load[k] * h * h), contact_area=float(area[k] * h * h),
            max_pressure=float(pmax[k]), x_min=float(x_min), x_max=float(x_max),
            friction_force=float(fric[k] * h * h),
        ))
    return out


def _contact_reach(plan: Plan, p: list[np.ndarray], owners: list[tuple[np.ndarray, np.ndarray]]
                   ) -> np.ndarray:
    """Largest distance (length) from each asperity's centre to the far edge of a loaded cell it owns."""
    s, h = plan.system, plan.h
    reach = np.zeros(s.n)
    for r, pr, (ow, _) in zip(plan.regions, p, owners, strict=True):
        on = pr > 0
        if not on.any():
            continue
        ii, jj = np.nonzero(on)
        o = ow[ii, jj]
        d = np.hypot((r.i0 + ii) * h - s.centres[o, 0], (r.j0 + jj) * h - s.centres[o, 1]) + h / np.sqrt(2)
        np.maximum.at(reach, o, d)
    return reach


def _edge(x: np.ndarray, line: np.ndarray, k: int, step: int) -> float:
    """Contact edge beyond the last loaded cell ``k``: ``p^2`` is linear in the distance to a smooth
    contact edge, so extrapolate ``p^2`` through the last two loaded cells to zero (within one cell)."""
    h = abs(x[1] - x[0])
    j = k - step
    if 0 <= j < len(line) and line[j] > line[k]:
        s = line[k] ** 2 / (line[j] ** 2 - line[k] ** 2)
        return float(x[k] + step * h * min(max(s, 0.0), 1.0))
    return float(x[k] + step * 0.5 * h)


def solve_contact(
    material: Material,
    radius: float | np.ndarray,
    centres: np.ndarray,
    load: float,
    velocity: float,
    *,
    cells: float = 48,
    method: str = "fast",
    tol: float = 1e-8,
    half_width: float | None = None,
    long_range: bool = True,
    progress: Callable[[int, float, int], None] | None = None,
    heights: np.ndarray | None = None,
) -> ContactSolution:
    """Solve the steady sliding contact of spheres of radius ``radius`` (one value or one per asperity) at
    ``centres`` ((n, 2), length) with apex ``heights`` (length, default equal) under total ``load`` (force)
    at ``velocity`` (length/time; 0 = fully relaxed).

    ``cells``: cells across the mean expected contact diameter (sets ``h``;
    :func:`bem.plan.regions.plan_regions`; the lattice is anchored at the mean of the centres,
    :func:`bem.plan.regions.lattice_origin`, so a moved scene is the same discrete problem);
    ``half_width``: initial half-width of each touching asperity's square candidate region (length; default
    from the expected contact), grown automatically when the contact reaches a side and merged with
    regions it reaches; ``tol``: relative tolerance of the linear solves and of the final complementarity
    check; ``long_range``: use the far-pair approximation (:mod:`bem.operator.contact_operator`).
    ``progress(iteration, residual, active_cells)`` is called per iteration. Raises
    :class:`ContactModelError` when a solved contact reaches its sphere radius, ``ValueError`` for bad
    parameters and :class:`ContactError` when a solve does not converge.
    """
    if method not in ("fast", "dense", "pk"):
        raise ValueError(f"method = {method!r}: allowed 'fast', 'dense' or 'pk' (elastic only)")
    if method == "pk" and not (material.is_elastic or velocity == 0.0):
        raise ValueError("method = 'pk' (Polonsky-Keer CG) needs a symmetric operator: elastic or velocity 0")
    if not (velocity >= 0 and not np.isnan(velocity)):
        raise ValueError(f"velocity = {velocity!r}: must be >= 0")
    if not (0 < tol < 1e-2):
        raise ValueError(f"tol = {tol!r}: must be in (0, 1e-2)")
    origin = lattice_origin(centres)
    # centres that are not a finite (n, 2) array give origin 0 and reach the plan's own check unchanged
    local = np.asarray(centres, dtype=float) - origin if origin.any() else centres
    return _solve_in_frame(material, radius, local, load, velocity, cells=cells, method=method, tol=tol,
                           half_width=half_width, long_range=long_range, progress=progress, heights=heights,
                           origin=origin)


def _solve_in_frame(
    material: Material,
    radius: float | np.ndarray,
    centres: np.ndarray,
    load: float,
    velocity: float,
    *,
    cells: float,
    method: str,
    tol: float,
    half_width: float | None,
    long_range: bool,
    progress: Callable[[int, float, int], None] | None,
    heights: np.ndarray | None,
    origin: np.ndarray,
) -> ContactSolution:
    """:func:`solve_contact` with ``centres`` in the lattice frame (the scene's minus ``origin``); the
    patches and asperity figures are returned in the scene's coordinates."""
    plan = plan_regions(material, radius, centres, load, cells=cells, half_width=half_width,
                        velocity=velocity, heights=heights)
    # Initial approach: between the expected and the instantaneous one for a viscoelastic operator, whose
    # contact is smaller at its leading edge than the estimate. The first active set: each asperity's Hertz
    # contact at its own expected local approach (Plan.start_approach).
    d_ref = float(np.sqrt(plan.expected_approach * plan.instantaneous_approach))
    start_approach = plan.start_approach
    p_init = None
    symmetric = material.is_elastic or velocity == 0.0 or not np.isfinite(velocity)
    threshold = PREDICTOR_MIN_CELLS * (PREDICTOR_SYMMETRIC_FACTOR if symmetric else 1)
    # A contact expected near its sphere radius is checked on the coarse grid first: a scene beyond the
    # model is then refused after a cheap solve.
    near_limit = float(np.max(plan.expected_radius / plan.system.radii)) >= CHECK_RADIUS_RATIO
    large = plan.cells >= threshold and cells / PREDICTOR_COARSENING >= PREDICTOR_MIN_COARSE
    if method == "fast" and (large or (near_limit and cells > PREDICTOR_MIN_COARSE)):
        coarse = _solve_in_frame(
            material, radius, centres, load, velocity,
            cells=max(PREDICTOR_MIN_COARSE, cells / PREDICTOR_COARSENING), method="fast",
            tol=max(tol, 1e-6), half_width=None, long_range=long_range, progress=None, heights=heights,
            origin=np.zeros(2),
        )
        p_init = _prolong(coarse.patches, plan)
    its = lin = products = 0
    radii = plan.system.radii
    state: Iterate | None = None
    system = None
    growth = 0
    while True:
        op = ContactOperator(material, velocity, plan, long_range=long_range)
        surf = [plan.surface(r) for r in plan.regions]
        f = [sf[0] for sf in surf]
        owners = [(sf[1], sf[2]) for sf in surf]
        recess = [plan.system.recess[ow] for ow, _ in owners]
        local = [start_approach[ow] for ow, _ in owners]
        early = None
        if method == "pk":
            p, D, it, li, resid = polonsky_keer_solve(op, f, load, p_init, recess, local, tol, progress)
            its += it
            lin += li
        else:
            system = DenseSystem(op) if method == "dense" else FastSystem(
                op, tol, previous=system if isinstance(system, FastSystem) else None)
            if state is None:
                loose = LOOSE_RTOL if symmetric else LOOSE_RTOL_DELAYED
                state = Iterate.start(f, recess, local, p_init, d_ref, loose,
                                       graded=not symmetric)
            state, resid, early = active_set_solve(op, system, f, load, state, d_ref, tol, progress)
            p, D, its, lin = state.p, state.D, state.iterations, state.linear
        products += op.products
        if early is None:
            reach = _contact_reach(plan, p, owners)
            over = np.flatnonzero(reach >= radii)
            if len(over):
                k = int(over[np.argmax(reach[over] / radii[over])])
                raise ContactModelError(k, float(reach[k]), float(radii[k]))
        # grow every region the pressure reaches a side of (early: as soon as an iterate does, and iterate on,
        # bounded by the iteration cap)
        touched = early if early is not None else [edges_touched(pr) for pr in p]
        new_regions = [r.grown(sd) if any(sd) else r for r, sd in zip(plan.regions, touched, strict=True)]
        changed = any(any(sides) for sides in touched)
        if early is None:
            # A recessed asperity without a region carries nothing while its apex stays above the approach
            # (the surface only deflects into the body, w >= 0); otherwise it gets a region and is solved.
            for k in plan.unplanned:
                if plan.system.recess[k] <= D:
                    new_regions.append(small_region(plan, int(k)))
                    changed = True
            if not changed:
                break
            growth += 1
            if growth > MAX_GROWTH:
                raise ContactError("the candidate regions kept growing", resid, its)
        old = plan.regions
        plan = plan.with_regions(new_regions)
        if state is None:
            p_init = transfer_pressure(p, old, plan.regions)
        else:
            state = state.moved(old, plan.regions)
            if state.solved:
                # Solved on the old plan: checked on the grown one first (new cells may penetrate), and
                # solved again to the tolerance on the new operator before the iteration can end.
                state.rtol = state.loose
    if not (resid <= max(ACCEPTANCE * tol, 1e-9) and np.isfinite(D)):
        raise ContactError("complementarity check failed", resid, its)
    h = plan.h
    ox, oy = float(origin[0]), float(origin[1])
    patches = [PressurePatch(r.i0 * h + ox, r.j0 * h + oy, h, pr)
               for r, pr in zip(plan.regions, p, strict=True)]
    asperities = [replace(a, x=a.x + ox, y=a.y + oy, x_min=a.x_min + ox, x_max=a.x_max + ox)
                  for a in _asperity_results(plan, p, owners)]
    return ContactSolution(
        h=h, radius=float(radii.mean()), patches=patches, asperities=asperities,
        approach=D, load=float(load), iterations=its, residual=resid, converged=True, method=method,
        linear_iterations=lin, far_pairs=op.far_pair_count, plan=plan, symmetric=symmetric, tol=tol,
        products=products, origin=(ox, oy),
    )
