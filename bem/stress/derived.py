"""Derived stress quantities: von Mises (reduced) stress, principal stresses, the reduced-stress profile
``max_x sigma_p(x, 0, z)`` (physics.md §5-6), its depth grid, and the surface tension at the contact edges.

Components are ordered ``(xx, yy, zz, xy, yz, zx)``, tension positive, depth ``z >= 0``
(:mod:`bem.conventions`).
Stresses are in the unit of the pressure; the pipeline divides by ``E_long`` for ``sigma~_p`` (physics.md §2).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bem.grid import PressurePatch
from bem.stress.evaluate import LineEngine, _check_nu, merge_patches, stress_on_plane

#: Defaults of :func:`default_depths`: depth range and point count, and the grading length, in units of
#: the contact radius (the far field decays like ``(a/z)^2``: 1 % of the peak-ish value at 10 a).
DEFAULT_DEPTH_RADII = 10.0
DEFAULT_POINTS = 200
GRADING_RADII = 0.25
#: Pressure rows equal to their mirrors about y = 0 to within this fraction of max |p| count as symmetric
#: for the profile: tau_xy and tau_yz on the line (linear in the antisymmetric part, <~ 1e-11 p) are dropped,
#: which changes von Mises by their square (~1e-22 p); solver and quadrature pressures are symmetric only
#: to rounding.
PROFILE_SYM_RTOL = 1e-12
#: Relative depth tolerance of :func:`refine_profile_peak` (Brent's ``xtol``): far below any discretisation
#: error of the pressure, above the ~1e-8 at which a flat maximum stops being resolvable in double precision.
PEAK_XTOL = 1e-6


def von_mises(s: np.ndarray) -> np.ndarray:
    """Von Mises (reduced) stress ``(...)`` of stresses ``(..., 6)`` (same unit), without eigenvalues."""
    s = np.asarray(s, dtype=float)
    xx, yy, zz, xy, yz, zx = np.moveaxis(s, -1, 0)
    return np.sqrt(0.5 * ((xx - yy) ** 2 + (yy - zz) ** 2 + (zz - xx) ** 2) + 3.0 * (xy**2 + yz**2 + zx**2))


def principal_stresses(s: np.ndarray) -> np.ndarray:
    """Principal stresses ``(..., 3)`` sorted descending (same unit as the stresses ``(..., 6)``)."""
    s = np.asarray(s, dtype=float)
    t = np.empty(s.shape[:-1] + (3, 3))
    t[..., 0, 0], t[..., 1, 1], t[..., 2, 2] = s[..., 0], s[..., 1], s[..., 2]
    t[..., 0, 1] = t[..., 1, 0] = s[..., 3]
    t[..., 1, 2] = t[..., 2, 1] = s[..., 4]
    t[..., 2, 0] = t[..., 0, 2] = s[..., 5]
    return np.linalg.eigvalsh(t)[..., ::-1]


@dataclass(frozen=True)
class ReducedStressProfile:
    """``sigma_max[k] = max_x sigma_p(x, y, depth[k])`` on the track ``y`` (unit of the pressure, not
    normalised by E_long) and the ``x_of_max[k]`` (length) where it is attained, at the depths ``depth``
    (length)."""

    depth: np.ndarray
    sigma_max: np.ndarray
    x_of_max: np.ndarray

    @property
    def _k(self) -> int:
        return int(np.argmax(self.sigma_max))

    @property
    def peak_stress(self) -> float:
        """Global maximum of the profile over the sampled depths (summary key ``max_reduced_stress``)."""
        return float(self.sigma_max[self._k])

    @property
    def peak_depth(self) -> float:
        """Depth of the global maximum (summary key ``depth_of_max``), a sampled depth."""
        return float(self.depth[self._k])

    @property
    def peak_x(self) -> float:
        """``x`` of the global maximum (summary key ``x_of_max``)."""
        return float(self.x_of_max[self._k])


def default_depths(contact_radius: float, depth: float | None = None,
                   points: int | None = None) -> np.ndarray:
    """Depths (length) for the reduced-stress profile, from ``0`` to ``depth`` (default
    ``DEFAULT_DEPTH_RADII = 10`` contact radii; pass at least the damage window W), ``points`` values
    (default 200), graded toward the surface: ``z = l sinh(s asinh(depth/l))``, ``s`` uniform in [0, 1],
    ``l = GRADING_RADII a = a/4``, so the spacing is about ``l asinh(depth/l)/points`` near the surface
    (0.005 a with the defaults) and grows in proportion to ``z`` below ``l``.
    """
    if not (np.isfinite(contact_radius) and contact_radius > 0.0):
        raise ValueError(f"contact_radius = {contact_radius!r}: must be > 0")
    depth = DEFAULT_DEPTH_RADII * contact_radius if depth is None else float(depth)
    points = DEFAULT_POINTS if points is None else int(points)
    if not (np.isfinite(depth) and depth > 0.0):
        raise ValueError(f"depth = {depth!r}: must be > 0")
    if points < 2:
        raise ValueError(f"points = {points!r}: must be >= 2")
    ell = GRADING_RADII * contact_radius
    z = ell * np.sinh(np.linspace(0.0, 1.0, points) * np.arcsinh(depth / ell))
    z[-1] = depth
    return z


def reduced_stress_profile(patches: Sequence[PressurePatch] | PressurePatch, nu: float,
                           depths: np.ndarray, y: float = 0.0) -> ReducedStressProfile:
    """``max_x sigma_p(x, y, z)`` for each depth (length, ``>= 0``) along the track ``y`` (length), and its
    ``x``.

    Only the line ``y`` is computed: on the lattice columns (cell-centre ``x``) of the bounding box by
    the FFT line engine; the maximum over ``x`` is then refined: at the vertex of the parabola through
    the grid maximum and its two neighbours the stress is evaluated exactly (direct summation, cost
    ``depths x corners``, over half of the corner rows for a pressure symmetric about y = 0) and kept if
    larger. (Interpolating the parabola instead is not accurate within
    a few cells of the surface, where the field of a piecewise-constant pressure ripples on the cell scale.)
    """
    nu = _check_nu(nu)
    depths = np.atleast_1d(np.asarray(depths, dtype=float))
    if np.any(depths < 0.0) or not np.all(np.isfinite(depths)):
        raise ValueError("depths must be finite and >= 0")
    lat = merge_patches(patches)
    nx = lat.p.shape[0]
    if not np.isfinite(y):
        raise ValueError(f"y = {y!r}: must be finite")
    eng = LineEngine(lat, nu, float(y), 0, nx, sym_rtol=PROFILE_SYM_RTOL)
    best, x_best = _line_maximum(eng, lat.h, depths)
    return ReducedStressProfile(depth=depths.copy(), sigma_max=best, x_of_max=x_best)


def _line_maximum(eng: LineEngine, h: float, depths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``max_x sigma_p`` on the engine's line at each depth and its ``x``: the grid maximum, then the exact
    value at the vertex of the parabola through it and its two neighbours, kept if larger."""
    nx = eng.x.size
    vm = von_mises(eng.stress(depths))  # (nz, nx)
    k = np.argmax(vm, axis=1)
    rows = np.arange(depths.size)
    best = vm[rows, k]
    x_best = eng.x[k]
    inner = (k > 0) & (k < nx - 1)
    km, kp = np.clip(k - 1, 0, nx - 1), np.clip(k + 1, 0, nx - 1)
    fm, f0, fp = vm[rows, km], best, vm[rows, kp]
    curv = fm - 2.0 * f0 + fp
    ok = inner & (curv < 0.0)
    shift = np.zeros_like(best)
    shift[ok] = 0.5 * (fm[ok] - fp[ok]) / curv[ok]
    ok &= shift != 0.0
    if np.any(ok):
        xr = x_best[ok] + shift[ok] * h
        vr = von_mises(eng.at(xr, depths[ok]))
        better = vr > best[ok]
        idx = np.nonzero(ok)[0][better]
        best[idx] = vr[better]
        x_best[idx] = xr[better]
    return best, x_best


