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

**Numerics.** The eigenvalue form is the derivation; no polynomial or matrix is formed. In ln time both
secular functions are ``1 + sum w phi(X - ln T)`` with one zero between consecutive poles; the zeros are
bracketed pole by pole and found by Brent's method in the log offset from the nearer pole, and the
amplitudes come from the derivative of the secular function, a sum of positive terms
(:mod:`bem.material.secular`). That keeps full relative accuracy for every time constant over hundreds of
decades and any number of terms. Times closer than ``MERGE_LOG_DISTANCE`` in ln time are merged (their
amplitudes add); amplitudes at most ``NEGLIGIBLE`` (relative to ``E_inf``; ``kappa`` for creep) are left
out; a modulus ratio ``E(0)/E_inf`` above ``MAX_MODULUS_RATIO`` is refused (``ValueError``).

**Conditioning.** The compliances of the two forms agree to rounding for every series
(:func:`compliance_check`). The *round trip* of an individual term is limited by how far its relaxation
time lies from the nearest retardation time: a term with a small amplitude has ``lambda`` within a log
distance ``d = |ln(lambda/tau)| << 1`` of ``tau``, which a double stores only to about ``eps |ln tau|``,
so ``E_i`` comes back to about ``eps |ln tau| / d`` (measured: relative error x d <= 1e-14 over random
series with amplitudes spanning seven decades, ``tests/bem/test_prony.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from bem.material.secular import secular_roots
from bem.material.viscoelastic import CreepTerm, Material

#: Points per decade and decades beyond the extreme rates of the compliance check (:func:`compliance_check`).
CHECK_POINTS_PER_DECADE = 20
CHECK_MARGIN_DECADES = 3.0
#: The check spans at least this many decades of frequency.
CHECK_MIN_DECADES = 12.0
#: Amplitudes at most this fraction of the long-term modulus (relaxation) or of 1 (creep kappa) are left
#: out of a conversion: below double-precision relevance, and their zeros sit on their own poles.
NEGLIGIBLE = 1e-12
#: Times closer than this in ln time are merged into one term (one pole to double precision).
MERGE_LOG_DISTANCE = 1e-10
#: Largest instantaneous / long-term modulus ratio converted (and solved for): beyond it the creep amplitudes
#: and the contact's two length scales span more than double precision resolves.
MAX_MODULUS_RATIO = 1e12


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
        _, high, peak = debye(np.abs(np.asarray(omega, dtype=float))[..., None] * self.tau)
        storage = self.E_inf + np.sum(self.E * high, axis=-1)
        loss = np.sign(np.asarray(omega, dtype=float)) * np.sum(self.E * peak, axis=-1)
        return storage + 1j * loss

    def time_shifted(self, a_T: float) -> RelaxationSeries:
        """The same series with every relaxation time multiplied by the shift factor ``a_T`` (> 0)."""
        if not (np.isfinite(a_T) and a_T > 0.0):
            raise ValueError(f"a_T = {a_T!r}: must be finite and > 0")
        return RelaxationSeries(self.E_inf, tuple(RelaxationTerm(t.E, t.tau * a_T) for t in self.terms))


def debye(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``1/(1 + x^2)``, ``x^2/(1 + x^2)`` and ``x/(1 + x^2)`` for ``x >= 0`` without overflow (``x`` up to the
    largest double: the forms ``1/(1 + x^-2)`` and ``1/(x + 1/x)`` have no inf/inf)."""
    x = np.asarray(x, dtype=float)
    with np.errstate(divide="ignore", over="ignore"):
        return 1.0 / (1.0 + x * x), 1.0 / (1.0 + 1.0 / (x * x)), 1.0 / (x + 1.0 / x)


def _merged(amplitude: np.ndarray, time: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Drop zero amplitudes and merge times closer than ``MERGE_LOG_DISTANCE`` in ln time (amplitudes add,
    the time is their amplitude-weighted log mean); sorted by time, ascending. Two times that close are one
    pole to double precision: the zero between them is not resolved (their merged amplitude differs from
    the pair by at most ``MERGE_LOG_DISTANCE`` relative, at every frequency)."""
    keep = amplitude > 0.0
    order = np.argsort(time[keep], kind="stable")
    amp, log_t = amplitude[keep][order], np.log(time[keep][order])
    if amp.size == 0:
        return amp, np.exp(log_t)
    group = np.concatenate([[0], np.cumsum(np.diff(log_t) > MERGE_LOG_DISTANCE)])
    amps = np.bincount(group, weights=amp)
    logs = np.bincount(group, weights=amp * log_t) / amps
    first = np.concatenate([[True], np.diff(group) > 0])
    logs = np.where(np.bincount(group) == 1, log_t[first], logs)  # single terms keep their time exactly
    return amps, np.exp(logs)


def negligible(amplitude: np.ndarray, reference: float) -> np.ndarray:
    """Mask of the amplitudes at most ``NEGLIGIBLE`` times ``reference`` (the long-term modulus for
    relaxation terms, 1 for creep amplitudes kappa): such a term changes the modulus by less than
    ``NEGLIGIBLE`` relative at every frequency, and its partner time cannot be resolved from its own."""
    return np.asarray(amplitude, dtype=float) <= NEGLIGIBLE * reference


def _stable_ratio(c_eff: float, what: str) -> None:
    if not (math.isfinite(c_eff) and c_eff <= MAX_MODULUS_RATIO):
        raise ValueError(f"{what} = {c_eff:.4g}: beyond {MAX_MODULUS_RATIO:.0e}, where the conversion's "
                         "amplitudes (up to c_eff each) and the two Hertz scales of the contact "
                         "(instantaneous and long-term, c_eff^(1/3) apart) cannot both be resolved in double "
                         "precision")


def relaxation_to_creep(series: RelaxationSeries, nu: float) -> Material:
    """The creep-form :class:`~bem.material.viscoelastic.Material` equal to a relaxation series (exact;
    module docstring).

    ``E`` of the result is ``E(0)``, its ``E_long`` is ``E_inf``; ``nu`` is Poisson's ratio (constant).
    Terms with ``E_i / E_inf <= NEGLIGIBLE`` are left out (:func:`negligible`; list them with
    :func:`split_negligible`). Raises ``ValueError`` when ``E(0)/E_inf`` exceeds ``MAX_MODULUS_RATIO``.
    """
    E = series.E
    drop = negligible(E, series.E_inf)
    amps, taus = _merged(np.where(drop, 0.0, E), series.tau)
    E0 = series.E_inf + float(np.sum(amps))
    if len(amps) == 0:
        return Material(E=E0, nu=nu, terms=())
    w = amps / series.E_inf
    c_eff = 1.0 + float(np.sum(w))
    _stable_ratio(c_eff, "E(0)/E_inf")
    roots = secular_roots(np.log(taus), w, "creep")  # zeros at ln lambda_j
    kappa = (c_eff / roots.slope)[::-1]  # terms by time, descending
    lam = np.exp(roots.log_time)[::-1]
    keep = kappa > 0.0
    terms = tuple(CreepTerm(k=float(kj / lj), lam=float(lj)) for kj, lj in zip(kappa[keep], lam[keep],
                                                                               strict=True))
    return Material(E=E0, nu=nu, terms=terms)


def split_negligible(series: RelaxationSeries) -> tuple[RelaxationSeries, tuple[RelaxationTerm, ...]]:
    """The series without its negligible terms (``E_i / E_inf <= NEGLIGIBLE``) and those terms."""
    drop = negligible(series.E, series.E_inf)
    kept = tuple(t for t, d in zip(series.terms, drop, strict=True) if not d)
    gone = tuple(t for t, d in zip(series.terms, drop, strict=True) if d)
    return RelaxationSeries(series.E_inf, kept), gone


def creep_to_relaxation(material: Material) -> RelaxationSeries:
    """The relaxation series equal to a creep-form material (exact inverse of :func:`relaxation_to_creep`).

    Creep amplitudes ``kappa_j <= NEGLIGIBLE`` are left out. Raises ``ValueError`` when ``c_eff`` exceeds
    ``MAX_MODULUS_RATIO``.
    """
    kap = material.kappa
    kap, lams = _merged(np.where(negligible(kap, 1.0), 0.0, kap), material.lam)
    E = material.E
    if len(kap) == 0:
        return RelaxationSeries(E_inf=E, terms=())
    c_eff = 1.0 + float(np.sum(kap))
    _stable_ratio(c_eff, "c_eff")
    roots = secular_roots(np.log(lams), kap, "relax")  # zeros at ln tau_i
    amp = (E / roots.slope)[::-1]  # terms by time, descending
    tau = np.exp(roots.log_time)[::-1]
    keep = amp > 0.0
    terms = tuple(RelaxationTerm(E=float(a), tau=float(t)) for a, t in zip(amp[keep], tau[keep], strict=True))
    return RelaxationSeries(E_inf=E / c_eff, terms=terms)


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
