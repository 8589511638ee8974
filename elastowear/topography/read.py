"""Reading height maps of rough counter-surfaces from the files users measure (``[surface] file``).

Formats, chosen by the file's extension:

* ``.npy`` -- a 2-D numeric array, index order ``[ix, iy]``; ``.npz`` -- the single array it holds, or the
  one named ``heights``. No units: the numbers are in the scene's length unit.
* ``.txt``, ``.csv``, ``.asc`` -- a text matrix: one row per ``y`` (rows in increasing ``y``), the values of
  a row along ``x``, separated by white space or commas; ``nan`` marks a pixel without data. Lines
  starting with ``#`` are a header; Gwyddion's ``# Width: 10 µm``, ``# Height: 10 µm`` (physical size in
  ``x`` and ``y``) and ``# Value units: m`` (height unit) are read, other header lines are ignored.
* ``.xyz`` -- three columns ``x y z`` (white space or commas, ``#`` comments) on a regular grid: each
  ``(x, y)`` at most once, in any order, each axis uniformly spaced (within ``XYZ_SPACING_RTOL`` of the
  spacing, the rounding of printed coordinates); grid points absent from the file are pixels without
  data. No units.
* every other format SurfaceTopography reads (``.sur``, ``.mi``, ``.di``, ``.x3p``, ``.datx``, ...), through
  it: the optional extra ``topography`` (``pip install 'elastowear[topography]'``). Its first channel is
  read, in the units the instrument wrote.

Before anything is read, the path must name a regular file (not a directory, FIFO or device) of at most
``MAX_FILE_BYTES``, and the map's memory (``WORK_COPIES`` float64 copies of the grid) at most
``MAX_MAP_BYTES``. Every problem raises :class:`~elastowear.topography.errors.SurfaceError` naming the key
``surface.file``.
"""

from __future__ import annotations

import io
import os
import re
import stat
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from elastowear.topography.errors import SurfaceError
from elastowear.topography.heightmap import HeightMap
from elastowear.topography.units import canonical_unit, unit_factor

#: Largest input file read (bytes): 1 GiB, eight times a 4096 x 4096 float64 map.
MAX_FILE_BYTES = 1 << 30
#: Float64 copies of the grid that reading and preparing hold at once (the map, its mask, work arrays).
WORK_COPIES = 6
#: Largest memory a map may need, ``WORK_COPIES * 8`` bytes per pixel (bytes): 4 GiB.
MAX_MAP_BYTES = 4 << 30
#: Relative tolerance on the spacing of ``.xyz`` coordinates (printed coordinates are rounded).
XYZ_SPACING_RTOL = 1e-3
#: Extensions read without SurfaceTopography.
NATIVE_EXTENSIONS = {
    ".npy": "npy",
    ".npz": "npz",
    ".txt": "text",
    ".csv": "text",
    ".asc": "text",
    ".xyz": "xyz",
}
#: Extensions of the instrument formats SurfaceTopography 1.25 reads (used to tell "needs the extra"
#: from "unknown format" when it is not installed; with it installed, its own registry decides).
INSTRUMENT_EXTENSIONS = (
    ".001",
    ".002",
    ".003",
    ".004",
    ".005",
    ".al3d",
    ".apx",
    ".bcr",
    ".bcrf",
    ".cur",
    ".dat",
    ".datx",
    ".di",
    ".ezd",
    ".frt",
    ".gwy",
    ".h5",
    ".hfm",
    ".hgt",
    ".ibw",
    ".jpk",
    ".lext",
    ".mat",
    ".mdt",
    ".mi",
    ".mnt",
    ".nc",
    ".nid",
    ".nms",
    ".oir",
    ".opd",
    ".opdx",
    ".os3d",
    ".plu",
    ".plux",
    ".poir",
    ".qep",
    ".sdf",
    ".spm",
    ".stp",
    ".sur",
    ".tif",
    ".tiff",
    ".tmd",
    ".tom",
    ".top",
    ".vk3",
    ".vk4",
    ".vk6",
    ".vk7",
    ".x3p",
    ".xlsx",
    ".zip",
    ".zmg",
    ".zon",
)
KEY = "surface.file"

