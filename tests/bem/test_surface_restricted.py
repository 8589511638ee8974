"""The height-map operator restricted to a contact set (bem.surface.restricted): its product against the
whole-grid product gathered on the set, in double and single precision, periodic and free; the single
precision of a nearly uniform field on a periodic cell (the mean shifted off in double precision); and the
preconditioner, which on the full periodic cell is the operator's exact inverse up to the mean."""

import numpy as np
import pytest

from bem.material.viscoelastic import Material
from bem.surface import surface_operator
from bem.surface.restricted import RestrictedOperator

ELASTIC = Material(E=2.0, nu=0.3)
VISCO = Material.from_c(1.0, 0.3, 5.0, [0.02, 0.15])


def _set(shape, seed, fraction=0.4):
    mask = np.random.default_rng(seed).random(shape) < fraction
    mask[0, 0] = True
    return mask


@pytest.mark.parametrize("single", [False, True])
@pytest.mark.parametrize("periodic", [True, False])
@pytest.mark.parametrize("mat,velocity", [(ELASTIC, 0.0), (VISCO, 1.0)])
def test_product_is_the_whole_grid_product_on_the_set(mat, velocity, periodic, single):
    shape = (24, 18)  # unequal sides: the grid index of a free map's padded grid is not the map's
    op = surface_operator(mat, velocity, 0.01, shape, periodic)
    mask = _set(shape, 1)
    rs = RestrictedOperator(op, mask, single=single)
    z = np.random.default_rng(2).standard_normal(rs.size)
    full = np.zeros(shape)
    full[mask] = z
    ref = op.apply(full)[mask] - 0.25
    before = op.products
    got = rs.apply(z, shift=0.25)
    assert op.products == before + 1
    tol = (3e-6 if single else 1e-12) * np.abs(ref).max()
    np.testing.assert_allclose(got, ref, rtol=0, atol=tol)
    out = np.empty(rs.size)
    assert rs.apply(z, 0.25, out) is out
    np.testing.assert_array_equal(out, got)
    np.testing.assert_array_equal(rs.scatter(z), full)


def test_single_precision_keeps_the_remainder_of_a_nearly_uniform_field_on_a_periodic_cell():
    # a set of all but two pixels of a cell holding 1 + 1e-5 noise: the uniform part has no response, the
    # noise's response is 1e-5 of the field; cast without the mean it would keep one digit
    shape = (32, 32)
    op = surface_operator(ELASTIC, 0.0, 0.01, shape, True)
    mask = np.ones(shape, dtype=bool)
    mask[3, 4] = mask[20, 7] = False
    z = 1.0 + 1e-5 * np.random.default_rng(3).standard_normal(mask.sum())
    ref = RestrictedOperator(op, mask, single=False).apply(z)
    got = RestrictedOperator(op, mask, single=True).apply(z)
    assert np.abs(got - ref).max() <= 1e-5 * np.abs(ref).max()


@pytest.mark.parametrize("single", [False, True])
@pytest.mark.parametrize("mat,velocity", [(ELASTIC, 0.0), (VISCO, 1.0)])
def test_the_preconditioner_inverts_the_full_periodic_cell_up_to_the_mean(mat, velocity, single):
    # full contact: the wake's restricted inverse is the filter's inverse (to its wrap) and the circulant
    # inverse of the rest is exact, so M A z = z less its mean
    shape = (32, 16)
    op = surface_operator(mat, velocity, 0.01, shape, True)
    rs = RestrictedOperator(op, np.ones(shape, dtype=bool), single=single)
    assert (op.wake is not None) == (velocity > 0)
    z = np.random.default_rng(4).standard_normal(rs.size)
    back = rs.inverse(rs.apply(z))
    np.testing.assert_allclose(back, z - z.mean(), rtol=0, atol=(2e-5 if single else 1e-9) * np.abs(z).max())
    out = np.empty(rs.size)
    assert rs.inverse(rs.apply(z), out) is out


def test_a_mask_of_another_shape_is_refused():
    op = surface_operator(ELASTIC, 0.0, 0.01, (8, 8), True)
    with pytest.raises(ValueError, match="mask shape"):
        RestrictedOperator(op, np.ones((8, 6), dtype=bool))
