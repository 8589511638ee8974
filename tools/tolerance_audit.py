"""Tolerance audit: how much of each test tolerance the measured error uses, per call site.

A pytest plugin, off by default; enable it for one area at a time::

    PYTHONPATH=. PYTHONPYCACHEPREFIX=/tmp/tolaudit-pyc python -m pytest -q -p no:randomly \
        -p tools.tolerance_audit -o enable_assertion_pass_hook=true \
        --tolerance-audit=audit-bem.csv tests/bem

It wraps ``numpy.testing.assert_allclose``, the comparisons of ``pytest.approx`` objects and
``np.allclose``/``np.isclose`` called from a test file, and (with ``enable_assertion_pass_hook``) every
passing bare ``assert A < B`` whose two sides are numbers. Per call site (file:line) it records the
tolerance, the measured error (max |a - b| and max |a - b| / |b|) and their ratio: the smallest over the
elements and the calls of tolerance_i / error_i (``inf`` when the error is zero everywhere). The CSV is
written at the end of the run. ``PYTHONPYCACHEPREFIX`` keeps pytest's rewritten modules (which differ
with the pass hook) apart from the ordinary cache.

Companion commands::

    python tools/tolerance_audit.py merge audit-*.csv --md audit.md   # one table, loosest first
    python tools/tolerance_audit.py scan tests                        # bare `assert x < tol` sites

Class ``rounding``: rtol <= 1e-9 (and no wider atol) -- rounding of a quantity equal in exact arithmetic;
``method``: a discretisation or solver tolerance, which must be at most 5x the measured error unless its
comment says why (docs/testing.md, "Tolerance audit").
"""

from __future__ import annotations

import argparse
import ast
import csv
import importlib
import inspect
import math
import re
import sys
import threading
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
TESTS = str(ROOT / "tests")
#: rtol at or below this is the rounding class (an identity), above it a method tolerance.
ROUNDING_RTOL = 1e-9
FIELDS = ["site", "kind", "class", "calls", "rtol", "atol", "max_abs_err", "max_rel_err", "ratio",
          "failed", "status", "source"]
#: Words of a comment that gives the measured error (on the statement, the lines above it, or the
#: ``#:`` comment of a module constant the statement uses).
_MEASURED = re.compile(r"#.*\bmeasured\b")


@dataclass
class Site:
    """The calls of one comparison: ``ratio`` is the smallest tolerance / error seen."""

    site: str
    kind: str
    rtol: float = 0.0
    atol: float = 0.0
    calls: int = 0
    max_abs: float = 0.0
    max_rel: float = 0.0
    ratio: float = math.inf
    failed: int = 0
    source: str = ""
    cls: str = ""
    scale: float = 0.0

    def row(self) -> dict[str, str]:
        """The CSV row."""
        # against zero (scale 0) only atol acts
        rounding = (self.rtol <= ROUNDING_RTOL or self.scale == 0.0) \
            and self.atol <= ROUNDING_RTOL * (self.scale or 1.0)
        cls = self.cls or ("rounding" if rounding else "method")
        return {"site": self.site, "kind": self.kind, "class": cls, "calls": str(self.calls),
                "rtol": f"{self.rtol:.3g}", "atol": f"{self.atol:.3g}",
                "max_abs_err": f"{self.max_abs:.3g}", "max_rel_err": f"{self.max_rel:.3g}",
                "ratio": f"{self.ratio:.3g}", "failed": str(self.failed), "status": "",
                "source": self.source}


