"""Subsurface stress under a map: the periodic Fourier solution against the free (exact cell-kernel) field of
the tiled pressure, the mean state of a laterally periodic half-space, the line evaluation against the
plane, and the free map against bem.stress for a sphere-sampled map solved by both contact solvers."""

import numpy as np
import pytest

from bem.grid import PressurePatch
from bem.material.viscoelastic import Material
from bem.solver.contact import solve_contact
from bem.stress import reduced_stress_profile, stress_on_plane, von_mises
from bem.surface import solve_map_contact
from bem.surface.stress import reduced_stress_lines, stress_line, stress_plane

NU = 0.3


@pytest.fixture(params=[False, True], ids=["double", "single"])
def planes_tol(request, monkeypatch):
    """The planes of reduced_stress_lines in double and in single precision (PLANES_SINGLE); the tolerance of
    their values relative to the largest stress: the order of the sums, or single precision's rounding of the
    spectra and the two transform passes (16 eps32 = 1.9e-6; measured 1.9e-7 on a 1024^2 map)."""
    import bem.surface.stress as st

    monkeypatch.setattr(st, "PLANES_SINGLE", request.param)
    return 16 * float(np.finfo(np.float32).eps) if request.param else 1e-12


def _compact_pattern(n: int) -> np.ndarray:
    """A 4 x 4 random block with zero net force in an n x n cell: its images' field decays fast."""
    blk = np.random.default_rng(0).random((4, 4))
    p = np.zeros((n, n))
    p[14:18, 12:16] = blk - blk.mean()
    return p


@pytest.mark.parametrize("zd", [0.5, 2.0])
def test_periodic_equals_the_free_field_of_the_tiled_pressure(zd):
    n, d = 32, 1.0 / 32
    p = _compact_pattern(n)
    per = stress_plane(p, d, NU, zd * d, periodic=True)
    errs = []
    for K in (2, 4):
        tiled = np.tile(p, (2 * K + 1, 2 * K + 1))
        free = stress_on_plane(PressurePatch(0.0, 0.0, d, tiled), NU, zd * d)[2][K * n:(K + 1) * n,
                                                                                  K * n:(K + 1) * n]
        errs.append(np.abs(per - free).max() / np.abs(free).max())
    # the images beyond K rings are missing from the tiling: their field falls like K^-2 (measured 7.5e-6
    # at K = 3, 2.2e-6 at K = 6, depth 2 d); the alias sum itself is converged to exp(-23) = 1e-10
    assert errs[1] < 0.5 * errs[0]
    assert errs[1] < 1e-5, errs


