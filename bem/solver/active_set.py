"""The active-set iteration shared by the dense and the fast (matrix-free GMRES) solvers: on each set the
linear system ``A_SS p_S - D = -f_S``, ``h^2 sum p_S = P`` is solved; cells with negative pressure leave,
cells that penetrate join (:mod:`bem.solver.contact` describes the methods)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg as sla

from bem.operator.contact_operator import ActiveSetOperator, ContactOperator
from bem.plan.regions import Region
from bem.solver.gmres import gmres
from bem.solver.precondition import ComponentPreconditioner
from bem.solver.solution import ContactError

#: Most active-set iterations per solve.
MAX_ACTIVE_SET_ITERATIONS = 200
#: GMRES restart length and the number of restart cycles tried with it. A solve not converged by then
#: continues from its iterate with the longer restart GMRES_LONG_RESTART (capped so that the Krylov basis
#: stays within GMRES_MEMORY bytes): restarted GMRES(30) stagnates on strongly non-normal operators, e.g.
#: three contacts in each other's wake at c = 1000, which need 60-200 iterations per solve (measured).
GMRES_RESTART = 30
GMRES_SHORT_CYCLES = 4
GMRES_LONG_RESTART = 200
GMRES_MEMORY = 2**28
#: Restart length on a field coupled through the precorrected grid (bem.operator.farfield), from the start:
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
#: Relative tolerance of the linear solves while the active set still changes (inexact Newton), for the
#: symmetric (elastic) operator; relative to the residual of the correction each solve computes, so it
#: follows the size of the change. Chosen by operator-product counts: docs/performance.md, "Design decisions".
LOOSE_RTOL = 1e-2
#: A settled set whose tight solve leaves a complementarity residual above REFINE_ABOVE x tol (half the
#: acceptance) is solved again with the linear tolerance tightened in proportion, down to REFINE_FLOOR:
#: GMRES tests the 2-norm of the residual, the acceptance its largest gap and the force balance.
REFINE_ABOVE = 50.0
REFINE_FLOOR = 1e-12
#: The same as LOOSE_RTOL for the non-normal viscoelastic operator, at most this and at least the fraction
#: of cells that changed (the usual upper bound of Eisenstat-Walker forcing terms; docs/performance.md).
LOOSE_RTOL_DELAYED = 1e-1


# -- the linear solve on one active set ------------------------------------------------------------
class DenseSystem:
    """The paper's method: assembled ``A`` and an LU factorisation per active set."""

    def __init__(self, op: ContactOperator) -> None:
        self.A = op.dense()
        sizes = [r.size for r in op.plan.regions]
        self.offsets = np.concatenate([[0], np.cumsum(sizes)])
        self.h2 = op.h**2

    def solve(self, masks: list[np.ndarray], f_act: np.ndarray, p0: np.ndarray, d0: float, rtol: float,
              load: float, w0: np.ndarray | None = None
              ) -> tuple[np.ndarray, float, int, list[np.ndarray] | None]:
        idx = np.concatenate([self.offsets[m] + np.flatnonzero(mask.ravel()) for m, mask in enumerate(masks)])
        lu = sla.lu_factor(self.A[np.ix_(idx, idx)])
        x = sla.lu_solve(lu, np.ones(len(idx)))
        y = sla.lu_solve(lu, -f_act)
        d = (load / self.h2 - y.sum()) / x.sum()
        return y + d * x, float(d), 0, None


class FastSystem:
    """Matrix-free: GMRES (:func:`bem.solver.gmres.gmres`) on the bordered system
    ``[A_SS, -1; 1^T, 0] [p; D] = [-f_S; P/h^2]``, preconditioned by the circulant inverse of ``A_SS`` on each
    contact component (:class:`bem.solver.precondition.ComponentPreconditioner`; a rank-two change for the
    border). For a symmetric operator with several components their coupling is added
    (:class:`bem.solver.precondition.Coupling`), GMRES is then right-preconditioned and the border
    preconditioned
    by its Schur complement (left-preconditioned, or with the identity on the border, the coupling cost
    iterations: n = 100 field 23 -> 36 and 31 GMRES iterations; right-preconditioned with the Schur border
    20). The same when a viscoelastic field's components are inverted exactly
    (:class:`bem.solver.precondition.ExactBlocks`): left-preconditioned, cycles whose preconditioned residual
    had converged failed their true-residual check (benchmarks/bench_field.py's viscoelastic fields
    n = 10 / 100 / 1000: 58 / 56 / 79 operator products left-, 33 / 45 / 81 right-preconditioned, against
    70 / 104 / 285 without the exact blocks; from the plan's mean-field start, n = 10 / 100: 48 / 45 left-,
    31 / 36 right-preconditioned, n = 100 97 without)."""

    def __init__(self, op: ContactOperator, tight: float, previous: FastSystem | None = None) -> None:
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

    def solve(self, masks: list[np.ndarray], f_act: np.ndarray, p0: np.ndarray, d0: float, rtol: float,
              load: float, w0: np.ndarray | None = None
              ) -> tuple[np.ndarray, float, int, list[np.ndarray] | None]:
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
        # With the components' coupling or exact blocks GMRES is right-preconditioned (bem.solver.gmres: its
        # test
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

        def matvec(z: np.ndarray) -> np.ndarray:
            p, d = z[:n], z[n]
            return np.concatenate([aso.matvec(p) - alpha * d, [row * p.sum()]])

        if right:
            # the border's Schur complement: d from the load row given q = M r_p, then p = q + alpha d M 1
            # (M 1: the coupling's correction of the local response to ones it already holds)
            coupling = inverse.coupling if coupled else None
            m1 = coupling.correct(coupling.response) if coupling is not None else inverse(np.ones(n))
            s1 = float(m1.sum())

            def precond(r: np.ndarray) -> np.ndarray:
                q = inverse(r[:n])
                d = (r[n] / row - q.sum()) / (alpha * s1)
                return np.concatenate([q + alpha * d * m1, [d]])
        else:
            def precond(r: np.ndarray) -> np.ndarray:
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
        # the viscoelastic active-set iteration of tests/bem/test_contact_viscoelastic.py's predictor test
        # take 11 rounds instead of 6-8: measured).
        inexact = rtol > self.tight
        if inexact:
            norm = np.linalg.norm if right else (lambda v: np.linalg.norm(precond(v)))
            m0, mb = norm(r0), norm(rhs)
            rtol_b = max(self.tight * mb / m0, rtol) if m0 > 0.0 else 1.0
            if rtol_b >= 1.0:  # the warm start already solves this active set to the tolerance
                return z0[:n], float(alpha * z0[n]), 0, None
            b, x0, scale = r0, None, float(m0 / mb)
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

        def check(x: np.ndarray) -> np.ndarray:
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


