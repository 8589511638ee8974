"""Mutation testing driver: a seeded, reproducible sample of mutmut 3's mutants per package, each run
against that package's tests in a copy of the repository, with a per-mutant timeout.

    python tools/mutation/run.py                         # every package of config.toml, its sample size
    python tools/mutation/run.py --package wear --sample 20 --out wear.json
    python tools/mutation/run.py --list --package bem    # the sampled mutants (diffs), nothing run
    python tools/mutation/run.py --only bem:bem/grid.py:3   # one mutant by its id

Mutants come from :func:`mutmut.mutation.file_mutation.create_mutations` (mutmut's operators over the
libcst tree of each file); each is applied by replacing its node in the module, so the mutated file is plain
source (no trampolines: numba-compiled kernels mutate like any other code). A mutant's id is
``package:path:index`` (index in mutmut's list for that file), stable for unchanged source.

Which tests run (``--select coverage``, the default): those that execute the statement the mutant changes,
from a map line -> tests made by running the package's tests once under coverage with one context per test
(:mod:`coverage_map`, cached in ``.mutation-cache/``), in collection order, with ``pytest -x``: the first
failure kills the mutant. Lines coverage cannot see -- the bodies of numba-compiled functions and lines run
only while modules are imported -- add every test file of the package that imports the module, directly or
through modules of the repository that import it (the reverse import graph); ``--select imports`` uses only
those files for every mutant. Outcomes: ``killed`` (a test failed or errored, or the mutant breaks the
import), ``timeout`` (over the limit: undecided, left out of the score), ``survived`` (the selected tests
pass), ``no tests`` (no test executes the line: a survivor). The score is
killed / (total - equivalent - timeout), equivalence judged by hand in ``equivalent.toml``
(``[equivalent]`` id = reason). ``tools/mutation/summary.py`` turns results files into the table of
docs/testing.md.

Not collected by pytest and not run in CI: the recorded sample takes about an hour on two shared cores.
"""

from __future__ import annotations

import argparse
import ast
import difflib
import fnmatch
import functools
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import tomllib
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
import coverage_map  # noqa: E402  (the driver's own module next to it; run as a script)

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
PACKAGES_ROOTS = ("bem", "wear", "elastowear", "fem_check", "validation")


@dataclass(frozen=True)
class Mutant:
    """One mutant: ``id`` (``package:path:index``), the file ``path`` (relative to the repository), the
    mutated source ``code`` and a unified ``diff`` against the original."""

    id: str
    package: str
    path: str
    code: str
    diff: str


@dataclass
class Outcome:
    id: str
    status: str  # killed | timeout | survived | no tests | stale (a replayed edit no longer applies)
    seconds: float
    tests: list[str]
    diff: str
    detail: str = ""
    selection: str = "imports"  # coverage | fallback (coverage's tests and the importing files) | imports


def _mutmut_mutations(path: Path, code: str) -> tuple[Any, list[Any]]:
    """The libcst module of ``code`` and mutmut's mutations of it, in mutmut's order."""
    from mutmut import configuration
    from mutmut.mutation.file_mutation import create_mutations

    # mutmut reads its settings from the project's pyproject.toml; the driver needs only the operators
    configuration._config_reader = lambda: (lambda key, default: {"source_paths": ["."]}.get(key, default))
    configuration._config = None
    module, mutations, _, _ = create_mutations(str(path), code)
    return module, list(mutations)


def _sources(source: str, skip: Iterable[str], root: Path = ROOT, only: Iterable[str] = ()) -> list[Path]:
    """The package's files to mutate: not matching a ``skip`` glob and, if ``only`` globs are given, matching
    one of them."""
    files = sorted((root / source).rglob("*.py"))
    rel = [f.relative_to(root) for f in files if "__pycache__" not in f.parts]
    only = list(only)
    return [p for p in rel if not any(fnmatch.fnmatch(str(p), pat) for pat in skip)
            and (not only or any(fnmatch.fnmatch(str(p), pat) for pat in only))]


