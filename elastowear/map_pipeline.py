"""The stages of a scene solved on its full height map (``[surface]``, ``model = "full"``; physics.md §8).

The same stages and files as an asperity scene (:mod:`elastowear.pipeline`), on the map's pixels:

* contact: :func:`bem.surface.solve_map_contact` (periodic cell or free map, elastic or viscoelastic
  steady sliding); ``contact`` adds ``area_fraction``, ``mean_gap``, ``patches`` (connected contact spots)
  and ``spot_radius`` (the largest spot's equivalent radius sqrt(A/pi), which scales the default depths).
  ``pressure.npz`` holds ``pressure``, ``gap``, ``heights`` and ``labels`` (contact spot per pixel) with
  the pixel centres ``x``, ``y``.
* stress_profile: the reduced stress per depth on every line ``y`` (:func:`bem.surface.stress.
  reduced_stress_lines`); the profile is taken along the track, ``stress.track`` (the nearest pixel line)
  or the worst line (the largest reduced stress anywhere); ``stress`` adds ``track_line``.
* stress_xz: all stress components on the track's XZ plane, every ``k``-th pixel column (at most
  ``XZ_MAX_X``).
* wear: the stress history along x on the track at each depth, counted by rainflow with Miner's sum
  (:mod:`wear.cycles`), enters the kinetics of §6 as its equivalent one-cycle amplitude
  (:func:`wear.cycles.equivalent_amplitude`, exact); one load history is one passage of the map (one
  period), so the path's ``L'`` is the map's length along x (``wear.load_history_length``).
* vtk: ``pressure.vti`` (cell data ``pressure``, ``gap``, ``height``, ``spot``); plots: ``pressure_map.png``
  and ``contact_spots.png`` (the spots over the height map).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from elastowear.errors import NumericalError, SceneError
from elastowear.output.files import check_finite, write_csv, write_json, write_npz
from elastowear.scene import Scene

#: Most columns of the XZ plane along x, and its depths.
XZ_MAX_X = 241
XZ_DEPTHS = 121
#: Depth of the XZ plane when ``stress.depth`` is not given, in spot radii.
XZ_DEPTH_RADII = 4.0
#: Relative tolerance of the map contact solve (its complementarity residual).
TOL = 1e-8


def spot_radius(sol: Any) -> float:
    """Equivalent radius sqrt(A/pi) of the largest contact spot (length)."""
    counts = np.bincount(np.asarray(sol.labels).ravel())[1:]
    largest = int(counts.max()) if counts.size else 1
    return float(np.sqrt(largest * sol.pixel**2 / np.pi))


def stage_contact(scene: Scene, progress: bool) -> tuple[Any, dict[str, Any]]:
    """The contact of the map; raises :class:`NumericalError` when the solve does not converge."""
    from bem.surface import MapContactError, solve_map_contact

    prepared = scene.prepared_surface
    assert prepared is not None
    try:
        sol = solve_map_contact(scene.material.build(), prepared.heights, prepared.pixel_size,
                                load=scene.sliding.load, velocity=scene.sliding.velocity,
                                periodic=prepared.periodic, tol=TOL)
    except MapContactError as exc:
        raise NumericalError(f"map contact solver: {exc}") from exc
    summary = dict(sol.to_summary())
    summary["model"] = "full"
    summary["spot_radius"] = spot_radius(sol)
    check_finite("contact", summary)
    check_finite("contact.pressure", sol.pressure)
    return sol, summary


def track_row(scene: Scene, ny: int, pixel: float) -> int | None:
    """The pixel line of ``stress.track`` (``y = j d``, the nearest), or ``None`` (the worst line)."""
    if scene.stress.track is None:
        return None
    j = int(round(scene.stress.track / pixel))
    if not 0 <= j < ny:
        raise SceneError(f"stress.track = {scene.stress.track!r}: outside the map; allowed: y in [0, "
                         f"{(ny - 1) * pixel:.6g}] (pixel lines y = j x {pixel:.6g})")
    return j


def stage_stress_profile(scene: Scene, sol: Any, contact: dict[str, Any], E_long: float
                         ) -> tuple[dict[str, np.ndarray], dict[str, Any], np.ndarray]:
    """The reduced-stress profile along the track; also returns the track's ``sigma_p`` (nx, nz)."""
    from bem.stress import default_depths
    from bem.stress.derived import DEFAULT_DEPTH_RADII
    from bem.surface.stress import reduced_stress_lines

    a = float(contact["spot_radius"])
    depth = scene.stress.depth
    window = scene.wear.window_used()
    if depth is None and "wear" in scene.output.want and np.isfinite(window):
        depth = max(DEFAULT_DEPTH_RADII * a, window)
    depths = np.asarray(default_depths(a, depth=depth, points=scene.stress.points), dtype=float)
    row = track_row(scene, sol.pressure.shape[1], sol.pixel)
    prof = reduced_stress_lines(sol.pressure, sol.pixel, scene.material.nu, depths, sol.periodic, track=row)
    data = {"depth": depths, "sigma_p": np.asarray(prof.sigma_max, float),
            "x_of_max": np.asarray(prof.x_of_max, float)}
    data["sigma_tilde"] = data["sigma_p"] / E_long
    for name, v in data.items():
        check_finite(f"stress_profile.{name}", v)
    k = int(np.argmax(data["sigma_p"]))
    summary = {
        "max_reduced_stress": float(data["sigma_p"][k]),
        "max_reduced_stress_over_E_long": float(data["sigma_tilde"][k]),
        "depth_of_max": float(depths[k]), "x_of_max": float(data["x_of_max"][k]),
        "depth_range": [float(depths[0]), float(depths[-1])], "points": int(len(depths)),
        "track": float(prof.track_y), "track_line": int(prof.track),
    }
    return data, summary, np.asarray(prof.line, float)


