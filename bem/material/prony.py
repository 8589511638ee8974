"""Relaxation Prony series (as FE codes give them) and their exact conversion to the creep form the solver
uses (:class:`bem.material.viscoelastic.Material`, constitutive law in :mod:`bem.conventions`).

Relaxation (Abaqus/ANSYS style), uniaxial, moduli in stress units, times in the time unit:

    ``E(t) = E_inf + sum_i E_i exp(-t/tau_i)``,   ``E(0) = E_inf + sum_i E_i`` (instantaneous).

Creep (the solver's form): ``e = (1/E)[s + K * s]``, ``K(t) = sum_j k_j exp(-t/lambda_j)``, i.e. the creep
compliance ``J(t) = (1/E)[1 + sum_j kappa_j (1 - exp(-t/lambda_j))]``, ``kappa_j = k_j lambda_j``.

**The conversion.** In the Laplace domain (variable ``s``, 1/time) the stress-strain relations are
``sigma = M(s) eps`` and ``eps = C(s) sigma`` with the operational modulus and compliance

    ``M(s) = s Ebar(s) = E_inf + sum_i E_i s tau_i/(1 + s tau_i)``,
    ``C(s) = s Jbar(s) = (1/E)[1 + sum_j kappa_j/(1 + s lambda_j)]``,

and the two materials are the same iff ``C(s) = 1/M(s) = 1/(s Ebar(s))`` for all ``s``. Hence

* ``E = M(inf) = E(0)`` (instantaneous) and ``E_long = E/c_eff = M(0) = E_inf``, so
  ``c_eff = 1 + sum kappa_j = E(0)/E_inf``;
* the **retardation rates** ``r_j = 1/lambda_j`` are the zeros ``s = -r`` of ``M``, i.e. the roots of the
  secular equation

      ``f(r) = E_inf - sum_i E_i r tau_i/(1 - r tau_i) = 0``,

  equivalently the eigenvalues of the symmetric ``n x n`` matrix ``diag(1/tau_i) - b b^T / E(0)``,
  ``b_i = sqrt(E_i/tau_i)`` (a rank-one update of a diagonal matrix: multiplying ``f`` by
  ``prod(1 - r tau_i)`` gives a polynomial of degree n whose roots these are). ``f`` decreases strictly
  between its poles ``1/tau_i``, so there is exactly one root in each interval
  ``(0, 1/tau_1), (1/tau_1, 1/tau_2), ...`` (``tau_1 > tau_2 > ...``): the retardation times interlace the
  relaxation times, ``tau_1 < lambda_1 <= c_eff tau_1``, ``tau_{i+1} < lambda_{i+1} < tau_i``;
* the amplitudes are the residues of ``C = 1/M`` at these poles: ``k_j = E(0)/M'(-r_j)`` with
  ``M'(s) = sum_i E_i tau_i/(1 + s tau_i)^2 > 0``.

For a single term (the standard linear solid) ``lambda = c tau`` and ``kappa = c - 1`` with
``c = E(0)/E_inf``. The inverse (creep -> relaxation) is the dual problem: the relaxation rates are the
roots of ``h(r) = 1 + sum_j kappa_j/(1 - r lambda_j)`` (eigenvalues of ``diag(1/lambda_j) + w w^T``,
``w_j = sqrt(k_j)``), one in each interval ``(1/lambda_j, 1/lambda_{j+1})`` and one in
``(1/lambda_n, c_eff/lambda_n]``, and ``E_i = E tau_i/h'(1/tau_i)``, ``E_inf = E/c_eff``.

**Numerics.** The eigenvalue form is the derivation; the roots are computed by bracketed root finding
(:func:`scipy.optimize.brentq`) on each interval in the variable ``ln r``, with ``1 - r tau`` evaluated as
``-expm1(ln r + ln tau)``. That keeps full *relative* accuracy for every rate when the times span many
decades (a dense eigensolver resolves the small eigenvalues only to ``eps * max rate``). Terms with equal
times are merged (their amplitudes add); zero amplitudes are dropped.

**Conditioning.** The compliances of the two forms agree to rounding for every series
(:func:`compliance_check`). The *round trip* of an individual term is limited by how far its relaxation
time lies from the nearest retardation time: a term with a small amplitude has ``lambda`` within a log
distance ``d = |ln(lambda/tau)| << 1`` of ``tau``, which a double stores only to about ``eps |ln tau|``,
so ``E_i`` comes back to about ``eps |ln tau| / d`` (measured: relative error x d <= 1e-14 over random
series with amplitudes spanning seven decades, ``tests/bem/test_prony.py``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from bem.material.viscoelastic import CreepTerm, Material

#: Points per decade and decades beyond the extreme rates of the compliance check (:func:`compliance_check`).
CHECK_POINTS_PER_DECADE = 20
CHECK_MARGIN_DECADES = 3.0
#: The check spans at least this many decades of frequency.
CHECK_MIN_DECADES = 12.0


@dataclass(frozen=True)
class RelaxationTerm:
    """One relaxation Prony term ``E exp(-t/tau)``: ``E`` in stress units (> 0), ``tau`` in time (> 0)."""

    E: float
    tau: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.E) and self.E > 0.0):
            raise ValueError(f"relaxation term E = {self.E!r}: must be finite and > 0")
        if not (np.isfinite(self.tau) and self.tau > 0.0):
            raise ValueError(f"relaxation term tau = {self.tau!r}: must be finite and > 0")


@dataclass(frozen=True)
class RelaxationSeries:
    """Relaxation modulus ``E(t) = E_inf + sum_i E_i exp(-t/tau_i)`` (uniaxial; stress units, time)."""

    E_inf: float
    terms: tuple[RelaxationTerm, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.E_inf) and self.E_inf > 0.0):
            raise ValueError(f"E_inf = {self.E_inf!r}: must be finite and > 0 (a solid: the half-space "
                             "needs a finite long-term modulus)")
        object.__setattr__(self, "terms", tuple(self.terms))

    @property
    def E(self) -> np.ndarray:
        """Amplitudes ``E_i`` (stress units)."""
        return np.array([t.E for t in self.terms], dtype=float)

    @property
    def tau(self) -> np.ndarray:
        """Relaxation times ``tau_i`` (time)."""
        return np.array([t.tau for t in self.terms], dtype=float)

    @property
    def E0(self) -> float:
        """Instantaneous modulus ``E(0) = E_inf + sum E_i``."""
        return self.E_inf + float(np.sum(self.E))

    def modulus(self, t: np.ndarray | float) -> np.ndarray:
        """Relaxation modulus ``E(t)`` at times ``t >= 0`` (time)."""
        tt = np.asarray(t, dtype=float)[..., None]
        return self.E_inf + np.sum(self.E * np.exp(-tt / self.tau), axis=-1)

    def complex_modulus(self, omega: np.ndarray | float) -> np.ndarray:
        """``E*(omega) = E' + i E'' = E_inf + sum E_i i omega tau_i/(1 + i omega tau_i)`` (omega in rad/time).

        A strain ``exp(i omega t)`` gives the stress ``E* exp(i omega t)``; ``E*`` is ``1/J*`` of
        :meth:`bem.material.viscoelastic.Material.complex_compliance`.
        """
        wt = np.asarray(omega, dtype=float)[..., None] * self.tau
        storage = self.E_inf + np.sum(self.E * wt**2 / (1.0 + wt**2), axis=-1)
        loss = np.sum(self.E * wt / (1.0 + wt**2), axis=-1)
        return storage + 1j * loss

    def time_shifted(self, a_T: float) -> RelaxationSeries:
        """The same series with every relaxation time multiplied by the shift factor ``a_T`` (> 0)."""
        if not (np.isfinite(a_T) and a_T > 0.0):
            raise ValueError(f"a_T = {a_T!r}: must be finite and > 0")
        return RelaxationSeries(self.E_inf, tuple(RelaxationTerm(t.E, t.tau * a_T) for t in self.terms))


def _merged(amplitude: np.ndarray, time: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Drop zero amplitudes, merge equal times (amplitudes add), sort by time descending."""
    keep = amplitude > 0.0
    times, inverse = np.unique(time[keep], return_inverse=True)
    amps = np.bincount(inverse, weights=amplitude[keep], minlength=len(times))
    return amps[::-1], times[::-1]


