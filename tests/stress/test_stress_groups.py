"""The reduced-stress profile and the XZ plane of contacts far apart, group by group (bem.stress.groups).

Independent checks: the whole-box profile (:func:`reduced_stress_profile` on the bounding box of all
patches) where it is affordable, the single contact's profile where the other is 1e5 away, and a brute
force grouping of random boxes.
"""

from __future__ import annotations

import time
import tracemalloc

import numpy as np
import pytest

from bem.grid import PressurePatch
from bem.plan.box_groups import SEPARATION_FACTOR, group_boxes
from bem.reference.hertz_stress import hertz_patch
from bem.stress import reduced_stress_profile, stress_at_points, stress_on_xz_plane
from bem.stress.evaluate import stress_of_cells
from bem.stress.groups import (
    grouped_reduced_stress_profile,
    grouped_stress_on_xz_plane,
    separation,
)

NU = 0.47
DEPTHS = np.linspace(0.0, 2.0, 41)


def shifted(p: PressurePatch, dx: float, scale: float = 1.0) -> PressurePatch:
    """The patch moved by a whole number of cells (close to dx) along x, its pressure times ``scale``."""
    k = round(dx / p.h)
    return PressurePatch(x0=p.x0 + k * p.h, y0=p.y0, h=p.h, p=scale * p.p)


@pytest.fixture(scope="module")
def sphere() -> PressurePatch:
    return hertz_patch(a=0.3, p0=1.0, cells=24)


def test_one_group_is_the_plain_profile(sphere):
    near = [sphere, shifted(sphere, 1.0)]
    grouped = grouped_reduced_stress_profile(near, NU, DEPTHS)
    plain = reduced_stress_profile(near, NU, DEPTHS)
    assert grouped.groups == 1
    np.testing.assert_array_equal(grouped.sigma_max, plain.sigma_max)


def test_groups_just_beyond_the_separation_match_the_whole_box(sphere):
    """Two contacts (the second carries half the load) just beyond the grouping distance: the grouped
    profile equals the whole-box profile to the rule's bound, far / SEPARATION_FACTOR, plus the rounding of
    the two evaluations (1e-10 relative; measured difference 1.3e-7 relative, bound 2.9e-5)."""
    gap = 1.05 * separation([sphere], DEPTHS.max())
    pair = [sphere, shifted(sphere, gap + 0.72, 0.5)]
    grouped = grouped_reduced_stress_profile(pair, NU, DEPTHS)
    whole = reduced_stress_profile(pair, NU, DEPTHS)
    assert grouped.groups == 2
    bound = grouped.far_field / SEPARATION_FACTOR + 1e-10 * whole.sigma_max
    assert np.all(np.abs(grouped.sigma_max - whole.sigma_max) <= bound)
    assert np.all(grouped.far_field > 0.0)  # the other contact's field was added, not ignored


def test_far_apart_pair_costs_what_one_costs(sphere):
    """1e5 apart: the single contact's profile to the far-field bound (~(a/d)^2, here ~1e-11), in about
    the time and memory of one contact (the box around both would be 1e5/h ~ 4e6 columns)."""
    pair = [sphere, shifted(sphere, 1e5)]

    def measure(patches):
        tracemalloc.start()
        t0 = time.perf_counter()
        prof = grouped_reduced_stress_profile(patches, NU, DEPTHS)
        dt = time.perf_counter() - t0
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        return prof, dt, peak

    measure([sphere])  # compile and warm the kernel caches
    one, t_one, m_one = measure([sphere])
    two, t_two, m_two = measure(pair)
    assert two.groups == 2
    # plus the rounding of the two evaluations of the contact's own field (line engine and direct
    # summation, each about eps sum |D| |f|: 1e-10 relative covers it)
    assert np.all(np.abs(two.sigma_max - one.sigma_max) <= two.far_field * (1 + 1 / SEPARATION_FACTOR)
                  + 1e-10 * one.sigma_max)
    assert np.max(two.far_field) < 1e-9 * np.max(one.sigma_max)
    assert m_two < 3 * m_one + 2**20
    assert t_two < 4 * t_one + 0.5


def test_xz_plane_of_a_far_group_is_its_plane_plus_the_far_field(sphere):
    pair = [sphere, shifted(sphere, 1e4)]
    x = sphere.x[::3]
    z = np.linspace(0.05, 1.0, 7)
    got = grouped_stress_on_xz_plane(pair, NU, x, z)
    own = stress_on_xz_plane([sphere], NU, x, z)
    X, Z = np.meshgrid(x, z, indexing="ij")
    pts = np.column_stack([X.ravel(), np.zeros(X.size), Z.ravel()])
    exact_far = stress_at_points([pair[1]], NU, pts).reshape(own.shape)
    # the far field's expansion at 1e4 radii: measured 1.1e-2 x the former rtol=1e-3, atol=1e-12 max|own|
    np.testing.assert_allclose(got - own, exact_far, rtol=5e-5, atol=5e-14 * np.abs(own).max())


def test_far_field_cell_is_the_point_load_limit(sphere):
    """A group replaced by one cell of its load at its centroid: relative error O((s/d)^2) against the
    exact field of the group (s = the group's size, d the distance); three distances show the order."""
    errs = []
    for d in (20.0, 40.0, 80.0):  # beyond ~50 s the expansion is asymptotic
        pts = np.array([[d, 0.3, 0.5], [-d, -0.2, 1.0]])
        exact = stress_at_points([sphere], NU, pts)
        approx = stress_of_cells(np.array([[0.0, 0.0]]), np.array([sphere.load]), sphere.h, NU, pts)
        errs.append(np.max(np.abs(approx - exact)) / np.max(np.abs(exact)))
    rates = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(rates > 1.8), (errs, rates)


def test_group_boxes_agree_with_brute_force():
    rng = np.random.default_rng(5)
    lo = rng.uniform(0, 100, (300, 2))
    hi = lo + rng.uniform(0.1, 3.0, (300, 2))
    gap = 2.0
    labels = group_boxes(lo, hi, gap)
    d = np.max(np.maximum(lo[:, None, :] - hi[None, :, :], lo[None, :, :] - hi[:, None, :]), axis=2)
    adj = d < gap
    # connected components by repeated boolean matrix products
    reach = adj | np.eye(300, dtype=bool)
    for _ in range(10):
        reach = (reach.astype(np.int64) @ reach.astype(np.int64)) > 0
    same = labels[:, None] == labels[None, :]
    assert np.array_equal(same, reach)
