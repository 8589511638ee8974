"""wear: the fatigue-damage law and the event-driven wear kinetics (physics.md §6) on a depth profile of the
reduced stress. Knows nothing of scenes, files or the command line (those are :mod:`elastowear`)."""

import bem  # noqa: F401  (sets where numba caches compiled kernels, bem.numba_cache, before wear's own)