def sample_mutants(package: str, spec: dict, n: int, seed: int, root: Path = ROOT) -> list[Mutant]:
    """A seeded sample of ``n`` mutants of ``package`` (all of them if it has fewer), drawn uniformly over
    the mutants of all its files in the checkout ``root``; only the drawn ones are rendered to source."""
    from mutmut.mutation.file_mutation import deep_replace

    pool: list[tuple[str, int]] = []
    parsed: dict[str, tuple[str, Any, list[Any]]] = {}
    for src in _sources(spec["source"], spec.get("skip", []), root, spec.get("only", ())):
        text = (root / src).read_text(encoding="utf-8")
        tree, found = _mutmut_mutations(src, text)
        parsed[str(src)] = (text, tree, found)
        pool += [(str(src), i) for i in range(len(found))]
    rng = random.Random(f"{seed}:{package}")
    # in the order drawn: the first k of a sample of n are the sample of k (random.sample draws one by one
    # for these pool sizes), so a run stopped after k mutants is the seeded sample of k
    chosen = rng.sample(range(len(pool)), min(n, len(pool)))
    out = []
    for k in chosen:
        path, i = pool[k]
        code, module, mutations = parsed[path]
        mut = mutations[i]
        new_module: Any = deep_replace(module, mut.original_node, mut.mutated_node)  # a cst.Module
        mutated: str = new_module.code
        diff = "".join(difflib.unified_diff(code.splitlines(True), mutated.splitlines(True),
                                            f"a/{path}", f"b/{path}", n=1))
        out.append(Mutant(f"{package}:{path}:{i}", package, path, mutated, diff))
    return out


def mutant_by_id(ident: str) -> Mutant:
    """The mutant ``package:path:index`` of the current source (whatever sample it was drawn in)."""
    from mutmut.mutation.file_mutation import deep_replace

    package, path, index = ident.split(":")
    code = (ROOT / path).read_text(encoding="utf-8")
    module, mutations = _mutmut_mutations(Path(path), code)
    mut = mutations[int(index)]
    new_module: Any = deep_replace(module, mut.original_node, mut.mutated_node)  # a cst.Module
    mutated: str = new_module.code
    diff = "".join(difflib.unified_diff(code.splitlines(True), mutated.splitlines(True),
                                        f"a/{path}", f"b/{path}", n=1))
    return Mutant(ident, package, path, mutated, diff)


def _hunks(diff: str) -> list[tuple[int, list[str], list[str]]]:
    """``(first old line, old lines, new lines)`` of each hunk of a unified diff (lines without ends)."""
    hunks: list[tuple[int, list[str], list[str]]] = []
    for line in diff.splitlines():
        if line.startswith(("---", "+++")):
            continue
        if line.startswith("@@"):
            hunks.append((int(line.split()[1].lstrip("-").split(",")[0]), [], []))
        elif hunks and line[:1] in (" ", "-", "+"):
            _, old, new = hunks[-1]
            if line[0] != "+":
                old.append(line[1:])
            if line[0] != "-":
                new.append(line[1:])
    return hunks


def replayed(m: Mutant, root: Path = ROOT) -> Mutant | None:
    """The mutant ``m`` (drawn from another version of the source) as the same edit of the file in ``root``:
    each hunk of its diff, context and changed lines, found in the current file (the occurrence nearest to
    the recorded line when several match) and replaced; ``None`` when a hunk's lines are no longer there.
    The id stays the recorded one, the diff is the current file's."""
    code = (root / m.path).read_text(encoding="utf-8")
    lines = code.splitlines()
    shift = 0
    for start, old, new in _hunks(m.diff):
        hits = [i for i in range(len(lines) - len(old) + 1) if lines[i:i + len(old)] == old]
        if not hits:
            return None
        at = min(hits, key=lambda i: abs(i - (start - 1 + shift)))
        lines[at:at + len(old)] = new
        shift += len(new) - len(old)
    mutated = "\n".join(lines) + ("\n" if code.endswith("\n") else "")
    diff = "".join(difflib.unified_diff(code.splitlines(True), mutated.splitlines(True),
                                        f"a/{m.path}", f"b/{m.path}", n=1))
    return Mutant(m.id, m.package, m.path, mutated, diff)


def recorded_mutants(files: Iterable[str], package: str, statuses: set[str] | None) -> list[Mutant]:
    """The mutants of ``package`` in results files of this driver (their ids and diffs as recorded), those
    whose outcome is in ``statuses`` (all when ``None``), in the order recorded."""
    out: dict[str, Mutant] = {}
    for f in files:
        runs = json.loads(Path(f).read_text(encoding="utf-8"))["packages"]
        for o in runs.get(package, {}).get("outcomes", []):
            if statuses is None or o["status"] in statuses:
                path = o["id"].split(":")[1]
                out[o["id"]] = Mutant(o["id"], package, path, "", o["diff"])
    return list(out.values())


