"""``elastowear run``: one scene through contact -> stress profile -> wear, plus VTK files and plots.

Only the stages ``[output] want`` needs are computed (:func:`plan_stages`): ``stress_profile``,
``stress_xz``, ``vtk`` and ``plots`` need ``contact``; ``wear`` needs ``stress_profile``. Outputs go
through :class:`elastowear.output.files.RunDirectory` (all-or-nothing, ``summary.json`` written last) and
every
number and array is checked finite before it is written (:class:`elastowear.output.files.NumericalError`).

Files (in the scene's units):

* ``summary.json``: ``scene`` (resolved; ``stress.depth``/``stress.points`` absent = automatic, the
  values used are ``stress.depth_range``/``stress.points``),
  ``derived``, ``contact``, ``stress``, ``stress_xz``, ``wear`` (``null`` when not computed), ``timing``
  (seconds per stage), ``versions``, ``files``.
* contact: ``pressure.npz`` and ``pressure.csv`` (see :func:`elastowear.output.files.write_pressure`).
* stress_profile: ``stress_profile.csv`` (``depth``, ``sigma_tilde`` = max over x of sigma_p / E_long,
  ``x_of_max``, ``sigma_p`` = max over x of sigma_p). The summary's maximum (``max_reduced_stress``,
  ``depth_of_max``, ``x_of_max``), of the profile and of the XZ plane, is refined between the sampled
  depths (:func:`bem.stress.refine_profile_peak`: exact line evaluations, Brent's method), so it is at or
  above the largest sample and its depth is not limited by the sample spacing.
* wear: ``wear_curve.csv`` (``path`` S', ``wear`` h). The summary's ``wear`` block adds ``threshold``,
  ``damaged_depth``, ``resolution``, ``note`` (why there is no wear, if there is none) and
  ``resolution_check`` (:func:`wear.kinetics.resolution_check`: the reported figures at double
  ``wear.resolution``). With a threshold and an automatic ``stress.depth`` the profile is extended until
  it covers the damaged zone (:func:`_cover_damaged_zone`).
* stress_profile and stress_xz are taken along the track ``y`` = ``stress.track``, by default the most
  loaded asperity's y (:func:`track_of`; summary key ``track``).
* contact: also ``asperity_loads.csv`` (:func:`asperity_table`: per asperity radius, apex height, load,
  load share, area, maximum pressure, extent); plots: ``load_shares.png`` (histogram) for
  ``HISTOGRAM_MIN_ASPERITIES`` or more asperities.
* stress_xz: the stresses on a uniform grid of the plane y = track (:func:`xz_grid`), to ``stress.depth``
  or, by default, 4 equivalent contact radii deep (written by vtk and plots).
* vtk: ``pressure.vti``, and ``stress_xz.vti`` if stress_xz was computed (:mod:`elastowear.output.vtk`).
* plots: ``pressure_map.png``, ``stress_xz.png``, ``stress_profile.png``, ``wear_curve.png`` for the
  stages computed (:mod:`elastowear.output.plots`).
"""

from __future__ import annotations

import functools
import importlib.metadata as md
import platform
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from elastowear.output.files import (
    NumericalError,
    RunDirectory,
    check_finite,
    write_csv,
    write_json,
    write_pressure,
)
from elastowear.runtime.precompile import Precompiler, offered_stages
from elastowear.scene import WANT_NAMES, Scene, SceneError, derived, load_scene
from elastowear.wear_stage import stage_wear as _stage_wear

#: Which computed stages each wanted item needs.
NEEDS: dict[str, tuple[str, ...]] = {
    "contact": ("contact",),
    "stress_profile": ("contact", "stress_profile"),
    "stress_xz": ("contact", "stress_xz"),
    "wear": ("contact", "stress_profile", "wear"),
    "vtk": ("contact", "vtk"),
    "plots": ("contact", "plots"),
}
#: Most points of the XZ stress grid along x and along depth.
XZ_MAX_X = 241
XZ_DEPTHS = 121
#: Depth of the XZ plane when ``stress.depth`` is not given, in equivalent contact radii sqrt(A/pi).
XZ_DEPTH_RADII = 4.0
#: Margin of the XZ plane beyond the outermost contacts, as a fraction of its depth.
XZ_MARGIN = 0.5
#: Scenes with at least this many asperities get the load-share histogram ``load_shares.png``.
HISTOGRAM_MIN_ASPERITIES = 5
#: Depth chunks of the stress evaluations when a progress bar is shown (one call otherwise: chunking
#: repeats the FFT set-up).
CHUNKS = 8
#: Automatic profile depth with a fatigue threshold (:func:`_cover_damaged_zone`): depths added per round,
#: margin beyond the far-field estimate of the damaged zone's bottom, and most rounds.
COVER_POINTS = 40
COVER_MARGIN = 1.25
COVER_ROUNDS = 6
#: Columns of ``stress_profile.csv`` (and of :attr:`elastowear.Result.profile`).
PROFILE_COLUMNS = ("depth", "sigma_tilde", "x_of_max", "sigma_p")
#: Distributions reported under ``versions``.
PACKAGES = ("elastowear", "numpy", "scipy", "numba", "pydantic", "pyvista", "vtk", "matplotlib", "tqdm",
            "tomli-w", "scikit-fem", "meshio", "dask", "distributed")


