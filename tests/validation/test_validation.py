"""`elastowear validate --quick` inside the test suite, the quick stress test, and property tests
(hypothesis) of the contact invariants and of scene validation."""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import bem.operator.influence
from bem.plan.regions import plan_regions
from bem.solver.contact import solve_contact
from elastowear.cli import main as cli
from elastowear.scene import SceneError, load_scene
from validation import cases
from validation.stress_test import (
    EXPECT,
    Expect,
    case_list,
    contact_case,
    expected,
    geometry,
    run_case,
    verify,
)

PROPERTY = settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def test_validate_quick_passes_and_reports_every_tolerance(quick_report, tmp_path):
    out, status = quick_report
    assert status == 0
    doc = json.loads((out / "report.json").read_text())
    assert doc["passed"] is True
    keys = {f["key"] for f in doc["figures"]}
    assert {
        "hertz_pressure",
        "hertz_stress",
        "convergence",
        "limits",
        "friction_asymptotes",
        "mu_deborah",
        "multi_loads",
        "long_range",
        "merged_elastic",
        "wear_kinetics",
        "paper_fig2",
        "paper_fig3_4",
        "stress_test_quick",
    } <= keys
    for f in doc["figures"]:
        assert f["command"].startswith("elastowear validate --quick --only ")
        assert f["png"] is None or (out / f["png"]).stat().st_size > 1000
        for c in f["checks"]:
            assert c["passed"] and c["basis"] and isinstance(c["tolerance"], float)
    assert "| check |" in (out / "report.md").read_text()
    # an existing report is not overwritten without --force; bad options are exit 2
    assert cli(["validate", "--quick", "--only", "limits", "--out", str(out)]) == 2
    assert cli(["validate", "--only", "nonsense", "--out", str(tmp_path / "x")]) == 2
    assert not (tmp_path / "x").exists()


def test_full_validate_runs_the_slow_tests():
    """Guards against: the tests marked slow running nowhere although pyproject.toml says `elastowear
    validate` runs them. The full report has the item, --quick does not, and it finds them."""
    import validation.report as report
    from validation.slowtests import TESTS

    assert "slow_tests" in report.BUILDERS and "slow_tests" not in report.QUICK
    assert TESTS.is_dir() and (TESTS / "stress" / "test_stress_influence.py").exists()


def test_a_failing_check_gives_exit_1_and_a_complete_report(tmp_path, monkeypatch):
    import validation.checks as checks
    import validation.report  # noqa: F401  (imported first: a builder importing SAFETY now would keep 1e-12)

    monkeypatch.setattr(checks, "SAFETY", 1e-12)  # every Richardson tolerance collapses
    out = tmp_path / "r"
    assert cli(["validate", "--quick", "--only", "hertz", "--out", str(out)]) == 1
    doc = json.loads((out / "report.json").read_text())
    assert doc["passed"] is False and any(not c["passed"] for f in doc["figures"] for c in f["checks"])


def test_interrupted_validate_leaves_no_output(tmp_path, monkeypatch):
    import validation.report as report

    def boom(mode, out):
        raise KeyboardInterrupt

    monkeypatch.setitem(report.BUILDERS, "limits", boom)
    out = tmp_path / "r"
    assert cli(["validate", "--only", "limits", "--out", str(out)]) == 130
    assert not out.exists() and not list(tmp_path.iterdir())


def test_stress_test_classifies_hangs_nan_and_clear_errors(monkeypatch):
    import validation.stress_test as s

    monkeypatch.setattr(s, "TIMEOUT", 0.2)

    def hang():
        while True:
            pass

    assert s.run_case("hang", {}, hang).status == "FAIL"
    assert s.run_case("nan", {}, lambda: {"x": math.nan}).status == "FAIL"
    assert (
        s.run_case("clear", {}, lambda: (_ for _ in ()).throw(ValueError("load: bad"))).status
        == "clear error"
    )
    assert s.run_case("silent", {}, lambda: (_ for _ in ()).throw(ValueError(""))).status == "FAIL"
    assert s.run_case("ok", {}, lambda: {"x": 1.0}).status == "converged"


def test_expected_outcome_is_named_not_any_error():
    """Guards against: the stress test counting any ValueError (e.g. a shape error of a crashing solve) as a
    pass. A case meets its expectation only by converging, or by the named error with a matching message."""
    def raiser(text):
        return lambda: (_ for _ in ()).throw(ValueError(text))

    shape = run_case("c", {}, raiser("operands could not be broadcast"))
    planner = run_case("c", {}, raiser("asperity 0 is too close to a neighbour"))
    ok = run_case("c", {}, lambda: {"x": 1.0})
    refused = Expect("ValueError", "too close to a neighbour")
    assert Expect().met(ok) and not Expect().met(shape) and not Expect().met(planner)
    assert refused.met(planner) and not refused.met(shape) and not refused.met(ok)
    assert not Expect("ContactError", "too close").met(planner)
    names = {name for name, _, _ in case_list(False)}
    assert set(EXPECT) <= names  # every named expectation belongs to a case


def test_hard_cases_reach_the_solver_and_converge():
    """Guards against: the "nearly touching" and "contacts filling their regions" cases being refused by the
    planner before any solve (they used to be, at 16 cells across, and passed as "clear errors"). Both must
    converge, verified by direct summation of the pointwise kernel."""
    hard = [c for c in case_list(True) if c[0].startswith(("nearly touching", "contacts filling"))]
    assert len(hard) == 2
    for name, _params, fn in hard:
        out = run_case(name, {}, fn)
        assert expected(name) == Expect(), "flip the test with the expectation"
        assert out.status == "converged", out.message
        assert out.figures["direct"] == 1.0 and out.figures["force imbalance"] < 1e-6


