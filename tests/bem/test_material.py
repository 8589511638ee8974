"""Material: the c-shorthand, moduli, dimensionless groups, complex compliance limits."""

import numpy as np
import pytest

from bem.material.viscoelastic import CreepTerm, Material


def test_c_shorthand_gives_c_eff_equal_c():
    m = Material.from_c(E=10.0, nu=0.47, c=5.0, lambdas=[0.001, 0.005, 0.0002])
    assert m.c_eff == pytest.approx(5.0, rel=1e-14)
    assert np.allclose(m.k, 4.0 / (3.0 * np.array([0.001, 0.005, 0.0002])), rtol=1e-12, atol=0)
    assert m.E_long == pytest.approx(2.0, rel=1e-12)
    assert m.G_long == pytest.approx(m.G / 5.0, rel=1e-12)


def test_c_one_is_elastic():
    m = Material.from_c(E=3.0, nu=0.3, c=1.0, lambdas=[0.1])
    assert m.is_elastic and m.c_eff == 1.0 and m.E_long == 3.0


def test_from_long_term_round_trip():
    terms = (CreepTerm(k=2.0, lam=0.5), CreepTerm(k=10.0, lam=0.1))
    m = Material.from_long_term(E_long=2.94, nu=0.47, terms=terms)
    assert m.E_long == pytest.approx(2.94, rel=1e-12)
    assert m.c_eff == pytest.approx(1 + 1.0 + 1.0, rel=1e-12)


def test_complex_compliance_limits_and_sign():
    m = Material.from_c(E=5.0, nu=0.4, c=5.0, lambdas=[1.0])
    assert m.complex_compliance(0.0).real == pytest.approx(1.0 / m.E_long, rel=1e-12)
    assert abs(m.complex_compliance(1e9) - 1.0 / m.E) < 1e-9
    # Loss: strain lags stress, Im J* < 0 for omega > 0; maximum loss at omega lambda = 1.
    w = np.logspace(-3, 3, 601)
    j = m.complex_compliance(w)
    assert np.all(j.imag < 0)
    assert w[np.argmin(j.imag)] == pytest.approx(1.0, rel=0.012)  # half the spacing; measured 0.0


def test_sliding_factor_matches_compliance():
    m = Material.from_c(E=5.0, nu=0.4, c=3.0, lambdas=[0.2, 2.0])
    kx, V = np.linspace(-5, 5, 11), 0.7
    assert np.allclose(m.sliding_factor(kx, V), m.E * m.complex_compliance(-kx * V), rtol=1e-12, atol=0)


def test_paper_groups_and_deborah():
    m = Material.from_c(E=5 * 2 * 1.47, nu=0.47, c=5.0, lambdas=[0.001])
    g = m.paper_groups(radius=1.0, load=0.12, velocity=1.25)
    assert g["P_prime"] == pytest.approx(0.12 / m.G_long, rel=1e-12)
    assert g["A"][0] == pytest.approx(1.0 / (0.001 * 1.25), rel=1e-12)
    assert g["B"][0] == pytest.approx(m.k[0] * 1.0 / 1.25, rel=1e-12)
    assert m.deborah(1.25, 0.2)[0] == pytest.approx(1.25 * 0.001 / 0.2, rel=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [({"E": -1.0, "nu": 0.3}, "E"), ({"E": 1.0, "nu": 0.5}, "nu"), ({"E": 1.0, "nu": -0.1}, "nu")],
)
def test_invalid_material(kwargs, word):
    with pytest.raises(ValueError, match=word):
        Material(**kwargs)


def test_invalid_terms_and_c():
    with pytest.raises(ValueError, match="lambda"):
        CreepTerm(k=1.0, lam=0.0)
    with pytest.raises(ValueError, match="c = "):
        Material.from_c(E=1.0, nu=0.3, c=0.5, lambdas=[1.0])
    with pytest.raises(ValueError, match="lambdas"):
        Material.from_c(E=1.0, nu=0.3, c=2.0, lambdas=[])
