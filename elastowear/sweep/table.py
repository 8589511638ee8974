"""The results of a sweep: one table of the summary figures and the family plots.

Everything here is read back from the case directories (``OUT/cases/<id>/summary.json``,
``error.json``, ``stress_profile.csv``, ``wear_curve.csv``), never from the run in memory, so a resumed
sweep gives the same table as an uninterrupted one.

* ``sweep.csv`` (and ``sweep.parquet`` when pyarrow is importable): one row per case in sweep order,
  columns :data:`LEAD`, the varied keys (dotted names; lists and tables as compact JSON), then
  :data:`FIGURES` and ``load_share_<i>`` (load of asperity i over the total load). Empty cells where a
  figure was not computed or the case failed. Run times are not in the table (a recomputed case would
  change it); they are in ``sweep.json``.
* Family plots (PNG): ``stress_profile_by_velocity.png``, ``stress_profile_by_c.png``,
  ``wear_curve_by_velocity.png``, ``wear_curve_by_c.png``: curves labelled by the sliding velocity
  (``sliding.velocity``) or the effective ratio c = E/E_long (``derived.c_eff``); one panel per combination
  of the other varied keys, in sweep order (three to a row, a fixed layout: :data:`MARGINS`). A family is
  drawn when at least two of its values have the curve.

:func:`write_outputs` writes the table, then each plot (a failed plot is reported, the rest written; the
plots may be shared with forked copies of the process, :mod:`elastowear.runtime.forked`);
:func:`warm_outputs` loads what the first table and plot of a process need, in advance.
"""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from elastowear.output.files import write_text_atomic
from elastowear.runtime.forked import map_forked
from elastowear.sweep.spec import Case

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: First columns of the table.
LEAD = ("case", "id", "status", "error")
#: Summary figures: column -> (summary section, key).
FIGURES: dict[str, tuple[str, str]] = {
    "friction_coefficient": ("contact", "friction_coefficient"),
    "approach": ("contact", "approach"),
    "max_pressure": ("contact", "max_pressure"),
    "max_reduced_stress_over_E_long": ("stress", "max_reduced_stress_over_E_long"),
    "depth_of_max": ("stress", "depth_of_max"),
    "incubation_path": ("wear", "incubation_path"),
    "first_layer_thickness": ("wear", "first_layer_thickness"),
    "steady_rate": ("wear", "steady_rate"),
    "steady_rate_estimate": ("wear", "steady_rate_estimate"),
}
#: Family name -> (varied keys that set it, legend symbol); values from :func:`family_value`.
FAMILIES: dict[str, tuple[frozenset[str], str]] = {
    "velocity": (frozenset({"sliding.velocity"}), "V"),
    "c": (frozenset({"material.c", "material.creep"}), "c"),
}
#: Curve kinds: name -> (file in a case dir, x column, y column).
CURVES: dict[str, tuple[str, str, str]] = {
    "stress_profile": ("stress_profile.csv", "sigma_tilde", "depth"),
    "wear_curve": ("wear_curve.csv", "path", "wear"),
}
#: The family plots: (curve kind, family), each drawn by :func:`family_plot`.
FAMILY_PLOTS: tuple[tuple[str, str], ...] = tuple((kind, family) for kind in CURVES for family in FAMILIES)
DPI = 130
#: Width and height (inches) of one panel of a family plot, its labels included.
PANEL_SIZE = (4.6, 3.8)
#: Margins of a family plot (inches): left of each panel (tick labels of up to about seven characters at
#: 10 pt and the y label), right of the last column, below each panel (tick labels and a two-line x label:
#: mathtext with a limit under max), above the panels (the figure's title) and above each panel (its
#: title, when there are panels). A fixed layout: matplotlib's constrained layout measured every text's
#: extent in an extra draw, about half of each plot's time (cProfile of :func:`family_plot`).
MARGINS = {"left": 0.78, "right": 0.18, "bottom": 0.62, "top": 0.42, "title": 0.28}


def panel_grid(fig: Figure, nrows: int, ncols: int, titled: bool) -> dict[str, float]:
    """The ``gridspec_kw`` (figure fractions) that place ``nrows`` x ``ncols`` panels in ``fig`` with
    :data:`MARGINS` (inches) around each; ``titled``: room for a title above each panel."""
    width, height = fig.get_size_inches()
    m = MARGINS
    above = m["title"] if titled else 0.0
    wgap, hgap = m["left"] + m["right"], m["bottom"] + above
    ax_w = (width - m["left"] - m["right"] - (ncols - 1) * wgap) / ncols
    ax_h = (height - m["top"] - above - m["bottom"] - (nrows - 1) * hgap) / nrows
    return {"left": m["left"] / width, "right": 1.0 - m["right"] / width, "bottom": m["bottom"] / height,
            "top": 1.0 - (m["top"] + above) / height, "wspace": wgap / ax_w, "hspace": hgap / ax_h}


