"""Fatigue damage of a variable-amplitude stress history by rainflow counting (ASTM E1049) and Miner's
linear sum (physics.md §8), for material points under a rough surface.

A material point at depth ``z`` on a line ``y`` sees ``sigma_p(x - V t, y, z)`` as the surface passes. The
**load history** is the reduced stress along ``x`` on that line, ``sigma~(x) = sigma_p / E_long``, read in
the order the point meets it; one **cycle time** ``dt`` is the time of one load history: the passage of one
period of a periodic surface, or of the whole of an isolated one (the counterpart of §6's ``dt`` for one
asperity passage); the friction path in the §6 units then counts load histories, ``S' = g N dt L'`` with
``L'`` the period (or the map's length) over the length unit. The damage of one history is

    ``dQ = g dt sum_cycles count (range - sigma_th)_+^m``,

ranges and counts from rainflow counting (``count`` = 1 for a full cycle, 1/2 for a half cycle), with the
threshold ``sigma_th`` of §6 (0: the paper's law). The history is closed so that it describes repeated
passages:

* ``periodic=False`` (an isolated surface): the material is unloaded before and after the passage, so the
  history is taken from 0 to 0 (a zero prepended and appended). For one asperity, a single-peak history,
  rainflow then gives two half cycles of range ``max sigma~`` and ``dQ = g dt (max sigma~ - sigma_th)^m``:
  exactly §6's one-cycle law.
* ``periodic=True`` (one period of a periodic surface, repeated for ever): the history is rotated to start at
  its largest value and closed with it, the standard treatment of a repeated block; every counted cycle is
  then a full one, and the history's lowest value (not zero) bounds the largest range.

For a row of asperities whose stress does not return to zero between them this differs from the paper's
rule (one cycle of range ``max sigma~`` per asperity passage); the asperity model keeps the paper's rule.
Counting uses the maintained ``rainflow`` package (:func:`rainflow.extract_cycles`).
"""

from __future__ import annotations

import math

import numpy as np
import rainflow


def _check(name: str, value: float, ok: bool, allowed: str) -> float:
    if not ok:
        raise ValueError(f"{name} = {value!r}: must be {allowed}")
    return float(value)


def closed_history(history: np.ndarray, periodic: bool) -> np.ndarray:
    """The load history closed for repeated passages (module docstring): ``0, history, 0`` for an isolated
    surface; rotated to start at its maximum and closed with it for a periodic one (dimensionless)."""
    s = np.asarray(history, dtype=float)
    if s.ndim != 1 or s.size < 2 or not np.all(np.isfinite(s)):
        raise ValueError(f"history: shape {s.shape} — a finite 1-D series of at least 2 values is required")
    if periodic:
        k = int(np.argmax(s))
        return np.concatenate([s[k:], s[:k], s[k:k + 1]])
    return np.concatenate([[0.0], s, [0.0]])


def rainflow_cycles(history: np.ndarray, periodic: bool) -> tuple[np.ndarray, np.ndarray]:
    """``(ranges, counts)`` of the closed history (:func:`closed_history`) by rainflow counting (ASTM
    E1049; ranges in the unit of the history, counts 1 or 1/2)."""
    cycles = list(rainflow.extract_cycles(closed_history(history, periodic)))
    if not cycles:
        return np.zeros(0), np.zeros(0)
    arr = np.array([(c[0], c[2]) for c in cycles], dtype=float)
    return arr[:, 0], arr[:, 1]


def history_damage(history: np.ndarray, g: float, cycle_time: float, m: float, periodic: bool,
                   threshold: float = 0.0) -> float:
    """Damage ``dQ`` (dimensionless) of one load history ``history`` (``sigma_p / E_long`` along ``x``):
    ``g dt sum count (range - threshold)_+^m`` over its rainflow cycles. ``g`` in 1/time, ``cycle_time``
    ``dt`` in time, exponent ``m > 0``, ``threshold`` >= 0 on the scale of the history."""
    _check("g", g, bool(np.isfinite(g) and g > 0), "finite and > 0")
    _check("cycle_time", cycle_time, bool(np.isfinite(cycle_time) and cycle_time > 0), "finite and > 0")
    _check("m", m, bool(np.isfinite(m) and m > 0), "finite and > 0")
    _check("threshold", threshold, bool(np.isfinite(threshold) and threshold >= 0), "finite and >= 0")
    ranges, counts = rainflow_cycles(history, periodic)
    # counts of equal ranges merged first (two half cycles of one range are one cycle), then the sum in
    # scalar arithmetic: a single-peak history gives exactly g dt (max - threshold)^m
    merged: dict[float, float] = {}
    for r, c in zip(ranges.tolist(), counts.tolist(), strict=True):
        merged[r] = merged.get(r, 0.0) + c
    return float(g * cycle_time * math.fsum(c * max(r - threshold, 0.0) ** m for r, c in merged.items()))


def depth_damage(histories: np.ndarray, g: float, cycle_time: float, m: float, periodic: bool,
                 threshold: float = 0.0) -> np.ndarray:
    """:func:`history_damage` per depth: ``histories`` (nx, nz) holds ``sigma_p / E_long`` along ``x`` at
    each of ``nz`` depths; returns the damage of one history per depth, shape (nz,)."""
    h = np.asarray(histories, dtype=float)
    if h.ndim != 2:
        raise ValueError(f"histories: shape {h.shape} — (points along x, depths) required")
    return np.array([history_damage(h[:, k], g, cycle_time, m, periodic, threshold)
                     for k in range(h.shape[1])])


#: Rainflow cycles whose range is below this fraction of the history's largest range are dropped: with
#: m < 1 the damage ``count range^m`` of a cycle falls slowly with its range, so ripples at the solver's
#: rounding level (relative 1e-8) would otherwise add damage that is not in the physics.
RANGE_GATE = 1e-6


def equivalent_amplitude(histories: np.ndarray, m: float, periodic: bool,
                         threshold: float = 0.0) -> np.ndarray:
    """The one-cycle amplitude per depth that does the damage of the whole history: ``sigma_eq(z) =
    threshold + (sum count (range - threshold)_+^m)^(1/m)`` over the rainflow cycles of each column of
    ``histories`` ((nx, nz), as in :func:`depth_damage`; cycles below :data:`RANGE_GATE` of the largest
    range dropped), 0 where no cycle exceeds the threshold (dimensionless, the scale of ``histories``).

    The kinetics of §6 (:func:`wear.kinetics.run_kinetics`) charge ``g dt (sigma~ - threshold)_+^m`` per
    passage; fed with ``sigma_eq`` they charge exactly the rainflow-Miner damage of one load history, so
    the paper's kinetics run unchanged on a variable-amplitude history. For a single-peak history (one
    asperity) ``sigma_eq`` is the peak: the paper's law."""
    _check("m", m, bool(np.isfinite(m) and m > 0), "finite and > 0")
    _check("threshold", threshold, bool(np.isfinite(threshold) and threshold >= 0), "finite and >= 0")
    h = np.asarray(histories, dtype=float)
    if h.ndim != 2:
        raise ValueError(f"histories: shape {h.shape} — (points along x, depths) required")
    out = np.zeros(h.shape[1])
    for k in range(h.shape[1]):
        ranges, counts = rainflow_cycles(h[:, k], periodic)
        if ranges.size == 0:
            continue
        keep = ranges >= RANGE_GATE * ranges.max()
        dq = math.fsum((c * max(r - threshold, 0.0) ** m for r, c in zip(ranges[keep], counts[keep],
                                                                       strict=True)))
        if dq > 0.0:
            out[k] = threshold + dq ** (1.0 / m)
    return out
