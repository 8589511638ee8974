"""Graded triangular mesh of an axisymmetric layer ``[0, R_out] x [-t, 0]`` (meridian plane ``(r, y)``).

Free surface ``y = 0``, base ``y = -t`` (depth ``z = -y``). Built like :func:`fem_check.mesh.graded_mesh`:
a coarse tensor mesh of square cells refined by scikit-fem's red-green-blue bisection toward the contact.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from skfem import MeshTri

#: Coarse cells per thickness tried when matching the near-contact cell size to its target.
MAX_COARSE_ROWS = 8


@dataclass(frozen=True)
class LayerMesh:
    """A graded layer mesh: ``h0`` (length) is the leg of the uniform cells near the contact, ``size`` the
    outer radius ``R_out`` (length), ``thickness`` the layer thickness ``t`` (length)."""

    mesh: MeshTri
    h0: float
    size: float
    thickness: float
    refinements: int


def layer_mesh(
    a: float,
    thickness: float,
    cells_per_radius: int,
    cells_across: int = 8,
    extent: float = 8.0,
    uniform_radii: float = 1.25,
    growth: float = 0.2,
) -> LayerMesh:
    """Mesh of ``[0, R_out] x [-t, 0]`` with ``R_out >= extent * max(a, t)``, uniform near the contact.

    Parameters
    ----------
    a : expected contact radius (length); sets the scale of the uniform zone.
    thickness : layer thickness ``t`` (length).
    cells_per_radius : at least this many cells per ``a`` near the contact (``h0 <= a / cells_per_radius``).
    cells_across : at least this many cells across the thickness near the contact, ``h0 <= t / cells_across``.
    extent : outer radius in units of ``max(a, t)`` (the layer's response decays over a few ``t``).
    uniform_radii : cells with a vertex within this distance (in ``a``) of the axis top have size ``h0``.
    growth : linear growth rate of the target size with distance beyond the uniform zone (-); cells never
        exceed the coarse size ``t / m`` (``m`` coarse rows).

    ``h0 = t / (m 2^k)``: the coarse rows ``m <= MAX_COARSE_ROWS`` and the bisection depth ``k`` are chosen
    for the largest ``h0`` not above ``min(a / cells_per_radius, t / cells_across)``, so doubling
    ``cells_per_radius`` halves ``h0`` exactly (nested meshes) whenever the radius sets the size.
    """
    for name, value in (("a", a), ("thickness", thickness), ("extent", extent)):
        if not (value > 0 and np.isfinite(value)):
            raise ValueError(f"{name} must be positive and finite, got {value}")
    for name, n in (("cells_per_radius", cells_per_radius), ("cells_across", cells_across)):
        if int(n) != n or n < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {n}")
    if extent * max(a, thickness) <= 2.0 * uniform_radii * a:
        raise ValueError(
            f"extent * max(a, thickness) must exceed {2.0 * uniform_radii} a, got extent {extent}"
        )
    target = min(a / cells_per_radius, thickness / cells_across)
    options = []
    for m in range(1, MAX_COARSE_ROWS + 1):
        k = max(int(np.ceil(np.log2(thickness / (m * target)) - 1e-12)), 0)
        options.append((thickness / (m * 2.0**k), m))
    # the largest h0 not above the target; among equal sizes the fewest coarse rows (coarsest far field)
    h0, rows = max(options, key=lambda o: (round(o[0] / target, 12), -o[1]))
    coarse = thickness / rows
    n_cols = int(np.ceil(extent * max(a, thickness) / coarse - 1e-9))
    size = n_cols * coarse
    mesh = MeshTri.init_tensor(np.linspace(0.0, size, n_cols + 1), np.linspace(-thickness, 0.0, rows + 1))
    refinements = 0
    while True:
        pts = mesh.p[:, mesh.t]
        longest = np.max(np.linalg.norm(pts - np.roll(pts, 1, axis=1), axis=0), axis=0)
        dist = np.min(np.hypot(pts[0], pts[1]), axis=0)
        want = h0 + growth * np.clip(dist - uniform_radii * a, 0.0, None)
        marked = np.nonzero(longest > np.sqrt(2.0) * want * (1.0 + 1e-9))[0]
        if marked.size == 0:
            break
        mesh = mesh.refined(marked)
        refinements += 1
    return LayerMesh(mesh=mesh, h0=h0, size=size, thickness=thickness, refinements=refinements)
