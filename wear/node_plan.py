"""The wear kinetics' material grid, planned before any work (:func:`planned_nodes`): the cell size, the
examined zone and the nodes a run to the path end needs, from the profile and the window-integral rate."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from wear.damage import window_rate
from wear.profile import DepthProfile, check_threshold

if TYPE_CHECKING:
    from wear.kinetics import WearParameters


@dataclass(frozen=True)
class PlanParameters:
    """The fields of :class:`wear.kinetics.WearParameters` the plan reads (for planning without importing
    the kinetics, which load numba): damage law ``g`` (1/time), ``m``, ``cycle_time`` (time), ``window``
    (length), ``initial_damage``, ``path`` (S'), ``spacing_ratio`` (L'), ``resolution`` (cells per
    half-decay depth), ``threshold``."""

    g: float
    m: float
    cycle_time: float
    window: float
    initial_damage: float
    path: float
    spacing_ratio: float
    resolution: int
    threshold: float = 0.0

#: Largest material grid (nodes) the kinetics will allocate before giving up.
MAX_NODES = 1 << 22


@dataclass(frozen=True)
class NodePlan:
    """The kinetics' grid before any work: ``dz`` (length), ``reach`` (the effective window, length),
    ``k_active``/``k_window`` (cells), ``estimate`` (window-integral rate dh/dS'), ``expected`` (wear at
    the path end, length) and ``nodes`` (material nodes the run needs, compared with ``MAX_NODES``)."""

    dz: float
    reach: float
    k_active: int
    k_window: int
    estimate: float
    expected: float
    nodes: float


def plan_grid(profile: DepthProfile, params: WearParameters | PlanParameters) -> NodePlan:
    """The :class:`NodePlan` of a run of the kinetics on ``profile`` with ``params`` (no allocation)."""
    window, th = float(params.window), check_threshold(params.threshold)
    z_peak, _ = profile.peak(window)
    reach = min(window, profile.damaged_depth(th))  # effective window: W or the damaged zone
    dz = profile.half_decay_depth(th) / params.resolution
    if z_peak > 0.0:
        dz = z_peak / max(1, round(z_peak / dz))
    zeta_active = min(profile.monotone_depth, reach + dz)
    k_active = int(math.floor(zeta_active / dz + 0.5)) + 2
    k_window = int(math.floor(reach / dz + 0.5)) + 1 if math.isfinite(reach) else MAX_NODES
    estimate = window_rate(profile.depth, profile.sigma, params.m, params.g, params.cycle_time,
                           params.initial_damage, window, params.spacing_ratio, th)
    expected = estimate * params.path if math.isfinite(estimate) else 0.0
    return NodePlan(dz=dz, reach=reach, k_active=k_active, k_window=k_window, estimate=estimate,
                    expected=expected, nodes=1.25 * expected / dz + 4 * k_active + 64)


def planned_nodes(depth: np.ndarray, sigma_tilde: np.ndarray,
                  params: WearParameters | PlanParameters) -> NodePlan:
    """The material grid :func:`run_kinetics` would plan for this profile (no run; cheap): compare
    ``nodes`` with ``MAX_NODES`` to know before any work whether the run fits."""
    return plan_grid(DepthProfile(depth, sigma_tilde), params)