# -- which tests reach a module ---------------------------------------------------------------------------
def _module_name(path: Path) -> str:
    parts = list(path.with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: Path, name: str) -> set[str]:
    """Modules of the repository's packages that the file imports (``from a.b import c`` counts ``a.b``
    and ``a.b.c``; relative imports resolved against ``name``)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out: set[str] = set()
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            out.add(base)
            out.update(f"{base}.{a.name}" for a in node.names)
    return {m for m in out if m.split(".")[0] in PACKAGES_ROOTS}


@functools.cache
def import_graph() -> dict[str, frozenset[str]]:
    """Module -> the repository modules it imports (parsed once per run)."""
    graph: dict[str, frozenset[str]] = {}
    for root in PACKAGES_ROOTS:
        for f in (ROOT / root).rglob("*.py"):
            name = _module_name(f.relative_to(ROOT))
            graph[name] = frozenset(_imports(f, name))
    return graph


@functools.cache
def reverse_closure(module: str) -> frozenset[str]:
    """``module`` and every module of the repository that imports it, directly or transitively (a package's
    ``__init__`` counts as importing what it imports)."""
    graph = import_graph()
    reached, todo = {module}, [module]
    while todo:
        m = todo.pop()
        for name, deps in graph.items():
            if name not in reached and (m in deps or any(d.startswith(m + ".") for d in deps)):
                reached.add(name)
                todo.append(name)
    return frozenset(reached)


def tests_for(module: str, test_dirs: Iterable[str]) -> list[str]:
    """Test files under ``test_dirs`` importing ``module`` (first) or a module that imports it (after)."""
    closure = reverse_closure(module)
    direct, indirect = [], []
    for d in test_dirs:
        for f in sorted((ROOT / d).rglob("test_*.py")):
            deps = _imports(f, "tests")
            rel = str(f.relative_to(ROOT))
            if module in deps or any(x.startswith(module + ".") for x in deps):
                direct.append(rel)
            elif deps & closure:
                indirect.append(rel)
    return direct + indirect


# -- running ---------------------------------------------------------------------------------------------
def make_sandbox() -> Path:
    """A copy of the repository's tracked files (modification times kept: numba's caches stay valid)."""
    box = Path(tempfile.mkdtemp(prefix="elastowear-mutation-"))
    files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, check=True, capture_output=True).stdout
    for rel in filter(None, files.decode().split("\0")):
        src = ROOT / rel
        if src.is_file():
            dst = box / rel
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst)
    return box


def run_mutant(m: Mutant, tests: list[str], box: Path, timeout: float, nodeids: list[str] | None = None,
               selection: str = "imports") -> Outcome:
    """Run the mutant against the test files ``tests``, only their tests ``nodeids`` when given."""
    if not tests:
        return Outcome(m.id, "no tests", 0.0, [], m.diff, selection=selection)
    target = box / m.path
    original = target.read_bytes()
    stat = os.stat(target)
    target.write_text(m.code, encoding="utf-8")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(box / ".numba-cache"), "PYTHONDONTWRITEBYTECODE": "1",
           "PYTHONPATH": os.pathsep.join(filter(None, [str(HERE), os.environ.get("PYTHONPATH")]))}
    env.pop("MUTATION_SELECT", None)
    if nodeids is not None:
        sel = box / ".mutation-select"
        sel.write_text("\n".join(nodeids) + "\n", encoding="utf-8")
        env["MUTATION_SELECT"] = str(sel)
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:randomly", "-p", "no:cacheprovider",
           "-p", "mutation_plugin", "--no-header", *tests]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=box, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            start_new_session=True)
    try:
        out, _ = proc.communicate(timeout=timeout)
        # exit 5: every selected test deselected (cannot happen with a non-empty selection; not a kill)
        status = "survived" if proc.returncode in (0, 5) else "killed"
        lines = out.decode(errors="replace").strip().splitlines() if out else []
        # the killing test (pytest -ra summary) and the final count line
        detail = [ln for ln in lines if ln.startswith(("FAILED ", "ERROR "))][:1] + lines[-1:]
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        status, detail = "timeout", [f"over {timeout:g} s"]
    finally:
        target.write_bytes(original)
        os.utime(target, ns=(stat.st_atime_ns, stat.st_mtime_ns))
    ran = nodeids if nodeids is not None else tests
    return Outcome(m.id, status, time.perf_counter() - t0, ran, m.diff, " ".join(detail), selection)


def baseline(box: Path, tests: list[str], timeout: float) -> None:
    """The unmutated copy must pass the tests a package's mutants will run (else every mutant is killed)."""
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:randomly", "-p", "no:cacheprovider", *tests]
    env = {**os.environ, "NUMBA_CACHE_DIR": str(box / ".numba-cache")}
    r = subprocess.run(cmd, cwd=box, env=env, capture_output=True, timeout=10 * timeout)
    if r.returncode != 0:
        raise SystemExit(f"baseline fails in the copy: {' '.join(tests)}\n{r.stdout.decode()[-3000:]}")