_SIZE = re.compile(r"^#\s*(width|height)\s*:\s*([-+0-9.eE]+)\s*(\S+)?\s*$", re.IGNORECASE)
_VALUE_UNIT = re.compile(r"^#\s*value units\s*:\s*(\S+)\s*$", re.IGNORECASE)


def _refuse(path: Path, problem: str) -> SurfaceError:
    return SurfaceError(f"{KEY} = {str(path)!r}: {problem}")


def check_file(path: Path) -> int:
    """Check that ``path`` is a regular file within ``MAX_FILE_BYTES``; return its size in bytes.

    Raises
    ------
    SurfaceError
        Missing, not a regular file (directory, FIFO, device, socket), empty, or too large.
    """
    try:
        st = os.stat(path)
    except OSError as exc:
        raise _refuse(path, f"cannot be opened ({exc.strerror})") from None
    if not stat.S_ISREG(st.st_mode):
        raise _refuse(path, "is not a regular file (a directory, FIFO or device); give a height-map file")
    if st.st_size == 0:
        raise _refuse(path, "is empty (0 bytes)")
    if st.st_size > MAX_FILE_BYTES:
        raise _refuse(path, f"is {st.st_size} bytes, more than the limit of {MAX_FILE_BYTES} bytes")
    return int(st.st_size)


def map_bytes(shape: tuple[int, ...]) -> int:
    """Working memory of preparing a grid of this shape: ``WORK_COPIES`` float64 copies (bytes)."""
    return WORK_COPIES * 8 * int(np.prod(np.asarray(shape, dtype=np.int64)))


def check_map_memory(path: Path, shape: tuple[int, ...]) -> None:
    """Refuse a grid whose working memory (:func:`map_bytes`) exceeds ``MAX_MAP_BYTES``."""
    pixels = int(np.prod(np.asarray(shape, dtype=np.int64)))
    need = map_bytes(shape)
    if need > MAX_MAP_BYTES:
        what = (
            f"a {' x '.join(map(str, shape))} map" if len(shape) == 2 else f"a map of up to {pixels} pixels"
        )
        raise _refuse(
            path,
            f"{what} needs about {need} bytes to prepare, more than the limit of "
            f"{MAX_MAP_BYTES} bytes; coarsen it before use",
        )


def _check_array(path: Path, shape: tuple[int, ...], dtype: np.dtype[Any]) -> None:
    """Shape and type of a stored array, checked before its data are read."""
    if len(shape) != 2:
        raise _refuse(path, f"holds a {len(shape)}-D array of shape {shape}; a height map is a 2-D array")
    if min(shape) < 2:
        raise _refuse(path, f"holds an array of shape {shape}; a height map needs at least 2 x 2 pixels")
    if dtype.kind not in "iuf":
        raise _refuse(path, f"holds an array of type {dtype}; a height map holds real numbers (int or float)")
    check_map_memory(path, shape)


def _read_npy_header(path: Path, fobj: Any, available: int) -> tuple[tuple[int, ...], np.dtype[Any], bool]:
    """Shape, dtype and order of the array in an open ``.npy`` stream, its length checked against
    ``available`` bytes (the file's size: a file cut short is refused before its data are read)."""
    try:
        version = np.lib.format.read_magic(fobj)
        read_header = (
            np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
        )
        shape, fortran, dtype = read_header(fobj)
    except (ValueError, OSError, EOFError) as exc:
        raise _refuse(path, f"is not a valid .npy array ({exc})") from None
    if dtype.hasobject:
        raise _refuse(path, "holds Python objects; a height map holds real numbers (int or float)")
    _check_array(path, tuple(shape), dtype)
    need = fobj.tell() + int(np.prod(shape)) * dtype.itemsize
    if available < need:
        raise _refuse(path, f"is truncated: {available} bytes, its header announces {need}")
    return tuple(shape), dtype, bool(fortran)


