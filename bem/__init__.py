"""bem: boundary-element solver for rigid spherical asperities sliding over a viscoelastic half-space.

Frame, units and sign conventions are stated once, in :mod:`bem.conventions`. The public entry point is
:func:`bem.solve_contact` (:mod:`bem.solver.contact`); the packages: ``material`` (creep and relaxation
series, fits, time-temperature shifts), ``plan`` (asperity systems and candidate regions), ``operator``
(influence coefficients and the fast surface-displacement operators), ``solver`` (active-set, GMRES,
preconditioners, Polonsky-Keer), ``stress`` (subsurface stresses), ``reference`` (Hertz closed forms),
``_runtime`` (numba cache, threads).

The public names are imported on first use (PEP 562), so that ``import bem`` stays cheap.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from bem._runtime import numba_cache as _numba_cache

_numba_cache.configure()

if TYPE_CHECKING:
    from bem.material.viscoelastic import CreepTerm, Material
    from bem.solver import ContactError, ContactModelError, ContactSolution, solve_contact

#: Public name -> the module that defines it.
_HOME = {"solve_contact": "bem.solver.contact", "ContactSolution": "bem.solver.solution",
         "ContactError": "bem.solver.solution", "ContactModelError": "bem.solver.solution",
         "Material": "bem.material.viscoelastic", "CreepTerm": "bem.material.viscoelastic"}

__all__ = ["ContactError", "ContactModelError", "ContactSolution", "CreepTerm", "Material", "solve_contact"]


def __getattr__(name: str) -> Any:
    if name not in _HOME:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(_HOME[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
