"""``elastowear summits SCAN|SCENE [--out FILE] [options]``: the asperity scene the summit model uses.

The paper's model replaces a rough surface by spheres. This command reads a height map (a measured or
generated surface, through the same reader and preparation as ``[surface]``), finds its summits
(8-neighbour maxima, radius from the mean curvature there, height from the map; physics.md §8) and writes
the equivalent scene with ``[asperities]`` (``positions``, ``radii``, ``heights``) instead of ``[surface]``,
as TOML, to ``--out`` (written atomically) or standard output.

``SCAN`` is a height-map file, described by ``--length-unit``, ``--pixel-size``, ``--detrend``,
``--missing``, ``--periodic`` (the ``[surface]`` keys of docs/scene-format.md; the rest of the scene is the
schema's defaults, with ``--set`` overrides); ``SCENE`` is a scene TOML with a ``[surface]``, whose
material, sliding and other sections are kept. Exit status 2 with one line naming the key on bad input.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from elastowear.errors import SceneError


def asperity_scene(scene_data: dict[str, Any]) -> dict[str, Any]:
    """The scene ``scene_data`` (with a ``[surface]``) with its summits as ``[asperities]`` (validated)."""
    from elastowear.scene import load_scene

    data = {k: v for k, v in scene_data.items() if k != "mesh"}
    data["surface"] = {**scene_data["surface"], "model": "summits"}
    # validated for the contact (the stages' own limits are checked when the written scene runs)
    want = data.get("output", {}).get("want")
    data["output"] = {**data.get("output", {}), "want": ["contact"]}
    scene = load_scene(data)
    out = scene.to_dict(resolved=True)
    asp = scene.asperities.model_dump(exclude_none=True)
    out["asperities"] = {k: asp[k] for k in ("positions", "radii", "heights")}
    if want is None:
        out["output"].pop("want", None)
    else:
        out["output"]["want"] = want
    out.pop("surface", None)
    return out


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="elastowear summits", description=__doc__.split("\n\n")[1])
    p.add_argument("source", metavar="SCAN|SCENE", help="a height-map file, or a scene TOML with [surface]")
    p.add_argument("--out", metavar="FILE", help="the asperity scene's TOML file (default: standard output)")
    p.add_argument("--length-unit", help="surface.length_unit (m, mm, um, nm)")
    p.add_argument("--pixel-size", type=float, help="surface.pixel_size (scene length per pixel)")
    p.add_argument("--detrend", help="surface.detrend (none, mean, plane, curvature)")
    p.add_argument("--missing", help="surface.missing (refuse, fill, crop)")
    p.add_argument("--periodic", action="store_true", help="surface.periodic = true")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override a scene key (TOML literal); repeatable")
    p.add_argument("--force", action="store_true", help="replace an existing --out file")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``elastowear summits``; returns the exit status."""
    import tomli_w

    from elastowear.output.files import write_text_atomic
    from elastowear.scene import apply_overrides, read_scene_file

    args = _parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    try:
        src = Path(args.source)
        if src.suffix == ".toml":
            data = read_scene_file(src)
            if "surface" not in data:
                raise SceneError(f"summits {args.source!r}: the scene has no [surface]")
        else:
            table: dict[str, Any] = {"file": str(src.resolve()), "periodic": bool(args.periodic)}
            for key in ("length_unit", "pixel_size", "detrend", "missing"):
                if getattr(args, key) is not None:
                    table[key] = getattr(args, key)
            data = {"surface": table}
        data = apply_overrides(data, args.set)
        text = tomli_w.dumps(asperity_scene(data))
        if args.out is None:
            sys.stdout.write(text)
            return 0
        out = Path(args.out)
        if out.exists() and not args.force:
            raise SceneError(f"--out {args.out!r}: exists; allowed: a new file, or --force")
        write_text_atomic(out, text)
    except SceneError as exc:
        print(f"elastowear summits: {exc}", file=sys.stderr)
        return 2
    n = text.count("\n")
    print(f"wrote {args.out} ({n} lines)", file=sys.stderr)
    return 0
