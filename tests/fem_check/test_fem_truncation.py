"""Truncation: doubling the domain (Boussinesq displacements on its boundary) changes the results by
less than the discretisation error, estimated as the change under one mesh halving."""

from fem_check import HertzReference, solve_indentation

E, NU, R, P = 1.0, 0.47, 1.0, 0.05
KEYS = ("max_pressure", "approach", "max_reduced_stress", "contact_radius")


def test_domain_doubling_below_discretisation_error():
    a = HertzReference(E, NU, R, P).a
    kw = {"mesh_radius": 0.93 * a}
    base = solve_indentation(E, NU, R, P, 8, domain_radii=20.0, **kw)
    fine = solve_indentation(E, NU, R, P, 16, domain_radii=20.0, **kw)
    big = solve_indentation(E, NU, R, P, 8, domain_radii=40.0, **kw)
    assert big.params["domain_size"] >= 2 * base.params["domain_size"] - 1e-12
    for key in KEYS:
        trunc = abs(getattr(big, key) - getattr(base, key))
        disc = abs(getattr(fine, key) - getattr(base, key))
        assert trunc < disc, (key, trunc, disc)
