"""Records of the validation report and the error estimates the tolerances are built from.

A :class:`Check` is one number compared with a reference, with a tolerance and a sentence saying where the
tolerance comes from (``basis``). A :class:`Figure` is one item of the report: a PNG (or a table), its
checks, a written comparison, and the command that reproduces it.

Tolerance rules used throughout (stated in the report next to every check):

* **Richardson** (:func:`richardson_estimate`): the discretisation error of a quantity ``q_h`` computed
  on a grid of size ``h`` and on ``2h`` is estimated as ``|q_h - q_2h| / (2^p - 1)`` with ``p`` the
  theoretical order (guarded by the next coarser pair, see there). The tolerance is :data:`SAFETY` times
  that estimate: on pre-asymptotic grids the observed error can exceed the estimate by a factor up to
  about ``2^(p_obs - p)``, i.e. below 2 for the grids used.
* **Order** (:func:`fitted_order`): the least-squares slope of ``log(error)`` against ``log(h)`` over the
  refinement study must not fall more than :data:`ORDER_SLACK` below the theoretical order (the bias of
  the slope from the ``O(h^(p+1))`` term over a factor-4 refinement from about 12 cells across a contact).
* **Exact** results (identities of the discretisation, solver outputs): a multiple of the solver
  tolerance or of the rounding error, given in the check's basis.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

#: Factor between a Richardson error estimate and the tolerance derived from it.
SAFETY = 2.0
#: Allowed shortfall of a fitted convergence order below the theoretical order.
ORDER_SLACK = 0.3


@dataclass
class Check:
    """One compared number.

    ``value``: what was computed; ``reference``: what it is compared with (``None`` for a property);
    ``error``: the measured error in the unit named by ``unit`` (e.g. "relative", "p0", "a", "order");
    ``tolerance``: the largest acceptable error; ``basis``: where the tolerance comes from.
    ``kind``: ``"max"`` (pass when error <= tolerance) or ``"min"`` (pass when error >= tolerance, for
    fitted orders and other lower bounds).
    """

    name: str
    value: float
    reference: float | None
    error: float
    tolerance: float
    basis: str
    unit: str = "relative"
    kind: str = "max"

    @property
    def passed(self) -> bool:
        """Whether the check holds (a NaN or infinite error never passes)."""
        if not math.isfinite(self.error):
            return False
        return self.error <= self.tolerance if self.kind == "max" else self.error >= self.tolerance

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        d["passed"] = self.passed
        return {k: _json_number(v) for k, v in d.items()}


def holds(name: str, condition: bool, detail: str, basis: str) -> Check:
    """A yes/no property as a check: error 0 when it holds, 1 when it does not; tolerance 0."""
    return Check(
        name,
        float(bool(condition)),
        None,
        0.0 if condition else 1.0,
        0.0,
        f"{detail}; {basis}",
        unit="property",
    )


@dataclass
class Figure:
    """One item of the report: ``key`` (unique, used by ``--only``), ``title``, ``section``, the PNG file
    name (``None`` for a table only), the checks, a written ``text`` (Markdown), ``table`` rows (list of
    dicts, rendered as a Markdown table), ``data`` (the plotted numbers, JSON-safe) and ``command``."""

    key: str
    title: str
    section: str
    png: str | None = None
    checks: list[Check] = field(default_factory=list)
    text: str = ""
    table: list[dict[str, Any]] = field(default_factory=list)
    data: dict[str, Any] = field(default_factory=dict)
    command: str = ""
    seconds: float = 0.0

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    def to_json(self) -> dict[str, Any]:
        return {
            "key": self.key,
            "title": self.title,
            "section": self.section,
            "png": self.png,
            "command": self.command,
            "passed": self.passed,
            "seconds": self.seconds,
            "text": self.text,
            "checks": [c.to_json() for c in self.checks],
            "table": [_json_tree(row) for row in self.table],
            "data": _json_tree(self.data),
        }


def _json_number(v: Any) -> Any:
    if isinstance(v, bool | str) or v is None:
        return v
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, int | np.integer):
        return int(v)
    if isinstance(v, float | np.floating):
        v = float(v)
        return v if math.isfinite(v) else str(v)
    return v


def _json_tree(v: Any) -> Any:
    if isinstance(v, dict):
        return {str(k): _json_tree(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_json_tree(x) for x in v]
    if isinstance(v, np.ndarray):
        return _json_tree(v.tolist())
    return _json_number(v)


def richardson(q_fine: float, q_coarse: float, order: float, ratio: float = 2.0) -> float:
    """Richardson estimate of the error of ``q_fine`` (grid ``h``) from ``q_coarse`` (grid ``ratio h``)
    for a quantity converging at ``order``: ``|q_fine - q_coarse| / (ratio^order - 1)`` (unit of q)."""
    return abs(q_fine - q_coarse) / (ratio**order - 1.0)


def fitted_order(sizes: list[float] | np.ndarray, errors: list[float] | np.ndarray) -> float:
    """Least-squares slope of ``log|error|`` against ``log(size)`` (the observed convergence order; size
    is a cell size, so a positive order means the error falls as the grid is refined)."""
    s, e = np.asarray(sizes, dtype=float), np.abs(np.asarray(errors, dtype=float))
    if len(s) < 2 or np.any(e <= 0) or not np.all(np.isfinite(e)):
        return math.nan
    return float(np.polyfit(np.log(s), np.log(e), 1)[0])


def richardson_estimate(values: list[float], order: float) -> float:
    """Error estimate of the finest of ``values`` (coarsest first, grid halved each step) at the
    theoretical ``order``: the larger of the Richardson estimate of the finest pair and that of the next
    coarser pair carried to the finest grid (``/ 2^order``), so that a coincidentally small difference of
    the finest pair does not shrink the estimate (unit of the values)."""
    if len(values) < 2:
        raise ValueError("a Richardson estimate needs at least two grids")
    est = richardson(values[-1], values[-2], order)
    if len(values) >= 3:
        est = max(est, richardson(values[-2], values[-3], order) / 2.0**order)
    return est


def richardson_check(
    name: str, values: list[float], exact: float, order: float, scale: float, unit: str, what: str
) -> Check:
    """Compare the finest of ``values`` (coarsest first) with ``exact``, error in units of ``scale``,
    against SAFETY x :func:`richardson_estimate` at the theoretical ``order``; ``what`` names the grids."""
    est = richardson_estimate(values, order) / scale
    pairs = "the two finest pairs" if len(values) >= 3 else "the two grids"
    return Check(
        name,
        values[-1],
        exact,
        abs(values[-1] - exact) / scale,
        SAFETY * est,
        f"{SAFETY:g} x Richardson estimate |q_h - q_2h|/(2^p - 1) from {pairs}, p = {order:g} ({what})",
        unit,
    )


def order_check(name: str, sizes: list[float], errors: list[float], expected: float, what: str) -> Check:
    """The fitted order of ``errors`` over ``sizes`` must reach ``expected - ORDER_SLACK``."""
    p = fitted_order(sizes, errors)
    return Check(
        name,
        p,
        expected,
        p,
        expected - ORDER_SLACK,
        f"theoretical order {expected:g} minus the pre-asymptotic allowance {ORDER_SLACK:g} ({what})",
        unit="order",
        kind="min",
    )


def resolved_trend(values: list[float] | np.ndarray, direction: int, noise: float) -> tuple[bool, float]:
    """Whether ``values`` follow ``direction`` (+1 rising, -1 falling) as far as ``noise`` resolves them.

    A step against the direction is a violation only when it exceeds ``noise`` (a plateau within the
    solver tolerance is flat, not reversed), and the whole sequence must move by more than ``noise`` in the
    direction (a flat sequence shows no trend). Returns (holds, largest step against the direction), both
    in the unit of the values.
    """
    v = np.asarray(values, dtype=float)
    if v.size < 2 or not np.all(np.isfinite(v)) or not (noise >= 0 and math.isfinite(noise)):
        return False, math.inf
    steps = direction * np.diff(v)
    against = float(max(0.0, -steps.min()))
    return bool(against <= noise and direction * (v[-1] - v[0]) > noise), against


def trend_check(
    name: str, values: list[float] | np.ndarray, direction: int, noise: float, detail: str, basis: str
) -> Check:
    """:func:`resolved_trend` as a property check; the basis states the noise level it resolves."""
    ok, against = resolved_trend(values, direction, noise)
    word = "rising" if direction > 0 else "falling"
    return holds(
        name,
        ok,
        f"{detail}; largest step against the trend {against:.2g}",
        f"{basis}; {word} by more than the noise {noise:.2g} overall, no step against it above the noise",
    )


def turning_points(values: list[float] | np.ndarray, noise: float) -> int:
    """Number of changes of direction of ``values`` counted over steps larger than ``noise`` only (steps
    within the noise, as on a plateau near zero, neither start nor end a run)."""
    d = np.diff(np.asarray(values, dtype=float))
    signs = np.sign(d[np.abs(d) > noise])
    return int(np.count_nonzero(np.diff(signs) != 0))