@dataclass(frozen=True)
class ProfilePeak:
    """The maximum over depth of ``max_x sigma_p(x, y, z)``: ``depth`` and ``x`` (length) where it is
    attained, ``stress`` (unit of the pressure), ``evaluations`` (exact line evaluations spent refining;
    0 when the maximum is at the first or last sampled depth and is returned as sampled)."""

    depth: float
    stress: float
    x: float
    evaluations: int


def refine_profile_peak(patches: Sequence[PressurePatch] | PressurePatch, nu: float, depths: np.ndarray,
                        sigma: np.ndarray, y: float = 0.0, xtol: float = PEAK_XTOL) -> ProfilePeak:
    """Refine the depth of the maximum of a sampled profile ``sigma[k] = max_x sigma_p(x, y, depths[k])``
    (stress; depths in length, ascending) below the sample spacing.

    Brent's method (:func:`scipy.optimize.minimize_scalar`: parabolic interpolation safeguarded by
    golden-section steps; superlinear, order ~1.3, for a smooth maximum) on exact evaluations of
    ``max_x sigma_p`` at a depth (the FFT line engine of :func:`reduced_stress_profile` with its refinement
    in x), started from the sampled maximum and its two neighbours, which bracket it (where the exact values
    there do not, as for samples taken on another x grid, or tie: the bounded Brent search on the interval
    of the two neighbours). It stops when the bracket is below ``xtol`` times the depth: the depth is then
    known to that, far below the discretisation error of the pressure. A maximum at the first or last
    sample (at the surface, or still rising at the deepest depth) has no bracket and is returned as sampled.
    """
    from scipy.optimize import minimize_scalar

    nu = _check_nu(nu)
    z = np.asarray(depths, dtype=float)
    f = np.asarray(sigma, dtype=float)
    if z.ndim != 1 or z.shape != f.shape or z.size < 1:
        raise ValueError(f"depths {z.shape} and sigma {f.shape} must be 1-D arrays of the same length")
    if np.any(np.diff(z) <= 0.0):
        raise ValueError("depths must be strictly increasing")
    if not (np.isfinite(xtol) and 0.0 < xtol < 1.0):
        raise ValueError(f"xtol = {xtol!r}: must be in (0, 1)")
    k = int(np.argmax(f))
    lat = merge_patches(patches)
    eng = LineEngine(lat, nu, float(y), 0, lat.p.shape[0], sym_rtol=PROFILE_SYM_RTOL)
    if k == 0 or k == z.size - 1:
        s0, x0 = _line_maximum(eng, lat.h, z[k : k + 1])
        return ProfilePeak(depth=float(z[k]), stress=float(s0[0]), x=float(x0[0]), evaluations=0)
    seen: dict[float, tuple[float, float]] = {}

    def neg(depth: float) -> float:
        if depth not in seen:
            s1, x1 = _line_maximum(eng, lat.h, np.array([depth]))
            seen[depth] = (float(s1[0]), float(x1[0]))
        return -seen[depth][0]

    a, b, c = float(z[k - 1]), float(z[k]), float(z[k + 1])
    if neg(b) < min(neg(a), neg(c)):  # the line's values bracket the maximum (as the samples do)
        res = minimize_scalar(neg, bracket=(a, b, c), method="brent", options={"xtol": xtol})
    else:  # samples from another grid (the XZ plane's x) or a tie: the bounded search on [a, c]
        res = minimize_scalar(neg, bounds=(a, c), method="bounded", options={"xatol": xtol * b})
    zb = float(res.x) if a <= res.x <= c else b
    best = max(seen, key=lambda d: seen[d][0])
    if seen[best][0] > seen.get(zb, (-np.inf, 0.0))[0]:
        zb = best
    return ProfilePeak(depth=zb, stress=seen[zb][0], x=seen[zb][1], evaluations=len(seen))


