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
import math
import os
import shutil
import signal
import socket
import sys
import tempfile
import threading
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from bem.grid import PressurePatch
from elastowear.errors import NumericalError, OutputError, OutputExistsError, SceneError  # noqa: F401  (re-exported)
from elastowear.output.removal import removal_problem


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
    # numpy's flag given by name (its default): an array name can then never be taken for it.
    _atomic(Path(path), lambda fh: np.savez_compressed(fh, allow_pickle=True, **arrays))


# -- the pressure data file -----------------------------------------------------------------------------
def assemble_pressure(patches: Sequence[PressurePatch]) -> tuple[float, float, float, np.ndarray]:
    """All patches on their common lattice: ``(x0, y0, h, P)`` with ``P[ix, iy]`` centred at
    ``(x0 + ix h, y0 + iy h)`` (length; pressure in the scene's stress unit), 0 outside every patch.
    Dense over the bounding box: for widely spaced asperities use :func:`coarse_pressure`."""
    x0, y0, h, _, P, _ = coarse_pressure(patches, max_cells=None)
    return x0, y0, h, P


def coarse_pressure(patches: Sequence[PressurePatch], max_cells: int | None
                    ) -> tuple[float, float, float, int, np.ndarray, np.ndarray]:
    """The patches' pressure over their bounding box in blocks of k x k lattice cells, k the smallest
    integer that keeps the image within ``max_cells`` (``None``: k = 1), built block by block (never the
    dense box first, which for asperities far apart would not fit in memory).

    Returns ``(x0, y0, h, k, P, region)``: ``x0``, ``y0`` the centre of the first lattice cell, ``h`` the
    lattice cell size (length), ``P[bx, by]`` the block mean (scene's stress unit; 0 outside every patch),
    ``region[bx, by]`` the index of the patch holding the block's first lattice cell (later patches win;
    -1 outside every patch).
    """
    if not patches:
        raise ValueError("no pressure patches")
    h = patches[0].h
    x0 = min(p.x0 for p in patches)
    y0 = min(p.y0 for p in patches)
    offs = [(round((p.x0 - x0) / h), round((p.y0 - y0) / h)) for p in patches]
    nx = max(i + p.p.shape[0] for (i, _), p in zip(offs, patches, strict=True))
    ny = max(j + p.p.shape[1] for (_, j), p in zip(offs, patches, strict=True))
    k = 1
    if max_cells is not None:
        k = max(1, math.ceil(math.sqrt(nx * ny / max_cells)))
        while -(-nx // k) * -(-ny // k) > max_cells:
            k += 1
    P = np.zeros((-(-nx // k), -(-ny // k)))
    region = np.full(P.shape, -1, dtype=np.int32)
    for idx, ((i, j), p) in enumerate(zip(offs, patches, strict=True)):
        a, b = p.p.shape
        bi, bj = (i + np.arange(a)) // k, (j + np.arange(b)) // k
        if k == 1:
            P[i : i + a, j : j + b] += p.p
        else:
            np.add.at(P, (bi[:, None], bj[None, :]), p.p)
        # blocks whose first lattice cell lies in this patch
        region[-(-i // k) : (i + a - 1) // k + 1, -(-j // k) : (j + b - 1) // k + 1] = idx
    if k > 1:
        P /= k * k
    return x0, y0, h, k, P, region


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
#: Summaries whose ``files`` list is the manifest of a directory elastowear wrote (run, fem, validate,
#: bench).
MANIFESTS = ("summary.json", "fem_summary.json", "report.json", "bench.json")
#: The error record a failed sweep case leaves (``{id, type, message, traceback}``).
ERROR_RECORD = "error.json"
#: Marker inside a partial directory while a run writes it: JSON ``{writer, pid, host, started}``.
PARTIAL_MARKER = ".elastowear-partial.json"
#: Longest suffix :func:`tempfile.mkdtemp` appends (``.partial-`` + 8 random characters, ``.old-`` + 8).
_SUFFIX = len(".partial-") + 8


def _os_reason(exc: OSError) -> str:
    reason = exc.strerror or type(exc).__name__
    return f"{reason} ({exc.filename})" if exc.filename else reason


def _existing_ancestor(path: Path) -> Path:
    """The nearest ancestor of ``path`` (absolute) that exists."""
    for parent in path.parents:
        if os.path.lexists(parent):
            return parent
    return Path(path.anchor)


def is_elastowear_dir(path: str | Path) -> tuple[bool, str]:
    """Whether ``path`` is a directory elastowear wrote, and why not.

    Ours means: a run or fem directory whose ``summary.json`` / ``fem_summary.json`` lists in ``files``
    every entry the directory holds (the manifest), or a failed sweep case holding only its
    ``error.json`` record. Anything else (a file the manifest does not list, no manifest) is not ours.
    """
    path = Path(path)
    entries = sorted(os.listdir(path))
    if entries == [ERROR_RECORD]:
        try:
            rec = json.loads((path / ERROR_RECORD).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            rec = None
        if isinstance(rec, dict) and {"id", "type", "message", "traceback"} <= set(rec):
            return True, ""
        return False, f"{ERROR_RECORD} is not an elastowear error record"
    for name in MANIFESTS:
        if name in entries:
            try:
                data = json.loads((path / name).read_text(encoding="utf-8"))
            except (OSError, ValueError):
                return False, f"{name} is not readable JSON"
            files = data.get("files") if isinstance(data, dict) else None
            if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
                return False, f"{name} has no list of the files it wrote"
            foreign = [e for e in entries if e not in set(files) | {name}]
            if foreign:
                return False, f"it holds {foreign[0]!r}, which {name} does not list"
            return True, ""
    return False, "no " + " or ".join(MANIFESTS) + " listing its files"


def check_target(target: str | Path, force: bool) -> Path:
    """Check an output directory before any work and return its real path (symlinks resolved).

    Refused (:class:`OutputError` / :class:`OutputExistsError`, exit status 2), naming ``--out`` and the
    reason: a file in the way (also as an ancestor), the current directory or one containing it, a name
    too long for the hidden ``.NAME.partial-XXXXXXXX`` sibling, a parent that cannot be written, a
    non-empty directory without ``force``, with ``force`` one that elastowear did not write
    (:func:`is_elastowear_dir`), and an existing directory that cannot be renamed aside and deleted
    (:func:`elastowear.output.removal.removal_problem`: permissions, immutable or append-only entries).
    """
    shown = str(target)
    real = Path(os.path.realpath(Path(target).expanduser()))
    cwd = Path(os.path.realpath(os.getcwd()))
    if real == cwd or real in cwd.parents:
        raise OutputError(f"--out {shown!r}: is the current directory or contains it; allowed: a new "
                          "directory (e.g. --out runs/NAME)")
    if os.path.lexists(real) and not real.is_dir():
        raise OutputExistsError(f"--out {shown!r}: exists and is not a directory")
    anc = _existing_ancestor(real)
    if not anc.is_dir():
        raise OutputError(f"--out {shown!r}: {str(anc)!r} is not a directory")
    try:
        name_max = os.pathconf(anc, "PC_NAME_MAX")
    except (OSError, ValueError):
        name_max = 255
    between = [len(p.name) for p in real.relative_to(anc).parents if p.name]
    longest = max([*between, len(real.name) + 1 + _SUFFIX])
    if longest > name_max:
        raise OutputError(f"--out {shown!r}: the name is {len(real.name)} characters; the hidden sibling "
                          f"'.{real.name[:12]}....partial-XXXXXXXX' written first needs {longest} > "
                          f"{name_max} (the file system's limit); allowed: a name of at most "
                          f"{name_max - 1 - _SUFFIX} characters")
    if not os.access(anc, os.W_OK | os.X_OK):
        raise OutputError(f"--out {shown!r}: cannot create it in {str(anc)!r} (no write permission or a "
                          "read-only file system)")
    if real.is_dir() and any(real.iterdir()):
        if not force:
            raise OutputExistsError(f"--out {shown!r}: directory exists and is not empty; "
                                    "allowed: a new or empty directory, or pass --force to replace it")
        ours, why = is_elastowear_dir(real)
        if not ours:
            raise OutputExistsError(f"--out {shown!r}: --force replaces only a directory elastowear wrote, "
                                    f"and this one is not ({why}); nothing was changed; allowed: a new "
                                    "directory, or remove this one yourself")
    if real.is_dir():
        problem = removal_problem(real)
        if problem is not None:
            raise OutputError(f"--out {shown!r}: the existing directory cannot be replaced: {problem}; "
                              "nothing was changed; allowed: a directory that can be deleted, or a new one")
    return real


def _process_start(pid: int) -> str | None:
    """Start time of process ``pid`` (clock ticks since boot, from /proc), or ``None`` if unknown."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return stat.rsplit(")", 1)[1].split()[19]


def _alive(pid: int, started: str | None) -> bool:
    """Whether the process that wrote a partial marker still runs (same pid and, where known, start)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    now = _process_start(pid)
    return started is None or now is None or now == started


def _partial_names(parent: Path, name: str) -> set[str]:
    """Names of the partial directories of the target ``name`` in ``parent`` (any run's)."""
    prefix = f".{name}.partial-"
    return {entry for entry in os.listdir(parent) if entry.startswith(prefix)}


def remove_stale(parent: str | Path, name: str = "*", log: Any = None) -> list[Path]:
    """Remove the ``.NAME.partial-*`` directories in ``parent`` that a killed run of elastowear left.

    Only directories holding elastowear's :data:`PARTIAL_MARKER` whose writing process (pid, same host)
    no longer runs are removed; anything else is left alone. ``log(message)`` is called for each removed
    directory (default: a line on stderr). Returns the removed paths.
    """
    removed = []
    for cand in sorted(Path(parent).glob(f".{name}.partial-*")):
        if cand.is_symlink() or not cand.is_dir():
            continue
        try:
            mark = json.loads((cand / PARTIAL_MARKER).read_text(encoding="utf-8"))
            pid, host, started = int(mark["pid"]), str(mark["host"]), mark.get("started")
        except (OSError, ValueError, KeyError, TypeError):
            continue
        if mark.get("writer") != "elastowear" or host != socket.gethostname() or _alive(pid, started):
            continue
        shutil.rmtree(cand, ignore_errors=True)
        removed.append(cand)
        msg = f"removed {str(cand)!r}, left by a killed elastowear run (pid {pid})"
        if log is None:
            print(f"elastowear: {msg}", file=sys.stderr)
        else:
            log(msg)
    return removed


#: Signals that end a run (the command line turns each into an exception that unwinds it).
ENDING_SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP", "SIGQUIT")
                       if hasattr(signal, name))


def _block(signals: Sequence[int]) -> set[int] | None:
    """Block ``signals`` in this thread (delivery waits); the previous mask, ``None`` where signal masks
    do not exist (not POSIX) or outside the main thread (whose handlers the signals run)."""
    if not hasattr(signal, "pthread_sigmask") or threading.current_thread() is not threading.main_thread():
        return None
    return set(signal.pthread_sigmask(signal.SIG_BLOCK, signals))


def _unblock(previous: set[int] | None) -> None:
    """Restore the mask :func:`_block` returned: a blocked signal that came meanwhile is delivered now (its
    handler runs, and may raise, in this call)."""
    if previous is not None:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


class RunDirectory:
    """Context manager for an all-or-nothing output directory.

    ``with RunDirectory(target, force) as rd:`` write files into ``rd.path`` (a hidden sibling of
    ``target``), then call ``rd.commit()``; on exception (including KeyboardInterrupt) or without commit
    the partial directory is removed and ``target`` is untouched. ``target`` is checked when the object is
    made (:func:`check_target`: before any work), symlinks are followed (the directory a link points to
    is the one written), partial directories that killed runs of the same target left are removed
    (:func:`remove_stale`), and an ``OSError`` while writing (full disk, quota, read-only) becomes an
    :class:`OutputError` naming ``--out`` and the OS reason.
    """

    def __init__(self, target: str | Path, force: bool = False) -> None:
        self.shown = str(target)
        self.target = check_target(target, force)
        self.force = force
        self.path: Path = self.target
        self.committed = False

    def __enter__(self) -> RunDirectory:
        # A signal landing between mkdtemp's mkdir and the cleanup below would leave the directory behind:
        # the ending signals wait (blocked) until the directory is made, and one that came meanwhile is
        # delivered by the unblocking, inside the cleanup.
        # Blocking covers the main thread only: with other threads in the process (kernel pools, the FFT
        # library's workers) the kernel hands the signal to one of them, and Python raises it in the main
        # thread at once, possibly inside mkdtemp after its mkdir; the partial directories that appeared
        # meanwhile are then removed by name.
        blocked = _block(ENDING_SIGNALS)
        before: set[str] | None = None
        try:
            try:
                self.target.parent.mkdir(parents=True, exist_ok=True)
                remove_stale(self.target.parent, self.target.name)
                before = _partial_names(self.target.parent, self.target.name)
                self.path = Path(tempfile.mkdtemp(prefix=f".{self.target.name}.partial-",
                                                  dir=self.target.parent))
            except BaseException as exc:
                if before is not None:
                    for name in _partial_names(self.target.parent, self.target.name) - before:
                        shutil.rmtree(self.target.parent / name, ignore_errors=True)
                if isinstance(exc, OSError):
                    raise OutputError(f"--out {self.shown!r}: cannot create it ({_os_reason(exc)})") from None
                raise
            try:
                _unblock(blocked)
                blocked = None
                os.chmod(self.path, 0o777 & ~_umask())
                mark = {"writer": "elastowear", "pid": os.getpid(), "host": socket.gethostname(),
                        "started": _process_start(os.getpid())}
                (self.path / PARTIAL_MARKER).write_text(json.dumps(mark), encoding="utf-8")
            except BaseException as exc:  # also a signal that lands before the caller's ``with`` body
                shutil.rmtree(self.path, ignore_errors=True)
                if isinstance(exc, OSError):
                    raise OutputError(f"--out {self.shown!r}: cannot write ({_os_reason(exc)})") from None
                raise
        finally:
            _unblock(blocked)
        return self

    def commit(self) -> Path:
        """Move the finished directory into place (replacing an old one only if ``force``)."""
        check_target(self.target, self.force)
        (self.path / PARTIAL_MARKER).unlink(missing_ok=True)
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
        self.committed = True
        if old is not None:
            failed: list[str] = []
            shutil.rmtree(old, onerror=lambda fn, path, info: failed.append(f"{path}: {info[1]}"))
            if failed:  # only when the tree changed after check_target found it deletable
                raise OutputError(f"--out {self.shown!r}: written, but the replaced directory, moved to "
                                  f"{str(old)!r}, could not be deleted ({failed[0]}); remove it yourself")
        return self.target

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: object) -> None:
        if not self.committed:
            shutil.rmtree(self.path, ignore_errors=True)
        if isinstance(exc, OSError):
            raise OutputError(f"--out {self.shown!r}: cannot write ({_os_reason(exc)})") from exc