def _read_npy(path: Path, size: int) -> tuple[np.ndarray, dict[str, Any]]:
    with open(path, "rb") as f:
        shape, dtype, fortran = _read_npy_header(path, f, size)
        data = np.fromfile(f, dtype=dtype, count=int(np.prod(shape)))
    arr = data.reshape(shape, order="F" if fortran else "C")
    return arr, {}


def _read_npz(path: Path) -> tuple[np.ndarray, dict[str, Any]]:
    try:
        with zipfile.ZipFile(path) as z:
            names = [n for n in z.namelist() if n.endswith(".npy")]
            if len(names) == 1:
                member = names[0]
            elif "heights.npy" in names:
                member = "heights.npy"
            else:
                keys = [n[:-4] for n in names]
                raise _refuse(path, f"holds the arrays {keys}; give one array, or name it 'heights'")
            info = z.getinfo(member)
            with z.open(member) as f:
                shape, dtype, fortran = _read_npy_header(path, f, info.file_size)
                raw = f.read()
    except zipfile.BadZipFile as exc:
        raise _refuse(path, f"is not a valid .npz archive (truncated or damaged: {exc})") from None
    except (zipfile.LargeZipFile, OSError, EOFError) as exc:
        raise _refuse(path, f"cannot be read as .npz ({exc})") from None
    arr = np.frombuffer(raw, dtype=dtype, count=int(np.prod(shape))).reshape(
        shape, order="F" if fortran else "C"
    )
    return arr, {"array": member[:-4]}


def _decode(path: Path) -> str:
    raw = path.read_bytes()
    if b"\x00" in raw:
        raise _refuse(path, "is binary, not a text matrix (it holds NUL bytes)")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


def _data_lines(path: Path, text: str) -> tuple[list[str], list[str]]:
    """Header (``#``) lines and data lines of a text file, blank lines dropped."""
    header: list[str] = []
    data: list[str] = []
    for line in text.splitlines():
        s = line.strip()
        if not s:
            continue
        (header if s.startswith("#") else data).append(s)
    if not data:
        raise _refuse(path, "holds no data lines (only a header or blank lines)")
    return header, data


def _parse_numbers(path: Path, data: list[str], ncols: int | None) -> np.ndarray:
    """The data lines as a float matrix; ragged or non-numeric lines refused with their line number."""
    sep = "," if "," in data[0] else None
    widths = np.fromiter((len(line.split(sep)) for line in data), dtype=np.int64, count=len(data))
    expect = int(widths[0]) if ncols is None else ncols
    bad = np.flatnonzero(widths != expect)
    if bad.size:
        i = int(bad[0])
        raise _refuse(
            path, f"data line {i + 1} has {widths[i]} values, expected {expect} (a ragged or truncated table)"
        )
    try:
        return np.loadtxt(io.StringIO("\n".join(data)), delimiter=sep, dtype=np.float64, ndmin=2)
    except ValueError as exc:
        raise _refuse(path, f"holds a value that is not a number ({exc})") from None


