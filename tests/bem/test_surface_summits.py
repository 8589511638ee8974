"""Summits of a map of known spherical caps: centres, radii (to the O(d^2) of the second differences) and
heights; periodic wrap and free-map edges."""

import numpy as np
import pytest

from bem.surface.summits import find_summits

CAPS = [  # centre x, centre y, radius, apex height (length); map side 1
    (0.3125, 0.25, 0.4, 0.002),
    (0.71, 0.66, 0.25, 0.0),
    (0.23, 0.77, 0.6, -0.001),
]


def _caps(n: int, periodic: bool = False) -> np.ndarray:
    """The envelope of spherical caps ``z0 - (R - sqrt(R^2 - r^2))`` on an n x n map of side 1."""
    x = np.arange(n) / n
    X, Y = np.meshgrid(x, x, indexing="ij")
    out = np.full((n, n), -1.0)
    for cx, cy, R, z0 in CAPS:
        dx, dy = X - cx, Y - cy
        if periodic:
            dx, dy = (dx + 0.5) % 1.0 - 0.5, (dy + 0.5) % 1.0 - 0.5
        r2 = np.minimum(dx**2 + dy**2, 0.04)  # caps of base radius 0.2
        out = np.maximum(out, z0 - (R - np.sqrt(R * R - r2)))
    return out


def test_recovers_centres_radii_heights_with_order_two_radii():
    errs = []
    for n in (64, 128, 256):
        s = find_summits(_caps(n), 1.0 / n, periodic=False)
        assert s.count == 3
        order = np.argsort(s.pixels[:, 0])
        got = s.centres[order], s.radii[order], s.heights[order]
        want = sorted(CAPS)
        for k, (cx, cy, _r, z0) in enumerate(want):
            # the vertex of the quadratic through a cap: centre < 2.1e-4 d, height < 1.3e-3 d^2 off (measured)
            assert np.hypot(got[0][k, 0] - cx, got[0][k, 1] - cy) < 1e-3 / n
            assert got[2][k] == pytest.approx(z0, abs=2e-3 / n**2)
        rel = [abs(got[1][k] / w[2] - 1) for k, w in enumerate(want)]
        # caps whose apex lies between pixels: curvature taken up to d/2 off the apex, also O(d^2)
        assert max(rel) < 10.0 / n**2, rel
        errs.append(rel[want.index(CAPS[0])])  # (0.3125, 0.25): on a pixel centre on every grid
    # three-point curvature at a sphere's apex: R error (d^2/12) h''''/h'' = O(d^2)
    orders = np.log2(errs[0] / errs[1]), np.log2(errs[1] / errs[2])
    assert all(1.8 < q < 2.2 for q in orders), (errs, orders)


def test_pixel_summits_without_refinement():
    n = 64
    s = find_summits(_caps(n), 1.0 / n, periodic=False, refine=False)
    cx, cy = s.centres[np.argmax(s.heights)]
    # the tallest cap (0.3125, 0.25) sits on a pixel centre: exact centre and height
    assert (cx, cy) == (0.3125, 0.25)
    assert s.heights.max() == 0.002


def test_periodic_wrap_finds_a_cap_across_the_edge_and_free_edges_are_excluded():
    n = 64
    h = np.roll(_caps(n, periodic=True), (22, 0), axis=(0, 1))  # the (0.71, 0.66) cap now at x = 0.054...
    per = find_summits(h, 1.0 / n, periodic=True)
    assert per.count == 3
    h_edge = np.roll(_caps(n, periodic=True), (-20, 0), axis=(0, 1))  # the 0.3125 cap centre at pixel 0
    per_e = find_summits(h_edge, 1.0 / n, periodic=True)
    free_e = find_summits(h_edge, 1.0 / n, periodic=False)
    assert per_e.count == 3 and free_e.count == 2
    assert per.density == pytest.approx(3.0, rel=1e-12)


def test_bad_input():
    with pytest.raises(ValueError, match="pixel"):
        find_summits(np.zeros((4, 4)), 0.0, True)
    with pytest.raises(ValueError, match="heights"):
        find_summits(np.zeros((2, 4)), 1.0, True)
