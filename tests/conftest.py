"""Shared fixtures of the test suite."""

from __future__ import annotations

import os
from pathlib import Path

import pytest


def find_shared_topography() -> Path | None:
    """The measured height maps: ``$ELASTOWEAR_SHARED/data/topography``, else ``shared/data/topography``
    beside the checkout or beside one of its parent directories (CI lays ``shared/`` beside the clone)."""
    env = os.environ.get("ELASTOWEAR_SHARED")
    roots = ([Path(env)] if env else []) + [p / "shared" for p in Path(__file__).resolve().parents]
    for root in roots:
        if (root / "data" / "topography").is_dir():
            return root / "data" / "topography"
    return None


@pytest.fixture(scope="session")
def topography_dir() -> Path:
    """The directory of the three measured files; the test is skipped (or fails under CI) without it."""
    found = find_shared_topography()
    if found is None:
        if os.environ.get("CI") == "true":
            pytest.fail("shared/data/topography not found beside the checkout (CI lays it there)")
        pytest.skip("shared/data/topography not found")
    return found
