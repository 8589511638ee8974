"""Candidate regions planned from the physics: rectangles of cells on one global lattice, sized from each
asperity's expected load share and the modulus the sliding speed engages, merged when contacts approach.

Frame and lattice: :mod:`bem.conventions` (cell ``(i, j)`` of the lattice is centred at ``(i h, j h)``).

The asperity system (:class:`AsperitySystem`): spheres (paraboloids) of radii ``R_i`` with centres
``(x_i, y_i)`` and apex heights ``z_i``; the rigid surface is their envelope, measured from the tallest apex:
``f(x, y) = min_i [d_i + ((x - x_i)^2 + (y - y_i)^2) / (2 R_i)]``, ``d_i = max(z) - z_i >= 0`` (the recess of
apex i), so the approach ``D`` counts from the first touch of the tallest apex. A cell belongs to the
asperity whose surface is lowest there, half to each of two equally low ones (:meth:`Plan.surface`).

Planning (:func:`plan_regions`), no contact solve:

1. **Expected load shares.** Each asperity as a Hertz contact at the approach the others leave it:
   ``a_i = sqrt(R_i (D - d_i - sum_j C_ij P_j)_+)``, ``P_i = (4/3) E*/(F(a_i) Phi(a_i)) a_i^3 / R_i``,
   with ``F`` the creep compliance the velocity engages (:func:`engaged_compliance`: ``F = c_eff`` at
   De -> 0, 1 at De -> inf), ``Phi`` a layer's compliance at the contact's scale
   (:func:`layer_compliance`; 1 for the half-space) and ``C_ij`` the deflection at asperity i per
   unit load at j (:func:`point_compliance`: the mean field of the others' contacts); ``D`` and the
   ``P_i`` from ``sum P_i = P`` by Newton's method
   (:func:`expected_contacts`; independent contacts, ``C = 0``, beyond :data:`MEAN_FIELD_MAX`
   asperities). In a dense field every contact also sinks under all the others' loads: on the
   1000-asperity field of benchmarks/bench_field.py the independent contacts give an approach of 0.048,
   the mean field 0.13528, the solve 0.13529.
2. **Cell size** ``h = 2 a_ref / cells``, ``a_ref`` the mean expected contact radius of the asperities
   expected to touch (for one asperity: the Hertz radius of ``P`` at the engaged modulus; at velocity 0
   the long-term one).
3. **Regions.** A square of half-width ``max(REGION_HALF_WIDTH a_i, a_i + REGION_MARGIN_CELLS h)`` (at
   least ``MIN_HALF_CELLS`` cells) per touching asperity; a small square for one that may touch
   (``d_i < RECESS_MARGIN D``); none for lower ones (the solver checks after the solve that their apex
   gap is open, :attr:`Plan.unplanned`).
4. **Merging.** Regions whose boxes overlap are replaced by their bounding box (repeated to a fixed
   point), which then belongs to all its asperities: contacts that approach or join are solved as one
   contact, exactly like an isolated one. The solver grows a region on a side its contact reaches, and
   merges again.

Refused (``ValueError`` naming the parameter) only where the model breaks: an expected contact radius
reaching its sphere radius even with the instantaneous modulus, or more than :data:`MAX_CELLS` candidate
cells (memory/time guard, O(cells) memory).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from bem.material.viscoelastic import Material
from bem.reference.hertz import Hertz

#: Initial half-width of a candidate region, in expected contact radii of its asperity.
REGION_HALF_WIDTH = 1.3
#: ... and at least this many cells beyond it: the solved contact of a small one reaches up to 1.3 cells
#: beyond its expected radius (the discrete edge; benchmarks/bench_field.py's field, n = 1000), which
#: REGION_HALF_WIDTH alone does not cover below 4 cells of radius.
REGION_MARGIN_CELLS = 2.0
#: Smallest initial half-width of a region, in cells.
MIN_HALF_CELLS = 2
#: Factor by which a region side grows when the contact reaches it.
REGION_GROWTH = 1.5
#: An asperity whose recess is below RECESS_MARGIN times the expected approach gets a (small) region.
RECESS_MARGIN = 2.0
#: Largest number of candidate cells a plan may have (memory/time guard, checked before any work).
MAX_CELLS = 4_000_000
#: Bisection steps for the expected approach (relative precision 2^-BISECTION).
BISECTION = 60
#: The expected contacts are coupled through point loads (mean field, :func:`expected_contacts`) for 2 to
#: this many asperities (dense (n + 1)^2 Newton systems, 2-5 iterations: 0.15-0.3 s at n = 1000); beyond,
#: independent contacts.
MEAN_FIELD_MAX = 2000
#: Newton iterations, tolerance (largest imbalance of an asperity, in mean loads per asperity) and relative
#: finite-difference step of the local Hertz stiffness.
MEAN_FIELD_ITERATIONS = 30
MEAN_FIELD_TOL = 1e-9
MEAN_FIELD_STEP = 1e-7


def engaged_compliance(material: Material, velocity: float, a: np.ndarray | float) -> np.ndarray:
    """Compliance factor ``F = 1 + sum_j kappa_j / (1 + De_j)``, ``De_j = V lambda_j / a``: the modulus
    ``E / F`` that sliding at ``V`` (length/time) engages under a contact of radius ``a`` (length).

    ``F = c_eff`` (long-term) for ``V = 0``, 1 (instantaneous) for ``V -> inf``. An interpolation in the
    Deborah number used only to size the plan: the Hertz radius at ``E / F`` lies 0-75 % above the solved
    equivalent radius ``sqrt(A/pi)`` for one term with c = 5-1000 and De = 0.3-30 (measured; the solved
    contact is asymmetric and longer than that), which is what a candidate region needs.
    """
    a = np.asarray(a, dtype=float)
    if material.is_elastic:
        return np.ones_like(a)
    if velocity == 0.0:
        return np.full_like(a, material.c_eff)
    if not np.isfinite(velocity):
        return np.ones_like(a)
    with np.errstate(divide="ignore"):
        de = velocity * material.lam / a[..., None]
    return 1.0 + np.sum(material.kappa / (1.0 + de), axis=-1)


@dataclass(frozen=True)
class AsperitySystem:
    """Spheres: ``centres`` (n, 2), ``radii`` (n,) (length), ``recess`` (n,) = tallest apex height minus this
    apex height (length, >= 0)."""

    centres: np.ndarray
    radii: np.ndarray
    recess: np.ndarray

    @classmethod
    def build(cls, centres: np.ndarray, radius: float | np.ndarray,
              heights: np.ndarray | None = None) -> AsperitySystem:
        """From centres (n, 2), one radius or n radii, and n apex heights (default all equal); checked."""
        centres = np.atleast_2d(np.asarray(centres, dtype=float))
        if centres.ndim != 2 or centres.shape[1] != 2 or len(centres) == 0:
            raise ValueError(f"centres: shape {centres.shape} given, (n, 2) with n >= 1 required")
        if not np.all(np.isfinite(centres)):
            raise ValueError("centres: must be finite")
        n = len(centres)
        radii = np.broadcast_to(np.asarray(radius, dtype=float), (n,)).copy() if np.ndim(radius) == 0 \
            else np.asarray(radius, dtype=float)
        if radii.shape != (n,):
            raise ValueError(f"radius: {radii.shape[0]} radii given for {n} asperities")
        if not np.all((radii > 0) & np.isfinite(radii)):
            raise ValueError(f"radius = {radius!r}: every radius must be finite and > 0")
        z = np.zeros(n) if heights is None else np.asarray(heights, dtype=float)
        if z.shape != (n,):
            raise ValueError(f"heights: {z.size} heights given for {n} asperities")
        if not np.all(np.isfinite(z)):
            raise ValueError(f"heights = {heights!r}: must be finite")
        return cls(centres=centres, radii=radii, recess=z.max() - z)

    @property
    def n(self) -> int:
        return len(self.centres)


@dataclass(frozen=True)
class Region:
    """Lattice cells ``i0 <= i < i0 + nx``, ``j0 <= j < j0 + ny``, candidate cells of the asperities
    ``members`` (several when their contacts approach or merge)."""

    members: tuple[int, ...]
    i0: int
    j0: int
    nx: int
    ny: int

    @property
    def size(self) -> int:
        return self.nx * self.ny

    def x(self, h: float) -> np.ndarray:
        """Cell-centre x coordinates (length)."""
        return (self.i0 + np.arange(self.nx)) * h

    def y(self, h: float) -> np.ndarray:
        """Cell-centre y coordinates (length)."""
        return (self.j0 + np.arange(self.ny)) * h

    def grown(self, sides: tuple[bool, bool, bool, bool]) -> Region:
        """A copy grown by :data:`REGION_GROWTH` on the flagged sides (-x, +x, -y, +y)."""
        gx = max(2, int(np.ceil((REGION_GROWTH - 1.0) * self.nx / 2)))
        gy = max(2, int(np.ceil((REGION_GROWTH - 1.0) * self.ny / 2)))
        lo_i = self.i0 - gx * sides[0]
        hi_i = self.i0 + self.nx + gx * sides[1]
        lo_j = self.j0 - gy * sides[2]
        hi_j = self.j0 + self.ny + gy * sides[3]
        return replace(self, i0=lo_i, j0=lo_j, nx=hi_i - lo_i, ny=hi_j - lo_j)

    def contains(self, other: Region) -> bool:
        return (self.i0 <= other.i0 and other.i0 + other.nx <= self.i0 + self.nx
                and self.j0 <= other.j0 and other.j0 + other.ny <= self.j0 + self.ny)


def index_bounds(group: np.ndarray, count: int, I: np.ndarray, J: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Lowest and highest lattice indices ``(i_lo, j_lo, i_hi, j_hi)`` of the cells ``(I, J)`` of each of
    ``count`` groups (``group`` per cell); a group without cells gets the int64 extremes."""
    big = np.iinfo(np.int64).max
    i_lo, j_lo = np.full(count, big), np.full(count, big)
    i_hi, j_hi = np.full(count, -big), np.full(count, -big)
    np.minimum.at(i_lo, group, I)
    np.minimum.at(j_lo, group, J)
    np.maximum.at(i_hi, group, I)
    np.maximum.at(j_hi, group, J)
    return i_lo, j_lo, i_hi, j_hi


