"""Coverage-based test selection for the mutation driver (tools/mutation/run.py): which tests execute a line.

Each package's tests run once under coverage with one context per test (pytest-cov's
``--cov-context=test``; subprocesses are measured too, coverage's ``patch = subprocess``, and charged to the
test that started them); the map line -> tests is cached in ``.mutation-cache/PACKAGE.json`` and rebuilt
when the sources change (only the test files that changed are run again when only tests change). A mutant
then runs only against the tests that execute the statement it changes. Two kinds of line are invisible to
coverage and fall back to the tests that import the module: the bodies of numba-compiled functions
(``@nb.njit``: machine code, no Python line events) and lines that run only while modules are imported or
tests collected (module constants, ``def`` lines with their defaults, decorators), which no single test owns.
A line that no test executes and that is neither of those gets no tests: the mutant is a survivor.
"""

from __future__ import annotations

import ast
import difflib
import functools
import hashlib
import json
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

PHASES = ("|setup", "|run", "|teardown")


@dataclass
class CoverageMap:
    """``lines[path][line]`` = the node ids of the tests executing it; ``setup[path][line]`` those whose
    fixture setup or teardown executes it; ``import_only[path]`` the lines run with no test active;
    ``fixtures[nodeid]`` its fixtures wider than a function; ``failed`` tests failing on the unmutated
    copy (never selected)."""

    lines: dict[str, dict[int, set[str]]] = field(default_factory=dict)
    setup: dict[str, dict[int, set[str]]] = field(default_factory=dict)
    import_only: dict[str, set[int]] = field(default_factory=dict)
    fixtures: dict[str, list[str]] = field(default_factory=dict)
    failed: set[str] = field(default_factory=set)
    order: list[str] = field(default_factory=list)

    def to_json(self) -> dict:
        def enc(d: dict[str, dict[int, set[str]]]) -> dict:
            return {p: {str(k): sorted(v) for k, v in m.items()} for p, m in d.items()}
        return {"lines": enc(self.lines), "setup": enc(self.setup),
                "import_only": {p: sorted(v) for p, v in self.import_only.items()},
                "fixtures": self.fixtures, "failed": sorted(self.failed), "order": self.order}

    @classmethod
    def from_json(cls, d: dict) -> CoverageMap:
        def dec(x: dict) -> dict[str, dict[int, set[str]]]:
            return {p: {int(k): set(v) for k, v in m.items()} for p, m in x.items()}
        return cls(dec(d["lines"]), dec(d["setup"]), {p: set(v) for p, v in d["import_only"].items()},
                   d["fixtures"], set(d["failed"]), d["order"])

    def drop_files(self, files: set[str]) -> None:
        """Forget every test of ``files`` (before they are measured again)."""
        def mine(n: str) -> bool:
            return n.split("::")[0] in files
        for d in (self.lines, self.setup):
            for m in d.values():
                for k in list(m):
                    m[k] = {n for n in m[k] if not mine(n)}
        self.fixtures = {n: f for n, f in self.fixtures.items() if not mine(n)}
        self.failed = {n for n in self.failed if not mine(n)}
        self.order = [n for n in self.order if not mine(n)]

    def merge(self, other: CoverageMap) -> None:
        for mine, theirs in ((self.lines, other.lines), (self.setup, other.setup)):
            for p, m in theirs.items():
                for k, v in m.items():
                    mine.setdefault(p, {}).setdefault(k, set()).update(v)
        for p, s in other.import_only.items():
            self.import_only.setdefault(p, set()).update(s)
        self.fixtures.update(other.fixtures)
        self.failed |= other.failed
        self.order += [n for n in other.order if n not in set(self.order)]


