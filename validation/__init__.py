"""validation: the evidence that every stage of elastowear is right, how fast it is, and where it breaks.

* :mod:`validation.checks` -- the :class:`~validation.checks.Check` / :class:`~validation.checks.Figure`
  records (every figure with its tolerance, where the tolerance comes from, and the command that
  reproduces it) and the Richardson error estimates the tolerances are built from.
* :mod:`validation.cases` -- the shared problem definitions and the cached solves they need.
* :mod:`validation.elastic`, :mod:`validation.convergence`, :mod:`validation.viscoelastic`,
  :mod:`validation.multi`, :mod:`validation.merged`, :mod:`validation.wearcheck`,
  :mod:`validation.figures` -- the report sections.
* :mod:`validation.stress_test` -- the numerical stress test over the edges of the parameter space.
* :mod:`validation.report` -- ``elastowear validate``; :mod:`validation.bench` -- ``elastowear bench``;
  :mod:`validation.measure` -- timing, memory and error measurement shared with ``benchmarks/``.

Units: the paper's (r = 1, G_long = 1) unless a function says otherwise; lengths of contact quantities are
reported relative to the Hertz radius ``a`` and stresses relative to the Hertz ``p0`` where stated.
"""
