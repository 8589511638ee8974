"""Thin-layer asymptotics of a rigid sphere pressed into a layer of thickness ``t`` on a rigid base
(physics.md §9), from the leading small-``kt`` terms of the compliance factor (:mod:`bem.layer.compliance`),
valid for a contact radius ``a >> t`` (frictionless sphere of radius ``R``, load ``P``, elastic moduli; for
a viscoelastic layer use the long-term moduli at ``V -> 0`` and the instantaneous ones at ``V -> inf``).

* Compressible layer, ``F ~ s kt``: a Winkler foundation, ``w = p/K`` with ``K = E/(2 (1 - nu^2) s t)``;
  bonded ``s = (1 - 2 nu)/(2 (1 - nu)^2)`` (uniaxial strain, ``K = E (1 - nu)/((1 + nu)(1 - 2 nu) t)``),
  frictionless ``s = 1/2`` (``K = E/((1 - nu^2) t)``). Then ``p = K (D - r^2/(2R))_+``, ``D = a^2/(2R)``,
  ``P = pi K a^4/(4R)``, ``p_max = K D``.
* Bonded incompressible layer (``nu = 1/2``), ``F ~ (2/3)(kt)^3``: ``w = -(t^3/(3G)) lap p`` (Johnson,
  *Contact Mechanics*, §5.9). With ``p = 0`` and ``dp/dr = 0`` at ``r = a`` (the free surface outside
  carries no pressure and the squeezed flow is continuous), ``p = 3G (a^2 - r^2)^2/(32 R t^3)``,
  ``D = a^2/(4R)``, ``P = pi G a^6/(32 R t^3)``, ``p_max = 3 G a^4/(32 R t^3)``.

Corrections are of relative order ``t/a`` (edge layers of width ``~t``) and, for a nearly incompressible
bonded layer, the compressible Winkler term competes once ``(t/a)^2 < (3/2) s``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from bem.layer.compliance import check_base, check_nu, thin_slope


@dataclass(frozen=True)
class ThinLayerContact:
    """Asymptotic sphere contact on a thin layer: radius ``a`` (length), approach ``D`` (length), peak
    pressure ``p_max`` (force/length^2) and the law that gave them (``"winkler"`` or ``"incompressible"``)."""

    a: float
    approach: float
    p_max: float
    law: str


def _check(E: float, radius: float, load: float, thickness: float) -> None:
    for name, val in (("E", E), ("radius", radius), ("load", load), ("thickness", thickness)):
        if not (math.isfinite(val) and val > 0.0):
            raise ValueError(f"{name} = {val!r}: must be finite and > 0")


def winkler_modulus(E: float, nu: float, thickness: float, base: str = "bonded") -> float:
    """Foundation modulus ``K = p/w`` (force/length^3) of a thin compressible layer: ``E/(2 (1 - nu^2) s t)``
    with ``s`` the thin-layer slope of ``F`` (:func:`bem.layer.compliance.thin_slope`). Raises
    ``ValueError`` for the bonded incompressible layer (``nu = 1/2``: no Winkler limit)."""
    check_base(base)
    nu = check_nu(nu)
    _check(E, 1.0, 1.0, thickness)
    s = thin_slope(nu, base)
    if s == 0.0:
        raise ValueError(
            "nu = 0.5 with base = 'bonded': incompressible, no Winkler limit (use incompressible_contact)"
        )
    return E / (2.0 * (1.0 - nu**2) * s * thickness)


def winkler_contact(
    E: float, nu: float, radius: float, load: float, thickness: float, base: str = "bonded"
) -> ThinLayerContact:
    """Sphere on a thin compressible layer (Winkler limit, module docstring); SI-consistent units."""
    _check(E, radius, load, thickness)
    K = winkler_modulus(E, nu, thickness, base)
    a = (4.0 * radius * load / (math.pi * K)) ** 0.25
    D = a * a / (2.0 * radius)
    return ThinLayerContact(a=a, approach=D, p_max=K * D, law="winkler")


def incompressible_contact(E: float, radius: float, load: float, thickness: float) -> ThinLayerContact:
    """Sphere on a thin bonded incompressible layer (``nu = 1/2``, ``G = E/3``; Johnson §5.9, module
    docstring); SI-consistent units."""
    _check(E, radius, load, thickness)
    G = E / 3.0
    a = (32.0 * radius * thickness**3 * load / (math.pi * G)) ** (1.0 / 6.0)
    return ThinLayerContact(
        a=a,
        approach=a * a / (4.0 * radius),
        p_max=3.0 * G * a**4 / (32.0 * radius * thickness**3),
        law="incompressible",
    )
