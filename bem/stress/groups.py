"""The reduced-stress profile of contacts far apart, group by group.

The profile ``max_x sigma_p(x, y, z)`` of one lattice bounding box costs ``O(nx ny)`` per depth, so two
contacts ``d`` apart cost ``d/h`` columns of mostly empty box. Patches whose boxes are farther apart than
the **separation** ``S = SEPARATION_FACTOR * max(deepest depth, largest patch side)`` interact only through
their far fields, so

* patches are grouped by single linkage: two patches whose boxes are closer than ``S`` (in x or y,
  Chebyshev gap) are in one group;
* each group's profile is computed on its own bounding box (:func:`reduced_stress_profile`), and at its
  maximising ``x`` the field of every other group is added: each other group as one cell of side ``h``
  carrying its total load at its load centroid (:func:`bem.stress.evaluate.stress_of_cells`; a point load
  to ``O((s/d)^2)`` of the far field, ``s`` the group's size: the dipole moment about the centroid
  vanishes);
* the profile of the whole is, at each depth, the largest of the groups' (with its ``x``).

Error (the rule's bound): the far field of the other groups changes over one group's window by at most
its size over the distance, ``<= 1/SEPARATION_FACTOR`` of itself, and between groups the summed far
fields stay below the near-field maximum (``z <= S/SEPARATION_FACTOR``), so the grouped profile differs
from the profile of the whole box by at most ``far / SEPARATION_FACTOR``, ``far`` the largest far-field
von Mises stress at the groups' maxima (:attr:`GroupedProfile.far_field`). One group: exactly
:func:`reduced_stress_profile`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bem.grid import PressurePatch
from bem.plan.box_groups import SEPARATION_FACTOR, group_boxes
from bem.stress.derived import ReducedStressProfile, reduced_stress_profile, von_mises
from bem.stress.evaluate import stress_at_points, stress_of_cells


def separation(patches: Sequence[PressurePatch], depth_max: float) -> float:
    """The grouping distance ``S`` (length) of the module docstring."""
    side = max(max(p.p.shape) * p.h for p in patches)
    return SEPARATION_FACTOR * max(float(depth_max), side)


@dataclass(frozen=True)
class GroupedProfile(ReducedStressProfile):
    """:class:`ReducedStressProfile` plus ``groups`` (their number) and ``far_field`` (length of depth:
    the largest far-field von Mises stress of the other groups at the maximum, unit of the pressure)."""

    groups: int = 1
    far_field: np.ndarray | None = None


def patch_boxes(patches: Sequence[PressurePatch]) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper corners (K, 2) of the patches' cell boxes (length)."""
    lo = np.array([[p.x0 - 0.5 * p.h, p.y0 - 0.5 * p.h] for p in patches])
    hi = np.array([[p.x0 + (p.p.shape[0] - 0.5) * p.h, p.y0 + (p.p.shape[1] - 0.5) * p.h] for p in patches])
    return lo, hi


def patch_groups(patches: Sequence[PressurePatch], depth_max: float) -> np.ndarray:
    """Group label of each patch for profiles and planes down to ``depth_max`` (length; module docstring)."""
    lo, hi = patch_boxes(patches)
    return group_boxes(lo, hi, separation(patches, depth_max))


