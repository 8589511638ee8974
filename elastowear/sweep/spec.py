"""Sweep files: parse ``SWEEP.toml``, expand it into validated cases, give each a stable id, group by kernel.

A sweep file names a base scene and the scene keys to vary (format: :mod:`elastowear.sweep.run`). Every case
is
resolved and validated with :func:`elastowear.scene.load_scene` *before* any computation; all problems are
reported together in one :class:`elastowear.scene.SceneError` that names the case (its number and varied
values) and the scene key.

Ranges ``{start, stop, num, log = false}`` include both ends (``numpy.linspace`` / ``numpy.geomspace``);
values are rounded to 12 significant digits so ids and tables do not carry ``0.30000000000000004``; a
linear range with integer ends whose values are all whole numbers gives integers (for ``mesh.cells``).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from elastowear import catalog as presets
from elastowear.scene import Scene, SceneError, apply_overrides, contact_plan, load_scene, read_scene_file

#: Top-level keys of a sweep file.
SWEEP_KEYS = ("title", "base", "mode", "set", "vary")
MODES = ("grid", "zip")
RANGE_KEYS = ("start", "stop", "num", "log")
#: Most cases one sweep may expand to (a guard against a typo such as num = 10000 in a grid).
MAX_CASES = 10000
#: Digits of the hash that forms a case id.
ID_DIGITS = 12
#: How many invalid cases are listed in one error message.
MAX_REPORTED = 10


@dataclass(frozen=True)
class Case:
    """One resolved case of a sweep.

    ``index``: position in the sweep (0-based); ``values``: the varied keys (dotted) and their values;
    ``scene``: the validated scene; ``id``: :func:`case_id` of it.
    """

    index: int
    values: dict[str, Any]
    scene: Scene
    id: str

    @property
    def label(self) -> str:
        """``case 3 (sliding.velocity = 10, material.c = 5)`` for messages."""
        return f"case {self.index} ({describe(self.values)})"


@dataclass(frozen=True)
class Sweep:
    """A parsed sweep file: base scene data, fixed overrides, varied keys and their value lists, cases."""

    title: str
    base_name: str
    base: dict[str, Any]
    mode: str
    fixed: dict[str, Any]
    vary: dict[str, list[Any]]
    cases: list[Case] = field(default_factory=list)

    def spec(self) -> dict[str, Any]:
        """The sweep as plain data (for ``sweep.json``)."""
        return {"title": self.title, "base": self.base_name, "mode": self.mode, "set": self.fixed,
                "vary": self.vary}


def describe(values: Mapping[str, Any]) -> str:
    """``key = value, ...`` with compact values."""
    return ", ".join(f"{k} = {_compact(v)}" for k, v in values.items()) or "no varied keys"


def _compact(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else json.dumps(value, separators=(",", ":"))


# -- TOML literals for apply_overrides ------------------------------------------------------------------
def toml_literal(value: Any) -> str:
    """``value`` as an inline TOML literal (what ``--set key=VALUE`` accepts)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_literal(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {toml_literal(v)}" for k, v in value.items()) + "}"
    raise SceneError(f"value {value!r}: a {type(value).__name__} cannot be a scene value")


# -- parsing --------------------------------------------------------------------------------------------
def _is_range(value: Any) -> bool:
    return isinstance(value, Mapping) and "start" in value and set(value) <= set(RANGE_KEYS)


def _flatten(table: Mapping[str, Any], where: str, ranges: bool) -> dict[str, Any]:
    """``{"a": {"b": 1}, "c.d": 2}`` -> ``{"a.b": 1, "c.d": 2}``; with ``ranges`` a range table is a leaf."""
    out: dict[str, Any] = {}
    for k, v in table.items():
        if isinstance(v, Mapping) and not (ranges and _is_range(v)):
            if not v:
                raise SceneError(f"{where}.{k} = {{}}: an empty table; allowed: key = value entries")
            for kk, vv in _flatten(v, where, ranges).items():
                out[f"{k}.{kk}"] = vv
        else:
            out[str(k)] = v
    return out


