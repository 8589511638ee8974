"""Time-temperature superposition: WLF / Arrhenius shift factors, scene keys, and raising T equals lowering V.

Every steady-sliding result depends on the material's times only through V lambda_j (and k_j lambda_j), so
the scene at T with a_T = 0.1 and the scene at T_ref with V x 0.1 are the same discrete problem up to
rounding in the kernel tables: results must agree to the solver tolerance (tol = 1e-8; we allow 1e-7).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bem.material.time_temperature import GAS_CONSTANT, arrhenius_log10_shift, shift_factor, wlf_log10_shift
from elastowear.pipeline import run_scene
from elastowear.scene import SceneError, derived, load_scene

WLF = {"C1": 8.86, "C2": 101.6, "T_ref": 20.0}
RELAXATION = {"E_inf": 2.94, "terms": [{"E": 6.0, "tau": 0.05}, {"E": 5.8, "tau": 0.3}]}


def t_for_decade_shift(decades: float, C1: float, C2: float, T_ref: float) -> float:
    """The temperature with log10 a_T = -decades: T - T_ref = decades C2/(C1 - decades)."""
    return T_ref + decades * C2 / (C1 - decades)


def test_wlf_and_arrhenius_values():
    assert wlf_log10_shift(20.0, 20.0, 8.86, 101.6) == 0.0
    assert wlf_log10_shift(40.0, 20.0, 8.86, 101.6) == pytest.approx(-8.86 * 20 / 121.6, rel=1e-15)
    T = t_for_decade_shift(1.0, 8.86, 101.6, 20.0)
    assert wlf_log10_shift(T, 20.0, 8.86, 101.6) == pytest.approx(-1.0, rel=1e-14)
    ea = 1.0e5
    assert arrhenius_log10_shift(300.0, 350.0, ea) == pytest.approx(
        ea / GAS_CONSTANT * (1 / 300 - 1 / 350) / math.log(10), rel=1e-15)
    with pytest.raises(ValueError, match="WLF domain"):
        wlf_log10_shift(-90.0, 20.0, 8.86, 101.6)
    with pytest.raises(ValueError, match="absolute temperatures"):
        arrhenius_log10_shift(-10.0, 300.0, ea)
    with pytest.raises(ValueError, match="underflows"):
        shift_factor(400.0)


@pytest.mark.parametrize("form", ["relaxation", "creep", "c"])
def test_every_time_constant_is_multiplied_by_a_T(form):
    mats = {"relaxation": {"relaxation": RELAXATION},
            "creep": {"E_long": 2.94, "creep": [{"k": 3.0, "lambda": 0.5}, {"k": 20.0, "lambda": 0.05}]},
            "c": {"E_long": 2.94, "c": 5.0, "lambdas": [0.3, 1.5, 0.06]}}[form]
    T = t_for_decade_shift(1.0, **WLF)
    ref = load_scene({"material": {**mats, "wlf": WLF}})
    hot = load_scene({"material": {**mats, "wlf": WLF, "temperature": T}})
    assert derived(ref)["a_T"] == 1.0
    d = derived(hot)
    assert d["a_T"] == pytest.approx(0.1, rel=1e-14)
    assert d["temperature"] == {"T": T, "T_ref": 20.0, "law": "wlf",
                                "log10_a_T": pytest.approx(-1.0, rel=1e-12)}
    m0, m1 = ref.material.build(), hot.material.build()
    assert np.allclose(m1.lam, 0.1 * m0.lam, rtol=1e-12, atol=0)
    assert np.allclose(m1.kappa, m0.kappa, rtol=1e-12, atol=0)
    assert m1.E == pytest.approx(m0.E, rel=1e-15) and m1.E_long == pytest.approx(m0.E_long, rel=1e-12)


def test_raising_T_equals_lowering_V(tmp_path):
    # WLF temperature with a_T = 0.1 at V = 2.0 against T_ref at V = 0.2: same contact to solver tolerance.
    T = t_for_decade_shift(1.0, **WLF)
    base = {"asperities": {"count": 1}, "sliding": {"load": 0.04}, "mesh": {"cells": 24},
            "output": {"want": ["contact"]}}
    hot = {**base, "material": {"relaxation": RELAXATION, "wlf": WLF, "temperature": T},
           "sliding": {"load": 0.04, "velocity": 2.0}}
    slow = {**base, "material": {"relaxation": RELAXATION, "wlf": WLF},
            "sliding": {"load": 0.04, "velocity": 0.2}}
    s_hot = run_scene(hot, tmp_path / "hot", progress=False)
    s_slow = run_scene(slow, tmp_path / "slow", progress=False)
    assert s_hot["derived"]["a_T"] == pytest.approx(0.1, rel=1e-14)
    c_hot, c_slow = s_hot["contact"], s_slow["contact"]
    assert c_hot["friction_coefficient"] > 0.01  # a real viscoelastic case (De ~ 1)
    for key in ("friction_coefficient", "approach", "max_pressure", "contact_area"):
        # solver-tolerance bounds (docs/testing.md): measured 7.8e-16 and 2.9e-14 of the maximum
        assert c_hot[key] == pytest.approx(c_slow[key], rel=1e-7), key
    p_hot = np.load(tmp_path / "hot" / "pressure.npz")["p_0"]
    p_slow = np.load(tmp_path / "slow" / "pressure.npz")["p_0"]
    assert np.max(np.abs(p_hot - p_slow)) < 1e-7 * np.max(p_slow)
    # the same material at T_ref and V = 2.0 is a different contact (the comparison can fail)
    other = run_scene({**slow, "sliding": {"load": 0.04, "velocity": 2.0}}, tmp_path / "other",
                      progress=False)
    assert abs(other["contact"]["friction_coefficient"] / c_hot["friction_coefficient"] - 1) > 0.05


def test_arrhenius_scene_and_errors():
    s = load_scene({"material": {"relaxation": RELAXATION, "temperature": 310.0,
                                 "arrhenius": {"activation_energy": 1.0e5, "T_ref": 300.0}}})
    assert derived(s)["a_T"] == pytest.approx(10 ** arrhenius_log10_shift(310.0, 300.0, 1.0e5), rel=1e-14)
    bad = [
        ({"temperature": 30.0}, "material.temperature = 30.0: needs a shift law"),
        ({"temperature": -90.0, "wlf": WLF}, "outside the WLF domain"),
        ({"wlf": WLF, "arrhenius": {"activation_energy": 1e5, "T_ref": 300.0}}, "one shift law"),
        ({"wlf": {"C1": 8.86, "C2": -1.0, "T_ref": 20.0}}, "material.wlf.C2 = -1.0"),
        ({"temperature": 100.0, "arrhenius": {"activation_energy": 1e9, "T_ref": 300.0}}, "underflows"),
    ]
    for keys, text in bad:
        with pytest.raises(SceneError, match=text.replace("(", r"\(").replace(".", r"\.")):
            load_scene({"material": {"relaxation": RELAXATION, **keys}})
