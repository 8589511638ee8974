"""fem_check.edge: the contact radius below the mesh from the pressure's square-root edge, on Hertz's
pressure sampled at vertices and on the FE solutions of the half-space and of a thick layer."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from fem_check import HertzReference, solve_indentation
from fem_check.edge import pressure_edge_radius
from fem_check.layer_reference import thick_layer_contact

E, R, NU = 1.0, 1.0, 0.3
#: Hertz contact radius of the load (length).
A_HERTZ = 0.1
LOAD = 4.0 * E / (1.0 - NU**2) * A_HERTZ**3 / (3.0 * R)


def _sampled(n: int, oscillation: float = 0.0) -> float:
    """Relative error of the estimate on Hertz's pressure at vertices ``a/n`` apart, with an alternating
    relative oscillation of amplitude ``oscillation`` decaying over three elements inside the edge (the FE
    multiplier's)."""
    h = A_HERTZ / n
    r = np.arange(0.0, 1.5 * A_HERTZ, h)
    p = np.sqrt(np.clip(1.0 - (r / A_HERTZ) ** 2, 0.0, None))
    p *= 1.0 + oscillation * (-1.0) ** np.arange(r.size) * np.exp(-(A_HERTZ - r) / (3.0 * h))
    last = float(r[p > 0].max())
    return pressure_edge_radius(r, p, (last, last + h)) / A_HERTZ - 1.0


def test_sampled_hertz_converges_below_the_mesh():
    """Measured -8.5e-4 at 32 and -2.9e-4 at 64 vertices per radius (order 1.5: the pair means and the
    band); asserted 1.5e-3 and order > 1.2. A 5 % oscillation moves it by 5e-4 (measured)."""
    e32, e64 = _sampled(32), _sampled(64)
    assert abs(e32) < 1.5e-3
    assert np.log2(abs(e32 / e64)) > 1.2
    assert abs(_sampled(32, 0.05)) < 1.5e-3


@cache
def _fe(n: int, thickness: float | None):
    base = "bonded"
    kw = {} if thickness is None else {"thickness": thickness, "base": base, "mesh_radius": 0.93 * A_HERTZ,
                                       "layer_extent": 8.0}
    res = solve_indentation(E, NU, R, LOAD, n, **kw)
    return pressure_edge_radius(res.r_nodes, res.pressure, res.contact_radius_bracket)


@pytest.mark.parametrize("thickness", [None, 10.0 * A_HERTZ])
def test_fe_edge_radius_against_hertz_and_the_thick_limit(thickness):
    """The half-space against Hertz, t = 10 a against Hertz with the thick layer's curvature correction
    (its own error 1e-2 of the shift, O((a/t)^2)): measured -7.8e-3 / -7.3e-4 (half-space, 16 / 32
    elements per radius) and +1.0e-2 / +2.1e-4 (t = 10 a); asserted 2e-3 at 32 elements and at least first
    order between the meshes (measured ratios 11 and 49)."""
    hz = HertzReference(E, NU, R, LOAD)
    if thickness is None:
        exact, own = hz.a, 0.0
    else:
        ref = thick_layer_contact(E, NU, R, LOAD, thickness, "bonded")
        exact, own = ref.a, 1e-2 * abs(ref.a / hz.a - 1.0)
    e16, e32 = _fe(16, thickness) / exact - 1.0, _fe(32, thickness) / exact - 1.0
    assert abs(e32) < 2e-3 + own
    assert abs(e16) > 2.0 * abs(e32)
