"""Event-driven fatigue-wear kinetics on a material depth grid (physics.md §6).

Input: the reduced-stress profile ``sigma_tilde(zeta)`` below the *current* surface (:mod:`wear.profile`)
and :class:`WearParameters`. Time is the friction path ``S' = g N dt L'``; per unit of path a material
point at depth ``zeta = z - h`` below the current surface ``h`` gains
``dQ/dS' = (sigma_tilde(zeta) - sigma_th)_+^m / L'`` (:func:`wear.damage.damage_per_path`; ``sigma_th`` the
fatigue threshold, 0 = the paper's law) while it is inside the damage window ``0 <= zeta <= W``, and nothing
deeper. ``z`` is the material coordinate (depth below the original surface, length). With a threshold the
damage stops at the bottom of the damaged zone (:meth:`wear.profile.DepthProfile.damaged_depth`) whatever
``W``: the effective window is the smaller of the two. A threshold at or above the maximum of
``sigma_tilde`` (within ``W``) damages nothing: the result has no events and says so in ``note``.

Scheme
------
Material nodes ``z_n = n dz`` (uniform: the surface sweeps through the material, so every depth it passes
needs the same resolution). ``dz = l / resolution`` with ``l`` the half-decay depth of the damage driver
(the depth below the maximum where ``sigma_tilde - sigma_th`` has fallen to half its maximum; without a
threshold, where ``sigma_tilde`` has halved), shrunk so that the depth of the maximum is a node. Nodes
are created on demand, so the material below the active zone costs nothing.

* *Incubation* (intact original surface, ``h = 0``): the rates are constant, so the first failure is the
  node with the smallest ``(1 - Q)/rate``, reached exactly. With the node at the maximum this gives
  ``S'* = L' (1 - Q0) / (max sigma_tilde - sigma_th)^m``, the first layer as thick as the depth of the
  maximum, and the damage left below it ``Q*(z) = Q0 + S'* (sigma_tilde(z) - sigma_th)_+^m / L'`` with no
  discretisation error.
* *After the first failure* the surface node has failed and a *front* is eating the cell below it,
  ``[z_j, z_{j+1}]``. While it does, the surface is taken at the cell midpoint ``h = z_j + dz/2`` and a
  node's window weight is the fraction of that cell's travel during which the node is inside ``W``;
  the rates are again constant, and the next failure is again found exactly. If the failing node is
  ``j + 1``, the front has crossed one cell: a *surface-wear* step (``h`` recedes by ``dz``). If a
  deeper node fails first, everything above it comes off: a *delamination*. Several nodes reaching
  ``Q = 1`` together count as one failure at the deepest of them.
* The only error is the cell-by-cell representation of the moving surface: for steady surface wear the
  scheme is the midpoint rule of ``int_0^W (sigma_tilde - sigma_th)_+^m dzeta``, so the late-time rate
  converges to the window integral at second order in ``dz`` for a smooth integrand (the window's end is
  weighted by the fraction of a cell inside it, which keeps order 2). With a threshold the integrand ends
  like ``(zeta_th - zeta)^m`` at the bottom of the damaged zone, and there the midpoint rule converges at
  order ``min(2, 1 + m)`` (its coefficient depends on where ``zeta_th`` falls between nodes). Event paths
  and depths carry ``O(dz)`` errors.
* Which nodes can fail next: beyond the depth ``zeta_mono`` where the profile starts to fall strictly (a
  plateau counts as rising: its nodes fail together, and the deepest sets the layer) (and beyond
  ``W``) both the damage and the rate are non-increasing with depth, so a deeper node never fails first.
  Only ``zeta <= min(zeta_mono, W + dz)`` plus one node are examined; a node entering that zone gets its
  damage from the exact history sum ``Q0 + sum_k dS'_k rate(z - h_k)`` (so ``W = inf`` is exact too). For
  windows longer than two ``HISTORY_BLOCK``s the completed blocks of front cells are folded into a
  far-field damage by FFT convolution (rounding-level differences, cost ``O(N log N)`` per block instead
  of a sum over the whole history for every new node). The failures between node creations run in a
  compiled loop (:func:`_front_events`) with the same arithmetic.

Outputs (:class:`WearResult`): the wear curve ``h(S')`` through the failure points (a delamination appears
as two points at the same path; between surface-wear steps ``h`` is linear; the curve ends at
``params.path`` with the last surface depth); the events; the late-time rate ``dh/dS'``, the secant of
the wear curve over the last quarter of the path; and the window estimate of :func:`wear.damage.window_rate`
(for the same threshold). :func:`resolution_check` reruns at double resolution and reports how much the
reported figures move.
Events are dictionaries with keys ``kind``, ``path``, ``depth``, ``path_end``, ``depth_end``, ``thickness``:

* ``"delamination"``: at path ``path`` the point at material depth ``depth`` failed and the layer of
  ``thickness`` above it (from the previous surface) came off; ``path_end = path``, ``depth_end = depth``.
* ``"surface"``: one maximal run of consecutive surface-wear steps: the front left depth ``depth`` at path
  ``path`` (the preceding delamination, or the first failure when the maximum is at the surface) and
  completed its last cell at ``(path_end, depth_end)``; ``thickness = depth_end - depth``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from numbers import Integral

import numba as nb
import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from wear import DEFAULT_RESOLUTION
from wear.damage import check_parameter, damage_per_path
from wear.node_plan import MAX_NODES, NodePlan, plan_grid, planned_nodes  # noqa: F401  (re-exported)
from wear.profile import DepthProfile, check_threshold

#: Fraction of the path, at its end, over which the late-time rate ``dh/dS'`` is measured.
LATE_FRACTION = 0.25
#: Nodes created ahead of the examined zone at a time (at least the zone's length).
CREATE_AHEAD = 256
#: Failures per call of the compiled front loop (buffer length).
EVENT_CHUNK = 4096
#: Front cells per block of the history folded into the far-field damage by FFT convolution (long windows).
HISTORY_BLOCK = 2048
#: Nodes within this damage of 1 when a failure occurs fail with it (simultaneous failure).
FAILURE_TOLERANCE = 1e-12

_SURFACE, _DELAMINATION = 0, 1


class KineticsTooLarge(RuntimeError):
    """The run would need more than :data:`MAX_NODES` material nodes. ``path_max`` estimates the largest
    ``params.path`` (S') that fits, from the window-integral rate (``None`` where it is not finite)."""

    def __init__(self, message: str, path_max: float | None) -> None:
        super().__init__(message)
        self.path_max = path_max


@dataclass(frozen=True)
class WearParameters:
    """Parameters of the damage law and the kinetics run.

    g: damage-rate constant (1/time), > 0. m: damage-rate exponent, > 0. cycle_time: ``dt`` (time), > 0.
    window: damage window ``W`` below the current surface (length of the profile's depths), > 0, ``inf``
    for an unbounded window. initial_damage: ``Q0`` of the fresh material, in [0, 1). path: end of the
    run in ``S' = g N dt L'``, > 0. spacing_ratio: ``L'`` = asperity spacing / radius, > 0.
    resolution: material-grid cells per half-decay depth of the damage driver (module docstring), >= 2.
    threshold: fatigue threshold ``sigma_th`` on the scale of ``sigma_tilde`` (dimensionless), >= 0;
    0 is the paper's law.
    """

    g: float = 1.0
    m: float = 0.3
    cycle_time: float = 1.0
    window: float = 2.0
    initial_damage: float = 0.0
    path: float = 10.0
    spacing_ratio: float = 1.0
    resolution: int = DEFAULT_RESOLUTION
    threshold: float = 0.0

    def __post_init__(self) -> None:
        for name in ("g", "m", "cycle_time", "path", "spacing_ratio"):
            value = getattr(self, name)
            ok = isinstance(value, int | float) and math.isfinite(value) and value > 0.0
            check_parameter(name, value, ok, "a finite number > 0")
        w = self.window
        check_parameter("window", w, isinstance(w, int | float) and w > 0.0, "> 0 (inf for unbounded)")
        q0 = self.initial_damage
        check_parameter("initial_damage", q0, isinstance(q0, int | float) and 0.0 <= q0 < 1.0, "in [0, 1)")
        res = self.resolution
        ok = isinstance(res, Integral) and not isinstance(res, bool) and res >= 2
        check_parameter("resolution", res, ok, "an integer >= 2")
        th = self.threshold
        check_parameter("threshold", th, isinstance(th, int | float) and math.isfinite(th) and th >= 0.0,
                        "a finite number >= 0")


@dataclass
class WearResult:
    """Wear kinetics of one profile: curve, events and summary figures (lengths in the profile's units).

    path, wear: the wear curve ``h(S')`` (see module docstring). events: list of event dictionaries.
    incubation_path: ``S'`` of the first failure (NaN if none before ``params.path``).
    first_layer_thickness: thickness of the first delaminated layer (0 if wear starts at the surface,
    NaN if nothing failed). steady_rate: late-time ``dh/dS'``, :meth:`rate_between` over the last
    ``LATE_FRACTION`` of the path (NaN if fewer than two failures there). steady_rate_estimate: window
    integral ``dh/dS'`` (inf if it diverges).
    window: ``W`` used. threshold: ``sigma_th`` used. damaged_depth: bottom of the damaged zone below the
    surface, ``min(W, zeta_th)`` (length; inf without a threshold and window, 0 if nothing is damaged).
    resolution: the material-grid resolution used. note: a sentence when there is no wear (threshold at
    or above the maximum, or no failure before the path end), else ``None``.
    grid_spacing: material cell ``dz`` (NaN if nothing is damaged). residual_depth, residual_damage:
    material depths and damage of the examined nodes below the surface right after the first failure.
    failure_path, failure_depth: every failure (surface step or delamination) in order, with the surface
    depth right after it.
    """

    path: np.ndarray
    wear: np.ndarray
    events: list[dict]
    incubation_path: float
    first_layer_thickness: float
    steady_rate: float
    steady_rate_estimate: float
    window: float
    threshold: float = 0.0
    damaged_depth: float = math.inf
    resolution: int = DEFAULT_RESOLUTION
    note: str | None = None
    grid_spacing: float = math.nan
    residual_depth: np.ndarray = field(default_factory=lambda: np.empty(0))
    residual_damage: np.ndarray = field(default_factory=lambda: np.empty(0))
    failure_path: np.ndarray = field(default_factory=lambda: np.empty(0))
    failure_depth: np.ndarray = field(default_factory=lambda: np.empty(0))

    def rate_between(self, start: float, end: float) -> float:
        """Mean wear rate ``dh/dS'`` (length per unit S') over ``start <= S' <= end``: the secant between the
        first and the last failure in that range, each taken with the surface depth right after it, so
        that a periodic train of delaminations is measured over whole periods (NaN if fewer than two
        failures at distinct paths)."""
        inside = (self.failure_path >= start) & (self.failure_path <= end)
        s, h = self.failure_path[inside], self.failure_depth[inside]
        if s.size < 2 or not s[-1] > s[0]:
            return math.nan
        return float((h[-1] - h[0]) / (s[-1] - s[0]))

    def to_summary(self) -> dict:
        """The ``wear`` block of ``summary.json``; non-finite numbers become ``None`` (``window: None`` is
        the unbounded window, ``steady_rate_estimate: None`` a divergent integral or none computed,
        ``damaged_depth: None`` an unbounded damaged zone)."""

        def num(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        return {
            "incubation_path": num(self.incubation_path),
            "first_layer_thickness": num(self.first_layer_thickness),
            "steady_rate": num(self.steady_rate),
            "steady_rate_estimate": num(self.steady_rate_estimate),
            "events": [dict(e) for e in self.events],
            "window": num(self.window),
            "threshold": float(self.threshold),
            "damaged_depth": num(self.damaged_depth),
            "resolution": int(self.resolution),
            "note": self.note,
        }


# ---------------------------------------------------------------------------------------------------
# the event-driven scheme
# ---------------------------------------------------------------------------------------------------
class _Run:
    """State, buffers and rate tables of one kinetics run (the scheme of the module docstring).

    ``q[n]``: damage of material node ``n`` (created on demand); ``t_front[j]``: path spent with the front
    in cell ``j``; ``t_inc``: path spent before the first failure; ``rate_inc[n]`` / ``rate_front[k]``:
    ``dQ/dS'`` of node ``n`` before the first failure / of the node ``k`` cells below a front.
    """

    def __init__(self, profile: DepthProfile, params: WearParameters) -> None:
        self.profile, self.params = profile, params
        plan = plan_grid(profile, params)
        self.reach, self.dz, self.k_active, self.k_window = plan.reach, plan.dz, plan.k_active, plan.k_window
        self.estimate = plan.estimate
        dz, expected, need = plan.dz, plan.expected, plan.nodes
        if need > MAX_NODES:  # known before any work: refuse now rather than after the doublings
            fit = (MAX_NODES - 4 * self.k_active - 64) * dz / (1.25 * self.estimate)
            raise KineticsTooLarge(
                f"wear kinetics would need about {need:.3g} material nodes (dz = {dz:.3g}, estimated wear "
                f"{expected:.3g} at rate {self.estimate:.3g} per unit path), more than {MAX_NODES}; "
                f"allowed: a path of at most about {fit:.3g}", fit if fit > 0 else None)
        nodes = int(min(MAX_NODES, need))
        self.q = np.zeros(nodes)
        self.t_front = np.zeros(nodes)
        self._tables(nodes)
        # history folded by blocks (windows longer than two blocks): far[n] = sum over the front cells
        # jj < folded of t_front[jj] rate_front[n - jj], kept for the nodes not yet created
        self.blocked = self.k_window > 2 * HISTORY_BLOCK
        self.far = np.zeros(nodes) if self.blocked else np.empty(0)
        self.folded = 0
        self.n_created, self.j, self.front = 0, 0, False
        self.s, self.t_inc = 0.0, 0.0
        self.ev_path: list[float] = []
        self.ev_node: list[int] = []
        self.ev_kind: list[int] = []

    def _tables(self, nodes: int) -> None:
        p, w, dz = self.params, float(self.params.window), self.dz
        z = dz * np.arange(nodes)
        self.rate_inc = damage_per_path(self.profile(z), p.m, p.spacing_ratio, p.threshold) * (z <= w)
        zeta = dz * np.maximum(np.arange(nodes) - 0.5, 0.0)  # node k cells below a front in [z_j, z_j + dz]
        inside = np.clip((w - zeta) / dz + 0.5, 0.0, 1.0) if math.isfinite(w) else np.ones(nodes)
        self.rate_front = damage_per_path(self.profile(zeta), p.m, p.spacing_ratio, p.threshold) * inside
        self.rate_front[0] = 0.0  # the failed surface node itself
        self.rate_front_reversed = self.rate_front[::-1].copy()
        with np.errstate(divide="ignore"):
            self.inv_front = 1.0 / self.rate_front[1 : self.k_active + 1]

    def _grow(self) -> None:
        old = self.q.size
        if old >= MAX_NODES:
            raise KineticsTooLarge(
                f"wear kinetics needs more than {MAX_NODES} material nodes (dz = {self.dz:.3g}) at path "
                f"{self.s:.4g}: lower the resolution or the path", self.s if self.s > 0 else None)
        new = min(MAX_NODES, 2 * old)
        self.q = np.concatenate((self.q, np.zeros(new - old)))
        self.t_front = np.concatenate((self.t_front, np.zeros(new - old)))
        self._tables(new)
        if self.blocked:
            self.far = np.concatenate((self.far, self._history(0, self.folded, old, new)))

    def _history(self, a: int, b: int, lo: int, hi: int) -> np.ndarray:
        """``sum_{a <= jj < b} t_front[jj] rate_front[n - jj]`` for nodes ``lo <= n < hi`` (``lo >= b``), by
        FFT convolution (rounding ~1e-16 of the largest term)."""
        if b <= a:
            return np.zeros(hi - lo)
        from scipy.signal import fftconvolve  # only long windows fold history (~0.5 s import otherwise)

        kernel = self.rate_front[lo - b + 1 : hi - a]  # rate_front[k], k = lo - (b - 1) .. hi - 1 - a
        full = fftconvolve(self.t_front[a:b], kernel)
        return full[b - a - 1 : b - a - 1 + hi - lo]

    def _fold(self) -> None:
        """Fold every completed block of front cells into ``far`` for the nodes not yet created."""
        while self.j >= self.folded + HISTORY_BLOCK:
            a, b = self.folded, self.folded + HISTORY_BLOCK
            self.far[self.n_created :] += self._history(a, b, self.n_created, self.far.size)
            self.folded = b

    def _create(self, upto: int) -> None:
        """Create nodes ``n_created .. upto`` (all below the surface) with their exact damage from the
        history so far: ``Q0 + t_inc rate_inc[n] + sum_jj t_front[jj] rate_front[n - jj]`` (the completed
        blocks of a long window from ``far``, the rest summed directly)."""
        n0, count = self.n_created, upto + 1 - self.n_created
        q = self.params.initial_damage + self.t_inc * self.rate_inc[n0 : upto + 1]
        first, stop = max(0, n0 - self.k_window), self.j + 1  # rate_front[k > k_window] = 0
        if self.blocked:
            self._fold()
            q += self.far[n0 : upto + 1]
            first = max(first, self.folded)
        if self.front and stop > first:
            last = self.rate_front.size - 1
            # row r of the window view holds rate_front[upto - r - jj] for jj = first .. stop - 1
            rows = sliding_window_view(self.rate_front_reversed, stop - first)
            rows = rows[last - upto + first : last - upto + first + count]
            q += (rows @ self.t_front[first:stop])[::-1]
        self.q[n0 : upto + 1] = q
        self.n_created = upto + 1

    def advance(self, budget: int | None) -> None:
        """Run until the path end or until ``budget`` more failures (``None``: no limit) have happened.

        Nodes are created ``CREATE_AHEAD`` (at least a zone length) ahead of need and updated with the
        examined ones. Once a front exists and no budget is set, the failures between two node creations
        run in the compiled :func:`_front_events` (the same arithmetic as the step below).
        """
        path_end, tol, k_act = float(self.params.path), FAILURE_TOLERANCE, self.k_active
        ahead = max(k_act, CREATE_AHEAD)
        done = 0
        while budget is None or done < budget:
            j = self.j
            lo, hi = (j + 1, j + k_act) if self.front else (0, k_act - 1)
            if hi >= self.n_created:
                while hi + ahead >= self.q.size:
                    self._grow()
                self._create(hi + ahead)
            if self.front and budget is None:
                if self._compiled(path_end, tol):
                    return
                continue
            q = self.q[lo : self.n_created]
            if self.front:
                rates = self.rate_front[1 : self.n_created - j]
                times = (1.0 - q[:k_act]) * self.inv_front
            else:
                rates = self.rate_inc[lo : self.n_created]
                with np.errstate(divide="ignore"):
                    times = (1.0 - q[:k_act]) / rates[:k_act]
            k = int(times.argmin())
            best = float(times[k])
            if not math.isfinite(best) or self.s + best > path_end:
                return
            q += best * rates
            q[k] = 1.0
            if self.front:
                self.t_front[j] += best
            else:
                self.t_inc += best
            self.s += best
            istar = lo + k
            if k + 1 < k_act and q[k + 1 : k_act].max() >= 1.0 - tol:  # simultaneous deeper failures
                istar = lo + k_act - 1 - int(np.argmax(q[k_act - 1 : k : -1] >= 1.0 - tol))
            delaminated = istar >= j + 2 if self.front else istar > j
            self.ev_path.append(self.s)
            self.ev_node.append(istar)
            self.ev_kind.append(_DELAMINATION if delaminated else _SURFACE)
            self.j, self.front = istar, True
            done += 1

    def _compiled(self, path_end: float, tol: float) -> bool:
        """Front failures by :func:`_front_events` until new nodes are needed; True at the path end."""
        ev_s, ev_n, ev_k = (np.empty(EVENT_CHUNK), np.empty(EVENT_CHUNK, np.int64),
                            np.empty(EVENT_CHUNK, np.int8))
        j, s, n, finished = _front_events(self.q, self.rate_front, self.inv_front, self.t_front, self.j,
                                          self.n_created, self.k_active, self.s, path_end, tol, ev_s, ev_n,
                                          ev_k)
        self.j, self.s = int(j), float(s)
        self.ev_path.extend(ev_s[:n].tolist())
        self.ev_node.extend(ev_n[:n].tolist())
        self.ev_kind.extend(ev_k[:n].tolist())
        return bool(finished)

    def examined_nodes(self) -> tuple[np.ndarray, np.ndarray]:
        """Material depths and damage of the nodes below the surface in the examined zone."""
        lo = self.j + 1 if self.front else self.j
        idx = np.arange(lo, min(lo + self.k_active, self.n_created))
        return idx * self.dz, self.q[idx].copy()


@nb.njit(cache=True)
def _front_events(q: np.ndarray, rate_front: np.ndarray, inv_front: np.ndarray, t_front: np.ndarray, j: int,
                  n_created: int, k_act: int, s: float, path_end: float, tol: float, ev_s: np.ndarray,
                  ev_n: np.ndarray, ev_k: np.ndarray) -> tuple[int, float, int, bool]:
    """Failures with a front, the arithmetic of :meth:`_Run.advance` (argmin taking the first NaN or the
    first minimum, like numpy), until the examined zone reaches past the created nodes, the event buffers
    are full, or the next failure lies beyond ``path_end``. Returns ``(j, s, events, finished)``."""
    n = 0
    while n < ev_s.size:
        lo = j + 1
        if j + k_act >= n_created:
            return j, s, n, False
        k, best = 0, (1.0 - q[lo]) * inv_front[0]
        if best == best:
            for i in range(1, k_act):
                tt = (1.0 - q[lo + i]) * inv_front[i]
                if tt != tt:
                    k, best = i, tt
                    break
                if tt < best:
                    k, best = i, tt
        if not (best < np.inf) or s + best > path_end:
            return j, s, n, True
        for i in range(lo, n_created):
            q[i] += best * rate_front[i - j]
        q[lo + k] = 1.0
        t_front[j] += best
        s += best
        istar = lo + k
        for i in range(k_act - 1, k, -1):  # simultaneous deeper failures: the deepest of them
            if q[lo + i] >= 1.0 - tol:
                istar = lo + i
                break
        ev_s[n], ev_n[n] = s, istar
        ev_k[n] = _DELAMINATION if istar >= j + 2 else _SURFACE
        j = istar
        n += 1
    return j, s, n, False


def run_kinetics(depth: np.ndarray, sigma_tilde: np.ndarray, params: WearParameters) -> WearResult:
    """Wear kinetics for the profile ``sigma_tilde(depth)`` (dimensionless; depth in length units below the
    current surface), to the path ``params.path``. Scheme, extension rules and outputs: module docstring."""
    profile = DepthProfile(depth, sigma_tilde)
    th = check_threshold(params.threshold)
    s_max = profile.peak(float(params.window))[1]
    common: dict = {"window": float(params.window), "threshold": th, "resolution": int(params.resolution)}
    if th >= s_max:
        text = (f"threshold {th:.6g} >= max sigma~_p {s_max:.6g} (within the window): no damage accrues, "
                "no wear")
        return WearResult(path=np.array([0.0, float(params.path)]), wear=np.zeros(2), events=[],
                          incubation_path=math.nan, first_layer_thickness=math.nan, steady_rate=math.nan,
                          steady_rate_estimate=0.0, damaged_depth=0.0, note=text, **common)
    run = _Run(profile, params)
    run.advance(1)
    residual_depth, residual_damage = run.examined_nodes()
    run.advance(None)
    n_ev = len(run.ev_path)
    s_ev = np.asarray(run.ev_path, dtype=float)
    h_ev = np.asarray(run.ev_node, dtype=float) * run.dz
    kind = np.asarray(run.ev_kind, dtype=np.int8)
    s_fail, h_fail = _failure_points(s_ev, h_ev, kind)
    path_end = float(params.path)
    path = np.concatenate(([0.0], s_fail, [path_end]))
    wear = np.concatenate(([0.0], h_fail, [h_fail[-1] if n_ev else 0.0]))
    note = None
    if n_ev:
        incubation = float(s_ev[0])
        first_layer = float(h_ev[0]) if kind[0] == _DELAMINATION else 0.0
    else:
        incubation = first_layer = math.nan
        s_star = params.spacing_ratio * (1.0 - params.initial_damage) / (s_max - th) ** params.m
        note = f"no failure before S' = {float(params.path):.6g} (incubation S'* = {s_star:.6g}): no wear yet"
    result = WearResult(
        path=path,
        wear=wear,
        events=_group_events(s_ev, h_ev, kind),
        incubation_path=incubation,
        first_layer_thickness=first_layer,
        steady_rate=math.nan,
        steady_rate_estimate=run.estimate,
        damaged_depth=run.reach,
        note=note,
        grid_spacing=run.dz,
        **common,
        residual_depth=residual_depth,
        residual_damage=residual_damage,
        failure_path=s_ev,
        failure_depth=h_ev,
    )
    result.steady_rate = result.rate_between((1.0 - LATE_FRACTION) * path_end, path_end)
    return result


#: Relative change of the number of delaminations under doubling above which :func:`resolution_check` calls a
#: train unresolved (far above the O(dz) change of a resolved train at the default resolution).
TRAIN_CHANGE = 0.25
#: Figures of :class:`WearResult` compared by :func:`resolution_check`.
CHECKED_FIGURES = ("incubation_path", "first_layer_thickness", "steady_rate", "final_wear")


def resolution_check(depth: np.ndarray, sigma_tilde: np.ndarray, params: WearParameters,
                     result: WearResult | None = None,
                     runner: Callable[[WearParameters], WearResult] | None = None) -> dict:
    """Rerun the kinetics at double ``params.resolution`` and report how much the reported figures move.

    ``result``: the run at ``params.resolution`` if already computed (else it is computed here); ``runner``:
    the kinetics to repeat (default :func:`run_kinetics` on the profile). Returns
    ``resolution`` and ``doubled`` (the two resolutions), ``differences``: for each of
    :data:`CHECKED_FIGURES` (``final_wear`` = h at the path end) the relative difference
    ``|x_2 - x_1| / |x_2|`` (0 when both are 0, ``None`` when either is undefined), ``delaminations``
    (count at each resolution), ``later_layer_thickness`` (mean thickness of the delaminations after the
    first, length, at each resolution; ``None`` without any), ``events_agree`` (the same event pattern: the
    sequence of event kinds with a train of consecutive delaminations counted as one, so that a periodic
    train whose period moves by a cell still agrees) and ``note`` (a sentence when the event pattern
    changes, when the number of delaminations changes by more than ``TRAIN_CHANGE`` (a grid-scale train),
    or when the doubled run cannot be made; else ``None``). The
    incubation path and first layer are exact at every resolution, so their differences are rounding;
    the late rate moves at the order of the midpoint rule (module docstring), event paths at ``O(dz)``.
    """
    fine_params = dataclasses.replace(params, resolution=2 * params.resolution)
    run = runner if runner is not None else (lambda p: run_kinetics(depth, sigma_tilde, p))
    coarse = result if result is not None else run(params)
    out: dict = {"resolution": int(params.resolution), "doubled": int(fine_params.resolution)}
    try:
        fine = run(fine_params)
    except RuntimeError as exc:
        out.update(differences=None, delaminations=None, later_layer_thickness=None, events_agree=None,
                   note=f"doubled-resolution check not run: {exc}")
        return out

    def figure(r: WearResult, name: str) -> float:
        return float(r.wear[-1]) if name == "final_wear" else float(getattr(r, name))

    def rel(a: float, b: float) -> float | None:
        if not (math.isfinite(a) and math.isfinite(b)):
            return None
        return 0.0 if a == b else abs(b - a) / abs(b) if b != 0.0 else None

    kinds = [[e["kind"] for e in r.events] for r in (coarse, fine)]
    n_del = [k.count("delamination") for k in kinds]
    agree = _pattern(kinds[0]) == _pattern(kinds[1])
    layers = [_later_layer(r) for r in (coarse, fine)]
    train_agrees = abs(n_del[1] - n_del[0]) <= TRAIN_CHANGE * max(n_del)
    note = None
    if not agree:
        note = (f"the event pattern changes under doubling ({n_del[0]} delaminations, {len(kinds[0])} events "
                f"at resolution {params.resolution}; {n_del[1]}, {len(kinds[1])} at "
                f"{fine_params.resolution}): the event sequence is not resolved, raise wear.resolution")
    elif not train_agrees:
        cells = layers[0] / coarse.grid_spacing
        note = (f"the train of delaminations is not resolved: {n_del[0]} at resolution {params.resolution} "
                f"(mean later layer {layers[0]:.3g} = {cells:.1f} cells), {n_del[1]} at "
                f"{fine_params.resolution}; raise wear.resolution for the layers (the rate differences above "
                "say whether the wear rate is resolved)")
    out.update(
        differences={n: rel(figure(coarse, n), figure(fine, n)) for n in CHECKED_FIGURES},
        delaminations=n_del,
        later_layer_thickness=[x if math.isfinite(x) else None for x in layers],
        events_agree=agree,
        note=note,
    )
    return out


def _later_layer(r: WearResult) -> float:
    """Mean thickness (length) of the delaminated layers after the first (NaN if there are none)."""
    later = [e["thickness"] for e in r.events[1:] if e["kind"] == "delamination"]
    return float(np.mean(later)) if later else math.nan


def _pattern(kinds: list[str]) -> list[str]:
    """Event kinds with runs of consecutive delaminations collapsed to one."""
    return [k for i, k in enumerate(kinds) if i == 0 or k != "delamination" or kinds[i - 1] != k]


def _failure_points(s_ev: np.ndarray, h_ev: np.ndarray, kind: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Wear-curve points of the failures: one per surface-wear step (the depth reached), two per
    delamination (the surface before and after the jump, at the same path)."""
    delam = kind == _DELAMINATION
    reps = np.where(delam, 2, 1)
    s_pts, h_pts = np.repeat(s_ev, reps), np.repeat(h_ev, reps)
    before = np.concatenate(([0.0], h_ev[:-1]))
    h_pts[(np.cumsum(reps) - reps)[delam]] = before[delam]
    return s_pts, h_pts


def _group_events(s_ev: np.ndarray, h_ev: np.ndarray, kind: np.ndarray) -> list[dict]:
    """Event dictionaries (module docstring): delaminations one by one, surface-wear steps in runs."""
    events: list[dict] = []
    run: dict | None = None
    start: tuple[float, float] | None = None  # where the front started: the last delamination
    h_prev = 0.0
    for s, h, k in zip(s_ev.tolist(), h_ev.tolist(), kind.tolist(), strict=True):
        if k == _DELAMINATION:
            run = None
            events.append({"kind": "delamination", "path": s, "depth": h, "path_end": s, "depth_end": h,
                           "thickness": h - h_prev})
            start = (s, h)
        else:
            if run is None:
                s0, h0 = start if start is not None else (s, h_prev)
                run = {"kind": "surface", "path": s0, "depth": h0}
                events.append(run)
            run.update(path_end=s, depth_end=h, thickness=h - run["depth"])
        h_prev = h
    return events
