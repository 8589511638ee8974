"""Time-temperature superposition: the shift factor ``a_T`` by which every time constant of a
thermorheologically simple material is multiplied at temperature ``T`` (relative to ``T_ref``).

``a_T = tau(T)/tau(T_ref)``: ``a_T < 1`` above ``T_ref`` (faster relaxation). Moduli are not shifted
(no vertical shift factor). The shifted material is :meth:`bem.material.viscoelastic.Material.time_shifted` /
:meth:`bem.material.prony.RelaxationSeries.time_shifted`; a steady sliding contact at speed ``V`` and
temperature
``T`` is then the contact at ``T_ref`` and speed ``a_T V`` (every result depends on ``V lambda_j``).

* WLF (Williams-Landel-Ferry): ``log10 a_T = -C1 (T - T_ref)/(C2 + T - T_ref)``, any temperature scale
  (only differences enter; ``C2`` in the same unit); valid for ``T - T_ref > -C2``.
* Arrhenius: ``ln a_T = (E_a/R)(1/T - 1/T_ref)``, ``E_a`` activation energy in J/mol, ``T`` and ``T_ref``
  absolute temperatures in kelvin, ``R = GAS_CONSTANT``.
"""

from __future__ import annotations

import math

#: Molar gas constant R (J/(mol K)), exact in the 2019 SI.
GAS_CONSTANT = 8.314462618


def wlf_log10_shift(T: float, T_ref: float, C1: float, C2: float) -> float:
    """``log10 a_T`` from WLF (temperatures and ``C2`` in one scale, ``C1`` dimensionless).

    Raises ``ValueError`` outside the WLF domain ``T - T_ref > -C2``.
    """
    dT = T - T_ref
    if not C2 + dT > 0.0:
        raise ValueError(f"T - T_ref = {dT!r} <= -C2 = {-C2!r}: outside the WLF domain (C2 + T - T_ref > 0)")
    return -C1 * dT / (C2 + dT)


def arrhenius_log10_shift(T: float, T_ref: float, activation_energy: float) -> float:
    """``log10 a_T`` from Arrhenius (``T``, ``T_ref`` in kelvin, > 0; ``activation_energy`` in J/mol)."""
    if not (T > 0.0 and T_ref > 0.0):
        raise ValueError(f"T = {T!r}, T_ref = {T_ref!r}: Arrhenius needs absolute temperatures (K) > 0")
    return activation_energy / GAS_CONSTANT * (1.0 / T - 1.0 / T_ref) / math.log(10.0)


def shift_factor(log10_a_T: float) -> float:
    """``a_T = 10**log10_a_T``; ``ValueError`` when it over- or underflows a double."""
    if not abs(log10_a_T) < 300.0:
        raise ValueError(f"log10 a_T = {log10_a_T!r}: the shift factor over- or underflows "
                         "(|log10 a_T| >= 300)")
    return 10.0**log10_a_T
