"""Load-controlled frictionless contact of a rigid height map sliding over the viscoelastic half-space
(physics.md §3, §8): the steady state in the map's frame, piecewise-constant pressure per pixel.

Frame and signs: :mod:`bem.conventions` (``x`` = sliding direction = array axis 0, the map moves in ``+x``).
Heights point toward the elastomer (the highest point touches first): the rigid surface is
``f = max h - h >= 0`` below its highest point, and the gap is ``g = f - D + w`` with ``w = A p`` the
displacement (:mod:`bem.surface.operator`) and ``D`` the approach. Conditions: ``p >= 0``, ``g >= 0``,
``p g = 0``, ``d^2 sum p = P`` (``d`` = pixel).

Methods

* ``"pk"`` (symmetric operators: elastic material, ``velocity`` 0 or inf): Polonsky & Keer's constrained
  conjugate gradients on the load-controlled problem (Polonsky, Keer, Wear 231 (1999) 206), preconditioned
  by the operator's circulant inverse on the contact set (:mod:`bem.surface.cg`); a large map of even sides
  starts from the solution of its 2 x 2-coarsened map, recursively (nested iteration,
  :data:`NESTED_MIN`).
* ``"active-set"`` (the non-symmetric steady-sliding operator): the active-set iteration of the sphere
  solver (:mod:`bem.solver.active_set`: pixels in tension leave the contact set, penetrating pixels join
  it, at most ``JOIN_FRACTION`` of the set at a time, the most penetrating first) with each set's bordered
  system ``[A_SS, -1; 1^T, 0] [p; D] = [-f_S; P/d^2]`` solved by right-preconditioned GMRES
  (:func:`bem.solver.gmres.gmres`) inexactly, each step reducing its start's residual by ``LOOSE_RTOL``,
  so that set and pressure converge together. GMRES solves for the step's correction in single precision
  (products and preconditioner; the residual of each step is formed in double precision, so the steps are
  a mixed-precision iterative refinement and the result is that of double-precision inner solves: 3e-15 of
  max p apart in tests/bem/test_surface_wake.py). The preconditioner splits off the creep wake, inverted
  exactly on the set (:mod:`bem.surface.wake`), and applies the circulant inverse of the rest
  (:class:`bem.surface.restricted.RestrictedOperator`), with the border's Schur complement
  (on the full periodic cell the exact inverse). A periodic map of even sides of at least
  :data:`NESTED_MIN` pixels starts from the solution of its 2 x 2-coarsened map, recursively, like the
  elastic one, the coarsest from full contact (uniform pressure); a free map from the Polonsky-Keer
  contact of the operator's symmetric part ``(A + A^T)/2`` (nested, it took 12 fine steps and 830
  products against 11 and 266 on tests/bem/test_surface_nested_active_set.py's 256² map).

Both end on the complementarity residual (:func:`complementarity_residual`) and raise
:class:`MapContactError` (a :class:`bem.solver.solution.ContactError`, with the residual and the
iteration count) when it is not below ``tol``: an unconverged answer is never returned.

Derived quantities: ``mu = T/P`` with ``T = -sum p dh/dx d^2`` (physics.md §8), ``dh/dx`` by central
differences (periodic wrap on a periodic map; second-order one-sided at the edges of a free map); patches
are the connected contact spots, 4-connectivity (pixels sharing a side), across the cell edges of a
periodic map.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.ndimage as ndi
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from bem.material.viscoelastic import Material
from bem.solver.gmres import gmres
from bem.solver.solution import ContactError
from bem.surface.cg import polonsky_keer
from bem.surface.operator import SurfaceOperator, surface_operator
from bem.surface.restricted import RestrictedOperator

#: Most Polonsky-Keer iterations (each costs two operator products and one circulant inverse).
MAX_PK_ITERATIONS = 5000
#: Active-set iterations of the non-symmetric solve.
MAX_ACTIVE_SET_ITERATIONS = 200
#: At most max(MIN_JOIN, JOIN_FRACTION * set size) pixels join the contact set per iteration (damping of
#: the non-symmetric iteration, as in bem.solver.contact); halved each time a set repeats.
JOIN_FRACTION = 0.5
MIN_JOIN = 16
#: GMRES: restart length and cycles, iteration cap per linear solve; linear tolerance while the set changes.
GMRES_PHASES = ((60, 20), (200, 10))
GMRES_MAX_ITERATIONS = 3000
#: Each active-set step's GMRES reduces the residual of its start by LOOSE_RTOL (inexact Newton: the set
#: and the pressure converge together), never below the residual that guarantees the tolerance
#: (:func:`_solve_set`: GAP_FLOOR * tol of the smaller of its two scales). Measured on
#: benchmarks/bench_surface.py's viscoelastic solve at 1024² (tol 1e-6, nested): 5e-2 / 1e-1 / 2e-1 take 8 / 8
#: / 15 active-set steps on the map and 118 / 102 / 107 GMRES iterations (all levels: 329 / 295 / 311
#: products).
LOOSE_RTOL = 1e-1
GAP_FLOOR = 0.5
#: A settled set whose residual misses the tolerance at the floor tightens the floor by FLOOR_STEP, at most
#: down to FLOOR_MIN * GAP_FLOOR (then the solve has failed).
FLOOR_STEP = 0.1
FLOOR_MIN = 1e-4
#: GMRES of the active set runs its products and preconditioner in single precision (module docstring);
#: False: in double precision (the reference the single-precision solve is tested against).
INNER_SINGLE = True
#: Tolerance of the symmetric-part start of the non-symmetric solve (a start: its set is corrected).
START_TOL = 1e-2
#: Nested Polonsky-Keer: a map of even sides whose smaller side is at least NESTED_MIN pixels starts from
#: the pressure of its 2 x 2-coarsened map (recursively, while the coarse map keeps that size), solved to
#: NESTED_TOL (a start: the fine iteration corrects it). Measured on benchmarks/bench_surface.py's map, tol
#: 1e-6: finest-level iterations 41 -> 30 at 1024², 58 -> 38 at 2048² (coarse tolerance 1e-4: 29 and 38);
#: solve CPU time 2.09 -> 1.77 s at 1024², 14.8 -> 11.2 s at 2048², the same with and without at 256² and
#: 512² (0.07 s, 0.37 s), so nesting starts at 256. The viscoelastic active set nests the same way: at 512²
#: (c = 5, velocity 1) its fine-level steps fall from 13 to 7 with LOOSE_RTOL 1e-2, GMRES iterations from
#: 267 to 155.
NESTED_MIN = 256
NESTED_TOL = 1e-3


class MapContactError(ContactError):
    """The height-map contact solve did not converge; carries ``residual`` and ``iterations``."""


@dataclass(frozen=True)
class MapContactSolution:
    """Converged contact of a height map (arrays ``(nx, ny)``, axis 0 = sliding direction ``x``).

    ``pressure`` (force/length^2), ``gap`` (length), ``approach`` ``D`` (length; on a periodic cell under the
    zero-mean displacement convention), ``load`` ``P`` (force), ``area_fraction`` (contact pixels / all),
    ``mean_gap`` (length, mean of the gap over the map), ``patches`` (connected contact spots,
    4-connectivity), ``labels`` (spot index per pixel, 0 outside contact), ``friction_coefficient``
    ``mu = T/P`` and ``friction_force`` ``T`` (force), ``iterations`` (outer: CG or active-set, on the
    map itself), ``linear_iterations`` (GMRES, on the map itself), ``start_iterations`` (of the start: the
    coarser maps' CG or active-set steps of a nested solve, the symmetric part's CG of a free viscoelastic
    one), ``products`` (operator applications
    on every grid, the start's included; circulant inverses not counted), ``residual``
    (:func:`complementarity_residual`), ``method``, ``pixel`` (length), ``periodic``, ``tol``."""

    pressure: np.ndarray
    gap: np.ndarray
    displacement: np.ndarray
    approach: float
    load: float
    area_fraction: float
    mean_gap: float
    patches: int
    labels: np.ndarray
    friction_coefficient: float
    friction_force: float
    iterations: int
    linear_iterations: int
    start_iterations: int
    products: int
    residual: float
    method: str
    pixel: float
    periodic: bool
    tol: float

    @property
    def max_pressure(self) -> float:
        """Largest pixel pressure (force/length^2)."""
        return float(self.pressure.max())

    @property
    def contact_area(self) -> float:
        """Real contact area (length^2): contact pixels times the pixel area."""
        return float(np.count_nonzero(self.pressure > 0) * self.pixel**2)

    def to_summary(self) -> dict[str, object]:
        """Scalar figures for summary.json's ``contact`` block (scene-format.md)."""
        return {
            "approach": self.approach,
            "load": self.load,
            "max_pressure": self.max_pressure,
            "contact_area": self.contact_area,
            "area_fraction": self.area_fraction,
            "mean_gap": self.mean_gap,
            "patches": self.patches,
            "friction_coefficient": self.friction_coefficient,
            "iterations": self.iterations,
            "linear_iterations": self.linear_iterations,
            "start_iterations": self.start_iterations,
            "residual": self.residual,
            "method": self.method,
            "cell_size": self.pixel,
            "periodic": self.periodic,
            "patch_connectivity": 4,
        }


# --------------------------------------------------------------------------------------------------------
# derived quantities
# --------------------------------------------------------------------------------------------------------
def slope_x(heights: np.ndarray, pixel: float, periodic: bool) -> np.ndarray:
    """``dh/dx`` (dimensionless) by central differences along axis 0: wrapped on a periodic map; on a free
    map second-order one-sided at the two edge rows (:func:`numpy.gradient`)."""
    h = np.asarray(heights, dtype=float)
    if periodic:
        return (np.roll(h, -1, axis=0) - np.roll(h, 1, axis=0)) / (2.0 * pixel)
    return np.gradient(h, pixel, axis=0, edge_order=2)


def contact_patches(contact: np.ndarray, periodic: bool) -> tuple[int, np.ndarray]:
    """Connected contact spots of the boolean map ``contact``: 4-connectivity (pixels sharing a side),
    joined across opposite edges of a periodic map. Returns ``(count, labels)``, labels 1..count, 0 off."""
    labels, n = ndi.label(contact)  # default structure: 4-connectivity in 2-D
    if not periodic or n == 0:
        return int(n), labels
    pairs = []
    for a, b in ((labels[0, :], labels[-1, :]), (labels[:, 0], labels[:, -1])):
        both = (a > 0) & (b > 0)
        pairs.append(np.stack([a[both], b[both]]))
    ab = np.concatenate(pairs, axis=1)
    graph = coo_matrix((np.ones(ab.shape[1]), (ab[0], ab[1])), shape=(n + 1, n + 1))
    count, comp = connected_components(graph, directed=False)
    # component of each label 1..n renumbered 1..k in order of first appearance
    _, renum = np.unique(comp[1:], return_inverse=True)
    out = np.zeros_like(labels)
    on = labels > 0
    out[on] = renum[labels[on] - 1] + 1
    return int(renum.max() + 1), out


def complementarity_residual(p: np.ndarray, g: np.ndarray, w: np.ndarray, load: float, pixel: float) -> float:
    """Dimensionless complementarity residual: the largest of |gap| on the contact set and penetration
    outside it, both over the displacement range ``max w - min w`` (the deformation scale; the gap's range
    where ``w`` is uniform), tension over
    the mean contact pressure, and the force imbalance over ``P``."""
    contact = p > 0
    # a uniform pressure on a periodic cell deflects nothing (zero-mean displacement): then the gap itself
    # sets the scale
    scale = float(np.ptp(w)) if np.ptp(w) > 0 else max(float(np.ptp(g)), float(np.finfo(float).tiny))
    gap_on = float(np.abs(g[contact]).max(initial=0.0))
    pen = float(np.clip(-g[~contact], 0.0, None).max(initial=0.0))
    pmean = load / (pixel**2 * max(1, int(contact.sum())))
    ten = float(np.clip(-p, 0.0, None).max(initial=0.0))
    force = abs(pixel**2 * float(p.sum()) - load) / load
    return max(gap_on / scale, pen / scale, ten / pmean, force)


# --------------------------------------------------------------------------------------------------------
# Polonsky-Keer
# --------------------------------------------------------------------------------------------------------
def _polonsky_keer(
    op: SurfaceOperator, f: np.ndarray, load: float, tol: float, max_iter: int, p0: np.ndarray | None = None
) -> tuple[np.ndarray, float, np.ndarray, int, float]:
    """Preconditioned Polonsky & Keer CG (:func:`bem.surface.cg.polonsky_keer`), stopped when the
    complementarity residual of the iterate is below ``tol``. Returns ``(p, D, w, iterations, residual)``;
    raises :class:`MapContactError` after ``max_iter``."""
    p, D, w, its, resid = polonsky_keer(op, f, load, tol, max_iter, p0, precondition=True)
    if not resid <= tol:
        raise MapContactError("Polonsky-Keer iteration did not converge", resid, max_iter)
    return p, D, w, its, resid


def _coarse_start(
    material: Material,
    velocity: float,
    h: np.ndarray,
    pixel: float,
    periodic: bool,
    load: float,
    tol: float,
    max_iter: int,
) -> tuple[np.ndarray | None, float, int, int]:
    """The start of the solve of the map ``h`` (length; pixel length, load force) by nested iteration: the
    contact of its 2 x 2 block-mean map (pixel ``2 pixel``) to :data:`NESTED_TOL` (or the looser ``tol``),
    itself started the same way, by the fine solve's method (Polonsky-Keer on a symmetric operator, the
    active set on the non-symmetric one), its pressure repeated onto the 2 x 2 pixels of each block (the
    load is kept: four pixels of a quarter of the area). The approach (length) moves with the highest
    point: the rigid surface ``max h - h`` of the fine map lies ``max h - max h_coarse`` below the coarse
    one's, so the same gap needs ``D = D_coarse + max h - max h_coarse``. Returns ``(p0, D0, iterations,
    products)`` of all coarse levels, ``(None, 0, 0, 0)`` when ``h`` is too small or has an odd side. A
    coarse Polonsky-Keer level that does not converge within ``max_iter`` still gives its last iterate (a
    start only); a coarse active set that does not settle gives no start (``None``: the fine map starts
    as an unnested one)."""
    nx, ny = h.shape
    if nx % 2 or ny % 2 or min(nx, ny) < NESTED_MIN:
        return None, 0.0, 0, 0
    hc = h.reshape(nx // 2, 2, ny // 2, 2).mean(axis=(1, 3))
    pc0, dc0, its, products = _coarse_start(
        material, velocity, hc, 2.0 * pixel, periodic, load, tol, max_iter
    )
    op = surface_operator(material, velocity, 2.0 * pixel, hc.shape, periodic, cache=False)
    fc = float(hc.max()) - hc
    ctol = max(tol, NESTED_TOL)
    if op.symmetric:
        pc, Dc, _w, its_c, _r = polonsky_keer(op, fc, load, ctol, max_iter, pc0, True)
    else:
        if pc0 is None:
            pc0, dc0, its_s, sym_products = _active_start(op, fc, load, tol)
            its, products = its + its_s, products + sym_products
        try:
            pc, Dc, _w, its_c, _lin, _r = _active_set(op, fc, load, ctol, max_iter, pc0, dc0, start=True)
        except MapContactError:
            return None, 0.0, its, products + op.products
    d0 = float(Dc) + float(h.max()) - float(hc.max())
    return np.repeat(np.repeat(pc, 2, axis=0), 2, axis=1), d0, its + its_c, products + op.products


def _active_start(
    op: SurfaceOperator, f: np.ndarray, load: float, tol: float
) -> tuple[np.ndarray, float, int, int]:
    """The unnested start ``(p0, D0, iterations, products)`` of the active set on the rigid surface ``f``
    (length; load force). A periodic map starts from full contact under the uniform pressure: the first
    step is the full-contact solution, which the circulant preconditioner inverts exactly (measured on
    benchmarks/bench_surface.py's map at 256^2, c = 5, tol 1e-6: 12 active-set steps, 200 GMRES
    iterations, 236 products, against 6, 105 and 372 with the 125 plain Polonsky-Keer iterations of the
    symmetric part's contact). A free map starts from the Polonsky-Keer contact of the symmetric part
    (its iterations and products returned)."""
    if op.periodic:
        return np.full(op.shape, load / (op.pixel**2 * f.size)), float(f.mean()), 0, 0
    sym = op.symmetric_part()
    p0, d0, _w, its0, _r = _polonsky_keer(sym, f, load, max(tol, START_TOL), MAX_PK_ITERATIONS)
    return p0, d0, its0, sym.products


# --------------------------------------------------------------------------------------------------------
# active set + GMRES (non-symmetric)
# --------------------------------------------------------------------------------------------------------
def _solve_set(
    op: SurfaceOperator,
    f: np.ndarray,
    mask: np.ndarray,
    p0: np.ndarray,
    d0: float,
    load: float,
    rtol: float,
    floor: float,
) -> tuple[np.ndarray, float, np.ndarray, int]:
    """``(p, D, w, GMRES iterations)`` of the bordered system on the contact set ``mask`` from ``(p0, d0)``,
    its residual reduced by ``rtol``, at most to ``floor`` times the smaller of the start's displacement
    range ``ptp(w0)`` and the displacement ``alpha P/(n d^2)`` of a pixel under the mean contact pressure
    (``alpha`` the self-compliance, ``n`` the set's pixels): a residual 2-norm of ``floor tol_scale`` bounds
    every pixel's gap by ``floor ptp(w0)`` and the force imbalance by ``floor P`` (the load row's residual
    is ``alpha/n (sum p - P/d^2)``), so ``floor = tol/2`` meets the complementarity tolerance ``tol``
    (:func:`complementarity_residual`) with the pixel set settled; ``w = A p``
    (length) on the whole grid, from the products that form the start's residual and GMRES's true residual
    of its last cycle (linearity: ``A (p0 + dp) = A p0 + A dp``), so the step needs no product of its own;
    with single-precision inner solves (:data:`INNER_SINGLE`) ``A dp`` carries their relative error of
    about 1e-7 (:func:`_active_set` forms the accepted solution's ``w`` anew)."""
    restricted = RestrictedOperator(op, mask, single=INNER_SINGLE)
    idx = restricted.index
    n = idx.size
    alpha = op.self_compliance  # D = alpha d: the border column in displacement units
    row = alpha / n  # the load row row * sum(p): a displacement too

    def bordered(wz: np.ndarray, z: np.ndarray) -> np.ndarray:
        # (a single-precision wz is gathered in double: the border term is added in double)
        return np.concatenate([wz.ravel()[idx].astype(float, copy=False) - alpha * z[n], [row * z[:n].sum()]])

    # GMRES solves for the correction dz of the start, whose residual r0 is formed in double precision: its
    # products, preconditioner and true-residual check run in single precision, whose relative error (about
    # 1e-7 of the correction's) is far below the reduction each solve asks of the correction
    # (mixed-precision iterative refinement: one refinement per active-set step).
    # GMRES copies each product into its basis and consumes each preconditioned vector at once
    # (bem.solver.gmres): both are returned in buffers kept for the set, not allocated per iteration
    mv_out, pc_out = np.empty(n + 1), np.empty(n + 1)

    def matvec(z: np.ndarray) -> np.ndarray:
        restricted.apply(z[:n], alpha * z[n], mv_out[:n])
        mv_out[n] = row * z[:n].sum()
        return mv_out

    last: list[np.ndarray] = []  # the correction GMRES multiplied last and its product on the whole grid

    def check(z: np.ndarray) -> np.ndarray:
        wz = (op.apply_single if INNER_SINGLE else op.apply)(restricted.scatter(z[:n]))
        last[:] = [z.copy(), wz]
        return bordered(wz, z)

    inverse = restricted.inverse

    if op.periodic and n == f.size:
        # the full cell: A 1 = 0, so the mean of the residual on the set fixes the approach and the load row
        # the mean pressure; the inverse (which drops the mean) acts on the rest: the exact inverse
        def precond(r: np.ndarray) -> np.ndarray:
            inverse(r[:n], pc_out[:n])
            pc_out[:n] += r[n] / (row * n)
            pc_out[n] = -float(r[:n].mean()) / alpha
            return pc_out

    else:
        m1 = inverse(np.ones(n))
        s1 = float(m1.sum())  # the Schur complement of the border

        def precond(r: np.ndarray) -> np.ndarray:
            q = inverse(r[:n], pc_out[:n])
            d = (r[n] / row - q.sum()) / (alpha * s1)
            q += (alpha * d) * m1
            pc_out[n] = d
            return pc_out

    rhs = np.concatenate([-f.ravel()[idx], [row * load / op.pixel**2]])
    z0 = np.concatenate([p0.ravel()[idx], [d0 / alpha]])
    # An inexact step: GMRES on the correction, A dz = r0, reduces the residual of the start by rtol (so
    # every step makes progress, also from a start already close), never below what the tolerance needs.
    w0 = op.apply(restricted.scatter(z0[:n]))
    r0 = rhs - bordered(w0, z0)
    r0n = float(np.linalg.norm(r0))
    target = max(rtol * r0n, floor * min(float(np.ptp(w0)), alpha * load / (n * op.pixel**2)))
    p = np.zeros(op.shape)
    if r0n <= target:
        p.ravel()[idx] = z0[:n]
        return p, float(alpha * z0[n]), w0, 0
    dz, _info, its = gmres(
        matvec, precond, r0, target / r0n, GMRES_PHASES, GMRES_MAX_ITERATIONS, check=check, right=True,
        basis_dtype=np.float32 if INNER_SINGLE else np.float64,
    )
    z = z0 + dz
    p.ravel()[idx] = z[:n]
    w = w0 + last[1] if last and np.array_equal(last[0], dz) else op.apply(p)
    return p, float(alpha * z[n]), w, its


def _active_set(
    op: SurfaceOperator,
    f: np.ndarray,
    load: float,
    tol: float,
    max_iter: int,
    p0: np.ndarray,
    d0: float,
    start: bool = False,
) -> tuple[np.ndarray, float, np.ndarray, int, int, float]:
    """Active-set iteration (module docstring). Returns ``(p, D, w, iterations, GMRES iterations,
    residual)``; raises :class:`MapContactError` when it does not settle within ``max_iter``. It ends when
    the complementarity residual is below ``tol`` with no pixel in tension; ``start`` (a coarse level of a
    nested solve) also with some, their pressure then set to 0 (``w`` is not updated: a start only)."""
    mask = p0 > 0
    p, D = p0, d0
    rtol = LOOSE_RTOL
    join = JOIN_FRACTION
    seen: set[bytes] = set()
    lin = 0
    resid = np.inf
    floor = GAP_FLOOR * tol
    for it in range(1, max_iter + 1):
        p, D, w, li = _solve_set(op, f, mask, p, D, load, rtol, floor)
        lin += li
        g = f - D + w
        neg = mask & (p < 0)
        pen = ~mask & (g < 0)
        if start or not neg.any():
            # done when the residual (tension and penetration of pixels outside the set included) is met
            resid = complementarity_residual(p, g, w, load, op.pixel)
            if resid <= tol and not start and INNER_SINGLE:
                # the solution's own displacement and residual, in double precision
                w = op.apply(p)
                g = f - D + w
                resid = complementarity_residual(p, g, w, load, op.pixel)
            if resid <= tol:
                return np.clip(p, 0.0, None), D, w, it, lin, resid
        if not neg.any() and not pen.any():  # settled: the next solve reduces the residual further
            if li == 0:  # at the floor already: tighten it
                floor *= FLOOR_STEP
                if floor < FLOOR_MIN * GAP_FLOOR * tol:
                    raise MapContactError("the settled contact set does not meet the tolerance", resid, it)
            continue
        key = np.packbits(mask).tobytes()
        cycling = key in seen
        if cycling:
            join *= 0.5
        seen.add(key)
        n_act = int(mask.sum())
        cap = max(MIN_JOIN, int(join * n_act))
        if pen.sum() > cap:
            cut = np.partition(g[pen], cap - 1)[cap - 1]
            pen &= g <= cut
        if neg.any() and cycling:
            mask = mask & ~neg  # a repeating set: drop the cells in tension first (the paper's rule)
        else:
            mask = (mask & ~neg) | pen
        if not mask.any():
            raise MapContactError("the contact set became empty", np.inf, it)
        p = np.where(mask, np.clip(p, 0.0, None), 0.0)
    raise MapContactError("the active-set iteration did not settle", resid, max_iter)


# --------------------------------------------------------------------------------------------------------
# public entry point
# --------------------------------------------------------------------------------------------------------
def _check_inputs(
    heights: np.ndarray,
    pixel: float,
    load: float | None,
    pressure: float | None,
    velocity: float,
    tol: float,
    max_iter: int | None,
) -> tuple[np.ndarray, float]:
    h = np.asarray(heights, dtype=float)
    if h.ndim != 2 or min(h.shape) < 2:
        raise ValueError(f"heights: shape {h.shape} — a 2-D map of at least 2 x 2 pixels is required")
    if not np.all(np.isfinite(h)):
        raise ValueError(f"heights: {int((~np.isfinite(h)).sum())} pixels are NaN or infinite (fill or crop)")
    if not (np.isfinite(pixel) and pixel > 0.0):
        raise ValueError(f"pixel = {pixel!r}: must be finite and > 0 (length per pixel)")
    if (load is None) == (pressure is None):
        raise ValueError(f"load = {load!r}, pressure = {pressure!r}: give exactly one of them")
    if load is not None:
        if not (np.isfinite(load) and load > 0.0):
            raise ValueError(f"load = {load!r}: must be finite and > 0 (force)")
        total = float(load)
    else:
        assert pressure is not None
        if not (np.isfinite(pressure) and pressure > 0.0):
            raise ValueError(f"pressure = {pressure!r}: must be finite and > 0 (nominal, force/length^2)")
        total = float(pressure) * h.size * pixel**2
    if not (velocity >= 0.0):
        raise ValueError(f"velocity = {velocity!r}: must be >= 0 (0 = relaxed, inf = instantaneous)")
    if not (0.0 < tol < 1e-2):
        raise ValueError(f"tol = {tol!r}: must be in (0, 1e-2)")
    if max_iter is not None and (int(max_iter) != max_iter or max_iter < 1):
        raise ValueError(f"max_iter = {max_iter!r}: must be an integer >= 1")
    return h, total


def solve_map_contact(
    material: Material,
    heights: np.ndarray,
    pixel: float,
    load: float | None = None,
    pressure: float | None = None,
    velocity: float = 0.0,
    periodic: bool = True,
    tol: float = 1e-8,
    max_iter: int | None = None,
    operator: SurfaceOperator | None = None,
) -> MapContactSolution:
    """Contact of the rigid height map ``heights`` ((nx, ny), length; axis 0 = sliding direction ``x``;
    heights toward the elastomer) of ``pixel`` (length) under the total ``load`` (force) or the nominal
    ``pressure`` (force/length^2, times the map area ``nx ny pixel^2``), sliding at ``velocity``
    (length/time, 0 = relaxed) in ``+x`` over ``material``; ``periodic``: the map is one period cell (else
    an isolated patch with free boundary). ``tol``: the complementarity residual accepted;
    ``max_iter``: outer iterations (default :data:`MAX_PK_ITERATIONS` / :data:`MAX_ACTIVE_SET_ITERATIONS`);
    ``operator``: a prebuilt :func:`bem.surface.operator.surface_operator` of the same grid and material.

    Raises ``ValueError`` for bad input (before any computation) and :class:`MapContactError` when the
    solve does not converge.
    """
    h, total = _check_inputs(heights, pixel, load, pressure, velocity, tol, max_iter)
    op = surface_operator(material, velocity, pixel, h.shape, periodic) if operator is None else operator
    if op.shape != h.shape or op.periodic != bool(periodic) or op.pixel != float(pixel):
        raise ValueError(
            f"operator: grid {op.shape}, pixel {op.pixel}, periodic {op.periodic} do not match "
            f"the map {h.shape}, pixel {pixel}, periodic {periodic}"
        )
    f = float(h.max()) - h
    before = op.products
    lin = 0
    cap = max_iter or (MAX_PK_ITERATIONS if op.symmetric else MAX_ACTIVE_SET_ITERATIONS)
    p0: np.ndarray | None = None
    d0, its0, start_products = 0.0, 0, 0
    if op.symmetric or op.periodic:
        p0, d0, its0, start_products = _coarse_start(
            material, velocity, h, float(pixel), bool(periodic), total, tol, cap
        )
    if op.symmetric:
        p, D, w, its, resid = _polonsky_keer(op, f, total, tol, cap, p0)
        method = "pk"
    else:
        if p0 is None:
            p0, d0, its_s, sym_products = _active_start(op, f, total, tol)
            its0, start_products = its0 + its_s, start_products + sym_products
        p, D, w, its, lin, resid = _active_set(op, f, total, tol, cap, p0, d0)
        method = "active-set"
    g = f - D + w
    contact = p > 0
    count, labels = contact_patches(contact, bool(periodic))
    T = -float(np.sum(p * slope_x(h, pixel, bool(periodic)))) * pixel**2
    return MapContactSolution(
        pressure=p,
        gap=np.where(contact, 0.0, g),
        displacement=w,
        approach=float(D),
        load=total,
        area_fraction=float(contact.mean()),
        mean_gap=float(np.where(contact, 0.0, g).mean()),
        patches=count,
        labels=labels,
        friction_coefficient=T / total,
        friction_force=T,
        iterations=its,
        linear_iterations=lin,
        start_iterations=its0,
        products=op.products - before + start_products,
        residual=float(resid),
        method=method,
        pixel=float(pixel),
        periodic=bool(periodic),
        tol=float(tol),
    )