@dataclass
class Audit:
    """Every site seen in this process."""

    sites: dict[tuple[str, str], Site] = field(default_factory=dict)
    guard: threading.local = field(default_factory=threading.local)

    def record(self, site: str, kind: str, rtol: float, atol: float, actual: Any, desired: Any,
               tol: Any = None, passed: bool = True, source: str = "", cls: str = "") -> None:
        """Record one comparison of ``actual`` to ``desired`` (element tolerance ``tol``, else
        atol + rtol |desired|)."""
        try:
            a = np.asarray(actual)
            d = np.asarray(desired)
            if a.dtype.kind not in "biufc" or d.dtype.kind not in "biufc":
                return
            a, d = np.broadcast_arrays(a.astype(complex if "c" in a.dtype.kind + d.dtype.kind else float),
                                       d.astype(complex if "c" in a.dtype.kind + d.dtype.kind else float))
        except (TypeError, ValueError):
            return
        with np.errstate(all="ignore"):
            err = np.abs(a - d)
            bound = np.abs(d) * rtol + atol if tol is None else np.broadcast_to(np.asarray(tol, float),
                                                                                err.shape)
            fin = np.isfinite(err)
            err = np.where(fin, err, 0.0)
            rel = np.where(np.abs(d) > 0, err / np.abs(d), np.where(err > 0, np.inf, 0.0))
            ratio = np.where(err > 0, bound / np.where(err > 0, err, 1.0), np.inf)
        key = (site, kind)
        s = self.sites.get(key)
        if s is None:
            s = self.sites[key] = Site(site, kind, float(rtol), float(atol), source=source, cls=cls)
        s.calls += 1
        s.rtol = max(s.rtol, float(rtol))
        s.atol = max(s.atol, float(atol))
        if err.size:
            s.max_abs = max(s.max_abs, float(err.max()))
            s.max_rel = max(s.max_rel, float(rel.max()))
            s.ratio = min(s.ratio, float(ratio.min()))
            s.scale = max(s.scale, float(np.abs(d).max()))
        s.failed += 0 if passed else 1

    def write(self, path: Path) -> None:
        """The CSV, loosest (largest ratio) first."""
        rows = [s.row() for s in self.sites.values()]
        write_rows(path, rows)


AUDIT = Audit()


def write_rows(path: Path, rows: list[dict[str, str]]) -> None:
    """Write ``rows`` sorted by descending ratio (``inf`` first)."""
    rows.sort(key=lambda r: (-float(r["ratio"]), r["site"]))
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, FIELDS)
        w.writeheader()
        w.writerows(rows)


def _test_frame(depth: int = 2) -> FrameType | None:
    """The innermost frame, from ``depth`` outward, that runs a file under ``tests/``."""
    f: FrameType | None = sys._getframe(depth)
    while f is not None:
        if f.f_code.co_filename.startswith(TESTS):
            return f
        f = f.f_back
    return None


def _where(f: FrameType) -> str:
    return f"{Path(f.f_code.co_filename).relative_to(ROOT)}:{f.f_lineno}"


def _reentrant() -> bool:
    return getattr(AUDIT.guard, "depth", 0) > 0


class _Guard:
    def __enter__(self) -> None:
        AUDIT.guard.depth = getattr(AUDIT.guard, "depth", 0) + 1

    def __exit__(self, *exc: object) -> None:
        AUDIT.guard.depth -= 1


def _wrap_assert_allclose(orig: Callable[..., None]) -> Callable[..., None]:
    sig = inspect.signature(orig)

    def assert_allclose(*args: Any, **kwargs: Any) -> None:
        f = None if _reentrant() else _test_frame()
        if f is None:
            orig(*args, **kwargs)
            return
        b = sig.bind(*args, **kwargs)
        b.apply_defaults()
        p = b.arguments
        passed = False
        try:
            with _Guard():
                orig(*args, **kwargs)
            passed = True
        finally:
            AUDIT.record(_where(f), "assert_allclose", p["rtol"], p["atol"], p["actual"], p["desired"],
                         passed=passed)

    return assert_allclose


def _wrap_close(orig: Callable[..., Any], name: str) -> Callable[..., Any]:
    sig = inspect.signature(orig)

    def close(*args: Any, **kwargs: Any) -> Any:
        if _reentrant():
            return orig(*args, **kwargs)
        with _Guard():
            out = orig(*args, **kwargs)
        f = sys._getframe(1)
        if f.f_code.co_filename.startswith(TESTS):
            b = sig.bind(*args, **kwargs)
            b.apply_defaults()
            p = b.arguments
            AUDIT.record(_where(f), name, p["rtol"], p["atol"], p["a"], p["b"], passed=bool(np.all(out)))
        return out

    return close


