"""wear: the fatigue-damage law and the event-driven wear kinetics (physics.md §6) on a depth profile of the
reduced stress. Knows nothing of scenes, files or the command line (those are :mod:`elastowear`)."""
