"""Fourier multiplier of a layer on a rigid base on a periodic grid (physics.md §3, §9): for periodic
height maps (physics.md §8)."""

from __future__ import annotations

import numpy as np

from bem.layer.compliance import compliance_factor
from bem.layer.kernel import _check_common
from bem.material.viscoelastic import Material


def layer_periodic_compliance(
    material: Material, velocity: float, h: float, nx: int, ny: int, thickness: float, base: str = "bonded"
) -> np.ndarray:
    """Fourier multiplier of the layer on a periodic ``nx x ny`` grid of spacing ``h`` (length^3/force).

    ``w = ifft2(M * fft2(p))`` is the surface displacement (positive into the body) of the periodic pressure
    whose trigonometric interpolant passes through the samples ``p`` (``[ix, iy]``, x = sliding direction):
    ``M(k) = 2 (1 - nu^2)/(E |k|) F(|k| t, nu) [1 + sum_j kappa_j/(1 - i k_x V lambda_j)]``
    (physics.md §3, §9), ``k`` the DFT wavenumbers (``numpy.fft.fftfreq`` order). The mean (``k = 0``) is
    the uniform pressure on the infinite periodic layer: uniaxial strain,
    ``t (1 + nu)(1 - 2 nu)/(E (1 - nu))`` for both bases (the periodic lateral displacement has zero mean
    strain), times ``c_eff`` (fully relaxed). ``velocity`` ``0`` gives ``c_eff`` everywhere, ``inf`` the
    instantaneous compliance. Complex array of shape ``(nx, ny)``.
    """
    _check_common(material, velocity, h, 0, 0, thickness, base)
    if int(nx) != nx or int(ny) != ny or nx < 1 or ny < 1:
        raise ValueError(f"(nx, ny) = ({nx!r}, {ny!r}): must be positive integers")
    nu = material.nu
    kx = 2.0 * np.pi * np.fft.fftfreq(int(nx), d=h)[:, None]
    ky = 2.0 * np.pi * np.fft.fftfreq(int(ny), d=h)[None, :]
    k = np.hypot(kx, ky)
    with np.errstate(divide="ignore", invalid="ignore"):
        el = 2.0 * (1.0 - nu**2) / (material.E * k) * compliance_factor(k * thickness, nu, base)
    el[0, 0] = thickness * (1.0 + nu) * (1.0 - 2.0 * nu) / (material.E * (1.0 - nu))
    if material.is_elastic or np.isinf(velocity):
        factor: np.ndarray = np.ones_like(kx, dtype=complex)
    elif velocity == 0.0:
        factor = np.full_like(kx, material.c_eff, dtype=complex)
    else:
        factor = material.sliding_factor(kx, velocity)
    return el * factor
