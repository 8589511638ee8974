"""Stress recovery: element stresses projected (L2) onto continuous P2, sampled on lines.

Components are reported in cylindrical coordinates with depth ``z = -y`` downward, tension positive:
``rr``, ``tt`` (hoop), ``zz``, ``rz`` (``= -sigma_ry``), and ``von_mises``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from skfem import BilinearForm, ElementTriP2, LinearForm, asm

from .hertz_reference import von_mises
from .model import Discretisation, factorise, lame, strains

COMPONENTS = ("rr", "tt", "zz", "rz")


@dataclass
class StressField:
    """Continuous P2 field on the ``triangle6`` nodes: ``points`` (2, N) in (r, y), ``cells`` (n, 6) in VTK
    order, ``displacement`` (2, N) = (u_r, u_y), ``stress`` dict of (N,) arrays (COMPONENTS + von_mises)."""

    points: np.ndarray
    cells: np.ndarray
    displacement: np.ndarray
    stress: dict[str, np.ndarray]
    probe_basis: object


@dataclass
class LineProfile:
    """Stresses sampled along the axis: ``depth`` (length), ``components`` (stress), von Mises maximum."""

    depth: np.ndarray
    components: dict[str, np.ndarray]
    max_value: float
    max_depth: float


def recover_stresses(disc: Discretisation, x: np.ndarray, E: float, nu: float) -> StressField:
    """Project the element stresses of solution ``x`` onto continuous P2 (unweighted L2 projection)."""
    lam, mu = lame(E, nu)
    if disc.mixed:
        (uvec, ub), (pvec, pb) = disc.basis.split(x)
        extra = {"pi": pb.interpolate(pvec)}
    else:
        uvec, ub, extra = x, disc.basis, {}
    sb = ub.with_element(ElementTriP2())
    uf = ub.interpolate(uvec)

    def sigma(w):
        r = w.x[0]
        err, eyy, ett, gry = strains(w["uf"].grad, w["uf"][0], r)
        iso = w["pi"] if disc.mixed else lam * (err + eyy + ett)
        return {"rr": iso + 2 * mu * err, "tt": iso + 2 * mu * ett, "zz": iso + 2 * mu * eyy, "rz": -mu * gry}

    M = asm(BilinearForm(lambda u, v, w: u * v), sb).tocsc()
    lu = factorise(M, spd=True)
    stress = {}
    for name in COMPONENTS:
        rhs = asm(LinearForm(lambda v, w, name=name: sigma(w)[name] * v), sb, uf=uf, **extra)
        stress[name] = lu.solve(rhs)
    stress["von_mises"] = von_mises(*(stress[k] for k in COMPONENTS))
    if disc.degree == 2:
        disp = np.hstack([uvec[ub.nodal_dofs], uvec[ub.facet_dofs]])
    else:  # P1: vertex values, edge midpoints are averages (exact for a linear field)
        vert = uvec[ub.nodal_dofs]
        disp = np.hstack([vert, 0.5 * (vert[:, disc.mesh.facets[0]] + vert[:, disc.mesh.facets[1]])])
    return StressField(sb.doflocs, sb.element_dofs.T.copy(), disp, stress, sb)


def sample(field: StressField, r: np.ndarray, z: np.ndarray) -> dict[str, np.ndarray]:
    """Evaluate the projected stress components at points ``(r, z)`` (length, depth z >= 0)."""
    pts = np.vstack([np.asarray(r, dtype=float), -np.asarray(z, dtype=float)])
    probe = field.probe_basis.probes(pts).tocsr()
    out = {k: probe @ field.stress[k] for k in COMPONENTS}
    out["von_mises"] = von_mises(*(out[k] for k in COMPONENTS))
    return out


def axis_profile(field: StressField, depth: float, spacing: float) -> LineProfile:
    """Sample the axis ``r = 0`` from the surface to ``depth`` every ``spacing`` (length); locate the
    von Mises maximum by a parabola through the largest sample and its neighbours."""
    n = int(np.ceil(depth / spacing)) + 1
    z = np.linspace(0.0, depth, n)
    comps = sample(field, np.zeros_like(z), z)
    vm = comps["von_mises"]
    k = int(np.clip(np.argmax(vm), 1, n - 2))
    y0, y1, y2 = vm[k - 1 : k + 2]
    curv = y0 - 2 * y1 + y2
    shift = 0.5 * (y0 - y2) / curv if curv < 0 else 0.0
    shift = float(np.clip(shift, -1.0, 1.0))
    zmax = z[k] + shift * (z[1] - z[0])
    vmax = y1 - 0.25 * (y0 - y2) * shift
    return LineProfile(z, comps, float(vmax), float(zmax))
