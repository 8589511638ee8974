"""Safe output: the run directory, atomic strict-JSON/CSV/NPZ writes, and finiteness checks.

Rules (scene-format.md "Outputs"):

* A run writes into a fresh hidden sibling directory ``.<DIR>.partial-XXXX`` and renames it to ``DIR``
  only when everything (``summary.json`` last) is written, so a crash or Ctrl-C never leaves a ``DIR``
  that looks complete; the partial directory is removed on any exception.
* An existing non-empty ``DIR`` is refused (:class:`OutputExistsError`, exit status 2) unless ``force``;
  with ``force`` the old directory is replaced only at the final rename.
* JSON is strict (``allow_nan=False``) and every number and array is checked finite before it is written:
  a NaN/inf raises :class:`NumericalError` (exit status 1) naming the quantity.
"""

from __future__ import annotations

import csv
import io
import json
import os
import shutil
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from bem.grid import PressurePatch
from elastowear.scene import SceneError


class OutputExistsError(SceneError):
    """The output directory exists and is not empty (bad input: exit status 2)."""


class NumericalError(RuntimeError):
    """A numerical failure (non-finite result, solver failure): exit status 1."""


# -- checks and conversion ------------------------------------------------------------------------------
def check_finite(name: str, value: Any) -> None:
    """Raise :class:`NumericalError` naming the first non-finite number inside ``value``.

    Walks dicts (``name.key``), lists/tuples (``name[i]``) and numpy arrays; ``None``, strings and
    booleans pass.
    """
    if value is None or isinstance(value, (str, bool, np.bool_)):
        return
    if isinstance(value, Mapping):
        for k, v in value.items():
            check_finite(f"{name}.{k}", v)
        return
    if isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            check_finite(f"{name}[{i}]", v)
        return
    arr = np.asarray(value)
    if arr.dtype.kind in "biu":
        return
    if arr.dtype.kind not in "fc":
        raise NumericalError(f"{name}: not a number ({type(value).__name__})")
    bad = ~np.isfinite(arr)
    if bad.any():
        where = "" if arr.ndim == 0 else f" at index {tuple(int(i) for i in np.argwhere(bad)[0])}"
        v = arr[bad].ravel()[0]
        shown = repr(complex(v)) if arr.dtype.kind == "c" else repr(float(v))
        raise NumericalError(f"{name} is not finite ({shown}{where}): numerical failure")


def to_jsonable(value: Any) -> Any:
    """Plain-Python copy of ``value`` (numpy scalars and arrays converted)."""
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    return value


def dumps_json(obj: Any, name: str = "summary") -> str:
    """Strict JSON text (no NaN/inf: :class:`NumericalError` naming the quantity otherwise)."""
    data = to_jsonable(obj)
    check_finite(name, data)
    return json.dumps(data, indent=2, allow_nan=False) + "\n"


