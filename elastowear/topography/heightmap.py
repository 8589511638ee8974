"""The height map as read from a file: heights on a regular pixel grid, with units and provenance."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np


@dataclass(frozen=True)
class HeightMap:
    """Heights of a rigid counter-surface on a regular grid of pixels.

    Index order is ``[ix, iy]`` (:mod:`bem.conventions`): ``heights[i, j]`` is the height at the centre of
    pixel ``(i, j)``, at ``x = (i + 1/2) dx``, ``y = (j + 1/2) dy``.

    Attributes
    ----------
    heights
        2-D float array, shape ``(nx, ny)``, in ``unit`` (lengths); NaN where ``mask`` is set.
    pixel_size
        ``(dx, dy)`` in ``unit``, or ``None`` when the file carries no physical size (then the scene
        must give ``surface.pixel_size``).
    unit
        The length unit of heights and pixel size as the file states it (canonical spelling, see
        :func:`elastowear.topography.units.canonical_unit`), or ``None`` for a file without units (its
        numbers are taken in the scene's length unit).
    mask
        Boolean array of ``heights``' shape, ``True`` where the pixel has no data.
    provenance
        ``file``, ``format``, ``pixels`` and reader details, for the ``surface`` block of summary.json.
    """

    heights: np.ndarray
    pixel_size: tuple[float, float] | None
    unit: str | None
    mask: np.ndarray
    provenance: dict[str, Any] = field(default_factory=dict)

    @property
    def pixels(self) -> tuple[int, int]:
        """Grid points ``(nx, ny)``."""
        return (int(self.heights.shape[0]), int(self.heights.shape[1]))

    @property
    def physical_size(self) -> tuple[float, float] | None:
        """``(nx dx, ny dy)`` in ``unit``, or ``None`` without a pixel size."""
        if self.pixel_size is None:
            return None
        return (self.pixels[0] * self.pixel_size[0], self.pixels[1] * self.pixel_size[1])

    @property
    def missing_count(self) -> int:
        """Number of pixels without data."""
        return int(np.count_nonzero(self.mask))

    def with_heights(self, heights: np.ndarray, mask: np.ndarray | None = None, **changes: Any) -> HeightMap:
        """A copy with other heights (and mask: all valid unless given) and any other field changed."""
        m = np.zeros(heights.shape, dtype=bool) if mask is None else mask
        return replace(self, heights=heights, mask=m, **changes)