def _number(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SceneError(f"{where} = {value!r}: allowed: a finite number")
    return float(value)


def expand_range(where: str, spec: Mapping[str, Any]) -> list[Any]:
    """The values of a range table ``{start, stop, num, log = false}`` (both ends included)."""
    missing = [k for k in ("start", "stop", "num") if k not in spec]
    if missing:
        raise SceneError(f"{where} = {dict(spec)!r}: range misses {', '.join(missing)}; allowed: "
                         "{start, stop, num[, log = true]}")
    start, stop = _number(f"{where}.start", spec["start"]), _number(f"{where}.stop", spec["stop"])
    num, log = spec["num"], spec.get("log", False)
    if isinstance(num, bool) or not isinstance(num, int) or not 1 <= num <= MAX_CASES:
        raise SceneError(f"{where}.num = {num!r}: allowed: an integer in [1, {MAX_CASES}]")
    if not isinstance(log, bool):
        raise SceneError(f"{where}.log = {log!r}: allowed: true or false")
    if log and not (start > 0.0 and stop > 0.0):
        raise SceneError(f"{where} = {dict(spec)!r}: a log range needs start > 0 and stop > 0")
    raw = np.geomspace(start, stop, num) if log else np.linspace(start, stop, num)
    values = [float(f"{v:.12g}") for v in raw]
    ints = all(isinstance(spec[k], int) and not isinstance(spec[k], bool) for k in ("start", "stop"))
    if ints and not log and all(v.is_integer() for v in values):
        return [int(v) for v in values]
    return values


def _vary_lists(vary: Mapping[str, Any]) -> dict[str, list[Any]]:
    out: dict[str, list[Any]] = {}
    for key, value in _flatten(vary, "vary", ranges=True).items():
        where = f"vary.{key}"
        if _is_range(value):
            out[key] = expand_range(where, value)
        elif isinstance(value, list):
            if not value:
                raise SceneError(f"{where} = []: allowed: a non-empty list of values")
            out[key] = list(value)
        else:
            raise SceneError(f"{where} = {value!r}: allowed: a list of values or a range table "
                             "{start, stop, num[, log = true]}")
    return out


def _base(value: Any, root: Path) -> tuple[str, dict[str, Any]]:
    """(name, scene data) of ``base``: a preset name, a TOML path (relative to the sweep file), or a table."""
    if isinstance(value, Mapping):
        return "inline", dict(value)
    if not isinstance(value, str) or not value.strip():
        raise SceneError(f"base = {value!r}: allowed: a preset name, a scene TOML path or a scene table")
    path = Path(value) if Path(value).is_absolute() else root / value
    if path.exists() or value.endswith(".toml"):
        return str(value), read_scene_file(path)
    if value in presets.names():
        return value, presets.raw(value)
    raise SceneError(f"base = {value!r}: no such file (looked for {str(path)!r}) and not a preset name; "
                     "allowed: a scene TOML path or one of " + ", ".join(presets.names()))


def combinations(mode: str, vary: Mapping[str, list[Any]]) -> list[dict[str, Any]]:
    """The varied values of every case: the Cartesian product (``grid``, last key fastest) or ``zip``."""
    keys = list(vary)
    if mode == "zip":
        lengths = {k: len(v) for k, v in vary.items()}
        if len(set(lengths.values())) > 1:
            raise SceneError("mode = \"zip\": the [vary] lists differ in length (" + ", ".join(
                f"{k}: {n}" for k, n in lengths.items()) + "); allowed: equal lengths, or mode = \"grid\"")
        rows = list(zip(*vary.values(), strict=True)) if keys else [()]
    else:
        total = math.prod(len(v) for v in vary.values())
        if total > MAX_CASES:
            raise SceneError(f"[vary]: the grid has {total} cases; allowed: at most {MAX_CASES}")
        rows = list(itertools.product(*vary.values()))
    return [dict(zip(keys, row, strict=True)) for row in rows]


def case_id(scene: Scene) -> str:
    """Stable id of a resolved scene: a SHA-256 prefix of its canonical JSON without the title (the title
    is cosmetic, so renaming a sweep does not recompute it)."""
    data = scene.to_dict(json_safe=True)
    data.pop("title", None)
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:ID_DIGITS]


def load_sweep(source: str | Path | Mapping[str, Any], root: str | Path | None = None) -> Sweep:
    """Read a sweep (TOML path or dict), expand and validate every case; :class:`SceneError` otherwise.

    ``root``: the directory a relative ``base`` path is taken from (default: the sweep file's directory,
    or the working directory for a dict).
    """
    if isinstance(source, Mapping):
        data, name, where = dict(source), "sweep", Path(root or ".")
    else:
        path = Path(source)
        data, name, where = read_scene_file(path), path.stem, Path(root or path.parent)
    unknown = sorted(set(data) - set(SWEEP_KEYS))
    if unknown:
        raise SceneError(f"{unknown[0]} = {data[unknown[0]]!r}: unknown key; allowed keys in a sweep file: "
                         + ", ".join(SWEEP_KEYS))
    if "base" not in data:
        raise SceneError("base: required key missing; allowed: a preset name, a scene TOML path or a table")
    mode = data.get("mode", "grid")
    if mode not in MODES:
        raise SceneError(f"mode = {mode!r}: allowed: \"grid\" or \"zip\"")
    title = data.get("title", name)
    if not isinstance(title, str):
        raise SceneError(f"title = {title!r}: allowed: a string")
    for section in ("set", "vary"):
        if not isinstance(data.get(section, {}), Mapping):
            raise SceneError(f"{section} = {data[section]!r}: allowed: a table of scene keys")
    base_name, base = _base(data["base"], where)
    fixed = _flatten(data.get("set", {}), "set", ranges=False)
    vary = _vary_lists(data.get("vary", {}))
    both = sorted(set(fixed) & set(vary))
    if both:
        raise SceneError(f"{both[0]}: given in both [set] and [vary]; allowed: one of them")
    sweep = Sweep(title=title, base_name=base_name, base=base, mode=mode, fixed=fixed, vary=vary)
    sweep.cases.extend(build_cases(sweep))
    return sweep


