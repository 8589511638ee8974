"""The application's error classes, by what the command line does with them.

* :class:`SceneError` and its subclasses: bad input (a scene key, a file, an output path); the message
  names the key, the value and what is allowed; exit status 2.
* :class:`NumericalError`: a numerical failure (a solver that does not converge, a non-finite result);
  exit status 1.
"""

from __future__ import annotations


class SceneError(ValueError):
    """Invalid scene or override. The message names the dotted key, the value and what is allowed."""


class OutputError(SceneError):
    """An output path that cannot be used (exit status 2); the message names ``--out`` and the reason."""


class OutputExistsError(SceneError):
    """The output directory exists and is not empty (bad input: exit status 2)."""


class NumericalError(RuntimeError):
    """A numerical failure (non-finite result, solver failure): exit status 1."""
