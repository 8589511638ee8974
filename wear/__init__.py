"""wear: the fatigue-damage law and the event-driven wear kinetics (physics.md §6) on a depth profile of the
reduced stress. Knows nothing of scenes, files or the command line (those are :mod:`elastowear`)."""

import bem  # noqa: F401  (sets where numba caches compiled kernels, bem._runtime.numba_cache, before wear's own)

#: Default material-grid cells per half-decay depth of the damage driver (``wear.kinetics.WearParameters``
#: and the scene key ``wear.resolution``). Here, not in :mod:`wear.kinetics`, so that reading a scene does
#: not import the compiled kinetics (numba).
DEFAULT_RESOLUTION = 40