def _approx_module() -> Any:
    """pytest's module of the approx classes (``_pytest.approx`` from pytest 9)."""
    try:
        return importlib.import_module("_pytest.approx")
    except ImportError:
        return importlib.import_module("_pytest.python_api")


def _approx_pairs(self: Any, actual: Any) -> tuple[list[Any], list[Any], list[float]]:
    ApproxScalar = _approx_module().ApproxScalar

    if isinstance(self, ApproxScalar):
        pairs = [(actual, self.expected)]
    else:
        pairs = list(self._yield_comparisons(actual))
    acts, exps, tols = [], [], []
    for act, exp in pairs:
        if isinstance(exp, (bool, str, bytes)) or exp is None:
            continue
        try:
            tol = ApproxScalar(exp, rel=self.rel, abs=self.abs, nan_ok=self.nan_ok).tolerance
            complex(act)
            complex(exp)
        except (TypeError, ValueError):
            continue
        acts.append(act)
        exps.append(exp)
        tols.append(float(tol))
    return acts, exps, tols


def _wrap_approx_eq(orig: Callable[[Any, Any], bool]) -> Callable[[Any, Any], bool]:
    def __eq__(self: Any, actual: Any) -> bool:
        if _reentrant():
            return orig(self, actual)
        with _Guard():
            out = orig(self, actual)
            f = _test_frame()
            if f is not None:
                try:
                    acts, exps, tols = _approx_pairs(self, actual)
                except Exception:  # noqa: BLE001 - an odd comparison is left to pytest
                    acts = []
                if acts:
                    # pytest's default abs (1e-12) under an explicit rel is not the test's choice
                    rel = 1e-6 if self.rel is None and self.abs is None else (self.rel or 0.0)
                    atol = (1e-12 if self.rel is None else 0.0) if self.abs is None else self.abs
                    AUDIT.record(_where(f), "approx", rel, atol, acts, exps, tol=tols, passed=bool(out))
        return out

    return __eq__


_WRAP = re.compile(r"np\.(?:float|int)\d*\(([^()]*)\)")


def _number(node: ast.expr) -> float:
    """The value of a numeric literal expression (constants and + - * / ** only)."""
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) \
            and not isinstance(node.value, bool):
        return float(node.value)
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        v = _number(node.operand)
        return -v if isinstance(node.op, ast.USub) else v
    if isinstance(node, ast.BinOp):
        a, b = _number(node.left), _number(node.right)
        ops: dict[type, Callable[[float, float], float]] = {
            ast.Add: lambda x, y: x + y, ast.Sub: lambda x, y: x - y, ast.Mult: lambda x, y: x * y,
            ast.Div: lambda x, y: x / y, ast.Pow: lambda x, y: x ** y}
        if type(node.op) in ops:
            return ops[type(node.op)](a, b)
    raise ValueError("not a number")


def _explained(expl: str) -> tuple[float, str, float] | None:
    """(A, op, B) of an explanation whose first line compares two numbers, else None."""
    line = _WRAP.sub(r"\1", expl.splitlines()[0].strip()) if expl else ""
    try:
        with warnings.catch_warnings():  # an explanation may hold a repr with stray escapes
            warnings.simplefilter("ignore")
            t = ast.parse(line, mode="eval").body
    except SyntaxError:
        return None
    if not isinstance(t, ast.Compare) or len(t.ops) != 1:
        return None
    ops = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">="}
    if type(t.ops[0]) not in ops:
        return None
    try:
        return _number(t.left), ops[type(t.ops[0])], _number(t.comparators[0])
    except (ValueError, ZeroDivisionError, OverflowError):
        return None


