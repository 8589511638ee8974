"""DMA master-curve files (``[material] dma = "file.csv"``): reading and checking.

Format (docs/scene-reference.md, "DMA files"): UTF-8 text (a BOM is allowed), comma-separated; lines starting
with ``#`` and blank lines are ignored; the first other line is the header, then one row per frequency.
Required columns, in any order (extra columns are ignored, names are case-insensitive; every row has
one value per header column):

* ``frequency [Hz]`` or ``frequency [rad/s]`` (parentheses also accepted): the frequency and its unit;
  the unit is mandatory. The master curve's time unit is therefore the **second**: the fitted relaxation
  times are in seconds and the scene's velocity must be in length/second.
* ``E_storage`` and ``E_loss``, optionally followed by a unit in brackets (``E_storage [MPa]``): the
  moduli in the scene's stress unit (the bracket is recorded, not converted).

The curve is at the reference temperature of ``[material.wlf]`` / ``[material.arrhenius]``. Checks: at least
``MIN_POINTS`` rows, every value a finite number, frequency > 0 and no frequency twice (rows in any order:
a master curve built from shifted isotherms interleaves them), E_storage > 0 and E_loss > 0 (the fit
weights each point by 1/modulus). The file must be a regular file of at most ``MAX_DMA_BYTES``
(:func:`elastowear.scene.input_files.check_input_file`). Problems raise
:class:`MasterCurveError` naming the file, the line and the problem.
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from elastowear.errors import SceneError
from elastowear.scene.input_files import MAX_DMA_BYTES, read_input_bytes

#: Fewest data rows a master curve may have.
MIN_POINTS = 5
#: Frequency units (as written in the header, lower case) and their factor to rad/s.
FREQUENCY_UNITS: dict[str, float] = {"hz": 2.0 * math.pi, "rad/s": 1.0}
_HEADER = re.compile(r"^\s*([A-Za-z_']+)\s*(?:[\[(]\s*([^\])]*?)\s*[\])])?\s*$")


class MasterCurveError(ValueError):
    """A master-curve file that cannot be used; the message names the file and the problem."""


@dataclass(frozen=True)
class MasterCurve:
    """A checked master curve: ``omega`` (rad/s, ascending), ``storage``/``loss`` moduli (stress units)."""

    path: str
    omega: np.ndarray
    storage: np.ndarray
    loss: np.ndarray
    frequency_unit: str
    modulus_unit: str | None

    def as_dict(self) -> dict[str, object]:
        return {"file": self.path, "points": int(len(self.omega)), "frequency_unit": self.frequency_unit,
                "modulus_unit": self.modulus_unit,
                "omega_range": [float(self.omega[0]), float(self.omega[-1])]}


def read_master_curve(path: str | Path) -> MasterCurve:
    """Read and check a master-curve CSV (module docstring); :class:`MasterCurveError` on any problem."""
    p = Path(path)
    name = str(p)

    def fail(problem: str) -> MasterCurveError:
        return MasterCurveError(f"DMA file {name!r}: {problem}")

    try:
        raw = read_input_bytes(p, "DMA file", MAX_DMA_BYTES)
    except SceneError as exc:
        raise MasterCurveError(str(exc)) from None
    try:
        text = raw.decode("utf-8-sig")  # a leading BOM (spreadsheet exports) is dropped
    except UnicodeDecodeError as exc:
        raise fail(f"cannot be read ({exc})") from None
    rows = [(i + 1, r) for i, r in enumerate(csv.reader(text.splitlines()))
            if r and any(c.strip() for c in r) and not r[0].lstrip().startswith("#")]
    if not rows:
        raise fail("empty (no header line)")
    header_line, header = rows[0]
    columns: dict[str, tuple[int, str | None]] = {}
    for j, cell in enumerate(header):
        m = _HEADER.match(cell)
        if m:
            columns.setdefault(m.group(1).lower(), (j, m.group(2)))
    missing = [c for c in ("frequency", "e_storage", "e_loss") if c not in columns]
    if missing:
        raise fail(f"line {header_line}: missing column(s) {', '.join(missing)} in the header "
                   f"{','.join(header)!r}; required: 'frequency [Hz]' or 'frequency [rad/s]', 'E_storage', "
                   "'E_loss'")
    unit = (columns["frequency"][1] or "").strip()
    if unit.lower() not in FREQUENCY_UNITS:
        raise fail(f"line {header_line}: frequency unit {unit!r} not allowed; write the header as "
                   "'frequency [Hz]' or 'frequency [rad/s]'")
    idx = [columns[c][0] for c in ("frequency", "e_storage", "e_loss")]
    data = []
    for line, r in rows[1:]:
        if len(r) != len(header):
            raise fail(f"line {line}: {len(r)} columns, the header (line {header_line}) has {len(header)}: "
                       f"{','.join(r)!r}; every row must have one value per header column")
        try:
            values = [float(r[j]) for j in idx]
        except (IndexError, ValueError):
            raise fail(f"line {line}: expected numbers in the frequency, E_storage and E_loss columns, got "
                       f"{','.join(r)!r}") from None
        if not all(math.isfinite(v) for v in values):
            raise fail(f"line {line}: non-finite value in {','.join(r)!r}")
        data.append((line, *values))
    if len(data) < MIN_POINTS:
        raise fail(f"too few points: {len(data)} data rows, at least {MIN_POINTS} needed")
    arr = np.array([d[1:] for d in data])
    lines = [d[0] for d in data]
    for k, col in ((0, "frequency"), (1, "E_storage"), (2, "E_loss")):
        bad = np.flatnonzero(~(arr[:, k] > 0.0))
        if bad.size:
            value = float(arr[bad[0], k])
            what = "negative" if value < 0 else "zero"
            raise fail(f"line {lines[bad[0]]}: {col} = {value!r} is {what}; {col} must be > 0")
    order = np.argsort(arr[:, 0], kind="stable")  # any row order: master curves interleave isotherms
    repeat = np.flatnonzero(np.diff(arr[order, 0]) == 0.0)
    if repeat.size:
        first, again = sorted((lines[order[repeat[0]]], lines[order[repeat[0] + 1]]))
        raise fail(f"line {again}: frequency {float(arr[order[repeat[0]], 0])!r} repeats line {first}: each "
                   "frequency once (rows in any order)")
    units = {u for u in (columns["e_storage"][1], columns["e_loss"][1]) if u is not None}
    if len(units) > 1:
        raise fail(f"line {header_line}: E_storage and E_loss in different units "
                   f"({', '.join(sorted(units))}); give both in the scene's stress unit")
    arr = arr[order]
    return MasterCurve(path=name, omega=arr[:, 0] * FREQUENCY_UNITS[unit.lower()], storage=arr[:, 1],
                       loss=arr[:, 2], frequency_unit=unit,
                       modulus_unit=units.pop() if len(units) == 1 else None)


def prony_misfit(curve: MasterCurve, E_inf: float, moduli: np.ndarray, taus: np.ndarray
                 ) -> tuple[float, float]:
    """Largest relative errors ``max_n |E'_model/E'_n - 1|`` and ``max_n |E''_model/E''_n - 1|``
    (dimensionless) of the relaxation series ``E(t) = E_inf + sum_i E_i exp(-t/tau_i)`` (``E_inf``,
    ``moduli`` in the curve's stress unit, ``taus`` in seconds) at the curve's frequencies, from the
    series' storage and loss moduli ``E' = E_inf + sum_i E_i (w tau_i)^2/(1 + (w tau_i)^2)``,
    ``E'' = sum_i E_i w tau_i/(1 + (w tau_i)^2)`` (w in rad/s)."""
    wt = curve.omega[:, None] * np.asarray(taus, dtype=float)[None, :]
    e = np.asarray(moduli, dtype=float)[None, :]
    storage = E_inf + (e * wt**2 / (1.0 + wt**2)).sum(axis=1)
    loss = (e * wt / (1.0 + wt**2)).sum(axis=1)
    return (float(np.max(np.abs(storage / curve.storage - 1.0))),
            float(np.max(np.abs(loss / curve.loss - 1.0))))


def write_master_curve(path: str | Path, frequency: np.ndarray, storage: np.ndarray, loss: np.ndarray,
                       unit: str = "Hz", modulus_unit: str | None = None) -> None:
    """Write a master curve in the format :func:`read_master_curve` reads (for examples and tests)."""
    mu = f" [{modulus_unit}]" if modulus_unit else ""
    lines = [f"frequency [{unit}],E_storage{mu},E_loss{mu}"]
    lines += [f"{f!r},{s!r},{lo!r}" for f, s, lo in zip(np.asarray(frequency, float).tolist(),
                                                        np.asarray(storage, float).tolist(),
                                                        np.asarray(loss, float).tolist(), strict=True)]
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")
