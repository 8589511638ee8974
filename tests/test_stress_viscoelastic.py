"""Subsurface stress of viscoelastic sliding contacts (physics.md §5, §7): on the BEM pressure, the
reduced-stress field is asymmetric in x, and its maximum grows and moves toward the surface with c and
with the Deborah number (the fast limit is Hertz with the instantaneous modulus: a smaller contact)."""

import numpy as np
import pytest

from bem.contact import solve_contact
from bem.hertz import Hertz
from bem.material import Material
from bem.stress import default_depths, reduced_stress_profile, stress_on_xz_plane, von_mises

NU, LOAD, E_LONG = 0.47, 0.04, 2.0 * 1.47
A_LONG = Hertz(LOAD, 1.0, E_LONG / (1 - NU**2)).a


def _solve(c: float, deborah: float):
    mat = Material.from_c(E=c * E_LONG, nu=NU, c=c, lambdas=[1.0]) if c > 1 else Material(E=E_LONG, nu=NU)
    return solve_contact(mat, 1.0, np.array([[0.0, 0.0]]), LOAD, deborah * A_LONG, cells=16)


def _peak(sol):
    prof = reduced_stress_profile(sol.patches, NU, default_depths(A_LONG, depth=2 * A_LONG, points=120))
    return prof.peak_stress / E_LONG, prof.peak_depth / A_LONG, prof.peak_x / A_LONG


@pytest.fixture(scope="module")
def peaks():
    cases = {
        "c1": (1.0, 1.0),
        "c5": (5.0, 1.0),
        "c20": (20.0, 1.0),
        "slow": (5.0, 0.01),
        "fast": (5.0, 100.0),
    }
    return {k: _peak(_solve(*v)) for k, v in cases.items()}


def test_maximum_grows_and_rises_with_c(peaks):
    s1, d1, x1 = peaks["c1"]
    s5, d5, _ = peaks["c5"]
    s20, d20, _ = peaks["c20"]
    assert s1 < s5 < s20
    assert d1 > d5 > d20
    # c = 1 is Hertz: 0.5452 p0 at 0.5377 a (physics.md §5), to the 16-cell discretisation error.
    p0 = Hertz(LOAD, 1.0, E_LONG / (1 - NU**2)).p0
    assert s1 * E_LONG == pytest.approx(0.5452 * p0, rel=5e-3)
    assert d1 == pytest.approx(0.5377, abs=0.02)
    assert abs(x1) < 1e-9


def test_maximum_rises_with_deborah_number(peaks):
    _, d_slow, _ = peaks["slow"]
    _, d_mid, x_mid = peaks["c5"]
    _, d_fast, _ = peaks["fast"]
    assert d_mid < d_slow and d_fast < d_slow
    # the fast limit: Hertz with the instantaneous modulus, depth 0.5377 a_inst = 0.5377 c^(-1/3) a_long
    assert d_fast == pytest.approx(0.5377 * 5.0 ** (-1.0 / 3.0), abs=0.03)
    assert x_mid > 0.1  # the maximum sits toward the leading edge (+x)


def test_field_is_asymmetric_in_x():
    sol = _solve(5.0, 1.0)
    x = np.linspace(-1.5, 1.5, 61) * A_LONG
    z = np.array([0.1, 0.3, 0.6]) * A_LONG
    vm = von_mises(stress_on_xz_plane(sol.patches, NU, x, z))
    asym = np.abs(vm - vm[::-1]).max() / vm.max()
    assert asym > 0.1
    elastic = von_mises(stress_on_xz_plane(_solve(1.0, 1.0).patches, NU, x, z))
    assert np.abs(elastic - elastic[::-1]).max() / elastic.max() < 1e-9