def plan_stages(want: Sequence[str]) -> list[str]:
    """The stages to run for ``want``, in execution order (dependencies included)."""
    needed = {s for w in want for s in NEEDS[w]}
    return [s for s in WANT_NAMES if s in needed]


@functools.cache
def _versions() -> tuple[tuple[str, str | None], ...]:
    out: list[tuple[str, str | None]] = [("python", platform.python_version())]
    for name in PACKAGES:
        try:
            out.append((name, md.version(name)))
        except md.PackageNotFoundError:
            out.append((name, None))
    return tuple(out)


def versions() -> dict[str, str | None]:
    """Python and package versions (``None`` for a package that is not installed); read once per process
    (about 20 ms: the metadata of every distribution)."""
    return dict(_versions())


def _bar(progress: bool, desc: str, total: int | None = None) -> tqdm:
    return tqdm(total=total, desc=desc, file=sys.stderr, leave=False,
                disable=not (progress and sys.stderr.isatty()))


def _chunks(values: np.ndarray, bar: tqdm) -> list[np.ndarray]:
    """Split ``values`` for progress reporting (a single chunk when the bar is disabled)."""
    return [values] if bar.disable else np.array_split(values, min(CHUNKS, len(values)))


def _contact_radius(contact: Mapping[str, Any]) -> float:
    """Equivalent radius sqrt(A/pi) of the largest asperity contact (length)."""
    return float(np.sqrt(max(a["contact_area"] for a in contact["asperities"]) / np.pi))


# -- stages ---------------------------------------------------------------------------------------------
def _stage_contact(scene: Scene, progress: bool) -> tuple[Any, dict[str, Any]]:
    from bem.solver.contact import ContactError, ContactModelError, solve_contact

    asp, sl = scene.asperities, scene.sliding
    with _bar(progress, "contact (active-set iterations)") as bar:
        def report(iteration: int, residual: float, active: int) -> None:
            bar.update(1)
            bar.set_postfix(residual=f"{residual:.2e}", active=active, refresh=False)

        try:
            sol = solve_contact(scene.material.build(), asp.radii_array(), asp.centres(), sl.load,
                                sl.velocity, cells=scene.mesh.cells, method="fast", tol=1e-8, progress=report,
                                heights=asp.heights_array())
        except ContactModelError as exc:
            raise SceneError(f"sliding.load = {sl.load!r}: {exc}") from None
        except ValueError as exc:
            if not str(exc).startswith("cells:"):
                raise
            # the plan grew past the cell budget while the contacts spread (a long viscoelastic wake)
            raise SceneError(f"mesh.cells = {scene.mesh.cells}: during the solve {exc}") from None
        except ContactError as exc:
            raise NumericalError(f"contact solver: {exc}") from exc
    summary = dict(sol.to_summary())
    check_finite("contact", summary)
    for i, p in enumerate(sol.patches):
        check_finite(f"contact.pressure[{i}]", p.p)
    return sol, summary


def track_of(scene: Scene, contact: Mapping[str, Any]) -> float:
    """The track y (length) of the stress profile and the XZ plane: ``stress.track`` if given, else the y
    of the most loaded asperity (physics.md §6, general asperity systems)."""
    if scene.stress.track is not None:
        return float(scene.stress.track)
    loads = [a["load"] for a in contact["asperities"]]
    return float(contact["asperities"][int(np.argmax(loads))]["y"])


