"""Axisymmetric linear elasticity in the meridian plane ``(r, y)`` with scikit-fem.

Conventions: ``y = -z`` (z = depth >= 0), free surface ``y = 0``, tension positive. Weak forms carry the
weight ``r`` (the factor ``2 pi`` is dropped on both sides; forces are ``2 pi`` times the weighted
integrals). Displacements ``(u_r, u_y)``; hoop strain ``u_r / r``.

* displacement formulation: P2 (or P1, only to show locking) vector Lagrange elements;
* mixed formulation: P2 displacement / continuous P1 ``pi = lambda tr(eps)`` (Taylor-Hood), which stays
  stable as ``nu -> 1/2`` (``lambda -> inf`` only removes the ``pi q / lambda`` term).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import SuperLU, splu
from skfem import (
    Basis,
    BilinearForm,
    DiscreteField,
    ElementTriP1,
    ElementTriP2,
    ElementVector,
    FacetBasis,
    MeshTri,
    asm,
)

if TYPE_CHECKING:  # the extra arguments ``w`` of a form (position ``w.x``, fields by name)
    from skfem.assembly.form.form import FormExtraParams


def lame(E: float, nu: float) -> tuple[float, float]:
    """Lamé constants ``(lambda, mu)`` (units of E); ``lambda = inf`` for ``nu = 0.5``."""
    mu = E / (2.0 * (1.0 + nu))
    lam = np.inf if nu >= 0.5 else E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
    return lam, mu


def strains(grad: np.ndarray, ur: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, ...]:
    """Axisymmetric strains ``(e_rr, e_yy, e_tt, gamma_ry)`` from ``grad[i][j] = d u_i/d x_j``, ``u_r``."""
    return grad[0][0], grad[1][1], ur / r, grad[0][1] + grad[1][0]


def _eps_dot(eu: tuple[np.ndarray, ...], ev: tuple[np.ndarray, ...]) -> np.ndarray:
    return eu[0] * ev[0] + eu[1] * ev[1] + eu[2] * ev[2] + 0.5 * eu[3] * ev[3]


def factorise(A: sp.spmatrix, spd: bool) -> SuperLU:
    """Sparse LU of a symmetric matrix: symmetric ordering (minimum degree on A^T + A), diagonal pivots
    (no pivoting for SPD; threshold 1e-3 for the indefinite mixed system: larger thresholds fill in
    badly). About 10x faster than the SuperLU defaults for these FE matrices."""
    return splu(
        sp.csc_matrix(A),
        permc_spec="MMD_AT_PLUS_A",
        diag_pivot_thresh=0.0 if spd else 1e-3,
        options={"SymmetricMode": True},
    )


def boussinesq(P: float, E: float, nu: float, r: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Displacements ``(u_r, u_y)`` (length) of a point force ``P`` pressing on the surface at r = 0.

    Johnson eq. 3.21 (depth ``z = -y``): ``u_r = P/(4 pi G rho) [r z / rho^2 - (1 - 2 nu) r / (rho + z)]``,
    ``u_z = P/(4 pi G rho) [2 (1 - nu) + z^2 / rho^2]`` downward, so ``u_y = -u_z``.
    """
    G = E / (2.0 * (1.0 + nu))
    z = -np.asarray(y, dtype=float)
    r = np.asarray(r, dtype=float)
    rho = np.hypot(r, z)
    c = P / (4.0 * np.pi * G * rho)
    ur = c * (r * z / rho**2 - (1.0 - 2.0 * nu) * r / (rho + z))
    uz = c * (2.0 * (1.0 - nu) + z**2 / rho**2)
    return ur, -uz


@dataclass
class Discretisation:
    """Assembled system: basis, stiffness ``K``, Dirichlet dofs/values, free dofs, surface data."""

    mesh: MeshTri
    basis: Basis
    ubasis_names: tuple[str, str]
    mixed: bool
    degree: int
    K: sp.csr_matrix
    outer: np.ndarray
    dirichlet: np.ndarray
    free: np.ndarray
    top_facets: np.ndarray
    surface_vertices: np.ndarray

    @property
    def dofs(self) -> int:
        """Total number of unknowns (displacement and, if mixed, pressure)."""
        return int(self.basis.N)


