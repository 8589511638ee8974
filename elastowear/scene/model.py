"""The whole scene (:class:`Scene`), its contact plan and the derived figures of ``summary.json``."""

from __future__ import annotations

import math
import unicodedata
from typing import TYPE_CHECKING, Any

from pydantic import (
    Field,
    PrivateAttr,
    model_validator,
)

from bem.plan.regions import REGION_HALF_WIDTH, Plan, lattice_origin, plan_regions
from bem.reference.hertz import Hertz
from elastowear.scene.asperities import AsperitiesSpec
from elastowear.scene.base import CELL_BUDGET, SceneSection, scene_error
from elastowear.scene.material import MaterialSpec
from elastowear.scene.resources import check_resources
from elastowear.scene.sections import MeshSpec, OutputSpec, SlidingSpec, StressSpec, WearSpec
from elastowear.scene.surface import (
    READ_KEY,
    check_surface_resources,
    prepare_surface,
    summit_asperities,
    surface_load,
)

if TYPE_CHECKING:
    from elastowear.topography import PreparedSurface


#: Fewest cells of the contact's lattice across a layer's thickness: its stress and its kernel's correction
#: vary on the scale of the thickness, which the grid must resolve.
LAYER_MIN_CELLS = 4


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
    surface: dict[str, Any] | None = Field(None, description="a table ([surface], docs/scene-format.md)")
    _surface: PreparedSurface | None = PrivateAttr(None)

    @model_validator(mode="before")
    @classmethod
    def _surface_or_asperities(cls, data: Any) -> Any:
        if isinstance(data, dict):
            if "surface" in data and "asperities" in data:
                raise scene_error("surface", "given together with [asperities]",
                                  "a scene has either [asperities] or [surface], not both")
            sliding = data.get("sliding")
            if isinstance(sliding, dict) and "pressure" in sliding:
                if "load" in sliding:
                    raise scene_error("sliding.pressure", sliding["pressure"],
                                      "give either sliding.load or sliding.pressure, not both")
                if "surface" not in data:
                    raise scene_error("sliding.pressure", sliding["pressure"],
                                      "a nominal pressure needs a [surface] (its area); for asperities "
                                      "give sliding.load")
            mesh = data.get("mesh")
            if isinstance(mesh, dict) and "surface" not in data:
                for key in ("refine", "coarsen"):
                    if mesh.get(key, 1) != 1:
                        raise scene_error(f"mesh.{key}", mesh[key], "applies to a [surface] only")
        return data

    @model_validator(mode="after")
    def _prepare_surface(self) -> Scene:
        if self.surface is None:
            return self
        if self.mesh.refine > 1 and self.mesh.coarsen > 1:
            raise scene_error("mesh.refine", self.mesh.refine, "give mesh.refine or mesh.coarsen, not both")
        self._surface = prepared = prepare_surface(self.surface, self.mesh.refine, self.mesh.coarsen)
        self.sliding.load = surface_load(prepared, self.sliding.load, self.sliding.pressure)
        if prepared.model == "summits":
            self.asperities = AsperitiesSpec.model_validate(summit_asperities(prepared))
        return self

    @property
    def prepared_surface(self) -> PreparedSurface | None:
        """The height map of a ``[surface]`` scene, read and prepared at validation (``None`` otherwise)."""
        return self._surface

    @property
    def is_map(self) -> bool:
        """Whether the contact is solved on the full height map (a ``[surface]`` with ``model = "full"``)."""
        return self._surface is not None and self._surface.model == "full"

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
        if self.is_map:
            assert self._surface is not None
            check_surface_resources(self._surface)
            return self
        check_resources(self)  # before anything that could overflow or plan a huge grid
        return self

    @model_validator(mode="after")
    def _whole_scene(self) -> Scene:
        if self.is_map:
            return self
        n = self.asperities.n
        try:
            plan = contact_plan(self)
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
        t = self.material.thickness
        if t is not None and t < LAYER_MIN_CELLS * plan.h:
            need = LAYER_MIN_CELLS * plan.h
            raise scene_error("material.thickness", t,
                              f"the layer is {t / plan.h:.3g} cells of size h = {plan.h:.4g} thick "
                              f"(mesh.cells = {self.mesh.cells}); the grid resolves a layer of at least "
                              f"{LAYER_MIN_CELLS} cells: allowed: thickness >= {need:.4g}, or a larger "
                              "mesh.cells")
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
        if self.surface is None:
            d["mesh"].pop("refine", None)
            d["mesh"].pop("coarsen", None)
        else:
            d.pop("asperities", None)
            if resolved and self._surface is not None:
                d["surface"] = {**self.surface, READ_KEY: self._surface.report}
            if "pressure" in d["sliding"]:  # resolved: the load it gave; else the pressure as given
                d["sliding"].pop("pressure" if resolved else "load")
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
    centres = asp.centres()
    # in the solver's lattice frame (bem.solver.contact.solve_contact), so that the planned h is the solve's
    return plan_regions(scene.material.build(), asp.radii_array(), centres - lattice_origin(centres),
                        scene.sliding.load, cells=scene.mesh.cells, velocity=scene.sliding.velocity,
                        heights=asp.heights_array())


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
    if scene.is_map:
        prepared = scene.prepared_surface
        assert prepared is not None
        nx, ny = prepared.pixels
        return {
            **scene.material.derived(),
            "c_eff": mat.c_eff, "E": mat.E, "E_long": mat.E_long, "G_long": mat.G_long,
            "surface": prepared.report,
            "nominal_pressure": scene.sliding.load / (nx * ny * prepared.pixel_size**2),
            "resources": check_surface_resources(prepared),
        }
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
    if scene.surface is not None:  # the summit model: its asperities are the map's summits (rerun from it)
        out["summits"] = asp.resolved()
        out["surface"] = scene.prepared_surface.report if scene.prepared_surface is not None else None
    return out


# -- resource and range limits (checked before any work) -------------------------------------------------
