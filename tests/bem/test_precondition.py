"""The inverse creep filter's compiled recursion (bem.solver.precondition) against the same causal exponential
filter written with scipy.signal.lfilter (the implementation it replaced), and against the definition
``E_mu q(x) = int_0^inf exp(-s/mu) q(x + s) ds`` for piecewise-constant cells."""

import numpy as np
import pytest
from scipy.signal import lfilter

from bem.operator.creep_filter import CreepFilter


def _reference(f: CreepFilter, q: np.ndarray) -> np.ndarray:
    out = q.copy()
    for mu, wgt in zip(f.mu, f.weight, strict=True):
        a, half = np.exp(-f.h / mu), np.exp(-0.5 * f.h / mu)
        t = lfilter([0.0, mu * (1.0 - a)], [1.0, -a], q[..., ::-1, :], axis=-2)[..., ::-1, :]
        out += wgt * (q * mu * (1.0 - half) + half * t)
    return out


@pytest.mark.parametrize("shape", [(1, 1), (1, 7), (64, 48), (300, 3), (3, 20, 9)])
def test_filter_equals_lfilter(shape: tuple[int, int]) -> None:
    rng = np.random.default_rng(1)
    f = CreepFilter(h=0.03, mu=rng.uniform(0.005, 2.0, 3), weight=rng.normal(size=3))
    q = rng.normal(size=shape)
    ref = _reference(f, q)
    # both are the same first-order recursion: agreement to rounding (a few ulp of the result's scale)
    assert np.abs(f.apply(q) - ref).max() <= 1e-14 * max(1.0, np.abs(ref).max())
    qt = np.asfortranarray(q)  # a non-contiguous input gives the same result
    assert np.array_equal(f.apply(qt), f.apply(q))


def test_filter_is_the_cell_integral() -> None:
    # one term, weight 1: out - q = mu (1 - e^{-h/2mu}) q_i + e^{-h/2mu} t_i is the integral of
    # exp(-s/mu) q(x_i + s) over s >= 0 from the centre of cell i, exact for piecewise-constant q
    h, mu, nx = 0.1, 0.37, 40
    q = np.random.default_rng(2).normal(size=(nx, 1))
    f = CreepFilter(h=h, mu=np.array([mu]), weight=np.array([1.0]))
    exact = np.empty(nx)
    for i in range(nx):
        # cell k >= i covers s in [(k - i - 1/2) h, (k - i + 1/2) h] from the centre (the own cell: [0, h/2])
        lo = np.maximum((np.arange(i, nx) - i - 0.5) * h, 0.0)
        hi = (np.arange(i, nx) - i + 0.5) * h
        exact[i] = np.sum(q[i:, 0] * mu * (np.exp(-lo / mu) - np.exp(-hi / mu)))
    assert np.allclose(f.apply(q)[:, 0] - q[:, 0], exact, rtol=0, atol=1e-14)


def _field(n: int, seed: int = 3, lambdas: tuple[float, ...] = ()):
    """A solved random field, elastic or (``lambdas``: c = 5 at V = 1) viscoelastic: its operator, the
    active set of the solution, the operator on it, and the origin of the lattice frame (length)."""
    from bem.material.viscoelastic import Material
    from bem.operator.contact_operator import ActiveSetOperator, ContactOperator
    from bem.solver.contact import solve_contact

    rng = np.random.default_rng(seed)
    side = 1.4 * np.sqrt(n)
    centres = [rng.uniform(0, side, 2)]
    while len(centres) < n:  # min distance 1
        c = rng.uniform(0, side, 2)
        if np.min(np.hypot(*(np.array(centres) - c).T)) >= 1.0:
            centres.append(c)
    centres = np.array(centres)
    mat = Material.from_c(2.94, 0.47, 5.0 if lambdas else 1.0, list(lambdas))
    load = n * 4.0 / 3.0 * mat.E_star * 0.15**3  # Hertz contacts of radius ~0.15
    sol = solve_contact(mat, 1.0, centres, load, 1.0, cells=12)
    op = ContactOperator(mat, 1.0, sol.plan)
    masks = [pt.p > 0 for pt in sol.patches]
    return op, masks, ActiveSetOperator(op, masks), sol.origin