def grouped_reduced_stress_profile(patches: Sequence[PressurePatch] | PressurePatch, nu: float,
                                   depths: np.ndarray, y: float = 0.0,
                                   depth_max: float | None = None) -> GroupedProfile:
    """``max_x sigma_p(x, y, z)`` (unit of the pressure) at ``depths`` (length, >= 0) along the track
    ``y`` (length), group by group (module docstring); the same result as :func:`reduced_stress_profile`
    for one group, the far-field-corrected maximum over the groups otherwise. ``depth_max`` (length,
    default ``max(depths)``) sets the grouping distance: pass the deepest depth of the whole profile when
    it is computed in chunks, so that every chunk is grouped alike.

    Cost: the groups' own boxes plus ``depths x groups^2`` far-field cells, not the box around all.
    """
    if isinstance(patches, PressurePatch):
        patches = [patches]
    depths = np.atleast_1d(np.asarray(depths, dtype=float))
    if depths.size == 0 or not np.all(np.isfinite(depths)):
        raise ValueError("depths must be finite and non-empty")
    labels = patch_groups(patches, float(depths.max() if depth_max is None else depth_max))
    n_groups = int(labels.max()) + 1
    if n_groups == 1:
        prof = reduced_stress_profile(patches, nu, depths, y=y)
        return GroupedProfile(depth=prof.depth, sigma_max=prof.sigma_max, x_of_max=prof.x_of_max,
                              groups=1, far_field=np.zeros_like(depths))
    members = [[p for p, g in zip(patches, labels, strict=True) if g == k] for k in range(n_groups)]
    loads = np.array([sum(p.load for p in m) for m in members])
    centroids = np.array([_centroid(m) for m in members])
    h = float(patches[0].h)
    best = np.full(depths.size, -np.inf)
    x_best = np.zeros(depths.size)
    far_best = np.zeros(depths.size)
    for k, group in enumerate(members):
        if not any(np.any(p.p != 0.0) for p in group):
            continue
        own = reduced_stress_profile(group, nu, depths, y=y)
        pts = np.column_stack([own.x_of_max, np.full(depths.size, float(y)), depths])
        others = np.arange(n_groups) != k
        far = stress_of_cells(centroids[others], loads[others], h, nu, pts)
        total = von_mises(stress_at_points(group, nu, pts) + far)
        better = total > best
        best[better], x_best[better] = total[better], own.x_of_max[better]
        far_best[better] = von_mises(far)[better]
    best[~np.isfinite(best)] = 0.0
    return GroupedProfile(depth=depths.copy(), sigma_max=best, x_of_max=x_best, groups=n_groups,
                          far_field=far_best)


def _centroid(group: Sequence[PressurePatch]) -> tuple[float, float]:
    """Load centroid (length) of a group of patches (its box centre when it carries no load)."""
    total = sum(p.load for p in group)
    if total <= 0.0:
        p = group[0]
        return (p.x0 + 0.5 * (p.p.shape[0] - 1) * p.h, p.y0 + 0.5 * (p.p.shape[1] - 1) * p.h)
    mx = sum(float(np.sum(p.p.sum(axis=1) * p.x)) * p.h**2 for p in group)
    my = sum(float(np.sum(p.p.sum(axis=0) * p.y)) * p.h**2 for p in group)
    return (mx / total, my / total)


def grouped_stress_on_xz_plane(patches: Sequence[PressurePatch], nu: float, x: np.ndarray, z: np.ndarray,
                               y: float = 0.0, depth_max: float | None = None) -> np.ndarray:
    """Stress ``(len(x), len(z), 6)`` (unit of the pressure) on the plane ``y`` (length) at ``x`` x ``z``
    (length): the groups whose boxes come within the grouping distance of ``[min x, max x]`` exactly
    (:func:`bem.stress.evaluate.stress_on_xz_plane`), every other group as its far field (one cell of its
    total load at its load centroid, :func:`bem.stress.evaluate.stress_of_cells`)."""
    from bem.stress.evaluate import stress_on_xz_plane

    x = np.atleast_1d(np.asarray(x, dtype=float))
    z = np.atleast_1d(np.asarray(z, dtype=float))
    dmax = float(z.max() if depth_max is None else depth_max)
    labels = patch_groups(patches, dmax)
    gap = separation(patches, dmax)
    lo, hi = patch_boxes(patches)
    near_patch = (hi[:, 0] > x.min() - gap) & (lo[:, 0] < x.max() + gap)
    near_groups = set(labels[near_patch].tolist())
    near = [p for p, g in zip(patches, labels, strict=True) if g in near_groups]
    out = np.asarray(stress_on_xz_plane(near, nu, x, z, y=y), dtype=float)
    far_groups = [g for g in range(int(labels.max()) + 1) if g not in near_groups]
    if far_groups:
        members = [[p for p, g in zip(patches, labels, strict=True) if g == k] for k in far_groups]
        loads = np.array([sum(p.load for p in m) for m in members])
        centroids = np.array([_centroid(m) for m in members])
        X, Z = np.meshgrid(x, z, indexing="ij")
        pts = np.column_stack([X.ravel(), np.full(X.size, float(y)), Z.ravel()])
        out = out + stress_of_cells(centroids, loads, float(patches[0].h), nu, pts).reshape(out.shape)
    return out
