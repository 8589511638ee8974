"""Graded triangular mesh of the truncated axisymmetric half-space, built by scikit-fem's own refinement.

Meridian plane coordinates ``(r, y)``: ``r >= 0`` radial, ``y <= 0`` with the free surface at ``y = 0``
(depth ``z = -y``). The domain is the square ``[0, L] x [-L, 0]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from skfem import MeshTri


@dataclass(frozen=True)
class GradedMesh:
    """A graded mesh and its sizing: ``h0`` (length) is the leg of the uniform cells near the contact."""

    mesh: MeshTri
    h0: float
    size: float
    refinements: int


def graded_mesh(
    a: float,
    cells_per_radius: int,
    domain_radii: float = 20.0,
    uniform_radii: float = 1.25,
    growth: float = 0.2,
) -> GradedMesh:
    """Mesh of ``[0, L] x [-L, 0]`` with ``L >= domain_radii * a``, uniform near the origin, growing away.

    Parameters
    ----------
    a : expected contact radius (length); sets the scale.
    cells_per_radius : cells (legs of the right-angled uniform triangles) per contact radius, ``h0 = a / n``.
    domain_radii : truncation size in contact radii; ``L`` is rounded up to a whole number of coarse cells.
    uniform_radii : cells with a vertex within this distance (in ``a``) of the origin have size ``h0``.
    growth : linear growth rate of the target cell size with distance beyond the uniform zone (-).

    The coarse tensor mesh (cells ``h0 * 2^k``) is bisected (red-green-blue, ``MeshTri.refined(marked)``)
    until every cell's longest edge is at most ``sqrt(2)`` times its target size; the uniform zone
    therefore consists of exactly ``h0``-cells and surface vertices sit at multiples of ``h0``.
    """
    if cells_per_radius < 1:
        raise ValueError(f"cells_per_radius must be >= 1, got {cells_per_radius}")
    if domain_radii <= 2.0 * uniform_radii:
        raise ValueError(f"domain_radii must exceed {2.0 * uniform_radii}, got {domain_radii}")
    h0 = a / cells_per_radius
    k = max(int(np.floor(np.log2(domain_radii * a / (4.0 * h0)))), 0)
    coarse = h0 * 2.0**k
    n_coarse = int(np.ceil(domain_radii * a / coarse - 1e-9))
    size = n_coarse * coarse
    x = np.linspace(0.0, size, n_coarse + 1)
    mesh = MeshTri.init_tensor(x, x - size)
    refinements = 0
    while True:
        pts = mesh.p[:, mesh.t]
        longest = np.max(np.linalg.norm(pts - np.roll(pts, 1, axis=1), axis=0), axis=0)
        dist = np.min(np.hypot(pts[0], pts[1]), axis=0)
        target = h0 + growth * np.clip(dist - uniform_radii * a, 0.0, None)
        marked = np.nonzero(longest > np.sqrt(2.0) * target * (1.0 + 1e-9))[0]
        if marked.size == 0:
            break
        mesh = mesh.refined(marked)
        refinements += 1
    return GradedMesh(mesh=mesh, h0=h0, size=size, refinements=refinements)