def _read_text(path: Path) -> tuple[np.ndarray, dict[str, Any], tuple[float, float] | None, str | None]:
    header, data = _data_lines(path, _decode(path))
    sep = "," if "," in data[0] else None
    check_map_memory(path, (len(data[0].split(sep)), len(data)))  # the grid, before parsing numbers
    sizes: dict[str, tuple[float, str | None]] = {}
    value_unit: str | None = None
    for line in header:
        m = _SIZE.match(line)
        if m:
            sizes[m.group(1).lower()] = (float(m.group(2)), m.group(3))
            continue
        m = _VALUE_UNIT.match(line)
        if m:
            value_unit = canonical_unit(m.group(1), f"{KEY} {str(path)!r} header 'Value units'")
    matrix = _parse_numbers(path, data, None)
    arr = matrix.T  # rows are successive y, columns successive x: [ix, iy]
    _check_array(path, arr.shape, arr.dtype)
    physical: tuple[float, float] | None = None
    if sizes:
        if set(sizes) != {"width", "height"}:
            raise _refuse(path, f"header gives only {sorted(sizes)}; give both '# Width:' and '# Height:'")
        (w, wu), (h, hu) = sizes["width"], sizes["height"]
        if (wu is None) != (hu is None) or (wu is not None and value_unit is None):
            raise _refuse(
                path,
                "header gives lateral units without '# Value units:' (or on one axis only); "
                "give the units of all three",
            )
        if wu is not None and hu is not None and value_unit is not None:
            w *= unit_factor(canonical_unit(wu, f"{KEY} header 'Width'"), value_unit)
            h *= unit_factor(canonical_unit(hu, f"{KEY} header 'Height'"), value_unit)
        if not (np.isfinite(w) and np.isfinite(h) and w > 0 and h > 0):
            raise _refuse(path, f"header size {w} x {h}: the width and height must be positive")
        physical = (w, h)
    return arr, {}, physical, value_unit


def _uniform_axis(path: Path, values: np.ndarray, axis: str) -> tuple[np.ndarray, float]:
    """Sorted distinct coordinates of one axis and their spacing; non-uniform spacing refused."""
    u = np.unique(values)
    if u.size < 2:
        raise _refuse(path, f"has a single {axis} coordinate; a height map needs at least 2 x 2 points")
    d = np.diff(u)
    spacing = float((u[-1] - u[0]) / (u.size - 1))
    dev = float(np.max(np.abs(d - spacing)))
    if dev > XYZ_SPACING_RTOL * spacing:
        raise _refuse(
            path,
            f"{axis} coordinates are not uniformly spaced (spacing {d.min():.6g} to "
            f"{d.max():.6g}); a height map needs a regular grid",
        )
    return u, spacing


def _read_xyz(path: Path) -> tuple[np.ndarray, dict[str, Any], tuple[float, float]]:
    _, data = _data_lines(path, _decode(path))
    check_map_memory(path, (len(data),))  # the points, before parsing numbers
    cols = _parse_numbers(path, data, 3)
    if not np.all(np.isfinite(cols[:, :2])):
        raise _refuse(path, "has x or y coordinates that are not finite numbers")
    xu, dx = _uniform_axis(path, cols[:, 0], "x")
    yu, dy = _uniform_axis(path, cols[:, 1], "y")
    ix = np.rint((cols[:, 0] - xu[0]) / dx).astype(np.int64)
    iy = np.rint((cols[:, 1] - yu[0]) / dy).astype(np.int64)
    shape = (xu.size, yu.size)
    _check_array(path, shape, cols.dtype)
    flat = ix * shape[1] + iy
    counts = np.bincount(flat, minlength=shape[0] * shape[1])
    if counts.max() > 1:
        raise _refuse(path, "has the same (x, y) point more than once; a height map has one height per point")
    heights = np.full(shape, np.nan)
    heights.reshape(-1)[flat] = cols[:, 2]
    absent = int(np.count_nonzero(counts == 0))
    return heights, {"absent_points": absent}, (shape[0] * dx, shape[1] * dy)


def _surface_topography() -> Any:
    try:
        import SurfaceTopography.IO as st_io
    except ImportError:
        return None
    return st_io


def _first_line(exc: Exception) -> str:
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text.splitlines()[0]}" if text else type(exc).__name__


def _instrument_extensions(st_io: Any) -> set[str]:
    return {"." + e.lower() for r in st_io.readers for e in r.file_extensions()}