def pytest_addoption(parser: pytest.Parser) -> None:
    """``--tolerance-audit=PATH``: where the CSV goes."""
    parser.addoption("--tolerance-audit", default="tolerance-audit.csv",
                     help="CSV of the tolerance audit (tools/tolerance_audit.py)")


def pytest_configure(config: pytest.Config) -> None:
    """Install the wrappers before the test modules are imported."""
    python_api = _approx_module()

    np.testing.assert_allclose = _wrap_assert_allclose(np.testing.assert_allclose)
    np.allclose = _wrap_close(np.allclose, "np.allclose")
    np.isclose = _wrap_close(np.isclose, "np.isclose")
    for cls in (python_api.ApproxScalar, python_api.ApproxNumpy, python_api.ApproxMapping,
                python_api.ApproxSequenceLike):
        cls.__eq__ = _wrap_approx_eq(cls.__eq__)


def pytest_assertion_pass(item: pytest.Item, lineno: int, orig: str, expl: str) -> None:
    """A passing ``assert A < B`` between two numbers: B / A (or A / B for ``>``) is its ratio."""
    m = _explained(expl)
    if m is None or "approx" in orig or not _TOLERANCE_TEXT.search(orig):
        return
    lhs, op, rhs = m
    if lhs < 0 or rhs <= 0:
        return
    f: FrameType | None = sys._getframe(1)
    while f is not None and f.f_code.co_name != "_call_assertion_pass":
        f = f.f_back
    f = f.f_back if f is not None else None
    if f is None or not f.f_code.co_filename.startswith(TESTS):
        return
    site = f"{Path(f.f_code.co_filename).relative_to(ROOT)}:{lineno}"
    text = " ".join(orig.split())[:120]
    if op.startswith(">"):  # a lower bound (a difference the test demands): ratio value / bound
        AUDIT.record(site, "assert >", 0.0, rhs, rhs, 0.0, tol=lhs, source=text, cls="lower bound")
        return
    cls = "rounding" if _ROUNDING_TEXT.search(orig) else "method"
    AUDIT.record(site, "assert <", 0.0, rhs, lhs, 0.0, tol=rhs, source=text, cls=cls)


def pytest_unconfigure(config: pytest.Config) -> None:
    """Write the CSV."""
    if AUDIT.sites:
        AUDIT.write(Path(config.getoption("--tolerance-audit")))


#: Text of a comparison that looks like an error against a tolerance (not a count or an ordering).
_TOLERANCE_TEXT = re.compile(r"abs\(|err|diff|tol|dev|\d[eE]-\d")


#: A bare assert whose bound is rounding: a named rounding bound or a literal factor of 1e-9 or below.
_ROUNDING_TEXT = re.compile(r"EPS|eps|rounding|identity_tol|\b\d(?:\.\d+)?e-(?:9|1\d|2\d)\b")


def _is_bare_tolerance(node: ast.Assert) -> bool:
    t = node.test
    if not isinstance(t, ast.Compare) or len(t.ops) != 1:
        return False
    if not isinstance(t.ops[0], (ast.Lt, ast.LtE, ast.Gt, ast.GtE)):
        return False
    text = ast.unparse(t)
    return "approx" not in text and bool(_TOLERANCE_TEXT.search(text))


def scan(paths: list[Path]) -> list[tuple[str, str]]:
    """Every ``assert A < B`` under ``paths`` that looks like an error against a tolerance."""
    out = []
    for path in paths:
        for py in sorted(path.rglob("*.py")) if path.is_dir() else [path]:
            tree = ast.parse(py.read_text(), str(py))
            for node in ast.walk(tree):
                if isinstance(node, ast.Assert) and _is_bare_tolerance(node):
                    out.append((f"{py.resolve().relative_to(ROOT)}:{node.lineno}", ast.unparse(node.test)))
    return out


_ROUNDING_NOTE = re.compile(r"#.*\brounding\b")


def _lines(name: str, cache: dict[str, list[str]]) -> list[str]:
    if name not in cache:
        path = ROOT / name
        cache[name] = path.read_text().splitlines() if path.is_file() else []
    return cache[name]


