"""The reduced-stress profile ``sigma_tilde(zeta)`` that drives the damage (physics.md §6).

``sigma_tilde = max_x sigma_p(x, 0, zeta) / E_long`` (dimensionless) is given at depths ``zeta_k``
(length, measured below the *current* surface; the surface stays flat after wear, so the same profile
applies below every new surface). Between and beyond the given depths it is extended as follows:

* ``zeta_0 <= zeta <= zeta_K``: linear interpolation between the given depths;
* ``0 <= zeta < zeta_0`` (if the first depth is below the surface): held at ``sigma_0``;
* ``zeta > zeta_K``: the far-field decay of a finite group of loads, ``sigma_K (zeta_K / zeta)^2``.

Integrals of the damage driver ``(sigma_tilde - sigma_th)_+^m`` (``sigma_th`` >= 0: the fatigue threshold,
physics.md §6; 0 is the paper's law) are evaluated in closed form on this extension (exact for it, no
quadrature error), except the part of the 1/zeta^2 tail above a threshold > 0, which has no elementary
antiderivative and is integrated by Gauss-Jacobi quadrature to rounding (``TAIL_NODES`` nodes per panel);
so grid-convergence studies measure only the sampling of the profile and the material grid of the kinetics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import roots_jacobi

#: Gauss nodes per panel of the thresholded tail integral (error at rounding for the panels used).
TAIL_NODES = 24


def _check_exponent(m: float) -> float:
    m = float(m)
    if not (np.isfinite(m) and m > 0.0):
        raise ValueError(f"m = {m!r}: must be finite and > 0")
    return m


def check_threshold(threshold: float) -> float:
    """The fatigue threshold ``sigma_th`` (dimensionless) as a float; ``ValueError`` unless finite, >= 0."""
    threshold = float(threshold)
    if not (np.isfinite(threshold) and threshold >= 0.0):
        raise ValueError(f"threshold = {threshold!r}: must be finite and >= 0")
    return threshold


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

    def power(self, zeta: np.ndarray | float, m: float, threshold: float = 0.0) -> np.ndarray:
        """``(sigma_tilde(zeta) - threshold)_+^m`` (dimensionless) at depths ``zeta`` (length); ``threshold``
        is ``sigma_th`` on the scale of ``sigma_tilde`` (0: ``sigma_tilde^m``, the paper's law)."""
        excess = np.maximum(self(zeta) - check_threshold(threshold), 0.0)
        return excess ** _check_exponent(m)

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
        """Smallest depth (length) beyond which ``sigma_tilde`` strictly decreases (0 if it always does): a
        plateau counts as rising, since nodes of equal damage rate fail together and the deepest of them
        sets the layer that comes off."""
        rises = np.nonzero(np.diff(self.sigma) >= 0.0)[0]
        return float(self.depth[rises[-1] + 1]) if rises.size else 0.0

    def half_decay_depth(self, threshold: float = 0.0) -> float:
        """Depth (length) below the maximum at which the excess ``sigma_tilde - threshold`` first falls to
        half its maximum (``threshold = 0``: where ``sigma_tilde`` falls to half its maximum). The
        ``threshold`` must lie below the maximum."""
        threshold = check_threshold(threshold)
        z_peak, s_peak = self.peak()
        if not threshold < s_peak:
            raise ValueError(f"threshold = {threshold!r}: must be below the maximum {s_peak!r}")
        half = threshold + 0.5 * (s_peak - threshold)
        below = np.nonzero((self.depth > z_peak) & (self.sigma <= half))[0]
        if below.size:
            k = int(below[0])
            z0, z1, s0, s1 = self.depth[k - 1], self.depth[k], self.sigma[k - 1], self.sigma[k]
            return float(z0 + (z1 - z0) * (s0 - half) / (s0 - s1))
        return float(self.depth[-1] * np.sqrt(self.sigma[-1] / half))

    def damaged_depth(self, threshold: float) -> float:
        """Deepest depth (length) at which ``sigma_tilde > threshold``: the bottom of the damaged zone.

        ``inf`` for ``threshold = 0`` (the 1/zeta^2 tail never reaches 0); 0 when the threshold is at or
        above the maximum (nothing is damaged); beyond the last given depth from the tail,
        ``depth[-1] sqrt(sigma[-1] / threshold)``.
        """
        threshold = check_threshold(threshold)
        if threshold == 0.0:
            return np.inf
        z, s = self.depth, self.sigma
        if s[-1] > threshold:
            return float(z[-1] * np.sqrt(s[-1] / threshold))
        above = np.nonzero(s > threshold)[0]
        if not above.size:
            return 0.0
        k = int(above[-1])  # s[k] > threshold >= s[k + 1]
        return float(z[k] + (z[k + 1] - z[k]) * (s[k] - threshold) / (s[k] - s[k + 1]))

    # -- integrals ------------------------------------------------------------------------------
    def integral_of_power(self, m: float, window: float, threshold: float = 0.0) -> float:
        """``int_0^window (sigma_tilde(zeta) - threshold)_+^m dzeta`` (length) on the extension: exact for
        its piecewise-linear part (segments split where they cross the threshold), the tail part in closed
        form for ``threshold = 0`` and by quadrature to rounding otherwise.

        Infinite for ``window = inf``, ``threshold = 0`` and ``m <= 1/2`` (the ``zeta^-2m`` tail does not
        converge); finite for every ``m`` with a threshold > 0 (the damaged zone ends at
        :meth:`damaged_depth`).
        """
        m, threshold = _check_exponent(m), check_threshold(threshold)
        window = float(window)
        if not window > 0.0:
            raise ValueError(f"window = {window!r}: must be > 0 (inf allowed)")
        z, s = self.depth, self.sigma
        total = min(z[0], window) * max(s[0] - threshold, 0.0) ** m  # constant part above the first depth
        if window > z[0]:
            zb = np.minimum(z, window)
            keep = np.concatenate(([True], zb[1:] > zb[:-1]))
            zb = zb[keep]
            sb = self(zb) - threshold
            ta, tb = np.maximum(sb[:-1], 0.0), np.maximum(sb[1:], 0.0)
            span = zb[1:] - zb[:-1]
            crossing = (sb[:-1] > 0.0) != (sb[1:] > 0.0)
            with np.errstate(divide="ignore", invalid="ignore"):  # length of the part above the threshold
                part = np.where(crossing, span * np.maximum(ta, tb) / np.abs(sb[:-1] - sb[1:]), span)
            part = np.where((ta > 0.0) | (tb > 0.0), part, 0.0)
            total += float(np.sum(_linear_power_integral(np.zeros_like(part), part, ta, tb, m)))
        if window > z[-1]:
            total += _tail_power_integral(z[-1], s[-1], m, window, threshold)
        return float(total)


def _linear_power_integral(za: np.ndarray, zb: np.ndarray, sa: np.ndarray, sb: np.ndarray,
                           m: float) -> np.ndarray:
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


def _tail_power_integral(z_last: float, s_last: float, m: float, window: float,
                         threshold: float = 0.0) -> float:
    """``int_{z_last}^{window} (s_last (z_last/zeta)^2 - threshold)_+^m dzeta`` (length)."""
    if threshold > 0.0:
        return _tail_threshold_integral(z_last, s_last, m, window, threshold)
    c = s_last**m * z_last ** (2.0 * m)
    if m == 0.5:
        return float(c * np.log(window / z_last)) if np.isfinite(window) else np.inf
    if np.isinf(window):
        return float(c * z_last ** (1.0 - 2.0 * m) / (2.0 * m - 1.0)) if m > 0.5 else np.inf
    return float(c * (window ** (1.0 - 2.0 * m) - z_last ** (1.0 - 2.0 * m)) / (1.0 - 2.0 * m))


def _tail_threshold_integral(z_last: float, s_last: float, m: float, window: float,
                             threshold: float) -> float:
    """The tail integral above a threshold > 0 (length). With ``zeta = zeta_th u``, ``zeta_th`` the depth
    where the tail meets the threshold, it is ``threshold^m zeta_th int_{u0}^{u1} (1 - u^2)^m u^-2m du``;
    the integrand is smooth on geometric panels ``[u, 2u]`` below 1/2 (Gauss-Legendre) and has the end
    behaviour ``(1 - u)^m`` at ``u = 1``, integrated with that weight by Gauss-Jacobi on ``[1/2, 1]``
    (minus ``[u1, 1]`` when the window ends inside)."""
    if s_last <= threshold:
        return 0.0
    zeta_th = z_last * float(np.sqrt(s_last / threshold))
    u0, u1 = z_last / zeta_th, min(window, zeta_th) / zeta_th
    if u1 <= u0:
        return 0.0
    x, w = np.polynomial.legendre.leggauss(TAIL_NODES)
    xj, wj = roots_jacobi(TAIL_NODES, m, 0.0)  # weight (1 - x)^m on [-1, 1]

    def smooth(a: float, b: float) -> float:  # Gauss-Legendre on [a, b], b <= 2a, b <= 1/2-ish
        u = 0.5 * (a + b) + 0.5 * (b - a) * x
        return float(0.5 * (b - a) * np.sum(w * (1.0 - u * u) ** m * u ** (-2.0 * m)))

    def to_one(a: float) -> float:  # int_a^1 with the (1 - u)^m end behaviour as the weight
        u = 0.5 * (1.0 + a) + 0.5 * (1.0 - a) * xj
        return float((0.5 * (1.0 - a)) ** (1.0 + m) * np.sum(wj * (1.0 + u) ** m * u ** (-2.0 * m)))

    total, a = 0.0, u0
    while a < min(u1, 0.5):
        b = min(2.0 * a, u1, 0.5)
        total += smooth(a, b)
        a = b
    if u1 > a:
        total += to_one(a) - (to_one(u1) if u1 < 1.0 else 0.0)
    return float(threshold**m * zeta_th * total)
