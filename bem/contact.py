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
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.linalg as sla

from bem.gmres import gmres
from bem.grid import PressurePatch
from bem.material import Material
from bem.operators import ActiveSetOperator, ContactOperator
from bem.precondition import ComponentPreconditioner
from bem.regions import Plan, Region, plan_regions, small_region

#: Most active-set iterations per solve.
MAX_ACTIVE_SET_ITERATIONS = 200
#: Most region enlargements after a converged active-set iteration before giving up (an iterate that
#: reaches a region side grows it at once; those growths are bounded by MAX_ACTIVE_SET_ITERATIONS).
MAX_GROWTH = 8
#: GMRES restart length and the number of restart cycles tried with it. A solve not converged by then
#: continues from its iterate with the longer restart GMRES_LONG_RESTART (capped so that the Krylov basis
#: stays within GMRES_MEMORY bytes): restarted GMRES(30) stagnates on strongly non-normal operators, e.g.
#: three contacts in each other's wake at c = 1000, which need 60-200 iterations per solve (measured).
GMRES_RESTART = 30
GMRES_SHORT_CYCLES = 4
GMRES_LONG_RESTART = 200
GMRES_MEMORY = 2**28
#: Restart length on a field coupled through the precorrected grid (bem.farfield), used from the start:
#: its block preconditioner leaves a few modes per region (the far field's smooth displacement on each)
#: to GMRES, which a restart of 30 loses (measured: stagnation at 1e-8..5e-6 on 100-asperity fields).
GMRES_RESTART_FIELD = 300
#: Most GMRES iterations per linear solve, both phases together.
GMRES_MAX_ITERATIONS = 1200
#: Damping of the active-set growth: at most max(MIN_JOIN, JOIN_FRACTION * active cells) cells join per
#: iteration (the most penetrating ones), which keeps strongly non-symmetric (high c) problems from
#: oscillating between far too large and far too small contact sets.
JOIN_FRACTION = 1.0
MIN_JOIN = 16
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
#: Iteration cap of the Polonsky-Keer baseline.
MAX_PK_ITERATIONS = 2000
#: Relative tolerance of the linear solves while the active set is still changing (inexact Newton), for a
#: symmetric (elastic) operator, whose GMRES converges fast, so that a tighter inexact solve costs little
#: and saves active-set iterations. It is relative to the residual of the correction each solve computes
#: (bem.contact._FastSystem), which is itself as small as the change of the active set, so the absolute
#: tolerance follows the size of the change. (Also shrinking it with the fraction of cells that changed,
#: as for the viscoelastic operator below, made the late iterations of large fields, which change a
#: handful of cells each, solve to nearly the final tolerance each time: on the 1000-asperity field of
#: benchmarks/bench_field.py 9 / 69 / 92 active-set iterations / GMRES iterations / operator products
#: against 9 / 59 / 82 with this rule; n = 100: 6 / 25 / 38 both; n = 10: 5 / 21 / 32 against 5 / 22 / 33;
#: the Hertz rows of bench_contact.py unchanged; measured before a cold start's residual became free.)
#: While more than this fraction of the cells changed in the last iteration, the tolerance is that fraction
#: (at most LOOSE_RTOL_DELAYED): the set is still far from settled and its next solve need not be tight.
#: Measured (active-set / GMRES iterations / operator products, the field of benchmarks/bench_field.py):
#: n = 1000 9 / 59 / 81 -> 9 / 51 / 73, n = 100 6 / 25 / 37 -> 6 / 23 / 35, n = 10 5 / 22 / 32 ->
#: 5 / 21 / 31; all solves of bench_contact.py --quick 162 / 570 / 802 -> 162 / 566 / 798 (a looser first
#: solve too, on the guessed set: n = 100 7 / 29 / 45, not kept).
LOOSE_RTOL = 1e-2
#: The final complementarity residual a solve accepts, in units of its tolerance ``tol``.
ACCEPTANCE = 100.0
#: A settled active set whose tight solve leaves a complementarity residual above REFINE_ABOVE x tol (half
#: the acceptance of solve_contact, 100 tol) is solved again with the linear tolerance tightened in
#: proportion, down to REFINE_FLOOR: GMRES's test is on the 2-norm of the whole residual, the
#: complementarity residual on its largest gap and on the force balance (measured: the viscoelastic
#: 1000-asperity field of benchmarks/bench_field.py ended at 1.06e-6 with tol 1e-8, beyond the acceptance
#: of 100 tol, without it).
REFINE_ABOVE = 50.0
REFINE_FLOOR = 1e-12
#: The same for the non-normal viscoelastic operator, whose GMRES needs 2-3x the iterations per decade:
#: there loose solves pay (0.1, the usual upper bound of Eisenstat-Walker forcing terms). Measured against
#: 1e-2 (iterations: active-set / GMRES): the viscoelastic 100-asperity field of benchmarks/bench_field.py
#: 10/125 -> 10/76 (its elastic twin 6/25 at 1e-2, 7/27 at 1e-1; the 128-cell Hertz sphere of
#: bench_contact.py 3/15 at 1e-2, 5/18 at 1e-1: hence two values). Here the tolerance is at most this and
#: at least the fraction of cells that changed (a constant one, as for the elastic operator, measured:
#: the viscoelastic field of benchmarks/bench_field.py at n = 10 8 -> 9 active-set iterations, n = 100
#: 10 -> 11, the paper's Fig. 2 scene of bench_contact.py 7 -> 8, with as many or more products).
LOOSE_RTOL_DELAYED = 1e-1


