"""Closed-form Hertz contact of a rigid sphere on an elastic half-space (Johnson, Contact Mechanics §4.2).

Units: any consistent system; ``E_star = E/(1 - nu^2)`` for a rigid indenter.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Hertz:
    """Hertz solution: load ``P`` (force), sphere radius ``R`` (length), plane-strain modulus ``E_star``."""

    P: float
    R: float
    E_star: float

    @property
    def a(self) -> float:
        """Contact radius ``(3 P R / (4 E*))^(1/3)``."""
        return float((3.0 * self.P * self.R / (4.0 * self.E_star)) ** (1.0 / 3.0))

    @property
    def p0(self) -> float:
        """Maximum pressure ``3 P / (2 pi a^2)``."""
        return 3.0 * self.P / (2.0 * np.pi * self.a**2)

    @property
    def approach(self) -> float:
        """Rigid approach ``D = a^2 / R``."""
        return self.a**2 / self.R

    def pressure(self, r: np.ndarray) -> np.ndarray:
        """Pressure ``p0 sqrt(1 - r^2/a^2)`` inside the contact, 0 outside."""
        s = 1.0 - (np.asarray(r, dtype=float) / self.a) ** 2
        return self.p0 * np.sqrt(np.clip(s, 0.0, None))

    def as_dict(self) -> dict[str, float]:
        return {"a": self.a, "p0": self.p0, "approach": self.approach}