def _read_instrument(
    path: Path, st_io: Any
) -> tuple[np.ndarray, dict[str, Any], tuple[float, float] | None, str | None]:
    try:
        reader = st_io.open_topography(str(path))
        channel = reader.channels[0]
        shape = tuple(int(n) for n in channel.nb_grid_pts)
    except Exception as exc:  # noqa: BLE001 -- any failure of the third-party parser is a bad file
        raise _refuse(path, f"cannot be read by SurfaceTopography ({_first_line(exc)})") from None
    if len(shape) != 2:
        raise _refuse(path, f"holds a {len(shape)}-D scan (a line profile); a height map is 2-D")
    _check_array(path, shape, np.dtype(np.float64))
    sizes = channel.physical_sizes
    try:
        topo = reader.topography(channel_index=0, physical_sizes=None if sizes is not None else shape)
        raw = topo.heights()
    except Exception as exc:  # noqa: BLE001 -- any failure of the third-party parser is a bad file
        raise _refuse(
            path, f"is damaged or truncated: SurfaceTopography cannot read its data ({_first_line(exc)})"
        ) from None
    arr = np.ma.filled(np.ma.asarray(raw, dtype=np.float64), np.nan)
    unit = None if channel.unit is None else canonical_unit(str(channel.unit), f"{KEY} {str(path)!r} unit")
    physical = None if sizes is None else (float(sizes[0]), float(sizes[1]))
    details = {"reader": type(reader).__name__, "channel": str(channel.name)}
    return np.asarray(arr), details, physical, unit


def read_height_map(path: str | Path) -> HeightMap:
    """Read a height map from a file (formats: module docstring).

    Parameters
    ----------
    path
        The file. Its extension chooses the format.

    Returns
    -------
    HeightMap
        Heights ``[ix, iy]`` in the file's unit (``unit``; ``None`` for a file without units), the pixel
        size where the file carries a physical size, the mask of pixels without data (NaN, masked) and
        the provenance (``file``, ``format``, ``pixels``, ``bytes``).

    Raises
    ------
    SurfaceError
        Not a regular file, empty, too large, truncated, unknown extension, not a 2-D numeric map, no
        valid pixel, or an instrument format without the optional extra ``topography``.
    """
    p = Path(path)
    ext = p.suffix.lower()
    fmt = NATIVE_EXTENSIONS.get(ext)
    st_io = None
    if fmt is None:
        st_io = _surface_topography()
        known = _instrument_extensions(st_io) if st_io is not None else set(INSTRUMENT_EXTENSIONS)
        if ext not in known:
            allowed = ", ".join(sorted(set(NATIVE_EXTENSIONS) | known))
            raise _refuse(p, f"unknown height-map format {ext or '(no extension)'!r}; allowed: {allowed}")
        if st_io is None:
            raise _refuse(
                p,
                f"a {ext} instrument file needs the optional extra 'topography' "
                "(SurfaceTopography): pip install 'elastowear[topography]'",
            )
        fmt = ext[1:]
    size = check_file(p)
    physical: tuple[float, float] | None = None
    unit: str | None = None
    if fmt == "npy":
        arr, details = _read_npy(p, size)
    elif fmt == "npz":
        arr, details = _read_npz(p)
    elif fmt == "text":
        arr, details, physical, unit = _read_text(p)
    elif fmt == "xyz":
        arr, details, physical = _read_xyz(p)
    else:
        arr, details, physical, unit = _read_instrument(p, st_io)
    heights = np.asarray(arr).astype(np.float64, copy=False)
    if not heights.flags.writeable:
        heights = heights.copy()  # a writable array (a zip member's buffer is read-only)
    mask = ~np.isfinite(heights)
    if mask.all():
        raise _refuse(p, f"has no valid pixel: all {mask.size} heights are NaN or masked")
    if mask.any():
        heights[mask] = np.nan
    pixel_size = None
    if physical is not None:
        pixel_size = (physical[0] / heights.shape[0], physical[1] / heights.shape[1])
    provenance = {
        "file": str(p),
        "format": fmt,
        "pixels": [int(heights.shape[0]), int(heights.shape[1])],
        "bytes": size,
        **details,
    }
    return HeightMap(heights=heights, pixel_size=pixel_size, unit=unit, mask=mask, provenance=provenance)
