"""``[sliding]``, ``[mesh]``, ``[stress]``, ``[wear]`` and ``[output]``."""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import (
    Field,
    field_validator,
)

from elastowear.scene.base import (
    AUTO_WINDOW,
    WANT_NAMES,
    WINDOW_ALLOWED,
    SceneSection,
    WantName,
    scene_error,
)
from wear import DEFAULT_RESOLUTION


class SlidingSpec(SceneSection):
    """``[sliding]``: total normal load (or, for a surface, the nominal pressure) and sliding speed (the
    rigid surface moves in +x)."""

    load: float = Field(0.12, gt=0.0, description="load > 0 (force, total on the whole system)")
    pressure: float | None = Field(None, gt=0.0, description="pressure > 0 (force/length^2, nominal: the "
                                   "load over the map's area; surfaces only, exclusive with load)")
    velocity: float = Field(1.25, ge=0.0, description="velocity >= 0 (length/time; 0 = fully relaxed limit)")


class MeshSpec(SceneSection):
    """``[mesh]``: cells across the expected contact diameter of one asperity; for a surface the map's
    pixels are the cells, interpolated ``refine`` times finer or averaged over ``coarsen`` x ``coarsen``."""

    cells: int = Field(48, ge=4, le=1024, description="an integer in [4, 1024]")
    refine: int = Field(1, ge=1, le=16, description="an integer in [1, 16] (surfaces only)")
    coarsen: int = Field(1, ge=1, le=64, description="an integer in [1, 64] (surfaces only)")


class StressSpec(SceneSection):
    """``[stress]``: depth range and resolution of the reduced-stress profile and the track ``y`` along which
    it and the XZ plane are taken (``None`` = automatic; physics.md §6, general asperity systems)."""

    depth: float | None = Field(None, gt=0.0, description="depth > 0 (length)")
    points: int | None = Field(None, ge=2, le=10000, description="an integer in [2, 10000]")
    track: float | None = Field(None, description="a finite y (length) of the line along which sigma~_p(z) "
                                "and the XZ plane are taken; absent: the most loaded asperity's y")


class WearSpec(SceneSection):
    """``[wear]``: damage law q = g (sigma_p/E_long - threshold)_+^m and the kinetics run (physics.md §6).

    ``window = "auto"`` (the default) resolves to ``AUTO_WINDOW`` without a threshold (the paper's law needs
    a window) and to ``inf`` with one (the threshold bounds the damaged zone): :meth:`window_used`.
    """

    g: float = Field(1.0, gt=0.0, description="g > 0 (1/time)")
    m: float = Field(0.3, gt=0.0, le=20.0, description="0 < m <= 20")
    cycle_time: float = Field(1.0, gt=0.0, description="cycle_time > 0 (time)")
    window: Annotated[float, Field(allow_inf_nan=True)] | Literal["auto"] = Field("auto",
                                                                                 description=WINDOW_ALLOWED)
    threshold: float = Field(0.0, ge=0.0, description="threshold >= 0 (sigma~_th: fatigue threshold over "
                                                      "E_long, the scale of sigma~_p; 0 = the paper's law)")
    initial_damage: float = Field(0.0, ge=0.0, lt=1.0, description="0 <= initial_damage < 1")
    path: float = Field(10.0, gt=0.0, description="path > 0 (S' = g N dt L')")
    resolution: int = Field(DEFAULT_RESOLUTION, ge=2, le=2000,
                            description="an integer in [2, 2000] (material-grid cells per half-decay depth)")
    thinning_tolerance: float = Field(0.02, gt=0.0, le=0.5,
                                      description="0 < thinning_tolerance <= 0.5 (a layer: the largest "
                                      "relative error of the interpolated wear-rate integrand at the "
                                      "mid-points of the solved remaining thicknesses)")
    thinning_min: float = Field(0.1, gt=0.0, lt=1.0,
                                description="0 < thinning_min < 1 (a layer: the smallest remaining thickness "
                                "solved, as a fraction of material.thickness)")
    thinning_solves: int = Field(40, ge=3, le=400,
                                 description="an integer in [3, 400] (a layer: the most profiles solved for "
                                 "the thinning, members and checks)")

    def window_used(self) -> float:
        """The damage window W (length) the kinetics use: ``window``, or for ``"auto"`` ``AUTO_WINDOW``
        without a threshold and ``inf`` with one."""
        if self.window == "auto":
            return math.inf if self.threshold > 0.0 else AUTO_WINDOW
        return float(self.window)

    @field_validator("window", mode="before")
    @classmethod
    def _window_value(cls, v: Any) -> Any:
        """"auto", a number > 0, inf, or the string "inf" (how an unbounded window is stored in JSON; no
        other spelling such as "Infinity"); one error naming the key otherwise."""
        if isinstance(v, str):
            text = v.strip()
            if text in ("inf", "+inf"):
                return math.inf
            if text.lower() == "auto":
                return "auto"
        elif isinstance(v, int | float) and not isinstance(v, bool) and v > 0.0:
            return float(v)
        raise scene_error("wear.window", repr(v), WINDOW_ALLOWED)


class OutputSpec(SceneSection):
    """``[output]``: which stages and files to produce."""

    want: list[WantName] = Field(
        default_factory=lambda: list(WANT_NAMES), description="a list of names from " + ", ".join(WANT_NAMES))

    @field_validator("want")
    @classmethod
    def _dedupe(cls, v: list[str]) -> list[str]:
        return list(dict.fromkeys(v))
