"""Built-in scenes: the TOML files under ``elastowear/presets/`` (the paper's figure cases among them).

``fig2`` is the default scene. Families for Figs. 3-6 come in two versions: the paper's literal
retardation times (``fig3_v0.5``) and the "Deborah-scaled" copy with every lambda_j x 300 (``fig3_v0.5_de``):
with the literal values the Deborah numbers are <= 0.25 and the paper's trends are a few per cent at most
(physics.md §4).
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Sequence
from importlib import resources
from typing import Any

import tomli_w

from elastowear.scene import Scene, SceneError, load_scene

#: The scene ``elastowear run`` uses without a file.
DEFAULT = "fig2"


def _files() -> dict[str, Any]:
    root = resources.files("elastowear") / "presets"
    return {p.name[: -len(".toml")]: p for p in root.iterdir() if p.name.endswith(".toml")}


def _sort_key(name: str) -> tuple:
    """fig2 < fig3_v0.5 < fig3_v1.25 < ... (numbers compared as numbers)."""
    return tuple((0, float(t), "") if re.fullmatch(r"\d+(\.\d+)?", t) else (1, 0.0, t)
                 for t in re.split(r"(\d+(?:\.\d+)?)", name) if t)


def names() -> list[str]:
    """All preset names, in a stable human order, the default scene first."""
    return sorted(_files(), key=lambda n: (n != DEFAULT, _sort_key(n)))


def raw(name: str) -> dict[str, Any]:
    """The preset's TOML as a dict (unvalidated). SceneError for an unknown name."""
    files = _files()
    if name not in files:
        raise SceneError(f"preset = {name!r}: unknown; allowed: " + ", ".join(names()))
    return tomllib.loads(files[name].read_text(encoding="utf-8"))


def title(name: str) -> str:
    """The preset's title."""
    return str(raw(name).get("title", ""))


def load(name: str, overrides: Sequence[str | tuple[str, Any]] = ()) -> Scene:
    """The validated preset scene, with ``--set`` overrides applied."""
    return load_scene(raw(name), overrides)


def to_toml(scene: Scene, header: str = "") -> str:
    """A resolved scene as TOML a user can copy, edit and run (round-trips through load_scene)."""
    lines = "".join(f"# {line}\n" for line in header.splitlines())
    return lines + tomli_w.dumps(scene.to_dict())