@dataclass(frozen=True)
class CaseResult:
    """What a case directory holds: ``status`` "ok" (summary.json), "failed" (error.json) or "missing"."""

    case: Case
    status: str
    summary: dict[str, Any] | None
    error: str | None
    path: Path


def read_result(case: Case, cases_dir: Path) -> CaseResult:
    """The state of one case on disk (a finished case is one whose ``summary.json`` exists)."""
    path = cases_dir / case.id
    if (path / "summary.json").is_file():
        return CaseResult(case, "ok", json.loads((path / "summary.json").read_text("utf-8")), None, path)
    if (path / "error.json").is_file():
        err = json.loads((path / "error.json").read_text("utf-8"))
        return CaseResult(case, "failed", None, f"{err['type']}: {err['message']}", path)
    return CaseResult(case, "missing", None, None, path)


def _cell(value: Any) -> Any:
    """A table cell: numbers and strings as they are, None as None, lists and tables as compact JSON."""
    if isinstance(value, (list, tuple, Mapping)):
        return json.dumps(value, separators=(",", ":"))
    return value


def rows(results: Sequence[CaseResult], varied: Sequence[str]) -> list[dict[str, Any]]:
    """The table as a list of rows (dicts with the same keys, in column order)."""
    shares = max((len(r.summary["contact"]["asperities"]) for r in results
                  if r.summary is not None and r.summary.get("contact")), default=0)
    out = []
    for r in results:
        row: dict[str, Any] = {"case": r.case.index, "id": r.case.id, "status": r.status, "error": r.error}
        row.update({k: _cell(r.case.values[k]) for k in varied})
        s = r.summary or {}
        for col, (section, key) in FIGURES.items():
            row[col] = (s.get(section) or {}).get(key)
        contact = s.get("contact") or {}
        asp = contact.get("asperities") or []
        total = sum(a["load"] for a in asp)
        for i in range(shares):
            row[f"load_share_{i}"] = asp[i]["load"] / total if i < len(asp) and total > 0 else None
        out.append(row)
    return out


