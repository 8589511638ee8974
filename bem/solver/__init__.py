"""Contact solvers: the active-set iteration (dense LU or matrix-free GMRES), Polonsky-Keer, and the
facade :func:`solve_contact`."""

from bem.solver.contact import solve_contact
from bem.solver.solution import AsperityResult, ContactError, ContactModelError, ContactSolution

__all__ = ["AsperityResult", "ContactError", "ContactModelError", "ContactSolution", "solve_contact"]