def test_direct_recheck_sees_a_kernel_error(monkeypatch):
    """Guards against: the re-check rebuilding the operator from the same cached influence table as the solver
    (then neither it nor dense-vs-fast can see a kernel error). A 1e-4 relative error of the delayed table,
    in a small viscoelastic three-asperity row, must break the directly recomputed complementarity
    (penetration ~ 1e-4 D against the 1e-6 tolerance); without it the same case verifies."""
    fn = contact_case(5.0, 1.0, cells=8, spacing_a=3.5, n=3)
    assert fn()["direct"] == 1.0
    table = bem.operator.influence.delayed_table
    monkeypatch.setattr(bem.operator.influence, "delayed_table", lambda *args: (1 + 1e-4) * table(*args))
    bem.operator.influence.clear_cache()
    try:
        with pytest.raises(AssertionError, match="complementarity"):
            fn()
    finally:
        bem.operator.influence.clear_cache()


def test_verify_detects_a_corrupted_solution():
    mat = cases.elastic(cases.NU)
    sol = solve_contact(mat, 1.0, cases.ONE, cases.LOAD, 0.0, cells=12)
    verify(sol, mat, 0.0, cases.LOAD)
    sol.patches[0].p[0, 0] = -1e-3
    with pytest.raises(AssertionError):
        verify(sol, mat, 0.0, cases.LOAD)


# -- property tests ---------------------------------------------------------------------------------
log_c = st.floats(0.0, 3.0)  # c = 10^x in [1, 1000]
log_de = st.floats(-4.0, 4.0)
nus = st.floats(0.0, 0.4999)


@PROPERTY
@given(log_c, log_de, nus, st.floats(0.2, 5.0))
def test_approach_grows_with_load(lc, lde, nu, factor):
    c = 10.0**lc
    D = [contact_case(c, 10.0**lde, nu=nu, load=f * cases.LOAD, cells=8)()["approach"] for f in (1.0, factor)]
    assert (D[1] > D[0]) == (factor > 1.0) or factor == 1.0


@PROPERTY
@given(log_c, log_de, nus, st.floats(0.05, 20.0), st.integers(4, 16))
def test_complementarity_force_balance_and_finite_outputs(lc, lde, nu, load_factor, cells):
    figs = contact_case(10.0**lc, 10.0**lde, nu=nu, load=load_factor * cases.LOAD, cells=cells)()
    assert all(math.isfinite(v) for v in figs.values())
    assert figs["min pressure"] >= 0 and figs["force imbalance"] < 1e-6


@PROPERTY
@given(st.floats(0.3, 3.0), st.floats(0.0, 0.49))
def test_mu_vanishes_at_both_velocity_ends(lc, nu):
    c = 10.0**lc
    mu = [contact_case(c, de, nu=nu, cells=12)()["mu"] for de in (1e-4, 1.0, 1e4)]
    assert mu[1] > 0 and mu[0] < 0.1 * mu[1] and mu[2] < 0.1 * mu[1]


@PROPERTY
@given(st.integers(2, 5), st.floats(2.8, 12.0), log_de)
def test_multi_asperity_force_balance(n, spacing_a, lde):
    """A row the planner admits must converge (verified by direct summation); one it refuses must end with
    the planner's named error. Guards against counting any error, e.g. a crashing solve, as a pass."""
    mat, centres, V = geometry(5.0, 10.0**lde, cases.NU, cases.LOAD, spacing_a, n)
    try:
        plan_regions(mat, cases.RADIUS, centres, n * cases.LOAD, cells=8)
        expect = Expect()
    except ValueError:
        expect = Expect("ValueError", "too close to a neighbour")
    out = run_case("row", {}, contact_case(5.0, 10.0**lde, cells=8, spacing_a=spacing_a, n=n))
    assert expect.met(out), (expect.describe(), out.status, out.error, out.message)
    if out.status == "converged":
        assert out.figures["force imbalance"] < 1e-6 and out.figures["direct"] == 1.0


BAD = [
    ("material", "nu", st.one_of(st.floats(0.5, 10.0), st.floats(-10.0, -1e-9))),
    ("sliding", "load", st.floats(-10.0, 0.0)),
    ("sliding", "velocity", st.floats(-10.0, -1e-9)),
    ("mesh", "cells", st.integers(-10, 3)),
    ("wear", "m", st.floats(-5.0, 0.0)),
    ("wear", "initial_damage", st.floats(1.0, 5.0)),
    ("asperities", "radius", st.floats(-5.0, 0.0)),
]


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(range(len(BAD))), st.data())
def test_invalid_scene_values_name_key_and_value(i, data):
    section, key, strategy = BAD[i]
    value = data.draw(strategy)
    with pytest.raises(SceneError) as info:
        load_scene({section: {key: value}})
    assert key in str(info.value)


@settings(max_examples=20, deadline=None)
@given(st.text(alphabet="abcdefghijklmnopqrstuvwxyz_", min_size=3, max_size=12))
def test_unknown_keys_are_rejected(key):
    assume(key not in {"nu", "E", "E_long", "creep", "c", "lambdas"})
    with pytest.raises(SceneError, match=key):
        load_scene({"material": {key: 1.0}})
