"""Compile the kernels of a run's later stages in a second process while this one solves the contact.

With an empty numba cache (a new machine, container or CI run, a new version of the package) the first
run compiles every kernel it calls, one after the other: the contact kernels, then the stress kernels
(the larger part: about 5 s of the default scene's 9 s), then the wear kernel. Numba compiles under one
lock per process, so a thread cannot overlap them; a second process can, on the core that the contact
stage leaves idle while it compiles.

:class:`Precompiler` starts ``python -m elastowear.runtime.precompile STAGE ...``: ``elastowear run`` at its
very start (before the scene is read), :func:`elastowear.run` and :func:`elastowear.pipeline.compute`
with ``precompile=True`` before the contact stage. It is offered the stages it prepares that the run may
need (:func:`offered_stages`; none in a process that has already loaded their kernels). The child reads
numba's cache (the same one: ``NUMBA_CACHE_DIR``, or the directory :mod:`bem._runtime.numba_cache` chooses; it
inherits the environment) and prepares the cold ones (:func:`cold_stages`), in :data:`CHILD_ORDER`: the
stress profile first, then the wear kinetics, then the XZ plane's variants. It computes each on a tiny
synthetic input, which compiles and caches the kernels the stage calls (their types do not depend on the
sizes), and prints the stage's name when it is done (at once for a stage that is cached already). Before
the stress profile and the wear stage, :meth:`Precompiler.wait` blocks until the child has printed the
stage, has exited, or :data:`WAIT_LIMIT` has passed: the stage then loads its kernels from the cache
instead of compiling them.

It is an optimisation only: a child that fails or is slow costs nothing but the wait, and the stage then
compiles what it needs itself, as without it. The child is stopped when the stages are done. With a warm
cache it only reads the cache and exits (0.5-0.7 s of CPU on the other core while this process imports;
the warm run's wall time is unchanged within the noise). It is not started on a single CPU, where it
cannot overlap anything, nor with ``ELASTOWEAR_PRECOMPILE=0``. The CPU time of a cold run is unchanged;
its wall time drops by the part of the stress compilation that overlaps the contact stage
(``benchmarks/bench_startup.py``).
"""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
import threading
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING

from elastowear.runtime.forked import usable_cpus

if TYPE_CHECKING:  # for the annotations only: the module imports bem lazily (see above)
    from bem.grid import PressurePatch

#: Environment variable: "0" disables the child process.
ENV = "ELASTOWEAR_PRECOMPILE"
#: The stages the child prepares, in the order it prepares them (the order the run waits for them: the
#: stress profile, the largest, first; the XZ plane, which a run does not wait for, last).
CHILD_ORDER = ("stress_profile", "wear", "stress_xz")
#: Stages a run waits for, with the kernels whose cache entries tell whether the stage is cold
#: (``(module, function)``). The XZ plane is prepared when the child runs anyway, but not waited for (it
#: loads what the child has cached by then and compiles the rest itself): its kernels depend on the plane's
#: window, and the stress profile's are mostly the same.
PROBES = {
    "stress_profile": (("bem.stress.line_engine", "_line_kernels_sym"),
                       ("bem.stress.line_engine", "_direct_rows"),
                       ("bem.stress.line_engine", "_row_sum_sym_blocks")),
    "wear": (("wear.kinetics", "_front_events"),),
}
#: Longest wait for one stage (s); then the stage compiles what it needs itself.
WAIT_LIMIT = 120.0
#: Threads of the child's numerical libraries: its tiny problems need none, and the run needs the cores.
CHILD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
             "NUMBA_NUM_THREADS": "1", ENV: "0"}


def enabled() -> bool:
    """Whether the child may run: :data:`ENV` is not "0" and this process may use at least two CPUs (on
    one, the child cannot overlap anything and only delays the run)."""
    return os.environ.get(ENV, "1") != "0" and usable_cpus() >= 2


def _cached(module: str, name: str) -> bool:
    """Whether numba's cache holds a compiled version of ``module.name`` for its current source. Reads
    numba's cache index (numba internals: on any error the kernel counts as cached, i.e. not compiled)."""
    try:
        disp = getattr(importlib.import_module(module), name)
        return bool(disp._cache._cache_file._load_index())
    except Exception:
        return True


def _loaded(module: str, name: str) -> bool:
    """Whether this process has already loaded or compiled ``module.name`` (then the cache is warm); does
    not import anything."""
    disp = getattr(sys.modules.get(module), name, None)
    return disp is not None and bool(getattr(disp, "overloads", None))


def offered_stages(stages: Iterable[str]) -> list[str]:
    """The stages of a run of ``stages`` to hand to the child, in :data:`CHILD_ORDER`: none if this process
    has already loaded the kernels of each stage of :data:`PROBES` that the run has (a second run in one
    process), else those among ``stages`` that the child prepares. Decided without importing anything: the
    child itself reads the cache (:func:`cold_stages`)."""
    wanted = set(stages)
    if all(_loaded(m, f) for s in PROBES if s in wanted for m, f in PROBES[s]):
        return []
    return [s for s in CHILD_ORDER if s in wanted]


