"""Files of an FE reference run: ``fem.vtu`` (triangle6, pyvista-readable), ``fem_summary.json``, PNG plots.

Every file is written to a temporary name in the target directory and moved into place with
``os.replace``, so a reader never sees a half-written file.
"""

from __future__ import annotations

import functools
import json
import os
import pathlib
import tempfile
from collections.abc import Callable

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import meshio  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.tri import Triangulation  # noqa: E402

from .hertz_reference import HertzReference  # noqa: E402
from .solver import FemResult  # noqa: E402

SUMMARY_KEYS = ("max_pressure", "contact_radius", "approach", "max_reduced_stress", "depth_of_max", "dofs")


def _atomic(path: pathlib.Path, write: Callable[[str], object]) -> None:
    """Call ``write(tmp_path)`` for a temporary file beside ``path``, flush it to disk (fsync: a rename
    that reaches the disk before the data would leave an empty file after a power loss), then
    ``os.replace`` it onto ``path``; the temporary file is removed on any error, so ``path`` is the old file
    or the complete new one, never a part."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}-", suffix=path.suffix)
    os.close(fd)
    try:
        write(tmp)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def summary(result: FemResult) -> dict:
    """JSON-ready summary: the contract keys (scene units) plus bracket, force, iterations and inputs."""
    out = {k: getattr(result, k) for k in SUMMARY_KEYS}
    out["timing"] = dict(result.timing)
    out["contact_radius_bracket"] = list(result.contact_radius_bracket)
    out["force"] = result.force
    out["iterations"] = result.iterations
    out["residual"] = result.residual
    out["params"] = dict(result.params)
    return out


def _write_vtu(result: FemResult, path: str) -> None:
    f = result.field
    points = np.column_stack([f.points[0], f.points[1], np.zeros(f.points.shape[1])])
    disp = np.column_stack([f.displacement[0], f.displacement[1], np.zeros(f.points.shape[1])])
    data = {"displacement": disp} | {f"stress_{k}": v for k, v in f.stress.items()}
    mesh = meshio.Mesh(points, [("triangle6", f.cells)], point_data=data)
    meshio.write(path, mesh, file_format="vtu")


def _plots(result: FemResult, out_dir: pathlib.Path) -> list[str]:
    p = result.params
    hz = HertzReference(float(p["E"]), float(p["nu"]), float(p["radius"]), float(p["load"]))
    a, p0 = hz.a, hz.p0
    names = []

    fig, ax = plt.subplots(figsize=(6, 4))
    rr = np.linspace(0.0, 1.5 * a, 400)
    ax.plot(rr / a, hz.pressure(rr) / p0, "k-", label="Hertz")
    ax.plot(result.r_nodes / a, result.pressure / p0, "o-", ms=3, label="FE multiplier")
    ax.set(xlabel="r / a_Hertz", ylabel="p / p0_Hertz", title="Contact pressure")
    ax.legend()
    names.append(("fem_pressure.png", fig))

    fig, ax = plt.subplots(figsize=(6, 4))
    z = result.axis_depth
    ref = hz.axis_stresses(z)
    for key, label in (("rr", "σ_rr"), ("zz", "σ_zz")):
        ax.plot(z / a, result.axis_components[key] / p0, label=f"FE {label}")
        ax.plot(z / a, ref[key] / p0, "k:", lw=1)
    ax.plot(z / a, result.axis_stress / p0, label="FE von Mises")
    ax.plot(z / a, ref["von_mises"] / p0, "k:", lw=1, label="Hertz")
    ax.set(xlabel="z / a", ylabel="stress / p0", title="Stresses on the axis")
    ax.legend()
    names.append(("fem_axis_stress.png", fig))

    f = result.field
    corner = f.cells[:, :3]
    keep = np.all((f.points[0, corner] <= 3 * a) & (f.points[1, corner] >= -3 * a), axis=1)
    tri = Triangulation(f.points[0] / a, -f.points[1] / a, corner[keep])
    fig, ax = plt.subplots(figsize=(6, 5))
    cs = ax.tripcolor(tri, f.stress["von_mises"] / p0, shading="gouraud")
    ax.set(xlabel="r / a", ylabel="z / a", title="von Mises / p0", xlim=(0, 3), ylim=(3, 0), aspect="equal")
    fig.colorbar(cs, ax=ax)
    names.append(("fem_von_mises.png", fig))

    written = []
    for name, fig in names:
        _atomic(out_dir / name, functools.partial(fig.savefig, dpi=110, format="png"))
        plt.close(fig)
        written.append(name)
    return written


def write_outputs(result: FemResult, out_dir: pathlib.Path) -> dict:
    """Write ``fem.vtu``, ``fem_summary.json`` and PNG plots into ``out_dir`` (created if missing).

    Returns the summary dict (keys max_pressure, contact_radius, approach, max_reduced_stress, depth_of_max,
    dofs, timing, plus extras), in the units of the inputs.
    """
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    _atomic(out_dir / "fem.vtu", lambda tmp: _write_vtu(result, tmp))
    data = summary(result)
    data["files"] = ["fem.vtu", "fem_summary.json", *_plots(result, out_dir)]

    def dump(tmp: str) -> None:
        with open(tmp, "w") as fh:
            json.dump(data, fh, indent=2, allow_nan=False)  # strict JSON: a NaN is an error, not a token

    _atomic(out_dir / "fem_summary.json", dump)
    return data
