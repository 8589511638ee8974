"""Polonsky & Keer's projected conjugate gradients for the load-controlled contact (symmetric operators:
elastic or fully relaxed), the standard elastic baseline."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from bem.operator.contact_operator import ContactOperator
from bem.solver.active_set import complementarity_residual, start_masks
from bem.solver.solution import ContactError

#: Iteration cap of the Polonsky-Keer baseline.
MAX_PK_ITERATIONS = 2000


def polonsky_keer_solve(
    op: ContactOperator,
    f: list[np.ndarray],
    load: float,
    p_init: list[np.ndarray] | None,
    recess: list[np.ndarray],
    local: list[np.ndarray],
    tol: float,
    progress: Callable[[int, float, int], None] | None,
) -> tuple[list[np.ndarray], float, int, int, float]:
    """Polonsky & Keer (1999) projected conjugate gradients with load control, for symmetric (elastic)
    operators: the standard baseline the fast solver is benchmarked against. Starts from a uniform
    pressure on the first active set of the active-set solver (:func:`start_masks`) or from ``p_init``."""
    h2 = op.h**2
    if p_init is None:
        p = [m.astype(float) for m in start_masks(f, recess, local, None)]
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
            return p, D, it, 2 * it, complementarity_residual(p, gap, masks, D, load, h2)
    raise ContactError("Polonsky-Keer iteration did not converge", change, MAX_PK_ITERATIONS)