def stage_stress_xz(scene: Scene, sol: Any, contact: dict[str, Any], track: int, E_long: float
                    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """All stress components on the XZ plane through the track."""
    from bem.stress import von_mises
    from bem.surface.stress import stress_line_components

    depth = scene.stress.depth if scene.stress.depth is not None else XZ_DEPTH_RADII * contact["spot_radius"]
    z = np.linspace(0.0, float(depth), XZ_DEPTHS)
    nx = sol.pressure.shape[0]
    step = max(1, int(np.ceil(nx / XZ_MAX_X)))
    nu = scene.material.nu
    stress = stress_line_components(sol.pressure, sol.pixel, nu, z, track, sol.periodic)[::step]
    x = sol.pixel * np.arange(nx)[::step]
    vm = np.asarray(von_mises(stress), float)
    check_finite("stress_xz.stress", stress)
    i, k = np.unravel_index(int(np.argmax(vm)), vm.shape)
    summary = {
        "max_reduced_stress": float(vm[i, k]), "max_reduced_stress_over_E_long": float(vm[i, k] / E_long),
        "x_of_max": float(x[i]), "depth_of_max": float(z[k]), "x_range": [float(x[0]), float(x[-1])],
        "depth_range": [float(z[0]), float(z[-1])], "shape": [len(x), len(z)],
        "track": float(track * sol.pixel),
    }
    return {"x": x, "z": z, "stress": stress, "von_mises": vm}, summary


def stage_wear(scene: Scene, sol: Any, profile: dict[str, np.ndarray], line: np.ndarray, E_long: float
               ) -> tuple[Any, dict[str, Any]]:
    """Wear kinetics driven by the rainflow-counted history of each depth (module docstring)."""
    from wear.cycles import equivalent_amplitude
    from wear.kinetics import KineticsTooLarge, WearParameters, resolution_check, run_kinetics

    w = scene.wear
    length = sol.pressure.shape[0] * sol.pixel
    sigma_eq = equivalent_amplitude(line / E_long, w.m, sol.periodic, w.threshold)
    params = WearParameters(g=w.g, m=w.m, cycle_time=w.cycle_time, window=w.window_used(),
                            initial_damage=w.initial_damage, path=w.path, spacing_ratio=length,
                            resolution=w.resolution, threshold=w.threshold)
    try:
        result = run_kinetics(profile["depth"], sigma_eq, params)
    except KineticsTooLarge as exc:
        raise SceneError(f"wear.path = {w.path!r}: {exc}") from None
    check_finite("wear.wear", result.wear)
    summary = dict(result.to_summary())
    summary["resolution_check"] = resolution_check(profile["depth"], sigma_eq, params, result)
    summary["cycle_rule"] = "rainflow"
    summary["load_history_length"] = length
    summary["max_equivalent_amplitude"] = float(sigma_eq.max())
    check_finite("wear", summary)
    return result, summary


def compute_map(scene: Scene, stages: list[str], summary: dict[str, Any], E_long: float,
                progress: bool) -> dict[str, Any]:
    """Run ``stages`` on the map into ``summary``; returns the computed objects (``contact``, ``profile``,
    ``xz``, ``wear``) and fills ``summary['timing']``."""
    timing = summary["timing"]
    out: dict[str, Any] = {"contact": None, "profile": None, "xz": None, "wear": None}
    t0 = time.perf_counter()
    out["contact"], summary["contact"] = stage_contact(scene, progress)
    timing["contact"] = time.perf_counter() - t0
    sol = out["contact"]
    line = None
    if "stress_profile" in stages:
        t0 = time.perf_counter()
        out["profile"], summary["stress"], line = stage_stress_profile(scene, sol, summary["contact"], E_long)
        timing["stress_profile"] = time.perf_counter() - t0
    if "stress_xz" in stages:
        t0 = time.perf_counter()
        if summary["stress"] is not None:
            track = int(summary["stress"]["track_line"])
        else:
            row = track_row(scene, sol.pressure.shape[1], sol.pixel)
            track = row if row is not None else int(np.argmax(sol.pressure.max(axis=0)))
        out["xz"], summary["stress_xz"] = stage_stress_xz(scene, sol, summary["contact"], track, E_long)
        timing["stress_xz"] = time.perf_counter() - t0
    if "wear" in stages:
        t0 = time.perf_counter()
        assert out["profile"] is not None and line is not None
        out["wear"], summary["wear"] = stage_wear(scene, sol, out["profile"], line, E_long)
        timing["wear"] = time.perf_counter() - t0
    return out


def pixel_centres(sol: Any) -> tuple[np.ndarray, np.ndarray]:
    """Pixel centres ``x`` (nx,) and ``y`` (ny,) (length; the map's first pixel at the origin)."""
    nx, ny = sol.pressure.shape
    return sol.pixel * np.arange(nx), sol.pixel * np.arange(ny)


def write_map(res: Any, out: Path, profile_columns: tuple[str, ...]) -> list[str]:
    """Write a map run's files (the summary last); returns the names written."""
    scene, stages, summary, sol = res.scene, res.stages, res.summary, res.contact
    prepared = scene.prepared_surface
    x, y = pixel_centres(sol)
    write_npz(out / "pressure.npz", {"pressure": sol.pressure, "gap": sol.gap, "heights": prepared.heights,
                                     "labels": np.asarray(sol.labels), "x": x, "y": y})
    written = ["pressure.npz"]
    if res.profile is not None:
        write_csv(out / "stress_profile.csv", {k: res.profile[k] for k in profile_columns})
        written.append("stress_profile.csv")
    if res.wear is not None:
        write_csv(out / "wear_curve.csv", {"path": res.wear.path, "wear": res.wear.wear})
        written.append("wear_curve.csv")
    if "vtk" in stages:
        from elastowear.output import vtk

        vtk.write_map_vti(out / "pressure.vti", sol.pixel,
                          {"pressure": sol.pressure, "gap": sol.gap, "height": prepared.heights,
                           "spot": np.asarray(sol.labels)})
        written.append("pressure.vti")
        if res.xz is not None:
            vtk.write_stress_xz_vti(out / "stress_xz.vti", res.xz["x"], res.xz["z"], res.xz["stress"],
                                    res.xz["von_mises"])
            written.append("stress_xz.vti")
    if "plots" in stages:
        written += _plots(res, out)
    written.append("summary.json")
    if written != summary["files"]:
        raise RuntimeError(f"internal: wrote {written}, the summary lists {summary['files']}")
    write_json(out / "summary.json", summary, "summary")
    return written


def _plots(res: Any, out: Path) -> list[str]:
    from bem.grid import PressurePatch
    from elastowear.output import plots

    scene, summary, sol = res.scene, res.summary, res.contact
    E_long = float(summary["derived"]["E_long"])
    title = scene.title or "surface"
    plots.pressure_map(out / "pressure_map.png", [PressurePatch(0.0, 0.0, sol.pixel, sol.pressure)], [],
                       title=f"{title}: contact pressure (surface moves in +x; white: contact outline)")
    plots.contact_spots(out / "contact_spots.png", scene.prepared_surface.heights, sol.pressure, sol.pixel,
                        title=f"{title}: {summary['contact']['patches']} contact spots, area fraction "
                              f"{summary['contact']['area_fraction']:.3g}")
    files = ["pressure_map.png", "contact_spots.png"]
    if res.xz is not None:
        plots.stress_xz(out / "stress_xz.png", res.xz["x"], res.xz["z"], res.xz["von_mises"], E_long, [],
                        title=f"{title}: reduced stress, plane y = {summary['stress_xz']['track']:.4g}")
        files.append("stress_xz.png")
    if res.profile is not None:
        plots.stress_profile(out / "stress_profile.png", res.profile["depth"], res.profile["sigma_tilde"],
                             title=f"{title}: reduced-stress profile on the track")
        files.append("stress_profile.png")
    if res.wear is not None:
        plots.wear_curve(out / "wear_curve.png", res.wear.path, res.wear.wear,
                         summary["wear"].get("events", []), scene.wear.window_used(),
                         title=f"{title}: wear curve (rainflow cycles)", threshold=scene.wear.threshold)
        files.append("wear_curve.png")
    return files
