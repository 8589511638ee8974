"""Every fault of tools/faults.py still applies to the current source, and its tests exist.

A fault whose search text no longer occurs exactly once would be reported as "does not apply" by the tool
and silently stop checking anything; a renamed test would make it fail for the wrong reason. This test
reads the source only (no copy, nothing run), so it is fast enough for every run of the suite.
"""

from __future__ import annotations

import ast
import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _faults():
    spec = importlib.util.spec_from_file_location("faults", ROOT / "tools" / "faults.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("faults", module)  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module.FAULTS


FAULTS = _faults()


def test_fault_keys_are_unique():
    keys = [f.key for f in FAULTS]
    assert len(keys) == len(set(keys))


@pytest.mark.parametrize("fault", FAULTS, ids=[f.key for f in FAULTS])
def test_fault_applies_once_and_names_existing_tests(fault):
    path = ROOT / fault.path
    assert path.is_file(), fault.path
    text = path.read_text(encoding="utf-8")
    for old, new in fault.edits:
        assert text.count(old) == 1, (fault.path, old)
        assert new != old
        text = text.replace(old, new)
    if fault.path.endswith(".py"):
        ast.parse(text)  # the fault makes a wrong program, not a syntax error
    assert fault.tests
    for node in fault.tests:
        file, _, name = node.partition("::")
        assert (ROOT / file).is_file(), node
        if name:
            tree = ast.parse((ROOT / file).read_text(encoding="utf-8"))
            defined = {n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}
            assert name.split("[")[0] in defined, node
