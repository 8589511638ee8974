"""A height-map operator restricted to a contact set ``S``: the product ``P A P^T z`` and the preconditioner
``M ~ (P A P^T)^-1`` of the non-symmetric solve (:mod:`bem.surface.solver`), on vectors of the set's pixels
(``P`` the restriction; units those of :class:`bem.surface.operator.SurfaceOperator`), in single or double
precision.

One product scatters the set's values into the operator's transform grid (0 elsewhere), multiplies on it
(:meth:`~bem.surface.operator.SurfaceOperator.transform`) and gathers the set's pixels back, each a compiled
pass over precomputed grid indices, where numpy's fancy indexing and a cast would be three, and the
transforms write into buffers kept for the set (:func:`bem._runtime.fft.spectral_multiply`). On a periodic
cell the scattered field is shifted by its mean over the cell, formed in double precision: the mean has no
response (the symbol is 0 at ``k = 0``), and a set close to the full cell then keeps its small remainder in
single precision.

The preconditioner with a creep wake (:mod:`bem.surface.wake`): ``M = P S_d^-1 P^T (P F_d P^T)^-1``, the
wake inverted exactly on the set (its recursion in double precision, reading the set's vector and writing
the transform's input) and the circulant inverse of the elastic-like rest ``S_d = A / F_d``; without one,
the circulant inverse ``P A^-1 P^T``. Its input is cast without the mean shift of the product: the
preconditioner only has to be a fixed operator close to the inverse, and the solve's steps and GMRES
iterations are those of double precision with or without it (tests/bem/test_surface_wake.py).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from bem.surface.operator import SurfaceOperator
from bem.surface.wake import row_offsets


@nb.njit(cache=True, nogil=True)
def _scatter(values: np.ndarray, index: np.ndarray, shift: float, grid: np.ndarray) -> None:
    """``grid = -shift`` everywhere, ``values - shift`` at the flat ``index`` (in ``grid``'s dtype)."""
    for i in range(grid.size):
        grid[i] = -shift
    for k in range(index.size):
        grid[index[k]] = values[k] - shift


@nb.njit(cache=True, nogil=True)
def _gather(field: np.ndarray, index: np.ndarray, shift: float, out: np.ndarray) -> None:
    """``out = field[index] - shift`` (in ``out``'s dtype)."""
    for k in range(index.size):
        out[k] = field[index[k]] - shift


class RestrictedOperator:
    """``op`` restricted to the pixels of ``mask`` (bool, ``op.shape``), in single (``single``: float32 and
    complex64 transforms and multipliers, relative error about 1e-7) or double precision; inputs and
    outputs are float64 vectors of the set's pixels in C order (:attr:`index`)."""

    def __init__(self, op: SurfaceOperator, mask: np.ndarray, single: bool = True) -> None:
        if mask.shape != op.shape:
            raise ValueError(f"mask shape {mask.shape} differs from the operator's {op.shape}")
        self.op = op
        self.mask = np.ascontiguousarray(mask, dtype=np.bool_)
        self.index = np.flatnonzero(self.mask.ravel())
        ny = op.shape[1]
        fx, fy = op.fft_shape
        self._grid_index = (self.index // ny) * fy + self.index % ny
        real = np.float32 if single else np.float64
        self._grid = np.zeros((fx, fy), dtype=real)  # the transforms' input, spectrum and output
        self._spec = np.empty((fx, fy // 2 + 1), dtype=np.complex64 if single else np.complex128)
        self._out = np.empty((fx, fy), dtype=real)
        self._apply = op.multiplier("apply", single)
        self._inverse = op.multiplier("wake-inverse" if op.wake is not None else "inverse", single)
        self._cell = float(op.shape[0] * op.shape[1]) if op.periodic else 0.0
        self._rows = row_offsets(self.mask)

    @property
    def size(self) -> int:
        """Pixels in the set."""
        return int(self.index.size)

    def _mean(self, values: np.ndarray) -> float:
        """The mean over a periodic cell of the field that is ``values`` on the set (0 on a free map)."""
        return float(values.sum()) / self._cell if self._cell else 0.0

    def scatter(self, values: np.ndarray) -> np.ndarray:
        """The map (float64, ``op.shape``) that is ``values`` on the set and 0 elsewhere."""
        full = np.empty(self.op.shape)
        _scatter(values, self.index, 0.0, full.reshape(-1))
        return full

    def apply(self, z: np.ndarray, shift: float = 0.0, out: np.ndarray | None = None) -> np.ndarray:
        """``P A P^T z - shift`` (float64, into ``out`` if given); counted in ``op.products``."""
        _scatter(z, self._grid_index, self._mean(z), self._grid.reshape(-1))
        self.op.products += 1
        w = self.op.transform(self._grid, self._apply, self._spec, self._out)
        out = np.empty(self.size) if out is None else out
        _gather(w.reshape(-1), self._grid_index, shift, out)
        return out

    def inverse(self, r: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """``M r`` (float64, into ``out`` if given): the preconditioner (module docstring); not counted in
        ``op.products``."""
        if self.op.wake is None:
            _scatter(r, self._grid_index, 0.0, self._grid.reshape(-1))
        else:  # the wake's solve reads the set's vector and writes the transform's input
            nx, ny = self.op.shape
            self.op.wake.solve_on_set(r, self.mask, self._rows, self._grid[:nx, :ny])
        w = self.op.transform(self._grid, self._inverse, self._spec, self._out)
        out = np.empty(self.size) if out is None else out
        _gather(w.reshape(-1), self._grid_index, 0.0, out)
        return out
