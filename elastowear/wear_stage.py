"""The wear stage of an asperity (or layer) scene: the kinetics of physics.md §6 on the stress profile,
their resolution check, and for a layer the end at its base (:mod:`wear.worn_through`)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from elastowear.errors import SceneError
from elastowear.output.files import check_finite
from elastowear.scene import Scene


def stage_wear(scene: Scene, profile: Mapping[str, np.ndarray]) -> tuple[Any, dict[str, Any]]:
    from wear.kinetics import KineticsTooLarge, WearParameters, resolution_check, run_kinetics

    w = scene.wear
    thickness = scene.material.build().thickness
    # a layer: the damage window ends at the base (the profile does), its thinning is not modelled
    window = w.window_used() if thickness is None else min(w.window_used(), thickness)
    params = WearParameters(g=w.g, m=w.m, cycle_time=w.cycle_time, window=window,
                            initial_damage=w.initial_damage, path=w.path,
                            spacing_ratio=scene.asperities.spacing_ratio(), resolution=w.resolution,
                            threshold=w.threshold)
    try:
        result = run_kinetics(profile["depth"], profile["sigma_tilde"], params)
    except KineticsTooLarge as exc:  # the path the scene asks for is beyond the kinetics' node budget
        raise SceneError(f"wear.path = {w.path!r}: {exc}") from None
    check_finite("wear.path", result.path)
    check_finite("wear.wear", result.wear)
    summary = dict(result.to_summary())
    summary["resolution_check"] = resolution_check(profile["depth"], profile["sigma_tilde"], params, result)
    if thickness is not None:
        from wear.worn_through import end_at_depth

        result = end_at_depth(result, thickness)
        summary.update({k: v for k, v in result.to_summary().items() if k in ("events", "steady_rate",
                                                                              "incubation_path")})
        summary["worn_through"] = any(e["kind"] == "worn_through" for e in result.events)
        summary["layer_note"] = ("the profile of the layer's initial thickness, the damage window ended at "
                                 "its base; the stress change as the layer wears thin is not modelled")
    check_finite("wear", summary)
    return result, summary
