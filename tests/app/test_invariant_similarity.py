"""Similarity: with the dimensionless groups of physics.md §2 fixed, the dimensionless outputs do not change.

Lengths x ell, moduli x s, times x tau: radii, centres, apex heights, a layer's thickness, the track, the
damage window by ell;
E_long (or the relaxation moduli) by s; retardation/relaxation times by tau; the load by s ell^2 (P' fixed);
the velocity by ell/tau (A_j = r/(lambda_j V) fixed). Then mu, sigma~_p, the incubation path S'*, the load
shares and De are unchanged, every length scales by ell, every pressure and stress by s, every area by
ell^2, and the wear curve h(S') by ell. The mesh (cells per contact diameter) is dimensionless, so the two
runs are the same discrete problem: they agree to the solver tolerance (1e-8, relative), not to a
discretisation error.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import pytest

import elastowear as ew

ELL, S, TAU = 2.5, 7.0, 0.3
#: The contact solve converges to 1e-8 (pipeline tol) relative to the load: a scaled scene may stop at
#: another iterate within it (measured: at most 1.4e-10).
REL = 1e-8
#: The layer's scaled run takes other iterations than the unscaled one (39 against 47 operator products
#: at the solver level), so the two agree to the solver's accuracy, not to rounding: measured 1.2e-7 of
#: the largest pressure.
LAYER_REL = 5e-7
WANT = ["contact", "stress_profile", "stress_xz", "wear"]
ROW = {
    "material": {"nu": 0.47, "E_long": 2.94, "c": 5.0, "lambdas": [0.3, 1.5, 0.06]},
    "asperities": {"radii": [1.0, 0.6, 1.4], "positions": [[-1.0, 0.0], [0.0, 0.0], [1.1, 0.05]],
                   "heights": [0.0, 0.002, -0.001]},
    "sliding": {"load": 0.12, "velocity": 1.25},
    "mesh": {"cells": 14}, "stress": {"points": 30, "track": 0.03},
    "wear": {"path": 4.0, "threshold": 0.02, "window": 1.5}, "output": {"want": WANT},
}
MERGED = {
    "material": {"nu": 0.45,
                 "relaxation": {"E_inf": 2.9, "terms": [{"E": 6.0, "tau": 0.2}, {"E": 4.0, "tau": 1.0}]},
                 "temperature": 25.0, "wlf": {"C1": 17.44, "C2": 51.6, "T_ref": 20.0}},
    "asperities": {"radii": [1.0, 0.7], "positions": [[-0.12, 0.02], [0.1, -0.03]]},
    "sliding": {"load": 0.08, "velocity": 0.05},
    "mesh": {"cells": 14}, "stress": {"points": 30},
    "wear": {"path": 3.0, "window": 1.0}, "output": {"want": WANT},
}
#: two spheres on a layer on a frictionless base: the thickness is a length like the others
LAYER = {
    "material": {"nu": 0.45, "E_long": 1.3, "c": 4.0, "lambdas": [0.4], "thickness": 0.4,
                 "base": "frictionless"},
    "asperities": {"radii": [1.0, 0.8], "positions": [[-0.5, 0.0], [0.6, 0.1]]},
    "sliding": {"load": 0.05, "velocity": 0.8},
    "mesh": {"cells": 14}, "stress": {"points": 30},
    "wear": {"path": 3.0, "window": 0.3}, "output": {"want": WANT},
}


def _scaled(scene: dict[str, Any]) -> dict[str, Any]:
    s = copy.deepcopy(scene)
    m, a = s["material"], s["asperities"]
    if "relaxation" in m:
        m["relaxation"]["E_inf"] *= S
        for t in m["relaxation"]["terms"]:
            t["E"] *= S
            t["tau"] *= TAU
    else:
        m["E_long"] *= S
        m["lambdas"] = [lam * TAU for lam in m["lambdas"]]
    if "thickness" in m:
        m["thickness"] *= ELL
    a["radii"] = [r * ELL for r in a["radii"]]
    a["positions"] = [[x * ELL, y * ELL] for x, y in a["positions"]]
    if "heights" in a:
        a["heights"] = [z * ELL for z in a["heights"]]
    s["sliding"]["load"] *= S * ELL**2
    s["sliding"]["velocity"] *= ELL / TAU
    if "track" in s["stress"]:
        s["stress"]["track"] *= ELL
    s["wear"]["window"] *= ELL
    return s


def _ok(a: float, b: float, what: str, rel: float = REL) -> None:
    assert a == pytest.approx(b, rel=rel, abs=1e-14), what


@pytest.mark.parametrize("scene", [ROW, MERGED, LAYER],
                         ids=["row-c-shorthand", "merged-relaxation-wlf", "frictionless-layer"])
def test_dimensionless_outputs_unchanged(scene):
    rel = LAYER_REL if "thickness" in scene["material"] else REL
    base = ew.run(copy.deepcopy(scene), progress=False)
    big = ew.run(_scaled(scene), progress=False)
    b, o = base.summary, big.summary
    _ok(o["derived"]["c_eff"], b["derived"]["c_eff"], "c_eff", rel)
    _ok(o["derived"]["P_prime"], b["derived"]["P_prime"], "P_prime", rel)
    _ok(TAU * o["derived"]["V_prime"], b["derived"]["V_prime"], "V_prime", rel)  # V' = (V/r) x 1 time unit
    np.testing.assert_allclose(o["derived"]["deborah"], b["derived"]["deborah"], rtol=rel)
    _ok(o["derived"]["E_long"], S * b["derived"]["E_long"], "E_long", rel)
    cb, co = b["contact"], o["contact"]
    _ok(co["friction_coefficient"], cb["friction_coefficient"], "mu", rel)
    _ok(co["approach"], ELL * cb["approach"], "approach", rel)
    _ok(co["max_pressure"], S * cb["max_pressure"], "max_pressure", rel)
    _ok(co["contact_area"], ELL**2 * cb["contact_area"], "contact_area", rel)
    _ok(co["cell_size"], ELL * cb["cell_size"], "cell_size", rel)
    for ab, ao in zip(cb["asperities"], co["asperities"], strict=True):
        _ok(ao["load"], S * ELL**2 * ab["load"], "load", rel)
        _ok(ao["contact_area"], ELL**2 * ab["contact_area"], "area", rel)
        _ok(ao["max_pressure"], S * ab["max_pressure"], "p_max", rel)
        for k in ("x", "y", "x_min", "x_max"):
            _ok(ao[k], ELL * ab[k], k, rel)
    for sec in ("stress", "stress_xz"):
        _ok(o[sec]["max_reduced_stress_over_E_long"], b[sec]["max_reduced_stress_over_E_long"], sec, rel)
        _ok(o[sec]["max_reduced_stress"], S * b[sec]["max_reduced_stress"], sec, rel)
        for k in ("depth_of_max", "x_of_max", "track"):
            _ok(o[sec][k], ELL * b[sec][k], f"{sec}.{k}", rel)
    wb, wo = b["wear"], o["wear"]
    _ok(wo["incubation_path"], wb["incubation_path"], "S'*", rel)
    for k in ("first_layer_thickness", "steady_rate", "steady_rate_estimate"):
        _ok(wo[k], ELL * wb[k], k, rel)
    np.testing.assert_allclose(big.profile["depth"], ELL * base.profile["depth"], rtol=rel)
    np.testing.assert_allclose(big.profile["sigma_tilde"], base.profile["sigma_tilde"], rtol=rel,
                               atol=rel * base.profile["sigma_tilde"].max())
    np.testing.assert_allclose(big.stress_xz["stress"], S * base.stress_xz["stress"], rtol=rel,
                               atol=rel * S * np.abs(base.stress_xz["stress"]).max())
    np.testing.assert_allclose(big.wear_curve["path"], base.wear_curve["path"], rtol=rel)
    np.testing.assert_allclose(big.wear_curve["wear"], ELL * base.wear_curve["wear"], rtol=rel, atol=1e-12)


def test_arrhenius_shift_of_a_scene():
    """[material.arrhenius]: every time constant times a_T, ln a_T = (E_a/R)(1/T - 1/T_ref), T in kelvin:
    a_T recomputed from the gas constant, and the shifted scene equals the unshifted one with the
    retardation times multiplied by a_T (the same creep terms)."""
    R_GAS = 8.314462618  # J/(mol K), CODATA 2018 (exact since the 2019 SI)
    ea, t_ref, t = 80e3, 293.15, 313.15
    base = {"nu": 0.47, "E_long": 2.94, "c": 5.0, "lambdas": [0.3, 1.5]}
    shifted = ew.load_scene({"material": {**base, "temperature": t,
                                          "arrhenius": {"activation_energy": ea, "T_ref": t_ref}}})
    a_t = float(np.exp(ea / R_GAS * (1.0 / t - 1.0 / t_ref)))
    d = ew.load_scene({"material": {**base, "lambdas": [lam * a_t for lam in base["lambdas"]]}})
    from elastowear.scene import derived

    ds, dd = derived(shifted), derived(d)
    assert ds["a_T"] == pytest.approx(a_t, rel=1e-9)
    assert ds["temperature"]["log10_a_T"] == pytest.approx(np.log10(a_t), rel=1e-9)
    for a, b in zip(ds["creep"], dd["creep"], strict=True):
        assert a["lambda"] == pytest.approx(b["lambda"], rel=1e-12)
        assert a["k"] == pytest.approx(b["k"], rel=1e-12)
