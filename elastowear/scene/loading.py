"""Reading scenes: files (checked and capped), ``--set`` overrides, and validation errors rendered one
line per key."""

from __future__ import annotations

import copy
import tomllib
import typing
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from pydantic import (
    BaseModel,
    ValidationError,
)

from elastowear.errors import SceneError
from elastowear.scene.base import EXCLUSIVE
from elastowear.scene.input_files import MAX_SCENE_BYTES, read_input_bytes
from elastowear.scene.material import resolve_scene_paths
from elastowear.scene.model import Scene


def _dotted(loc: Sequence[str | int]) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _model_in(annotation: Any) -> type[BaseModel] | None:
    """The BaseModel class inside an annotation such as ``list[CreepTermSpec] | None``."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in typing.get_args(annotation):
        found = _model_in(arg)
        if found is not None:
            return found
    return None


def _field_at(loc: Sequence[str | int]) -> tuple[type[BaseModel] | None, Any]:
    """(model class holding the last named key, its FieldInfo) for an error location."""
    cls: type[BaseModel] | None = Scene
    info = None
    holder = None
    for part in loc:
        if isinstance(part, int) or cls is None:
            continue
        by_alias = {(f.alias or name): f for name, f in cls.model_fields.items()}
        info = by_alias.get(part)
        holder = cls
        if info is None:
            return holder, None
        cls = _model_in(info.annotation)
    return holder, info


def _short(value: Any, limit: int = 120) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _format_errors(err: ValidationError) -> str:
    lines = []
    for e in err.errors():
        loc = e["loc"]
        if e["type"] == "scene":
            ctx = e["ctx"]
            key = ctx["key"] if "." in ctx["key"] else _dotted(list(loc) + [ctx["key"]])
            value = ctx["value"] if isinstance(ctx["value"], str) else _short(ctx["value"])
            lines.append(f"{key} = {value}: {ctx['allowed']}")
            continue
        key = _dotted(loc)
        holder, info = _field_at(loc)
        if e["type"] == "extra_forbidden":
            names = sorted((f.alias or n) for n, f in holder.model_fields.items()) if holder else []
            section = _dotted(loc[:-1]) or "top level"
            lines.append(f"{key} = {_short(e['input'])}: unknown key; allowed keys in [{section}]: "
                         + ", ".join(names))
            continue
        allowed = info.description if info is not None and info.description else "see docs/scene-format.md"
        if e["type"] == "missing":
            lines.append(f"{key}: required key missing; allowed: {allowed}")
        elif e["type"] in ("model_type", "model_attributes_type", "dict_type"):
            lines.append(f"{key} = {_short(e['input'])}: expected a TOML table; allowed: {allowed}")
        else:
            lines.append(f"{key} = {_short(e['input'])}: {e['msg']}; allowed: {allowed}")
    return "\n".join(lines)


# -- loading ------------------------------------------------------------------------------------------
def parse_override(text: str) -> tuple[list[str], Any]:
    """Split ``section.key=value``; the value is parsed as a TOML literal, else kept as a string."""
    key, sep, raw = text.partition("=")
    parts = key.strip().split(".")
    if not sep or not all(p.strip() for p in parts):
        raise SceneError(f"--set {text!r}: expected section.key=value (e.g. material.nu=0.45)")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return [p.strip() for p in parts], value


def plain_value(value: Any) -> Any:
    """``value`` with numpy scalars and arrays replaced by Python numbers and lists (walking dicts, lists
    and tuples), as TOML would give them: what the Python API accepts from numpy users."""
    import numpy as np

    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Mapping):
        return {k: plain_value(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain_value(v) for v in value]
    return value


def _leaves(parts: list[str], value: Any) -> typing.Iterator[tuple[list[str], Any]]:
    """A table value split key by key into ``(dotted parts, value)`` (tables merge; lists and scalars are
    leaves; an empty table is one leaf, so that it creates the table where there is none)."""
    if isinstance(value, dict) and value:
        for k, v in value.items():
            yield from _leaves([*parts, str(k)], v)
    else:
        yield parts, value


def apply_overrides(data: dict[str, Any], overrides: Sequence[str | tuple[str, Any]]) -> dict[str, Any]:
    """Apply ``--set`` overrides to a copy of ``data``.

    Each override is a ``section.key=value`` string (:func:`parse_override`) or a ``(dotted_key, value)``
    pair with a Python value (the Python API's ``set={...}``; numpy scalars and arrays are taken as numbers
    and lists, :func:`plain_value`).

    **A table value merges key by key** into the table it overrides (``--set 'material={nu=0.3}'`` changes
    only ``material.nu``, keeping ``E_long`` and the rest; nested tables merge the same way); a list or a
    scalar replaces what was there. An override of one side of an exclusive pair (E / E_long, creep /
    c+lambdas, relaxation / dma / creep forms, positions / count+spacing, random / explicit asperities)
    removes the other side *when that came from the file*, so ``--set material.E_long=3`` on a file that
    gives ``E`` just works; giving both sides in overrides is still an error.
    """
    out = copy.deepcopy(data)
    from_overrides: set[tuple[str, ...]] = set()
    for item in overrides:
        if isinstance(item, str):
            text = item
            parts, value = parse_override(item)
        else:
            key, value = item
            if not isinstance(key, str):
                raise SceneError(f"set key {key!r}: allowed: a dotted key string section.key (e.g. "
                                 "'material.nu')")
            value = plain_value(value)
            text = f"{key}={value!r}"
            parts = str(key).split(".")
            if not all(p.strip() for p in parts):
                raise SceneError(f"set {key!r}: expected a dotted key section.key (e.g. material.nu)")
        for leaf_parts, leaf in _leaves(parts, value):
            _set_leaf(out, leaf_parts, leaf, text, from_overrides)
    return out


def _set_leaf(out: dict[str, Any], parts: list[str], value: Any, text: str,
              from_overrides: set[tuple[str, ...]]) -> None:
    node = out
    for i, part in enumerate(parts[:-1]):
        nxt = node.setdefault(part, {})
        if not isinstance(nxt, dict):
            raise SceneError(f"--set {text!r}: {_dotted(parts[: i + 1])} = {_short(nxt)} is not a table")
        node = nxt
    if len(parts) >= 2:
        section = out.get(parts[0])
        for side_a, side_b in EXCLUSIVE.get(parts[0], []):
            for mine, other in ((side_a, side_b), (side_b, side_a)):
                if parts[1] in mine and isinstance(section, dict):
                    for k in other:
                        if (parts[0], k) not in from_overrides:
                            section.pop(k, None)
    if isinstance(value, dict) and isinstance(node.get(parts[-1]), dict):
        return  # an empty table merged into an existing one changes nothing
    node[parts[-1]] = value
    from_overrides.add(tuple(parts[:2]))
    from_overrides.add(tuple(parts))


def read_scene_file(path: str | Path) -> dict[str, Any]:
    """Parse a scene TOML file into a dict (SceneError if missing, not a regular file, larger than
    ``MAX_SCENE_BYTES``, not UTF-8 or not valid TOML; :func:`check_input_file` before it is opened). A
    UTF-8 byte-order mark is accepted."""
    p = Path(path)
    raw = read_input_bytes(p, "scene file", MAX_SCENE_BYTES)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise SceneError(f"scene file {str(p)!r}: not UTF-8 text ({exc})") from None
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"scene file {str(p)!r}: not valid TOML ({exc})") from None
    return resolve_scene_paths(table, p.parent)


def load_scene(source: str | Path | Mapping[str, Any] | None = None,
               overrides: Sequence[str | tuple[str, Any]] = ()) -> Scene:
    """Read, override and validate a scene.

    ``source``: a TOML file path, a dict of the same shape, or ``None`` for the schema defaults.
    ``overrides``: ``section.key=value`` strings (values are TOML literals, else strings) or
    ``(dotted_key, value)`` pairs (:func:`apply_overrides`).
    Raises :class:`SceneError` naming key, value and what is allowed.
    """
    if source is None:
        data: dict[str, Any] = {}
    elif isinstance(source, Mapping):
        data = copy.deepcopy(dict(source))
    else:
        data = read_scene_file(source)
    data = apply_overrides(data, overrides)
    try:
        return Scene.model_validate(data)
    except ValidationError as exc:
        raise SceneError(_format_errors(exc)) from None