@dataclass(frozen=True)
class SurfaceTension:
    """Largest principal stress on the surface ``z = 0`` (unit of the pressure; > 0 is tension) and where
    it is attained (length). For a single elastic sphere it is the radial tension ``(1 - 2 nu) p0 / 3`` at
    the contact edge ``r = a``; in sliding, the tension at the trailing or leading edge."""

    value: float
    x: float
    y: float


def surface_edge_tension(patches: Sequence[PressurePatch] | PressurePatch, nu: float,
                         margin: int | None = None) -> SurfaceTension:
    """Maximum tensile principal stress on the surface (``z = 0``), over the cell centres of the lattice
    bounding box plus ``margin`` cells (default: a quarter of the larger box side) on each side (FFT).

    Cell centres never lie on a cell edge, where the surface stress of a piecewise-constant pressure jumps.
    """
    nu = _check_nu(nu)
    lat = merge_patches(patches)
    if margin is None:
        margin = max(lat.p.shape) // 4
    x, y, s = stress_on_plane(patches, nu, 0.0, margin=margin)
    s1 = principal_stresses(s)[..., 0]
    i, j = np.unravel_index(int(np.argmax(s1)), s1.shape)
    return SurfaceTension(value=float(s1[i, j]), x=float(x[i]), y=float(y[j]))
