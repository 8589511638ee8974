"""Matplotlib helpers for the report's PNGs (Agg backend, no display needed)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after the backend is chosen)


def subplots(ncols: int = 1, nrows: int = 1, width: float = 6.0, height: float = 4.0) -> tuple[Any, Any]:
    """A figure with ``nrows x ncols`` axes of ``width x height`` inches each."""
    fig, ax = plt.subplots(nrows, ncols, figsize=(width * ncols, height * nrows), squeeze=False)
    return fig, ax


def save(fig: Any, out_dir: Path, name: str) -> str:
    """Write ``fig`` as ``out_dir/name`` (PNG, 110 dpi), close it and return ``name``."""
    fig.tight_layout()
    fig.savefig(Path(out_dir) / name, dpi=110)
    plt.close(fig)
    return name
