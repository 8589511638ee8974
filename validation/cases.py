"""Problem definitions shared by the report sections, and the cached solves they need.

Units: the paper's (sphere radius r = 1, long-term shear modulus G_long = 1, so E_long = 2(1 + nu)).
The single-sphere case is the ``single`` preset's (P = 0.04, the Fig. 2 load per asperity).
Stresses from :mod:`bem.stress` are in the unit of the pressure; the reduced (von Mises) stress is
``sqrt(1/2[(sxx-syy)^2 + (syy-szz)^2 + (szz-sxx)^2] + 3(txy^2 + tyz^2 + tzx^2))`` (physics.md §5).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from bem.grid import PressurePatch
from bem.material.viscoelastic import Material
from bem.reference.hertz import Hertz
from bem.reference.hertz_stress import hertz_cylindrical
from bem.solver.contact import ContactSolution, solve_contact
from bem.stress import reduced_stress_profile, stress_at_points, von_mises

#: Radius of every sphere (length) and the single-sphere load (force), as in the ``single`` preset.
RADIUS = 1.0
LOAD = 0.04
ONE = np.array([[0.0, 0.0]])
#: Poisson's ratio of the paper's rubber.
NU = 0.47
#: Depth window (in Hertz radii) searched for the maximum of the axis von Mises stress, and its samples.
AXIS_WINDOW = (0.3, 0.8)
AXIS_SAMPLES = 201


@dataclass(frozen=True)
class Mode:
    """What a run of the report covers: ``quick`` (the test-suite subset) or the full report."""

    quick: bool

    @property
    def bem_cells(self) -> tuple[int, ...]:
        """Cells across the Hertz contact diameter of the refinement studies."""
        return (12, 24, 48) if self.quick else (12, 24, 48, 96)

    @property
    def fem_cells(self) -> tuple[int, ...]:
        """FE elements per Hertz radius of the FEM refinement."""
        return (8, 16, 32)

    @property
    def figure_cells(self) -> int:
        """Cells across a contact for the paper's figures (the presets use 48)."""
        return 24 if self.quick else 48

    @property
    def flag(self) -> str:
        return " --quick" if self.quick else ""


def elastic(nu: float) -> Material:
    """Elastic material with G = 1 (E = 2(1 + nu))."""
    return Material(E=2.0 * (1.0 + nu), nu=nu)


def one_term(c: float, nu: float = NU, lam: float = 1.0) -> Material:
    """Viscoelastic material with one retardation time ``lam`` (time), ``c_eff = c`` and G_long = 1."""
    terms = Material.from_c(1.0, nu, c, [lam]).terms
    return Material.from_long_term(2.0 * (1.0 + nu), nu, terms)


def refine_max(z: np.ndarray, f: np.ndarray) -> tuple[float, float]:
    """Maximum of samples ``f(z)`` refined by the parabola through the three samples around it:
    ``(f_max, z_max)``; error O(dz^3) for a smooth maximum."""
    k = int(np.argmax(f))
    if k == 0 or k == len(f) - 1:
        return float(f[k]), float(z[k])
    z0, z1, z2 = z[k - 1 : k + 2]
    f0, f1, f2 = f[k - 1 : k + 2]
    den = (z0 - z1) * (z0 - z2) * (z1 - z2)
    A = (z2 * (f1 - f0) + z1 * (f0 - f2) + z0 * (f2 - f1)) / den
    B = (z2**2 * (f0 - f1) + z1**2 * (f2 - f0) + z0**2 * (f1 - f2)) / den
    zm = -B / (2 * A)
    C = f1 - A * z1**2 - B * z1
    return float(A * zm**2 + B * zm + C), float(zm)


def axis_von_mises(patches: list[PressurePatch], nu: float, z: np.ndarray, x: float = 0.0) -> np.ndarray:
    """Von Mises stress (unit of the pressure) at depths ``z`` (length) on the vertical line through
    ``(x, 0)``, by direct summation."""
    pts = np.column_stack([np.full(len(z), x), np.zeros(len(z)), z])
    return von_mises(stress_at_points(patches, nu, pts))


