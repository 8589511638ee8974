"""Checks of the stress and wear stages' inputs before any work, each naming its own key.

* ``stress.depth`` at least one contact-grid cell ``h``: a profile shallower than a cell of the piecewise-
  constant pressure resolves nothing of its stress field (and drives the kinetics' grid, which follows the
  profile's depth scale, to a cell size of the same order).
* ``stress.track`` within ``TRACK_REACH_RADII`` Hertz radii plus the profile depth of some asperity's y: a
  line farther out sees no stress the profile can resolve (the field of a contact decays like 1/distance^2;
  the profile's maximum over x would be rounding).
* The wear kinetics' material grid, estimated from the long-term elastic Hertz profile on the axis of one
  asperity (the sliding contact is stiffer, so its profile and the grid it needs are at least as large):
  a run that would exceed :data:`wear.kinetics.MAX_NODES` is refused naming ``wear.initial_damage`` when
  ``1/(1 - initial_damage)`` alone takes it over (the rate scales so), else ``wear.path``. The kinetics
  check again on the solved profile.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np

from bem.reference.hertz import Hertz
from bem.reference.hertz_stress import hertz_cylindrical
from elastowear.scene.base import scene_error
from wear.node_plan import MAX_NODES, PlanParameters, planned_nodes

if TYPE_CHECKING:
    from elastowear.scene.model import Scene

#: Reach of a track beyond the nearest asperity centre, in long-term Hertz radii (plus the profile depth).
TRACK_REACH_RADII = 10.0
#: The automatic profile depth in contact radii: ``bem.stress.derived.DEFAULT_DEPTH_RADII`` (not imported
#: here: bem.stress loads numba, which validating a scene must not; a test checks that the two agree).
DEFAULT_DEPTH_RADII = 10.0
#: Depths of the Hertz estimate profile (graded as the pipeline's: ``z = l sinh(s asinh(depth/l))``).
ESTIMATE_POINTS = 200


def _von_mises_rz(s: np.ndarray) -> np.ndarray:
    """Von Mises stress of axisymmetric ``(sigma_r, sigma_theta, sigma_z, tau_rz)`` (stress)."""
    sr, st, sz, trz = (s[..., k] for k in range(4))
    return np.sqrt(0.5 * ((sr - st) ** 2 + (st - sz) ** 2 + (sz - sr) ** 2) + 3.0 * trz**2)


def profile_depth(scene: Scene, a: float) -> float:
    """The deepest point (length) of the stress profile the pipeline takes for contact radius ``a``:
    ``stress.depth``, or ``DEFAULT_DEPTH_RADII a`` widened to a finite damage window when wear is run."""
    if scene.stress.depth is not None:
        return float(scene.stress.depth)
    window = scene.wear.window_used()
    depth = DEFAULT_DEPTH_RADII * a
    if "wear" in scene.output.want and math.isfinite(window):
        depth = max(depth, window)
    return depth


def check_stage_inputs(scene: Scene, h: float, hertz_long: Hertz) -> dict[str, float]:
    """Raise the scene validation error for ``stress.depth``, ``stress.track``, ``wear.initial_damage`` or
    ``wear.path`` (module docstring); ``h`` is the contact-grid cell (length), ``hertz_long`` the long-term
    Hertz contact of the load per asperity. Returns ``wear_nodes`` (the estimated material nodes, 0 when
    wear is not run)."""
    want = scene.output.want
    stress_wanted = any(w in want for w in ("stress_profile", "stress_xz", "wear"))
    depth = scene.stress.depth
    if stress_wanted and depth is not None and depth < h:
        raise scene_error("stress.depth", depth, f"shallower than one contact-grid cell (h = {h:.4g} at "
                           f"mesh.cells = {scene.mesh.cells}): the profile would resolve nothing of the "
                           f"stress field; allowed: stress.depth >= {h:.4g}")
    a = hertz_long.a
    track = scene.stress.track
    if stress_wanted and track is not None:
        y = scene.asperities.centres()[:, 1]
        reach = TRACK_REACH_RADII * a + profile_depth(scene, a)
        gap = float(np.min(np.abs(y - track)))
        if not gap <= reach:
            raise scene_error("stress.track", track,
                               f"the line y = {track:g} passes {gap:.4g} from the nearest asperity centre; "
                               f"allowed: within {reach:.4g} of an asperity's y (asperity y from "
                               f"{y.min():.4g} to {y.max():.4g}; {TRACK_REACH_RADII:g} Hertz radii plus the "
                               "profile depth)")
    if "wear" not in want:
        return {"wear_nodes": 0.0}
    depth_end = profile_depth(scene, a)
    grading = 0.25 * a
    z = grading * np.sinh(np.linspace(0.0, 1.0, scene.stress.points or ESTIMATE_POINTS)
                          * np.arcsinh(depth_end / grading))
    sigma = _von_mises_rz(hertz_cylindrical(np.zeros_like(z), z, a, hertz_long.p0, scene.material.nu))
    sigma_tilde = sigma / scene.material.build().E_long
    w = scene.wear
    params = PlanParameters(g=w.g, m=w.m, cycle_time=w.cycle_time, window=w.window_used(),
                            initial_damage=w.initial_damage, path=w.path,
                            spacing_ratio=scene.asperities.spacing_ratio(), resolution=w.resolution,
                            threshold=w.threshold)
    try:
        plan = planned_nodes(z, sigma_tilde, params)
    except ValueError:  # a profile the kinetics refuse (e.g. below the threshold): the run reports it
        return {"wear_nodes": 0.0}
    if plan.nodes <= MAX_NODES:
        return {"wear_nodes": float(plan.nodes)}
    fixed = plan.nodes - 1.25 * plan.expected / plan.dz
    expected_max = max(0.0, (MAX_NODES - fixed) * plan.dz / 1.25)
    fresh = planned_nodes(z, sigma_tilde, dataclasses.replace(params, initial_damage=0.0))
    if w.initial_damage > 0.0 and fresh.nodes <= MAX_NODES:
        q_max = 1.0 - fresh.expected / expected_max if expected_max > 0 else 0.0
        raise scene_error("wear.initial_damage", w.initial_damage,
                           f"the wear rate grows as 1/(1 - initial_damage): wear.path = {w.path:g} would "
                           f"need about {plan.nodes:.3g} material nodes (estimated from the long-term Hertz "
                           f"profile), more than {MAX_NODES}; allowed here: initial_damage <= "
                           f"{max(q_max, 0.0):.6g} (or a shorter wear.path)")
    path_max = w.path * expected_max / plan.expected if plan.expected > 0 else 0.0
    raise scene_error("wear.path", w.path,
                       f"wear kinetics would need about {plan.nodes:.3g} material nodes (dz = {plan.dz:.3g}, "
                       f"estimated from the long-term Hertz profile), more than {MAX_NODES}; allowed: a path "
                       f"of at most about {path_max:.3g}")
