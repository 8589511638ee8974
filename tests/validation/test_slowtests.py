"""The report item ``slow_tests`` on a directory of two tiny slow tests: one check per test, and the
overall check passes only when the run found tests and all of them passed."""

from __future__ import annotations

import pytest

import validation.slowtests as slowtests
from validation import cases

SLOW = '''
import pytest

@pytest.mark.slow
def test_fine():
    pass

@pytest.mark.slow
def test_other():
    assert {outcome}
'''


@pytest.mark.parametrize("outcome", [True, False])
def test_slow_tests_item_reports_each_slow_test(tmp_path, monkeypatch, outcome):
    tests = tmp_path / "tests"
    tests.mkdir()
    (tests / "test_tiny.py").write_text(SLOW.format(outcome=outcome))
    (tmp_path / "pyproject.toml").write_text('[tool.pytest.ini_options]\nmarkers = ["slow: slow"]\n')
    monkeypatch.setattr(slowtests, "TESTS", tests)
    (fig,) = slowtests.slow_tests(cases.Mode(False), tmp_path)
    assert fig.key == "slow_tests"
    # the subprocess may shuffle the order (pytest-randomly)
    got = {r["test"].split("::")[-1]: r["outcome"] for r in fig.table}
    assert got == {"test_fine": "passed", "test_other": "passed" if outcome else "failure"}
    *per_test, overall = fig.checks
    assert {c.name.split("::")[-1]: c.passed for c in per_test} == {"test_fine": True, "test_other": outcome}
    assert overall.name == "pytest -m slow ran and every slow test passed" and overall.passed is outcome
    assert "2 tests" in fig.text


def test_no_slow_test_found_fails_the_item(tmp_path, monkeypatch):
    tests = tmp_path / "tests"
    tests.mkdir()
    (tests / "test_none.py").write_text("def test_quick():\n    pass\n")
    monkeypatch.setattr(slowtests, "TESTS", tests)
    (fig,) = slowtests.slow_tests(cases.Mode(False), tmp_path)
    assert fig.table == [] and not fig.checks[-1].passed
    monkeypatch.setattr(slowtests, "TESTS", tmp_path / "absent")
    (fig,) = slowtests.slow_tests(cases.Mode(False), tmp_path)
    assert not fig.passed and "not found" in fig.checks[0].basis
