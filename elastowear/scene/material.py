"""``[material]``: creep terms, the c-shorthand, relaxation series, DMA master curves and time-temperature
shifts, resolved to the solver's creep terms."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    Field,
    PrivateAttr,
    model_validator,
)

from bem.material.prony import (
    MAX_MODULUS_RATIO,
    NEGLIGIBLE,
    ComplianceCheck,
    RelaxationSeries,
    RelaxationTerm,
    compliance_check,
    relaxation_to_creep,
    split_negligible,
)
from bem.material.prony_fit import DEFAULT_PER_DECADE, PronyFit, fit_relaxation
from bem.material.time_temperature import arrhenius_log10_shift, shift_factor, wlf_log10_shift
from bem.material.viscoelastic import CreepTerm, Material
from elastowear.scene.base import SceneSection, scene_error
from elastowear.scene.dma import MasterCurve, MasterCurveError, prony_misfit, read_master_curve
from elastowear.scene.surface import resolve_surface_path

#: Default of ``material.dma_max_misfit``: the largest relative error in E' or E'' a fitted DMA series may
#: leave at the file's frequencies (two terms per decade fit smooth master curves to 1-3 %, noise and the
#: window ends included: bem.material.prony_fit).
DMA_MAX_MISFIT = 0.05


class CreepTermSpec(SceneSection):
    """One explicit creep term ``k exp(-t/lambda)``."""

    k: float = Field(ge=0.0, description="k >= 0 (1/time)")
    lam: float = Field(alias="lambda", gt=0.0, description="lambda > 0 (time)")


class RelaxationTermSpec(SceneSection):
    """One relaxation Prony term ``E exp(-t/tau)``."""

    E: float = Field(gt=0.0, description="E > 0 (stress)")
    tau: float = Field(gt=0.0, description="tau > 0 (time)")


class RelaxationSpec(SceneSection):
    """``material.relaxation``: ``E(t) = E_inf + sum_i E_i exp(-t/tau_i)`` (FE-code Prony series)."""

    E_inf: float = Field(gt=0.0, description="E_inf > 0 (long-term modulus, stress)")
    terms: list[RelaxationTermSpec] = Field(default_factory=list, description="a list of {E, tau} tables")

    def series(self) -> RelaxationSeries:
        return RelaxationSeries(self.E_inf, tuple(RelaxationTerm(t.E, t.tau) for t in self.terms))


class WLFSpec(SceneSection):
    """``material.wlf``: ``log10 a_T = -C1 (T - T_ref)/(C2 + T - T_ref)`` (any temperature scale)."""

    C1: float = Field(gt=0.0, description="C1 > 0")
    C2: float = Field(gt=0.0, description="C2 > 0 (temperature difference)")
    T_ref: float = Field(description="T_ref (temperature of the master curve / the given time constants)")


class ArrheniusSpec(SceneSection):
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
    #: relaxation terms left out of the conversion as negligible (``E_i/E_inf <= NEGLIGIBLE``)
    dropped: tuple[RelaxationTerm, ...] = ()
    misfit: dict[str, float] | None = None

    @property
    def a_T(self) -> float:
        return shift_factor(self.log10_a_T)


def resolve_scene_paths(data: dict[str, Any], base: Path) -> dict[str, Any]:
    """Make the file paths inside scene data (``material.dma``, ``surface.file``) absolute, relative ones
    taken from ``base`` (the scene file's directory). Returns ``data`` (modified in place)."""
    mat = data.get("material")
    if isinstance(mat, dict) and isinstance(mat.get("dma"), str) and not Path(mat["dma"]).is_absolute():
        mat["dma"] = str((base / mat["dma"]).resolve())
    if isinstance(data.get("surface"), dict):
        resolve_surface_path(data["surface"], base)
    return data


class MaterialSpec(SceneSection):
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
    dma_max_misfit: float | None = Field(None, gt=0.0, description="a relative error > 0 (default 0.05)")
    temperature: float | None = Field(None, description="a temperature (scale of wlf/arrhenius T_ref)")
    wlf: WLFSpec | None = Field(None, description="a table {C1, C2, T_ref}")
    arrhenius: ArrheniusSpec | None = Field(None, description="a table {activation_energy, T_ref}")
    thickness: float | None = Field(None, gt=0.0, description="thickness > 0 (length: a layer on a rigid "
                                    "base; absent: the half-space)")
    base: Literal["bonded", "frictionless"] | None = Field(
        None, description='"bonded" or "frictionless" (the layer\'s interface to its rigid base)')
    _resolved: ResolvedMaterial | None = PrivateAttr(None)

    @model_validator(mode="after")
    def _layer(self) -> MaterialSpec:
        if self.base is not None and self.thickness is None:
            raise scene_error("base", self.base, "a base condition needs material.thickness (a layer); the "
                                                 "half-space has no base")
        return self

    @model_validator(mode="after")
    def _exclusive_and_defaults(self) -> MaterialSpec:
        shorthand = self.c is not None or self.lambdas is not None
        forms = [name for name, given in (("creep", self.creep is not None), ("c/lambdas", shorthand),
                                          ("relaxation", self.relaxation is not None),
                                          ("dma", self.dma is not None)) if given]
        if len(forms) > 1:
            raise scene_error(forms[0].split("/")[0], f"given together with material.{forms[1]}",
                               "give either material.creep, the shorthand material.c + material.lambdas, "
                               "material.relaxation or material.dma (not two of them)")
        from_series = self.relaxation is not None or self.dma is not None
        if from_series:
            for key in ("E", "E_long"):
                if getattr(self, key) is not None:
                    raise scene_error(key, getattr(self, key),
                                       f"E and E_long follow from material.{forms[0]}; "
                                       f"remove material.{key}")
        if self.E is not None and self.E_long is not None:
            raise scene_error(
                "E", f"{self.E!r} and material.E_long = {self.E_long!r}",
                "give exactly one of material.E (instantaneous) or material.E_long (long-term)")
        if self.E is None and self.E_long is None and not from_series:
            self.E = 1.0
        if self.lambdas is not None and self.c is None:
            raise scene_error("lambdas", self.lambdas, "material.lambdas needs material.c (c >= 1)")
        if self.c is not None and self.c > 1.0 and not self.lambdas:
            raise scene_error("lambdas", self.lambdas, "c > 1 needs at least one retardation time")
        if self.dma_terms_per_decade is not None and self.dma is None:
            raise scene_error("dma_terms_per_decade", self.dma_terms_per_decade,
                               "only with material.dma (terms per decade of the fitted Prony series)")
        if self.dma_max_misfit is not None and self.dma is None:
            raise scene_error("dma_max_misfit", self.dma_max_misfit,
                               "only with material.dma (largest relative error in E' or E'' of the fit)")
        if self.dma is not None:
            self.dma = str(Path(self.dma).resolve())
        self._resolved = self._resolve()
        return self

    def _time_shift(self) -> tuple[str | None, float]:
        """(law, log10 a_T) of the temperature keys; raises scene errors for inconsistent keys."""
        if self.wlf is not None and self.arrhenius is not None:
            raise scene_error("wlf", "given together with material.arrhenius",
                               "give one shift law: material.wlf or material.arrhenius")
        law = "wlf" if self.wlf is not None else ("arrhenius" if self.arrhenius is not None else None)
        if law is None:
            if self.temperature is not None:
                raise scene_error("temperature", self.temperature,
                                   "needs a shift law: material.wlf = {C1, C2, T_ref} or "
                                   "material.arrhenius = {activation_energy, T_ref}")
            return None, 0.0
        spec = self.wlf if law == "wlf" else self.arrhenius
        assert spec is not None  # law names the one shift law given
        T = spec.T_ref if self.temperature is None else self.temperature
        try:
            if isinstance(spec, WLFSpec):
                log_a = wlf_log10_shift(T, spec.T_ref, spec.C1, spec.C2)
            else:
                log_a = arrhenius_log10_shift(T, spec.T_ref, spec.activation_energy)
            shift_factor(log_a)
        except ValueError as exc:
            raise scene_error("temperature", T, f"{exc} (with material.{law})") from None
        return law, log_a

    def _resolve(self) -> ResolvedMaterial:
        law, log_a = self._time_shift()
        a_T = shift_factor(log_a)
        curve = fit = None
        misfit: dict[str, float] | None = None
        if self.dma is not None:
            per = self.dma_terms_per_decade or DEFAULT_PER_DECADE
            try:
                curve = read_master_curve(self.dma)
                fit = fit_relaxation(curve.omega, curve.storage, curve.loss, per_decade=per)
            except MasterCurveError as exc:
                raise scene_error("dma", self.dma, str(exc)) from None
            except ValueError as exc:
                raise scene_error("dma", self.dma,
                                   f"DMA file {self.dma!r}: cannot be fitted: {exc}") from None
            misfit = self._check_misfit(curve, fit)
            series = fit.series
        elif self.relaxation is not None:
            series = self.relaxation.series()
        else:
            terms = self._creep_terms()
            if self.E_long is not None:
                base = Material.from_long_term(self.E_long, self.nu, terms)
            else:
                assert self.E is not None  # the validator sets E = 1 when neither modulus is given
                base = Material(E=float(self.E), nu=self.nu, terms=terms)
            if not base.c_eff <= MAX_MODULUS_RATIO:
                key = "creep" if self.creep is not None else "c"
                raise scene_error(key, getattr(self, key),
                                   f"c_eff = E/E_long = {base.c_eff:.4g}, more than {MAX_MODULUS_RATIO:.0e}: "
                                   "the contact's instantaneous and long-term scales cannot both be "
                                   "resolved in double precision; allowed: c_eff <= "
                                   f"{MAX_MODULUS_RATIO:.0e}")
            return ResolvedMaterial(material=base.time_shifted(a_T), law=law, log10_a_T=log_a)
        shifted = series.time_shifted(a_T)
        key = "dma" if self.dma is not None else "relaxation"
        kept, dropped = split_negligible(shifted)
        try:
            material = relaxation_to_creep(kept, self.nu)
        except ValueError as exc:
            raise scene_error(key, self.dma if self.dma is not None else "(the series)",
                               f"no stable creep form: {exc}; allowed: E(0)/E_inf <= "
                               f"{MAX_MODULUS_RATIO:.0e}") from None
        return ResolvedMaterial(material=material, relaxation=shifted,
                                check=compliance_check(shifted, material), curve=curve, fit=fit, law=law,
                                log10_a_T=log_a, dropped=dropped, misfit=misfit)

    def _check_misfit(self, curve: MasterCurve, fit: PronyFit) -> dict[str, float]:
        """The fit's largest relative errors in E' and E'' at the file's frequencies, recomputed from the
        fitted series (:func:`elastowear.scene.dma.prony_misfit`), against ``dma_max_misfit``; a scene
        error naming the file, the misfit and the key above it."""
        bound = DMA_MAX_MISFIT if self.dma_max_misfit is None else self.dma_max_misfit
        terms = fit.series.terms
        e_s, e_l = prony_misfit(curve, fit.series.E_inf, np.array([t.E for t in terms]),
                                np.array([t.tau for t in terms]))
        worst = max(e_s, e_l)
        if worst > bound:
            which = "E'" if e_s >= e_l else "E''"
            raise scene_error("dma", self.dma,
                              f"DMA file {self.dma!r}: the fitted Prony series misses the data by "
                              f"{100 * worst:.3g} % (largest relative error, in {which}; "
                              f"E' {100 * e_s:.3g} %, E'' {100 * e_l:.3g} %), above "
                              f"material.dma_max_misfit = {bound:g}; allowed: a master curve a relaxation "
                              "series can follow (E' rising, E'' positive, consistent with each other), "
                              "more material.dma_terms_per_decade, or a larger material.dma_max_misfit")
        return {"storage_max_rel_error": e_s, "loss_max_rel_error": e_l, "max_rel_error": worst,
                "bound": bound}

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
        """The :class:`bem.material.viscoelastic.Material` of this section (moduli in the scene's stress
        unit, time
        constants shifted to ``temperature``)."""
        if self._resolved is None:
            self._resolved = self._resolve()
        if self.thickness is not None and self._resolved.material.thickness is None:
            # a layer of the same material on a rigid base (physics.md §9)
            self._resolved = replace(self._resolved, material=replace(
                self._resolved.material, thickness=self.thickness, base=self.base or "bonded"))
        return self._resolved.material

    def derived(self) -> dict[str, Any]:
        """Material part of :func:`derived`: ``creep`` (the resolved terms ``{k, lambda}``), ``relaxation``
        (``E_inf``, ``E0``, ``terms`` ``{E, tau}`` the creep terms were converted from, at the scene
        temperature), ``conversion`` (:class:`bem.material.prony.ComplianceCheck`, with ``dropped_terms``,
        the negligible terms left out, and a ``notice`` when there are any), ``dma_fit`` (file, points,
        units,
        tau grid at T_ref, fit errors), ``a_T`` and ``temperature`` (``T``, ``T_ref``, ``law``,
        ``log10_a_T``); ``None`` where not used."""
        self.build()
        res = self._resolved
        assert res is not None  # build() resolves the section
        mat = res.material
        out: dict[str, Any] = {
            "creep": [{"k": t.k, "lambda": t.lam} for t in mat.terms],
            "relaxation": None, "conversion": None, "dma_fit": None, "a_T": res.a_T, "temperature": None,
            "layer": None if mat.thickness is None else {"thickness": mat.thickness, "base": mat.base},
        }
        if res.relaxation is not None:
            rs = res.relaxation
            out["relaxation"] = {"E_inf": rs.E_inf, "E0": rs.E0,
                                 "terms": [{"E": t.E, "tau": t.tau} for t in rs.terms]}
            assert res.check is not None  # a relaxation series always comes with its conversion check
            out["conversion"] = res.check.as_dict()
            out["conversion"]["dropped_terms"] = [{"E": t.E, "tau": t.tau} for t in res.dropped]
            if res.dropped:
                out["conversion"]["notice"] = (
                    f"{len(res.dropped)} relaxation term(s) with E_i/E_inf <= {NEGLIGIBLE:g} left out of the "
                    "creep conversion (below double-precision relevance)")
        if res.fit is not None:
            assert res.curve is not None  # a fit is always made from a master curve
            out["dma_fit"] = {**res.curve.as_dict(), **res.fit.as_dict(), "misfit": res.misfit}
        if res.law is not None:
            spec = self.wlf if res.law == "wlf" else self.arrhenius
            assert spec is not None  # law names the one shift law given
            out["temperature"] = {"T": spec.T_ref if self.temperature is None else self.temperature,
                                  "T_ref": spec.T_ref, "law": res.law, "log10_a_T": res.log10_a_T}
        return out
