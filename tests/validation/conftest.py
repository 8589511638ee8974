"""Fixtures of the validation tests."""

from __future__ import annotations

from pathlib import Path

import pytest

from elastowear.cli import main as cli


@pytest.fixture(scope="session")
def quick_report(tmp_path_factory) -> tuple[Path, int]:
    """``elastowear validate --quick`` run once for the tests reading its report: (the report directory,
    the exit status)."""
    out = tmp_path_factory.mktemp("quick") / "report"
    return out, cli(["validate", "--quick", "--out", str(out)])
