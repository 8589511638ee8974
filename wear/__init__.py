"""wear: scenes, the ``elastowear`` command line, the run pipeline and its outputs, and the fatigue damage
and wear kinetics (physics.md §6). Scene format: docs/scene-format.md."""