class ContactError(RuntimeError):
    """The contact solve did not converge; carries ``residual`` and ``iterations``."""

    def __init__(self, message: str, residual: float, iterations: int) -> None:
        super().__init__(f"{message} (residual {residual:.3e} after {iterations} iterations)")
        self.residual = residual
        self.iterations = iterations


@dataclass
class AsperityResult:
    """Per-asperity figures: centre ``(x, y)``, ``load`` (force), ``contact_area`` (length²),
    ``max_pressure``, contact extent ``x_min``..``x_max`` on the line through the centre parallel to x,
    and ``friction_force`` ``T_i = sum p (x - x_i) h^2 / r`` (force)."""

    x: float
    y: float
    load: float
    contact_area: float
    max_pressure: float
    x_min: float
    x_max: float
    friction_force: float

    def to_summary(self) -> dict[str, float]:
        return {
            "x": self.x,
            "y": self.y,
            "load": self.load,
            "contact_area": self.contact_area,
            "max_pressure": self.max_pressure,
            "x_min": self.x_min,
            "x_max": self.x_max,
        }


@dataclass
class ContactSolution:
    """Converged contact state. ``patches`` hold the pressure of each region on the common lattice."""

    h: float
    radius: float
    patches: list[PressurePatch]
    asperities: list[AsperityResult]
    approach: float
    load: float
    iterations: int
    residual: float
    converged: bool
    method: str
    linear_iterations: int
    far_pairs: int
    plan: Plan = field(repr=False)
    #: operator products of the solve (on the active cells or all candidates; without a coarse predictor's)
    products: int = 0
    #: The operator is symmetric (elastic material or velocity 0): no dissipation, so mu = 0 exactly.
    symmetric: bool = False
    #: Relative tolerance the solve was converged to.
    tol: float = 0.0

    @property
    def friction_coefficient(self) -> float:
        """Hysteretic friction ``mu = T/P`` (dimensionless; > 0 when the pressure leans toward +x).

        Where symmetry makes it zero (:attr:`symmetric`: a conservative, elastic response) a computed value
        within the solver tolerance (``|mu| <= tol``: the pressure is converged to a relative ``tol`` and
        ``|x - x_i| / r < 1`` in the contact) is rounding and reported as exactly 0; a larger one is kept,
        so a fault is not hidden.
        """
        mu = sum(a.friction_force for a in self.asperities) / self.load
        return 0.0 if self.symmetric and abs(mu) <= self.tol else mu

    @property
    def max_pressure(self) -> float:
        return max(a.max_pressure for a in self.asperities)

    def owners(self) -> list[np.ndarray]:
        """Per patch, the index of the asperity each cell counts for (lowest surface; on a ridge between
        two, the first: :meth:`bem.regions.Plan.surface`)."""
        return [self.plan.surface(r)[1] for r in self.plan.regions]

    @property
    def contact_area(self) -> float:
        return sum(a.contact_area for a in self.asperities)

    def to_summary(self) -> dict[str, object]:
        """The ``contact`` keys of summary.json (scene-format.md)."""
        return {
            "approach": self.approach,
            "max_pressure": self.max_pressure,
            "contact_area": self.contact_area,
            "friction_coefficient": self.friction_coefficient,
            "asperities": [a.to_summary() for a in self.asperities],
            "iterations": self.iterations,
            "linear_iterations": self.linear_iterations,
            "residual": self.residual,
            "converged": self.converged,
            "method": self.method,
            "cell_size": self.h,
            "far_pairs": self.far_pairs,
        }