def _overlapping_pairs(b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs of overlapping boxes ``b`` (m, 4) = ``(i0, i1, j0, j1)`` (half-open cell ranges), by a
    sweep along x: sorted by ``i0``, the candidates of box k are the boxes starting before ``i1_k`` (a
    searchsorted range), filtered by the y overlap. O(m log m + candidate pairs), no m x m array."""
    m = len(b)
    order = np.argsort(b[:, 0], kind="stable")
    bs = b[order]
    hi = np.searchsorted(bs[:, 0], bs[:, 1], side="left")
    counts = np.maximum(hi - np.arange(m) - 1, 0)
    first = np.repeat(np.arange(m), counts)
    start = np.cumsum(counts) - counts
    second = first + 1 + (np.arange(int(counts.sum())) - start[first])
    keep = (bs[second, 2] < bs[first, 3]) & (bs[first, 2] < bs[second, 3])
    return order[first[keep]], order[second[keep]]


def merge_overlapping(regions: list[Region] | tuple[Region, ...]) -> tuple[Region, ...]:
    """Replace every group of overlapping regions by its bounding box (members united), repeated until no
    two regions overlap. Vectorised over pairs; regions are returned sorted by their first member."""
    regs = list(regions)
    while len(regs) > 1:
        b = np.array([(r.i0, r.i0 + r.nx, r.j0, r.j0 + r.ny) for r in regs])
        a_idx, b_idx = _overlapping_pairs(b)
        if len(a_idx) == 0:
            break
        m = len(regs)
        graph = coo_matrix((np.ones(len(a_idx)), (a_idx, b_idx)), shape=(m, m))
        k, label = connected_components(graph, directed=False)
        out = []
        for c in range(k):
            idx = np.flatnonzero(label == c)
            if len(idx) == 1:
                out.append(regs[idx[0]])
                continue
            bb = b[idx]
            i0, i1, j0, j1 = bb[:, 0].min(), bb[:, 1].max(), bb[:, 2].min(), bb[:, 3].max()
            members = tuple(sorted({mm for q in idx for mm in regs[q].members}))
            out.append(Region(members, int(i0), int(j0), int(i1 - i0), int(j1 - j0)))
        regs = out
    return tuple(sorted(regs, key=lambda r: r.members[0]))


@dataclass(frozen=True)
class Plan:
    """Cell size ``h`` (length), regions, the asperity system, the expected shares and the Hertz references.

    ``shares`` (force), ``expected_radius`` (length) and ``expected_approach`` (length) are the estimates of
    step 1 (``instantaneous_approach`` the same at the instantaneous modulus); :attr:`start_approach` the
    local approach of each asperity's first active set; ``a_ref`` the radius ``h``
    was sized from; :attr:`unplanned` the asperities without a region.
    ``hertz_long`` / ``hertz_instantaneous``: Hertz for the mean load per asperity on the mean radius.
    """

    h: float
    regions: tuple[Region, ...]
    system: AsperitySystem
    shares: np.ndarray
    expected_radius: np.ndarray
    expected_approach: float
    instantaneous_approach: float
    a_ref: float
    hertz_long: Hertz
    hertz_instantaneous: Hertz

    @property
    def cells(self) -> int:
        return sum(r.size for r in self.regions)

    @property
    def start_approach(self) -> np.ndarray:
        """Expected local approach ``a_i^2 / R_i`` (length) of each asperity: its Hertz contact's, at the
        modulus the sliding engages and under the others' loads; 0 for one expected not to touch."""
        return self.expected_radius**2 / self.system.radii

    @property
    def unplanned(self) -> np.ndarray:
        """Indices of the asperities that are members of no region."""
        have = np.zeros(self.system.n, dtype=bool)
        for r in self.regions:
            have[list(r.members)] = True
        return np.flatnonzero(~have)

    def with_regions(self, regions: list[Region] | tuple[Region, ...]) -> Plan:
        """The same plan with other regions (merged where they overlap; checked against the budget)."""
        plan = replace(self, regions=merge_overlapping(regions))
        _check_budget(plan)
        return plan

    def surface(self, region: Region) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Envelope height ``f`` (length, 0 at the tallest apex) at the cell centres of ``region``, the index
        of the asperity whose surface is lowest there (``owner``) and, where two surfaces are equally low
        (a cell centre on the ridge between them, relative tolerance 1e-12), the second one (``tie``, else
        -1); all of shape (nx, ny).

        Only asperities whose surface can be lowest somewhere in the region are evaluated (a bound on each
        sphere's lowest point over the region box against the members' highest), so this is exact and
        O(cells) for a field.
        """
        s, h = self.system, self.h
        x0, x1 = region.i0 * h, (region.i0 + region.nx - 1) * h
        y0, y1 = region.j0 * h, (region.j0 + region.ny - 1) * h
        cx, cy = s.centres[:, 0], s.centres[:, 1]
        dx = np.maximum(np.maximum(x0 - cx, cx - x1), 0.0)
        dy = np.maximum(np.maximum(y0 - cy, cy - y1), 0.0)
        low = s.recess + (dx**2 + dy**2) / (2.0 * s.radii)
        m = np.array(region.members)
        fx = np.maximum(np.abs(x0 - cx[m]), np.abs(x1 - cx[m]))
        fy = np.maximum(np.abs(y0 - cy[m]), np.abs(y1 - cy[m]))
        high = float(np.min(s.recess[m] + (fx**2 + fy**2) / (2.0 * s.radii[m])))
        cand = np.flatnonzero(low <= high)
        x, y = region.x(h), region.y(h)
        f = np.full((region.nx, region.ny), np.inf)
        owner = np.zeros((region.nx, region.ny), dtype=np.int64)
        tie = -np.ones((region.nx, region.ny), dtype=np.int64)
        scale = 1e-12 * max(float(high), h * h / float(s.radii.min()))
        for q in cand:
            fq = s.recess[q] + ((x[:, None] - cx[q]) ** 2 + (y[None, :] - cy[q]) ** 2) / (2.0 * s.radii[q])
            same = np.abs(fq - f) <= scale
            tie[same] = q
            lower = (fq < f) & ~same
            f[lower] = fq[lower]
            owner[lower] = q
            tie[lower] = -1
        return f, owner, tie


def _align(h: float, centres: np.ndarray) -> float:
    """Shrink ``h`` (by less than one cell in the smallest centre coordinate) so that every asperity
    centre sits on a cell centre when the centres are commensurate (rows at a spacing, centred on the
    lattice origin, :func:`lattice_origin`):
    the discretisation then has the layout's symmetry. Otherwise ``h`` is returned unchanged."""
    coords = np.abs(centres.ravel())
    coords = coords[coords > 1e-12 * max(1.0, coords.max(initial=0.0))]
    if len(coords) == 0:
        return h
    d = float(coords.min())
    h_new = d / np.ceil(d / h)
    ratio = coords / h_new
    return h_new if np.allclose(ratio, np.rint(ratio), rtol=0.0, atol=1e-9) else h


def lattice_origin(centres: np.ndarray) -> np.ndarray:
    """The point (length, shape (2,)) the cell lattice is anchored at: the mean of the asperity centres.

    The lattice moves with the scene, so a scene moved by any (dx, dy) is the same discrete problem (its
    cell size and cells included) and a relabelled or mirrored one too; a layout centred on 0 keeps the
    origin. Centres that are not a finite (n, 2) array give 0 (:meth:`AsperitySystem.build` refuses them).
    """
    c = np.asarray(centres, dtype=float)
    if c.ndim != 2 or c.shape[1:] != (2,) or len(c) == 0 or not np.all(np.isfinite(c)):
        return np.zeros(2)
    return c.mean(axis=0)


def point_compliance(material: Material, velocity: float, r: np.ndarray) -> np.ndarray:
    """Displacement per unit force (length/force) at distance ``r`` (length) from a point load,
    ``F(r) / (pi E* r)``, with the compliance factor the sliding engages at that distance
    (:func:`engaged_compliance`): how one contact, seen from another, deflects the surface there
    (isotropic: the wake's direction is left out)."""
    r = np.asarray(r, dtype=float)
    return engaged_compliance(material, velocity, r) / (np.pi * material.E_star * r)


def _hertz_loads(material: Material, velocity: float, system: AsperitySystem, delta: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Loads (force) and radii (length) of Hertz contacts at the local approaches ``delta`` (length; none
    where it is not positive) and the modulus the sliding engages under each."""
    R = system.radii
    a = np.sqrt(R * np.clip(delta, 0.0, None))
    return 4.0 / 3.0 * material.E_star / (engaged_compliance(material, velocity, a)
                                          * layer_compliance(material, a)) * a**3 / R, a


def layer_compliance(material: Material, a: np.ndarray) -> np.ndarray:
    """The layer's factor ``Phi(t/a)`` (dimensionless, 1 for the half-space) of a Hertz contact of radius
    ``a`` (length): its modulus is ``E*/Phi`` (:func:`bem.layer.estimate.layer_hertz_factors`). The layer is
    stiffer at the contact's scale, so its contact is smaller than the half-space's (0.91 a at t = a,
    nu = 0.45, bonded): on the same lattice the start from the half-space estimate took 2-9 operator
    products more (tests/bem/test_layer_estimate.py)."""
    a = np.asarray(a, dtype=float)
    if material.thickness is None:
        return np.ones_like(a)
    from bem.layer.estimate import layer_hertz_factors  # here: the half-space path loads no layer code

    out = np.ones_like(a)
    on = a > 0.0
    out[on] = layer_hertz_factors(material.thickness / a[on], material.nu, material.base)[0]
    return out


def _independent_contacts(material: Material, velocity: float, system: AsperitySystem, load: float,
                          background: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Independent Hertz contacts at the common approach ``D`` less each apex's recess and ``background``
    (length, the deflection the others cause there), ``D`` by bisection for ``sum P_i = load``."""
    lowest = system.recess + background
    first = int(np.argmin(lowest))
    hi = float(lowest[first] + Hertz(load, system.radii[first], material.E_star_long).approach)
    lo = 0.0
    for _ in range(BISECTION):
        mid = 0.5 * (lo + hi)
        if _hertz_loads(material, velocity, system, mid - lowest)[0].sum() < load:
            lo = mid
        else:
            hi = mid
    P, a = _hertz_loads(material, velocity, system, hi - lowest)
    return P * (load / P.sum()), a, hi


def expected_contacts(material: Material, velocity: float, system: AsperitySystem,
                      load: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Step 1 of the plan: expected loads ``P_i`` (force), contact radii ``a_i`` (length) and the common
    approach ``D`` (length) with ``sum P_i = load`` (module docstring): Hertz contacts at the engaged
    modulus, each at the approach ``D - d_i - sum_j C_ij P_j`` that the others' loads leave it (point
    loads, :func:`point_compliance`), solved by Newton's method from the independent contacts; for one
    asperity, more than :data:`MEAN_FIELD_MAX`, or a Newton iteration that does not converge, the
    independent contacts (``C = 0``).

    Kept for the last few systems (read-only arrays): a run plans its scene several times (validation,
    resource check, derived keys, the solve), and the Newton solve costs 0.15-0.3 s at n = 1000."""
    s = system
    return _expected_contacts(material, float(velocity), float(load), s.centres.tobytes(), s.radii.tobytes(),
                              s.recess.tobytes())


@functools.lru_cache(maxsize=8)
def _expected_contacts(material: Material, velocity: float, load: float, centres: bytes, radii: bytes,
                       recess: bytes) -> tuple[np.ndarray, np.ndarray, float]:
    system = AsperitySystem(np.frombuffer(centres).reshape(-1, 2), np.frombuffer(radii),
                            np.frombuffer(recess))
    P, a, D = _mean_field(material, velocity, system, load)
    P.setflags(write=False)
    a.setflags(write=False)
    return P, a, D


def clear_cache() -> None:
    """Drop the expected contacts kept by :func:`expected_contacts` (for timing)."""
    _expected_contacts.cache_clear()


def _mean_field(material: Material, velocity: float, system: AsperitySystem,
                load: float) -> tuple[np.ndarray, np.ndarray, float]:
    """:func:`expected_contacts`, computed."""
    n = system.n
    independent = _independent_contacts(material, velocity, system, load, np.zeros(n))
    if n < 2 or n > MEAN_FIELD_MAX:
        return independent
    c = system.centres
    r = np.hypot(c[:, None, 0] - c[None, :, 0], c[:, None, 1] - c[None, :, 1])
    np.fill_diagonal(r, np.inf)
    C = point_compliance(material, velocity, r)
    unit = load / n

    def residual(P: np.ndarray, D: float) -> np.ndarray:  # per asperity and the total, in mean loads
        own = _hertz_loads(material, velocity, system, D - system.recess - C @ P)[0]
        return np.concatenate([P - own, [P.sum() - load]]) / unit

    P = independent[0]
    D = _independent_contacts(material, velocity, system, load, C @ P)[2]  # under the others' loads
    res = residual(P, D)
    for _ in range(MEAN_FIELD_ITERATIONS):
        delta = D - system.recess - C @ P
        if float(np.abs(res).max()) <= MEAN_FIELD_TOL:
            return P, _hertz_loads(material, velocity, system, delta)[1], D
        step = MEAN_FIELD_STEP * max(float(np.abs(delta).max()), 1e-300)
        slope = (_hertz_loads(material, velocity, system, delta + step)[0]
                 - _hertz_loads(material, velocity, system, delta)[0]) / step  # dP_i / d delta_i
        J = np.empty((n + 1, n + 1))
        J[:n, :n] = slope[:, None] * C
        J[np.diag_indices(n)] = 1.0
        J[:n, n] = -slope
        J[n, :n], J[n, n] = 1.0, 0.0
        try:
            dx = np.linalg.solve(J, -res * unit)
        except np.linalg.LinAlgError:
            break
        # backtracking on the 2-norm of the residual (on its largest entry Newton stalled: the viscoelastic
        # field of benchmarks/bench_field.py, n = 1000, whose low asperities leave and join the contact)
        norm, t = float(np.linalg.norm(res)), 1.0
        while t >= 1e-3:
            P_t, D_t = np.clip(P + t * dx[:n], 0.0, None), D + t * dx[n]
            res_t = residual(P_t, D_t)
            if float(np.linalg.norm(res_t)) < norm:
                break
            t *= 0.5
        else:
            break
        P, D, res = P_t, D_t, res_t
    return independent


def _check_budget(plan: Plan) -> None:
    if plan.cells > MAX_CELLS:
        raise ValueError(f"cells: the plan needs {plan.cells} candidate cells, at most {MAX_CELLS} "
                         "(memory/time guard): lower the resolution")


def plan_regions(
    material: Material,
    radius: float | np.ndarray,
    centres: np.ndarray,
    load: float,
    cells: float = 48,
    half_width: float | None = None,
    velocity: float = 0.0,
    heights: np.ndarray | None = None,
) -> Plan:
    """Plan the lattice and the candidate regions (module docstring, steps 1-4). Cheap: no solve.

    ``radius``: one sphere radius or one per asperity (length); ``centres`` (n, 2) (length); ``load`` total
    force; ``cells``: cells across the mean expected contact diameter (sets ``h``, then shrunk slightly so
    that commensurate centres sit on cell centres); ``half_width`` (length) overrides the initial square
    half-width of every touching asperity's region; ``velocity`` (length/time) selects the engaged modulus
    (0 = long-term); ``heights``: apex heights (length, default all equal). Raises ``ValueError`` naming the
    parameter when the plan exceeds :data:`MAX_CELLS` or an expected contact reaches its sphere radius even
    with the instantaneous modulus.
    """
    system = AsperitySystem.build(centres, radius, heights)
    if not (load > 0 and np.isfinite(load)):
        raise ValueError(f"load = {load!r}: must be finite and > 0")
    if not (np.isfinite(cells) and cells >= 4):
        raise ValueError(f"cells = {cells!r}: must be >= 4")
    if not (velocity >= 0):
        raise ValueError(f"velocity = {velocity!r}: must be >= 0")
    if half_width is not None and not (half_width > 0 and np.isfinite(half_width)):
        raise ValueError(f"half_width = {half_width!r}: must be finite and > 0")
    n = system.n
    inst = replace(material, terms=())  # the instantaneous modulus, on the same layer if any
    _, a_inst, D_inst = expected_contacts(inst, 0.0, system, load)
    bad = np.flatnonzero(a_inst >= system.radii)
    if len(bad):
        j = int(bad[np.argmax(a_inst[bad] / system.radii[bad])])
        raise ValueError(
            f"load = {load:.6g}: asperity {j} (radius {system.radii[j]:.4g}) would have a contact radius "
            f"of at least {a_inst[j]:.4g} even with the instantaneous modulus; the sphere model needs a "
            "contact radius below the sphere radius (lower the load)")
    shares, a_exp, D = expected_contacts(material, velocity, system, load)
    touching = shares > 0
    a_ref = float(a_exp[touching].mean())
    h = _align(2.0 * a_ref / cells, system.centres)
    regions = []
    for k in np.flatnonzero(touching | (system.recess < RECESS_MARGIN * D)):
        cx, cy = system.centres[k]
        if touching[k]:
            hw = max(REGION_HALF_WIDTH * a_exp[k], a_exp[k] + REGION_MARGIN_CELLS * h) if half_width is None \
                else float(half_width)
        else:
            hw = 0.0
        hw = max(hw, MIN_HALF_CELLS * h)
        i_lo, i_hi = int(np.ceil((cx - hw) / h)), int(np.floor((cx + hw) / h)) + 1
        j_lo, j_hi = int(np.ceil((cy - hw) / h)), int(np.floor((cy + hw) / h)) + 1
        regions.append(Region((int(k),), i_lo, j_lo, i_hi - i_lo, j_hi - j_lo))
    mean_r = float(system.radii.mean())
    plan = Plan(
        h=h, regions=(), system=system, shares=shares, expected_radius=a_exp, expected_approach=D,
        instantaneous_approach=D_inst, a_ref=a_ref,
        hertz_long=Hertz(load / n, mean_r, material.E_star_long),
        hertz_instantaneous=Hertz(load / n, mean_r, material.E_star),
    )
    return plan.with_regions(regions)


def small_region(plan: Plan, k: int) -> Region:
    """The smallest region (half-width :data:`MIN_HALF_CELLS` cells) around the apex of asperity ``k``."""
    cx, cy = plan.system.centres[k]
    hw = MIN_HALF_CELLS * plan.h
    i_lo, i_hi = int(np.ceil((cx - hw) / plan.h)), int(np.floor((cx + hw) / plan.h)) + 1
    j_lo, j_hi = int(np.ceil((cy - hw) / plan.h)), int(np.floor((cy + hw) / plan.h)) + 1
    return Region((int(k),), i_lo, j_lo, i_hi - i_lo, j_hi - j_lo)
