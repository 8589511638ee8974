"""Fatigue damage law, friction-path units, and the window estimate of the steady wear rate (physics.md §6).

Damage law (linear summation, the number of cycles ``N`` treated as continuous)::

    q(zeta) = g (sigma_tilde(zeta) - sigma_th)_+^m   damage rate, 1/time (g: 1/time)
    Q(z, N) = Q0 + int_0^N q(z - h(n)) dt dn         dt = cycle time, z = depth below the original surface
    sigma_tilde = sigma_p / E_long

``sigma_th >= 0`` is the fatigue threshold (endurance limit, on the scale of ``sigma_tilde``): no damage
where ``sigma_tilde <= sigma_th``. ``sigma_th = 0`` is the paper's law ``q = g sigma_tilde^m``.

Friction path ``S' = g N dt L'`` (dimensionless; ``L'`` = asperity spacing / radius). Per unit of path the
damage grows by ``dQ/dS' = q dt / (dS'/dN) = (sigma_tilde - sigma_th)_+^m / L'``: ``g`` and ``dt`` cancel
in S' units and matter only to convert S' back to cycles.

Steady surface wear (surface receding at a constant rate, fresh material at ``Q0`` entering a damage window
of depth ``W`` below the current surface)::

    dh/dN  = g dt / (1 - Q0) int_0^W (sigma_tilde - sigma_th)_+^m dzeta
    dh/dS' = dh/dN / (g dt L') = int_0^W (sigma_tilde - sigma_th)_+^m dzeta / ((1 - Q0) L')

Without a threshold, ``sigma_tilde ~ 1/zeta^2`` at depth makes the integral converge for ``W -> inf`` only if
``m > 1/2``; for ``m < 1/2`` it grows like ``W^(1 - 2m)``, so ``W`` must be stated with every rate. With a
threshold the integrand vanishes below the damaged zone (:meth:`wear.profile.DepthProfile.damaged_depth`):
the rate is finite for every ``m`` and independent of ``W`` once ``W`` covers that zone.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from wear.profile import DepthProfile, check_threshold


def check_parameter(name: str, value: object, ok: bool, allowed: str) -> None:
    """Raise ``ValueError`` naming the parameter, its value and the allowed range unless ``ok``."""
    if not ok:
        raise ValueError(f"{name} = {value!r}: must be {allowed}")


def _positive(name: str, value: float) -> float:
    value = float(value)
    check_parameter(name, value, bool(np.isfinite(value) and value > 0.0), "finite and > 0")
    return value


def _initial_damage(value: float) -> float:
    value = float(value)
    check_parameter("initial_damage", value, bool(0.0 <= value < 1.0), "in [0, 1)")
    return value


def _window(value: float) -> float:
    value = float(value)
    check_parameter("window", value, bool(value > 0.0), "> 0 (inf for an unbounded window)")
    return value


def stress_excess(sigma_tilde: np.ndarray | float, threshold: float = 0.0) -> np.ndarray:
    """``(sigma_tilde - threshold)_+`` (dimensionless): the part of the stress amplitude that damages."""
    return np.maximum(np.asarray(sigma_tilde, dtype=float) - check_threshold(threshold), 0.0)


def damage_rate(sigma_tilde: np.ndarray | float, g: float, m: float, threshold: float = 0.0) -> np.ndarray:
    """Damage rate ``q = g (sigma_tilde - threshold)_+^m`` (1/time) for ``g`` in 1/time and dimensionless
    ``sigma_tilde`` and ``threshold`` (0: the paper's ``g sigma_tilde^m``)."""
    g, m = _positive("g", g), _positive("m", m)
    return g * stress_excess(sigma_tilde, threshold) ** m


def path_per_cycle(g: float, cycle_time: float, spacing_ratio: float) -> float:
    """Friction path per cycle ``dS'/dN = g dt L'`` (dimensionless); ``g`` in 1/time, ``dt`` in time."""
    return _positive("g", g) * _positive("cycle_time", cycle_time) * _positive("spacing_ratio", spacing_ratio)


def damage_per_path(sigma_tilde: np.ndarray | float, m: float, spacing_ratio: float,
                    threshold: float = 0.0) -> np.ndarray:
    """Damage per unit friction path ``dQ/dS' = (sigma_tilde - threshold)_+^m / L'`` (dimensionless).

    Equal to ``damage_rate * cycle_time / path_per_cycle`` for every ``g`` and cycle time.
    """
    m, spacing_ratio = _positive("m", m), _positive("spacing_ratio", spacing_ratio)
    return stress_excess(sigma_tilde, threshold) ** m / spacing_ratio


def window_rate(
    depth: np.ndarray,
    sigma_tilde: np.ndarray,
    m: float,
    g: float,
    cycle_time: float,
    initial_damage: float,
    window: float,
    spacing_ratio: float,
    threshold: float = 0.0,
) -> float:
    """Steady wear rate ``dh/dS'`` (length per unit S') of the window integral (module docstring).

    ``depth`` (length) and ``sigma_tilde`` (dimensionless) sample the profile below the current surface,
    extended as in :mod:`wear.profile`; ``window`` is ``W`` (length, ``inf`` allowed); ``threshold`` is
    ``sigma_th`` (dimensionless, 0 = the paper's law). Returns ``inf`` when the integral diverges
    (``W = inf`` with ``m <= 1/2`` and no threshold), 0 when the threshold is at or above the maximum.
    """
    profile = DepthProfile(depth, sigma_tilde)
    q0, window = _initial_damage(initial_damage), _window(window)
    g, cycle_time = _positive("g", g), _positive("cycle_time", cycle_time)
    m, threshold = _positive("m", m), check_threshold(threshold)
    integral_q = g * profile.integral_of_power(m, window, threshold)  # int_0^W q dzeta, length/time
    rate_per_cycle = cycle_time * integral_q / (1.0 - q0)  # dh/dN, length per cycle
    return rate_per_cycle / path_per_cycle(g, cycle_time, spacing_ratio)


def window_sensitivity(
    depth: np.ndarray,
    sigma_tilde: np.ndarray,
    m: float,
    g: float,
    cycle_time: float,
    initial_damage: float,
    windows: Sequence[float],
    spacing_ratio: float,
    threshold: float = 0.0,
) -> list[dict[str, float | None]]:
    """Steady-rate estimate for several damage windows: how strongly the reported rate depends on ``W``
    (``threshold``: ``sigma_th``, as in :func:`window_rate`).

    Returns one row per window (in the given order): ``window`` (length), ``steady_rate_estimate``
    (``dh/dS'``, length), and ``log_slope`` = ``d ln(rate) / d ln(W)`` from the previous row (``None`` for
    the first row or where a rate or window is infinite, or a rate is 0). For ``m < 1/2`` without a threshold
    the slope tends to ``1 - 2m``; with one it falls to 0 once ``W`` covers the damaged zone.
    """
    rows: list[dict[str, float | None]] = []
    previous: tuple[float, float] | None = None
    for w in windows:
        rate = window_rate(depth, sigma_tilde, m, g, cycle_time, initial_damage, w, spacing_ratio, threshold)
        slope = None
        finite = np.isfinite(rate) and np.isfinite(w) and rate > 0.0
        if previous is not None and finite and w != previous[0]:
            slope = float(np.log(rate / previous[1]) / np.log(w / previous[0]))
        rows.append({"window": float(w), "steady_rate_estimate": rate, "log_slope": slope})
        previous = (float(w), rate) if finite else None
    return rows