def start_masks(f: list[np.ndarray], recess: list[np.ndarray], local: list[np.ndarray],
                 p_init: list[np.ndarray] | None) -> list[np.ndarray]:
    """The first active set: each asperity's Hertz contact at its expected local approach ``delta_i``
    (:attr:`bem.plan.regions.Plan.start_approach`; ``recess`` and ``local`` hold ``d_i`` and ``delta_i`` of
    each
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
class Iterate:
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
              p_init: list[np.ndarray] | None, d_ref: float, loose: float, graded: bool) -> Iterate:
        """The first active set (:func:`start_masks`), its pressure zero or ``p_init``, from the approach
        ``d_ref``."""
        masks = start_masks(f, recess, local, p_init)
        p = [np.zeros(m.shape) if p_init is None else p_init[k] for k, m in enumerate(masks)]
        return cls(masks=masks, p=p, D=d_ref, rtol=loose, loose=loose, graded=graded)

    def moved(self, old: tuple[Region, ...], new: tuple[Region, ...]) -> Iterate:
        """The same state on grown (and merged) regions; the new cells are inactive."""
        masks = [m > 0.5 for m in transfer_pressure([m.astype(float) for m in self.masks], old, new)]
        return replace(self, masks=masks, p=transfer_pressure(self.p, old, new))


def active_set_solve(
    op: ContactOperator,
    system: DenseSystem | FastSystem,
    f: list[np.ndarray],
    load: float,
    state: Iterate,
    d_ref: float,
    tol: float,
    progress: Callable[[int, float, int], None] | None,
) -> tuple[Iterate, float, list[tuple[bool, bool, bool, bool]] | None]:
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
        resid = complementarity_residual(p, g, masks, D, load, h2)
        if progress is not None:
            progress(it, resid, sum(int(m.sum()) for m in masks))
        sides = [edges_touched(pi) for pi in p]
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
            pen = most_penetrating(g, pen, max(MIN_JOIN, int(JOIN_FRACTION * n_act)))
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


def complementarity_residual(p: list[np.ndarray], g: list[np.ndarray], masks: list[np.ndarray], D: float,
                             load: float, h2: float) -> float:
    """Complementarity residual, dimensionless: active-set gap / D, penetration / D, tension / p_mean,
    force imbalance / P."""
    pmean = load / (h2 * max(1, sum(int(m.sum()) for m in masks)))
    gap_act = max(float(np.abs(gi[m]).max(initial=0.0)) for gi, m in zip(g, masks, strict=True))
    pen = max(float(np.clip(-gi[~m], 0.0, None).max(initial=0.0)) for gi, m in zip(g, masks, strict=True))
    ten = max(float(np.clip(-pi, 0.0, None).max(initial=0.0)) for pi in p)
    force = abs(h2 * sum(float(pi.sum()) for pi in p) - load) / load
    scale = abs(D) if D != 0 else 1.0
    return max(gap_act / scale, pen / scale, ten / pmean, force)


def edges_touched(p: np.ndarray) -> tuple[bool, bool, bool, bool]:
    c = p > 0
    return bool(c[0].any()), bool(c[-1].any()), bool(c[:, 0].any()), bool(c[:, -1].any())


def transfer_pressure(p_old: list[np.ndarray], old: tuple[Region, ...],
                      new: tuple[Region, ...]) -> list[np.ndarray]:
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


def most_penetrating(g: list[np.ndarray], pen: list[np.ndarray], count: int) -> list[np.ndarray]:
    """The ``count`` penetrating cells with the most negative gap (ties kept)."""
    values = np.concatenate([gi[m] for gi, m in zip(g, pen, strict=True)])
    cut = np.partition(values, count - 1)[count - 1]
    return [m & (gi <= cut) for gi, m in zip(g, pen, strict=True)]
