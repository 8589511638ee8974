"""Boundary conditions of an axisymmetric elastic layer ``[0, R_out] x [-t, 0]`` on a rigid base.

* top ``y = 0``: free surface, loaded only through the contact multiplier;
* base ``y = -t``: ``bonded`` (``u_r = u_y = 0``) or ``frictionless`` (``u_y = 0``, zero shear traction);
* axis ``r = 0``: ``u_r = 0``;
* lateral ``r = R_out``: traction-free for the bonded layer, whose response decays exponentially with
  ``r / t``. The frictionless layer also carries the exact membrane mode ``u_r = C / r`` (``u_y = 0``,
  stresses ``sigma_rr = -sigma_tt = -2 G C / r^2``, no traction on either face), which decays only
  algebraically; the lateral boundary therefore carries the traction of that mode,
  ``t_r = -(2 G / R_out) u_r`` (a Robin condition, exact for it), so that only exponentially decaying
  modes are truncated.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import SuperLU, splu
from skfem import BilinearForm, FacetBasis, asm

from .hertz_reference import HertzReference
from .layer_mesh import LayerMesh, layer_mesh
from .layer_reference import BASES, incompressible_bonded_contact, winkler_contact
from .model import Discretisation, assemble_stiffness, factorise, lame


def discretise_layer(
    lm: LayerMesh, E: float, nu: float, mixed: bool, base: str, degree: int = 2
) -> Discretisation:
    """Stiffness and boundary conditions of the layer on ``lm`` (``E`` stress, lengths from the mesh).

    ``outer`` holds the base's constrained dofs (their prescribed values are zero); ``base`` is "bonded" or
    "frictionless".
    """
    if base not in BASES:
        raise ValueError(f"base must be one of {BASES}, got {base!r}")
    mesh = lm.mesh
    basis, names, K = assemble_stiffness(mesh, E, nu, mixed, degree)
    tol = 1e-9 * lm.size
    bottom = mesh.facets_satisfying(lambda x: x[1] < -lm.thickness + tol)
    axis = mesh.facets_satisfying(lambda x: x[0] < tol)
    top = mesh.facets_satisfying(lambda x: x[1] > -tol)
    if base == "frictionless":
        _, mu = lame(E, nu)
        lateral = mesh.facets_satisfying(lambda x: x[0] > lm.size - tol)
        fb = FacetBasis(mesh, basis.elem, facets=lateral, intorder=2 * degree + 1)
        coef = 2.0 * mu / lm.size
        if mixed:
            robin = BilinearForm(lambda u, p, v, q, w: coef * u[0] * v[0] * w.x[0])
        else:
            robin = BilinearForm(lambda u, v, w: coef * u[0] * v[0] * w.x[0])
        K = (K + asm(robin, fb)).tocsr()
    d_base = basis.get_dofs(bottom).all(list(names) if base == "bonded" else names[1])
    d_axis = basis.get_dofs(axis).all(names[0])
    dirichlet = np.unique(np.concatenate([d_base, d_axis]))
    free = np.setdiff1d(np.arange(basis.N), dirichlet)
    surf = np.unique(mesh.facets[:, top])
    surf = surf[np.argsort(mesh.p[0, surf])]
    return Discretisation(mesh, basis, names, mixed, degree, K, d_base, dirichlet, free, top, surf)


def expected_contact_radius(
    E: float, nu: float, radius: float, load: float, thickness: float, base: str
) -> float:
    """A-priori contact radius (length) that sizes the mesh: Hertz's (the layer is stiffer) capped by the
    thin-layer limits (Winkler; for the bonded base the larger of Winkler and the incompressible lubrication
    radius, both stiffer than the layer)."""
    a_hertz = HertzReference(E, nu, radius, load).a
    if base == "frictionless":
        thin = winkler_contact(E, nu, radius, load, thickness, base).a
    else:
        thin = incompressible_bonded_contact(E, radius, load, thickness).a
        if nu < 0.5:
            thin = max(thin, winkler_contact(E, nu, radius, load, thickness, base).a)
    return float(min(a_hertz, thin))


#: Largest relative residual of a test solve for which unpivoted factors are accepted.
FACTOR_RESIDUAL = 1e-8


def factorise_saddle(A: sp.spmatrix) -> SuperLU:
    """Sparse LU of the symmetric indefinite (P2/P1) layer matrix with diagonal pivots only.

    Symmetric minimum-degree ordering eliminates each pressure unknown after the displacements around it,
    which fill its zero (or ``-1/lambda``) diagonal, so no pivoting is needed; the thresholded pivoting of
    :func:`fem_check.model.factorise` trades that ordering for off-diagonal pivots, which on layer meshes of
    ~70k unknowns takes minutes instead of seconds. The factors are accepted when a test solve's relative
    residual is below :data:`FACTOR_RESIDUAL`; otherwise (or on a zero pivot) the pivoted one is used.
    """
    A = sp.csc_matrix(A)
    try:
        lu = splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    except RuntimeError:  # an exactly singular pivot
        return factorise(A, spd=False)
    x = np.linspace(1.0, 2.0, A.shape[0])
    if np.linalg.norm(A @ lu.solve(x) - x) <= FACTOR_RESIDUAL * np.linalg.norm(x):
        return lu
    return factorise(A, spd=False)


def setup_layer(
    E: float,
    nu: float,
    radius: float,
    load: float,
    thickness: float,
    base: str,
    cells_per_radius: int,
    cells_across: int,
    extent: float,
    mixed: bool | None,
    degree: int,
    mesh_radius: float | None,
    timing: dict[str, float],
) -> tuple[LayerMesh, Discretisation, SuperLU, np.ndarray, float]:
    """Mesh, assemble and factorise the layer: ``(mesh, discretisation, LU of the free block, u0, a_mesh)``.

    ``u0`` is the solution without contact (zero: every prescribed value is zero); ``a_mesh`` (length) is
    ``mesh_radius`` or :func:`expected_contact_radius`. Stage times (s) are added to ``timing``.
    """
    t0 = time.perf_counter()
    a_mesh = mesh_radius or expected_contact_radius(E, nu, radius, load, thickness, base)
    lm = layer_mesh(a_mesh, thickness, cells_per_radius, cells_across, extent)
    timing["mesh"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    use_mixed = nu >= 0.49 if mixed is None else bool(mixed)
    disc = discretise_layer(lm, E, nu, use_mixed, base, degree)
    timing["assemble"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    I = disc.free
    A = disc.K[I][:, I]
    lu = factorise_saddle(A) if disc.mixed else factorise(A, spd=True)
    timing["factorise"] = time.perf_counter() - t0
    return lm, disc, lu, np.zeros(disc.basis.N), float(a_mesh)
