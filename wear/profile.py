"""The reduced-stress profile ``sigma_tilde(zeta)`` that drives the damage (physics.md §6).

``sigma_tilde = max_x sigma_p(x, 0, zeta) / E_long`` (dimensionless) is given at depths ``zeta_k``
(length, measured below the *current* surface; the surface stays flat after wear, so the same profile
applies below every new surface). Between and beyond the given depths it is extended as follows:

* ``zeta_0 <= zeta <= zeta_K``: linear interpolation between the given depths;
* ``0 <= zeta < zeta_0`` (if the first depth is below the surface): held at ``sigma_0``;
* ``zeta > zeta_K``: the far-field decay of a finite group of loads, ``sigma_K (zeta_K / zeta)^2``.

Integrals of ``sigma_tilde^m`` are evaluated in closed form on this extension (exact for it, no
quadrature error), so grid-convergence studies measure only the sampling of the profile and the
material grid of the kinetics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _check_exponent(m: float) -> float:
    m = float(m)
    if not (np.isfinite(m) and m > 0.0):
        raise ValueError(f"m = {m!r}: must be finite and > 0")
    return m


@dataclass(frozen=True)
class DepthProfile:
    """Validated ``sigma_tilde(zeta)`` samples with the extension rules of the module docstring.

    ``depth``: strictly increasing depths ``zeta_k >= 0`` (length), at least two of them, the last > 0.
    ``sigma``: ``sigma_tilde(zeta_k) >= 0`` (dimensionless, reduced stress / E_long), maximum > 0.
    """

    depth: np.ndarray
    sigma: np.ndarray

    def __post_init__(self) -> None:
        depth = np.array(self.depth, dtype=float)
        sigma = np.array(self.sigma, dtype=float)
        if depth.ndim != 1 or depth.size < 2:
            raise ValueError(f"depth: shape {depth.shape}: must be 1-D with at least 2 depths")
        if sigma.shape != depth.shape:
            raise ValueError(f"sigma_tilde: shape {sigma.shape}: must match depth shape {depth.shape}")
        if not np.all(np.isfinite(depth)) or depth[0] < 0.0:
            raise ValueError(f"depth: first value {float(depth[0])!r}: depths must be finite and >= 0")
        if np.any(np.diff(depth) <= 0.0):
            k = int(np.argmax(np.diff(depth) <= 0.0))
            raise ValueError(
                f"depth: {float(depth[k + 1])!r} after {float(depth[k])!r} at index {k + 1}: "
                "must be strictly increasing"
            )
        if not np.all(np.isfinite(sigma)) or np.any(sigma < 0.0):
            k = int(np.argmax(~np.isfinite(sigma) | (sigma < 0.0)))
            raise ValueError(f"sigma_tilde: {float(sigma[k])!r} at index {k}: must be finite and >= 0")
        if not sigma.max() > 0.0:
            raise ValueError("sigma_tilde: all values are 0: the maximum must be > 0")
        depth.setflags(write=False)
        sigma.setflags(write=False)
        object.__setattr__(self, "depth", depth)
        object.__setattr__(self, "sigma", sigma)

    # -- evaluation -----------------------------------------------------------------------------
    def __call__(self, zeta: np.ndarray | float) -> np.ndarray:
        """``sigma_tilde`` at depths ``zeta`` (length) below the current surface (dimensionless)."""
        zeta = np.asarray(zeta, dtype=float)
        z_last, s_last = self.depth[-1], self.sigma[-1]
        inner = np.interp(zeta, self.depth, self.sigma)  # constant below depth[0]
        tail = s_last * (z_last / np.maximum(zeta, z_last)) ** 2
        return np.where(zeta > z_last, tail, inner)

    def power(self, zeta: np.ndarray | float, m: float) -> np.ndarray:
        """``sigma_tilde(zeta)^m`` (dimensionless) at depths ``zeta`` (length)."""
        return self(zeta) ** _check_exponent(m)

    # -- shape descriptors ----------------------------------------------------------------------
    def peak(self, window: float = np.inf) -> tuple[float, float]:
        """Depth (length) and value of the maximum of ``sigma_tilde`` over ``0 <= zeta <= window``.

        On a tie the deepest depth is returned (points at equal stress fail together and the layer above
        the deepest one comes off). The extension is monotone beyond ``depth[-1]``, so the maximum over a
        window is at a given depth, at the surface, or at the window's end.
        """
        window = float(window)
        if not window > 0.0:
            raise ValueError(f"window = {window!r}: must be > 0 (inf allowed)")
        inside = self.depth <= window
        cand_z = np.concatenate(([0.0], self.depth[inside], [window] if np.isfinite(window) else []))
        cand_s = self(cand_z)
        k = cand_s.size - 1 - int(np.argmax(cand_s[::-1]))
        return float(cand_z[k]), float(cand_s[k])

    @property
    def monotone_depth(self) -> float:
        """Smallest depth (length) beyond which ``sigma_tilde`` never increases (0 if it never does)."""
        rises = np.nonzero(np.diff(self.sigma) > 0.0)[0]
        return float(self.depth[rises[-1] + 1]) if rises.size else 0.0

    @property
    def half_decay_depth(self) -> float:
        """Depth (length) below the maximum at which ``sigma_tilde`` first falls to half its maximum."""
        z_peak, s_peak = self.peak()
        half = 0.5 * s_peak
        below = np.nonzero((self.depth > z_peak) & (self.sigma <= half))[0]
        if below.size:
            k = int(below[0])
            z0, z1, s0, s1 = self.depth[k - 1], self.depth[k], self.sigma[k - 1], self.sigma[k]
            return float(z0 + (z1 - z0) * (s0 - half) / (s0 - s1))
        return float(self.depth[-1] * np.sqrt(self.sigma[-1] / half))

    # -- integrals ------------------------------------------------------------------------------
    def integral_of_power(self, m: float, window: float) -> float:
        """``int_0^window sigma_tilde(zeta)^m dzeta`` (length), exact for the piecewise-linear extension.

        Infinite for ``window = inf`` and ``m <= 1/2`` (the ``zeta^-2m`` tail does not converge).
        """
        m = _check_exponent(m)
        window = float(window)
        if not window > 0.0:
            raise ValueError(f"window = {window!r}: must be > 0 (inf allowed)")
        z, s = self.depth, self.sigma
        total = min(z[0], window) * s[0] ** m  # constant part above the first given depth
        if window > z[0]:
            zb = np.minimum(z, window)
            keep = np.concatenate(([True], zb[1:] > zb[:-1]))
            zb = zb[keep]
            sb = self(zb)
            total += float(np.sum(_linear_power_integral(zb[:-1], zb[1:], sb[:-1], sb[1:], m)))
        if window > z[-1]:
            total += _tail_power_integral(z[-1], s[-1], m, window)
        return float(total)


def _linear_power_integral(za, zb, sa, sb, m: float) -> np.ndarray:
    """``int_za^zb s^m`` for ``s`` linear from ``sa`` to ``sb`` (closed form, cancellation-safe)."""
    dz = zb - za
    hi, lo = np.maximum(sa, sb), np.minimum(sa, sb)
    close = (hi - lo) <= 1e-6 * hi
    with np.errstate(divide="ignore", invalid="ignore"):
        exact = dz * (hi ** (m + 1.0) - lo ** (m + 1.0)) / ((m + 1.0) * (hi - lo))
        mean = 0.5 * (hi + lo)
        rel = np.where(mean > 0.0, (hi - lo) / np.where(mean > 0.0, mean, 1.0), 0.0)
        # mean of s^m over a linear segment, series in its relative spread (error O(rel^4) ~ 1e-24)
        series = dz * mean**m * (1.0 + m * (m - 1.0) * rel**2 / 24.0)
    return np.where(close, series, exact)


def _tail_power_integral(z_last: float, s_last: float, m: float, window: float) -> float:
    """``int_{z_last}^{window} (s_last (z_last/zeta)^2)^m dzeta`` (length)."""
    c = s_last**m * z_last ** (2.0 * m)
    if m == 0.5:
        return float(c * np.log(window / z_last)) if np.isfinite(window) else np.inf
    if np.isinf(window):
        return float(c * z_last ** (1.0 - 2.0 * m) / (2.0 * m - 1.0)) if m > 0.5 else np.inf
    return float(c * (window ** (1.0 - 2.0 * m) - z_last ** (1.0 - 2.0 * m)) / (1.0 - 2.0 * m))
