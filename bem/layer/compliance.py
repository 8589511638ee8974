"""Surface compliance factor of an elastic layer of thickness ``t`` on a rigid base (physics.md §9).

A surface pressure mode ``p^ exp(i k.x)`` on the layer ``0 <= z <= t`` (depth ``z`` into the body,
:mod:`bem.conventions`) displaces the surface by

    ``w^(k) = 2 (1 - nu^2)/(E |k|) F(|k| t, nu) p^(k)``,

the half-space's compliance (physics.md §3) times ``F``; ``F -> 1`` as ``kt -> inf``. With ``x = kt`` and
``kappa = 3 - 4 nu``:

* bonded base (``u = 0`` at ``z = t``):
  ``F = (kappa sinh 2x - 2x)/(kappa cosh 2x + 2x^2 + (1 + kappa^2)/2)``;
* frictionless base (``u_z = 0`` and ``tau_xz = tau_yz = 0`` at ``z = t``):
  ``F = (cosh 2x - 1)/(sinh 2x + 2x)``, independent of ``nu``.

Derivation (both bases). A normal mode is a plane-strain problem in the plane of ``k`` and ``z``. The
Papkovich–Neuber representation ``2G u = 4(1 - nu) psi e_z - grad(z psi + phi)`` with harmonic
``phi = (A e^{-kz} + B e^{kz}) e^{ik.x}/k``, ``psi = (C e^{-kz} + D e^{kz}) e^{ik.x}`` gives, with ``s = kz``,

    ``2G u_z = e^{-s}[(kappa + s) C + A] + e^{s}[(kappa - s) D - B]``,
    ``2G u_xi = -i {e^{-s}[s C + A] + e^{s}[s D + B]}``,
    ``sigma_zz/k = -e^{-s}[(2(1 - nu) + s) C + A] + e^{s}[(2(1 - nu) - s) D - B]``,
    ``tau_xiz/(ik) = e^{-s}[(1 - 2 nu + s) C + A] + e^{s}[(1 - 2 nu - s) D - B]``.

The surface conditions ``sigma_zz = -p^``, ``tau_xiz = 0`` at ``s = 0`` and two base conditions at
``s = x`` (bonded: ``u_z = u_xi = 0``; frictionless: ``u_z = tau_xiz = 0``) fix ``A .. D``; eliminating them
(Cramer's rule) gives ``F = k E u_z(0) / (2 (1 - nu^2) p^)`` above. For the frictionless base the system
decouples into the symmetric part about ``z = t`` (reflection: a layer of ``2t`` loaded on both faces),
so ``nu`` drops out. Limits, with ``x -> 0`` (thin layer):

* bonded, ``nu < 1/2``: ``F ~ 4 (kappa - 1)/(1 + kappa)^2 x = (1 - 2 nu)/(2 (1 - nu)^2) x`` (uniaxial
  strain, ``w = p t (1 + nu)(1 - 2 nu)/(E (1 - nu))``); bonded, ``nu = 1/2``: ``F ~ (2/3) x^3 - (6/5) x^5``
  (``w = -(t^3/(3G)) lap p``, Johnson §5.9);
* frictionless: ``F ~ x/2 - x^5/90`` (``w = (1 - nu^2) p t/E``: lateral expansion is free);

and ``1 - F = O(x^2 e^{-2x})`` as ``x -> inf``. Evaluation: the ``sinh``/``cosh`` forms for ``x <= 1/2``
(with ``sinh u - u`` by its series, so the ``x^3`` law keeps full relative precision), the forms
multiplied by ``2 e^{-2x}`` above (no overflow for any ``x``), and ``F - 1`` directly in the latter form
(no cancellation when ``F -> 1``).
"""

from __future__ import annotations

import numpy as np

#: Base conditions at ``z = t``.
BASES = ("bonded", "frictionless")
#: Below this ``x = kt`` the hyperbolic forms are used, above it the exponentially scaled ones.
_X_SWITCH = 0.5


def check_base(base: str) -> str:
    """Return ``base`` if it is one of :data:`BASES`, else raise ``ValueError`` naming it."""
    if base not in BASES:
        raise ValueError(f"base = {base!r}: must be one of {BASES}")
    return base


def check_nu(nu: float) -> float:
    """Return ``nu`` as float if in ``[0, 1/2]``, else raise ``ValueError`` naming it."""
    if not (np.isfinite(nu) and 0.0 <= nu <= 0.5):
        raise ValueError(f"nu = {nu!r}: must be in [0, 0.5]")
    return float(nu)


def _sinh_minus_identity(u: np.ndarray) -> np.ndarray:
    """``sinh u - u`` for ``0 <= u <= 1`` by its Taylor series (relative error ~1e-16)."""
    u2 = u * u
    acc = np.zeros_like(u)
    for n in range(12, 0, -1):  # u^3/3! (1 + u^2/(4 5) (1 + u^2/(6 7) (...)))
        acc = 1.0 + u2 / ((2 * n + 2) * (2 * n + 3)) * acc
    return u * u2 / 6.0 * acc


