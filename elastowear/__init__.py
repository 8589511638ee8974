"""elastowear: the application — scenes and presets, the run pipeline, outputs (files, VTK, plots), the
command line and Dask sweeps — and its Python API (docs/scene-format.md "Python API")::

    import elastowear as ew
    ew.presets()
    res = ew.run("single", want=["contact", "stress_profile"])   # in memory; out="DIR" writes files
    res.summary["contact"]["max_pressure"], res.profile["depth"], res.pressure

Units are the scene's (the presets: asperity radius r = 1, long-term shear modulus G_long = 1).

The API names are imported on first use (PEP 562), so that ``import elastowear.cli`` (every command)
imports only the standard library before the command itself needs more (``elastowear sweep`` starts its
worker processes first: :func:`elastowear.sweep.start.prestart`).
"""

from __future__ import annotations

import importlib
import importlib.metadata
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from elastowear.api import Result, load_scene, presets, run
    from elastowear.output.files import NumericalError
    from elastowear.scene import Scene, SceneError

#: Public name -> the module that defines it.
_HOME = {"Result": "elastowear.api", "load_scene": "elastowear.api", "presets": "elastowear.api",
         "run": "elastowear.api", "NumericalError": "elastowear.output.files", "Scene": "elastowear.scene",
         "SceneError": "elastowear.scene"}

__all__ = ["NumericalError", "Result", "Scene", "SceneError", "__version__", "load_scene", "presets", "run"]

try:
    __version__ = importlib.metadata.version("elastowear")
except importlib.metadata.PackageNotFoundError:  # a source tree that is not installed
    __version__ = "0+unknown"


def __getattr__(name: str) -> Any:
    if name not in _HOME:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(_HOME[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