def _csv_text(table: Sequence[Mapping[str, Any]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    if table:
        w.writerow(list(table[0]))
    for row in table:
        w.writerow(["" if v is None else (repr(v) if isinstance(v, float) else v) for v in row.values()])
    return buf.getvalue()


def write_table(out: Path, table: Sequence[Mapping[str, Any]]) -> list[str]:
    """``sweep.csv`` always, ``sweep.parquet`` if pyarrow is importable (both atomic); the names written."""
    write_text_atomic(out / "sweep.csv", _csv_text(table))
    written = ["sweep.csv"]
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return written
    tmp = out / f".sweep.parquet.{os.getpid()}.tmp"
    try:
        pq.write_table(pa.Table.from_pylist([dict(r) for r in table]), tmp)
        os.replace(tmp, out / "sweep.parquet")
    finally:
        tmp.unlink(missing_ok=True)
    return written + ["sweep.parquet"]


# -- family plots ---------------------------------------------------------------------------------------
def family_value(summary: Mapping[str, Any], family: str) -> float:
    """The resolved velocity or c_eff of a finished case."""
    if family == "velocity":
        return float(summary["scene"]["sliding"]["velocity"])
    return float(summary["derived"]["c_eff"])


def _read_curve(path: Path, xcol: str, ycol: str) -> tuple[np.ndarray, np.ndarray] | None:
    if not path.is_file():
        return None
    with path.open(newline="", encoding="utf-8") as fh:
        data = list(csv.DictReader(fh))
    return (np.array([float(d[xcol]) for d in data]), np.array([float(d[ycol]) for d in data]))


def _save(fig: Figure, path: Path) -> None:
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.png")
    try:
        fig.savefig(tmp, format="png")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


#: Curves of one family plot: panel title -> [(family value, x, y)] (:func:`family_plot`).
Panels = dict[str, list[tuple[float, np.ndarray, np.ndarray]]]


def family_plot(out: Path, results: Sequence[CaseResult], varied: Sequence[str], kind: str,
                family: str, title: str) -> str | None:
    """Draw ``<kind>_by_<family>.png`` (see the module doc); the file name, or None if not drawn."""
    fname, xcol, ycol = CURVES[kind]
    keys, _ = FAMILIES[family]
    others = [k for k in varied if k not in keys]
    panels: Panels = {}
    for r in results:
        curve = _read_curve(r.path / fname, xcol, ycol) if r.summary is not None else None
        if curve is None:
            continue
        assert r.summary is not None  # a case without a summary has no curve
        panel = ", ".join(f"{k} = {_cell(r.case.values[k])}" for k in others)
        panels.setdefault(panel, []).append((family_value(r.summary, family), *curve))
    if not any(len({v for v, _, _ in curves}) >= 2 for curves in panels.values()):
        return None
    name = f"{kind}_by_{family}.png"
    _save(_figure(panels, kind, family, title), out / name)
    return name


def _figure(panels: Panels, kind: str, family: str, title: str) -> Figure:
    """The figure of one family plot: a panel per entry of ``panels`` (three to a row)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # only when a plot is drawn
    from matplotlib.figure import Figure

    symbol = FAMILIES[family][1]
    ncols = min(3, len(panels))
    nrows = -(-len(panels) // ncols)
    fig = Figure(figsize=(PANEL_SIZE[0] * ncols, PANEL_SIZE[1] * nrows + 0.4), dpi=DPI)
    FigureCanvasAgg(fig)
    spec = fig.add_gridspec(nrows, ncols, **panel_grid(fig, nrows, ncols, titled=any(panels)))
    for i, (panel, curves) in enumerate(panels.items()):
        ax = fig.add_subplot(spec[i // ncols, i % ncols])
        values = sorted({v for v, _, _ in curves})
        colours = dict(zip(values, _colours(len(values)), strict=True))
        for v, x, y in sorted(curves, key=lambda c: c[0]):
            ax.plot(x, y, color=colours[v], lw=1.6, label=f"{symbol} = {v:g}")
        if kind == "stress_profile":
            ax.invert_yaxis()
            ax.set_xlim(left=0.0)
            ax.set_xlabel(r"$\tilde\sigma_p = \max_x \sigma_p / E_{long}$")
            ax.set_ylabel("depth z")
        else:
            ax.set_xlabel(r"friction path $S' = g N \Delta t L'$")
            ax.set_ylabel("wear displacement h")
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
        if panel:  # at a fixed height (y): its automatic placement measured the tick labels at every draw
            ax.set_title(panel, fontsize="medium", y=1.0)
    what = "reduced-stress profile" if kind == "stress_profile" else "wear curve"
    fig.suptitle(f"{title}: {what} by {'velocity' if family == 'velocity' else 'c = E/E_long'}",
                 y=1.0 - 0.08 / fig.get_size_inches()[1])
    return fig


def warm_outputs() -> None:
    """Write a one-row table to Parquet and draw every kind of family plot on made-up curves, all in
    memory: imports pyarrow (if importable) and matplotlib, and loads what the first real plot of a process
    would (fonts, the mathtext parser of the axis labels, the PNG writer).
    :func:`elastowear.sweep.run.run_sweep`
    calls it in a background thread while the cases run on worker processes, so that the command writes
    the outputs afterwards without that start-up (measured: the first plot in a process 1.0-1.8 s, later
    ones 0.15-0.45 s; pyarrow's import 0.07-0.12 s)."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        pass
    else:
        pq.write_table(pa.Table.from_pylist([{"case": 0, "approach": 1.0, "error": None}]),
                       pa.BufferOutputStream())
    x = np.linspace(0.0, 1.0, 5)
    for kind in CURVES:  # the families differ only in their legend symbols
        panels: Panels = {"key = 1": [(v, x, v * x) for v in (1.0, 2.0)]}
        _figure(panels, kind, next(iter(FAMILIES)), "warm-up").savefig(io.BytesIO(), format="png")


def write_outputs(out: Path, results: Sequence[CaseResult], varied: Sequence[str], title: str,
                  processes: int = 1) -> tuple[list[str], list[str]]:
    """The table (:func:`write_table`), then every family plot (:data:`FAMILY_PLOTS`), the plots shared
    with up to ``processes`` - 1 forked copies of this process (:func:`elastowear.runtime.forked.map_forked`,
    by
    their panel counts). A plot that fails is reported and the others are still drawn (the table, written
    first, and the manifest do not depend on them). Returns the file names written (plots in
    :data:`FAMILY_PLOTS` order) and one ``"<file>: <Type>: <message>"`` per failed plot."""
    files = write_table(out, rows(results, varied))

    def draw(plot: tuple[str, str]) -> tuple[str | None, str | None]:
        kind, family = plot
        try:
            return family_plot(out, results, varied, kind, family, title), None
        except Exception as exc:  # a figure is a view of the table: its failure must not lose the rest
            return None, f"{kind}_by_{family}.png: {type(exc).__name__}: {exc}"

    def lost(pid: int) -> None:  # a killed child's temporary files (:func:`_save`)
        for tmp in out.glob(f".*.{pid}.tmp.png"):
            tmp.unlink(missing_ok=True)

    weights = [_panel_count(results, varied, family) for _, family in FAMILY_PLOTS]
    drawn = map_forked(draw, FAMILY_PLOTS, processes, weights, lost)
    files += [name for name, _ in drawn if name is not None]
    return files, [err for _, err in drawn if err is not None]


def _panel_count(results: Sequence[CaseResult], varied: Sequence[str], family: str) -> int:
    """Panels of a family plot (:func:`family_plot`): the combinations of the other varied keys."""
    others = [k for k in varied if k not in FAMILIES[family][0]]
    return len({tuple(_cell(r.case.values[k]) for k in others) for r in results})


def _colours(n: int) -> list[tuple[float, ...]]:
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    return [tuple(cmap(0.85 * i / max(1, n - 1))) for i in range(n)]