def assemble_stiffness(
    mesh: MeshTri, E: float, nu: float, mixed: bool, degree: int = 2
) -> tuple[Basis, tuple[str, str], sp.csr_matrix]:
    """Axisymmetric stiffness on ``mesh`` without boundary conditions: ``(basis, (u_r, u_y) dof names, K)``.

    ``E`` in stress units; ``degree`` 2 is the element of record; 1 exists only to demonstrate volumetric
    locking. ``mixed`` selects P2/P1 Taylor-Hood (degree 2 only).
    """
    if mixed and degree != 2:
        raise ValueError("the mixed formulation is P2/P1 (degree 2) only")
    lam, mu = lame(E, nu)
    scalar = ElementTriP2() if degree == 2 else ElementTriP1()
    vec = ElementVector(scalar)
    intorder = 2 * degree + 1
    if mixed:
        basis = Basis(mesh, vec * ElementTriP1(), intorder=intorder)
        names = ("u^1^1", "u^2^1")
        inv_lam = 0.0 if np.isinf(lam) else 1.0 / lam

        @BilinearForm
        def form(u: DiscreteField, p: DiscreteField, v: DiscreteField, q: DiscreteField,
                 w: FormExtraParams) -> np.ndarray:
            r = w.x[0]
            eu, ev = strains(u.grad, u[0], r), strains(v.grad, v[0], r)
            tru, trv = eu[0] + eu[1] + eu[2], ev[0] + ev[1] + ev[2]
            return (2.0 * mu * _eps_dot(eu, ev) + p * trv + q * tru - inv_lam * p * q) * r

    else:
        basis = Basis(mesh, vec, intorder=intorder)
        names = ("u^1", "u^2")

        @BilinearForm
        def form(u: DiscreteField, v: DiscreteField, w: FormExtraParams) -> np.ndarray:
            r = w.x[0]
            eu, ev = strains(u.grad, u[0], r), strains(v.grad, v[0], r)
            return (lam * (eu[0] + eu[1] + eu[2]) * (ev[0] + ev[1] + ev[2]) + 2.0 * mu * _eps_dot(eu, ev)) * r

    return basis, names, asm(form, basis).tocsr()


def discretise(
    mesh: MeshTri, size: float, E: float, nu: float, mixed: bool, degree: int = 2
) -> Discretisation:
    """Assemble the axisymmetric stiffness on ``mesh`` (domain ``[0, size] x [-size, 0]``, length units).

    ``degree`` 2 is the element of record; 1 exists only to demonstrate volumetric locking.
    """
    basis, names, K = assemble_stiffness(mesh, E, nu, mixed, degree)
    tol = 1e-9 * size
    outer = mesh.facets_satisfying(lambda x: (x[0] > size - tol) | (x[1] < -size + tol))
    axis = mesh.facets_satisfying(lambda x: x[0] < tol)
    top = mesh.facets_satisfying(lambda x: x[1] > -tol)
    d_outer = basis.get_dofs(outer).all(list(names))
    d_axis = basis.get_dofs(axis).all(names[0])
    dirichlet = np.unique(np.concatenate([d_outer, d_axis]))
    free = np.setdiff1d(np.arange(basis.N), dirichlet)
    surf = np.unique(mesh.facets[:, top])
    surf = surf[np.argsort(mesh.p[0, surf])]
    return Discretisation(mesh, basis, names, mixed, degree, K, d_outer, dirichlet, free, top, surf)


def dirichlet_values(disc: Discretisation, P: float, E: float, nu: float) -> np.ndarray:
    """Full-length vector with the Boussinesq displacements of a point force ``P`` on the truncation
    boundary (the axis condition ``u_r = 0`` and all free entries are zero)."""
    x = np.zeros(disc.basis.N)
    locs = disc.basis.doflocs
    for comp, name in enumerate(disc.ubasis_names):
        d = np.intersect1d(disc.basis.get_dofs().all(name), disc.outer)
        x[d] = boussinesq(P, E, nu, locs[0, d], locs[1, d])[comp]
    return x


def surface_coupling(disc: Discretisation, r_max: float) -> tuple[np.ndarray, sp.csr_matrix, FacetBasis]:
    """P1 multiplier nodes on the surface up to ``r_max`` (length) and the coupling matrix ``B``.

    ``B[j, i] = int phi_j psi_i.e_y r dr`` over the top facets, rows = candidate vertices (sorted by r).
    """
    nodes = disc.surface_vertices[disc.mesh.p[0, disc.surface_vertices] <= r_max * (1.0 + 1e-12)]
    facets = disc.top_facets[np.min(disc.mesh.p[0, disc.mesh.facets[:, disc.top_facets]], axis=0) < r_max]
    intorder = 2 * disc.degree + 3
    fb = FacetBasis(disc.mesh, disc.basis.elem, facets=facets, intorder=intorder)
    fl = FacetBasis(disc.mesh, ElementTriP1(), facets=facets, intorder=intorder)
    if disc.mixed:
        B = asm(BilinearForm(lambda u, p, m, w: m * u[1] * w.x[0]), fb, fl)
    else:
        B = asm(BilinearForm(lambda u, m, w: m * u[1] * w.x[0]), fb, fl)
    return nodes, B.tocsr()[nodes], fl