def build_cases(sweep: Sweep) -> list[Case]:
    """Resolve and validate every case; one SceneError listing every invalid case (first MAX_REPORTED)."""
    cases: list[Case] = []
    errors: list[str] = []
    for index, values in enumerate(combinations(sweep.mode, sweep.vary)):
        assigned = {**sweep.fixed, **values}
        if "title" not in assigned:
            assigned["title"] = f"{sweep.title}: {describe(values)}"
        label = f"case {index} ({describe(values)})"
        try:
            data = apply_overrides(sweep.base, [f"{k}={toml_literal(v)}" for k, v in assigned.items()])
            scene = load_scene(data)
        except SceneError as exc:
            errors.append(f"{label}:\n  " + str(exc).replace("\n", "\n  "))
            continue
        cases.append(Case(index=index, values=values, scene=scene, id=case_id(scene)))
    if errors:
        more = len(errors) - MAX_REPORTED
        text = "\n".join(errors[:MAX_REPORTED]) + (f"\n... and {more} more invalid cases" if more > 0 else "")
        raise SceneError(f"sweep {sweep.title!r}: {len(errors)} invalid case(s), nothing was computed:\n"
                         + text)
    return cases


# -- kernel groups --------------------------------------------------------------------------------------
def kernel_key(scene: Scene) -> tuple:
    """What the contact kernel (:func:`bem.operator.influence.influence_table`) of a scene depends on: the
    lattice cell size h of the solver's plan (a map's pixel), E, nu, the creep terms, the velocity
    (irrelevant when elastic) and the layer (thickness, base)."""
    mat = scene.material.build()
    prepared = scene.prepared_surface
    h = prepared.pixel_size if scene.is_map and prepared is not None else contact_plan(scene).h
    terms = tuple(zip(np.asarray(mat.k, float).tolist(), np.asarray(mat.lam, float).tolist(), strict=True))
    velocity = None if mat.is_elastic else float(scene.sliding.velocity)
    layer = None if mat.thickness is None else (float(mat.thickness), mat.base)
    return (float(h), float(mat.E), float(mat.nu), terms, velocity, layer)


def estimated_cost(scene: Scene) -> float:
    """A rough relative run time of a case, used only to order tasks (largest first): the planned contact
    cells times ``1 + ln c_eff`` (``c_eff = E/E_long``). The active-set and GMRES iterations grow with the
    viscoelastic contrast; measured on the Fig. 6 example (equal cells), c_eff = 1, 5, 20, 50 take about 1,
    2.1, 4.1, 4.7 times the elastic case (``1 + ln c_eff``: 1, 2.6, 4.0, 4.9)."""
    prepared = scene.prepared_surface
    if scene.is_map and prepared is not None:
        cells = prepared.pixels[0] * prepared.pixels[1]
    else:
        cells = contact_plan(scene).cells
    return float(cells) * (1.0 + math.log(max(1.0, scene.material.build().c_eff)))


def plan_tasks(cases: list[Case], slots: int) -> list[list[Case]]:
    """Tasks for ``slots`` parallel workers: cases sharing a :func:`kernel_key` go into one task (so one
    worker builds that kernel once and its in-process cache serves the rest); while there are fewer tasks
    than slots the largest task is halved (a kernel is then built at most once per worker). Tasks in order
    of decreasing :func:`estimated_cost` (the scheduler starts them in submission order: the longest first,
    so that no long case starts last and leaves the other workers idle at the end)."""
    groups: dict[tuple, list[Case]] = {}
    for case in cases:
        groups.setdefault(kernel_key(case.scene), []).append(case)
    tasks = list(groups.values())
    while len(tasks) < slots:
        i = max(range(len(tasks)), key=lambda k: len(tasks[k]), default=None)
        if i is None or len(tasks[i]) < 2:
            break
        big = tasks.pop(i)
        half = (len(big) + 1) // 2
        tasks[i:i] = [big[:half], big[half:]]
    cost = {c.id: estimated_cost(c.scene) for c in cases}
    return sorted(tasks, key=lambda t: sum(cost[c.id] for c in t), reverse=True)
