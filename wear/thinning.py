"""Wear of a layer that wears thin: the reduced-stress profile depends on the remaining thickness.

A layer of thickness ``t`` on a rigid base (physics.md §9) worn to depth ``h`` is a layer of remaining
thickness ``t_r = t - h`` (the surface stays flat after wear, so the worn layer is the same problem with a
thinner layer). Its profile ``sigma_tilde(zeta; t_r)`` (``zeta`` below the current surface, ``0 <= zeta
<= t_r``) is solved by the caller at a few remaining thicknesses (a :class:`ProfileFamily`; this package
does not solve contacts) and interpolated between them:

* linear in ``ln t_r`` between the two neighbouring solved thicknesses ``t_i <= t_r <= t_i+1``, each
  member evaluated at a mapped depth: the upper half of the layer (``zeta <= t_r / 2``) at the same depth
  below the surface (the stress of the contact, which scales with the contact, not the layer), the lower
  half stretched linearly onto the member's own lower half (the base's boundary layer moves with the
  base). Second order in the spacing ``ln(t_i+1 / t_i)`` for a profile smooth in ``t_r``; exact for a
  family whose members are one profile wherever the damage window reaches (``W <= t_r / 2``).
* below the smallest solved thickness ``t_0``: the profile of ``t_0`` with its depths scaled to the
  remaining thickness (not solved; the summary gives ``t_0`` and says so).

:func:`interpolation_error` compares the interpolation with a direct solve at a thickness between two
members; :func:`refine_family` chooses the thicknesses (geometric from ``t`` down to ``t_0``, each interval
halved in ``ln t_r`` until the mid-point error of the wear-rate integrand is within a tolerance);
:func:`run_thinning_kinetics` is the event-driven scheme of :mod:`wear.kinetics` (same material grid,
exact incubation, front cell at its midpoint, window weights, simultaneous failures) with the rates of
each front cell taken from the profile of the remaining thickness at the cell's midpoint, and the wear
curve ends with the ``worn_through`` event of :mod:`wear.worn_through` when the front reaches the base.
Every node of the layer is examined at each failure (no monotone-zone shortcut: the profile changes with
the thickness and a bonded base can raise the stress near it).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from wear.damage import damage_per_path
from wear.kinetics import (
    FAILURE_TOLERANCE,
    LATE_FRACTION,
    KineticsTooLarge,
    WearParameters,
    WearResult,
    _failure_points,
    _group_events,
    run_kinetics,
)
from wear.node_plan import MAX_NODES, plan_grid
from wear.profile import DepthProfile, check_threshold
from wear.worn_through import end_at_depth

#: Fraction of the remaining thickness below the surface over which members are compared at the same depth
#: (below it, the rest of the layer is stretched onto the member's).
FIXED_FRACTION = 0.5
#: Largest ratio of neighbouring thicknesses of the initial set of :func:`refine_family`.
START_RATIO = 2.0
#: Most (front cells x examined nodes) one run may cost before it is refused.
MAX_WORK = 4e9

Solver = Callable[[float], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class ProfileFamily:
    """Reduced-stress profiles of one contact on layers of several remaining thicknesses.

    ``thickness``: strictly increasing remaining thicknesses ``t_i`` (length). ``depth[i]``, ``sigma[i]``:
    the profile of ``t_i`` (depths in length from the surface, increasing, within ``[0, t_i]``;
    ``sigma_tilde`` dimensionless, :class:`wear.profile.DepthProfile`). Evaluation: module docstring.
    """

    thickness: np.ndarray
    depth: tuple[np.ndarray, ...]
    sigma: tuple[np.ndarray, ...]
    profiles: tuple[DepthProfile, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        t = np.array(self.thickness, dtype=float)
        if t.ndim != 1 or t.size < 1 or not np.all(np.isfinite(t)) or t[0] <= 0.0 or np.any(np.diff(t) <= 0):
            raise ValueError(f"thickness = {t!r}: must be finite, > 0 and strictly increasing")
        if len(self.depth) != t.size or len(self.sigma) != t.size:
            raise ValueError(f"{t.size} thicknesses, {len(self.depth)} depth and {len(self.sigma)} sigma "
                             "arrays: must be as many")
        profiles = tuple(DepthProfile(d, s) for d, s in zip(self.depth, self.sigma, strict=True))
        for ti, p in zip(t, profiles, strict=True):
            if p.depth[-1] > ti * (1.0 + 1e-9):
                raise ValueError(f"profile of thickness {ti!r} reaches depth {p.depth[-1]!r}: below its base")
        t.setflags(write=False)
        object.__setattr__(self, "thickness", t)
        object.__setattr__(self, "depth", tuple(p.depth for p in profiles))
        object.__setattr__(self, "sigma", tuple(p.sigma for p in profiles))
        object.__setattr__(self, "profiles", profiles)

    def _member(self, i: int, zeta: np.ndarray, t_r: float) -> np.ndarray:
        """Member ``i`` at the depths ``zeta`` of a layer of remaining thickness ``t_r`` (mapped depths)."""
        ti, c = float(self.thickness[i]), FIXED_FRACTION * t_r
        mapped = np.where(zeta <= c, zeta, c + (zeta - c) * (ti - c) / (t_r - c))
        p = self.profiles[i]
        return np.interp(np.minimum(mapped, ti), p.depth, p.sigma)

    def __call__(self, zeta: np.ndarray | float, t_r: float) -> np.ndarray:
        """``sigma_tilde`` (dimensionless) at depths ``zeta`` (length, ``0 <= zeta <= t_r``) below the
        surface of a layer of remaining thickness ``t_r`` (length, > 0)."""
        zeta, t_r = np.asarray(zeta, dtype=float), float(t_r)
        t = self.thickness
        if not t_r > 0.0:
            raise ValueError(f"t_r = {t_r!r}: must be > 0")
        if t_r <= t[0]:  # below the smallest solved thickness: its profile, depths scaled
            p = self.profiles[0]
            return np.interp(zeta * (t[0] / t_r), p.depth, p.sigma)
        if t_r >= t[-1]:
            return self._member(t.size - 1, zeta, t_r)
        i = int(np.searchsorted(t, t_r, side="right")) - 1
        w = math.log(t_r / t[i]) / math.log(t[i + 1] / t[i])
        return (1.0 - w) * self._member(i, zeta, t_r) + w * self._member(i + 1, zeta, t_r)

    def top(self) -> DepthProfile:
        """The profile of the thickest member (the layer before any wear)."""
        return self.profiles[-1]


def interpolation_error(family: ProfileFamily, t_r: float, depth: np.ndarray, sigma: np.ndarray, m: float,
                        window: float, threshold: float = 0.0, resolved: float = 0.0) -> dict[str, float]:
    """How far the family's interpolation at ``t_r`` (length) is from the profile ``sigma`` (dimensionless)
    solved directly at ``depth`` (length) for that thickness. Returns (all dimensionless) ``sigma``: max
    ``|interpolated - direct|`` over the depths ``>= resolved`` (length: the depth the stress solver
    resolves; 0 = all) / max direct; ``sigma_all_depths``: the same over every depth; ``integrand``: as
    ``sigma`` for the wear-rate integrand ``(sigma_tilde - threshold)_+^m``; ``rate``: the relative
    difference of its integral over the window ``min(window, t_r)`` (the window estimate of the wear
    rate, every depth)."""
    direct = DepthProfile(depth, sigma)
    interp = DepthProfile(direct.depth, np.maximum(family(direct.depth, t_r), 0.0))
    th = check_threshold(threshold)
    f_d, f_i = direct.power(direct.depth, m, th), interp.power(direct.depth, m, th)
    top = float(f_d.max())
    reach = min(float(window), float(t_r))
    r_d, r_i = direct.integral_of_power(m, reach, th), interp.integral_of_power(m, reach, th)
    diff = np.abs(interp.sigma - direct.sigma)
    keep = direct.depth >= min(float(resolved), float(direct.depth[-1]))
    return {"sigma": float(np.max(diff[keep]) / direct.sigma.max()),
            "sigma_all_depths": float(np.max(diff) / direct.sigma.max()),
            "integrand": float(np.max(np.abs(f_i - f_d)[keep]) / top) if top > 0.0 else 0.0,
            "rate": abs(r_i - r_d) / r_d if r_d > 0.0 else 0.0}


@dataclass
class FamilyReport:
    """How :func:`refine_family` chose the thicknesses: ``checks`` one dictionary per final interval
    (``upper``, ``lower``, ``mid``: thicknesses, length; ``sigma``, ``integrand``, ``rate``: the errors of
    :func:`interpolation_error` at ``mid``), ``solves`` (profiles solved, members and checks, the thickest
    member included), ``tolerance`` and ``tolerance_met`` (every interval's ``integrand`` error within it),
    ``note`` (why the tolerance is not met, else ``None``)."""

    checks: list[dict[str, float]]
    solves: int
    tolerance: float
    tolerance_met: bool
    note: str | None = None
    resolved: float = 0.0

    def worst(self) -> dict[str, float]:
        """The largest of each error over the intervals (0 without any interval)."""
        keys = ("sigma", "sigma_all_depths", "integrand", "rate")
        return {k: max((c[k] for c in self.checks), default=0.0) for k in keys}


def refine_family(solve: Solver, thickness: float, smallest: float, tolerance: float, max_solves: int,
                  m: float, window: float, threshold: float = 0.0,
                  top: tuple[np.ndarray, np.ndarray] | None = None, resolved: float = 0.0,
                  progress: Callable[[int], None] | None = None) -> tuple[ProfileFamily, FamilyReport]:
    """The profile family of a layer of ``thickness`` (length) from ``thickness`` down to ``smallest``
    (length): ``solve(t_r) -> (depth, sigma_tilde)`` solves one remaining thickness (``top``: the thickest
    one if already solved; ``resolved``: the depth, length, from which the errors are compared, see
    :func:`interpolation_error`). Start geometric with neighbouring ratios at most :data:`START_RATIO`; solve
    each interval's geometric mid-point and compare (:func:`interpolation_error`); an interval whose
    ``integrand`` error (the wear-rate integrand's, which the kinetics use) exceeds ``tolerance``
    (dimensionless) is split at that mid-point (which becomes a member) while ``max_solves`` allows the two
    new mid-points (the start has fewer, wider intervals when ``max_solves`` is below the ``2 n + 1``
    solves of its ``n`` intervals). ``smallest >= thickness``: no thinner layer, the family is the thickest
    profile alone (its depths scaled as the layer thins; ``note`` says so). ``progress(solves)`` is called
    after each solve."""
    if not (math.isfinite(thickness) and thickness > 0.0 and smallest > 0.0):
        raise ValueError(f"smallest = {smallest!r}, thickness = {thickness!r}: need both finite and > 0")
    if not tolerance > 0.0:
        raise ValueError(f"tolerance = {tolerance!r}: must be > 0")
    if max_solves < 3:
        raise ValueError(f"max_solves = {max_solves!r}: must be >= 3 (two thicknesses and a mid-point)")
    if smallest >= thickness:
        d, s = top if top is not None else solve(thickness)
        if progress is not None:
            progress(1)
        text = (f"no thinner layer solved (the smallest {smallest:.4g} is not below the thickness "
                f"{thickness:.4g}): the initial profile with its depths scaled to the remaining thickness")
        return (ProfileFamily(np.array([thickness]), (d,), (s,)),
                FamilyReport(checks=[], solves=1, tolerance=float(tolerance), tolerance_met=False, note=text))
    n0 = max(1, math.ceil(math.log(thickness / smallest) / math.log(START_RATIO) - 1e-9))
    n0 = min(n0, (max_solves - 1) // 2)
    solved: dict[float, tuple[np.ndarray, np.ndarray]] = {}
    count = 0

    def get(t_r: float) -> tuple[np.ndarray, np.ndarray]:
        nonlocal count
        if t_r not in solved:
            if top is not None and t_r == thickness:
                solved[t_r] = top
            else:
                solved[t_r] = solve(t_r)
            count += 1
            if progress is not None:
                progress(count)
        return solved[t_r]

    def pair(lo: float, hi: float) -> ProfileFamily:
        (d0, s0), (d1, s1) = get(lo), get(hi)
        return ProfileFamily(np.array([lo, hi]), (d0, d1), (s0, s1))

    members = [float(t) for t in thickness * (smallest / thickness) ** (np.arange(n0 + 1) / n0)][::-1]
    members[-1] = float(thickness)
    pending = [(members[k], members[k + 1]) for k in range(n0)]
    checks: list[dict[str, float]] = []
    while pending:  # rounds: check every pending interval, then split the worst ones the budget allows
        rows = []
        for lo, hi in pending:
            mid = math.sqrt(lo * hi)
            err = interpolation_error(pair(lo, hi), mid, *get(mid), m=m, window=window, threshold=threshold,
                                      resolved=resolved)
            rows.append({"upper": hi, "lower": lo, "mid": mid, **err})
        pending, reserved = [], 0
        for row in sorted(rows, key=lambda r: -r["integrand"]):
            if row["integrand"] > tolerance and count + reserved + 2 <= max_solves:  # two new mid-points
                pending += [(row["lower"], row["mid"]), (row["mid"], row["upper"])]
                members.append(row["mid"])
                reserved += 2
            else:
                checks.append(row)
    members.sort()
    family = ProfileFamily(np.array(members), tuple(get(t)[0] for t in members),
                           tuple(get(t)[1] for t in members))
    checks.sort(key=lambda c: -c["upper"])
    met = all(c["integrand"] <= tolerance for c in checks)
    note = None if met else (f"the solve budget ({max_solves}) stopped the refinement before every interval "
                             "met the tolerance")
    return family, FamilyReport(checks=checks, solves=count, tolerance=float(tolerance), tolerance_met=met,
                                note=note, resolved=float(resolved))


# ---------------------------------------------------------------------------------------------------
# the kinetics
# ---------------------------------------------------------------------------------------------------
def thinning_grid(family: ProfileFamily, thickness: float, params: WearParameters) -> np.ndarray:
    """The material nodes (length, from 0 to the base at ``thickness``): the cell of :mod:`wear.kinetics`
    (``resolution`` cells per half-decay depth) taken as the smallest over the members (the profile's
    features shrink as the layer thins), shrunk so that the depth of the initial profile's maximum is a
    node; the base is the last node (the last cell may be shorter)."""
    th = check_threshold(params.threshold)
    dz = math.inf
    for ti, p in zip(family.thickness, family.profiles, strict=True):
        if th < p.peak()[1]:
            dz = min(dz, plan_grid(p, dataclasses.replace(params, window=min(params.window, ti))).dz)
    z_peak = family.top().peak(min(params.window, thickness))[0]
    if z_peak > 0.0:
        dz = z_peak / math.ceil(z_peak / dz - 1e-9)
    n = int(math.floor(thickness / dz * (1.0 + 1e-12)))
    if n + 1 > MAX_NODES:
        raise KineticsTooLarge(f"wear kinetics of a layer of thickness {thickness:.4g} would need {n + 1} "
                               f"material nodes (dz = {dz:.3g}), more than {MAX_NODES}", None)
    z = dz * np.arange(n + 1)
    if thickness - z[-1] > 1e-9 * dz:
        z = np.append(z, thickness)
    else:
        z[-1] = thickness
    return z


def run_thinning_kinetics(family: ProfileFamily, thickness: float, params: WearParameters) -> WearResult:
    """Wear kinetics of a layer of ``thickness`` (length) whose profile follows the remaining thickness
    (``family``, module docstring), to ``params.path`` or until the front reaches the base (then the
    curve ends with a ``worn_through`` event, :func:`wear.worn_through.end_at_depth`). The damage window
    is ``params.window`` cut at the base. Outputs as :func:`wear.kinetics.run_kinetics`; lengths in the
    family's units; ``steady_rate_estimate`` is the window rate of the initial profile."""
    th = check_threshold(params.threshold)
    top = family.top()
    if th >= top.peak(min(params.window, thickness))[1]:  # nothing damages, so the layer never thins
        return run_kinetics(top.depth, top.sigma, dataclasses.replace(params, window=min(params.window,
                                                                                           thickness)))
    z = thinning_grid(family, thickness, params)
    w, m, lp, tol = float(params.window), params.m, params.spacing_ratio, FAILURE_TOLERANCE
    last = z.size - 1
    reach = max(1, int(math.ceil(min(w, thickness) / (z[1] - z[0]))) + 2)
    plan = plan_grid(top, dataclasses.replace(params, window=min(w, thickness)))
    # front cells the run can cross: the layer, or fewer when the initial rate ends the path well above the
    # base (an estimate: the thinning layer wears faster than its initial rate says)
    cells = min(float(last), plan.nodes * plan.dz / float(z[1] - z[0]))
    if cells * min(reach, z.size) > MAX_WORK:
        raise KineticsTooLarge(f"wear kinetics of a thinning layer: about {cells:.3g} front cells x {reach} "
                               f"nodes exceed {MAX_WORK:.0e}", None)
    q = np.full(z.size, float(params.initial_damage))
    path_end, s = float(params.path), 0.0
    ev_s: list[float] = []
    ev_n: list[int] = []
    ev_k: list[int] = []
    rate = damage_per_path(family(z, thickness), m, lp, th) * (z <= w)  # intact surface: h = 0
    lo, hi, j, front = 0, z.size, 0, False
    while True:
        rates = rate[: hi - lo]
        with np.errstate(divide="ignore"):
            times = (1.0 - q[lo:hi]) / rates
        k = int(times.argmin())
        best = float(times[k])
        if not math.isfinite(best) or s + best > path_end:
            break
        q[lo:hi] += best * rates
        q[lo + k] = 1.0
        s += best
        deeper = np.flatnonzero(q[lo + k + 1 : hi] >= 1.0 - tol)
        istar = lo + k + 1 + int(deeper[-1]) if deeper.size else lo + k  # the deepest of simultaneous ones
        ev_s.append(s)
        ev_n.append(istar)
        ev_k.append(1 if (istar >= j + 2 if front else istar > j) else 0)
        j, front = istar, True
        if j >= last:  # the front has reached the base
            break
        # the front eats the cell [z_j, z_j+1]: the surface at its midpoint, the layer as thick as below it
        h_mid, cell = 0.5 * (z[j] + z[j + 1]), z[j + 1] - z[j]
        lo, hi = j + 1, min(z.size, j + 1 + reach)
        zeta = z[lo:hi] - h_mid
        inside = np.clip((w - zeta) / cell + 0.5, 0.0, 1.0) if math.isfinite(w) else 1.0
        rate = damage_per_path(family(zeta, thickness - h_mid), m, lp, th) * inside
    s_ev, h_ev = np.asarray(ev_s, dtype=float), z[np.asarray(ev_n, dtype=int)]
    kind = np.asarray(ev_k, dtype=np.int8)
    s_fail, h_fail = _failure_points(s_ev, h_ev, kind)
    n_ev = s_ev.size
    end = s if n_ev and ev_n[-1] >= last else path_end
    result = WearResult(
        path=np.concatenate(([0.0], s_fail, [end])),
        wear=np.concatenate(([0.0], h_fail, [h_fail[-1] if n_ev else 0.0])),
        events=_group_events(s_ev, h_ev, kind),
        incubation_path=float(s_ev[0]) if n_ev else math.nan,
        first_layer_thickness=(float(h_ev[0]) if kind[0] == 1 else 0.0) if n_ev else math.nan,
        steady_rate=math.nan, steady_rate_estimate=plan.estimate, window=min(w, thickness), threshold=th,
        damaged_depth=plan.reach, resolution=int(params.resolution),
        note=None if n_ev else f"no failure before S' = {path_end:.6g}: no wear yet",
        grid_spacing=float(z[1] - z[0]), failure_path=s_ev, failure_depth=h_ev)
    result.steady_rate = result.rate_between((1.0 - LATE_FRACTION) * path_end, path_end)
    return end_at_depth(result, thickness)


def family_summary(family: ProfileFamily, report: FamilyReport, thickness: float) -> dict[str, object]:
    """The ``wear.thinning`` block of ``summary.json`` (lengths in the family's units)."""
    return {
        "thicknesses": [float(t) for t in family.thickness[::-1]],
        "smallest": float(family.thickness[0]),
        "smallest_fraction": float(family.thickness[0] / thickness),
        "solves": int(report.solves),
        "tolerance": report.tolerance,
        "tolerance_met": bool(report.tolerance_met),
        "interpolation_error": report.worst() if report.checks else None,
        "compared_below": report.resolved,
        "note": report.note,
        "checks": [dict(c) for c in report.checks],
        "interpolation": ("linear in ln(remaining thickness) between the solved thicknesses; the upper half "
                          "of the layer at the same depth below the surface, the lower half stretched onto "
                          "each solved layer's; errors measured against direct solves at the mid-points, "
                          "at the depths from compared_below (the stress solver's resolution) down"),
        "below_smallest": ("below the smallest solved thickness: its profile with the depths scaled to the "
                           "remaining thickness (not solved)"),
    }


def constant_family(depth: Sequence[float] | np.ndarray, sigma: Sequence[float] | np.ndarray,
                    thickness: Sequence[float] | np.ndarray) -> ProfileFamily:
    """A family whose every member is the profile ``(depth, sigma)`` cut at its thickness (lengths; for
    checks: the thinning kinetics on it is the single-profile kinetics while the window stays in the upper
    half of the layer)."""
    d, s = np.asarray(depth, dtype=float), np.asarray(sigma, dtype=float)
    ds, ss = [], []
    for ti in np.asarray(thickness, dtype=float):
        keep = d < ti
        ds.append(np.append(d[keep], ti))
        ss.append(np.append(s[keep], np.interp(ti, d, s)))
    return ProfileFamily(np.asarray(thickness, dtype=float), tuple(ds), tuple(ss))