# -- the linear solve on one active set ------------------------------------------------------------
class _DenseSystem:
    """The paper's method: assembled ``A`` and an LU factorisation per active set."""

    def __init__(self, op: ContactOperator) -> None:
        self.A = op.dense()
        sizes = [r.size for r in op.plan.regions]
        self.offsets = np.concatenate([[0], np.cumsum(sizes)])
        self.h2 = op.h**2

    def solve(self, masks, f_act, p0, d0, rtol, load, w0=None):
        idx = np.concatenate([self.offsets[m] + np.flatnonzero(mask.ravel()) for m, mask in enumerate(masks)])
        lu = sla.lu_factor(self.A[np.ix_(idx, idx)])
        x = sla.lu_solve(lu, np.ones(len(idx)))
        y = sla.lu_solve(lu, -f_act)
        d = (load / self.h2 - y.sum()) / x.sum()
        return y + d * x, float(d), 0, None


class _FastSystem:
    """Matrix-free: GMRES (:func:`bem.gmres.gmres`) on the bordered system
    ``[A_SS, -1; 1^T, 0] [p; D] = [-f_S; P/h^2]``, preconditioned by the circulant inverse of ``A_SS`` on each
    contact component (:class:`bem.precondition.ComponentPreconditioner`; a rank-two change for the
    border). For a symmetric operator with several components their coupling is added
    (:class:`bem.precondition.Coupling`), GMRES is then right-preconditioned and the border preconditioned
    by its Schur complement (left-preconditioned, or with the identity on the border, the coupling cost
    iterations: n = 100 field 23 -> 36 and 31 GMRES iterations; right-preconditioned with the Schur border
    20). The same when a viscoelastic field's components are inverted exactly
    (:class:`bem.precondition.ExactBlocks`): left-preconditioned, cycles whose preconditioned residual
    had converged failed their true-residual check (benchmarks/bench_field.py's viscoelastic fields
    n = 10 / 100 / 1000: 58 / 56 / 79 operator products left-, 33 / 45 / 81 right-preconditioned, against
    70 / 104 / 285 without the exact blocks; from the plan's mean-field start, n = 10 / 100: 48 / 45 left-,
    31 / 36 right-preconditioned, n = 100 97 without)."""

    def __init__(self, op: ContactOperator, tight: float, previous: _FastSystem | None = None) -> None:
        self.op = op
        self.h2 = op.h**2
        self.tight = tight
        # kept from the system of the plan before growth (the same kernel on other regions): the last active
        # set's preconditioner, whose exact blocks lend their factors (not the border's scale, which is
        # that of the first active set on the plan: a small region's, kept after it grew, took a sphere
        # from 12 / 48 to 13 / 64 active-set / GMRES iterations)
        self.alpha: float | None = None
        self.inverse: ComponentPreconditioner | None = None if previous is None else previous.inverse
        self._last: tuple[bytes, ActiveSetOperator, ComponentPreconditioner] | None = None

    def solve(self, masks, f_act, p0, d0, rtol, load, w0=None):
        """``(p, D, GMRES iterations, w)`` on the active set ``masks`` from ``p0``, ``d0``; ``w0``:
        ``A_SS p0`` (length) if the caller has it (then the start's residual costs no product); ``w``: the
        displacements of all candidate cells under ``p`` (:meth:`ContactOperator.apply`, which the last
        true-residual check computed), or None."""
        # The operator and preconditioner of the last active set are reused when the set is the same (a
        # settled set solved again to the tolerance); otherwise dropped before the new ones are built.
        key = b"".join(np.packbits(m).tobytes() for m in masks)
        if self._last is not None and self._last[0] == key:
            aso, inverse = self._last[1:]
        else:
            self._last = None
            aso = ActiveSetOperator(self.op, masks)
            inverse = ComponentPreconditioner(self.op, masks, coupled=self.op.symmetric,
                                              previous=self.inverse)
            self._last = key, aso, inverse
        self.inverse = inverse
        n = aso.n
        # Scale the border so that its row and column are commensurate with A_SS (any positive scale gives
        # the same solution; the first active set's is kept for the plan: one product less per solve).
        if self.alpha is None:
            self.alpha = float(np.mean(aso.matvec(np.ones(n))))
        alpha = self.alpha
        # With the components' coupling or exact blocks GMRES is right-preconditioned (bem.gmres: its test
        # is then on the true residual) and the load row scaled by alpha, so that its residual is a
        # displacement like the others (in pressure units a load mismatch of 1e-4 passed a 1e-8 tolerance,
        # c = 1000, De = 1e4). Otherwise left-preconditioned, the load row in pressure units like the
        # preconditioned residual: right preconditioning everywhere, measured, changed the viscoelastic field
        # n = 1000 285 -> 256 products with its load row scaled, but 333 with it scaled by alpha sqrt(n), and
        # grew the regions of validation/stress_test.py's nearly touching pair beyond the direct re-check.
        components = isinstance(inverse, ComponentPreconditioner)  # (tests/faults.py swaps in one box)
        coupled = components and inverse.coupling is not None
        right = coupled or (components and inverse.exact is not None)
        row = alpha / n if right else 1.0 / n  # the load row: row * sum(p)

        def matvec(z):
            p, d = z[:n], z[n]
            return np.concatenate([aso.matvec(p) - alpha * d, [row * p.sum()]])

        if right:
            # the border's Schur complement: d from the load row given q = M r_p, then p = q + alpha d M 1
            # (M 1: the coupling's correction of the local response to ones it already holds)
            m1 = inverse.coupling.correct(inverse.coupling.response) if coupled else inverse(np.ones(n))
            s1 = float(m1.sum())

            def precond(r):
                q = inverse(r[:n])
                d = (r[n] / row - q.sum()) / (alpha * s1)
                return np.concatenate([q + alpha * d * m1, [d]])
        else:
            def precond(r):
                return np.concatenate([inverse(r[:n]), [r[n]]])

        rhs = np.concatenate([-f_act, [row * load / self.h2]])
        z0 = np.concatenate([p0, [d0 / alpha]])
        if w0 is None:  # A_SS p0 by a product, unless p0 = 0 (a cold start)
            w0 = aso.matvec(p0) if p0.any() else np.zeros(n)
        r0 = rhs - np.concatenate([w0 - d0, [row * p0.sum()]])
        # An inexact step (rtol > tight) runs GMRES on the correction, A dz = r0 from dz = 0, to reduce the
        # residual by rtol (a changed active set always gets a new solution, never the stale one) or to
        # tight |M b| (|b| right-preconditioned). A tight solve runs on the whole system from z0, so that
        # its stopping test and any failure refer to |b| (a tolerance below the rounding level must fail,
        # not pass on a correction).
        # Both check the true residual at the end, as scipy's GMRES does (the preconditioned one alone let
        # the viscoelastic active-set iteration of tests/test_contact_viscoelastic.py's predictor test take
        # 11 rounds instead of 6-8: measured).
        inexact = rtol > self.tight
        if inexact:
            norm = np.linalg.norm if right else (lambda v: np.linalg.norm(precond(v)))
            m0, mb = norm(r0), norm(rhs)
            rtol_b = max(self.tight * mb / m0, rtol) if m0 > 0.0 else 1.0
            if rtol_b >= 1.0:  # the warm start already solves this active set to the tolerance
                return z0[:n], float(alpha * z0[n]), 0, None
            b, x0, scale = r0, None, m0 / mb
        else:
            b, x0, rtol_b, scale = rhs, z0, rtol, 1.0
        if self.op.grid is None:
            long_restart = int(min(GMRES_LONG_RESTART, max(GMRES_RESTART, GMRES_MEMORY // (8 * (n + 1)))))
            phases = [(GMRES_RESTART, GMRES_SHORT_CYCLES)]
            restarts = f"restart {GMRES_RESTART}, then {long_restart}"
        else:
            phases, long_restart = [], GMRES_RESTART_FIELD
            restarts = f"restart {long_restart}"
        phases.append((long_restart, GMRES_MAX_ITERATIONS))  # until the iteration cap
        az0 = rhs - r0  # A z0
        full: list = [None, None]  # the last checked iterate and its displacements on all candidate cells

        def check(x):
            z = z0 + x if inexact else x
            w = self.op.apply(_scatter(z[:n], masks))
            full[:] = [x.copy(), w]
            az = np.concatenate([_gather(w, masks) - alpha * z[n], [row * z[:n].sum()]])
            return az - az0 if inexact else az

        dz, info, its = gmres(matvec, precond, b, rtol_b, phases, GMRES_MAX_ITERATIONS, x0=x0,
                              r0=None if inexact else r0, check=check, right=right)
        z = z0 + dz if inexact else dz
        w_all = full[1] if full[0] is not None and np.array_equal(full[0], dz) else None
        if info != 0:
            az = matvec(z)
            res = np.linalg.norm(az - rhs) / np.linalg.norm(rhs)
            # Rounding level of the residual, 2 eps max(|A z|, |b|) / |b| (normwise, one product and one
            # subtraction): the relative residual double precision can attain (measured: 5e-16 reached
            # where this gives 4e-16).
            floor = 2.0 * np.finfo(float).eps * max(np.linalg.norm(az), np.linalg.norm(rhs)) \
                / np.linalg.norm(rhs)
            goal = rtol_b * scale  # the tolerance relative to the whole right-hand side
            why = (f"tolerance {goal:.1e} is below the rounding level {floor:.1e} of this operator"
                   if goal < 10 * floor else f"not a rounding limit, which is {floor:.1e}: the restarted "
                   "iteration stalls on this operator")
            raise ContactError(f"GMRES did not converge on the active set ({restarts}; {why})", float(res),
                               its)
        return z[:n], float(alpha * z[n]), its, w_all


def _gather(arrs: list[np.ndarray], masks: list[np.ndarray]) -> np.ndarray:
    return np.concatenate([a[m] for a, m in zip(arrs, masks, strict=True)])


def _scatter(v: np.ndarray, masks: list[np.ndarray]) -> list[np.ndarray]:
    out, k = [], 0
    for m in masks:
        a = np.zeros(m.shape)
        c = int(m.sum())
        a[m] = v[k : k + c]
        k += c
        out.append(a)
    return out


def _start_masks(f: list[np.ndarray], recess: list[np.ndarray], local: list[np.ndarray],
                 p_init: list[np.ndarray] | None) -> list[np.ndarray]:
    """The first active set: each asperity's Hertz contact at its expected local approach ``delta_i``
    (:attr:`bem.regions.Plan.start_approach`; ``recess`` and ``local`` hold ``d_i`` and ``delta_i`` of each
    cell's owner: the cells whose height above the owner's apex, ``f - d_i``, is below ``delta_i / 2``), or
    the loaded cells of a predicted pressure ``p_init``; the lowest cells if that is empty.
    (Measured on benchmarks/bench_field.py's elastic fields, active-set iterations / operator products:
    with the expected contacts coupled through point loads, n = 1000 6 / 33, n = 100 5 / 29, n = 10 5 / 31;
    from independent Hertz contacts at the common approach, which miss the field's collective settlement
    (the expected approach 0.048 at n = 1000 against the solved 0.135), 10 / 54, 6 / 32, 5 / 29.)"""
    if p_init is None:
        masks = [fi - di < 0.5 * li for fi, di, li in zip(f, recess, local, strict=True)]
    else:
        masks = [pi > 0 for pi in p_init]
    if not any(m.any() for m in masks):
        masks = [fi <= min(g.min() for g in f) for fi in f]
    return masks


@dataclass
class _Iterate:
    """State of the active-set iteration, carried across region growth: the active cells and pressures
    (force/length²) of each region, the approach ``D`` (length), the tolerance of the next linear solve,
    the iterations so far, and whether ``p``, ``D`` already solve the system on ``masks`` (then the next
    iteration checks complementarity before it solves)."""

    masks: list[np.ndarray]
    p: list[np.ndarray]
    D: float
    rtol: float = LOOSE_RTOL
    #: the loose tolerance of this problem (LOOSE_RTOL or LOOSE_RTOL_DELAYED)
    loose: float = LOOSE_RTOL
    iterations: int = 0
    linear: int = 0
    solved: bool = False
    #: whether the inexact tolerance also shrinks with the fraction of cells changed (LOOSE_RTOL_DELAYED)
    graded: bool = False

    @classmethod
    def start(cls, f: list[np.ndarray], recess: list[np.ndarray], local: list[np.ndarray],
              p_init: list[np.ndarray] | None, d_ref: float, loose: float, graded: bool) -> _Iterate:
        """The first active set (:func:`_start_masks`), its pressure zero or ``p_init``, from the approach
        ``d_ref``."""
        masks = _start_masks(f, recess, local, p_init)
        p = [np.zeros(m.shape) if p_init is None else p_init[k] for k, m in enumerate(masks)]
        return cls(masks=masks, p=p, D=d_ref, rtol=loose, loose=loose, graded=graded)

    def moved(self, old: tuple[Region, ...], new: tuple[Region, ...]) -> _Iterate:
        """The same state on grown (and merged) regions; the new cells are inactive."""
        masks = [m > 0.5 for m in _transfer([m.astype(float) for m in self.masks], old, new)]
        return replace(self, masks=masks, p=_transfer(self.p, old, new))


def _active_set_solve(
    op: ContactOperator,
    system,
    f: list[np.ndarray],
    load: float,
    state: _Iterate,
    d_ref: float,
    tol: float,
    progress: Callable[[int, float, int], None] | None,
) -> tuple[_Iterate, float, list[tuple[bool, bool, bool, bool]] | None]:
    """Active-set iteration on a fixed plan from ``state``; returns the state, the complementarity
    residual and ``None`` when it converged, or the sides (-x, +x, -y, +y) of each region that the solved
    pressure reaches as soon as one does: the region must grow, and growing it at once, not after
    converging on a region that is known to be too small, costs no extra solves (the state continues on
    the grown plan). The iterations count on from ``state``; at most :data:`MAX_ACTIVE_SET_ITERATIONS` in
    all."""
    h2 = op.h**2
    masks, p_full, D, rtol = state.masks, state.p, state.D, state.rtol
    seen: set[bytes] = set()
    lin_total = state.linear
    gap_tol = 10.0 * tol * d_ref
    solved = state.solved
    # A_SS p_full on the active set of the next solve, when the complementarity check's product gives it
    # (no cell left the set, so p_full is zero outside it): that solve's start then costs no product.
    w_next = w = None
    for it in range(state.iterations + 1, MAX_ACTIVE_SET_ITERATIONS + 1):
        if solved:
            p, solved, w = p_full, False, None
        else:
            f_act = _gather(f, masks)
            p_act, D, lin, w = system.solve(masks, f_act, _gather(p_full, masks), D, rtol, load, w_next)
            lin_total += lin
            p = p_full = _scatter(p_act, masks)
        if w is None:
            w = op.apply(p)
        g = [wi + fi - D for wi, fi in zip(w, f, strict=True)]
        neg = [(pi < 0) & m for pi, m in zip(p, masks, strict=True)]
        pen = [(gi < -gap_tol) & ~m for gi, m in zip(g, masks, strict=True)]
        n_neg = sum(int(a.sum()) for a in neg)
        n_pen = sum(int(a.sum()) for a in pen)
        resid = _residual(p, g, masks, D, load, h2)
        if progress is not None:
            progress(it, resid, sum(int(m.sum()) for m in masks))
        sides = [_edges_touched(pi) for pi in p]
        grow = sides if any(any(sd) for sd in sides) else None
        if n_neg == 0 and n_pen == 0:
            settled = rtol <= tol and (resid <= REFINE_ABOVE * tol or rtol <= REFINE_FLOOR)
            if settled or grow is not None:
                done = replace(state, masks=masks, p=p, D=float(D), rtol=rtol, iterations=it,
                               linear=lin_total, solved=True)
                return done, resid, grow
            # the set holds: solve it to tol, then tighter in proportion while the complementarity residual
            # (largest gap, force balance) stays above REFINE_ABOVE tol, which GMRES's test does not bound
            rtol = tol if rtol > tol else max(REFINE_FLOOR, rtol * max(1e-2, tol / resid))
            w_next = _gather(w, masks)
            continue
        n_act = sum(int(m.sum()) for m in masks)
        changed = (n_neg + n_pen) / max(n_act, 1)
        if state.graded:  # viscoelastic: tighter as the set settles (LOOSE_RTOL_DELAYED)
            rtol = max(tol, min(state.loose, changed))
        else:  # elastic: looser while many cells change (LOOSE_RTOL)
            rtol = min(LOOSE_RTOL_DELAYED, max(state.loose, changed))
        key = b"".join(np.packbits(m).tobytes() for m in masks)
        cycling = key in seen
        seen.add(key)
        if n_pen > max(MIN_JOIN, int(JOIN_FRACTION * n_act)):
            pen = _most_penetrating(g, pen, max(MIN_JOIN, int(JOIN_FRACTION * n_act)))
        if n_neg > 0 and (cycling or n_pen == 0):
            # The paper's rule: drop cells in tension first; join penetrating cells once none are left.
            masks = [m & ~a for m, a in zip(masks, neg, strict=True)]
        elif n_neg > 0:
            masks = [(m & ~a) | b for m, a, b in zip(masks, neg, pen, strict=True)]
        else:
            masks = [m | b for m, b in zip(masks, pen, strict=True)]
        if not any(m.any() for m in masks):
            raise ContactError("the active set became empty", resid, it)
        w_next = _gather(w, masks) if n_neg == 0 else None
        if grow is not None:
            moved = replace(state, masks=masks, p=p, D=float(D), rtol=rtol, iterations=it, linear=lin_total,
                            solved=False)
            return moved, resid, grow
    raise ContactError("the active-set iteration did not settle", resid, MAX_ACTIVE_SET_ITERATIONS)


def _most_penetrating(g: list[np.ndarray], pen: list[np.ndarray], count: int) -> list[np.ndarray]:
    """The ``count`` penetrating cells with the most negative gap (ties kept)."""
    values = np.concatenate([gi[m] for gi, m in zip(g, pen, strict=True)])
    cut = np.partition(values, count - 1)[count - 1]
    return [m & (gi <= cut) for gi, m in zip(g, pen, strict=True)]


def _polonsky_keer(
    op: ContactOperator,
    f: list[np.ndarray],
    load: float,
    p_init: list[np.ndarray] | None,
    recess: list[np.ndarray],
    local: list[np.ndarray],
    tol: float,
    progress: Callable[[int, float, int], None] | None,
):
    """Polonsky & Keer (1999) projected conjugate gradients with load control, for symmetric (elastic)
    operators: the standard baseline the fast solver is benchmarked against. Starts from a uniform
    pressure on the first active set of the active-set solver (:func:`_start_masks`) or from ``p_init``."""
    h2 = op.h**2
    if p_init is None:
        p = [m.astype(float) for m in _start_masks(f, recess, local, None)]
    else:
        p = [pi.copy() for pi in p_init]
    scale = load / (h2 * sum(float(pi.sum()) for pi in p))
    p = [pi * scale for pi in p]
    t = [np.zeros_like(pi) for pi in p]
    g_old, delta = 1.0, 0.0
    for it in range(1, MAX_PK_ITERATIONS + 1):
        u = op.apply(p)
        g = [ui + fi for ui, fi in zip(u, f, strict=True)]
        act = [pi > 0 for pi in p]
        n_act = sum(int(a.sum()) for a in act)
        gbar = sum(float(gi[a].sum()) for gi, a in zip(g, act, strict=True)) / n_act
        g = [gi - gbar for gi in g]
        G = sum(float((gi[a] ** 2).sum()) for gi, a in zip(g, act, strict=True))
        t = [np.where(a, gi + delta * (G / g_old) * ti, 0.0) for gi, ti, a in zip(g, t, act, strict=True)]
        g_old = G
        r = op.apply(t)
        rbar = sum(float(ri[a].sum()) for ri, a in zip(r, act, strict=True)) / n_act
        num = sum(float((gi[a] * ti[a]).sum()) for gi, ti, a in zip(g, t, act, strict=True))
        den = sum(float(((ri[a] - rbar) * ti[a]).sum()) for ri, ti, a in zip(r, t, act, strict=True))
        tau = num / den if den != 0 else 0.0
        p_old = p
        p = [np.clip(pi - tau * ti, 0.0, None) for pi, ti in zip(p, t, strict=True)]
        overlap = [(pi == 0) & (gi < 0) for pi, gi in zip(p, g, strict=True)]
        delta = 0.0 if any(o.any() for o in overlap) else 1.0
        p = [np.where(o, pi - tau * gi, pi) for pi, gi, o in zip(p, g, overlap, strict=True)]
        scale = load / (h2 * sum(float(pi.sum()) for pi in p))
        p = [pi * scale for pi in p]
        change = h2 * sum(float(np.abs(pi - qi).sum()) for pi, qi in zip(p, p_old, strict=True)) / load
        if progress is not None:
            progress(it, change, n_act)
        if change < tol:
            D = float(gbar)
            w = op.apply(p)
            gap = [wi + fi - D for wi, fi in zip(w, f, strict=True)]
            masks = [pi > 0 for pi in p]
            return p, D, it, 2 * it, _residual(p, gap, masks, D, load, h2)
    raise ContactError("Polonsky-Keer iteration did not converge", change, MAX_PK_ITERATIONS)


def _residual(p, g, masks, D, load, h2) -> float:
    """Complementarity residual, dimensionless: active-set gap / D, penetration / D, tension / p_mean,
    force imbalance / P."""
    pmean = load / (h2 * max(1, sum(int(m.sum()) for m in masks)))
    gap_act = max(float(np.abs(gi[m]).max(initial=0.0)) for gi, m in zip(g, masks, strict=True))
    pen = max(float(np.clip(-gi[~m], 0.0, None).max(initial=0.0)) for gi, m in zip(g, masks, strict=True))
    ten = max(float(np.clip(-pi, 0.0, None).max(initial=0.0)) for pi in p)
    force = abs(h2 * sum(float(pi.sum()) for pi in p) - load) / load
    scale = abs(D) if D != 0 else 1.0
    return max(gap_act / scale, pen / scale, ten / pmean, force)


def _edges_touched(p: np.ndarray) -> tuple[bool, bool, bool, bool]:
    c = p > 0
    return bool(c[0].any()), bool(c[-1].any()), bool(c[:, 0].any()), bool(c[:, -1].any())


def _transfer(p_old: list[np.ndarray], old: tuple[Region, ...], new: tuple[Region, ...]) -> list[np.ndarray]:
    """Pressures of the old regions placed into the new ones; a new region without an old one (a recessed
    asperity) starts at zero. After growth and merging each old region lies inside the one new region that
    holds its members (found through a member, O(regions): a search over all pairs cost 1.9 s of a 1000-
    asperity solve)."""
    home = {m: q for q, rn in enumerate(new) for m in rn.members}
    out = [np.zeros((r.nx, r.ny)) for r in new]
    for pr, ro in zip(p_old, old, strict=True):
        q = home[ro.members[0]]
        rn = new[q]
        if not rn.contains(ro):
            raise RuntimeError(f"region of asperities {ro.members} is not inside its grown region {rn}")
        di, dj = ro.i0 - rn.i0, ro.j0 - rn.j0
        out[q][di : di + ro.nx, dj : dj + ro.ny] += pr
    return out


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
    for q, r in enumerate(plan.regions):
        for m in r.members:
            where[m] = q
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


class ContactModelError(ValueError):
    """The scene leaves the model's validity (a contact radius reaching its sphere radius): ``asperity``
    (index), ``contact_radius`` and ``radius`` (length)."""

    def __init__(self, asperity: int, contact_radius: float, radius: float) -> None:
        super().__init__(
            f"the solved contact of asperity {asperity} reaches {contact_radius:.4g} from its centre, at "
            f"least its sphere radius {radius:.4g}: the sphere (paraboloid) model needs contacts "
            "smaller than the sphere (lower the load)")
        self.asperity, self.contact_radius, self.radius = asperity, contact_radius, radius


def solve_contact(
    material: Material,
    radius: float | np.ndarray,
    centres: np.ndarray,
    load: float,
    velocity: float,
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

    ``cells``: cells across the mean expected contact diameter (sets ``h``; :func:`bem.regions.plan_regions`);
    ``half_width``: initial half-width of each touching asperity's square candidate region (length; default
    from the expected contact), grown automatically when the contact reaches a side and merged with
    regions it reaches; ``tol``: relative tolerance of the linear solves and of the final complementarity
    check; ``long_range``: use the far-pair approximation (:mod:`bem.operators`).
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
        coarse = solve_contact(
            material, radius, centres, load, velocity,
            cells=max(PREDICTOR_MIN_COARSE, cells / PREDICTOR_COARSENING),
            tol=max(tol, 1e-6), long_range=long_range, heights=heights,
        )
        p_init = _prolong(coarse.patches, plan)
    its = lin = products = 0
    radii = plan.system.radii
    state: _Iterate | None = None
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
            p, D, it, li, resid = _polonsky_keer(op, f, load, p_init, recess, local, tol, progress)
            its += it
            lin += li
        else:
            system = _DenseSystem(op) if method == "dense" else _FastSystem(op, tol, previous=system)
            if state is None:
                loose = LOOSE_RTOL if symmetric else LOOSE_RTOL_DELAYED
                state = _Iterate.start(f, recess, local, p_init, d_ref, loose,
                                       graded=not symmetric)
            state, resid, early = _active_set_solve(op, system, f, load, state, d_ref, tol, progress)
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
        touched = early if early is not None else [_edges_touched(pr) for pr in p]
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
            p_init = _transfer(p, old, plan.regions)
        else:
            state = state.moved(old, plan.regions)
            if state.solved:
                # Solved on the old plan: checked on the grown one first (new cells may penetrate), and
                # solved again to the tolerance on the new operator before the iteration can end.
                state.rtol = state.loose
    if not (resid <= max(ACCEPTANCE * tol, 1e-9) and np.isfinite(D)):
        raise ContactError("complementarity check failed", resid, its)
    h = plan.h
    patches = [PressurePatch(r.i0 * h, r.j0 * h, h, pr) for r, pr in zip(plan.regions, p, strict=True)]
    return ContactSolution(
        h=h, radius=float(radii.mean()), patches=patches, asperities=_asperity_results(plan, p, owners),
        approach=D, load=float(load), iterations=its, residual=resid, converged=True, method=method,
        linear_iterations=lin, far_pairs=op.far_pair_count, plan=plan, symmetric=symmetric, tol=tol,
        products=products,
    )
