"""Pressure on the global cell lattice: the hand-over format between the contact solver and the
stress evaluation. Frame and signs: :mod:`bem.conventions`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PressurePatch:
    """Piecewise-constant pressure on a rectangular block of square cells of side ``h`` (length).

    Cell ``(i, j)`` is centred at ``(x0 + i h, y0 + j h)`` and carries the uniform pressure ``p[i, j]``
    (force/length², compressive positive). Index order is ``[ix, iy]``.
    """

    x0: float
    y0: float
    h: float
    p: np.ndarray

    @property
    def x(self) -> np.ndarray:
        """Cell-centre x coordinates (length)."""
        return self.x0 + self.h * np.arange(self.p.shape[0])

    @property
    def y(self) -> np.ndarray:
        """Cell-centre y coordinates (length)."""
        return self.y0 + self.h * np.arange(self.p.shape[1])

    @property
    def load(self) -> float:
        """Resultant normal force ``sum p h^2`` (force)."""
        return float(self.p.sum() * self.h**2)