def _parts(x: np.ndarray, nu: float, base: str) -> tuple[np.ndarray, np.ndarray]:
    """``(F, F - 1)`` at the finite ``x >= 0`` of a 1-d array."""
    small = x <= _X_SWITCH
    xs = x[small]
    xl = x[~small]
    F = np.empty_like(x)
    Fm1 = np.empty_like(x)
    e = np.exp(-2.0 * xl)
    if base == "bonded":
        kap = 3.0 - 4.0 * nu
        num = 2.0 * xs * (kap - 1.0) + kap * _sinh_minus_identity(2.0 * xs)
        den = kap * np.cosh(2.0 * xs) + 2.0 * xs * xs + 0.5 * (1.0 + kap * kap)
        F[small] = num / den
        Fm1[small] = F[small] - 1.0  # F <= 1/4 here: no cancellation
        # times 2 e^{-2x}: num = kappa (1 - e^2) - 4 x e, den = kappa (1 + e^2) + (4 x^2 + 1 + kappa^2) e
        denl = kap * (1.0 + e * e) + (4.0 * xl * xl + 1.0 + kap * kap) * e
        F[~small] = (kap * (1.0 - e * e) - 4.0 * xl * e) / denl
        Fm1[~small] = -e * ((2.0 * xl + 1.0) ** 2 + kap * kap + 2.0 * kap * e) / denl
    else:
        sh = np.sinh(xs)
        den = np.sinh(2.0 * xs) + 2.0 * xs
        safe = np.where(den > 0.0, den, 1.0)  # x = 0: F = 0
        F[small] = 2.0 * sh * sh / safe
        Fm1[small] = F[small] - 1.0  # F <= 1/4 here: no cancellation
        # times 2 e^{-2x}: num = (1 - e)^2, den = 1 - e^2 + 4 x e
        denl = 1.0 - e * e + 4.0 * xl * e
        F[~small] = (1.0 - e) ** 2 / denl
        Fm1[~small] = -2.0 * e * (1.0 + 2.0 * xl - e) / denl
    return F, Fm1


def _prepare(kt: np.ndarray | float, nu: float, base: str) -> np.ndarray:
    check_base(base)
    check_nu(nu)
    x = np.asarray(kt, dtype=float)
    if np.any(~np.isfinite(x) & ~(x == np.inf)) or np.any(x < 0.0):
        raise ValueError("kt: must be >= 0 (inf allowed), got a negative or NaN entry")
    return x


def compliance_factor(kt: np.ndarray | float, nu: float, base: str = "bonded") -> np.ndarray:
    """Layer compliance factor ``F(kt, nu)`` (dimensionless, in ``[0, 1]``; module docstring).

    Parameters
    ----------
    kt : array_like
        Wavenumber times layer thickness, ``|k| t >= 0`` (dimensionless; ``inf`` gives 1).
    nu : float
        Poisson's ratio in ``[0, 1/2]`` (``1/2`` incompressible).
    base : {"bonded", "frictionless"}
        Condition at the rigid base ``z = t``.

    Returns
    -------
    numpy.ndarray
        ``F``, same shape as ``kt``; ``w^ = 2 (1 - nu^2)/(E |k|) F p^``.
    """
    x = _prepare(kt, nu, base)
    shape = x.shape
    flat = np.atleast_1d(x).ravel()
    F, _ = _parts(np.where(np.isinf(flat), 0.0, flat), nu, base)
    F[np.isinf(flat)] = 1.0
    return F.reshape(shape)


def compliance_factor_minus_one(kt: np.ndarray | float, nu: float, base: str = "bonded") -> np.ndarray:
    """``F(kt, nu) - 1`` without cancellation (``-O((kt)^2 e^{-2 kt})`` for large ``kt``, ``-1`` at 0).

    Same parameters as :func:`compliance_factor`; dimensionless, in ``[-1, 0]``.
    """
    x = _prepare(kt, nu, base)
    shape = x.shape
    flat = np.atleast_1d(x).ravel()
    _, Fm1 = _parts(np.where(np.isinf(flat), 0.0, flat), nu, base)
    Fm1[np.isinf(flat)] = 0.0
    return Fm1.reshape(shape)


def compliance_over_kt(kt: np.ndarray | float, nu: float, base: str = "bonded") -> np.ndarray:
    """``F(kt, nu)/(kt)`` with its finite limit at ``kt = 0`` (dimensionless).

    ``w^ = 2 (1 - nu^2) t/E [F/(kt)] p^``: the layer's compliance is finite at ``k = 0`` (unlike the
    half-space's). The limit is the thin-layer slope: ``(1 - 2 nu)/(2 (1 - nu)^2)`` bonded, ``1/2``
    frictionless. Same parameters as :func:`compliance_factor`.
    """
    x = _prepare(kt, nu, base)
    shape = x.shape
    flat = np.atleast_1d(x).ravel()
    out = np.empty_like(flat)
    zero = flat == 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        out[~zero] = compliance_factor(flat[~zero], nu, base) / flat[~zero]
    out[zero] = thin_slope(nu, base)
    return out.reshape(shape)


def thin_slope(nu: float, base: str = "bonded") -> float:
    """``lim_{x -> 0} F(x, nu)/x`` (dimensionless): ``(1 - 2 nu)/(2 (1 - nu)^2)`` bonded, ``1/2``
    frictionless."""
    check_base(base)
    check_nu(nu)
    if base == "frictionless":
        return 0.5
    return (1.0 - 2.0 * nu) / (2.0 * (1.0 - nu) ** 2)
