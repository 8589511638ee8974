"""The result of a contact solve and its errors: :class:`ContactSolution` (pressure patches, approach,
per-asperity loads and friction), :class:`ContactError` (no convergence), :class:`ContactModelError`."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bem.grid import PressurePatch
from bem.plan.regions import Plan


class ContactError(RuntimeError):
    """The contact solve did not converge; carries ``residual`` and ``iterations``."""

    def __init__(self, message: str, residual: float, iterations: int) -> None:
        super().__init__(f"{message} (residual {residual:.3e} after {iterations} iterations)")
        self.residual = residual
        self.iterations = iterations


@dataclass
class AsperityResult:
    """Per-asperity figures: centre ``(x, y)``, ``load`` (force), ``contact_area`` (length²),
    ``max_pressure``, contact extent ``x_min``..``x_max`` on the line through the centre parallel to x,
    and ``friction_force`` ``T_i = sum p (x - x_i) h^2 / r`` (force)."""

    x: float
    y: float
    load: float
    contact_area: float
    max_pressure: float
    x_min: float
    x_max: float
    friction_force: float

    def to_summary(self) -> dict[str, float]:
        return {
            "x": self.x,
            "y": self.y,
            "load": self.load,
            "contact_area": self.contact_area,
            "max_pressure": self.max_pressure,
            "x_min": self.x_min,
            "x_max": self.x_max,
        }


@dataclass
class ContactSolution:
    """Converged contact state. ``patches`` hold the pressure of each region on the common lattice."""

    h: float
    radius: float
    patches: list[PressurePatch]
    asperities: list[AsperityResult]
    approach: float
    load: float
    iterations: int
    residual: float
    converged: bool
    method: str
    linear_iterations: int
    far_pairs: int
    #: in the lattice frame: the scene's coordinates minus :attr:`origin`
    plan: Plan = field(repr=False)
    #: operator products of the solve (on the active cells or all candidates; without a coarse predictor's)
    products: int = 0
    #: The operator is symmetric (elastic material or velocity 0): no dissipation, so mu = 0 exactly.
    symmetric: bool = False
    #: Relative tolerance the solve was converged to.
    tol: float = 0.0
    #: Where the lattice is anchored (length; :func:`bem.plan.regions.lattice_origin`): patches and
    #: asperity figures are in the scene's coordinates, :attr:`plan` in the lattice frame.
    origin: tuple[float, float] = (0.0, 0.0)

    @property
    def friction_coefficient(self) -> float:
        """Hysteretic friction ``mu = T/P`` (dimensionless; > 0 when the pressure leans toward +x).

        Where symmetry makes it zero (:attr:`symmetric`: a conservative, elastic response) a computed value
        within the solver tolerance (``|mu| <= tol``: the pressure is converged to a relative ``tol`` and
        ``|x - x_i| / r < 1`` in the contact) is rounding and reported as exactly 0; a larger one is kept,
        so a fault is not hidden.
        """
        mu = sum(a.friction_force for a in self.asperities) / self.load
        return 0.0 if self.symmetric and abs(mu) <= self.tol else mu

    @property
    def max_pressure(self) -> float:
        return max(a.max_pressure for a in self.asperities)

    def owners(self) -> list[np.ndarray]:
        """Per patch, the index of the asperity each cell counts for (lowest surface; on a ridge between
        two, the first: :meth:`bem.plan.regions.Plan.surface`)."""
        return [self.plan.surface(r)[1] for r in self.plan.regions]

    @property
    def contact_area(self) -> float:
        return sum(a.contact_area for a in self.asperities)

    def to_summary(self) -> dict[str, object]:
        """The ``contact`` keys of summary.json (scene-format.md)."""
        return {
            "approach": self.approach,
            "max_pressure": self.max_pressure,
            "contact_area": self.contact_area,
            "friction_coefficient": self.friction_coefficient,
            "asperities": [a.to_summary() for a in self.asperities],
            "iterations": self.iterations,
            "linear_iterations": self.linear_iterations,
            "residual": self.residual,
            "converged": self.converged,
            "method": self.method,
            "cell_size": self.h,
            "far_pairs": self.far_pairs,
        }


class ContactModelError(ValueError):
    """The scene leaves the model's validity (a contact radius reaching its sphere radius): ``asperity``
    (index), ``contact_radius`` and ``radius`` (length)."""

    def __init__(self, asperity: int, contact_radius: float, radius: float) -> None:
        super().__init__(
            f"the solved contact of asperity {asperity} reaches {contact_radius:.4g} from its centre, at "
            f"least its sphere radius {radius:.4g}: the sphere (paraboloid) model needs contacts "
            "smaller than the sphere (lower the load)")
        self.asperity, self.contact_radius, self.radius = asperity, contact_radius, radius
