"""The report's own rules: trends judged against the noise they can resolve, turning points, Richardson."""

import math

import numpy as np
import pytest

from validation.checks import (
    SAFETY,
    Check,
    Figure,
    holds,
    resolved_trend,
    richardson,
    richardson_estimate,
    trend_check,
    turning_points,
)

# The approach of the c = 3 sphere on 32 cells at De = 0.001, 0.00178, 0.00316 (a plateau: steps of
# +5.8e-9 and -2.5e-8, inside the solve's acceptance 1e-6 x D), then falling toward the fast limit.
PLATEAU = [0.0398298648, 0.0398298706, 0.0398298460, 0.0391, 0.035, 0.030]
NOISE = 1e-6 * max(PLATEAU)


def test_a_plateau_within_the_noise_does_not_break_a_falling_trend():
    ok, against = resolved_trend(PLATEAU, -1, NOISE)
    # a difference of two values near 0.04: rounding eps x 0.04 / 5.8e-9 ~ 1e-9 (measured 1.0e-9)
    assert ok and against == pytest.approx(5.8e-9, rel=5e-9, abs=0)
    assert not np.all(np.diff(PLATEAU) < 0)  # the strict rule this replaces fails on it


def test_a_wrong_trend_fails():
    rising = list(PLATEAU)
    rising[4] = rising[3] * 1.01  # D up 1 % over a step of De
    assert not resolved_trend(rising, -1, NOISE)[0]
    assert not resolved_trend(PLATEAU, +1, NOISE)[0]  # the opposite direction
    flat = [1.0, 1.0 + 1e-9, 1.0 - 1e-9, 1.0]
    assert not resolved_trend(flat, -1, 1e-6)[0]  # within the noise everywhere: no trend shown
    assert not resolved_trend([1.0, math.nan, 0.5], -1, 1e-6)[0]
    assert not resolved_trend([1.0], -1, 1e-6)[0]
    check = trend_check("D falls", rising, -1, NOISE, "D", "test")
    assert not check.passed and check.error == 1.0


def test_turning_points_ignore_noise_but_count_real_turns():
    mu = np.array([1e-9, 3e-9, 2e-9, 0.01, 0.05, 0.02, 0.001, 1.5e-9, 2.5e-9])
    assert turning_points(mu, 1e-8) == 1
    assert turning_points(mu, 0.0) == 4
    assert turning_points([0.0, 1.0, 0.0, 1.0], 1e-3) == 2


def test_richardson_recovers_the_error_of_a_sequence_of_known_order():
    exact, c = 2.0, 0.7
    for order in (1.0, 2.0):
        q = [exact + c * h**order for h in (0.4, 0.2, 0.1)]
        assert richardson(q[-1], q[-2], order) == pytest.approx(abs(q[-1] - exact), rel=1e-12)
        assert richardson_estimate(q, order) == pytest.approx(abs(q[-1] - exact), rel=1e-12)
    # a coincidentally small finest difference does not shrink the estimate: the coarser pair carries it
    q = [2.0 + 0.16, 2.0 + 0.04, 2.0 + 0.04 + 1e-12]
    assert richardson_estimate(q, 2.0) == pytest.approx(0.12 / 3 / 4, rel=1e-9)
    with pytest.raises(ValueError):
        richardson_estimate([1.0], 2.0)
    assert SAFETY >= 1.0


def test_one_failed_check_fails_its_figure():
    good = Check("a", 1.0, 1.0, 0.0, 1e-3, "exact")
    bad = Check("b", 1.0, 1.0, 2e-3, 1e-3, "exact")
    nan = Check("c", 1.0, 1.0, math.nan, 1e-3, "exact")
    lower = Check("d", 1.5, 2.0, 1.5, 1.7, "order", kind="min")
    assert Figure("f", "t", "s", checks=[good]).passed
    assert not Figure("f", "t", "s", checks=[good] * 20 + [bad]).passed
    assert not nan.passed and not lower.passed
    assert Figure("f", "t", "s", checks=[good, bad]).to_json()["passed"] is False


def test_a_property_check_records_one_when_it_holds_and_zero_when_it_does_not():
    # the report's JSON gives a yes/no property the value 1 or 0, error 0 or 1 and tolerance 0
    yes, no = holds("p", True, "it holds", "exact"), holds("q", False, "it does not", "exact")
    assert yes.to_json() | {"basis": None} == {"name": "p", "value": 1.0, "reference": None, "error": 0.0,
                                               "tolerance": 0.0, "basis": None, "unit": "property",
                                               "kind": "max", "passed": True}
    assert (no.value, no.error, no.passed) == (0.0, 1.0, False)
    assert yes.basis == "it holds; exact"


def test_the_merged_contacts_tables_solve_each_material_on_each_level(monkeypatch, capsys):
    """``python -m validation.merged``: the elastic pair along x and the viscoelastic pair side by side,
    each on every level of the refinement (``--quick``), and the elastic pair alone at ``--s S``."""
    import validation.merged as merged

    calls = []

    def pair(k, viscoelastic=False, s=merged.HALF_SPACING):
        calls.append((k, viscoelastic, s))
        return (k, viscoelastic), None

    monkeypatch.setattr(merged, "pair", pair)
    monkeypatch.setattr(merged, "_text", lambda lv, label, s: f"{label}: {lv}")
    monkeypatch.setattr(merged, "rows", lambda lv: [{"k": k, "viscoelastic": v} for k, v in lv])
    assert merged.main(["--quick"]) == 0
    s0 = merged.HALF_SPACING
    assert calls == [(k, v, s0) for v in (False, True) for k in merged.QUICK_LEVELS]
    out = capsys.readouterr().out
    assert out.index("elastic, along x") < out.index("viscoelastic, side by side")
    calls.clear()
    assert merged.main(["--s", "0.3"]) == 0
    assert calls == [(k, False, 0.3) for k in merged.LEVELS]