def _on_track(contact: Mapping[str, Any], track: float) -> list[Mapping[str, Any]]:
    """The asperities whose contact (equivalent radius sqrt(A/pi)) the track crosses; all if none does."""
    on = [a for a in contact["asperities"]
          if a["load"] > 0 and abs(a["y"] - track) <= np.sqrt(a["contact_area"] / np.pi)]
    return on or list(contact["asperities"])


def asperity_table(scene: Scene, contact: Mapping[str, Any]) -> dict[str, list[Any]]:
    """Columns of ``asperity_loads.csv``: per asperity (in the order of the positions) ``index``, ``x``,
    ``y``, ``radius``, ``height`` (apex, length), ``load`` (force), ``load_share`` (load / total),
    ``contact_area``, ``max_pressure``, ``x_min``, ``x_max``."""
    asp = scene.asperities
    rows = contact["asperities"]
    total = scene.sliding.load
    return {
        "index": list(range(len(rows))),
        "x": [a["x"] for a in rows], "y": [a["y"] for a in rows],
        "radius": asp.radii_array().tolist(), "height": asp.heights_array().tolist(),
        "load": [a["load"] for a in rows], "load_share": [a["load"] / total for a in rows],
        "contact_area": [a["contact_area"] for a in rows], "max_pressure": [a["max_pressure"] for a in rows],
        "x_min": [a["x_min"] for a in rows], "x_max": [a["x_max"] for a in rows],
    }


def _stage_stress_profile(scene: Scene, sol: Any, contact: Mapping[str, Any], E_long: float,
                          progress: bool) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    from bem.stress import default_depths
    from bem.stress.derived import DEFAULT_DEPTH_RADII
    from bem.stress.groups import grouped_reduced_stress_profile

    a = _contact_radius(contact)
    track = track_of(scene, contact)
    depth = scene.stress.depth
    window = scene.wear.window_used()
    if depth is None and "wear" in scene.output.want and np.isfinite(window):
        depth = max(DEFAULT_DEPTH_RADII * a, window)  # the profile covers the damage window
    mat = scene.material.build()
    if mat.thickness is not None:  # a layer: the profile ends at the base
        depth = min(DEFAULT_DEPTH_RADII * a if depth is None else depth, mat.thickness)
    depths = np.asarray(default_depths(a, depth=depth, points=scene.stress.points), dtype=float)
    sig, xm = [], []
    with _bar(progress, "stress profile (depths)", total=len(depths)) as bar:
        for chunk in _chunks(depths, bar):
            if mat.thickness is not None:
                from bem.layer.profile import layer_reduced_profile

                smax, xmax = layer_reduced_profile(sol.patches, scene.material.nu, chunk, track,
                                                   mat.thickness, mat.base)
            else:
                prof = grouped_reduced_stress_profile(sol.patches, scene.material.nu, chunk, y=track,
                                                      depth_max=float(depths.max()))
                smax, xmax = prof.sigma_max, prof.x_of_max
            sig.append(np.asarray(smax, dtype=float))
            xm.append(np.asarray(xmax, dtype=float))
            bar.update(len(chunk))
    data = {"depth": depths, "sigma_p": np.concatenate(sig), "x_of_max": np.concatenate(xm)}
    if scene.stress.depth is None and "wear" in scene.output.want and mat.thickness is None:
        _cover_damaged_zone(data, sol, scene, E_long, track)
    depths = data["depth"]
    data["sigma_tilde"] = data["sigma_p"] / E_long
    for name, v in data.items():
        check_finite(f"stress_profile.{name}", v)
    peak = _peak(scene, sol, depths, data["sigma_p"], data["x_of_max"], track)
    summary = {
        "max_reduced_stress": peak.stress,
        "max_reduced_stress_over_E_long": peak.stress / E_long,
        "depth_of_max": peak.depth,
        "x_of_max": peak.x,
        "depth_range": [float(depths[0]), float(depths[-1])],
        "points": int(len(depths)),
        "track": track,
    }
    return data, summary