def _digest(paths: list[Path], root: Path) -> str:
    h = hashlib.sha256()
    for p in paths:
        h.update(str(p.relative_to(root)).encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


def fingerprints(root: Path, packages: tuple[str, ...], test_dirs: list[str]) -> tuple[str, dict[str, str]]:
    """(digest of the sources and of the test areas' helper files, {test file: digest})."""
    src = sorted(f for r in packages for f in (root / r).rglob("*.py") if "__pycache__" not in f.parts)
    tests = sorted(f for d in test_dirs for f in (root / d).rglob("test_*.py"))
    helpers = sorted(f for d in test_dirs for f in (root / d).rglob("*.py")
                     if not f.name.startswith("test_") and "__pycache__" not in f.parts)
    helpers += sorted(root.joinpath("tests").glob("*.py"))
    return (_digest(src + helpers, root),
            {str(f.relative_to(root)): _digest([f], root) for f in tests})


def measure(box: Path, source: str, tests: list[str], timeout: float) -> CoverageMap:
    """Run ``tests`` (files) once in the sandbox ``box`` under coverage with per-test contexts."""
    work = box / ".mutation-cov"
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir()
    rc = work / "coveragerc"
    rc.write_text("[run]\n"
                  f"source = {box / source}\n"
                  "patch = subprocess\n"
                  "parallel = true\n"
                  "context = ${MUTATION_CONTEXT-}\n", encoding="utf-8")
    plugin_dir = Path(__file__).resolve().parent
    env = {**os.environ, "NUMBA_CACHE_DIR": str(box / ".numba-cache"), "PYTHONDONTWRITEBYTECODE": "1",
           "COVERAGE_FILE": str(work / ".coverage"), "COVERAGE_RCFILE": str(rc),
           "MUTATION_RECORD": str(work / "record.json"),
           "PYTHONPATH": os.pathsep.join(filter(None, [str(plugin_dir), os.environ.get("PYTHONPATH")]))}
    env.pop("MUTATION_CONTEXT", None)
    env.pop("MUTATION_SELECT", None)
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:randomly", "-p", "no:cacheprovider",
           "-p", "mutation_plugin", f"--cov={box / source}", f"--cov-config={rc}", "--cov-context=test",
           "--cov-report=", "--no-header", "--collect-only" if not tests else "-q", *tests]
    proc = subprocess.run(cmd, cwd=box, env=env, capture_output=True, timeout=timeout)
    tail = proc.stdout.decode(errors="replace").strip().splitlines()[-1:]
    print(f"coverage run of {len(tests)} test files: exit {proc.returncode} {' '.join(tail)}", flush=True)
    from coverage import CoverageData

    data_files = sorted(work.glob(".coverage*"))
    if not data_files:
        raise SystemExit(f"no coverage data from {' '.join(tests)}:\n{proc.stdout.decode()[-3000:]}")
    data = CoverageData(basename=str(work / ".coverage.merged"))
    for f in data_files:
        part = CoverageData(basename=str(f))
        part.read()
        data.update(part)
    record = json.loads((work / "record.json").read_text()) if (work / "record.json").exists() else {}
    cmap = CoverageMap(fixtures=record.get("fixtures", {}), failed=set(record.get("failed", [])),
                       order=list(record.get("fixtures", {})))
    for measured in data.measured_files():
        try:
            rel = str(Path(measured).resolve().relative_to(box.resolve()))
        except ValueError:
            continue
        by_line = data.contexts_by_lineno(measured)
        for line, ctxs in by_line.items():
            for c in ctxs:
                # main process: "|nodeid|phase" or ""; a subprocess: "nodeid" (its static context)
                name = c
                phase = "|run"
                for ph in PHASES:
                    if name.endswith(ph):
                        name, phase = name[: -len(ph)], ph
                name = name.lstrip("|")
                if not name:
                    cmap.import_only.setdefault(rel, set()).add(line)
                elif phase == "|run":
                    cmap.lines.setdefault(rel, {}).setdefault(line, set()).add(name)
                else:
                    cmap.setup.setdefault(rel, {}).setdefault(line, set()).add(name)
    shutil.rmtree(work, ignore_errors=True)
    return cmap


def load_or_build(root: Path, box: Path, package: str, spec: dict, packages: tuple[str, ...],
                  timeout: float) -> CoverageMap:
    """The package's map from the cache when its sources are unchanged; the test files that changed (or
    all of them, when a source changed) measured again."""
    cache = root / ".mutation-cache" / f"{package}.json"
    # digests of the sandbox (the tracked files as copied), not of the worktree, which may change meanwhile
    src_digest, test_digests = fingerprints(box, packages, spec["tests"])
    old = json.loads(cache.read_text()) if cache.exists() else None
    if old and old["source"] == src_digest:
        cmap = CoverageMap.from_json(old["map"])
        stale = {f for f, h in test_digests.items() if old["tests"].get(f) != h}
        stale |= set(old["tests"]) - set(test_digests)
        cmap.drop_files(stale)
        todo = sorted(stale & set(test_digests))
    else:
        cmap, todo = CoverageMap(), sorted(test_digests)
    if todo:
        cmap.merge(measure(box, spec["source"], todo, timeout))
    cache.parent.mkdir(exist_ok=True)
    cache.write_text(json.dumps({"source": src_digest, "tests": test_digests, "map": cmap.to_json()}),
                     encoding="utf-8")
    return cmap


