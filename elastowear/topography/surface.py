"""The ``[surface]`` scene section (docs/scene-format.md) as one call: :func:`load_surface`."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from elastowear.topography.detrend import DETREND_TERMS
from elastowear.topography.errors import SurfaceError
from elastowear.topography.prepare import (
    MISSING_RULES,
    PreparedSurface,
    check_refined_memory,
    prepare,
    surface_statistics,
)
from elastowear.topography.read import read_height_map
from elastowear.topography.resample import coarsen as coarsen_map
from elastowear.topography.resample import refine as refine_map
from elastowear.topography.synthetic import SyntheticSpec, rms_gradient_spectral, synthesise
from elastowear.topography.units import SCENE_UNITS, canonical_unit

#: Keys of ``[surface]`` and of ``[surface.synthetic]``.
SURFACE_KEYS = (
    "file",
    "pixel_size",
    "length_unit",
    "height_scale",
    "detrend",
    "missing",
    "periodic",
    "sliding_angle",
    "model",
    "synthetic",
)
SYNTHETIC_KEYS = ("size", "pixels", "hurst", "rms_height", "rms_slope", "short_cutoff", "long_cutoff", "seed")
#: Keys that describe a file and have no meaning for a synthetic surface.
FILE_ONLY_KEYS = ("file", "pixel_size", "missing")
#: ``[surface] model`` values.
MODELS = ("full", "summits")


def _unknown(section: Mapping[str, Any], allowed: tuple[str, ...], prefix: str) -> None:
    extra = [k for k in section if k not in allowed]
    if extra:
        raise SurfaceError(f"{prefix}.{extra[0]}: unknown key; allowed: {', '.join(allowed)}")


def _number(
    section: Mapping[str, Any], key: str, prefix: str, default: float | None = None, positive: bool = False
) -> float | None:
    v = section.get(key, default)
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise SurfaceError(f"{prefix}.{key} = {v!r}: a finite number")
    if positive and v <= 0:
        raise SurfaceError(f"{prefix}.{key} = {v!r}: a positive number")
    return float(v)


def _choice(section: Mapping[str, Any], key: str, allowed: tuple[str, ...], default: str) -> str:
    v = section.get(key, default)
    if v not in allowed:
        raise SurfaceError(f"surface.{key} = {v!r}: allowed: {', '.join(map(repr, allowed))}")
    return str(v)


def _pair(section: Mapping[str, Any], key: str, kind: type) -> tuple[Any, Any]:
    v = section.get(key)
    kinds = (int, float) if kind is float else (int,)
    if not (
        isinstance(v, list | tuple)
        and len(v) == 2
        and all(isinstance(x, kinds) and not isinstance(x, bool) for x in v)
    ):
        what = "two whole numbers" if kind is int else "two numbers"
        raise SurfaceError(f"surface.synthetic.{key} = {v!r}: {what} [x, y]")
    return (kind(v[0]), kind(v[1]))


def synthetic_spec(table: Mapping[str, Any]) -> SyntheticSpec:
    """Check a ``[surface.synthetic]`` table (keys exactly as in docs/scene-format.md)."""
    p = "surface.synthetic"
    if not isinstance(table, Mapping):
        raise SurfaceError(f"{p} = {table!r}: a table")
    _unknown(table, SYNTHETIC_KEYS, p)
    for key in ("size", "pixels", "hurst", "short_cutoff"):
        if key not in table:
            raise SurfaceError(f"{p}.{key}: required")
    seed = table.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise SurfaceError(f"{p}.seed = {seed!r}: a whole number >= 0")
    hurst, short = _number(table, "hurst", p), _number(table, "short_cutoff", p, positive=True)
    assert hurst is not None and short is not None  # required above
    return SyntheticSpec(
        size=_pair(table, "size", float),
        pixels=_pair(table, "pixels", int),
        hurst=hurst,
        short_cutoff=short,
        long_cutoff=_number(table, "long_cutoff", p, positive=True),
        seed=seed,
        rms_height=_number(table, "rms_height", p, positive=True),
        rms_slope=_number(table, "rms_slope", p, positive=True),
    ).check()


def load_surface(
    section: Mapping[str, Any], base_dir: Path, *, refine: int = 1, coarsen: int = 1
) -> PreparedSurface:
    """Read (or synthesise) and prepare the rigid rough surface of a scene's ``[surface]`` table.

    Parameters
    ----------
    section
        The ``[surface]`` table as a mapping, keys as in docs/scene-format.md (``synthetic`` the
        ``[surface.synthetic]`` sub-table). Unknown keys are refused by name.
    base_dir
        Directory that a relative ``file`` is taken from (the scene file's directory).
    refine, coarsen
        ``mesh.refine`` and ``mesh.coarsen`` (at most one above 1).

    Returns
    -------
    PreparedSurface
        Heights in scene length units on square pixels, x the sliding direction, and the ``surface`` block
        of summary.json in ``report``.

    Raises
    ------
    SurfaceError
        Any bad key or value, or an unusable file; raised before the heavy work, naming the key.
    """
    if not isinstance(section, Mapping):
        raise SurfaceError(f"surface = {section!r}: a table")
    _unknown(section, SURFACE_KEYS, "surface")
    has_file, has_synth = "file" in section, "synthetic" in section
    if has_file == has_synth:
        raise SurfaceError(
            "surface: give exactly one of surface.file and [surface.synthetic]"
            + (" (both given)" if has_file else "")
        )
    height_scale = _number(section, "height_scale", "surface", 1.0, positive=True)
    angle = _number(section, "sliding_angle", "surface", 0.0)
    assert height_scale is not None and angle is not None  # defaults given
    length_unit = section.get("length_unit")
    if length_unit is not None:
        if not isinstance(length_unit, str) or length_unit not in SCENE_UNITS:
            raise SurfaceError(f"surface.length_unit = {length_unit!r}: allowed: {', '.join(SCENE_UNITS)}")
        length_unit = canonical_unit(length_unit, "surface.length_unit")
    model = _choice(section, "model", MODELS, "full")
    periodic = section.get("periodic", has_synth)
    if not isinstance(periodic, bool):
        raise SurfaceError(f"surface.periodic = {periodic!r}: true or false")
    if has_synth:
        given = [k for k in FILE_ONLY_KEYS if k in section]
        if given:
            raise SurfaceError(f"surface.{given[0]}: not for [surface.synthetic] (it describes a file)")
        if not periodic:
            raise SurfaceError("surface.periodic = false: a synthetic surface is periodic; remove the key")
        detrend_mode = _choice(section, "detrend", ("none", "mean"), "none")
        spec = synthetic_spec(section["synthetic"])
        _check_grid_options(angle, refine, coarsen)
        check_refined_memory(spec.pixels, refine)
        if angle != 0.0:
            raise SurfaceError(
                f"surface.sliding_angle = {angle}: a synthetic surface is isotropic and "
                "periodic; remove the key"
            )
        heights = synthesise(spec)
        if height_scale != 1.0:
            heights = heights * height_scale
        return _finish_synthetic(
            spec, heights, length_unit, height_scale, detrend_mode, model, refine, coarsen
        )
    file = section["file"]
    if not isinstance(file, str) or not file:
        raise SurfaceError(f"surface.file = {file!r}: a file name (string)")
    pixel_size = _number(section, "pixel_size", "surface", positive=True)
    detrend_mode = _choice(section, "detrend", tuple(DETREND_TERMS), "plane")
    missing = _choice(section, "missing", MISSING_RULES, "refuse")
    _check_grid_options(angle, refine, coarsen)
    if periodic and angle != 0.0:
        raise SurfaceError(
            f"surface.sliding_angle = {angle}: a periodic map cannot be rotated (the rotated "
            "map is not periodic); give 0 or periodic = false"
        )
    path = Path(file) if Path(file).is_absolute() else Path(base_dir) / file
    hm = read_height_map(path)
    prepared = prepare(
        hm,
        length_unit=length_unit,
        pixel_size=pixel_size,
        height_scale=height_scale,
        detrend_mode=detrend_mode,
        missing=missing,
        periodic=periodic,
        sliding_angle=angle,
        refine_by=refine,
        coarsen_by=coarsen,
        model=model,
    )
    prepared.report["file"] = file
    prepared.report["path"] = str(path)
    prepared.report["model"] = model
    return prepared


def _check_grid_options(angle: float, refine: int, coarsen: int) -> None:
    for key, k in (("mesh.refine", refine), ("mesh.coarsen", coarsen)):
        if isinstance(k, bool) or not isinstance(k, int) or k < 1:
            raise SurfaceError(f"{key} = {k!r}: a whole number >= 1")
    if refine > 1 and coarsen > 1:
        raise SurfaceError(f"mesh.refine = {refine}, mesh.coarsen = {coarsen}: give at most one of them")
    if not math.isfinite(angle):
        raise SurfaceError(f"surface.sliding_angle = {angle}: a finite number of degrees")


def _finish_synthetic(
    spec: SyntheticSpec,
    heights: Any,
    length_unit: str | None,
    height_scale: float,
    detrend_mode: str,
    model: str,
    refine: int,
    coarsen: int,
) -> PreparedSurface:
    pixel = spec.pixel_size
    if detrend_mode == "mean":
        heights = heights - heights.mean()
    if refine > 1:
        heights, pixel = refine_map(heights, refine, periodic=True), pixel / refine
    if coarsen > 1:
        heights, pixel = coarsen_map(heights, coarsen, periodic=True)[0], pixel * coarsen
    report: dict[str, Any] = {
        "format": "synthetic",
        "synthetic": {
            **{k: v for k, v in vars(spec).items()},
            "size": list(spec.size),
            "pixels": list(spec.pixels),
        },
        "length_unit": length_unit,
        "height_scale": height_scale,
        "detrend": detrend_mode,
        "missing": "none",
        "missing_count": 0,
        "sliding_angle": 0.0,
        "periodic": True,
        "model": model,
        "refine": refine,
        "coarsen": coarsen,
        "pixels": [int(heights.shape[0]), int(heights.shape[1])],
        "pixel_size": pixel,
        "size": [heights.shape[0] * pixel, heights.shape[1] * pixel],
        "rms_slope_spectral": rms_gradient_spectral(
            heights, (heights.shape[0] * pixel, heights.shape[1] * pixel)
        ),
    }
    report.update(surface_statistics(heights, pixel, periodic=True))
    return PreparedSurface(heights=heights, pixel_size=pixel, periodic=True, model=model, report=report)