def _cover_damaged_zone(data: dict[str, np.ndarray], sol: Any, scene: Scene, E_long: float,
                        track: float = 0.0) -> None:
    """Extend the automatic profile (in place) below its last depth until it covers the damaged zone of a
    fatigue threshold: while ``sigma_p/E_long`` at the last depth is still above ``wear.threshold`` (and
    the window reaches deeper), add ``COVER_POINTS`` depths down to ``COVER_MARGIN`` times the depth where
    the 1/z^2 far field would meet the threshold (at most ``COVER_ROUNDS`` times; beyond, the kinetics
    extend the profile like 1/z^2). No-op without a threshold."""
    from bem.stress.groups import grouped_reduced_stress_profile

    th, window = scene.wear.threshold, scene.wear.window_used()
    for _ in range(COVER_ROUNDS):
        z_last, s_last = float(data["depth"][-1]), float(data["sigma_p"][-1]) / E_long
        if not (th > 0.0 and s_last > th and window > z_last):
            return
        deepest = min(window, COVER_MARGIN * z_last * np.sqrt(s_last / th))
        extra = np.geomspace(z_last, deepest, COVER_POINTS + 1)[1:]
        prof = grouped_reduced_stress_profile(sol.patches, scene.material.nu, extra, y=track)
        data["depth"] = np.concatenate((data["depth"], extra))
        data["sigma_p"] = np.concatenate((data["sigma_p"], np.asarray(prof.sigma_max, dtype=float)))
        data["x_of_max"] = np.concatenate((data["x_of_max"], np.asarray(prof.x_of_max, dtype=float)))


