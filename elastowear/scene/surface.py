"""``[surface]``: a rigid rough surface given as a height map (a file or ``[surface.synthetic]``), read and
prepared once at validation (:func:`elastowear.topography.load_surface`), and, for ``model = "summits"``,
its summits as the asperity system (physics.md §8).

A surface scene has no ``[asperities]`` table; its load is ``sliding.load`` (on the whole map, one period
cell when periodic) or ``sliding.pressure`` times the map's area; its grid is the map's pixels
(``mesh.refine`` / ``mesh.coarsen``; ``mesh.cells`` does not apply to the full map). The summit model
solves the summits as spheres on the free half-space (no periodic images), whatever ``periodic`` says:
it is the paper's idealisation, compared with the full map by ``elastowear validate`` (item
``summits_vs_full``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from elastowear.errors import SceneError

if TYPE_CHECKING:
    from elastowear.topography import PreparedSurface

#: The record of what was read, written by a run into ``scene.surface`` and ignored when a scene is read.
READ_KEY = "read"
#: Bytes per map pixel of the contact and stress stages on a periodic map (pressure, gap, displacement,
#: spectra, GMRES basis of the viscoelastic solve), and the factor of the zero-padded free map's FFTs.
BYTES_PER_PIXEL = 400
FREE_PADDING = 4.0
#: Fewest summits the summit model needs to be a model of the surface.
MIN_SUMMITS = 1


def resolve_surface_path(table: dict[str, Any], base: Path) -> None:
    """Make ``surface.file`` absolute, a relative one taken from ``base`` (the scene file's directory)."""
    f = table.get("file")
    if isinstance(f, str) and f and not Path(f).is_absolute():
        table["file"] = str((base / f).resolve())


def prepare_surface(table: Mapping[str, Any], refine: int, coarsen: int) -> PreparedSurface:
    """Read (or synthesise) and prepare the ``[surface]`` table (keys as in docs/scene-format.md; the run's
    record ``read`` is ignored). Raises :class:`SceneError` naming the key."""
    from elastowear.topography import SurfaceError, load_surface

    section = {k: v for k, v in table.items() if k != READ_KEY}
    try:
        return load_surface(section, Path.cwd(), refine=refine, coarsen=coarsen)
    except SurfaceError as exc:
        raise SceneError(str(exc)) from None


def surface_load(prepared: PreparedSurface, load: float, pressure: float | None) -> float:
    """The total normal force on the map (force): ``sliding.load``, or ``sliding.pressure`` times the map's
    area (``nx ny d^2``)."""
    if pressure is None:
        return float(load)
    nx, ny = prepared.pixels
    return float(pressure) * nx * ny * prepared.pixel_size**2


def check_surface_resources(prepared: PreparedSurface) -> dict[str, Any]:
    """Memory of the map's contact and stress stages against the machine's: a map that would need more
    than half the physical memory is refused naming ``mesh.coarsen`` (before any work)."""
    from elastowear.scene.resources import _physical_memory

    nx, ny = prepared.pixels
    need = nx * ny * BYTES_PER_PIXEL * (1.0 if prepared.periodic else FREE_PADDING)
    mem = _physical_memory()
    if mem is not None and need > 0.5 * mem:
        k = int(math.ceil(math.sqrt(need / (0.5 * mem))))
        raise SceneError(f"mesh.coarsen: the map of {nx} x {ny} pixels needs about {need / 2**30:.3g} GiB "
                         f"for its contact and stress stages, more than half the physical memory "
                         f"({mem / 2**31:.3g} GiB); allowed: mesh.coarsen >= {k} (or a smaller map)")
    return {"cell_size": prepared.pixel_size, "map_pixels": nx * ny, "map_bytes": need}


def summit_asperities(prepared: PreparedSurface) -> dict[str, Any]:
    """The ``[asperities]`` table of the summit model: the map's summits (8-neighbour maxima, radius from the
    mean curvature there, height from the map; :func:`bem.surface.summits.find_summits`) as ``positions``,
    ``radii`` and ``heights`` (length), the map's centre at the origin."""
    from bem.surface.summits import find_summits

    s = find_summits(prepared.heights, prepared.pixel_size, prepared.periodic)
    keep = np.isfinite(s.radii) & (s.radii > 0)
    if int(keep.sum()) < MIN_SUMMITS:
        raise SceneError("surface.model = 'summits': the map has no summit with a finite positive curvature "
                         "radius; allowed: model = 'full'")
    nx, ny = prepared.pixels
    centre = 0.5 * prepared.pixel_size * np.array([nx - 1, ny - 1])
    pos = np.asarray(s.centres, dtype=float)[keep] - centre
    return {"positions": pos.tolist(), "radii": np.asarray(s.radii, dtype=float)[keep].tolist(),
            "heights": np.asarray(s.heights, dtype=float)[keep].tolist()}
