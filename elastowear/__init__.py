"""elastowear: the application — scenes and presets, the run pipeline, outputs (files, VTK, plots), the
command line and Dask sweeps. Scene format and Python API: docs/scene-format.md."""