def _one_minus(x: float, log_time: np.ndarray) -> np.ndarray:
    """``1 - r t`` for ``r = exp(x)``, times ``t = exp(log_time)``, without cancellation near ``r t = 1``."""
    return -np.expm1(x + log_time)


def _roots(func: Callable[[float], float], edges: np.ndarray) -> np.ndarray:
    """The root in each interval ``(edges[i], edges[i + 1])`` (ascending, in ``x = ln r``) of a function of
    ``x`` that is monotone there and changes sign once (the edges are its poles or bounds of the root)."""
    from scipy.optimize import brentq  # only relaxation series need it: not imported by every command

    out = []
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        a, b = _inside(func, lo, hi)
        out.append(brentq(func, a, b, xtol=1e-300, rtol=4.0 * np.finfo(float).eps, maxiter=500))
    return np.array(out)


def _inside(func: Callable[[float], float], lo: float, hi: float) -> tuple[float, float]:
    """Nudge the ends of ``(lo, hi)`` inwards (off the poles) until ``func`` changes sign between them."""
    width = hi - lo
    for rel in (1e-15, 1e-13, 1e-11, 1e-9, 1e-7):
        d = min(rel * max(1.0, abs(lo), abs(hi)), 0.25 * width)
        a, b = lo + d, hi - d
        fa, fb = func(a), func(b)
        if np.isfinite(fa) and np.isfinite(fb) and fa * fb < 0.0:
            return a, b
    raise ArithmeticError(f"no sign change of the secular function in (exp({lo!r}), exp({hi!r}))")