def _umask() -> int:
    """The process umask (read by setting and restoring it)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


# -- atomic writes --------------------------------------------------------------------------------------
def _atomic(path: Path, write: Any) -> None:
    """Call ``write(binary_file)`` on a temporary file beside ``path``, fsync, then ``os.replace`` it onto
    ``path`` (the temporary file is removed on any error)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.chmod(tmp, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically, fsynced."""
    data = text.encode("utf-8")
    _atomic(Path(path), lambda fh: fh.write(data))


def write_json(path: str | Path, obj: Any, name: str | None = None) -> None:
    """Strict JSON, atomically (tmp + os.replace)."""
    write_text_atomic(path, dumps_json(obj, name or Path(path).stem))


def write_csv(path: str | Path, columns: Mapping[str, Sequence[Any] | np.ndarray]) -> None:
    """A CSV with one header row; numeric columns are checked finite (``path.name:column``)."""
    cols = {k: np.asarray(v) for k, v in columns.items()}
    n = {len(v) for v in cols.values()}
    if len(n) > 1:
        raise ValueError(f"{path}: columns of unequal length {sorted(n)}")
    for k, v in cols.items():
        if v.dtype.kind in "fc":
            check_finite(f"{Path(path).name}:{k}", v)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(list(cols))
    for row in zip(*cols.values(), strict=True):
        w.writerow([repr(float(x)) if isinstance(x, np.floating) else (x.item() if isinstance(x, np.generic)
                                                                        else x) for x in row])
    write_text_atomic(path, buf.getvalue())


def write_npz(path: str | Path, arrays: Mapping[str, np.ndarray]) -> None:
    """Compressed ``.npz`` of named arrays, each checked finite, written atomically."""
    for k, v in arrays.items():
        check_finite(f"{Path(path).name}:{k}", v)
    _atomic(Path(path), lambda fh: np.savez_compressed(fh, **arrays))


# -- the pressure data file -----------------------------------------------------------------------------
def assemble_pressure(patches: Sequence[PressurePatch]) -> tuple[float, float, float, np.ndarray]:
    """All patches on their common lattice: ``(x0, y0, h, P)`` with ``P[ix, iy]`` centred at
    ``(x0 + ix h, y0 + iy h)`` (length; pressure in the scene's stress unit), 0 outside every patch."""
    if not patches:
        raise ValueError("no pressure patches")
    h = patches[0].h
    x0 = min(p.x0 for p in patches)
    y0 = min(p.y0 for p in patches)
    offs = [(round((p.x0 - x0) / h), round((p.y0 - y0) / h)) for p in patches]
    nx = max(i + p.p.shape[0] for (i, _), p in zip(offs, patches, strict=True))
    ny = max(j + p.p.shape[1] for (_, j), p in zip(offs, patches, strict=True))
    P = np.zeros((nx, ny))
    for (i, j), p in zip(offs, patches, strict=True):
        P[i : i + p.p.shape[0], j : j + p.p.shape[1]] += p.p
    return x0, y0, h, P


def write_pressure(out_dir: Path, patches: Sequence[PressurePatch], centres: np.ndarray,
                   members: Sequence[Sequence[int]] | None = None) -> list[str]:
    """``pressure.npz`` (per region ``x_<i>``, ``y_<i>`` cell centres, ``p_<i>[ix, iy]`` and ``members_<i>``
    (the asperities the region holds), plus ``h`` and ``centres``) and ``pressure.csv`` (the row of cells
    through each asperity centre in the region holding it: asperity, x, y, p; an asperity in no region,
    recessed and carrying nothing, has no rows). ``members`` defaults to region i = asperity i.
    Returns the file names written."""
    centres = np.asarray(centres, float)
    if members is None:
        members = [(i,) for i in range(len(patches))]
    arrays: dict[str, np.ndarray] = {"h": np.array(patches[0].h), "centres": centres}
    rows: dict[str, list[Any]] = {"asperity": [], "x": [], "y": [], "p": []}
    for i, (p, mem) in enumerate(zip(patches, members, strict=True)):
        arrays[f"x_{i}"], arrays[f"y_{i}"], arrays[f"p_{i}"] = p.x, p.y, np.asarray(p.p, float)
        arrays[f"members_{i}"] = np.asarray(mem, dtype=np.int64)
        for k in mem:
            j = int(np.argmin(np.abs(p.y - centres[k][1])))
            rows["asperity"] += [int(k)] * len(p.x)
            rows["x"] += p.x.tolist()
            rows["y"] += [float(p.y[j])] * len(p.x)
            rows["p"] += p.p[:, j].tolist()
    write_npz(out_dir / "pressure.npz", arrays)
    write_csv(out_dir / "pressure.csv", rows)
    return ["pressure.npz", "pressure.csv"]


# -- the run directory ----------------------------------------------------------------------------------
def _nonempty(path: Path) -> bool:
    return path.exists() and (not path.is_dir() or any(path.iterdir()))


def check_target(target: str | Path, force: bool) -> Path:
    """Refuse an existing non-empty output (or a file in the way) unless ``force``; returns the path."""
    target = Path(target)
    if target.exists() and not target.is_dir():
        raise OutputExistsError(f"--out {str(target)!r}: exists and is not a directory")
    if _nonempty(target) and not force:
        raise OutputExistsError(f"--out {str(target)!r}: directory exists and is not empty; "
                                "allowed: a new or empty directory, or pass --force to replace it")
    return target


class RunDirectory:
    """Context manager for an all-or-nothing output directory.

    ``with RunDirectory(target, force) as rd:`` write files into ``rd.path`` (a hidden sibling of
    ``target``), then call ``rd.commit()``; on exception (including KeyboardInterrupt) or without commit
    the partial directory is removed and ``target`` is untouched.
    """

    def __init__(self, target: str | Path, force: bool = False) -> None:
        self.target = check_target(target, force).absolute()
        self.force = force
        self.path: Path = self.target
        self.committed = False

    def __enter__(self) -> RunDirectory:
        self.target.parent.mkdir(parents=True, exist_ok=True)
        self.path = Path(tempfile.mkdtemp(prefix=f".{self.target.name}.partial-", dir=self.target.parent))
        os.chmod(self.path, 0o777 & ~_umask())
        return self

    def commit(self) -> Path:
        """Move the finished directory into place (replacing an old one only if ``force``)."""
        check_target(self.target, self.force)
        old = None
        if self.target.exists():
            if any(self.target.iterdir()):
                old = Path(tempfile.mkdtemp(prefix=f".{self.target.name}.old-", dir=self.target.parent))
                os.rmdir(old)
                os.rename(self.target, old)
            else:
                os.rmdir(self.target)
        try:
            os.rename(self.path, self.target)
        except BaseException:
            if old is not None:
                os.rename(old, self.target)
            raise
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        self.committed = True
        return self.target

    def __exit__(self, *exc: object) -> None:
        if not self.committed:
            shutil.rmtree(self.path, ignore_errors=True)
