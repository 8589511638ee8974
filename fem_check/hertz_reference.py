"""Closed-form Hertz solution, kept inside ``fem_check`` so the FE reference shares no code with ``bem``.

Rigid sphere (radius ``R``) pressed by a force ``P`` into an elastic half-space (``E``, ``nu``).
Johnson, *Contact Mechanics* (1985), §3.4 and §4.2; Huber (1904); Hamilton & Goodman (1966).
Depth ``z >= 0`` into the body, tension positive, any consistent units (stresses in the units of ``E``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar


@dataclass(frozen=True)
class HertzReference:
    """Hertz contact of a rigid sphere: modulus ``E``, Poisson's ratio ``nu``, radius ``R``, load ``P``."""

    E: float
    nu: float
    R: float
    P: float

    @property
    def E_star(self) -> float:
        """Plane-strain modulus ``E/(1 - nu^2)`` (units of E)."""
        return self.E / (1.0 - self.nu**2)

    @property
    def a(self) -> float:
        """Contact radius ``(3 P R / (4 E*))^(1/3)`` (length)."""
        return float((3.0 * self.P * self.R / (4.0 * self.E_star)) ** (1.0 / 3.0))

    @property
    def p0(self) -> float:
        """Maximum pressure ``3 P / (2 pi a^2)`` (stress)."""
        return 3.0 * self.P / (2.0 * np.pi * self.a**2)

    @property
    def approach(self) -> float:
        """Rigid approach ``D = a^2 / R`` (length)."""
        return self.a**2 / self.R

    def pressure(self, r: np.ndarray) -> np.ndarray:
        """Contact pressure ``p0 sqrt(1 - r^2/a^2)`` at radius ``r`` (length), zero outside (stress)."""
        s = 1.0 - (np.asarray(r, dtype=float) / self.a) ** 2
        return self.p0 * np.sqrt(np.clip(s, 0.0, None))

    def surface_displacement(self, r: np.ndarray) -> np.ndarray:
        """Downward surface displacement ``u_z(r, 0)`` under the Hertz pressure (length); Johnson eq. 3.41."""
        r = np.abs(np.asarray(r, dtype=float))
        a, c = self.a, np.pi * self.p0 / (4.0 * self.a * self.E_star)
        inside = c * (2.0 * a**2 - r**2)
        ro = np.maximum(r, a)
        outside = 2.0 * c / np.pi * ((2.0 * a**2 - ro**2) * np.arcsin(a / ro) + a * np.sqrt(ro**2 - a**2))
        return np.where(r <= a, inside, outside)

    def axis_stresses(self, z: np.ndarray) -> dict[str, np.ndarray]:
        """Stresses on the axis ``r = 0`` at depth ``z >= 0`` (length): rr, tt, zz, rz, von_mises (stress)."""
        z = np.asarray(z, dtype=float)
        s = z / self.a
        # (1 - s atan(1/s)) written with arctan2 so z = 0 gives 1 without a division
        sr = -self.p0 * ((1.0 + self.nu) * (1.0 - s * np.arctan2(1.0, s)) - 0.5 / (1.0 + s**2))
        sz = -self.p0 / (1.0 + s**2)
        return {"rr": sr, "tt": sr.copy(), "zz": sz, "rz": np.zeros_like(z), "von_mises": np.abs(sr - sz)}

    def stresses(self, r: np.ndarray, z: np.ndarray) -> dict[str, np.ndarray]:
        """Huber's field at ``(r, z)`` with ``r > 0``, ``z > 0`` (length): keys rr, tt, zz, rz, von_mises.

        Johnson eqs. 3.44-3.45 as written in physics.md §5. The ``a^2/r^2 [1 - (z/sqrt u)^3]`` term loses
        precision near the axis; use :meth:`axis_stresses` there (``r < 1e-3 a``).
        """
        r, z = np.broadcast_arrays(np.asarray(r, dtype=float), np.asarray(z, dtype=float))
        a, nu = self.a, self.nu
        q = r**2 + z**2 - a**2
        u = 0.5 * (q + np.sqrt(q**2 + 4.0 * a**2 * z**2))
        su = np.sqrt(u)
        t = z / su
        at = np.sqrt(u) / a * np.arctan(a / su)
        sr = (
            (1 - 2 * nu) / 3 * a**2 / r**2 * (1 - t**3)
            + t**3 * a**2 * u / (u**2 + a**2 * z**2)
            + t * ((1 - nu) * u / (a**2 + u) + (1 + nu) * at - 2)
        )
        st = -(1 - 2 * nu) / 3 * a**2 / r**2 * (1 - t**3) - t * (
            2 * nu + (1 - nu) * u / (a**2 + u) - (1 + nu) * at
        )
        sz = -(t**3) * a**2 * u / (u**2 + a**2 * z**2)
        srz = -(r * z**2 / (u**2 + a**2 * z**2)) * a**2 * su / (a**2 + u)
        out = {k: self.p0 * v for k, v in {"rr": sr, "tt": st, "zz": sz, "rz": srz}.items()}
        out["von_mises"] = von_mises(out["rr"], out["tt"], out["zz"], out["rz"])
        return out

    def max_von_mises(self) -> tuple[float, float]:
        """Maximum von Mises stress on the axis and its depth: ``(sigma_vm_max (stress), z_max (length))``."""
        res = minimize_scalar(
            lambda s: -float(self.axis_stresses(np.array([s * self.a]))["von_mises"][0]),
            bounds=(0.1, 1.5),
            method="bounded",
            options={"xatol": 1e-10},
        )
        return float(-res.fun), float(res.x * self.a)


def von_mises(srr: np.ndarray, stt: np.ndarray, szz: np.ndarray, srz: np.ndarray) -> np.ndarray:
    """Von Mises (reduced) stress of an axisymmetric stress state (same units as the components)."""
    return np.sqrt(0.5 * ((srr - stt) ** 2 + (stt - szz) ** 2 + (szz - srr) ** 2) + 3.0 * srz**2)
