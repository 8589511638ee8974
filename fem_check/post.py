"""Stress recovery: element stresses projected (L2) onto continuous P2, sampled on lines.

Components are reported in cylindrical coordinates with depth ``z = -y`` downward, tension positive:
``rr``, ``tt`` (hoop), ``zz``, ``rz`` (``= -sigma_ry``), and ``von_mises``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from skfem import BilinearForm, CellBasis, ElementTriP2, LinearForm, asm

from .hertz_reference import von_mises
from .model import Discretisation, factorise, lame, strains

if TYPE_CHECKING:  # the extra arguments ``w`` of a form (position ``w.x``, fields by name)
    from skfem.assembly.form.form import FormExtraParams

COMPONENTS = ("rr", "tt", "zz", "rz")


@dataclass
class StressField:
    """Continuous P2 field on the ``triangle6`` nodes: ``points`` (2, N) in (r, y), ``cells`` (n, 6) in VTK
    order, ``displacement`` (2, N) = (u_r, u_y), ``stress`` dict of (N,) arrays (COMPONENTS + von_mises)."""

    points: np.ndarray
    cells: np.ndarray
    displacement: np.ndarray
    stress: dict[str, np.ndarray]
    probe_basis: CellBasis


#: Samples within this fraction of the largest von Mises sample enter the least-squares fit of the peak.
PEAK_FIT_FRACTION = 0.9
#: Degree of that fit (a quartic follows the asymmetric peak; a parabola is biased by the asymmetry).
PEAK_FIT_DEGREE = 4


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

    def sigma(w: FormExtraParams) -> dict[str, np.ndarray]:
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
    """Sample the axis ``r = 0`` from the surface to ``depth`` every ``spacing`` (length) and locate the
    von Mises maximum (value in stress units, depth in length).

    The maximum of the axis von Mises stress is flat, so its depth is ill-conditioned: the element-scale
    wiggles of the recovered (projected) stress move the largest *sample* by several per cent of the depth
    (4.4 % at 16 elements per radius). The maximum is therefore taken from a least-squares polynomial of
    degree :data:`PEAK_FIT_DEGREE` through all samples of the contiguous window where the von Mises stress
    is within :data:`PEAK_FIT_FRACTION` of its largest sample: this averages the wiggles and keeps the
    smooth peak (depth within 0.3 % of Huber's closed form from 8 elements per radius on).
    """
    n = int(np.ceil(depth / spacing)) + 1
    z = np.linspace(0.0, depth, n)
    comps = sample(field, np.zeros_like(z), z)
    vm = comps["von_mises"]
    k = int(np.argmax(vm))
    near = vm >= PEAK_FIT_FRACTION * vm[k]
    lo, hi = k, k
    while lo > 0 and near[lo - 1]:
        lo -= 1
    while hi < n - 1 and near[hi + 1]:
        hi += 1
    zmax, vmax = float(z[k]), float(vm[k])
    if hi - lo + 1 > 2 * PEAK_FIT_DEGREE:
        fit = np.polynomial.Polynomial.fit(z[lo : hi + 1], vm[lo : hi + 1], PEAK_FIT_DEGREE)
        roots = fit.deriv().roots()
        roots = roots[np.isreal(roots)].real
        roots = roots[(roots > z[lo]) & (roots < z[hi])]
        if len(roots):
            zmax = float(roots[np.argmax(fit(roots))])
            vmax = float(fit(zmax))
    return LineProfile(z, comps, float(vmax), float(zmax))
