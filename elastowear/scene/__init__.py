"""Scene files: the validated model of ``docs/scene-format.md`` (the user contract).

A scene is one TOML file (or a dict of the same shape). :func:`load_scene` reads it, applies
``--set section.key=value`` overrides, validates everything *before* any computation and returns a
:class:`Scene` with every default filled in. Any problem raises :class:`SceneError`, whose message names
the dotted key (``material.nu``), the value given and what is allowed, one line per problem.

Units are whatever consistent system the scene uses (the presets: asperity radius r = 1, long-term shear
modulus G_long = 1). Frame and signs: :mod:`bem.conventions`.

The material may be given as creep terms, the c-shorthand, a relaxation Prony series or a DMA master-curve
file (:mod:`elastowear.scene.dma`, fitted by :mod:`bem.material.prony_fit`); relaxation series are converted
exactly to
creep terms (:mod:`bem.material.prony`) and every time constant is shifted by a_T when
``material.temperature`` and
a shift law are given (:mod:`bem.material.time_temperature`). This is resolved once, at validation
(:meth:`MaterialSpec.build`). A relative ``material.dma`` path is taken from the scene file's directory
(from the current directory for a mapping or an override) and stored absolute in the resolved scene.

Beyond per-key ranges, the whole scene is checked against the contact solver's plan
(:func:`bem.plan.regions.plan_regions`, closed form, O(n); no a-priori overlap rule: contacts that approach
or merge are solved as one contact):

* **Model validity.** A contact radius reaching its sphere radius even at the instantaneous modulus is
  rejected naming ``sliding.load`` (the solver itself refuses a *solved* contact that reaches it).
* **Fit to the budget.** More than ``CELL_BUDGET`` (4e6) candidate cells is rejected naming ``mesh.cells``.
* **Generated fields** (``[asperities.random]``) are drawn here, deterministically from the seed
  (:func:`random_field`); a field that cannot be placed at ``min_distance`` is rejected naming the count.
"""

from __future__ import annotations

from elastowear.errors import SceneError
from elastowear.scene.asperities import AsperitiesSpec, RandomFieldSpec, random_field
from elastowear.scene.base import EXCLUSIVE, WANT_NAMES
from elastowear.scene.input_files import check_input_file
from elastowear.scene.loading import (
    MAX_SCENE_BYTES,
    apply_overrides,
    load_scene,
    parse_override,
    read_scene_file,
)
from elastowear.scene.material import MaterialSpec, ResolvedMaterial
from elastowear.scene.model import Scene, contact_plan, derived, planned_cells
from elastowear.scene.resources import check_resources

__all__ = [
    "EXCLUSIVE", "MAX_SCENE_BYTES", "WANT_NAMES", "AsperitiesSpec", "MaterialSpec", "RandomFieldSpec",
    "ResolvedMaterial", "Scene", "SceneError", "apply_overrides", "check_input_file", "check_resources",
    "contact_plan", "derived", "load_scene", "parse_override", "planned_cells", "random_field",
    "read_scene_file",
]
