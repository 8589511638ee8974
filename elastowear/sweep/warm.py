"""Warm-up of the local sweep workers, once, in their fork server.

The fork server (:func:`elastowear.sweep.start.start_worker_server`) imports this module first
(multiprocessing's ``set_forkserver_preload``), with :data:`WARM_ENV` set in its environment; every
worker it forks then starts its first case with nothing left to load. :func:`warm_up` (only there;
importing the module elsewhere does nothing):

* imports what a case needs (:data:`MODULES`);
* computes one small case in memory (:data:`WARM_SCENE` on :data:`WARM_CELLS` cells: contact, stress
  profile and wear), which loads every compiled kernel that a case of a single- or few-asperity scene
  calls from numba's cache, or compiles and caches it (with an empty cache: once, instead of once per
  worker at the same time). Without it each worker's first case paid about 0.65 s of CPU for this.

A kernel the warm-up case does not call (e.g. the far field of dense asperity fields) is loaded by the
worker that needs it. The server must hold no thread when it forks, so the case runs with
one kernel thread (no pool) and one BLAS thread (:data:`elastowear.sweep.start.WORKER_ENV`). SIGINT is
ignored from the start (the server ignores it afterwards anyway): Ctrl-C during the warm-up is the
command's to handle. A failing warm-up is not an error (the workers then load what they need).

Afterwards every object is moved to the garbage collector's permanent generation (:func:`gc.freeze`, as
the Python documentation advises before forking without exec): the workers' collections then skip the
inherited modules (no copy-on-write of their pages from updating GC counts), and the server's own exit at
the end of the sweep skips collecting them (measured 0.29 s -> 0.035 s for this process; the command's
output pipes stay open until the server has exited).
"""

from __future__ import annotations

import gc
import importlib
import os
import signal

#: Set to "1" in the fork server's environment: importing this module then warms the process.
WARM_ENV = "ELASTOWEAR_SWEEP_WARM_UP"
#: Modules every case imports (lazily, in :mod:`elastowear.pipeline`): imported by the fork server, or
#: by :func:`elastowear.sweep.run.dask_runner` before the task threads of an in-process cluster start (so that
#: concurrent first cases do not queue on the import lock).
SOLVER_MODULES = ("bem.solver.contact", "bem.stress", "wear.kinetics")
#: Imported by :func:`warm_up`: what a case and a Dask worker need.
MODULES = ("distributed", "elastowear.pipeline", "elastowear.sweep.run", *SOLVER_MODULES)
#: The warm-up case: a preset whose small run calls every kernel of the Fig. 6 example's cases
#: (viscoelastic contact, its preconditioner, stress profile, wear kinetics).
WARM_SCENE = "single_viscoelastic"
#: Contact cells of the warm-up case (the kernels' types do not depend on the size).
WARM_CELLS = 8


def warm_up() -> None:
    """Import :data:`MODULES` and compute the warm-up case in this process (nothing is written)."""
    for module in MODULES:
        importlib.import_module(module)
    from bem._runtime import parallel
    from elastowear.api import load_scene
    from elastowear.pipeline import compute

    scene = load_scene(WARM_SCENE, set={"mesh.cells": WARM_CELLS,
                                        "output.want": ["contact", "stress_profile", "wear"]})
    # no thread may outlive the warm-up: one kernel thread (no pool), no tqdm monitor thread (tqdm starts
    # one even for a disabled bar)
    from tqdm import tqdm

    threads, interval = parallel.set_threads(1), tqdm.monitor_interval
    tqdm.monitor_interval = 0
    try:
        compute(scene, progress=False)
    finally:
        parallel.set_threads(threads)
        tqdm.monitor_interval = interval


if os.environ.get(WARM_ENV) == "1":
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        warm_up()
    except Exception:  # an optimisation only: each worker then loads what it needs on its first case
        pass
    gc.freeze()
