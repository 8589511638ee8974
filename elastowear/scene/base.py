"""Shared pieces of the scene model: output names, exclusive key groups, the section base class."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
)
from pydantic_core import PydanticCustomError

from bem.plan.regions import MAX_CELLS

#: One stage / output name of ``[output] want``.
WantName = Literal["contact", "stress_profile", "stress_xz", "wear", "vtk", "plots"]
#: The stage / output names ``[output] want`` accepts (the values of :data:`WantName`, in execution order).
WANT_NAMES: tuple[WantName, ...] = ("contact", "stress_profile", "stress_xz", "wear", "vtk", "plots")
#: The damage window (length) ``wear.window = "auto"`` means without a fatigue threshold.
AUTO_WINDOW = 2.0
#: What ``wear.window`` accepts (its error message).
WINDOW_ALLOWED = (f'window > 0 (length; inf = unbounded) or "auto" ({AUTO_WINDOW:g} without a threshold, '
                  "inf with one)")
#: Total candidate cells above which a scene is rejected (naming ``mesh.cells``): the solver's own guard.
CELL_BUDGET = MAX_CELLS

#: Exclusive key groups per section: giving keys from both sides of a pair is an error.
EXCLUSIVE: dict[str, list[tuple[tuple[str, ...], tuple[str, ...]]]] = {
    "material": [(("E",), ("E_long",)), (("creep",), ("c", "lambdas")),
                 (("relaxation",), ("dma", "dma_terms_per_decade", "dma_max_misfit")),
                 (("relaxation", "dma", "dma_terms_per_decade", "dma_max_misfit"),
                  ("E", "E_long", "creep", "c", "lambdas")),
                 (("wlf",), ("arrhenius",))],
    "asperities": [(("positions",), ("count", "spacing")), (("radius",), ("radii",)),
                   (("random",), ("count", "spacing", "positions", "heights", "radii"))],
    "sliding": [(("load",), ("pressure",))],
}




def scene_error(key: str, value: Any, allowed: str) -> PydanticCustomError:
    """A validation error that :func:`_format_errors` renders as ``key = value: allowed``."""
    return PydanticCustomError("scene", "{key} = {value}: {allowed}", {"key": key, "value": value,
                                                                      "allowed": allowed})


class SceneSection(BaseModel):
    """Common configuration: unknown keys rejected, no type coercion, no NaN/inf unless a field allows it."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)
