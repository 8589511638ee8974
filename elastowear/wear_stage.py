"""The wear stage of an asperity (or layer) scene: the kinetics of physics.md §6 on the stress profile and
their resolution check; for a layer the profile follows the remaining thickness as the layer wears thin
(:mod:`wear.thinning`, on the family :mod:`elastowear.thinning_stage` solves) and the curve ends at the
base (:mod:`wear.worn_through`)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from elastowear.errors import SceneError
from elastowear.output.files import check_finite
from elastowear.scene import Scene


def stage_wear(scene: Scene, profile: Mapping[str, np.ndarray],
               family: tuple[Any, Any] | None = None) -> tuple[Any, dict[str, Any]]:
    """The wear result and the summary's ``wear`` block. ``family``: for a layer, the
    :class:`wear.thinning.ProfileFamily` and its :class:`wear.thinning.FamilyReport`
    (:func:`elastowear.thinning_stage.profile_family`); ignored for a half-space."""
    from wear.kinetics import KineticsTooLarge, WearParameters, resolution_check, run_kinetics

    w = scene.wear
    thickness = scene.material.build().thickness
    params = WearParameters(g=w.g, m=w.m, cycle_time=w.cycle_time, window=w.window_used(),
                            initial_damage=w.initial_damage, path=w.path,
                            spacing_ratio=scene.asperities.spacing_ratio(), resolution=w.resolution,
                            threshold=w.threshold)
    runs: list[Any] = []
    if thickness is None:
        def runner(p: WearParameters) -> Any:
            return run_kinetics(profile["depth"], profile["sigma_tilde"], p)
    else:
        from wear.thinning import family_summary, run_thinning_kinetics

        if family is None:
            raise ValueError("stage_wear: a layer needs its profile family (elastowear.thinning_stage)")

        def runner(p: WearParameters) -> Any:
            runs.append(run_thinning_kinetics(family[0], float(thickness), p))
            return runs[-1]
    try:
        result = runner(params)
    except KineticsTooLarge as exc:  # the path the scene asks for is beyond the kinetics' node budget
        raise SceneError(f"wear.path = {w.path!r}: {exc}") from None
    check_finite("wear.path", result.path)
    check_finite("wear.wear", result.wear)
    summary = dict(result.to_summary())
    summary["resolution_check"] = resolution_check(profile["depth"], profile["sigma_tilde"], params, result,
                                                   runner=runner)
    if thickness is not None and family is not None:
        summary["worn_through"] = any(e["kind"] == "worn_through" for e in result.events)
        summary["thinning"] = family_summary(family[0], family[1], float(thickness))
        through = [next((e["path"] for e in r.events if e["kind"] == "worn_through"), None) for r in runs]
        summary["thinning"]["worn_through_path"] = through[:2] + [None] * (2 - len(through[:2]))
    check_finite("wear", summary)
    return result, summary