def _near(site: str, cache: dict[str, list[str]], pattern: re.Pattern[str]) -> bool:
    """Whether ``pattern`` occurs on the statement at ``site`` or the four lines above it."""
    name, _, line = site.rpartition(":")
    k = int(line) - 1
    return any(pattern.search(t) for t in _lines(name, cache)[max(k - 4, 0): k + 2])


def _commented(site: str, cache: dict[str, list[str]]) -> bool:
    """Whether the comparison at ``site`` carries a comment giving the measured error."""
    return _near(site, cache, _MEASURED) or _constant_note(site, cache, _MEASURED)


def _constant_note(site: str, cache: dict[str, list[str]], pattern: re.Pattern[str]) -> bool:
    """Whether a module constant the statement at ``site`` uses has a ``#:`` comment matching ``pattern``."""
    name, _, line = site.rpartition(":")
    lines, k = _lines(name, cache), int(line) - 1
    for const in set(re.findall(r"\b[A-Z][A-Z_]{2,}\b", lines[k] if k < len(lines) else "")):
        for i, t in enumerate(lines):
            if t.startswith(f"{const} = "):
                j = i - 1
                while j >= 0 and lines[j].startswith("#:"):
                    if pattern.search(lines[j]):
                        return True
                    j -= 1
    return False


def status(row: dict[str, str], cache: dict[str, list[str]]) -> str:
    """rounding, lower bound, within 5x, commented (wider, with the measured error) or over 5x."""
    if row["class"] in ("rounding", "lower bound"):
        return row["class"]
    if row["class"] == "method" and (_near(row["site"], cache, _ROUNDING_NOTE)
                                     or _constant_note(row["site"], cache, _ROUNDING_NOTE)):
        return "rounding"  # a bound named a rounding bound in the comment above it or on its constant
    if float(row["ratio"]) <= 5.0:
        return "within 5x"
    return "commented" if _commented(row["site"], cache) else "over 5x"


def main(argv: list[str] | None = None) -> int:
    """``merge`` CSVs into one table (optionally markdown) or ``scan`` for bare tolerance asserts."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    m = sub.add_parser("merge")
    m.add_argument("csv", nargs="+", type=Path)
    m.add_argument("--out", type=Path, default=Path("tolerance-audit.csv"))
    m.add_argument("--md", type=Path)
    s = sub.add_parser("scan")
    s.add_argument("paths", nargs="+", type=Path)
    s.add_argument("--audited", type=Path, help="a CSV: mark the sites it evaluated")
    a = ap.parse_args(argv)
    if a.cmd == "scan":
        seen = set()
        if a.audited:
            with open(a.audited) as f:
                seen = {r["site"] for r in csv.DictReader(f)}
        for site, text in scan(a.paths):
            print(f"{'evaluated' if site in seen else 'static':9s} {site}  {text}")
        return 0
    rows: list[dict[str, str]] = []
    for p in a.csv:
        with open(p) as f:
            rows.extend(csv.DictReader(f))
    cache: dict[str, list[str]] = {}
    for r in rows:
        r["status"] = status(r, cache)
    write_rows(a.out, rows)
    if a.md:
        with open(a.md, "w") as f:
            f.write("| " + " | ".join(FIELDS) + " |\n|" + " --- |" * len(FIELDS) + "\n")
            for r in sorted(rows, key=lambda r: (-float(r["ratio"]), r["site"])):
                f.write("| " + " | ".join(r[k].replace("|", "\\|") for k in FIELDS) + " |\n")
    counts = {k: sum(r["status"] == k for r in rows)
              for k in ("rounding", "lower bound", "within 5x", "commented", "over 5x")}
    print(f"{len(rows)} sites: " + ", ".join(f"{v} {k}" for k, v in counts.items()))
    for r in rows:
        if r["status"] == "over 5x":
            print(f"  over 5x: {r['site']} ({r['kind']}, ratio {r['ratio']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