def score(outcomes: list[Outcome], equivalent: dict[str, str]) -> dict[str, float | int]:
    """Counts per outcome and the score killed / (total - equivalent - timeout): a mutant still running at
    the limit is undecided (on a loaded machine a slow survivor and an endless loop look alike), so it is
    reported, not counted either way."""
    outcomes = [o for o in outcomes if o.status != "stale"]
    total = len(outcomes)
    killed = sum(o.status == "killed" for o in outcomes)
    timeout = sum(o.status == "timeout" for o in outcomes)
    eq = sum(o.id in equivalent and o.status in ("survived", "no tests") for o in outcomes)
    decided = total - eq - timeout
    return {"total": total, "killed": killed, "timeout": timeout, "survived": decided - killed,
            "equivalent": eq, "score": killed / decided if decided > 0 else float("nan")}


def _save(results: dict, pkg: str, outcomes: list[Outcome], equivalent: dict[str, str], out: str) -> None:
    """Rewrite the results file with ``pkg``'s outcomes so far (after each mutant: a stopped run keeps
    what it ran)."""
    results["packages"][pkg] = {"score": score(outcomes, equivalent),
                                "outcomes": [asdict(x) for x in outcomes]}
    Path(out).write_text(json.dumps(results, indent=1) + "\n", encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(HERE / "config.toml"))
    ap.add_argument("--package", action="append", default=[], help="only these packages (repeatable)")
    ap.add_argument("--sample", type=int, help="mutants per package (default: the config's, per package)")
    ap.add_argument("--seed", type=int, help="sampling seed (default: the config's)")
    ap.add_argument("--timeout", type=float, help="seconds per mutant (default: the config's)")
    ap.add_argument("--only", action="append", default=[],
                    help="run only these mutant ids (drawn in any sample, or of the --replay files; their "
                         "packages only)")
    ap.add_argument("--drawn-from", metavar="DIR",
                    help="draw the sample from the sources of this checkout of another version (git worktree "
                         "add DIR REV) and run each drawn mutant as the same edit of the current source")
    ap.add_argument("--replay", action="append", default=[], metavar="RESULTS",
                    help="run the mutants recorded in these results files (their ids and diffs) as the same "
                         "edits of the current source")
    ap.add_argument("--replay-status", default=None,
                    help="--replay: only the mutants recorded with these outcomes (comma-separated, "
                         "e.g. 'survived,no tests')")
    ap.add_argument("--list", action="store_true", help="print the sampled mutants and stop")
    ap.add_argument("--select", choices=("coverage", "imports"), default="coverage",
                    help="tests per mutant: those executing its line (default) or the files importing it")
    ap.add_argument("--no-baseline", action="store_true",
                    help="--select imports: skip the unmutated run of each package")
    ap.add_argument("--out", default="mutation-results.json",
                    help="results (JSON), rewritten after each mutant")
    ap.add_argument("--resume", action="store_true",
                    help="keep the outcomes already in --out and run only the other mutants")
    args = ap.parse_args(argv)
    cfg = tomllib.loads(Path(args.config).read_text(encoding="utf-8"))
    seed = cfg["seed"] if args.seed is None else args.seed
    n = cfg["sample"] if args.sample is None else args.sample
    timeout = cfg["timeout"] if args.timeout is None else args.timeout
    eq_path = HERE / "equivalent.toml"
    equivalent = tomllib.loads(eq_path.read_text(encoding="utf-8")) if eq_path.exists() else {}
    equivalent = {k: v for k, v in equivalent.get("equivalent", {}).items()}
    packages = args.package or list(cfg["packages"])
    results: dict[str, dict] = {"seed": seed, "sample": n, "timeout": timeout, "packages": {}}
    done: dict[str, dict] = {}
    if args.resume and Path(args.out).exists():
        results["packages"] = json.loads(Path(args.out).read_text(encoding="utf-8"))["packages"]
        done = {o["id"]: o for v in results["packages"].values() for o in v["outcomes"]}
    box = None if args.list else make_sandbox()
    try:
        for pkg in packages:
            spec = cfg["packages"][pkg]
            stale: list[Mutant] = []
            if args.replay:
                wanted = set(args.replay_status.split(",")) if args.replay_status else None
                mutants = [m for m in recorded_mutants(args.replay, pkg, wanted)
                           if not args.only or m.id in args.only]
            elif args.only:
                mutants = [mutant_by_id(i) for i in args.only if i.split(":")[0] == pkg]
            else:
                size = n if args.sample is not None else int(spec.get("sample", n))
                drawn_root = Path(args.drawn_from).resolve() if args.drawn_from else ROOT
                mutants = sample_mutants(pkg, spec, size, seed, drawn_root)
            if args.replay or args.drawn_from:
                edits = [(m, replayed(m)) for m in mutants]
                stale = [m for m, r in edits if r is None and m.id not in done]
                # a mutant kept by --resume keeps its outcome whether or not its edit still applies
                mutants = [r if r is not None else m for m, r in edits if r is not None or m.id in done]
            if not mutants and not stale:
                continue
            if args.list:
                for m in mutants:
                    print(f"== {m.id}\n{m.diff}")
                continue
            assert box is not None
            paths = {m.path for m in mutants}
            importing = {p: tests_for(_module_name(Path(p)), spec["tests"]) for p in paths}
            limit = float(spec.get("timeout", timeout))
            cmap = None
            if args.select == "coverage":
                t0 = time.perf_counter()
                cmap = coverage_map.load_or_build(ROOT, box, pkg, spec, PACKAGES_ROOTS, 20 * limit)
                print(f"{pkg}: coverage map ({time.perf_counter() - t0:.0f} s); failing on the unmutated copy"
                      f" (never selected): {sorted(cmap.failed)}", flush=True)
            elif not args.no_baseline:
                baseline(box, sorted({t for ts in importing.values() for t in ts}), limit)
            outcomes: list[Outcome] = [Outcome(m.id, "stale", 0.0, [], m.diff,
                                               "its lines are not in the current source") for m in stale]
            for m in stale:
                print(f"[{pkg}] stale: {m.id} (its lines are not in the current source)", flush=True)
            for j, m in enumerate(mutants):
                if m.id in done:
                    outcomes.append(Outcome(**done[m.id]))
                    continue
                if cmap is None:
                    o = run_mutant(m, importing[m.path], box, limit)
                else:
                    original = (ROOT / m.path).read_text(encoding="utf-8")
                    ids, how = coverage_map.select(cmap, m.path, original, m.code)
                    files = list(dict.fromkeys(n.split("::")[0] for n in ids))
                    if how == "fallback":
                        # coverage cannot see the line: the files of the tests it does see first, then
                        # every test file importing the module, whole
                        files = list(dict.fromkeys(files + importing[m.path]))
                        o = run_mutant(m, files, box, limit, None, how)
                    else:
                        o = run_mutant(m, files, box, limit, ids, how)
                outcomes.append(o)
                print(f"[{pkg} {j + 1}/{len(mutants)}] {o.status:8s} {o.seconds:6.1f} s {o.selection:8s} "
                      f"{len(o.tests):4d} tests  {m.id}", flush=True)
                _save(results, pkg, outcomes, equivalent, args.out)
            _save(results, pkg, outcomes, equivalent, args.out)  # and those --resume kept after the last run
            s = results["packages"].get(pkg, {}).get("score")
            print(f"{pkg}: {s}", flush=True)
    finally:
        if box is not None:
            shutil.rmtree(box, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
