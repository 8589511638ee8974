"""Subsurface stress of viscoelastic sliding contacts (physics.md §5, §7): on the BEM pressure, the
reduced-stress field is asymmetric in x, and its maximum grows and moves toward the surface with c and
with the Deborah number (the fast limit is Hertz with the instantaneous modulus: a smaller contact)."""

import numpy as np
import pytest

from bem.material.viscoelastic import Material
from bem.reference.hertz import Hertz
from bem.solver.contact import solve_contact
from bem.stress import default_depths, reduced_stress_profile, stress_on_xz_plane, von_mises
from validation.cases import hertz_axis_von_mises, refine_max
from validation.checks import SAFETY, richardson

NU, LOAD, E_LONG = 0.47, 0.04, 2.0 * 1.47
A_LONG = Hertz(LOAD, 1.0, E_LONG / (1 - NU**2)).a
DEPTHS = default_depths(A_LONG, depth=2 * A_LONG, points=120)
#: Order of the peak of the profile (an integral of the pressure, square-root edge; validation/elastic.py).
PEAK_ORDER = 1.5


def _material(c: float) -> Material:
    return Material.from_c(E=c * E_LONG, nu=NU, c=c, lambdas=[1.0]) if c > 1 else Material(E=E_LONG, nu=NU)


def _solve(c: float, deborah: float, cells: int = 16):
    return solve_contact(_material(c), 1.0, np.array([[0.0, 0.0]]), LOAD, deborah * A_LONG, cells=cells)


def _peak(sol):
    """Peak stress (E_LONG), its sampled depth and x (A_LONG), and the depth refined by the parabola through
    the three samples around it (A_LONG)."""
    prof = reduced_stress_profile(sol.patches, NU, DEPTHS)
    refined = refine_max(DEPTHS, prof.sigma_max)[1] / A_LONG
    return prof.peak_stress / E_LONG, prof.peak_depth / A_LONG, prof.peak_x / A_LONG, refined


@pytest.fixture(scope="module")
def peaks():
    cases = {
        "c1": (1.0, 1.0),
        "c5": (5.0, 1.0),
        "c20": (20.0, 1.0),
        "slow": (5.0, 0.01),
        "fast": (5.0, 100.0),
        "instantaneous": (5.0, 1e4),
    }
    out = {k: _peak(_solve(*v)) for k, v in cases.items()}
    out["c1 coarse"] = _peak(_solve(1.0, 1.0, cells=8))
    out["instantaneous coarse"] = _peak(_solve(5.0, 1e4, cells=8))
    return out


def _hertz_on_samples(modulus: float, value: float, depth: float, tol: float):
    """Closed-form Hertz (modulus E) on the axis at the sampled DEPTHS (in E_LONG and A_LONG units): the
    error of ``value`` against the sampled maximum, and whether ``depth`` is the sampled depth of that
    maximum or a neighbour within ``2 tol`` of it (a near tie that the discretisation error may flip)."""
    hz = Hertz(LOAD, 1.0, modulus / (1 - NU**2))
    exact = hertz_axis_von_mises(hz, NU, DEPTHS) / E_LONG
    k = int(np.argmax(exact))
    allowed = [j for j in (k - 1, k, k + 1) if exact[k] - exact[j] <= 2.0 * tol]
    return abs(value - exact[k]), bool(np.isclose(DEPTHS[allowed] / A_LONG, depth, rtol=0, atol=1e-12).any())


def test_maximum_grows_and_rises_with_c(peaks):
    s1, d1, x1, r1 = peaks["c1"]
    s5, d5, *_ = peaks["c5"]
    s20, d20, *_ = peaks["c20"]
    assert s1 < s5 < s20
    assert d1 > d5 > d20
    # Guards against: errors of a few 1e-3 in sigma_p (e.g. +0.3 %) passing the old 5e-3 / 0.02 a bounds.
    # c = 1 is Hertz (0.5452 p0 at 0.5377 a on the axis, physics.md §5), compared on the same sampled
    # depths so that only the 16-cell discretisation error remains; its bound is SAFETY x the Richardson
    # estimate from 8 and 16 cells at PEAK_ORDER (measured 3.2e-4 relative, bound 1.6e-3; before: 5e-3, and
    # 0.02 a on the depth, which is now the sampled depth of the exact maximum).
    tol = SAFETY * richardson(s1, peaks["c1 coarse"][0], PEAK_ORDER)
    err, depth_ok = _hertz_on_samples(E_LONG, s1, d1, tol)
    assert err <= tol, (err, tol)
    assert depth_ok, d1
    # the refined depth against 0.5377 a (four digits: +-5e-5 a), SAFETY x Richardson of the refined depth
    # from 8 and 16 cells at PEAK_ORDER (measured 2.2e-4 a, bound 9e-4 a)
    tol_z = SAFETY * richardson(r1, peaks["c1 coarse"][3], PEAK_ORDER) + 5e-5
    assert abs(r1 - 0.5377) <= tol_z, (r1, tol_z)
    assert abs(x1) < 1e-9


def test_maximum_rises_with_deborah_number(peaks):
    _, d_slow, *_ = peaks["slow"]
    _, d_mid, x_mid, _ = peaks["c5"]
    _, d_fast, *_ = peaks["fast"]
    assert d_mid < d_slow and d_fast < d_slow
    assert x_mid > 0.1  # the maximum sits toward the leading edge (+x)


def test_fast_limit_is_instantaneous_hertz(peaks):
    """De = 1e4: Hertz with the instantaneous modulus (depth 0.5377 a_inst = 0.5377 c^(-1/3) a_long). The
    viscoelastic remainder is O(kappa ln(De)/De) = 3.7e-3 on the approach (physics.md §3, test_contact_*),
    a third of that on the peak stress (p0 ~ D^(1/2), sigma ~ P^(1/3)); added to SAFETY x the Richardson
    estimate from 8 and 16 cells. (Before: 0.03 a_long on the depth at De = 100, where that remainder is
    0.18 and the bound could not be tighter.)"""
    s, d, _, r = peaks["instantaneous"]
    mat = _material(5.0)
    remainder = float(mat.kappa.sum()) * np.log(1e4) / 1e4 / 3.0
    tol = SAFETY * richardson(s, peaks["instantaneous coarse"][0], PEAK_ORDER) + remainder * s
    err, depth_ok = _hertz_on_samples(mat.E, s, d, tol)
    # a bound from the Richardson estimate (SAFETY x) plus the remainder: measured 0.14 x it
    assert err <= tol, (err, tol)
    assert depth_ok, d
    # refined depth: the contact radius, hence the depth, carries half the approach's remainder
    z_inst = 0.5377 * 5.0 ** (-1.0 / 3.0)
    tol_z = SAFETY * richardson(r, peaks["instantaneous coarse"][3], PEAK_ORDER)
    tol_z += (1.5 * remainder + 5e-5) * z_inst
    # the same kind of bound on the depth: measured 0.058 x it
    assert abs(r - z_inst) <= tol_z, (r, z_inst, tol_z)


def test_field_is_asymmetric_in_x():
    sol = _solve(5.0, 1.0)
    x = np.linspace(-1.5, 1.5, 61) * A_LONG
    z = np.array([0.1, 0.3, 0.6]) * A_LONG
    vm = von_mises(stress_on_xz_plane(sol.patches, NU, x, z))
    asym = np.abs(vm - vm[::-1]).max() / vm.max()
    assert asym > 0.1
    elastic = von_mises(stress_on_xz_plane(_solve(1.0, 1.0).patches, NU, x, z))
    assert np.abs(elastic - elastic[::-1]).max() / elastic.max() < 1e-9