def relaxation_to_creep(series: RelaxationSeries, nu: float) -> Material:
    """The creep-form :class:`~bem.material.viscoelastic.Material` equal to a relaxation series (exact;
    module docstring).

    ``E`` of the result is ``E(0)``, its ``E_long`` is ``E_inf``; ``nu`` is Poisson's ratio (constant).
    """
    amps, taus = _merged(series.E, series.tau)
    E0 = series.E_inf + float(np.sum(amps))
    if len(amps) == 0:
        return Material(E=E0, nu=nu, terms=())
    log_tau = np.log(taus)
    c_eff = E0 / series.E_inf

    def f(x: float) -> float:
        r_tau = np.exp(x + log_tau)
        return float(series.E_inf - np.sum(amps * r_tau / _one_minus(x, log_tau)))

    # Poles of f at ln r = -ln tau_i (ascending); the first root lies in [ln(1/(c tau_1)), ln(1/tau_1)).
    poles = -log_tau
    first_lo = poles[0] - math.log(c_eff) - math.log(2.0)
    x = _roots(f, np.concatenate([[first_lo], poles]))
    terms = []
    for xj in x:
        u = _one_minus(float(xj), log_tau)
        slope = float(np.sum(amps * taus / u**2))  # M'(-r_j) > 0
        terms.append(CreepTerm(k=E0 / slope, lam=math.exp(-float(xj))))
    return Material(E=E0, nu=nu, terms=tuple(terms))


def creep_to_relaxation(material: Material) -> RelaxationSeries:
    """The relaxation series equal to a creep-form material (exact inverse of :func:`relaxation_to_creep`)."""
    kap, lams = _merged(material.kappa, material.lam)
    E = material.E
    c_eff = 1.0 + float(np.sum(kap))
    if len(kap) == 0:
        return RelaxationSeries(E_inf=E, terms=())
    log_lam = np.log(lams)

    def h(x: float) -> float:
        return float(1.0 + np.sum(kap / _one_minus(x, log_lam)))

    poles = -log_lam
    # One root between consecutive poles, the last in (ln(1/lambda_n), ln(c_eff/lambda_n)].
    x = _roots(h, np.concatenate([poles, [poles[-1] + math.log(c_eff) + math.log(2.0)]]))
    terms = []
    for xi in x:
        u = _one_minus(float(xi), log_lam)
        slope = float(np.sum(kap * lams / u**2))  # h'(r_i) > 0
        tau = math.exp(-float(xi))
        terms.append(RelaxationTerm(E=E * tau / slope, tau=tau))
    return RelaxationSeries(E_inf=E / c_eff, terms=tuple(terms))


@dataclass(frozen=True)
class ComplianceCheck:
    """Result of :func:`compliance_check`: the largest ``|E*_relax(omega) J*_creep(omega) - 1|`` over
    ``omega_min .. omega_max`` (rad/time), i.e. the relative difference of the two complex compliances."""

    max_rel_diff: float
    omega_min: float
    omega_max: float
    points: int

    def as_dict(self) -> dict[str, float | int]:
        return {"max_rel_diff": self.max_rel_diff, "omega_min": self.omega_min, "omega_max": self.omega_max,
                "decades": math.log10(self.omega_max / self.omega_min), "points": self.points}


def compliance_check(series: RelaxationSeries, material: Material) -> ComplianceCheck:
    """Compare the complex compliance of a creep material with ``1/E*`` of a relaxation series.

    The frequencies span the extreme relaxation and retardation rates plus ``CHECK_MARGIN_DECADES`` on each
    side (at least ``CHECK_MIN_DECADES`` decades), ``CHECK_POINTS_PER_DECADE`` points per decade.
    """
    rates = np.concatenate([1.0 / series.tau, 1.0 / material.lam, [1.0]])
    lo = math.log10(rates.min()) - CHECK_MARGIN_DECADES
    hi = max(math.log10(rates.max()) + CHECK_MARGIN_DECADES, lo + CHECK_MIN_DECADES)
    n = int(math.ceil((hi - lo) * CHECK_POINTS_PER_DECADE)) + 1
    omega = np.logspace(lo, hi, n)
    diff = np.abs(series.complex_modulus(omega) * material.complex_compliance(omega) - 1.0)
    return ComplianceCheck(float(diff.max()), float(omega[0]), float(omega[-1]), n)