@pytest.mark.parametrize("nu", [0.0, NU, 0.5])
def test_mean_pressure_is_the_laterally_periodic_state(nu):
    # no mean in-plane strain: s_xx = s_yy = -nu/(1 - nu) p, from none at nu = 0 to hydrostatic at 0.5
    s = stress_plane(np.full((8, 6), 2.0), 0.1, nu, 0.37, periodic=True)
    np.testing.assert_allclose(s[..., 2], -2.0, rtol=1e-14)
    np.testing.assert_allclose(s[..., 0], -nu / (1 - nu) * 2.0, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(s[..., 1], -nu / (1 - nu) * 2.0, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(s[..., 3:], 0.0, atol=1e-15)


def test_traction_at_the_surface():
    # sigma_zz(0) = -p at pixel centres, tau_xz = tau_yz = 0; the alias sum, truncated at 16 rings there,
    # leaves 1.6e-5 of max p (measured; its half-weighted last ring makes the error O(rings^-2))
    p = _compact_pattern(32) + 1.0
    s = stress_plane(p, 1 / 32, NU, 0.0, periodic=True)
    np.testing.assert_allclose(s[..., 2], -p, atol=5e-5 * p.max())
    np.testing.assert_allclose(s[..., 4:], 0.0, atol=1e-12)


@pytest.mark.parametrize("periodic", [True, False])
def test_line_evaluation_and_worst_line(periodic, planes_tol):
    n, d = 32, 1.0 / 32
    p = np.zeros((n, n))
    p[10:13, 5:8] = 1.0
    p[20:22, 20:22] = 3.0  # the heavier, smaller spot: the worst line runs through it
    z = np.array([0.5, 1.5, 4.0]) * d
    prof = reduced_stress_lines(p, d, NU, z, periodic)
    assert prof.worst_line in (20, 21) and prof.track == prof.worst_line
    planes = np.stack([von_mises(stress_plane(p, d, NU, zk, periodic)) for zk in z], axis=-1)
    tol = (planes_tol if periodic else 1e-12) * planes.max()  # the free map has no single-precision planes
    np.testing.assert_allclose(prof.line, planes[:, prof.track], rtol=0, atol=tol)
    np.testing.assert_allclose(prof.line_max, planes.max(axis=0).T, rtol=0, atol=tol)
    given = reduced_stress_lines(p, d, NU, z, periodic, track=6)
    np.testing.assert_allclose(given.line, stress_line(p, d, NU, z, 6, periodic), rtol=0, atol=tol)


def test_free_sphere_map_matches_bem_stress():
    mat = Material(E=2.0 * (1.0 + NU), nu=NU)
    sol = solve_contact(mat, 1.0, np.array([[0.0, 0.0]]), 0.04, 0.0, cells=16, tol=1e-10)
    h = sol.h
    m = 12
    x = h * np.arange(-m, m + 1)
    s = solve_map_contact(mat, -(x[:, None] ** 2 + x[None, :] ** 2) / 2.0, h, load=0.04, periodic=False,
                          tol=1e-10)
    a = 0.5 * 16 * h
    depths = np.array([0.3, 0.5, 1.0, 2.0]) * a  # deep enough for the maximum to sit on the axis x = 0
    ref = reduced_stress_profile(sol.patches, NU, depths, y=0.0)
    mine = reduced_stress_lines(s.pressure, h, NU, depths, periodic=False, track=m)
    np.testing.assert_allclose(mine.sigma_max, ref.sigma_max, rtol=1e-10)  # two summations: 2.4e-11
    np.testing.assert_allclose(mine.x_of_max - m * h, ref.x_of_max, atol=1e-12, rtol=0)


def test_bad_input():
    allowed = r"depths: must be a 1-D array of finite depths >= 0 \(length\)"
    for bad in (np.array([-1.0]), np.array([0.1, np.nan]), np.zeros((2, 2))):
        with pytest.raises(ValueError, match=allowed):
            reduced_stress_lines(np.ones((4, 4)), 0.1, NU, bad, True)
    with pytest.raises(ValueError, match="track"):
        reduced_stress_lines(np.ones((4, 4)), 0.1, NU, np.array([1.0]), True, track=7)
    for nu in (0.7, 0.5001, -1e-9, float("nan")):
        with pytest.raises(ValueError, match="nu"):
            stress_plane(np.ones((4, 4)), 0.1, nu, 1.0, True)


def test_alias_rings_are_the_fewest_whose_next_ring_is_damped():
    """The periodic stress sums the alias rings R = 1, 2, ... until the first omitted ring R + 1, whose
    nearest alias is at |q| = 2 pi (R + 1/2)/d, is damped by exp(-|q| z) below exp(-23) = 1e-10, and no more
    (the cost is O(R^2) terms per point of the sum); shallower than 23 d/(2 pi 16.5) = 0.22 d the 16-ring cap
    applies, and at the surface (no damping) the cap."""
    from bem.surface.alias import ALIAS_DECAY, MAX_RINGS, alias_rings

    d = 0.3
    assert alias_rings(0.0, d) == MAX_RINGS
    for z in d * np.array([0.05, 0.2, 0.25, 0.3, 0.5, 1.0, 1.7, 3.0, 4.0, 10.0]):
        R = alias_rings(z, d)
        if R == MAX_RINGS:
            assert 2.0 * np.pi * (MAX_RINGS - 0.5) / d * z < ALIAS_DECAY
            continue
        assert 2.0 * np.pi * (R + 0.5) / d * z >= ALIAS_DECAY, z
        assert R == 0 or 2.0 * np.pi * (R - 0.5) / d * z < ALIAS_DECAY, z
    assert [alias_rings(z * d, d) for z in (0.25, 1.0, 10.0)] == [15, 4, 0]


@pytest.mark.parametrize("shape", [(16, 16), (13, 10)])
def test_fast_periodic_path_equals_the_direct_alias_sum(
    shape, monkeypatch, direct_periodic_stress, planes_tol
):
    """The periodic planes and lines (mirrored kx rows, the sinc tables, the aliases' sum, the pruned ky
    columns, five deviatoric fields, the worst line kept from the planes or re-evaluated) equal the direct
    alias sum to 1e-12 of the largest stress, the two differing only in the order of the sums (the planes
    of reduced_stress_lines to their precision's tolerance)."""
    import bem.surface.stress as st

    rng = np.random.default_rng(7)
    p = np.clip(rng.normal(0.0, 1.0, shape), 0.0, None)
    d, nu = 0.1, 0.3
    z = d * np.array([0.0, 0.3, 1.0, 2.5, 6.0, 20.0])
    ref = np.stack([von_mises(direct_periodic_stress(p, d, nu, zk)) for zk in z])  # (nz, nx, ny)
    scale = ref.max()
    worst = int(np.argmax(ref.max(axis=1).max(axis=0)))
    for zk, r in zip(z, ref, strict=True):
        assert np.abs(von_mises(stress_plane(p, d, nu, zk, True)) - r).max() <= 1e-12 * scale
    evaluated = []

    def counted(*args, **kwargs):
        evaluated.append(len(args[3]))
        return stress_line(*args, **kwargs)

    monkeypatch.setattr(st, "stress_line", counted)
    # 1 candidate, the deepest depth first: the deep planes' largest lines are not the worst line, whose
    # values there come from stress_line
    for candidates, order in ((st.CANDIDATES, slice(None)), (1, slice(None, None, -1))):
        monkeypatch.setattr(st, "CANDIDATES", candidates)
        prof = reduced_stress_lines(p, d, nu, z[order], True)
        assert prof.track == worst
        assert np.abs(prof.line_max - ref[order].max(axis=1)).max() <= planes_tol * scale
        assert np.abs(prof.line - ref[order][:, :, worst].T).max() <= planes_tol * scale
        assert (sum(evaluated) > 0) == (candidates == 1), evaluated
    given = reduced_stress_lines(p, d, nu, z, True, track=2)
    assert np.abs(given.line - ref[:, :, 2].T).max() <= planes_tol * scale
    assert np.abs(stress_line(p, d, nu, z, 2, True) - ref[:, :, 2].T).max() <= 1e-12 * scale


def test_depths_in_any_order_give_each_plane_s_stress(planes_tol):
    # deep depths cut the high ky columns (their spectra are 0) and shallow ones use them all: in an order
    # that cuts, widens and cuts again, the kept spectra must not carry a shallower depth's columns
    n, d = 32, 1.0 / 32
    p = np.zeros((n, n))
    p[4:9, 3:6] = 1.0
    p[18:20, 22:27] = 2.0
    z = np.array([12.0, 2.0, 8.0, 0.5, 16.0, 1.0]) * d
    prof = reduced_stress_lines(p, d, NU, z, True)
    planes = np.stack([von_mises(stress_plane(p, d, NU, zk, True)) for zk in z], axis=-1)
    np.testing.assert_allclose(prof.line_max, planes.max(axis=0).T, rtol=0, atol=planes_tol * planes.max())
    np.testing.assert_allclose(prof.line, planes[:, prof.track], rtol=0, atol=planes_tol * planes.max())