def reduced_profile(sol: ContactSolution, nu: float, depths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``sigma_p(z) = max over x of von Mises(x, 0, z)`` (unit of the pressure) and the x where it is
    attained: the production :func:`bem.stress.reduced_stress_profile`, validated here."""
    prof = reduced_stress_profile(sol.patches, nu, depths)
    return prof.sigma_max, prof.x_of_max


def graded_depths(a: float, deepest: float, points: int) -> np.ndarray:
    """Depths (length) from ``a/200`` to ``deepest``, graded toward the surface (geometric in the upper
    part, where the maximum moves at high c and De)."""
    return np.geomspace(a / 200.0, deepest, points)


@dataclass
class ElasticResult:
    """One BEM solve of the elastic sphere and its derived figures (lengths in the scene's unit,
    pressures/stresses in the unit of the pressure)."""

    cells: int
    nu: float
    h: float
    hertz: Hertz
    solution: ContactSolution
    p0: float
    approach: float
    radius: float
    profile_l2: float
    x_line: np.ndarray
    p_line: np.ndarray
    axis_z: np.ndarray
    axis_vm: np.ndarray
    vm_max: float
    z_max: float


@functools.cache
def elastic_bem(nu: float, cells: int) -> ElasticResult:
    """Elastic single sphere (``LOAD``, ``RADIUS``) by the fast BEM solver with ``cells`` across the
    Hertz diameter; the axis von Mises profile and its refined maximum."""
    mat = elastic(nu)
    hz = Hertz(LOAD, RADIUS, mat.E_star)
    sol = solve_contact(mat, RADIUS, ONE, LOAD, 0.0, cells=cells, method="fast")
    patch, asp = sol.patches[0], sol.asperities[0]
    X, Y = np.meshgrid(patch.x, patch.y, indexing="ij")
    exact = hz.pressure(np.hypot(X, Y))
    j = int(np.argmin(np.abs(patch.y)))
    zs = np.linspace(AXIS_WINDOW[0] * hz.a, AXIS_WINDOW[1] * hz.a, AXIS_SAMPLES)
    vm_max, z_max = refine_max(zs, axis_von_mises(sol.patches, nu, zs))
    axis_z = np.linspace(0.0, 3.0, 61)[1:] * hz.a
    return ElasticResult(
        cells=cells,
        nu=nu,
        h=sol.h,
        hertz=hz,
        solution=sol,
        p0=asp.max_pressure,
        approach=sol.approach,
        radius=0.5 * (asp.x_max - asp.x_min),
        profile_l2=float(np.sqrt(((patch.p - exact) ** 2).sum() / (exact**2).sum())),
        x_line=patch.x.copy(),
        p_line=patch.p[:, j].copy(),
        axis_z=axis_z,
        axis_vm=axis_von_mises(sol.patches, nu, axis_z),
        vm_max=vm_max,
        z_max=z_max,
    )


def hertz_axis_von_mises(hz: Hertz, nu: float, z: np.ndarray) -> np.ndarray:
    """Closed-form Hertz von Mises stress on the axis (unit of p0) at depths ``z`` (length)."""
    sr, st, sz, trz = np.moveaxis(hertz_cylindrical(np.zeros_like(z), z, hz.a, hz.p0, nu), -1, 0)
    return np.sqrt(0.5 * ((sr - st) ** 2 + (st - sz) ** 2 + (sz - sr) ** 2) + 3.0 * trz**2)


def hertz_axis_max(hz: Hertz, nu: float) -> tuple[float, float]:
    """Closed-form maximum of the axis von Mises stress and its depth, sampled as the BEM one is."""
    zs = np.linspace(AXIS_WINDOW[0] * hz.a, AXIS_WINDOW[1] * hz.a, AXIS_SAMPLES)
    return refine_max(zs, hertz_axis_von_mises(hz, nu, zs))


@functools.cache
def fem(nu: float, cells_per_radius: int):
    """The scikit-fem reference (:func:`fem_check.solve_indentation`) for the same elastic sphere."""
    import fem_check

    mat = elastic(nu)
    return fem_check.solve_indentation(mat.E, nu, RADIUS, LOAD, cells_per_radius=cells_per_radius)


def deborah_velocity(material: Material, deborah: float, load: float = LOAD) -> float:
    """Velocity (length/time) giving the Deborah number ``V lambda_1 / a_long`` for the first term."""
    a = Hertz(load, RADIUS, material.E_star_long).a
    return deborah * a / float(material.lam[0])


def low_speed_mu(material: Material, velocity: float) -> float:
    """First-order low-speed friction ``(V/(c_eff R)) sum k_j lambda_j^2`` (physics.md §4)."""
    return velocity / (material.c_eff * RADIUS) * float(np.sum(material.k * material.lam**2))


def high_speed_mu(material: Material, velocity: float, load: float = LOAD) -> float:
    """First-order high-speed friction ``(4/5) a0^2 sum k_j / (R V)``, a0 the instantaneous Hertz radius."""
    a0 = Hertz(load, RADIUS, material.E_star).a
    return 0.8 * a0**2 * float(np.sum(material.k)) / (RADIUS * velocity)


@functools.cache
def viscoelastic_one(c: float, deborah: float, cells: int) -> ContactSolution:
    """One sphere, one retardation time (lambda = 1), ``c_eff = c``, at the Deborah number ``deborah``."""
    mat = one_term(c)
    return solve_contact(mat, RADIUS, ONE, LOAD, deborah_velocity(mat, deborah), cells=cells)