def cold_stages(stages: Iterable[str]) -> list[str]:
    """What the child prepares of the offered ``stages``, in :data:`CHILD_ORDER`: nothing if the kernels of
    every stage of :data:`PROBES` among them are cached; else those stages and the XZ plane if offered."""
    offered = set(stages)
    cold = [s for s in PROBES if s in offered and not all(_cached(m, f) for m, f in PROBES[s])]
    if not cold:
        return []
    return [s for s in CHILD_ORDER if s in cold or (s == "stress_xz" and s in offered)]


class Precompiler:
    """The child process for the offered ``stages`` (:func:`offered_stages`; none, and no process, if the
    list is empty or :func:`enabled` is false). A context manager: the child is stopped on exit."""

    def __init__(self, stages: Sequence[str]) -> None:
        self.stages = list(stages)
        self.proc: subprocess.Popen | None = None
        self._ready = {s: threading.Event() for s in self.stages}
        if not self.stages or not enabled():
            return
        env = dict(os.environ, **CHILD_ENV)
        try:
            # -P: not the working directory first on sys.path (the child imports the installed package)
            self.proc = subprocess.Popen(
                [sys.executable, "-P", "-m", "elastowear.runtime.precompile", *self.stages],
                stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, env=env,
                text=True)
        except OSError:
            self.proc = None
            return
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc is not None and self.proc.stdout is not None
        for line in self.proc.stdout:
            ev = self._ready.get(line.strip())
            if ev is not None:
                ev.set()
        for ev in self._ready.values():  # the child has exited: nothing more to wait for
            ev.set()

    def wait(self, stage: str) -> bool:
        """Block until the child has compiled ``stage`` (if it prepares it and the stage is in
        :data:`PROBES`), has exited, or :data:`WAIT_LIMIT` has passed. Returns whether it waited."""
        if self.proc is None or stage not in self._ready or stage not in PROBES:
            return False
        self._ready[stage].wait(WAIT_LIMIT)
        return True

    def close(self) -> None:
        """Stop the child if it still runs (its cache writes are atomic: an interrupted one is lost, not
        corrupt). Idempotent."""
        if self.proc is None:
            return
        if self.proc.poll() is None:
            self.proc.terminate()
        try:
            self.proc.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        if self.proc.stdout is not None:
            self.proc.stdout.close()

    def __enter__(self) -> Precompiler:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# -- the child: each stage on a tiny input (numpy imported here: the parent starts the child before it
# imports anything but the standard library) ------------------------------------------------------------
#: Poisson's ratio of the tiny inputs (any value in range: the kernels' types do not depend on it).
_NU = 0.4


def _tiny_patch() -> PressurePatch:
    """A 7 x 6 patch of a smooth pressure, skewed in x so that the profile's maximum falls between columns
    (the refinement by direct summation runs) and not symmetric in y (all six components)."""
    import numpy as np

    from bem.grid import PressurePatch

    x = np.linspace(-1.0, 1.0, 7)[:, None]
    y = np.linspace(-1.0, 1.0, 6)[None, :]
    p = np.clip(1.0 - x**2 - y**2, 0.0, None) * (1.0 + 0.3 * x + 0.1 * y)
    return PressurePatch(x0=-0.3, y0=-0.25, h=0.1, p=p)


def _stress_profile() -> None:
    import numpy as np

    from bem.stress import reduced_stress_profile

    reduced_stress_profile(_tiny_patch(), _NU, np.linspace(0.0, 0.5, 6), y=0.0)


def _stress_xz() -> None:
    import numpy as np

    from bem.stress import stress_on_xz_plane

    patch = _tiny_patch()
    z = np.linspace(0.0, 0.5, 4)
    cols = patch.x0 + patch.h * np.arange(patch.p.shape[0])
    for x in (cols, cols[1:], cols + 0.5 * patch.h):  # the box (FFT), a window of it (FFT), off-lattice
        stress_on_xz_plane(patch, _NU, x, z, y=0.0)


def _wear() -> None:
    import numpy as np

    from wear.kinetics import WearParameters, run_kinetics

    depth = np.linspace(0.0, 2.0, 21)
    run_kinetics(depth, 0.1 * np.exp(-depth), WearParameters(path=10.0))  # past the first failure


_CHILD_WORK = {"stress_profile": _stress_profile, "stress_xz": _stress_xz, "wear": _wear}


def main(argv: Sequence[str]) -> int:
    """The child: prepare the cold stages (:func:`cold_stages`) of the offered ``argv``, in
    :data:`CHILD_ORDER`, printing each one's name when its kernels are in the cache (at once for those
    that are cached already)."""
    cold = cold_stages(argv)
    for stage in (s for s in CHILD_ORDER if s in argv):
        if stage in cold:
            _CHILD_WORK[stage]()
        print(stage, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
