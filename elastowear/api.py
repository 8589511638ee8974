"""The Python API (docs/scene-format.md "Python API"): scenes and runs from notebooks and scripts.

    import elastowear as ew
    scene = ew.load_scene("fig2", set={"sliding.velocity": 3.0})
    res = ew.run(scene, want=["contact", "stress_profile"])   # in memory; nothing is written ...
    res = ew.run(scene, out="runs/fig2")                       # ... unless out is given (as run --out)

Everything is in the scene's units (the presets: asperity radius r = 1, long-term shear modulus G_long =
1). Bad input raises :class:`elastowear.SceneError` with the message the CLI prints (exit status 2
there); a numerical failure raises :class:`elastowear.NumericalError` (exit status 1 there).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from elastowear import catalog as _presets
from elastowear.output.files import assemble_pressure, dumps_json
from elastowear.pipeline import PROFILE_COLUMNS, Computed, run_computed
from elastowear.scene import Scene, SceneError
from elastowear.scene import load_scene as _load

#: Largest dense pressure image :attr:`Result.pressure` builds (cells; 8 bytes each).
PRESSURE_MAX_CELLS = 50_000_000
#: What ``set=`` accepts: ``{"section.key": value}`` with Python values, or a sequence of
#: ``"section.key=value"`` strings with TOML literals (the CLI's ``--set``) and ``("section.key", value)``
#: pairs with Python values.
Overrides = Mapping[str, Any] | Sequence[str | tuple[str, Any]] | None


def presets() -> list[str]:
    """Names of the built-in scenes (``elastowear presets``), in a stable order."""
    return _presets.names()


def _overrides(set_: Overrides) -> list[str | tuple[str, Any]]:
    if set_ is None:
        return []
    if isinstance(set_, Mapping):
        return list(set_.items())
    if isinstance(set_, str):
        return [set_]
    if isinstance(set_, Sequence) and all(isinstance(s, str) or (isinstance(s, tuple) and len(s) == 2)
                                          for s in set_):
        return list(set_)
    raise SceneError(f"set = {_short(set_)}: allowed: a mapping {{'section.key': value}}, a "
                     "'section.key=value' string or a list of such strings (or of (key, value) pairs)")


def _short(value: Any, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _path_argument(name: str, value: Any) -> Path:
    """``value`` as a Path for the argument ``name`` (a str or ``os.PathLike``, not empty); SceneError
    naming the argument otherwise."""
    if isinstance(value, (str, os.PathLike)):
        text = os.fspath(value)
        if isinstance(text, str) and text.strip():
            return Path(text)
    raise SceneError(f"{name} = {_short(value)}: allowed: a non-empty path (str or os.PathLike)")


def _want_argument(want: Any) -> list[str]:
    """``want`` as a list of stage names: a single string is one name; numpy arrays are lists."""
    if isinstance(want, str):
        return [want]
    if isinstance(want, np.ndarray):
        want = want.tolist()
    if isinstance(want, Sequence) and all(isinstance(w, str) for w in want):
        return list(want)
    raise SceneError(f"want = {_short(want)}: allowed: a stage name or a list of them (output.want names: "
                     "contact, stress_profile, stress_xz, wear, vtk, plots)")


def resolve(source: str | os.PathLike[str] | Mapping[str, Any] | Scene | None, set: Overrides = None,
            default: str = _presets.DEFAULT, argument: str = "source") -> tuple[Scene, str]:
    """The validated scene for ``source`` and a short name for it (preset name or file stem; ``scene``
    for a mapping). ``source``: a preset name, a TOML file, a mapping of the same shape, a :class:`Scene`,
    or ``None`` for the preset ``default``. A string is a file if that path exists or ends in ``.toml``,
    else a preset name."""
    overrides = _overrides(set)
    if source is None:
        return _presets.load(default, overrides), default
    if isinstance(source, Scene):
        return _load(source.to_dict(), overrides), "scene"
    if isinstance(source, Mapping):
        return _load(source, overrides), "scene"
    if not isinstance(source, (str, os.PathLike)):
        raise SceneError(f"{argument} = {_short(source)}: allowed: a preset name, a TOML file path (str or "
                         "os.PathLike), a mapping of the scene's shape, an elastowear.Scene, or None")
    path = _path_argument(argument, source)
    if path.exists() or path.suffix == ".toml":
        return _load(path, overrides), path.stem
    if str(source) in _presets.names():
        return _presets.load(str(source), overrides), str(source)
    raise SceneError(f"SCENE = {str(source)!r}: no such file and not a preset name; allowed: a TOML file or "
                     "one of the names `elastowear presets` lists")


def load_scene(source: str | os.PathLike[str] | Mapping[str, Any] | Scene | None = None,
               set: Overrides = None) -> Scene:
    """A validated scene from a preset name, a TOML path (str or ``os.PathLike``), a mapping or a
    :class:`Scene` (``None``: the default preset ``fig2``), with overrides ``set``
    (``{"sliding.velocity": 3.0}`` or ``["sliding.velocity=3.0"]``; numpy scalars and arrays are taken as
    numbers and lists; a table value merges key by key into the table it overrides,
    ``{"material": {"nu": 0.3}}`` changes only ``material.nu``). Raises :class:`SceneError` naming the
    key (or the argument), the value and what is allowed."""
    return resolve(source, set)[0]


@dataclass(frozen=True)
class Result:
    """One run: :attr:`summary` (exactly the content of ``summary.json``), the computed arrays, and
    :attr:`out` (the directory written, or ``None``). Arrays are ``None`` for stages not computed."""

    scene: Scene
    summary: dict[str, Any]
    out: Path | None
    _computed: Computed

    @property
    def contact(self) -> Any:
        """The :class:`bem.solver.contact.ContactSolution` (pressure patches, per-asperity results), or
        ``None``."""
        return self._computed.contact

    @cached_property
    def _pressure_image(self) -> tuple[float, float, float, np.ndarray] | None:
        sol = self._computed.contact
        if sol is None:
            return None
        if hasattr(sol, "pixel"):  # a height map: the map's pixels, the first centred at the origin
            return 0.0, 0.0, float(sol.pixel), np.asarray(sol.pressure)
        h = sol.patches[0].h
        nx = round(max(p.x0 / h + p.p.shape[0] for p in sol.patches) - min(p.x0 / h for p in sol.patches))
        ny = round(max(p.y0 / h + p.p.shape[1] for p in sol.patches) - min(p.y0 / h for p in sol.patches))
        if nx * ny > PRESSURE_MAX_CELLS:
            raise MemoryError(
                f"the pressure image over the bounding box of all contacts would have {nx} x {ny} cells "
                f"(> {PRESSURE_MAX_CELLS:.0e}): use res.contact.patches (one array per region, at its own "
                "x0, y0) or elastowear.output.files.coarse_pressure(res.contact.patches, max_cells)")
        return assemble_pressure(sol.patches)

    @property
    def pressure(self) -> np.ndarray | None:
        """Contact pressure ``P[ix, iy]`` (stress) on the common lattice of all regions, cell centres at
        :attr:`pressure_x` ``[ix]``, :attr:`pressure_y` ``[iy]``; 0 outside the candidate regions. Dense over
        the bounding box of all contacts: refused (MemoryError naming the size) above
        :data:`PRESSURE_MAX_CELLS` cells, e.g. for asperities very far apart."""
        img = self._pressure_image
        return None if img is None else img[3]

    @property
    def pressure_x(self) -> np.ndarray | None:
        """x of the cell centres of :attr:`pressure` (length; sliding direction +x)."""
        img = self._pressure_image
        return None if img is None else img[0] + img[2] * np.arange(img[3].shape[0])

    @property
    def pressure_y(self) -> np.ndarray | None:
        """y of the cell centres of :attr:`pressure` (length)."""
        img = self._pressure_image
        return None if img is None else img[1] + img[2] * np.arange(img[3].shape[1])

    @property
    def profile(self) -> np.ndarray | None:
        """The reduced-stress profile as a structured array with the columns of ``stress_profile.csv``:
        ``depth`` (length), ``sigma_tilde`` (max over x of σ_p / E_long), ``x_of_max`` (length),
        ``sigma_p`` (stress)."""
        p = self._computed.profile
        return None if p is None else _table({k: p[k] for k in PROFILE_COLUMNS})

    @property
    def wear_curve(self) -> np.ndarray | None:
        """The wear curve as a structured array: ``path`` (S') and ``wear`` (h, length)."""
        w = self._computed.wear
        return None if w is None else _table({"path": w.path, "wear": w.wear})

    @property
    def stress_xz(self) -> dict[str, np.ndarray] | None:
        """The XZ plane: ``x`` (nx,), ``z`` (nz,) (length, depth z >= 0), ``stress`` (nx, nz, 6) in the
        order xx, yy, zz, xy, yz, zx (stress; compression negative, :mod:`bem.stress`), ``von_mises``
        (nx, nz) (stress)."""
        xz = self._computed.xz
        return None if xz is None else dict(xz)


def _table(columns: Mapping[str, np.ndarray]) -> np.ndarray:
    cols = {k: np.asarray(v, dtype=float) for k, v in columns.items()}
    out = np.empty(len(next(iter(cols.values()))), dtype=[(k, float) for k in cols])
    for k, v in cols.items():
        out[k] = v
    return out


def run(scene: str | os.PathLike[str] | Mapping[str, Any] | Scene | None = None,
        want: str | Sequence[str] | None = None, out: str | os.PathLike[str] | None = None,
        force: bool = False, progress: bool = True,
        set: Overrides = None) -> Result:
    """Run a scene (anything :func:`load_scene` accepts) and return a :class:`Result`.

    ``want``: what to compute (``output.want`` names, a list or one name; default: the scene's own);
    ``out`` (str or ``os.PathLike``): write the run
    directory exactly as ``elastowear run --out`` does (all-or-nothing; an existing non-empty directory
    is refused unless ``force``); without it nothing is written (``vtk`` and ``plots`` then produce no
    files). ``progress``: tqdm bars on stderr when it is a terminal. ``set``: overrides as in
    :func:`load_scene`. With an empty numba cache the later stages' kernels are compiled in a second
    process during the contact stage, as for ``elastowear run`` (:mod:`elastowear.runtime.precompile`).
    """
    overrides = _overrides(set)
    if want is not None:
        overrides.append(("output.want", _want_argument(want)))
    out_path = None if out is None else _path_argument("out", out)
    sc = resolve(scene, overrides, argument="scene")[0]
    computed = run_computed(sc, out_path, force=force, progress=progress, precompile=True)
    summary = json.loads(dumps_json(computed.summary))
    return Result(sc, summary, out_path, computed)
