"""The stress outputs of a contact on a layer: the reduced-stress profile ``sigma~_p(z)`` along a track and
the XZ plane, from the layer's Fourier solution (:func:`bem.layer.stress.layer_stress_on_grid`) on the
contact's lattice, in place of the half-space's Boussinesq sums (:mod:`bem.stress`).

The pressure patches are assembled on their common lattice (cell side ``h``, zero outside the candidate
regions) and zero-padded by :data:`PAD` in each direction (an isolated load: the periodic images sit
``PAD - 1`` boxes away, and a layer's response decays exponentially beyond a few thicknesses). Depths run
from 0 to the base (``z <= t``). The grid resolves depths ``z >~ h`` (the cell transform's aliases are
dropped: an error ~ ``exp(-pi z/h)`` of the pressure) — the same resolution as the contact itself.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from bem.grid import PressurePatch
from bem.layer.stress import layer_stress_on_grid
from bem.stress.derived import von_mises
from bem.stress.evaluate import merge_patches

#: Zero-padding factor of the assembled lattice.
PAD = 4
#: Bytes of one batch of depths (the stress of every grid point, six components).
BATCH_BYTES = 128 * 2**20


def _lattice(patches: Sequence[PressurePatch] | PressurePatch) -> PressurePatch:
    return merge_patches(patches)


def _batches(nz: int, nx: int, ny: int) -> list[slice]:
    per = max(1, int(BATCH_BYTES // (PAD * PAD * nx * ny * 6 * 8 * 2)))
    return [slice(i, min(nz, i + per)) for i in range(0, nz, per)]


def _row(lat: PressurePatch, y: float) -> int:
    """The lattice row nearest to the line ``y`` (clamped to the lattice)."""
    j = int(round((y - lat.y0) / lat.h))
    return int(min(max(j, 0), lat.p.shape[1] - 1))


def layer_track_stress(
    patches: Sequence[PressurePatch] | PressurePatch,
    nu: float,
    depths: np.ndarray,
    y: float,
    thickness: float,
    base: str,
) -> tuple[np.ndarray, np.ndarray]:
    """The stress ``(nx, nz, 6)`` (unit of the pressure) on the lattice columns ``x`` (nx,) (length) of the
    line nearest to ``y`` (length), at ``depths`` (length, ``0 <= z <= thickness``), in the layer of
    ``thickness`` (length) on a ``base`` ("bonded" or "frictionless") rigid base. Returns ``(x, stress)``."""
    lat = _lattice(patches)
    z = np.asarray(depths, dtype=float)
    if np.any(z < 0.0) or np.any(z > thickness * (1.0 + 1e-12)):
        raise ValueError(f"depths: must lie in [0, thickness = {thickness!r}]")
    nx, ny = lat.p.shape
    j = _row(lat, y)
    out = np.empty((nx, z.size, 6))
    for sl in _batches(z.size, nx, ny):
        s = layer_stress_on_grid(
            lat.p, lat.h, np.minimum(z[sl], thickness), thickness, nu, base=base, periodic=False, pad=PAD
        )
        out[:, sl, :] = np.moveaxis(s[:, :, j, :], 0, 1)
    return lat.x0 + lat.h * np.arange(nx), out


def layer_reduced_profile(
    patches: Sequence[PressurePatch] | PressurePatch,
    nu: float,
    depths: np.ndarray,
    y: float,
    thickness: float,
    base: str,
) -> tuple[np.ndarray, np.ndarray]:
    """``max_x sigma_p`` (nz,) (unit of the pressure) along the track ``y`` and its ``x`` (nz,) (length), at
    ``depths`` in the layer (:func:`layer_track_stress`)."""
    x, s = layer_track_stress(patches, nu, depths, y, thickness, base)
    vm = von_mises(s)  # (nx, nz)
    i = np.argmax(vm, axis=0)
    return vm[i, np.arange(vm.shape[1])], x[i]
