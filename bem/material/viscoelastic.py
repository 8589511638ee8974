"""Linear viscoelastic material: Prony creep terms, moduli, the paper's dimensionless groups.

See :mod:`bem.conventions` for the constitutive law and units.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

#: Base conditions of a layer (the same as :data:`bem.layer.BASES`).
LAYER_BASES = ("bonded", "frictionless")


@dataclass(frozen=True)
class CreepTerm:
    """One Prony term ``k exp(-t/lam)`` of the creep kernel: ``k`` in 1/time, ``lam`` in time."""

    k: float
    lam: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.k) and self.k >= 0.0):
            raise ValueError(f"creep term k = {self.k!r}: must be finite and >= 0")
        if not (np.isfinite(self.lam) and self.lam > 0.0):
            raise ValueError(f"creep term lambda = {self.lam!r}: must be finite and > 0")

    @property
    def kappa(self) -> float:
        """Creep amplitude ``kappa = k * lam`` (dimensionless)."""
        return self.k * self.lam


@dataclass(frozen=True)
class Material:
    """Viscoelastic half-space with instantaneous Young's modulus ``E`` and constant Poisson ratio ``nu``.

    ``terms`` are the Prony creep terms; an empty tuple is the elastic material (c = 1). ``thickness``
    (length) makes it a layer of that thickness on a rigid base, ``base`` ``"bonded"`` or
    ``"frictionless"`` (physics.md §9; :mod:`bem.layer`); ``None`` is the half-space.
    """

    E: float
    nu: float
    terms: tuple[CreepTerm, ...] = field(default_factory=tuple)
    thickness: float | None = None
    base: str = "bonded"

    def __post_init__(self) -> None:
        if not (np.isfinite(self.E) and self.E > 0.0):
            raise ValueError(f"E = {self.E!r}: must be finite and > 0")
        if not (np.isfinite(self.nu) and 0.0 <= self.nu < 0.5):
            raise ValueError(f"nu = {self.nu!r}: must be in [0, 0.5)")
        object.__setattr__(self, "terms", tuple(self.terms))
        if self.thickness is not None and not (np.isfinite(self.thickness) and self.thickness > 0.0):
            raise ValueError(f"thickness = {self.thickness!r}: must be finite and > 0, or None (half-space)")
        if self.base not in LAYER_BASES:
            raise ValueError(f"base = {self.base!r}: must be one of {LAYER_BASES}")

    # -- constructors ---------------------------------------------------------------------------
    @classmethod
    def from_c(cls, E: float, nu: float, c: float, lambdas: list[float] | tuple[float, ...]) -> Material:
        """The paper's shorthand: ``s`` terms with ``k_j = (c - 1)/(s lambda_j)``, so ``c_eff = c``."""
        if not (np.isfinite(c) and c >= 1.0):
            raise ValueError(f"c = {c!r}: must be >= 1 (c = 1 is elastic)")
        if c > 1.0 and len(lambdas) == 0:
            raise ValueError("c > 1 needs at least one retardation time in lambdas")
        s = len(lambdas)
        if c == 1.0:
            return cls(E=E, nu=nu, terms=())
        return cls(E=E, nu=nu, terms=tuple(CreepTerm(k=(c - 1.0) / (s * lam), lam=lam) for lam in lambdas))

    @classmethod
    def from_long_term(cls, E_long: float, nu: float, terms: tuple[CreepTerm, ...] = ()) -> Material:
        """Build from the long-term (relaxed) modulus: ``E = c_eff * E_long``."""
        c_eff = 1.0 + sum(t.kappa for t in terms)
        return cls(E=E_long * c_eff, nu=nu, terms=tuple(terms))

    def time_shifted(self, a_T: float) -> Material:
        """The same material with every retardation time multiplied by the shift factor ``a_T`` (> 0):
        ``lambda_j -> a_T lambda_j``, ``k_j -> k_j / a_T`` (so ``kappa_j``, ``E`` and ``E_long`` are kept).
        Time-temperature superposition without a vertical (modulus) shift;
        :mod:`bem.material.time_temperature`."""
        if not (np.isfinite(a_T) and a_T > 0.0):
            raise ValueError(f"a_T = {a_T!r}: must be finite and > 0")
        return replace(self, terms=tuple(CreepTerm(k=t.k / a_T, lam=t.lam * a_T) for t in self.terms))

    # -- moduli ---------------------------------------------------------------------------------
    @property
    def is_elastic(self) -> bool:
        return all(t.k == 0.0 for t in self.terms)

    @property
    def k(self) -> np.ndarray:
        """Prony amplitudes ``k_j`` (1/time)."""
        return np.array([t.k for t in self.terms], dtype=float)

    @property
    def lam(self) -> np.ndarray:
        """Retardation times ``lambda_j`` (time)."""
        return np.array([t.lam for t in self.terms], dtype=float)

    @property
    def kappa(self) -> np.ndarray:
        """Creep amplitudes ``kappa_j = k_j lambda_j``."""
        return self.k * self.lam

    @property
    def c_eff(self) -> float:
        """``c_eff = 1 + sum kappa_j = E / E_long``."""
        return 1.0 + float(np.sum(self.kappa))

    @property
    def G(self) -> float:
        """Instantaneous shear modulus."""
        return self.E / (2.0 * (1.0 + self.nu))

    @property
    def E_long(self) -> float:
        """Long-term (relaxed) Young's modulus."""
        return self.E / self.c_eff

    @property
    def G_long(self) -> float:
        """Long-term (relaxed) shear modulus (the paper's G_l)."""
        return self.G / self.c_eff

    @property
    def E_star(self) -> float:
        """Instantaneous plane-strain modulus ``E/(1 - nu^2)`` (rigid indenter)."""
        return self.E / (1.0 - self.nu**2)

    @property
    def E_star_long(self) -> float:
        """Long-term plane-strain modulus ``E_long/(1 - nu^2)``."""
        return self.E_long / (1.0 - self.nu**2)

    # -- rheology -------------------------------------------------------------------------------
    def complex_compliance(self, omega: np.ndarray | float) -> np.ndarray:
        """Uniaxial complex creep compliance ``J*(omega) = (1/E)[1 + sum kappa_j/(1 + i omega lambda_j)]``.

        ``omega`` in rad/time; a stress ``exp(i omega t)`` gives the strain ``J*(omega) exp(i omega t)``.
        """
        w = np.asarray(omega, dtype=float)[..., None]
        return (1.0 + np.sum(self.kappa / (1.0 + 1j * w * self.lam), axis=-1)) / self.E

    def sliding_factor(self, kx: np.ndarray, velocity: float) -> np.ndarray:
        """Fourier factor of the moving half-space, ``1 + sum kappa_j/(1 - i k_x V lambda_j)``.

        ``kx`` in rad/length (convention ``f(x) = int f^(k) exp(i k x)``); physics.md §3.
        """
        kx = np.asarray(kx, dtype=float)[..., None]
        return 1.0 + np.sum(self.kappa / (1.0 - 1j * kx * velocity * self.lam), axis=-1)

    def wake_lengths(self, velocity: float) -> np.ndarray:
        """Wake (relaxation) lengths ``V lambda_j`` (length)."""
        return velocity * self.lam

    def deborah(self, velocity: float, a: float) -> np.ndarray:
        """Deborah numbers ``De_j = V lambda_j / a`` for a contact radius ``a``."""
        return velocity * self.lam / a

    # -- the paper's dimensionless groups -------------------------------------------------------
    def paper_groups(self, radius: float, load: float, velocity: float) -> dict[str, object]:
        """The paper's groups: ``P' = P/(G_l r^2)``, ``V' = V/r`` (per time unit), ``A_j = r/(lambda_j V)``,
        ``B_j = k_j r / V = kappa_j A_j``."""
        A = radius / (self.lam * velocity) if velocity > 0 else np.full(len(self.terms), np.inf)
        return {
            "P_prime": load / (self.G_long * radius**2),
            "V_prime": velocity / radius,
            "A": A.tolist(),
            "B": (self.kappa * A).tolist(),
        }
