"""elastowear: the application — scenes and presets, the run pipeline, outputs (files, VTK, plots), the
command line and Dask sweeps — and its Python API (docs/scene-format.md "Python API")::

    import elastowear as ew
    ew.presets()
    res = ew.run("single", want=["contact", "stress_profile"])   # in memory; out="DIR" writes files
    res.summary["contact"]["max_pressure"], res.profile["depth"], res.pressure

Units are the scene's (the presets: asperity radius r = 1, long-term shear modulus G_long = 1).
"""

from elastowear.api import Result, load_scene, presets, run
from elastowear.output import NumericalError
from elastowear.scene import Scene, SceneError

__all__ = ["NumericalError", "Result", "Scene", "SceneError", "load_scene", "presets", "run"]
