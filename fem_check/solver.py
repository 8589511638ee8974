"""Force-controlled frictionless indentation by a rigid paraboloid (or sphere): P2 axisymmetric FE with a
P1 Lagrange multiplier for the contact pressure, solved by an active-set iteration on a Schur complement.

Contact conditions (weighted, per surface vertex ``j`` with hat function ``phi_j``):
``G_j = int phi_j (f(r) - D - u_y) r dr >= 0``, ``lambda_j >= 0``, ``lambda_j G_j = 0``, with
``p(r) = sum_j lambda_j phi_j(r)`` and ``2 pi sum_j lambda_j int phi_j r dr = P``. The stiffness is factorised
once; the candidate block of the compliance ``S = B K^-1 B^T`` is formed by back-substitution and the active
set is iterated on it (primal-dual active set: drop negative multipliers, add penetrating nodes).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np
from scipy.sparse.linalg import SuperLU
from skfem import ElementTriP1, FacetBasis, LinearForm, asm

from .hertz_reference import HertzReference
from .layer_model import setup_layer
from .layer_reference import BASES
from .mesh import GradedMesh, graded_mesh
from .model import Discretisation, dirichlet_values, discretise, factorise, surface_coupling
from .post import StressField, axis_profile, recover_stresses


class ContactNotConverged(RuntimeError):
    """The active-set iteration did not settle; carries the last residual and the iteration count."""

    def __init__(self, message: str, residual: float, iterations: int):
        super().__init__(f"{message} (residual {residual:.3e} after {iterations} iterations)")
        self.residual = residual
        self.iterations = iterations


@dataclass
class FemResult:
    """Result of an FE indentation (or prescribed-traction) solve; units are those of the inputs.

    Scalars: ``max_pressure`` (stress), ``contact_radius`` (gap-opening estimate, length),
    ``contact_radius_bracket`` (last contact vertex, first open vertex; length), ``approach`` (rigid-body
    approach D relative to the far field, length), ``force`` (2 pi int p r dr, force), ``max_reduced_stress``
    (max von Mises on the axis, stress), ``depth_of_max`` (length), ``dofs``, ``iterations`` (active-set
    iterations), ``residual`` (complementarity residual, relative), ``timing`` (seconds per stage).
    Profiles: ``r_nodes``/``pressure`` (multiplier on the surface vertices), ``surface_r``/``surface_uz``
    (downward surface displacement at the P2 surface nodes), ``axis_depth``/``axis_stress`` (von Mises on
    the axis) and ``axis_components`` (rr, tt, zz, rz on the axis). ``field`` holds the continuous stress
    field and P2 nodes for VTK output; ``params`` the inputs and mesh data.
    """

    max_pressure: float
    contact_radius: float
    contact_radius_bracket: tuple[float, float]
    approach: float
    force: float
    max_reduced_stress: float
    depth_of_max: float
    dofs: int
    iterations: int
    residual: float
    timing: dict[str, float]
    r_nodes: np.ndarray
    pressure: np.ndarray
    surface_r: np.ndarray
    surface_uz: np.ndarray
    axis_depth: np.ndarray
    axis_stress: np.ndarray
    axis_components: dict[str, np.ndarray]
    field: StressField
    # dataclasses.field in full: the attribute ``field`` above shadows the bare name in the class body.
    params: dict[str, float | int | bool | str] = dataclasses.field(default_factory=dict)


def _check_inputs(E: float, nu: float, radius: float, load: float, cells_per_radius: int) -> None:
    if not (E > 0 and np.isfinite(E)):
        raise ValueError(f"E must be positive and finite, got {E}")
    if not (0.0 <= nu <= 0.5):
        raise ValueError(f"nu must be in [0, 0.5], got {nu}")
    if not (radius > 0 and np.isfinite(radius)):
        raise ValueError(f"radius must be positive and finite, got {radius}")
    if not (load > 0 and np.isfinite(load)):
        raise ValueError(f"load must be positive and finite, got {load}")
    if int(cells_per_radius) != cells_per_radius or cells_per_radius < 2:
        raise ValueError(f"cells_per_radius must be an integer >= 2, got {cells_per_radius}")


def _check_layer(thickness: float | None, base: str | None, cells_across: int, layer_extent: float) -> str:
    """Validate the layer options; returns the base ("bonded" unless given, "" for the half-space)."""
    if thickness is None:
        if base is not None:
            raise ValueError(f"base={base!r} needs a layer thickness; thickness is None (the half-space)")
        return ""
    if not (thickness > 0 and np.isfinite(thickness)):
        raise ValueError(
            f"thickness must be positive and finite (or None for the half-space), got {thickness}"
        )
    base = "bonded" if base is None else base
    if base not in BASES:
        raise ValueError(f"base must be one of {BASES}, got {base!r}")
    if int(cells_across) != cells_across or cells_across < 2:
        raise ValueError(f"cells_across must be an integer >= 2, got {cells_across}")
    if not (layer_extent > 0 and np.isfinite(layer_extent)):
        raise ValueError(f"layer_extent must be positive and finite, got {layer_extent}")
    return base


def _setup(E: float, nu: float, radius: float, load: float, cells_per_radius: int, domain_radii: float,
           mixed: bool | None, degree: int, mesh_radius: float | None, timing: dict[str, float]
           ) -> tuple[HertzReference, GradedMesh, Discretisation, SuperLU, np.ndarray]:
    t0 = time.perf_counter()
    hz = HertzReference(E, nu, radius, load)  # sizes the mesh only: h0 = a_Hertz / cells_per_radius
    gm = graded_mesh(mesh_radius or hz.a, cells_per_radius, domain_radii)
    timing["mesh"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    use_mixed = nu >= 0.49 if mixed is None else bool(mixed)
    disc = discretise(gm.mesh, gm.size, E, nu, use_mixed, degree)
    xd = dirichlet_values(disc, load, E, nu)
    timing["assemble"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    I = disc.free
    lu = factorise(disc.K[I][:, I], spd=not disc.mixed)
    u0 = xd.copy()
    u0[I] = lu.solve(-(disc.K[I] @ xd))
    timing["factorise"] = time.perf_counter() - t0
    return hz, gm, disc, lu, u0


def _params(E: float, nu: float, radius: float, load: float, cells_per_radius: int, domain_radii: float,
            disc: Discretisation, gm: GradedMesh, exact_sphere: bool) -> dict:
    return {
        "E": E,
        "nu": nu,
        "radius": radius,
        "load": load,
        "cells_per_radius": int(cells_per_radius),
        "domain_radii": domain_radii,
        "domain_size": gm.size,
        "h0": gm.h0,
        "elements": int(disc.mesh.nelements),
        "mixed": disc.mixed,
        "degree": disc.degree,
        "exact_sphere": exact_sphere,
    }


def _surface_uz(disc: Discretisation, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    d = np.intersect1d(disc.basis.get_dofs(disc.top_facets).all(disc.ubasis_names[1]), disc.free)
    d = np.union1d(
        d, np.intersect1d(disc.basis.get_dofs(disc.top_facets).all(disc.ubasis_names[1]), disc.dirichlet)
    )
    r = disc.basis.doflocs[0, d]
    order = np.argsort(r)
    return r[order], -u[d[order]]


def _active_set(S: np.ndarray, c: np.ndarray, rhs: np.ndarray, P2pi: float, active: np.ndarray,
                max_iter: int = 100) -> tuple[np.ndarray, float, np.ndarray, int, float]:
    """Solve the force-controlled LCP on the candidate block; returns (lam, D, G, iterations, residual)."""
    n = len(c)
    scale_g = np.max(np.abs(rhs)) + 1e-300
    seen = set()
    for it in range(1, max_iter + 1):
        A = np.nonzero(active)[0]
        if A.size == 0:
            A = np.array([0])
            active[0] = True
        M = np.zeros((A.size + 1, A.size + 1))
        M[: A.size, : A.size] = S[np.ix_(A, A)]
        M[: A.size, -1] = -c[A]
        M[-1, : A.size] = c[A]
        sol = np.linalg.solve(M, np.concatenate([rhs[A], [P2pi]]))
        lam = np.zeros(n)
        lam[A] = sol[:-1]
        D = sol[-1]
        G = S @ lam - c * D - rhs  # weighted gap
        scale_l = np.max(np.abs(lam)) + 1e-300
        new = np.where(active, lam > 0.0, G < -1e-12 * scale_g)
        residual = max(np.max(np.maximum(-lam, 0.0)) / scale_l, np.max(np.maximum(-G, 0.0)) / scale_g)
        if np.array_equal(new, active):
            return lam, D, G, it, residual
        key = new.tobytes()
        if key in seen:
            raise ContactNotConverged("active set cycles", residual, it)
        seen.add(key)
        active = new
    raise ContactNotConverged("active set did not converge", residual, max_iter)


def solve_indentation(
    E: float,
    nu: float,
    radius: float,
    load: float,
    cells_per_radius: int = 16,
    domain_radii: float = 20.0,
    mixed: bool | None = None,
    exact_sphere: bool = False,
    *,
    degree: int = 2,
    mesh_radius: float | None = None,
    thickness: float | None = None,
    base: str | None = None,
    cells_across: int = 8,
    layer_extent: float = 8.0,
) -> FemResult:
    """Frictionless indentation of an elastic half-space (or layer) by a rigid paraboloid ``r^2/(2 radius)``
    under force.

    Parameters
    ----------
    E, nu : Young's modulus (stress) and Poisson's ratio of the half-space.
    radius : indenter radius R (length). load : normal force P (force).
    cells_per_radius : mesh size ``h0 = a_Hertz / cells_per_radius`` in the uniform zone near the contact.
    domain_radii : truncation (cylinder radius and depth) in Hertz contact radii; Boussinesq point-force
        displacements are prescribed there.
    mixed : P2/P1 displacement-pressure elements; ``None`` chooses them for ``nu >= 0.49``.
    exact_sphere : use the sphere ``R - sqrt(R^2 - r^2)`` instead of the paraboloid.
    degree : 2 (the element of record); 1 only to demonstrate locking of linear elements.
    mesh_radius : length that sizes the mesh (``h0 = mesh_radius / cells_per_radius``, truncation
        ``domain_radii * mesh_radius``) and the initial candidate zone (``1.3 mesh_radius``); default the
        Hertz radius, which puts a surface vertex at ``a``.
    thickness : ``None`` for the half-space; otherwise the thickness t (length) of a layer on a rigid base
        (domain ``[0, R_out] x [0, t]``, see :mod:`fem_check.layer_model`). The mesh is then sized by
        ``mesh_radius`` or :func:`fem_check.layer_model.expected_contact_radius`; ``domain_radii`` is unused
        and ``approach`` is measured from the base.
    base : "bonded" (``u = 0`` at depth t; the default for a layer) or "frictionless" (``u_z = 0``, no shear).
    cells_across : layer only: at least this many cells across the thickness near the contact.
    layer_extent : layer only: outer radius ``R_out`` in units of ``max(a, t)``.

    Returns a :class:`FemResult`; raises :class:`ContactNotConverged` rather than return an unconverged state.
    """
    _check_inputs(E, nu, radius, load, cells_per_radius)
    base = _check_layer(thickness, base, cells_across, layer_extent)
    timing: dict[str, float] = {}
    t_start = time.perf_counter()
    if thickness is None:
        hz, gm, disc, lu, u0 = _setup(
            E, nu, radius, load, cells_per_radius, domain_radii, mixed, degree, mesh_radius, timing
        )
        a_expected = mesh_radius or hz.a
        axis_depth = min(5.0 * hz.a, 0.5 * gm.size)
    else:
        hz = HertzReference(E, nu, radius, load)
        gm, disc, lu, u0, a_expected = setup_layer(  # type: ignore[assignment]
            E,
            nu,
            radius,
            load,
            thickness,
            base,
            cells_per_radius,
            cells_across,
            layer_extent,
            mixed,
            degree,
            mesh_radius,
            timing,
        )
        axis_depth = thickness
    if exact_sphere and 1.5 * hz.a >= radius:
        raise ValueError(f"exact_sphere needs a contact radius well below the sphere radius {radius}")

    def gap_shape(r: np.ndarray) -> np.ndarray:
        return (
            radius - np.sqrt(np.clip(radius**2 - r**2, 0.0, None)) if exact_sphere else r**2 / (2.0 * radius)
        )

    t0 = time.perf_counter()
    I = disc.free
    r_cand = 1.3 * a_expected  # candidate zone; grows by 1.5x while contact reaches its last nodes
    iterations, grown = 0, 0
    while True:
        nodes, Bc, fl = surface_coupling(disc, r_cand)
        c = asm(LinearForm(lambda v, w: v * w.x[0]), fl)[nodes]
        m = asm(LinearForm(lambda v, w: v * gap_shape(w.x[0]) * w.x[0]), fl)[nodes]
        BI = Bc[:, I]
        X = lu.solve(np.ascontiguousarray(BI.T.toarray()))
        S = BI @ X
        S = 0.5 * (S + S.T)
        rhs = Bc @ u0 - m
        active = disc.mesh.p[0, nodes] < a_expected
        lam, D, G, its, residual = _active_set(S, c, rhs, load / (2.0 * np.pi), active)
        iterations += its
        last = np.nonzero(lam > 0)[0].max()
        if last < len(nodes) - 3:
            break
        grown += 1
        if r_cand > 0.5 * gm.size:
            raise ContactNotConverged("contact reaches the truncation boundary", residual, iterations)
        r_cand *= 1.5
    u = u0.copy()
    u[I] -= X @ lam
    timing["contact"] = time.perf_counter() - t0

    r_nodes = disc.mesh.p[0, nodes]
    bracket = (float(r_nodes[last]), float(r_nodes[last + 1]))
    surface_r, surface_uz = _surface_uz(disc, u)
    gap = gap_shape(surface_r) - D + surface_uz
    a_fe = _gap_opening_radius(surface_r, gap, bracket)

    t0 = time.perf_counter()
    fieldv = recover_stresses(disc, u, E, nu)
    prof = axis_profile(fieldv, depth=axis_depth, spacing=gm.h0 / 16.0)
    timing["stress"] = time.perf_counter() - t0
    timing["total"] = time.perf_counter() - t_start
    layer: dict[str, float | int | bool | str] = (
        {}
        if thickness is None
        else {
            "thickness": thickness,
            "base": base,
            "cells_across": int(cells_across),
            "layer_extent": layer_extent,
        }
    )

    keep = r_nodes <= bracket[1] + 4 * gm.h0
    return FemResult(
        max_pressure=float(np.max(lam)),
        contact_radius=a_fe,
        contact_radius_bracket=bracket,
        approach=float(D),
        force=float(2.0 * np.pi * c @ lam),
        max_reduced_stress=prof.max_value,
        depth_of_max=prof.max_depth,
        dofs=disc.dofs,
        iterations=iterations,
        residual=float(residual),
        timing=timing,
        r_nodes=r_nodes[keep],
        pressure=lam[keep],
        surface_r=surface_r,
        surface_uz=surface_uz,
        axis_depth=prof.depth,
        axis_stress=prof.components["von_mises"],
        axis_components={k: v for k, v in prof.components.items() if k != "von_mises"},
        field=fieldv,
        params=_params(E, nu, radius, load, cells_per_radius, domain_radii, disc, gm, exact_sphere)
        | {"candidate_growths": grown, "candidate_nodes": int(len(nodes))}
        | layer,
    )


def _gap_opening_radius(r: np.ndarray, gap: np.ndarray, bracket: tuple[float, float]) -> float:
    """Contact radius from the opening gap ``g ~ (r - a)^(3/2)``: root of the line through ``g^(2/3)`` at the
    first two surface nodes beyond the last contact vertex (the first open vertex and the next P2 node)."""
    j = int(np.searchsorted(r, bracket[1] - 1e-12 * bracket[1]))
    (r1, r2), (g1, g2) = r[j : j + 2], np.maximum(gap[j : j + 2], 0.0) ** (2.0 / 3.0)
    if g2 <= g1:
        return 0.5 * (bracket[0] + bracket[1])
    return float(r1 - g1 * (r2 - r1) / (g2 - g1))


def solve_traction(
    E: float,
    nu: float,
    radius: float,
    load: float,
    cells_per_radius: int = 16,
    domain_radii: float = 20.0,
    mixed: bool | None = None,
) -> FemResult:
    """Hertz pressure of ``(E, nu, radius, load)`` applied as a prescribed surface traction (no contact).

    Tests the FE machinery alone against the closed-form displacements and stresses. Units as in
    :func:`solve_indentation`; ``approach`` is the computed surface displacement on the axis and
    ``contact_radius`` the loaded radius ``a``.
    """
    _check_inputs(E, nu, radius, load, cells_per_radius)
    timing: dict[str, float] = {}
    t_start = time.perf_counter()
    hz = HertzReference(E, nu, radius, load)
    t0 = time.perf_counter()
    gm = graded_mesh(hz.a, cells_per_radius, domain_radii)
    use_mixed = nu >= 0.49 if mixed is None else bool(mixed)
    disc = discretise(gm.mesh, gm.size, E, nu, use_mixed)
    xd = dirichlet_values(disc, load, E, nu)
    loaded = disc.top_facets[
        np.max(disc.mesh.p[0, disc.mesh.facets[:, disc.top_facets]], axis=0) <= hz.a * 1.0001
    ]
    fb = FacetBasis(disc.mesh, disc.basis.elem, facets=loaded, intorder=12)
    if disc.mixed:
        f = asm(LinearForm(lambda v, q, w: -hz.pressure(w.x[0]) * v[1] * w.x[0]), fb)
    else:
        f = asm(LinearForm(lambda v, w: -hz.pressure(w.x[0]) * v[1] * w.x[0]), fb)
    timing["assemble"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    I = disc.free
    u = xd.copy()
    u[I] = factorise(disc.K[I][:, I], spd=not disc.mixed).solve(f[I] - disc.K[I] @ xd)
    timing["factorise"] = time.perf_counter() - t0
    surface_r, surface_uz = _surface_uz(disc, u)
    t0 = time.perf_counter()
    fieldv = recover_stresses(disc, u, E, nu)
    prof = axis_profile(fieldv, depth=min(5.0 * hz.a, 0.5 * gm.size), spacing=gm.h0 / 16.0)
    timing["stress"] = time.perf_counter() - t0
    timing["total"] = time.perf_counter() - t_start
    r_nodes = disc.surface_vertices
    r_nodes = disc.mesh.p[0, r_nodes[disc.mesh.p[0, r_nodes] <= 1.5 * hz.a]]
    fl = FacetBasis(disc.mesh, ElementTriP1(), facets=loaded, intorder=12)
    force = 2.0 * np.pi * float(np.sum(asm(LinearForm(lambda v, w: hz.pressure(w.x[0]) * v * w.x[0]), fl)))
    return FemResult(
        max_pressure=hz.p0,
        contact_radius=hz.a,
        contact_radius_bracket=(hz.a, hz.a),
        approach=float(np.interp(0.0, surface_r, surface_uz)),
        force=force,
        max_reduced_stress=prof.max_value,
        depth_of_max=prof.max_depth,
        dofs=disc.dofs,
        iterations=0,
        residual=0.0,
        timing=timing,
        r_nodes=r_nodes,
        pressure=hz.pressure(r_nodes),
        surface_r=surface_r,
        surface_uz=surface_uz,
        axis_depth=prof.depth,
        axis_stress=prof.components["von_mises"],
        axis_components={k: v for k, v in prof.components.items() if k != "von_mises"},
        field=fieldv,
        params=_params(E, nu, radius, load, cells_per_radius, domain_radii, disc, gm, False),
    )


__all__ = ["ContactNotConverged", "FemResult", "solve_indentation", "solve_traction"]