def test_the_coupling_of_the_components_captures_the_field_s_collective_settlement():
    """In a dense field every contact sinks under its neighbours' loads (the mean field, the more the larger
    the field): a uniform displacement is the mode the components' own inverses miss most. With the
    point-load coupling (:class:`bem.solver.precondition.Coupling`) the preconditioned operator is much closer
    to the identity on it and on smooth modes, and unchanged on rough ones; one component gets none."""
    from bem.solver.precondition import ComponentPreconditioner

    op, masks, aso, origin = _field(40)
    local = ComponentPreconditioner(op, masks)
    coupled = ComponentPreconditioner(op, masks, coupled=True)
    assert local.coupling is None and coupled.coupling is not None
    # x of the active cells where the field lies (the plan's lattice frame is anchored at the centres' mean)
    x = origin[0] + op.h * np.concatenate([np.nonzero(m)[0] + r.i0
                                           for m, r in zip(masks, op.plan.regions, strict=True)])

    def error(P, r):
        return np.linalg.norm(aso.matvec(P(r)) - r) / np.linalg.norm(r)

    rough = np.random.default_rng(0).standard_normal(aso.n)
    for r in (np.ones(aso.n), np.sin(x / 3.0)):
        assert error(coupled, r) < 0.3 * error(local, r), (error(coupled, r), error(local, r))
    assert error(coupled, rough) == pytest.approx(error(local, rough), rel=0.2)
    one = [m if k == 0 else np.zeros_like(m) for k, m in enumerate(masks)]
    assert ComponentPreconditioner(op, one, coupled=True).coupling is None


def test_exact_blocks_invert_each_component_s_own_block_of_the_viscoelastic_operator():
    """On a viscoelastic field (c = 5, wake length 0.15 = the contact radius) every component's box is
    inverted exactly (:class:`bem.solver.precondition.ExactBlocks`): the operator's own product of each
    component's preconditioned pressure, alone, gives back the displacement on that component to rounding
    (the blocks come from the kernel table, the product from FFTs of the same kernel)."""
    from bem.solver.precondition import ComponentPreconditioner

    op, masks, aso, _ = _field(10, lambdas=(0.15,))
    M = ComponentPreconditioner(op, masks)
    assert M.exact is not None and len(M.fft_cells) == 0 and len(M.exact.cells) >= 10
    r = np.random.default_rng(4).standard_normal(aso.n)
    z = M(r)
    for c in M.exact.cells:
        alone = np.zeros(aso.n)
        alone[c] = z[c]
        assert np.abs(aso.matvec(alone)[c] - r[c]).max() <= 1e-10 * np.abs(r[c]).max()


def test_exact_block_factors_are_reused_for_unchanged_components_only():
    """The next active set's preconditioner reuses the factors of every component whose cells did not
    change (the same objects) and factors a changed one anew: the same result as a fresh build."""
    from bem.solver.precondition import ComponentPreconditioner

    op, masks, aso, _ = _field(10, lambdas=(0.15,))
    first = ComponentPreconditioner(op, masks)
    same = ComponentPreconditioner(op, masks, previous=first)
    assert all(a is b for a, b in zip(first.exact.lu, same.exact.lu, strict=True))
    k = next(k for k, m in enumerate(masks) if m.sum() > 20)
    changed = [m.copy() for m in masks]
    i, j = np.argwhere(changed[k])[0]  # one cell of one component leaves the set
    changed[k][i, j] = False
    reused = ComponentPreconditioner(op, changed, previous=first)
    fresh = ComponentPreconditioner(op, changed)
    kept = sum(any(a is b for b in first.exact.lu) for a in reused.exact.lu)
    assert kept == len(reused.exact.lu) - 1
    r = np.random.default_rng(5).standard_normal(reused.n)
    assert np.abs(reused(r) - fresh(r)).max() <= 1e-12 * np.abs(fresh(r)).max()


