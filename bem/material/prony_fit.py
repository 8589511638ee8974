"""Fit a relaxation Prony series (:class:`bem.material.prony.RelaxationSeries`) to a DMA master curve.

Data: angular frequencies ``omega_n`` (rad/time), storage ``E'_n > 0`` and loss ``E''_n > 0`` moduli (stress
units) at the reference temperature. Model (``tau_i`` fixed on a log-spaced grid):

    ``E'(omega) = E_inf + sum_i E_i (omega tau_i)^2/(1 + (omega tau_i)^2)``,
    ``E''(omega) = sum_i E_i omega tau_i/(1 + (omega tau_i)^2)``,

linear in the amplitudes ``x = (E_inf, E_1, ..., E_m) >= 0``. They minimise the sum of squared *relative*
residuals ``sum_n [(E'(omega_n) - E'_n)/E'_n]^2 + [(E''(omega_n) - E''_n)/E''_n]^2`` (the moduli of a rubber
span decades; absolute residuals would ignore the rubbery end) by non-negative least squares
(:func:`scipy.optimize.nnls`, Lawson-Hanson): non-negative amplitudes make the fitted material
thermodynamically admissible and its creep conversion (:func:`bem.material.prony.relaxation_to_creep`) exact.

Grid: ``tau = 10**(k/per_decade)`` for the integers ``k`` covering the data window ``1/omega_max ..
1/omega_min`` widened by ``EXTEND_DECADES`` on each side and rounded outwards to whole grid steps (a Maxwell
term shapes the curve about one decade either side of ``omega = 1/tau``, so terms just outside the window
are needed to fit its ends). Terms whose fitted amplitude is zero are dropped.

**Grid density** (default ``DEFAULT_PER_DECADE = 2``). A comb of Maxwell terms ``1/n`` decade apart cannot
represent loss-modulus structure finer than its spacing: for a smooth spectrum the loss modulus of the
comb ripples with relative amplitude ``4 exp(-pi^2 n / ln 10)`` (the Fourier coefficient of
``sech(ln10 u)`` at ``n`` cycles per decade): 5.5 % for one term per decade, 0.08 % for two. One term per
decade (the common FE-code practice) therefore cannot fit ``E''`` to 2 %; two can
(``tests/bem/test_prony_fit.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bem.material.prony import RelaxationSeries, RelaxationTerm

#: Default number of relaxation times per decade of the grid (see the module docstring).
DEFAULT_PER_DECADE = 2
#: Decades by which the grid extends beyond the data window on each side.
EXTEND_DECADES = 1.0
#: A fitted E_inf below this fraction of the storage modulus at the lowest frequency is an extrapolation by
#: more than two orders of magnitude (the data do not reach the rubbery plateau): rejected.
MIN_PLATEAU_FRACTION = 1e-2


def tau_grid(omega_min: float, omega_max: float, per_decade: int = DEFAULT_PER_DECADE) -> np.ndarray:
    """The log-spaced relaxation times (time, descending): the window ``1/omega_max .. 1/omega_min`` (omega in
    rad/time) widened by ``EXTEND_DECADES`` each side, rounded outwards to multiples of ``1/per_decade``
    decades."""
    lo = math.floor(per_decade * (math.log10(1.0 / omega_max) - EXTEND_DECADES) + 1e-9)
    hi = math.ceil(per_decade * (math.log10(1.0 / omega_min) + EXTEND_DECADES) - 1e-9)
    return 10.0 ** (np.arange(hi, lo - 1, -1) / per_decade)


@dataclass(frozen=True)
class PronyFit:
    """A fitted series and its error at the data points (relative errors, dimensionless)."""

    series: RelaxationSeries
    tau_grid: np.ndarray
    per_decade: int
    storage_max_rel_error: float
    loss_max_rel_error: float
    storage_rms_rel_error: float
    loss_rms_rel_error: float

    def as_dict(self) -> dict[str, object]:
        return {"per_decade": self.per_decade, "tau_grid": self.tau_grid.tolist(),
                "terms_kept": len(self.series.terms),
                "storage_max_rel_error": self.storage_max_rel_error,
                "loss_max_rel_error": self.loss_max_rel_error,
                "storage_rms_rel_error": self.storage_rms_rel_error,
                "loss_rms_rel_error": self.loss_rms_rel_error}


def fit_relaxation(omega: np.ndarray, storage: np.ndarray, loss: np.ndarray,
                   per_decade: int = DEFAULT_PER_DECADE) -> PronyFit:
    """Fit ``E_inf`` and the amplitudes on :func:`tau_grid` to ``E'(omega)``, ``E''(omega)`` (module doc).

    ``omega`` in rad/time (positive, any order), ``storage``/``loss`` > 0. Raises ``ValueError`` for invalid
    data, fewer data points than unknowns, or a fit whose relaxed modulus ``E_inf`` is below
    ``MIN_PLATEAU_FRACTION`` of the lowest-frequency storage modulus (the data do not reach the rubbery
    plateau; ``E_inf = 0`` would be a fluid, which the half-space model excludes).
    """
    omega, storage, loss = (np.asarray(a, dtype=float).ravel() for a in (omega, storage, loss))
    if not (omega.shape == storage.shape == loss.shape):
        raise ValueError("omega, storage and loss must have the same length")
    for name, values in (("omega", omega), ("storage", storage), ("loss", loss)):
        if not (np.all(np.isfinite(values)) and np.all(values > 0.0)):
            raise ValueError(f"{name}: every value must be finite and > 0")
    if not (isinstance(per_decade, int) and per_decade >= 1):
        raise ValueError(f"per_decade = {per_decade!r}: must be an integer >= 1")
    tau = tau_grid(float(omega.min()), float(omega.max()), per_decade)
    if len(omega) < len(tau) + 1:
        raise ValueError(f"{len(omega)} data points for {len(tau) + 1} unknowns (E_inf and {len(tau)} "
                         f"terms at {per_decade} per decade): need at least {len(tau) + 1} points")
    wt = omega[:, None] * tau[None, :]
    g_store = wt**2 / (1.0 + wt**2)
    g_loss = wt / (1.0 + wt**2)
    a = np.vstack([np.column_stack([np.ones_like(omega), g_store]) / storage[:, None],
                   np.column_stack([np.zeros_like(omega), g_loss]) / loss[:, None]])
    scale = np.linalg.norm(a, axis=0)  # column equilibration (nnls is scale-sensitive in its tolerance)
    from scipy.optimize import nnls  # only DMA fits need it: not imported by every command

    y, _ = nnls(a / scale, np.ones(2 * len(omega)), maxiter=50 * a.shape[1])
    x = y / scale
    lowest = float(storage[np.argmin(omega)])
    if not x[0] >= MIN_PLATEAU_FRACTION * lowest:
        raise ValueError(f"the fit gives a relaxed modulus E_inf = {x[0]:.3g}, below "
                         f"{MIN_PLATEAU_FRACTION:g} of the storage modulus {lowest:.3g} at the lowest "
                         "frequency: the data do not reach the rubbery plateau; extend the master curve to "
                         "lower frequencies")
    series = RelaxationSeries(E_inf=float(x[0]),
                              terms=tuple(RelaxationTerm(E=float(e), tau=float(t))
                                          for e, t in zip(x[1:], tau, strict=True) if e > 0.0))
    model = series.complex_modulus(omega)
    es = np.abs(model.real / storage - 1.0)
    el = np.abs(model.imag / loss - 1.0)
    return PronyFit(series=series, tau_grid=tau, per_decade=per_decade,
                    storage_max_rel_error=float(es.max()), loss_max_rel_error=float(el.max()),
                    storage_rms_rel_error=float(np.sqrt(np.mean(es**2))),
                    loss_rms_rel_error=float(np.sqrt(np.mean(el**2))))
