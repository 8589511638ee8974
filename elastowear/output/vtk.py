"""VTK image files (``.vti``, readable by ``pyvista.read``) of the surface pressure and the XZ-plane stress.

* ``pressure.vti``: an ``ImageData`` whose *cells* are the BEM cells of the common lattice over the
  bounding box of all pressure patches (z = 0 plane); cell data ``pressure`` (scene's stress unit, 0
  outside every candidate region) and ``region`` (index of the asperity whose surface is lowest there,
  -1 outside every region). Beyond
  ``MAX_IMAGE_CELLS`` cells (asperities far apart) k x k blocks are merged; field data ``coarsening`` = k.
* ``stress_xz.vti``: an ``ImageData`` of *points* in the plane y = track with **z = -depth** (the body lies
  below the surface plane z = 0, as in the paper's figures; the array ``depth`` holds the positive depth).
  Point data ``sigma_xx``, ``sigma_yy``, ``sigma_zz``, ``sigma_xy``, ``sigma_yz``, ``sigma_zx``
  (tension positive, the solver's frame: x sliding direction, depth into the body) and ``von_mises``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from bem.grid import PressurePatch
from elastowear.output.files import check_finite, coarse_pressure

if TYPE_CHECKING:
    import pyvista

#: Largest number of cells of ``pressure.vti`` before lattice cells are merged in blocks.
MAX_IMAGE_CELLS = 4_000_000
#: Names of the six stress components, in the order of the stress arrays' last axis.
STRESS_COMPONENTS = ("sigma_xx", "sigma_yy", "sigma_zz", "sigma_xy", "sigma_yz", "sigma_zx")


def pressure_image(patches: Sequence[PressurePatch],
                   owners: Sequence[np.ndarray] | None = None) -> pyvista.ImageData:
    """``pyvista.ImageData`` with one cell per lattice cell and cell data ``pressure`` and ``region`` (the
    asperity the cell counts for, from ``owners`` (one int array per patch); default the patch index).

    If the bounding box of widely spaced asperities holds more than ``MAX_IMAGE_CELLS`` cells, blocks of
    k x k lattice cells are merged (mean pressure; region of the block's first cell) and the field data
    ``coarsening`` records k (1 otherwise).
    """
    import pyvista as pv

    x0, y0, h, k, P, region = coarse_pressure(patches, MAX_IMAGE_CELLS)
    check_finite("pressure", P)
    if owners is not None:  # the asperity each block's first lattice cell counts for
        patch_of = region.copy()
        for idx, p in enumerate(patches):
            i, j = round((p.x0 - x0) / h), round((p.y0 - y0) / h)
            bi = np.arange(-(-i // k), (i + p.p.shape[0] - 1) // k + 1)
            bj = np.arange(-(-j // k), (j + p.p.shape[1] - 1) // k + 1)
            mine = patch_of[np.ix_(bi, bj)] == idx
            own = np.asarray(owners[idx])[np.ix_(bi * k - i, bj * k - j)]
            region[np.ix_(bi, bj)] = np.where(mine, own, region[np.ix_(bi, bj)])
    img = pv.ImageData(dimensions=(P.shape[0] + 1, P.shape[1] + 1, 1), spacing=(k * h, k * h, k * h),
                       origin=(x0 - 0.5 * h, y0 - 0.5 * h, 0.0))
    img.cell_data["pressure"] = P.ravel(order="F")
    img.cell_data["region"] = region.ravel(order="F")
    img.field_data["coarsening"] = np.array([k])
    return img


def stress_xz_image(x: np.ndarray, z: np.ndarray, stress: np.ndarray,
                    von_mises: np.ndarray, y: float = 0.0) -> pyvista.ImageData:
    """``pyvista.ImageData`` of points ``(x_i, y, -z_k)``; ``x``, ``z`` uniform (length), ``y`` the plane's
    track (length), ``stress`` (nx, nz, 6) (xx, yy, zz, xy, yz, zx) and ``von_mises`` (nx, nz) in the
    scene's stress unit."""
    import pyvista as pv

    x, z = np.asarray(x, float), np.asarray(z, float)
    if stress.shape != (len(x), len(z), 6) or von_mises.shape != (len(x), len(z)):
        raise ValueError(f"stress {stress.shape} / von_mises {von_mises.shape} do not match x ({len(x)}), "
                         f"z ({len(z)})")
    for name, arr in (("x", x), ("z", z)):
        if len(arr) < 2 or not np.allclose(np.diff(arr), arr[1] - arr[0], rtol=1e-9, atol=0.0):
            raise ValueError(f"{name}: a uniform grid of at least 2 points is required")
    check_finite("stress_xz", stress)
    check_finite("stress_xz.von_mises", von_mises)
    dx, dz = x[1] - x[0], z[1] - z[0]
    img = pv.ImageData(dimensions=(len(x), 1, len(z)), spacing=(dx, 1.0, dz), origin=(x[0], float(y), -z[-1]))

    def flat(a: np.ndarray) -> np.ndarray:
        # VTK point order: x fastest, then z; the image's z axis runs upward from z = -z_max.
        return a[:, ::-1].ravel(order="F")

    for k, name in enumerate(STRESS_COMPONENTS):
        img.point_data[name] = flat(stress[:, :, k])
    img.point_data["von_mises"] = flat(von_mises)
    img.point_data["depth"] = flat(np.broadcast_to(z[None, :], von_mises.shape))
    return img


def _save(img: pyvista.ImageData, path: Path) -> None:
    """Write an ImageData (XML ``.vti``) to a temporary name beside ``path``, then ``os.replace`` it.

    VTK's own error output (a screenful of C++ log lines on a full disk or an unwritable directory) is
    switched off while writing: the failure arrives as one ``OSError`` (pyvista's "VTK writer failed"),
    which the run directory reports in one line naming ``--out``."""
    from vtkmodules.vtkCommonCore import vtkObject

    path = Path(path)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.vti")
    shown = vtkObject.GetGlobalWarningDisplay()
    vtkObject.GlobalWarningDisplayOff()
    try:
        img.save(tmp)
        if not tmp.is_file() or tmp.stat().st_size == 0:
            raise OSError(f"VTK writer produced no file {str(tmp)!r}")
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    finally:
        vtkObject.SetGlobalWarningDisplay(shown)


def write_pressure_vti(path: str | Path, patches: Sequence[PressurePatch],
                       owners: Sequence[np.ndarray] | None = None) -> None:
    """Write ``pressure.vti`` (see module docstring)."""
    _save(pressure_image(patches, owners), Path(path))


def write_stress_xz_vti(path: str | Path, x: np.ndarray, z: np.ndarray, stress: np.ndarray,
                        von_mises: np.ndarray, y: float = 0.0) -> None:
    """Write ``stress_xz.vti`` (see module docstring) for the plane at ``y`` (length)."""
    _save(stress_xz_image(x, z, stress, von_mises, y), Path(path))


def write_map_vti(path: str | Path, pixel: float, arrays: dict[str, np.ndarray]) -> None:
    """Write a height map's ``pressure.vti``: one cell per pixel (side ``pixel``, the first pixel centred at
    the origin, z = 0 plane), cell data each of ``arrays`` ((nx, ny), e.g. ``pressure``, ``gap``,
    ``height``, ``spot``)."""
    import pyvista as pv

    shape = next(iter(arrays.values())).shape
    img = pv.ImageData(dimensions=(shape[0] + 1, shape[1] + 1, 1), spacing=(pixel, pixel, pixel),
                       origin=(-0.5 * pixel, -0.5 * pixel, 0.0))
    for name, a in arrays.items():
        a = np.asarray(a)
        if a.shape != shape:
            raise ValueError(f"{name}: shape {a.shape}, the map is {shape}")
        check_finite(f"pressure.vti {name}", a.astype(float))
        img.cell_data[name] = a.ravel(order="F")
    _save(img, Path(path))