def test_exact_blocks_only_for_viscoelastic_fields_with_a_resolved_wake_within_memory(monkeypatch):
    """Not for an elastic operator, nor for a single component, nor when the longest wake is shorter than a
    cell (the creep filter is then nearly a scalar); the smallest boxes first within EXACT_BLOCK_MEMORY."""
    import bem.solver.precondition as precondition
    from bem.solver.precondition import ComponentPreconditioner

    op, masks, _, _ = _field(10)
    assert ComponentPreconditioner(op, masks).exact is None
    op, masks, _, _ = _field(10, lambdas=(1e-4,))
    assert op.material.wake_lengths(op.velocity).max() < op.h
    assert ComponentPreconditioner(op, masks).exact is None
    op, masks, _, _ = _field(10, lambdas=(0.15,))
    one = [m if k == 0 else np.zeros_like(m) for k, m in enumerate(masks)]
    assert ComponentPreconditioner(op, one).exact is None
    sizes = np.sort([len(c) for c in ComponentPreconditioner(op, masks).exact.cells])
    monkeypatch.setattr(precondition, "EXACT_BLOCK_MEMORY", 8.0 * float(np.sum(sizes[:3].astype(float) ** 2)))
    part = ComponentPreconditioner(op, masks)
    assert sorted(len(c) for c in part.exact.cells) == list(sizes[:3])
    assert len(part.fft_cells) == sizes.sum() - sizes[:3].sum()
    r = np.random.default_rng(6).standard_normal(part.n)
    assert np.isfinite(part(r)).all()


def test_exact_blocks_share_factors_by_shape_and_solve_each_block():
    """A box's block depends only on its cells' relative positions: boxes of the same shape have the same
    factors, and the next active set reuses the factors of every box whose shape it saw (moved or not, the
    one-cell box of a contact's first cell too) and factors a box of a new shape anew. Each box's solve
    satisfies its block of the influence table, A_bb x = r, to rounding; the one-cell box is 1 / A(0, 0)."""
    from types import SimpleNamespace

    from bem.material.viscoelastic import Material
    from bem.operator.influence import influence_table
    from bem.solver.precondition import ExactBlocks

    op = SimpleNamespace(material=Material.from_c(2.94, 0.47, 5.0, [0.15]), velocity=1.0, h=0.05)
    I = np.array([0, 10, 10, 11, 20, 20, 21, 30, 30, 31])
    J = np.array([0, 0, 1, 0, 5, 6, 5, 0, 1, 1])
    cells = [np.array([0]), np.array([1, 2, 3]), np.array([4, 5, 6]), np.array([7, 8, 9])]
    blocks = ExactBlocks(op, cells, I, J)
    assert np.array_equal(blocks.lu[1][0], blocks.lu[2][0])  # the same L of three cells, translated
    assert len(blocks.factors) == 3
    # the next active set: the one-cell box and the first L moved, the second L changed shape
    J2 = J.copy()
    J2[0] += 3
    I2 = I.copy()
    I2[1:4] += 4
    J2[6] = 7
    again = ExactBlocks(op, cells, I2, J2, previous=blocks)
    assert again.lu[0] is blocks.lu[0] and any(again.lu[1] is f for f in blocks.lu[1:3])
    assert again.lu[3] is blocks.lu[3] and all(again.lu[2] is not f for f in blocks.factors.values())
    table = influence_table(op.material, op.velocity, op.h, 2, 2)
    r = np.random.default_rng(6).standard_normal(len(I))
    out = np.zeros_like(r)
    again.solve(r, out)
    for c in cells:
        A = table[2 + I2[c][:, None] - I2[c][None, :], 2 + J2[c][:, None] - J2[c][None, :]]
        assert np.abs(A @ out[c] - r[c]).max() <= 1e-12 * np.abs(r[c]).max()
    assert out[0] == pytest.approx(r[0] / table[2, 2], rel=1e-14)
