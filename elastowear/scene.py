"""Scene files: the validated model of ``docs/scene-format.md`` (the user contract).

A scene is one TOML file (or a dict of the same shape). :func:`load_scene` reads it, applies
``--set section.key=value`` overrides, validates everything *before* any computation and returns a
:class:`Scene` with every default filled in. Any problem raises :class:`SceneError`, whose message names
the dotted key (``material.nu``), the value given and what is allowed, one line per problem.

Units are whatever consistent system the scene uses (the presets: asperity radius r = 1, long-term shear
modulus G_long = 1). Frame and signs: :mod:`bem.conventions`.

The material may be given as creep terms, the c-shorthand, a relaxation Prony series or a DMA master-curve
file (:mod:`elastowear.dma`, fitted by :mod:`bem.prony_fit`); relaxation series are converted exactly to
creep terms (:mod:`bem.prony`) and every time constant is shifted by a_T when ``material.temperature`` and
a shift law are given (:mod:`bem.time_temperature`). This is resolved once, at validation
(:meth:`MaterialSpec.build`). A relative ``material.dma`` path is taken from the scene file's directory
(from the current directory for a mapping or an override) and stored absolute in the resolved scene.

Beyond per-key ranges, the whole scene is checked against the contact solver's plan
(:func:`bem.regions.plan_regions`, closed form, O(n); no a-priori overlap rule: contacts that approach
or merge are solved as one contact):

* **Model validity.** A contact radius reaching its sphere radius even at the instantaneous modulus is
  rejected naming ``sliding.load`` (the solver itself refuses a *solved* contact that reaches it).
* **Fit to the budget.** More than ``CELL_BUDGET`` (4e6) candidate cells is rejected naming ``mesh.cells``.
* **Generated fields** (``[asperities.random]``) are drawn here, deterministically from the seed
  (:func:`random_field`); a field that cannot be placed at ``min_distance`` is rejected naming the count.
"""

from __future__ import annotations

import copy
import math
import os
import tomllib
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    ValidationError,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from bem.hertz import Hertz
from bem.material import CreepTerm, Material
from bem.prony import ComplianceCheck, RelaxationSeries, RelaxationTerm, compliance_check, relaxation_to_creep
from bem.prony_fit import DEFAULT_PER_DECADE, PronyFit, fit_relaxation
from bem.regions import MAX_CELLS, REGION_HALF_WIDTH, Plan, plan_regions
from bem.time_temperature import arrhenius_log10_shift, shift_factor, wlf_log10_shift
from elastowear.dma import MasterCurve, MasterCurveError, read_master_curve
from wear import DEFAULT_RESOLUTION

#: The stage / output names ``[output] want`` accepts.
WANT_NAMES: tuple[str, ...] = ("contact", "stress_profile", "stress_xz", "wear", "vtk", "plots")
#: Random sequential addition of disks jams at this area fraction (Feder 1980): a field asking for more
#: is rejected before any attempt.
RSA_JAMMING = 0.547
#: Candidate centres drawn per requested asperity before a random field is given up.
RANDOM_ATTEMPTS = 1000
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
                 (("relaxation",), ("dma", "dma_terms_per_decade")),
                 (("relaxation", "dma", "dma_terms_per_decade"), ("E", "E_long", "creep", "c", "lambdas")),
                 (("wlf",), ("arrhenius",))],
    "asperities": [(("positions",), ("count", "spacing")), (("radius",), ("radii",)),
                   (("random",), ("count", "spacing", "positions", "heights", "radii"))],
}


class SceneError(ValueError):
    """Invalid scene or override. The message names the dotted key, the value and what is allowed."""


def _scene_error(key: str, value: Any, allowed: str) -> PydanticCustomError:
    """A validation error that :func:`_format_errors` renders as ``key = value: allowed``."""
    return PydanticCustomError("scene", "{key} = {value}: {allowed}", {"key": key, "value": value,
                                                                      "allowed": allowed})


