"""Closed forms: a rigid sphere on an elastic layer (thickness ``t``) on a bonded or frictionless rigid base.

Kept inside ``fem_check`` so the FE reference shares no code with ``bem``. Any consistent units: lengths
(``R``, ``t``, ``a``, approach), force ``P``, stresses and moduli (``E``, pressures) in the same unit.

**Surface compliance.** A pressure ``p cos(kx)`` on the free surface of a layer deflects it by
``w = 2 (1 - nu^2) p F(kt) / (E k)``; ``F = 1`` is the half-space. Solving the plane-strain Navier equations
``(lambda + mu) grad div u + mu lap u = 0`` with ``u_x = U(z) sin kx``, ``u_z = W(z) cos kx``
(``U, W`` combinations of ``exp(+-kz)`` and ``z exp(+-kz)``), top ``sigma_zz = -p``, ``sigma_xz = 0`` and
``s = kt``, ``kappa = 3 - 4 nu``:

* bonded base (``U = W = 0`` at ``z = t``):
  ``F_b = (kappa sinh 2s - 2s) / (kappa cosh 2s + 2 s^2 + (1 + kappa^2)/2)``;
* frictionless base (``W = 0``, ``sigma_xz = 0`` at ``z = t``): ``F_f = (cosh 2s - 1) / (sinh 2s + 2s)``,
  independent of ``nu``.

Both tend to 1 as ``s -> inf``. Axisymmetric loads use the same factor with the Hankel transform of order 0.

**Thin layers** (``t << a``), from the small-``s`` limits and checked by the lubrication argument:

* ``F_b ~ s (1 - 2 nu) / (2 (1 - nu)^2)``, i.e. ``w = t p / M`` with the constrained (oedometric) modulus
  ``M = E (1 - nu) / ((1 + nu)(1 - 2 nu))``: a Winkler foundation of stiffness ``k = M / t`` (lateral strain
  suppressed by the bond). Valid for ``a / t >> sqrt(M / G)``, so it fails as ``nu -> 1/2``.
* ``F_f ~ s / 2``, i.e. ``w = (1 - nu^2) t p / E``: Winkler with ``k = E / ((1 - nu^2) t)``. Directly: the
  layer slides freely on both faces, the in-plane stresses of a plane-stress sheet with the Poisson
  eigenstrain ``nu p / E`` satisfy ``sigma_rr + sigma_tt = -nu p`` locally, so
  ``e_zz = -(p + nu (sigma_rr + sigma_tt)) / E = -(1 - nu^2) p / E``.
* Bonded and incompressible (``kappa = 1``): ``F_b ~ 2 s^3 / 3``, i.e. ``k^2 t^3 w_hat = 3 G p_hat``, which
  is the lubrication (Reynolds-type) equation ``lap p = -3 G w / t^3``: with depth ``z`` from the top, the
  radial displacement is parabolic, ``G d^2u/dz^2 = dp/dr``, ``u(t) = 0`` (bond), ``du/dz(0) = 0`` (no
  shear on top), so ``u = (z^2 - t^2) p' / (2G)``; the volume squeezed sideways balances the indentation,
  ``div int_0^t u dz = w``, giving ``-(t^3 / 3G) lap p = w``.

**Contact of a paraboloid ``r^2/(2R)`` at approach ``D``** (``w = D - r^2/(2R)`` inside ``r < a``):

* Winkler ``p = k w``: ``p = 0`` at the edge gives ``a^2 = 2 R D``; ``p0 = k D``; ``P = pi k a^4 / (4R)``.
* Incompressible bonded: ``(1/r)(r p')' = -(3G/t^3)(D - r^2/(2R))`` with ``p(a) = 0`` and ``p'(a) = 0`` (no
  flux jump: outside the contact the surface carries no load, so ``p = 0`` there) gives ``D = a^2/(4R)``,
  ``p = p0 (1 - r^2/a^2)^2``, ``p0 = 3 G a^4 / (32 R t^3)`` and ``P = pi a^2 p0 / 3 = pi G a^6 / (32 R t^3)``
  (Johnson, *Contact Mechanics* 1985, §5.9; Jaffar, Int. J. Mech. Sci. 31 (1989) 229).

The leading corrections are relative ``O(t / a)`` (the contact edge, where the thin-layer pressure has the
wrong shape over a width of order ``t``) and ``O((t/a)^2)`` (the next term of ``F``).

**Thick layers** (``t >> a``): the layer adds to the half-space surface displacement
``dw(r) = int_0^inf k J0(kr) (2(1-nu^2)/(E k)) (F(kt) - 1) p_hat(k) dk`` (``p_hat`` the order-0 Hankel
transform of the pressure, ``-> P/(2 pi)`` for ``k a << 1``, where ``F - 1`` lives for ``t >> a``). With
``J0(kr) = 1 - (kr)^2/4 + ...``: ``dw = (1-nu^2) P / (pi E) [I0 / t - I2 r^2 / (4 t^3)]``,
``I_n = int_0^inf (F(s) - 1) s^n ds < 0``. The constant shifts the approach; the ``r^2`` term adds to the
indenter's curvature, ``1/R_eff = (1 + delta)/R`` with ``delta = -(1-nu^2) P R I2 / (2 pi E t^3)``
``= -(2/(3 pi)) I2 (a_H/t)^3``, so Hertz with ``R_eff`` gives ``a = a_H (1 + delta)^(-1/3)``,
``p0 = p0_H (1 + delta)^(2/3)``, ``D = D_H (1 + delta)^(1/3) + (1-nu^2) P I0 / (pi E t)``. Relative errors
``O((a/t)^2)`` of the shifts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import quad

BASES = ("bonded", "frictionless")


def _check_base(base: str) -> None:
    if base not in BASES:
        raise ValueError(f"base must be one of {BASES}, got {base!r}")


def _check_positive(**values: float) -> None:
    for name, value in values.items():
        if not (value > 0 and np.isfinite(value)):
            raise ValueError(f"{name} must be positive and finite, got {value}")


def compliance_factor(s: np.ndarray | float, nu: float, base: str) -> np.ndarray:
    """Layer-to-half-space surface compliance ratio ``F(s)`` at ``s = k t`` (dimensionless, wavenumber
    ``k`` in 1/length times thickness ``t``); ``nu`` in [0, 0.5]; ``base`` "bonded" or "frictionless".

    Written with ``exp(-2s)`` so large ``s`` does not overflow (``F -> 1``).
    """
    _check_base(base)
    if not (0.0 <= nu <= 0.5):
        raise ValueError(f"nu must be in [0, 0.5], got {nu}")
    s = np.asarray(s, dtype=float)
    if np.any(s < 0.0):
        raise ValueError("s = k t must be >= 0")
    e = np.exp(-2.0 * s)  # cosh 2s = (1 + e^2)/(2e), sinh 2s = (1 - e^2)/(2e)
    one_minus_e = -np.expm1(-2.0 * s)
    if base == "frictionless":
        # (1 - e)^2 / ((1 - e)(1 + e) + 4 s e), divided by (1 - e) so that s = 0 gives 0
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = np.where(s > 0.0, 4.0 * s * e / one_minus_e, 2.0)
        return one_minus_e / (1.0 + e + ratio)
    kappa = 3.0 - 4.0 * nu
    num = kappa * one_minus_e * (1.0 + e) - 4.0 * s * e
    den = kappa * (1.0 + e**2) + (4.0 * s**2 + 1.0 + kappa**2) * e
    return num / den


def compliance_moment(nu: float, base: str, n: int) -> float:
    """``I_n = int_0^inf (F(s) - 1) s^n ds`` (dimensionless, negative) of :func:`compliance_factor`."""
    value, _ = quad(lambda s: (float(compliance_factor(s, nu, base)) - 1.0) * s**n, 0.0, np.inf, epsabs=1e-13)
    return float(value)


def thick_layer_approach_shift(E: float, nu: float, load: float, thickness: float, base: str) -> float:
    """Leading change of the rigid approach of a layer against the half-space, ``(1-nu^2) P I0/(pi E t)``
    (length; negative: the layer is stiffer), for ``t >> a``. ``E`` stress, ``load`` force, ``thickness``
    length."""
    _check_positive(E=E, load=load, thickness=thickness)
    return (1.0 - nu**2) * load * compliance_moment(nu, base, 0) / (np.pi * E * thickness)


@dataclass(frozen=True)
class ThickLayerContact:
    """Thick-layer contact: Hertz with the layer's curvature correction. ``a`` (length), ``p0`` (stress),
    ``approach`` (length, from the base), ``delta`` the relative curvature change (-)."""

    a: float
    p0: float
    approach: float
    delta: float


def thick_layer_contact(
    E: float, nu: float, radius: float, load: float, thickness: float, base: str
) -> ThickLayerContact:
    """Paraboloid (``radius``, length) pressed by ``load`` (force) into a layer of ``thickness`` (length)
    much larger than the contact radius; ``E`` stress. See the module notes for the expansion."""
    _check_positive(E=E, radius=radius, load=load, thickness=thickness)
    delta = -(1.0 - nu**2) * load * radius * compliance_moment(nu, base, 2) / (2.0 * np.pi * E * thickness**3)
    E_star = E / (1.0 - nu**2)
    a_h = (3.0 * load * radius / (4.0 * E_star)) ** (1.0 / 3.0)
    p0_h = 3.0 * load / (2.0 * np.pi * a_h**2)
    D = a_h**2 / radius * (1.0 + delta) ** (1.0 / 3.0) + thick_layer_approach_shift(
        E, nu, load, thickness, base
    )
    return ThickLayerContact(
        a=float(a_h * (1.0 + delta) ** (-1.0 / 3.0)),
        p0=float(p0_h * (1.0 + delta) ** (2.0 / 3.0)),
        approach=float(D),
        delta=float(delta),
    )


@dataclass(frozen=True)
class ThinLayerContact:
    """Thin-layer contact of a rigid paraboloid: ``p(r) = p0 (1 - r^2/a^2)^exponent`` for ``r < a``.

    ``a`` contact radius (length), ``p0`` peak pressure (stress), ``approach`` rigid approach (length),
    ``exponent`` 1 (Winkler) or 2 (incompressible bonded), ``load`` the force (force).
    """

    a: float
    p0: float
    approach: float
    exponent: int
    load: float

    def pressure(self, r: np.ndarray) -> np.ndarray:
        """Contact pressure at radius ``r`` (length), zero outside the contact (stress)."""
        s = 1.0 - (np.asarray(r, dtype=float) / self.a) ** 2
        return self.p0 * np.clip(s, 0.0, None) ** self.exponent


def winkler_stiffness(E: float, nu: float, thickness: float, base: str) -> float:
    """Foundation modulus ``k = p / w`` (stress per length) of a thin layer: ``M / t`` bonded (lateral
    strain suppressed), ``E / ((1 - nu^2) t)`` frictionless. ``nu = 1/2`` bonded has no Winkler limit."""
    _check_base(base)
    _check_positive(E=E, thickness=thickness)
    if base == "frictionless":
        return E / ((1.0 - nu**2) * thickness)
    if not (0.0 <= nu < 0.5):
        raise ValueError(f"a bonded Winkler layer needs nu in [0, 0.5), got {nu}")
    return E * (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu) * thickness)


def winkler_contact(
    E: float, nu: float, radius: float, load: float, thickness: float, base: str
) -> ThinLayerContact:
    """Paraboloid (``radius``, length) pressed by ``load`` (force) into a thin compressible layer of
    ``thickness`` (length), modulus ``E`` (stress): ``a = (4 R P / (pi k))^(1/4)``, ``D = a^2 / (2R)``,
    ``p0 = k D``."""
    _check_positive(radius=radius, load=load)
    k = winkler_stiffness(E, nu, thickness, base)
    a = (4.0 * radius * load / (np.pi * k)) ** 0.25
    D = a**2 / (2.0 * radius)
    return ThinLayerContact(a=float(a), p0=float(k * D), approach=float(D), exponent=1, load=load)


def incompressible_bonded_contact(E: float, radius: float, load: float, thickness: float) -> ThinLayerContact:
    """Paraboloid (``radius``, length) pressed by ``load`` (force) into a thin bonded incompressible layer
    (``E = 3G``, stress) of ``thickness`` (length): ``a = (32 R t^3 P / (pi G))^(1/6)``, ``D = a^2/(4R)``,
    ``p0 = 3 G a^4 / (32 R t^3)``."""
    _check_positive(E=E, radius=radius, load=load, thickness=thickness)
    G = E / 3.0
    a = (32.0 * radius * thickness**3 * load / (np.pi * G)) ** (1.0 / 6.0)
    p0 = 3.0 * G * a**4 / (32.0 * radius * thickness**3)
    return ThinLayerContact(
        a=float(a), p0=float(p0), approach=float(a**2 / (4.0 * radius)), exponent=2, load=load
    )


__all__ = [
    "BASES",
    "ThickLayerContact",
    "ThinLayerContact",
    "compliance_factor",
    "compliance_moment",
    "incompressible_bonded_contact",
    "thick_layer_approach_shift",
    "thick_layer_contact",
    "winkler_contact",
    "winkler_stiffness",
]
