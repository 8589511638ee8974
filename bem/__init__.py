"""bem: boundary-element solver for rigid spherical asperities sliding over a viscoelastic half-space.

Frame, units and sign conventions are stated once, in :mod:`bem.conventions`.
"""

from bem import numba_cache as _numba_cache

_numba_cache.configure()