class _Section(BaseModel):
    """Common configuration: unknown keys rejected, no type coercion, no NaN/inf unless a field allows it."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


class CreepTermSpec(_Section):
    """One explicit creep term ``k exp(-t/lambda)``."""

    k: float = Field(ge=0.0, description="k >= 0 (1/time)")
    lam: float = Field(alias="lambda", gt=0.0, description="lambda > 0 (time)")


class RelaxationTermSpec(_Section):
    """One relaxation Prony term ``E exp(-t/tau)``."""

    E: float = Field(gt=0.0, description="E > 0 (stress)")
    tau: float = Field(gt=0.0, description="tau > 0 (time)")


class RelaxationSpec(_Section):
    """``material.relaxation``: ``E(t) = E_inf + sum_i E_i exp(-t/tau_i)`` (FE-code Prony series)."""

    E_inf: float = Field(gt=0.0, description="E_inf > 0 (long-term modulus, stress)")
    terms: list[RelaxationTermSpec] = Field(default_factory=list, description="a list of {E, tau} tables")

    def series(self) -> RelaxationSeries:
        return RelaxationSeries(self.E_inf, tuple(RelaxationTerm(t.E, t.tau) for t in self.terms))


class WLFSpec(_Section):
    """``material.wlf``: ``log10 a_T = -C1 (T - T_ref)/(C2 + T - T_ref)`` (any temperature scale)."""

    C1: float = Field(gt=0.0, description="C1 > 0")
    C2: float = Field(gt=0.0, description="C2 > 0 (temperature difference)")
    T_ref: float = Field(description="T_ref (temperature of the master curve / the given time constants)")


class ArrheniusSpec(_Section):
    """``material.arrhenius``: ``ln a_T = (E_a/R)(1/T - 1/T_ref)``, temperatures in kelvin."""

    activation_energy: float = Field(gt=0.0, description="activation_energy > 0 (J/mol)")
    T_ref: float = Field(gt=0.0, description="T_ref > 0 (kelvin)")


@dataclass(frozen=True)
class ResolvedMaterial:
    """What :class:`MaterialSpec` resolves to: the solver's creep material at the scene temperature and the
    steps that led there (``None`` where not used)."""

    material: Material
    relaxation: RelaxationSeries | None = None
    check: ComplianceCheck | None = None
    curve: MasterCurve | None = None
    fit: PronyFit | None = None
    law: str | None = None
    log10_a_T: float = 0.0

    @property
    def a_T(self) -> float:
        return shift_factor(self.log10_a_T)


def resolve_scene_paths(data: dict[str, Any], base: Path) -> dict[str, Any]:
    """Make the file paths inside scene data (``material.dma``) absolute, relative ones taken from ``base``
    (the scene file's directory). Returns ``data`` (modified in place)."""
    mat = data.get("material")
    if isinstance(mat, dict) and isinstance(mat.get("dma"), str) and not Path(mat["dma"]).is_absolute():
        mat["dma"] = str((base / mat["dma"]).resolve())
    return data


class MaterialSpec(_Section):
    """``[material]``: Poisson ratio, one modulus (E or E_long), and one viscoelastic description (creep,
    c/lambdas, relaxation or dma), optionally shifted to ``temperature`` by ``wlf`` or ``arrhenius``."""

    nu: float = Field(0.47, ge=0.0, lt=0.5, description="0 <= nu < 0.5")
    E: float | None = Field(None, gt=0.0, description="E > 0 (instantaneous Young's modulus)")
    E_long: float | None = Field(None, gt=0.0, description="E_long > 0 (long-term Young's modulus)")
    creep: list[CreepTermSpec] | None = Field(None, description="a list of {k, lambda} tables")
    c: float | None = Field(None, ge=1.0, description="c >= 1 (c = E/E_long; 1 is elastic)")
    lambdas: list[Annotated[float, Field(gt=0.0)]] | None = Field(
        None, description="a list of retardation times, each > 0 (time)")
    relaxation: RelaxationSpec | None = Field(None, description="a table {E_inf, terms = [{E, tau}, ...]}")
    dma: str | None = Field(None, min_length=1, description="a path to a master-curve CSV file")
    dma_terms_per_decade: int | None = Field(None, ge=1, le=10, description="an integer in [1, 10]")
    temperature: float | None = Field(None, description="a temperature (scale of wlf/arrhenius T_ref)")
    wlf: WLFSpec | None = Field(None, description="a table {C1, C2, T_ref}")
    arrhenius: ArrheniusSpec | None = Field(None, description="a table {activation_energy, T_ref}")
    _resolved: ResolvedMaterial | None = PrivateAttr(None)

    @model_validator(mode="after")
    def _exclusive_and_defaults(self) -> MaterialSpec:
        shorthand = self.c is not None or self.lambdas is not None
        forms = [name for name, given in (("creep", self.creep is not None), ("c/lambdas", shorthand),
                                          ("relaxation", self.relaxation is not None),
                                          ("dma", self.dma is not None)) if given]
        if len(forms) > 1:
            raise _scene_error(forms[0].split("/")[0], f"given together with material.{forms[1]}",
                               "give either material.creep, the shorthand material.c + material.lambdas, "
                               "material.relaxation or material.dma (not two of them)")
        from_series = self.relaxation is not None or self.dma is not None
        if from_series:
            for key in ("E", "E_long"):
                if getattr(self, key) is not None:
                    raise _scene_error(key, getattr(self, key),
                                       f"E and E_long follow from material.{forms[0]}; "
                                       f"remove material.{key}")
        if self.E is not None and self.E_long is not None:
            raise _scene_error(
                "E", f"{self.E!r} and material.E_long = {self.E_long!r}",
                "give exactly one of material.E (instantaneous) or material.E_long (long-term)")
        if self.E is None and self.E_long is None and not from_series:
            self.E = 1.0
        if self.lambdas is not None and self.c is None:
            raise _scene_error("lambdas", self.lambdas, "material.lambdas needs material.c (c >= 1)")
        if self.c is not None and self.c > 1.0 and not self.lambdas:
            raise _scene_error("lambdas", self.lambdas, "c > 1 needs at least one retardation time")
        if self.dma_terms_per_decade is not None and self.dma is None:
            raise _scene_error("dma_terms_per_decade", self.dma_terms_per_decade,
                               "only with material.dma (terms per decade of the fitted Prony series)")
        if self.dma is not None:
            self.dma = str(Path(self.dma).resolve())
        self._resolved = self._resolve()
        return self

    def _time_shift(self) -> tuple[str | None, float]:
        """(law, log10 a_T) of the temperature keys; raises scene errors for inconsistent keys."""
        if self.wlf is not None and self.arrhenius is not None:
            raise _scene_error("wlf", "given together with material.arrhenius",
                               "give one shift law: material.wlf or material.arrhenius")
        law = "wlf" if self.wlf is not None else ("arrhenius" if self.arrhenius is not None else None)
        if law is None:
            if self.temperature is not None:
                raise _scene_error("temperature", self.temperature,
                                   "needs a shift law: material.wlf = {C1, C2, T_ref} or "
                                   "material.arrhenius = {activation_energy, T_ref}")
            return None, 0.0
        spec = self.wlf if law == "wlf" else self.arrhenius
        T = spec.T_ref if self.temperature is None else self.temperature
        try:
            if law == "wlf":
                log_a = wlf_log10_shift(T, spec.T_ref, spec.C1, spec.C2)
            else:
                log_a = arrhenius_log10_shift(T, spec.T_ref, spec.activation_energy)
            shift_factor(log_a)
        except ValueError as exc:
            raise _scene_error("temperature", T, f"{exc} (with material.{law})") from None
        return law, log_a

    def _resolve(self) -> ResolvedMaterial:
        law, log_a = self._time_shift()
        a_T = shift_factor(log_a)
        curve = fit = None
        if self.dma is not None:
            per = self.dma_terms_per_decade or DEFAULT_PER_DECADE
            try:
                curve = read_master_curve(self.dma)
                fit = fit_relaxation(curve.omega, curve.storage, curve.loss, per_decade=per)
            except MasterCurveError as exc:
                raise _scene_error("dma", self.dma, str(exc)) from None
            except ValueError as exc:
                raise _scene_error("dma", self.dma,
                                   f"DMA file {self.dma!r}: cannot be fitted: {exc}") from None
            series = fit.series
        elif self.relaxation is not None:
            series = self.relaxation.series()
        else:
            terms = self._creep_terms()
            base = (Material.from_long_term(self.E_long, self.nu, terms) if self.E_long is not None
                    else Material(E=float(self.E), nu=self.nu, terms=terms))
            return ResolvedMaterial(material=base.time_shifted(a_T), law=law, log10_a_T=log_a)
        shifted = series.time_shifted(a_T)
        material = relaxation_to_creep(shifted, self.nu)
        return ResolvedMaterial(material=material, relaxation=shifted,
                                check=compliance_check(shifted, material), curve=curve, fit=fit, law=law,
                                log10_a_T=log_a)

    def _creep_terms(self) -> tuple[CreepTerm, ...]:
        if self.creep is not None:
            return tuple(CreepTerm(k=t.k, lam=t.lam) for t in self.creep)
        if self.c is not None:
            return Material.from_c(1.0, self.nu, self.c, list(self.lambdas or [])).terms
        return ()

    def terms(self) -> tuple[CreepTerm, ...]:
        """The Prony creep terms the solver uses (k in 1/time, lambda in time, at the scene temperature);
        empty for an elastic material."""
        return self.build().terms

    def build(self) -> Material:
        """The :class:`bem.material.Material` of this section (moduli in the scene's stress unit, time
        constants shifted to ``temperature``)."""
        if self._resolved is None:
            self._resolved = self._resolve()
        return self._resolved.material

    def derived(self) -> dict[str, Any]:
        """Material part of :func:`derived`: ``creep`` (the resolved terms ``{k, lambda}``), ``relaxation``
        (``E_inf``, ``E0``, ``terms`` ``{E, tau}`` the creep terms were converted from, at the scene
        temperature), ``conversion`` (:class:`bem.prony.ComplianceCheck`), ``dma_fit`` (file, points, units,
        tau grid at T_ref, fit errors), ``a_T`` and ``temperature`` (``T``, ``T_ref``, ``law``,
        ``log10_a_T``); ``None`` where not used."""
        self.build()
        res = self._resolved
        mat = res.material
        out: dict[str, Any] = {
            "creep": [{"k": t.k, "lambda": t.lam} for t in mat.terms],
            "relaxation": None, "conversion": None, "dma_fit": None, "a_T": res.a_T, "temperature": None,
        }
        if res.relaxation is not None:
            rs = res.relaxation
            out["relaxation"] = {"E_inf": rs.E_inf, "E0": rs.E0,
                                 "terms": [{"E": t.E, "tau": t.tau} for t in rs.terms]}
            out["conversion"] = res.check.as_dict()
        if res.fit is not None:
            out["dma_fit"] = {**res.curve.as_dict(), **res.fit.as_dict()}
        if res.law is not None:
            spec = self.wlf if res.law == "wlf" else self.arrhenius
            out["temperature"] = {"T": spec.T_ref if self.temperature is None else self.temperature,
                                  "T_ref": spec.T_ref, "law": res.law, "log10_a_T": res.log10_a_T}
        return out


class RandomFieldSpec(_Section):
    """``[asperities.random]``: a generated field (centres uniform in a square, no two closer than
    ``min_distance``; normal apex heights and radii)."""

    count: int = Field(ge=1, le=100_000, description="an integer in [1, 100000]")
    side: float = Field(gt=0.0, description="side > 0 (length; centres in [-side/2, side/2]^2)")
    min_distance: float = Field(0.0, ge=0.0, description="min_distance >= 0 (length)")
    height_std: float = Field(0.0, ge=0.0, description="height_std >= 0 (length)")
    radius_std: float = Field(0.0, ge=0.0, description="radius_std >= 0 (length)")
    seed: int = Field(0, ge=0, description="an integer >= 0")


def random_field(spec: RandomFieldSpec, radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centres (n, 2), radii (n,) and apex heights (n,) (length) of a random field, deterministic in
    ``spec.seed``: centres by random sequential addition (candidates uniform in the square, rejected
    within ``min_distance`` of an accepted one; a cell list keeps each test O(1)), then heights
    ``N(0, height_std)``, then radii ``N(radius, radius_std)`` redrawn where <= 0.

    Raises ``ValueError`` (what is allowed) when the field cannot be placed.
    """
    n, side, d = spec.count, spec.side, spec.min_distance
    if d > 0 and n * np.pi * d**2 / 4 > RSA_JAMMING * (side + d) ** 2:
        raise ValueError(
            f"{n} disks of diameter asperities.random.min_distance = {d:g} cannot be placed in "
            f"a square of side {side:g} (random addition jams at an area fraction of {RSA_JAMMING}); "
            f"allowed here: count <= {int(RSA_JAMMING * (side + d) ** 2 / (np.pi * d**2 / 4))}")
    rng = np.random.default_rng(spec.seed)
    pts = np.empty((n, 2))
    placed = 0
    if d == 0:
        pts = rng.uniform(-side / 2, side / 2, size=(n, 2))
        placed = n
    else:
        cell = d / np.sqrt(2.0)  # at most one centre per cell
        m = int(np.ceil(side / cell)) + 1
        grid = -np.ones((m + 4, m + 4), dtype=np.int64)
        tries = 0
        while placed < n and tries < RANDOM_ATTEMPTS * n:
            batch = rng.uniform(-side / 2, side / 2, size=(min(4096, RANDOM_ATTEMPTS * n - tries), 2))
            tries += len(batch)
            for x, y in batch:
                gi, gj = int((x + side / 2) / cell) + 2, int((y + side / 2) / cell) + 2
                near = grid[gi - 2 : gi + 3, gj - 2 : gj + 3]
                idx = near[near >= 0]
                if len(idx) and np.min((pts[idx, 0] - x) ** 2 + (pts[idx, 1] - y) ** 2) < d * d:
                    continue
                pts[placed] = (x, y)
                grid[gi, gj] = placed
                placed += 1
                if placed == n:
                    break
        if placed < n:
            raise ValueError(
                f"only {placed} centres could be placed at asperities.random.min_distance = {d:g} "
                f"in a square of side {side:g} after {tries} attempts; lower count or min_distance, or raise "
                "side")
    heights = rng.normal(0.0, spec.height_std, size=n) if spec.height_std > 0 else np.zeros(n)
    radii = np.full(n, float(radius))
    if spec.radius_std > 0:
        radii = rng.normal(radius, spec.radius_std, size=n)
        bad = radii <= 0
        while bad.any():
            radii[bad] = rng.normal(radius, spec.radius_std, size=int(bad.sum()))
            bad = radii <= 0
    return pts, radii, heights


class AsperitiesSpec(_Section):
    """``[asperities]``: spheres of one radius or one radius each, apex heights; a centred row on the x
    axis, explicit centres, or a generated random field."""

    radius: float = Field(1.0, gt=0.0, description="radius > 0 (length)")
    radii: list[Annotated[float, Field(gt=0.0)]] | None = Field(
        None, min_length=1, description="a non-empty list of radii, each > 0 (length), one per asperity")
    count: int | None = Field(None, ge=1, description="an integer >= 1")
    spacing: float | None = Field(None, gt=0.0, description="spacing > 0 (length)")
    positions: list[Annotated[list[float], Field(min_length=2, max_length=2)]] | None = Field(
        None, min_length=1, description="a non-empty list of [x, y] centres (length)")
    heights: list[float] | None = Field(
        None, min_length=1, description="a list of apex heights (length), one per asperity")
    random: RandomFieldSpec | None = Field(None, description="a table (count, side, min_distance, ...)")
    #: the drawn field (centres, radii, heights) as plain tuples, so that scenes compare with ==
    _field: tuple[tuple, tuple, tuple] | None = PrivateAttr(None)

    @model_validator(mode="after")
    def _exclusive_and_defaults(self) -> AsperitiesSpec:
        if self.random is not None:
            given = [k for k in ("count", "spacing", "positions", "heights", "radii")
                     if getattr(self, k) is not None]
            if given:
                raise _scene_error("random", "given together with " + ", ".join(
                    f"asperities.{k}" for k in given),
                    "a generated field [asperities.random] excludes count, spacing, positions, heights "
                    "and radii (it draws them)")
            try:
                c, r, z = random_field(self.random, self.radius)
                self._field = (tuple(map(tuple, c.tolist())), tuple(r.tolist()), tuple(z.tolist()))
            except ValueError as exc:
                raise _scene_error("asperities.random.count", self.random.count, str(exc)) from None
            return self
        if self.radii is not None and "radius" in self.model_fields_set:
            raise _scene_error("radii", "given together with asperities.radius",
                               "give either asperities.radius (all) or asperities.radii (one each)")
        if self.positions is not None:
            given = [k for k in ("count", "spacing") if getattr(self, k) is not None]
            if given:
                raise _scene_error("positions", "given together with " + ", ".join(
                    f"asperities.{k}" for k in given),
                    "give either asperities.positions or asperities.count/spacing")
        else:
            if self.count is None:
                self.count = 3
            if self.spacing is None:
                self.spacing = 1.0
        n = len(self.positions) if self.positions is not None else int(self.count)
        source = "len(asperities.positions)" if self.positions is not None else "asperities.count"
        for key in ("radii", "heights"):
            v = getattr(self, key)
            if v is not None and len(v) != n:
                raise _scene_error(key, v, f"one value per asperity: {n} ({source}), {len(v)} given")
        return self

    @property
    def n(self) -> int:
        """Number of asperities."""
        if self._field is not None:
            return len(self._field[0])
        return len(self.positions) if self.positions is not None else int(self.count)

    def centres(self) -> np.ndarray:
        """Asperity centres, shape (n, 2) (length); a row is centred on x = 0."""
        if self._field is not None:
            return np.array(self._field[0], dtype=float).reshape(-1, 2)
        if self.positions is not None:
            return np.array(self.positions, dtype=float).reshape(-1, 2)
        n = int(self.count)
        x = (np.arange(n) - 0.5 * (n - 1)) * float(self.spacing)
        return np.column_stack([x, np.zeros(n)])

    def radii_array(self) -> np.ndarray:
        """Sphere radius of each asperity, shape (n,) (length)."""
        if self._field is not None:
            return np.array(self._field[1], dtype=float)
        if self.radii is not None:
            return np.array(self.radii, dtype=float)
        return np.full(self.n, float(self.radius))

    def heights_array(self) -> np.ndarray:
        """Apex height of each asperity above the common datum, shape (n,) (length)."""
        if self._field is not None:
            return np.array(self._field[2], dtype=float)
        if self.heights is not None:
            return np.array(self.heights, dtype=float)
        return np.zeros(self.n)

    @property
    def uniform(self) -> bool:
        """Equal radii and heights (the paper's idealised systems)."""
        return bool(np.all(self.radii_array() == self.radii_array()[0])
                    and np.all(self.heights_array() == self.heights_array()[0]))

    def mean_radius(self) -> float:
        return float(self.radii_array().mean())

    def resolved(self) -> dict[str, Any]:
        """The explicit ``positions``, ``radii`` and ``heights`` of the system (for summary.json: a generated
        field is repeated exactly from them)."""
        return {"positions": self.centres().tolist(), "radii": self.radii_array().tolist(),
                "heights": self.heights_array().tolist()}

    def spacing_ratio(self) -> float:
        """L' = L/r for the wear path S' = g N dt L'.

        Row: spacing/radius. Explicit positions or a field: mean x distance between neighbours (sorted by
        x) over the mean radius. One asperity: 1 (S' then counts passes of the single asperity, g N dt).
        """
        if self.n == 1:
            return 1.0
        if self.positions is None and self._field is None:
            return float(self.spacing) / self.mean_radius()
        x = np.sort(self.centres()[:, 0])
        span = float(x[-1] - x[0])
        return span / ((self.n - 1) * self.mean_radius()) if span > 0.0 else 1.0


class SlidingSpec(_Section):
    """``[sliding]``: total normal load and sliding speed (asperities move in +x)."""

    load: float = Field(0.12, gt=0.0, description="load > 0 (force, total on the whole system)")
    velocity: float = Field(1.25, ge=0.0, description="velocity >= 0 (length/time; 0 = fully relaxed limit)")


class MeshSpec(_Section):
    """``[mesh]``: cells across the expected contact diameter of one asperity."""

    cells: int = Field(48, ge=4, le=1024, description="an integer in [4, 1024]")


class StressSpec(_Section):
    """``[stress]``: depth range and resolution of the reduced-stress profile and the track ``y`` along which
    it and the XZ plane are taken (``None`` = automatic; physics.md §6, general asperity systems)."""

    depth: float | None = Field(None, gt=0.0, description="depth > 0 (length)")
    points: int | None = Field(None, ge=2, le=10000, description="an integer in [2, 10000]")
    track: float | None = Field(None, description="a finite y (length) of the line along which sigma~_p(z) "
                                "and the XZ plane are taken; absent: the most loaded asperity's y")


class WearSpec(_Section):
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
        raise _scene_error("wear.window", repr(v), WINDOW_ALLOWED)


class OutputSpec(_Section):
    """``[output]``: which stages and files to produce."""

    want: list[Literal["contact", "stress_profile", "stress_xz", "wear", "vtk", "plots"]] = Field(
        default_factory=lambda: list(WANT_NAMES), description="a list of names from " + ", ".join(WANT_NAMES))

    @field_validator("want")
    @classmethod
    def _dedupe(cls, v: list[str]) -> list[str]:
        return list(dict.fromkeys(v))


class Scene(_Section):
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
                raise _scene_error(
                    "mesh.cells", self.mesh.cells,
                    f"the planned candidate grid for {n} asperities exceeds the budget of {CELL_BUDGET:.0e} "
                    f"cells ({text}); allowed for this scene: roughly mesh.cells <= {per}") from None
            if text.startswith("load"):
                raise _scene_error("sliding.load", self.sliding.load, text.partition(": ")[2]) from None
            raise _scene_error("asperities", "(the asperity system)", text) from None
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
    """The contact solver's initial plan of the scene (:func:`bem.regions.plan_regions`; no contact solve,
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
#: Largest magnitude of any number in a scene: products and powers of larger numbers (Hertz: a^3 ~ P r / E*)
#: overflow double precision. (Tiny numbers are caught where they matter, by the derived Hertz checks.)
MAGNITUDE = 1e100
#: Largest lattice index (cells of size h from the origin) of any candidate region, profile depth or
#: XZ-plane point: up to 2^22 a cell centre i h is exact in float64 to i * 2^-53 < 5e-10 h, inside the
#: 1e-9 h tolerance the stress engines use to check that patches share one lattice.
MAX_LATTICE_INDEX = 1 << 22
#: Wanted outputs that run the stress engines, which allocate the dense lattice bounding box of all
#: asperities.
STRESS_WANTS = ("stress_profile", "stress_xz", "wear")
#: Largest dense bounding box (cells) of all asperities' candidate regions for the stress stages (about
#: 5 GiB at ``STRESS_BYTES_PER_CELL``; half the physical memory is the other limit).
STRESS_BOX_BUDGET = 100_000_000
#: Peak bytes per bounding-box cell of the stress stages (measured: 23.6 GiB asked for 4.6e8 cells, the
#: positions [[0, 0], [1e5, 0]] of issue 15).
STRESS_BYTES_PER_CELL = 56


def _physical_memory() -> int | None:
    """Bytes of physical memory, or ``None`` where the OS does not say."""
    try:
        return int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def _numbers(value: Any, key: str) -> typing.Iterator[tuple[str, float]]:
    """Every float inside ``value`` (dicts and lists walked) with its dotted key."""
    if isinstance(value, bool) or value is None:
        return
    if isinstance(value, float):
        yield key, value
    elif isinstance(value, Mapping):
        for k, v in value.items():
            yield from _numbers(v, f"{key}.{k}" if key else str(k))
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            yield from _numbers(v, f"{key}[{i}]")


def check_resources(scene: Scene) -> dict[str, Any]:
    """Range and resource checks of a whole scene, done before any planning or computation; cheap (O(n)
    in the number of asperities, no grid is built).

    Raises the scene validation error naming the key that sets the limit:

    * any number with ``|v| > MAGNITUDE`` (``wear.window = inf`` allowed); a derived Hertz radius, pressure,
      approach or cell size that is not a positive finite number;
    * ``asperities.count`` (or the number of ``positions``): n (mesh.cells - 1)^2 candidate cells, a lower
      bound of the contact plan, above the solver's budget ``CELL_BUDGET``;
    * ``asperities.positions`` / ``spacing``: a centre more than ``MAX_LATTICE_INDEX`` cells from the
      origin; with stress stages wanted, a lattice bounding box above ``STRESS_BOX_BUDGET`` cells or
      (``STRESS_BYTES_PER_CELL`` each) above half the physical memory;
    * ``stress.depth`` / ``wear.window`` deeper than ``MAX_LATTICE_INDEX`` cells.

    Returns the estimates: ``cell_size``, ``contact_cells_min``, ``stress_box_cells``, ``stress_bytes``.
    """
    for key, v in _numbers(scene.model_dump(by_alias=True, exclude={"title"}), ""):
        if key == "wear.window" and math.isinf(v):
            continue
        if abs(v) > MAGNITUDE:
            raise _scene_error(key, v, f"|value| > {MAGNITUDE:g}: beyond what the computation can represent "
                               "(products and powers of such numbers overflow); rescale the units")
    asp, n, cells = scene.asperities, scene.asperities.n, scene.mesh.cells
    count_key = ("asperities.random.count" if asp.random is not None else
                 "asperities.count" if asp.positions is None else "asperities.positions")
    lower = n * (cells - 1) ** 2
    if lower > CELL_BUDGET:
        n_max = CELL_BUDGET // (cells - 1) ** 2
        raise _scene_error(count_key, f"a list of {n} centres" if asp.positions is not None else n,
                           f"{n} asperities at mesh.cells = {cells} need at least n (mesh.cells - 1)^2 = "
                           f"{lower:.3g} candidate cells, more than the budget of {CELL_BUDGET:.0e}; allowed "
                           f"at this mesh.cells: at most {n_max} asperities (or lower mesh.cells)")
    load, r = scene.sliding.load, asp.mean_radius()
    try:
        mat = scene.material.build()
        hz = Hertz(load / n, r, mat.E_star_long), Hertz(load / n, r, mat.E_star)
        derived_values = [mat.E_star_long, mat.E_star, *(q for h_ in hz for q in (h_.a, h_.p0, h_.approach))]
    except (ArithmeticError, ValueError) as exc:
        raise _scene_error("sliding.load", load, f"the Hertz estimate of the contact fails ({exc}) with "
                           f"asperities.radius = {r:g} and the material's moduli; rescale the units"
                           ) from None
    a = hz[0].a
    h = 2.0 * a / cells
    if not all(math.isfinite(q) and q > 0.0 for q in [*derived_values, h]):  # e.g. an underflow
        raise _scene_error("sliding.load", load, f"with asperities.radius = {r:g} and the material's "
                           f"moduli the Hertz contact radius {a:.4g} / pressure {hz[0].p0:.4g} / cell size "
                           f"{h:.4g} is not a positive finite number; rescale the units")
    c = asp.centres()
    hw = REGION_HALF_WIDTH * a
    where_key = ("asperities.random.side" if asp.random is not None else
                 "asperities.positions" if asp.positions is not None else "asperities.spacing")
    where_val = (asp.random.side if asp.random is not None else
                 asp.positions if asp.positions is not None else asp.spacing)
    far = float(np.max(np.abs(c))) + hw
    if far / h > MAX_LATTICE_INDEX:
        raise _scene_error(where_key, where_val,
                           f"a candidate region reaches {far:.4g} from the origin = {far / h:.3g} "
                           f"cells of the lattice (cell size h = {h:.4g} at mesh.cells = {cells}); the "
                           f"lattice holds at most {MAX_LATTICE_INDEX} cells from the origin (float64 "
                           f"exactness); allowed: centres within {MAX_LATTICE_INDEX * h - hw:.4g} of the "
                           "origin, or a coarser cell (lower mesh.cells; h follows from the Hertz contact "
                           "radius of sliding.load, asperities.radius and the moduli)")
    box = float(np.prod((np.ptp(c, axis=0) + 2.0 * hw) / h + 1.0))
    stress = any(w in scene.output.want for w in STRESS_WANTS)
    mem = _physical_memory()
    need = box * STRESS_BYTES_PER_CELL
    if stress and (box > STRESS_BOX_BUDGET or (mem is not None and need > 0.5 * mem)):
        wanted = ", ".join(w for w in STRESS_WANTS if w in scene.output.want)
        raise _scene_error(where_key, where_val,
                           f"the stress stages (output.want has {wanted}) work on the dense lattice box "
                           f"around all asperities: {box:.3g} cells (~{need / 2**30:.3g} GiB), at most "
                           f"{STRESS_BOX_BUDGET:.3g} cells"
                           + (f" and half the physical memory ({mem / 2**31:.3g} GiB)" if mem else "")
                           + "; allowed: asperities closer together, a lower mesh.cells, or output.want "
                           "without stress_profile, stress_xz and wear")
    deep = [("stress.depth", scene.stress.depth)]
    if "wear" in scene.output.want and math.isfinite(scene.wear.window_used()):
        deep.append(("wear.window", scene.wear.window_used()))
    for key, depth in deep:
        if depth is not None and (far + depth) / h > MAX_LATTICE_INDEX:
            raise _scene_error(key, depth, f"{depth / h:.3g} cells of size h = {h:.4g} deep (mesh.cells = "
                               f"{cells}); the stress grids hold at most {MAX_LATTICE_INDEX} cells from "
                               f"the origin; allowed: at most {max(0.0, MAX_LATTICE_INDEX * h - far):.4g}")
    return {"cell_size": h, "contact_cells_min": lower, "stress_box_cells": box if stress else 0.0,
            "stress_bytes": need if stress else 0.0}


# -- error formatting ---------------------------------------------------------------------------------
def _dotted(loc: Sequence[str | int]) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _model_in(annotation: Any) -> type[BaseModel] | None:
    """The BaseModel class inside an annotation such as ``list[CreepTermSpec] | None``."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in typing.get_args(annotation):
        found = _model_in(arg)
        if found is not None:
            return found
    return None


def _field_at(loc: Sequence[str | int]) -> tuple[type[BaseModel] | None, Any]:
    """(model class holding the last named key, its FieldInfo) for an error location."""
    cls: type[BaseModel] | None = Scene
    info = None
    holder = None
    for part in loc:
        if isinstance(part, int) or cls is None:
            continue
        by_alias = {(f.alias or name): f for name, f in cls.model_fields.items()}
        info = by_alias.get(part)
        holder = cls
        if info is None:
            return holder, None
        cls = _model_in(info.annotation)
    return holder, info


def _short(value: Any, limit: int = 120) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _format_errors(err: ValidationError) -> str:
    lines = []
    for e in err.errors():
        loc = e["loc"]
        if e["type"] == "scene":
            ctx = e["ctx"]
            key = ctx["key"] if "." in ctx["key"] else _dotted(list(loc) + [ctx["key"]])
            value = ctx["value"] if isinstance(ctx["value"], str) else _short(ctx["value"])
            lines.append(f"{key} = {value}: {ctx['allowed']}")
            continue
        key = _dotted(loc)
        holder, info = _field_at(loc)
        if e["type"] == "extra_forbidden":
            names = sorted((f.alias or n) for n, f in holder.model_fields.items()) if holder else []
            section = _dotted(loc[:-1]) or "top level"
            lines.append(f"{key} = {_short(e['input'])}: unknown key; allowed keys in [{section}]: "
                         + ", ".join(names))
            continue
        allowed = info.description if info is not None and info.description else "see docs/scene-format.md"
        if e["type"] == "missing":
            lines.append(f"{key}: required key missing; allowed: {allowed}")
        elif e["type"] in ("model_type", "model_attributes_type", "dict_type"):
            lines.append(f"{key} = {_short(e['input'])}: expected a TOML table; allowed: {allowed}")
        else:
            lines.append(f"{key} = {_short(e['input'])}: {e['msg']}; allowed: {allowed}")
    return "\n".join(lines)


# -- loading ------------------------------------------------------------------------------------------
def parse_override(text: str) -> tuple[list[str], Any]:
    """Split ``section.key=value``; the value is parsed as a TOML literal, else kept as a string."""
    key, sep, raw = text.partition("=")
    parts = key.strip().split(".")
    if not sep or not all(p.strip() for p in parts):
        raise SceneError(f"--set {text!r}: expected section.key=value (e.g. material.nu=0.45)")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return [p.strip() for p in parts], value


def apply_overrides(data: dict[str, Any], overrides: Sequence[str | tuple[str, Any]]) -> dict[str, Any]:
    """Apply ``--set`` overrides to a copy of ``data``.

    Each override is a ``section.key=value`` string (:func:`parse_override`) or a ``(dotted_key, value)``
    pair with a Python value (the Python API's ``set={...}``).

    An override of one side of an exclusive pair (E / E_long, creep / c+lambdas, positions / count+spacing)
    removes the other side *when that came from the file*, so ``--set material.E_long=3`` on a file that
    gives ``E`` just works; giving both sides in overrides is still an error.
    """
    out = copy.deepcopy(data)
    from_overrides: set[tuple[str, ...]] = set()
    for item in overrides:
        if isinstance(item, str):
            text = item
            parts, value = parse_override(item)
        else:
            key, value = item
            text = f"{key}={value!r}"
            parts = str(key).split(".")
            if not all(p.strip() for p in parts):
                raise SceneError(f"set {key!r}: expected a dotted key section.key (e.g. material.nu)")
        node = out
        for i, part in enumerate(parts[:-1]):
            nxt = node.setdefault(part, {})
            if not isinstance(nxt, dict):
                raise SceneError(f"--set {text!r}: {_dotted(parts[: i + 1])} = {_short(nxt)} is not a table")
            node = nxt
        if len(parts) == 2:
            for side_a, side_b in EXCLUSIVE.get(parts[0], []):
                for mine, other in ((side_a, side_b), (side_b, side_a)):
                    if parts[1] in mine:
                        for k in other:
                            if (parts[0], k) not in from_overrides:
                                node.pop(k, None)
        node[parts[-1]] = value
        from_overrides.add(tuple(parts))
    return out


#: Largest scene file read (bytes): a scene is a few kB; an endless device or a huge file is refused.
MAX_SCENE_BYTES = 16 * 2**20


def read_scene_file(path: str | Path) -> dict[str, Any]:
    """Parse a scene TOML file into a dict (SceneError if missing, not a regular file, larger than
    ``MAX_SCENE_BYTES``, not UTF-8 or not valid TOML). A UTF-8 byte-order mark is accepted."""
    p = Path(path)
    try:
        if p.is_dir():
            raise SceneError(f"scene file {str(p)!r}: is a directory; allowed: a TOML file")
        with open(p, "rb") as fh:
            data = fh.read(MAX_SCENE_BYTES + 1)
    except FileNotFoundError:
        raise SceneError(f"scene file {str(p)!r}: not found") from None
    except OSError as exc:
        raise SceneError(f"scene file {str(p)!r}: cannot be read ({exc.strerror or exc})") from None
    if len(data) > MAX_SCENE_BYTES:
        raise SceneError(f"scene file {str(p)!r}: more than {MAX_SCENE_BYTES} bytes (an endless device or "
                         "not a scene); allowed: a TOML scene file")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise SceneError(f"scene file {str(p)!r}: not UTF-8 text ({exc})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"scene file {str(p)!r}: not valid TOML ({exc})") from None
    return resolve_scene_paths(data, p.parent)


def load_scene(source: str | Path | Mapping[str, Any] | None = None,
               overrides: Sequence[str | tuple[str, Any]] = ()) -> Scene:
    """Read, override and validate a scene.

    ``source``: a TOML file path, a dict of the same shape, or ``None`` for the schema defaults.
    ``overrides``: ``section.key=value`` strings (values are TOML literals, else strings) or
    ``(dotted_key, value)`` pairs (:func:`apply_overrides`).
    Raises :class:`SceneError` naming key, value and what is allowed.
    """
    if source is None:
        data: dict[str, Any] = {}
    elif isinstance(source, Mapping):
        data = copy.deepcopy(dict(source))
    else:
        data = read_scene_file(source)
    data = apply_overrides(data, overrides)
    try:
        return Scene.model_validate(data)
    except ValidationError as exc:
        raise SceneError(_format_errors(exc)) from None
