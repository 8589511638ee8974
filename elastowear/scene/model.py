"""The whole scene (:class:`Scene`), its contact plan and the derived figures of ``summary.json``."""

from __future__ import annotations

import math
import unicodedata
from typing import Any

from pydantic import (
    Field,
    model_validator,
)

from bem.plan.regions import REGION_HALF_WIDTH, Plan, plan_regions
from bem.reference.hertz import Hertz
from elastowear.scene.asperities import AsperitiesSpec
from elastowear.scene.base import CELL_BUDGET, SceneSection, scene_error
from elastowear.scene.material import MaterialSpec
from elastowear.scene.resources import check_resources
from elastowear.scene.sections import MeshSpec, OutputSpec, SlidingSpec, StressSpec, WearSpec


class Scene(SceneSection):
    """One validated scene (all sections present, defaults filled in)."""

    title: str = Field("", description="a string")
    material: MaterialSpec = Field(default_factory=MaterialSpec, description="a table")
    asperities: AsperitiesSpec = Field(default_factory=AsperitiesSpec, description="a table")
    sliding: SlidingSpec = Field(default_factory=SlidingSpec, description="a table")
    mesh: MeshSpec = Field(default_factory=MeshSpec, description="a table")
    stress: StressSpec = Field(default_factory=StressSpec, description="a table")
    wear: WearSpec = Field(default_factory=WearSpec, description="a table")
    output: OutputSpec = Field(default_factory=OutputSpec, description="a table")

    @model_validator(mode="after")
    def _printable_title(self) -> Scene:
        """A title is one line of text: control characters (NUL, newline, escape, ...) are refused."""
        bad = [ch for ch in self.title if unicodedata.category(ch) == "Cc"]
        if bad:
            raise scene_error("title", repr(self.title[:40]), f"contains the control character {bad[0]!r}; "
                              "allowed: printable text on one line")
        return self

    @model_validator(mode="after")
    def _resources(self) -> Scene:
        check_resources(self)  # before anything that could overflow or plan a huge grid
        return self

    @model_validator(mode="after")
    def _whole_scene(self) -> Scene:
        n = self.asperities.n
        try:
            contact_plan(self)
        except ValueError as exc:
            text = str(exc)
            if text.startswith("cells"):
                per = max(4, int(math.sqrt(CELL_BUDGET / n) / REGION_HALF_WIDTH))
                raise scene_error(
                    "mesh.cells", self.mesh.cells,
                    f"the planned candidate grid for {n} asperities exceeds the budget of {CELL_BUDGET:.0e} "
                    f"cells ({text}); allowed for this scene: roughly mesh.cells <= {per}") from None
            if text.startswith("load"):
                raise scene_error("sliding.load", self.sliding.load, text.partition(": ")[2]) from None
            raise scene_error("asperities", "(the asperity system)", text) from None
        return self

    # -- helpers ----------------------------------------------------------------------------------
    def to_dict(self, json_safe: bool = False, resolved: bool = False) -> dict[str, Any]:
        """The resolved scene as plain data (keys as in the TOML; unset exclusive partners omitted).

        ``json_safe`` writes an unbounded ``wear.window`` as the string "inf" (strict JSON has no inf).
        ``resolved`` replaces a generated ``[asperities.random]`` field by its explicit ``positions``,
        ``radii`` and ``heights`` (so the scene reruns exactly; the generator spec is in ``derived``).
        """
        d = self.model_dump(by_alias=True, exclude_none=True)
        window = d["wear"]["window"]
        if json_safe and isinstance(window, float) and math.isinf(window):
            d["wear"]["window"] = "inf"
        if resolved and self.asperities.random is not None:
            asp = d["asperities"]
            asp.pop("random")
            asp.pop("radius", None)
            asp.update(self.asperities.resolved())
        return d


def contact_plan(scene: Scene) -> Plan:
    """The contact solver's initial plan of the scene (:func:`bem.plan.regions.plan_regions`; no contact
    solve,
    and its expected contacts are kept per asperity system: scene validation and resource checks call it)."""
    asp = scene.asperities
    return plan_regions(scene.material.build(), asp.radii_array(), asp.centres(), scene.sliding.load,
                        cells=scene.mesh.cells, velocity=scene.sliding.velocity, heights=asp.heights_array())


def planned_cells(scene: Scene) -> int:
    """Initial number of candidate cells of the contact solver's plan (:func:`contact_plan`)."""
    return contact_plan(scene).cells


def derived(scene: Scene) -> dict[str, Any]:
    """Derived quantities of a scene (in its units).

    Returns ``c_eff``, ``E``, ``E_long``, ``G_long`` (moduli), ``P_prime = P/(G_long r^2)``,
    ``V_prime = V/r``, ``deborah`` (list ``V lambda_j / a_long``, a_long = long-term Hertz radius for the load
    per asperity), ``hertz_long`` / ``hertz_instantaneous`` (``a``, ``p0``, ``approach`` for the load per
    asperity), plus ``n_asperities``, ``load_per_asperity``, ``spacing_ratio`` (L'), ``planned_cells`` and
    ``resources`` (the estimates of :func:`check_resources`), and the material keys of
    :meth:`MaterialSpec.derived` (``creep``, ``relaxation``, ``conversion``, ``dma_fit``, ``a_T``,
    ``temperature``)). For unequal systems also ``expected_loads`` (the plan's estimate per asperity,
    force) and ``expected_touching``; for a generated field ``random_field`` (the generator spec; the drawn
    field is in ``scene.asperities``); r is the mean radius when the radii differ.
    """
    mat = scene.material.build()
    asp = scene.asperities
    r, n = asp.mean_radius(), asp.n
    load, v = scene.sliding.load, scene.sliding.velocity
    h_long = Hertz(load / n, r, mat.E_star_long)
    h_inst = Hertz(load / n, r, mat.E_star)
    groups = mat.paper_groups(r, load, v)
    plan = contact_plan(scene)
    out = {
        **scene.material.derived(),
        "c_eff": mat.c_eff,
        "E": mat.E,
        "E_long": mat.E_long,
        "G_long": mat.G_long,
        "P_prime": groups["P_prime"],
        "V_prime": groups["V_prime"],
        "deborah": mat.deborah(v, h_long.a).tolist(),
        "hertz_long": h_long.as_dict(),
        "hertz_instantaneous": h_inst.as_dict(),
        "n_asperities": n,
        "load_per_asperity": load / n,
        "spacing_ratio": asp.spacing_ratio(),
        "planned_cells": plan.cells,
        "resources": check_resources(scene),
    }
    if not asp.uniform:
        out["expected_loads"] = plan.shares.tolist()
        out["expected_touching"] = int((plan.shares > 0).sum())
    if asp.random is not None:
        out["random_field"] = asp.random.model_dump()
    return out


# -- resource and range limits (checked before any work) -------------------------------------------------