# -- which lines a mutant changes ------------------------------------------------------------------------
def changed_lines(original: str, mutated: str) -> set[int]:
    """1-based lines of ``original`` that the mutant replaces or deletes (the line before an insertion)."""
    sm = difflib.SequenceMatcher(None, original.splitlines(), mutated.splitlines(), autojunk=False)
    out: set[int] = set()
    for tag, i1, i2, _, _ in sm.get_opcodes():
        if tag in ("replace", "delete"):
            out.update(range(i1 + 1, i2 + 1))
        elif tag == "insert":
            out.add(max(i1, 1))
    return out


@functools.cache
def _statements(original: str) -> tuple[list[tuple[int, int]], list[tuple[int, int]]]:
    """(line spans of each statement's own lines — a compound statement's header only —, spans of the
    bodies of numba-compiled functions)."""
    tree = ast.parse(original)
    spans: list[tuple[int, int]] = []
    jitted: list[tuple[int, int]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.stmt):
            end = node.end_lineno or node.lineno
            body = getattr(node, "body", None)
            if isinstance(body, list) and body and isinstance(body[0], ast.stmt):
                end = body[0].lineno - 1
            start = node.lineno
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                start = min([d.lineno for d in node.decorator_list] + [node.lineno])
            spans.append((start, max(start, end)))
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and any(
                _is_jit(d) for d in node.decorator_list):
            jitted.append((node.lineno, node.end_lineno or node.lineno))
    return spans, jitted


def _is_jit(dec: ast.expr) -> bool:
    f = dec.func if isinstance(dec, ast.Call) else dec
    name = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
    return name.endswith(("jit", "vectorize", "cfunc", "stencil"))


def statement_lines(original: str, lines: set[int]) -> set[int]:
    """The lines of the innermost statements containing ``lines`` (coverage reports a statement on its
    first line, a changed continuation line counts through its statement)."""
    spans, _ = _statements(original)
    out = set(lines)
    for ln in lines:
        inside = [s for s in spans if s[0] <= ln <= s[1]]
        if inside:
            a, b = min(inside, key=lambda s: s[1] - s[0])
            out.update(range(a, b + 1))
    return out


def in_jitted(original: str, lines: set[int]) -> bool:
    _, jitted = _statements(original)
    return any(a < ln <= b for ln in lines for a, b in jitted)


def select(cmap: CoverageMap, path: str, original: str, mutated: str) -> tuple[list[str], str]:
    """(node ids of the tests executing the mutant's statements, in collection order; how they were
    found: ``coverage``, ``fallback`` — the caller then runs the importing test files — or ``none``)."""
    lines = statement_lines(original, changed_lines(original, mutated))
    run, setup = cmap.lines.get(path, {}), cmap.setup.get(path, {})
    chosen: set[str] = set()
    for ln in lines:
        chosen |= run.get(ln, set())
        for t in setup.get(ln, set()):
            # a fixture wider than a function runs in the setup of its first test only: every test
            # using one of that test's wide fixtures sees what it built
            wide = set(cmap.fixtures.get(t, []))
            chosen.add(t)
            chosen |= {n for n, f in cmap.fixtures.items() if wide & set(f)}
    chosen -= cmap.failed
    fallback = in_jitted(original, lines) or bool(lines & cmap.import_only.get(path, set()))
    if fallback:
        return sorted(chosen, key=_order_key(cmap)), "fallback"
    if chosen:
        return sorted(chosen, key=_order_key(cmap)), "coverage"
    return [], "none"


def _order_key(cmap: CoverageMap):  # type: ignore[no-untyped-def]
    pos = {n: i for i, n in enumerate(cmap.order)}
    return lambda n: (pos.get(n, len(pos)), n)
