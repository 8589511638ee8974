"""The profile family of a layer that wears thin (:mod:`wear.thinning`): the contact and the reduced-stress
profile solved again at smaller remaining thicknesses (same material, load, sliding, mesh and track),
chosen by :func:`wear.thinning.refine_family` to the scene's ``wear.thinning_tolerance``. Only a layer
scene that asks for wear gets here (the pipeline's wear stage)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from elastowear.errors import SceneError
from elastowear.output.files import NumericalError, check_finite
from elastowear.scene import Scene
from elastowear.scene.model import LAYER_MIN_CELLS

#: Depths added (geometric) below the scene's profile when it ends above the base.
BASE_POINTS = 40
#: Depth, in lattice cells, from which interpolation errors are compared: the layer's stress on the lattice
#: carries an alias error ~ exp(-pi z / h) of the pressure (:mod:`bem.layer.profile`), 4 % at one cell and
#: 0.2 % at two, so nearer the surface the direct solves themselves jitter with the thickness.
RESOLVED_CELLS = 2


def smallest_thickness(scene: Scene, h: float) -> float:
    """The smallest remaining thickness solved (length): ``wear.thinning_min`` of the layer's thickness,
    at least ``LAYER_MIN_CELLS`` cells of the contact's lattice (``h``, length: the grid resolves no
    thinner layer)."""
    t = scene.material.build().thickness
    if t is None:
        raise ValueError("smallest_thickness: the scene is a half-space (no material.thickness)")
    return max(scene.wear.thinning_min * t, LAYER_MIN_CELLS * h)


def layer_solver(scene: Scene, h: float, a_ref: float, track: float, E_long: float) -> Any:
    """``solve(t_r) -> (depth, sigma_tilde)``: the contact of the scene on a layer of remaining thickness
    ``t_r`` (length) and its profile ``sigma_p / E_long`` (dimensionless) along ``track`` (length) from the
    surface to the base, at ``stress.points`` depths graded like the scene's profile. ``h``: the cell of
    the scene's lattice, ``a_ref`` (length) the expected contact radius its plan sized ``h`` from (the thinner
    layers are solved on the same lattice)."""
    from bem.layer.profile import layer_reduced_profile
    from bem.plan.regions import lattice_origin, plan_regions
    from bem.solver.contact import ContactError, solve_contact
    from bem.stress import default_depths

    mat, asp, sl = scene.material.build(), scene.asperities, scene.sliding
    centres = asp.centres()

    def solve(t_r: float) -> tuple[np.ndarray, np.ndarray]:
        layer = dataclasses.replace(mat, thickness=float(t_r))
        try:
            # The planner sizes h from the layer's expected contact, which shrinks as the layer thins:
            # the cells across it that give the scene's h (the same lattice at every thickness).
            plan = plan_regions(layer, asp.radii_array(), centres - lattice_origin(centres), sl.load,
                                cells=scene.mesh.cells, velocity=sl.velocity, heights=asp.heights_array())
            cells = scene.mesh.cells * plan.a_ref / a_ref
            sol = solve_contact(layer, asp.radii_array(), centres, sl.load, sl.velocity,
                                cells=cells, method="fast", tol=1e-8, heights=asp.heights_array())
        except ContactError as exc:
            raise NumericalError(f"contact solver (layer worn to a thickness of {t_r:.4g}): {exc}") from exc
        except ValueError as exc:  # the contact grows past the cell budget on the thinner layer
            raise SceneError(f"material.thickness = {mat.thickness!r}: the layer worn to {t_r:.4g}: {exc}") \
                from None
        if abs(sol.h - h) > 1e-9 * h:
            raise NumericalError(f"internal: the layer of thickness {t_r:.4g} was solved on cells of "
                                 f"{sol.h:.6g}, the scene's on {h:.6g}")
        a = float(np.sqrt(max(s.contact_area for s in sol.asperities) / np.pi))
        depth = np.asarray(default_depths(a, depth=float(t_r), points=scene.stress.points), dtype=float)
        sigma, _ = layer_reduced_profile(sol.patches, scene.material.nu, depth, track, float(t_r), mat.base)
        sigma = np.asarray(sigma, dtype=float) / E_long
        check_finite(f"wear.thinning.profile (thickness {t_r:.4g})", sigma)
        return depth, sigma

    return solve


def profile_family(scene: Scene, sol: Any, contact: Mapping[str, Any], profile: Mapping[str, np.ndarray],
                   E_long: float, progress: bool) -> tuple[Any, Any]:
    """The :class:`wear.thinning.ProfileFamily` and :class:`wear.thinning.FamilyReport` of a layer scene:
    the scene's own profile (continued to the base on its contact, ``BASE_POINTS`` depths, when it ends
    above it) and the thinner layers ``refine_family`` asks for, their errors compared from ``RESOLVED_CELLS``
    cells of the lattice down. A progress bar counts the
    solves."""
    from elastowear.pipeline import _bar, track_of
    from wear.thinning import refine_family

    w = scene.wear
    t = scene.material.build().thickness
    if t is None:
        raise ValueError("profile_family: the scene is a half-space (no material.thickness)")
    track = track_of(scene, contact)
    solve = layer_solver(scene, float(sol.h), float(sol.plan.a_ref), track, E_long)
    depth, sigma = np.asarray(profile["depth"], float), np.asarray(profile["sigma_tilde"], float)
    if depth[-1] < t * (1.0 - 1e-12):  # the scene's profile, continued to the base on the same contact
        from bem.layer.profile import layer_reduced_profile

        extra = np.geomspace(float(depth[-1]), t, BASE_POINTS + 1)[1:]
        more, _ = layer_reduced_profile(sol.patches, scene.material.nu, extra, track, t,
                                        scene.material.build().base)
        depth = np.concatenate((depth, extra))
        sigma = np.concatenate((sigma, np.asarray(more, dtype=float) / E_long))
        check_finite("wear.thinning.profile (to the base)", sigma)
    top = (depth, sigma)
    with _bar(progress, "layer thinning (profiles solved)", total=w.thinning_solves) as bar:
        return refine_family(solve, t, smallest_thickness(scene, float(sol.h)), w.thinning_tolerance,
                             w.thinning_solves, w.m, w.window_used(), w.threshold, top=top,
                             resolved=RESOLVED_CELLS * float(sol.h), progress=lambda n: bar.update(1))
