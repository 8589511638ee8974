"""The test-suite checks marked ``slow`` (deselected in CI by ``-m 'not slow'``), run by the full
``elastowear validate`` as pyproject.toml's marker documents: ``python -m pytest -m slow tests/`` in a
subprocess of the source checkout, one check per test (its outcome and duration from the JUnit XML).

They need the checkout's ``tests/`` directory and pytest (the ``test`` extra); without them the item fails
with a message saying so, rather than reporting the slow checks as passed.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

from validation import cases
from validation.checks import Figure, holds

SECTION = "Slow checks of the test suite"
#: The checkout's test directory (next to the validation package).
TESTS = Path(__file__).resolve().parents[1] / "tests"
#: Wall-clock limit of the whole slow run (s).
TIMEOUT = 1800.0


def _run(xml: Path) -> tuple[int, str]:
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-m", "slow", f"--junitxml={xml}",
           str(TESTS)]
    proc = subprocess.run(cmd, cwd=TESTS.parent, capture_output=True, text=True, timeout=TIMEOUT)
    return proc.returncode, (proc.stdout + proc.stderr)[-2000:]


def slow_tests(mode: cases.Mode, out: Path) -> list[Figure]:
    """Run the slow-marked tests; one check per test (pass = the test passed)."""
    if not TESTS.is_dir():
        checks = [holds("slow tests available", False, f"{TESTS} not found", "run from a source checkout")]
        return [Figure("slow_tests", "Slow checks of the test suite", SECTION, None, checks)]
    with tempfile.TemporaryDirectory() as tmp:
        xml = Path(tmp) / "slow.xml"
        rc, tail = _run(xml)
        cases_ = ET.parse(xml).getroot().iter("testcase") if xml.exists() else iter(())
        rows, checks = [], []
        for tc in cases_:
            name = f"{tc.get('classname', '')}::{tc.get('name', '')}"
            bad = [c.tag for c in tc if c.tag in ("failure", "error", "skipped")]
            seconds = float(tc.get("time", "nan"))
            rows.append({"test": name, "outcome": bad[0] if bad else "passed", "time (s)": seconds})
            checks.append(holds(name, not bad, f"{bad[0] if bad else 'passed'} in {seconds:.1f} s",
                                "pytest -m slow (deselected in CI, run here)"))
    checks.append(holds("pytest -m slow ran and every slow test passed", rc == 0 and bool(rows),
                        f"exit status {rc}, {len(rows)} tests" + ("" if rc == 0 else f": {tail[-300:]}"),
                        "pyproject.toml marker 'slow'"))
    text = f"`python -m pytest -m slow {TESTS.name}/` from the checkout: {len(rows)} tests."
    return [Figure("slow_tests", "Slow checks of the test suite", SECTION, None, checks, text, rows)]
