"""Shared fixtures of the test suite."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from validation.summits import shared_topography


@pytest.fixture(scope="session")
def topography_dir() -> Path:
    """The directory of the three measured files; the test is skipped (or fails under CI) without it."""
    found = shared_topography()
    if found is None:
        if os.environ.get("CI") == "true":
            pytest.fail("shared/data/topography not found beside the checkout (CI lays it there)")
        pytest.skip("shared/data/topography not found")
    return found