def xz_grid(sol: Any, contact: Mapping[str, Any], depth: float,
            track: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Uniform XZ grid (length): x on lattice cell centres (every k-th, at most ``XZ_MAX_X``) spanning the
    contacts the track ``y`` crosses plus a margin of ``XZ_MARGIN * depth``, and ``XZ_DEPTHS`` depths from
    0 to ``depth`` (:func:`_xz_depth`). Of contacts in groups far apart (:mod:`bem.stress.groups`) the
    plane shows the group of the most loaded one; the others enter as their far field."""
    from bem.plan.box_groups import group_boxes
    from bem.stress.groups import separation

    h = sol.h
    on = _on_track(contact, track)
    if len(on) > 1:
        ends = np.array([[min(a["x_min"], a["x"]), 0.0, max(a["x_max"], a["x"]), 0.0] for a in on])
        labels = group_boxes(ends[:, :2], ends[:, 2:], separation(sol.patches, depth))
        heaviest = labels[int(np.argmax([a["load"] for a in on]))]
        on = [a for a, g in zip(on, labels, strict=True) if g == heaviest]
    lo = min(min(a["x_min"], a["x"]) for a in on) - XZ_MARGIN * depth
    hi = max(max(a["x_max"], a["x"]) for a in on) + XZ_MARGIN * depth
    ox = sol.patches[0].x0  # the lattice's columns (it moves with the scene)
    i_lo, i_hi = int(np.floor((lo - ox) / h)), int(np.ceil((hi - ox) / h))
    step = max(1, int(np.ceil((i_hi - i_lo) / (XZ_MAX_X - 1))))
    x = ox + h * (i_lo + step * np.arange((i_hi - i_lo) // step + 1))
    return x, np.linspace(0.0, depth, XZ_DEPTHS)


def _stage_stress_xz(scene: Scene, sol: Any, contact: Mapping[str, Any], depth: float, E_long: float,
                     progress: bool) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    from bem.stress.groups import grouped_stress_on_xz_plane

    track = track_of(scene, contact)
    mat = scene.material.build()
    if mat.thickness is not None:  # a layer: its Fourier solution on the contact's lattice, down to the base
        from bem.layer.profile import layer_track_stress

        z = np.linspace(0.0, min(depth, mat.thickness), XZ_DEPTHS)
        x, stress = layer_track_stress(sol.patches, scene.material.nu, z, track, mat.thickness, mat.base)
        step = max(1, int(np.ceil(len(x) / XZ_MAX_X)))
        return _xz_result(scene, sol, x[::step], z, stress[::step], E_long, track)
    x, z = xz_grid(sol, contact, depth, track)
    parts = []
    with _bar(progress, "stress XZ plane (depths)", total=len(z)) as bar:
        for chunk in _chunks(z, bar):
            parts.append(np.asarray(grouped_stress_on_xz_plane(sol.patches, scene.material.nu, x, chunk,
                                                               y=track, depth_max=depth), float))
            bar.update(len(chunk))
    return _xz_result(scene, sol, x, z, np.concatenate(parts, axis=1), E_long, track)


def _peak(scene: Scene, sol: Any, depths: np.ndarray, sigma: np.ndarray, x_of_max: np.ndarray,
          track: float) -> Any:
    """The maximum of a sampled profile ``sigma`` (stress) over ``depths``, refined below the sample
    spacing by exact evaluations (:func:`bem.stress.refine_profile_peak`) on the half-space, on the group
    of patches holding it (a far-apart group's field is below the grouping's bound there); a layer's is the
    largest sample (its Fourier solution is evaluated on the lattice only)."""
    from bem.stress import ProfilePeak, refine_profile_peak
    from bem.stress.groups import patch_groups

    k = int(np.argmax(sigma))
    if scene.material.build().thickness is not None:
        return ProfilePeak(depth=float(depths[k]), stress=float(sigma[k]), x=float(x_of_max[k]),
                           evaluations=0)
    labels = patch_groups(sol.patches, float(depths.max()))
    centres = np.array([p.x0 + 0.5 * (p.p.shape[0] - 1) * p.h for p in sol.patches])
    home = labels[int(np.argmin(np.abs(centres - x_of_max[k])))]
    group = [p for p, lab in zip(sol.patches, labels, strict=True) if lab == home]
    return refine_profile_peak(group, scene.material.nu, depths, sigma, y=track)


def _xz_result(scene: Scene, sol: Any, x: np.ndarray, z: np.ndarray, stress: np.ndarray, E_long: float,
               track: float) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The XZ plane's arrays and summary from its stresses ``(nx, nz, 6)``."""
    from bem.stress import von_mises

    vm = np.asarray(von_mises(stress), dtype=float)
    check_finite("stress_xz.stress", stress)
    check_finite("stress_xz.von_mises", vm)
    peak = _peak(scene, sol, z, vm.max(axis=0), x[np.argmax(vm, axis=0)], track)
    summary = {
        "max_reduced_stress": peak.stress,
        "max_reduced_stress_over_E_long": peak.stress / E_long,
        "x_of_max": peak.x,
        "depth_of_max": peak.depth,
        "x_range": [float(x[0]), float(x[-1])],
        "depth_range": [float(z[0]), float(z[-1])],
        "shape": [len(x), len(z)],
        "track": track,
    }
    return {"x": x, "z": z, "stress": stress, "von_mises": vm}, summary


# -- the run --------------------------------------------------------------------------------------------
@dataclass
class Computed:
    """What :func:`compute` produced, in the scene's units (see the module docstring for the arrays).

    ``summary``: the content of ``summary.json`` (``files`` lists what :func:`write` writes);
    ``contact``: the :class:`bem.solver.contact.ContactSolution`; ``profile``: the stress-profile columns;
    ``xz``: ``x``, ``z``, ``stress`` (6, nx, nz), ``von_mises`` (nx, nz); ``wear``: the
    :class:`wear.kinetics.WearResult`. ``None`` for what the scene did not ask for.
    """

    scene: Scene
    stages: list[str]
    summary: dict[str, Any]
    contact: Any = None
    profile: dict[str, np.ndarray] | None = None
    xz: dict[str, np.ndarray] | None = None
    wear: Any = None


def output_files(stages: list[str], xz: bool, n: int = 1, height_map: bool = False) -> list[str]:
    """The files a run of ``stages`` writes (``xz``: the XZ plane was computed; ``n`` asperities;
    ``height_map``: a scene solved on its height map, :mod:`elastowear.map_pipeline`), ``summary.json``
    last."""
    files: list[str] = []
    if "contact" in stages:
        files += ["pressure.npz"] if height_map else ["pressure.npz", "pressure.csv", "asperity_loads.csv"]
    if "stress_profile" in stages:
        files.append("stress_profile.csv")
    if "wear" in stages:
        files.append("wear_curve.csv")
    if "vtk" in stages:
        files += ["pressure.vti"] + (["stress_xz.vti"] if xz else [])
    if "plots" in stages:
        files.append("pressure_map.png")
        if height_map:
            files.append("contact_spots.png")
        elif n >= HISTOGRAM_MIN_ASPERITIES:
            files.append("load_shares.png")
        files += ["stress_xz.png"] if xz else []
        files += ["stress_profile.png"] if "stress_profile" in stages else []
        files += ["wear_curve.png"] if "wear" in stages else []
    return files + ["summary.json"]


def compute(scene: Scene, progress: bool = True, precompile: bool | Precompiler = False) -> Computed:
    """Compute every stage ``scene.output.want`` needs, in memory (nothing is written).

    ``precompile``: ``True`` compiles the kernels of the later stages in a second process during the
    contact stage if numba's cache lacks them (:mod:`elastowear.runtime.precompile`); or such a child, started
    earlier by the caller. The child is stopped when the stages are done.

    Raises :class:`elastowear.output.files.NumericalError` (solver failure or a non-finite result).
    """
    t_start = time.perf_counter()
    stages = plan_stages(scene.output.want)
    if not isinstance(precompile, Precompiler):
        precompile = Precompiler(offered_stages(stages) if precompile else [])
    with precompile as pre:
        return _compute(scene, progress, stages, pre, t_start)


def _compute(scene: Scene, progress: bool, stages: list[str], pre: Precompiler, t_start: float) -> Computed:
    der = derived(scene)
    check_finite("derived", der)
    E_long = float(der["E_long"])
    timing: dict[str, float] = {}
    summary: dict[str, Any] = {"scene": scene.to_dict(json_safe=True, resolved=True), "derived": der,
                               "contact": None, "stress": None, "stress_xz": None, "wear": None,
                               "timing": timing, "versions": versions(), "files": []}
    res = Computed(scene, stages, summary)

    def timed(name: str, t0: float) -> None:
        timing[name] = time.perf_counter() - t0

    if scene.is_map:
        from elastowear.map_pipeline import compute_map

        done = compute_map(scene, stages, summary, E_long, progress)
        res.contact, res.profile = done["contact"], done["profile"]
        res.xz, res.wear = done["xz"], done["wear"]
        summary["files"] = output_files(stages, res.xz is not None, height_map=True)
        timing["total"] = time.perf_counter() - t_start
        return res
    if "contact" in stages:
        t0 = time.perf_counter()
        res.contact, summary["contact"] = _stage_contact(scene, progress)
        timed("contact", t0)
    if "stress_profile" in stages:
        t0 = time.perf_counter()
        pre.wait("stress_profile")
        res.profile, summary["stress"] = _stage_stress_profile(scene, res.contact, summary["contact"], E_long,
                                                               progress)
        timed("stress_profile", t0)
    if "stress_xz" in stages:
        t0 = time.perf_counter()
        depth = _xz_depth(scene, summary["contact"])
        res.xz, summary["stress_xz"] = _stage_stress_xz(scene, res.contact, summary["contact"], depth, E_long,
                                                        progress)
        timed("stress_xz", t0)
    if "wear" in stages:
        t0 = time.perf_counter()
        pre.wait("wear")
        assert res.profile is not None  # plan_stages runs stress_profile before wear
        family = None
        if scene.material.thickness is not None:  # a layer wears thin: its profile at smaller thicknesses
            from elastowear.thinning_stage import profile_family

            family = profile_family(scene, res.contact, summary["contact"], res.profile, E_long, progress)
        res.wear, summary["wear"] = _stage_wear(scene, res.profile, family)
        timed("wear", t0)
    summary["files"] = output_files(stages, res.xz is not None, scene.asperities.n)
    timing["total"] = time.perf_counter() - t_start
    return res


def write(res: Computed, out: Path) -> None:
    """Write the files of ``res.summary["files"]`` into the directory ``out`` (``summary.json`` last);
    the time taken is added to ``res.summary["timing"]`` (``vtk``, ``plots``, ``total``)."""
    scene, stages, summary, sol = res.scene, res.stages, res.summary, res.contact
    timing = summary["timing"]
    t_start = time.perf_counter()
    if scene.is_map:
        from elastowear.map_pipeline import write_map

        timing["total"] += time.perf_counter() - t_start
        write_map(res, out, PROFILE_COLUMNS)
        return
    written: list[str] = []
    if sol is not None:
        written += write_pressure(out, sol.patches, scene.asperities.centres(),
                                  [r.members for r in sol.plan.regions])
        write_csv(out / "asperity_loads.csv", asperity_table(scene, summary["contact"]))
        written.append("asperity_loads.csv")
    if res.profile is not None:
        write_csv(out / "stress_profile.csv", {k: res.profile[k] for k in PROFILE_COLUMNS})
        written.append("stress_profile.csv")
    if res.wear is not None:
        write_csv(out / "wear_curve.csv", {"path": res.wear.path, "wear": res.wear.wear})
        written.append("wear_curve.csv")
    if "vtk" in stages:
        from elastowear.output import vtk

        t0 = time.perf_counter()
        vtk.write_pressure_vti(out / "pressure.vti", sol.patches, sol.owners())
        written.append("pressure.vti")
        if res.xz is not None:
            vtk.write_stress_xz_vti(out / "stress_xz.vti", res.xz["x"], res.xz["z"], res.xz["stress"],
                                    res.xz["von_mises"], summary["stress_xz"]["track"])
            written.append("stress_xz.vti")
        timing["vtk"] = time.perf_counter() - t0
    if "plots" in stages:
        t0 = time.perf_counter()
        written += _plots(res, out)
        timing["plots"] = time.perf_counter() - t0
    written.append("summary.json")
    if written != summary["files"]:
        raise RuntimeError(f"internal: wrote {written}, the summary lists {summary['files']}")
    timing["total"] += time.perf_counter() - t_start
    write_json(out / "summary.json", summary, "summary")


def _plots(res: Computed, out: Path) -> list[str]:
    from elastowear.output import plots

    scene, summary, sol = res.scene, res.summary, res.contact
    xz, profile, wear = res.xz, res.profile, res.wear
    E_long = float(summary["derived"]["E_long"])
    asp = summary["contact"]["asperities"]
    files = ["pressure_map.png"]
    plots.pressure_map(out / "pressure_map.png", sol.patches, asp, title=_title(scene, "contact pressure"))
    if len(asp) >= HISTOGRAM_MIN_ASPERITIES:
        plots.load_shares(out / "load_shares.png", [a["load"] for a in asp], scene.sliding.load,
                          title=_title(scene, "load shares"))
        files.append("load_shares.png")
    if xz is not None:
        track = summary["stress_xz"]["track"]
        plots.stress_xz(out / "stress_xz.png", xz["x"], xz["z"], xz["von_mises"], E_long,
                        _on_track(summary["contact"], track),
                        title=_title(scene, f"reduced stress, plane y = {track:.4g}"))
        files.append("stress_xz.png")
    if profile is not None:
        plots.stress_profile(out / "stress_profile.png", profile["depth"], profile["sigma_tilde"],
                             title=_title(scene, "reduced-stress profile"))
        files.append("stress_profile.png")
    if wear is not None:
        plots.wear_curve(out / "wear_curve.png", wear.path, wear.wear, summary["wear"].get("events", []),
                         scene.wear.window_used(), title=_title(scene, "wear curve"),
                         threshold=scene.wear.threshold)
        files.append("wear_curve.png")
    return files


def run_scene(scene: Scene | Mapping[str, Any], out_dir: str | Path | None, force: bool = False,
              progress: bool = True, precompile: bool | Precompiler = False) -> dict[str, Any]:
    """Run one scene into ``out_dir`` and return the summary (the content of ``summary.json``).

    ``scene``: a validated :class:`Scene` or a dict (validated here first). ``force`` replaces an
    existing non-empty ``out_dir``. ``progress`` shows tqdm bars on stderr (only on a terminal).
    Raises :class:`elastowear.scene.SceneError` (bad input, incl. an existing output without ``force``) or
    :class:`elastowear.output.files.NumericalError` (solver failure or a non-finite result) and then leaves no
    ``out_dir`` behind (an existing one is untouched). ``precompile``: as :func:`compute`. The Python API
    is :func:`elastowear.run`.
    """
    return run_computed(scene, out_dir, force, progress, precompile).summary


def run_computed(scene: Scene | Mapping[str, Any], out_dir: str | Path | None, force: bool = False,
                 progress: bool = True, precompile: bool | Precompiler = False) -> Computed:
    """:func:`run_scene` returning everything computed; ``out_dir = None`` writes nothing."""
    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    if out_dir is None:
        return compute(scene, progress, precompile)
    with RunDirectory(out_dir, force) as rd:  # refuses an existing output before any work
        res = compute(scene, progress, precompile)
        write(res, rd.path)
        rd.commit()
    return res


def _xz_depth(scene: Scene, contact: Mapping[str, Any]) -> float:
    """Depth of the XZ plane (length): ``stress.depth`` if given, else ``XZ_DEPTH_RADII`` equivalent contact
    radii of the largest contact."""
    if scene.stress.depth is not None:
        return float(scene.stress.depth)
    return XZ_DEPTH_RADII * _contact_radius(contact)


def _title(scene: Scene, what: str) -> str:
    return f"{what[0].upper()}{what[1:]} | {scene.title}" if scene.title else f"{what[0].upper()}{what[1:]}"
