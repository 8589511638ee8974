"""Shared fixtures of the test suite."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from validation.summits import shared_topography

#: Examples of the fuzz test (``ELASTOWEAR_FUZZ_EXAMPLES`` overrides): bounded so that CI stays fast.
FUZZ_EXAMPLES = int(os.environ.get("ELASTOWEAR_FUZZ_EXAMPLES", "150"))


@pytest.fixture(scope="session")
def fuzz_examples() -> int:
    """The fuzz test's example budget (:data:`FUZZ_EXAMPLES`)."""
    return FUZZ_EXAMPLES


@pytest.fixture(scope="session")
def topography_dir() -> Path:
    """The directory of the three measured files; the test is skipped (or fails under CI) without it."""
    found = shared_topography()
    if found is None:
        if os.environ.get("CI") == "true":
            pytest.fail("shared/data/topography not found beside the checkout (CI lays it there)")
        pytest.skip("shared/data/topography not found")
    return found


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter, exitstatus: int,
                            config: pytest.Config) -> None:
    """The run's random test order and the fuzz test's budget, printed even under ``-q``: a failure that
    depends on the order is rerun with ``-p randomly --randomly-seed=SEED``."""
    seed = getattr(config.option, "randomly_seed", None)
    order = f"pytest-randomly seed {seed}" if seed is not None else "file order (pytest-randomly off)"
    terminalreporter.write_line(f"test order: {order}; fuzz: hypothesis derandomize=True, "
                                f"max_examples={FUZZ_EXAMPLES}")
